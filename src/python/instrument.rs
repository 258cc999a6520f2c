//! Bindings for the instrument pipeline's native stages
//! (`chromaseg::instrument`); internal entry points of
//! `chromaseg.instrument`, which validates the frame once before calling.

use super::convert::Image3;
use super::errors::to_py;
use super::runtime::run;
use crate::edge::{HoughAngles, HoughVoting};
use crate::instrument::{self as core, GrowStage, LevelParams, PairParams, Segment};
use crate::region::{Connectivity, SrgQueue};
use crate::Error;
use ndarray::{Array1, ArrayView3};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

/// A segment as `(rho, theta, (r0, c0), (r1, c1), n_inliers, rms)`.
type SegmentTuple = (f64, f64, (f64, f64), (f64, f64), usize, f64);

/// The lines of a candidate and the `(i, j)` pairs that pass the tests.
type LinePairsOut = (Vec<SegmentTuple>, Vec<(usize, usize)>);

fn seg(s: &Segment) -> SegmentTuple {
    (
        s.rho,
        s.theta,
        (s.p0[0], s.p0[1]),
        (s.p1[0], s.p1[1]),
        s.n_inliers,
        s.rms,
    )
}

fn stage(
    scale: usize,
    connectivity: u32,
    queue: &str,
    background_threshold: Option<u8>,
    fill_max: Option<u64>,
) -> crate::Result<GrowStage> {
    Ok(GrowStage {
        scale,
        connectivity: match connectivity {
            4 => Connectivity::Four,
            8 => Connectivity::Eight,
            other => {
                return Err(Error::param(
                    "connectivity",
                    format!("expected 4 or 8, got {other}"),
                ))
            }
        },
        queue: match queue {
            "heap" => SrgQueue::Heap,
            "bucket" => SrgQueue::Bucket,
            other => {
                return Err(Error::param(
                    "queue",
                    format!("expected 'heap' or 'bucket', got {other:?}"),
                ))
            }
        },
        background_threshold,
        fill_max,
    })
}

/// `instrument_grow(small, feature, cores, view, scale, connectivity, queue,
/// background_threshold, fill_max)`: the growing stage
/// (`chromaseg::instrument::grow_candidates`); `small` None: hole filling only.
#[pyfunction]
#[pyo3(signature = (small, feature, cores, view, scale, connectivity, queue, background_threshold, fill_max))]
#[allow(clippy::too_many_arguments)]
fn instrument_grow<'py>(
    py: Python<'py>,
    small: Option<Image3<'py>>,
    feature: PyReadonlyArray2<'py, u8>,
    cores: PyReadonlyArray2<'py, u32>,
    view: PyReadonlyArray2<'py, bool>,
    scale: usize,
    connectivity: u32,
    queue: &str,
    background_threshold: Option<u8>,
    fill_max: Option<u64>,
) -> PyResult<Bound<'py, PyAny>> {
    let p = stage(scale, connectivity, queue, background_threshold, fill_max).map_err(|e| to_py(py, e))?;
    let f = feature.as_array();
    let c = cores.as_array();
    let v = view.as_array();
    let out = match small {
        Some(img) => on_image!(py, img, |s| core::grow_candidates(Some(s), f, c, v, &p)),
        None => run(py, || {
            core::grow_candidates(None::<ArrayView3<'_, u8>>, f, c, v, &p)
        })?,
    };
    Ok(out.into_pyarray(py).into_any())
}

/// `instrument_line_pairs(points, shape, theta, cos, sin, orientation,
/// tolerance, region, num_peaks, epsilon, max_pair_angle, min_pair_width,
/// peak_threshold, max_gap, min_inliers, min_fill, max_outside_fill)`:
/// the lines of one candidate and the passing pairs
/// (`chromaseg::instrument::line_candidates`).
#[pyfunction]
#[pyo3(signature = (points, shape, theta, cos, sin, orientation, tolerance, region, num_peaks, epsilon,
                    max_pair_angle, min_pair_width, peak_threshold, max_gap, min_inliers, min_fill,
                    max_outside_fill))]
#[allow(clippy::too_many_arguments)]
fn instrument_line_pairs<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    shape: (usize, usize),
    theta: PyReadonlyArray1<'py, f64>,
    cos: PyReadonlyArray1<'py, f64>,
    sin: PyReadonlyArray1<'py, f64>,
    orientation: Option<PyReadonlyArray1<'py, f32>>,
    tolerance: f64,
    region: Option<PyReadonlyArray2<'py, bool>>,
    num_peaks: usize,
    epsilon: f64,
    max_pair_angle: f64,
    min_pair_width: f64,
    peak_threshold: f64,
    max_gap: f64,
    min_inliers: usize,
    min_fill: f64,
    max_outside_fill: f64,
) -> PyResult<LinePairsOut> {
    let angles = HoughAngles::with_tables(
        theta.as_array().to_vec(),
        cos.as_array().to_vec(),
        sin.as_array().to_vec(),
    )
    .map_err(|e| to_py(py, e))?;
    let p = PairParams {
        num_peaks,
        epsilon,
        max_pair_angle,
        min_pair_width,
        peak_threshold,
        max_gap,
        min_inliers,
        min_fill,
        max_outside_fill,
    };
    let pts = points.as_array();
    let reg = region.as_ref().map(|r| r.as_array());
    let ori = orientation.as_ref().map(|o| o.as_slice()).transpose()?;
    let out = run(py, || {
        let voting = ori.map(|o| HoughVoting {
            orientation: o,
            tolerance,
        });
        core::line_candidates(pts, shape, &angles, voting, reg, &p)
    })?;
    Ok((out.lines.iter().map(seg).collect(), out.pairs))
}

/// `instrument_longest_run(points, max_gap)`: the refitted longest
/// gap-free run of the points (`chromaseg::instrument::longest_run`), or None.
#[pyfunction]
fn instrument_longest_run<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    max_gap: f64,
) -> PyResult<Option<SegmentTuple>> {
    let pts = points.as_array();
    let out = run(py, || core::longest_run(pts, max_gap))?;
    Ok(out.as_ref().map(seg))
}

/// `(labels, rho, border, area, elongation, contrast)` of one level.
type LevelOut<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
);

fn conn(connectivity: u32) -> crate::Result<Connectivity> {
    match connectivity {
        4 => Ok(Connectivity::Four),
        8 => Ok(Connectivity::Eight),
        other => Err(Error::param(
            "connectivity",
            format!("expected 4 or 8, got {other}"),
        )),
    }
}

/// `instrument_level(feature, high, view, image, threshold, min_region,
/// connectivity, elongation, contrast)`: the candidates at one level
/// (`chromaseg::instrument::level_candidates`), as `(labels, rho, border,
/// area, elongation, contrast)` (the last two empty unless requested).
#[pyfunction]
#[pyo3(signature = (feature, high, view, image, threshold, min_region, connectivity, elongation, contrast))]
#[allow(clippy::too_many_arguments)]
fn instrument_level<'py>(
    py: Python<'py>,
    feature: PyReadonlyArray2<'py, u8>,
    high: PyReadonlyArray2<'py, bool>,
    view: PyReadonlyArray2<'py, bool>,
    image: Option<Image3<'py>>,
    threshold: u8,
    min_region: u64,
    connectivity: u32,
    elongation: bool,
    contrast: bool,
) -> PyResult<LevelOut<'py>> {
    let p = LevelParams {
        threshold,
        min_region,
        connectivity: conn(connectivity).map_err(|e| to_py(py, e))?,
        elongation,
        contrast,
    };
    let f = feature.as_array();
    let hi = high.as_array();
    let v = view.as_array();
    let out = match image {
        Some(img) => on_image!(py, img, |s| core::level_candidates(f, hi, v, Some(s), &p)),
        None => run(py, || {
            core::level_candidates(f, hi, v, None::<ArrayView3<'_, u8>>, &p)
        })?,
    };
    Ok((
        out.labels.into_pyarray(py).into_any(),
        Array1::from(out.rho).into_pyarray(py).into_any(),
        Array1::from(out.border).into_pyarray(py).into_any(),
        Array1::from(out.area).into_pyarray(py).into_any(),
        Array1::from(out.elongation).into_pyarray(py).into_any(),
        Array1::from(out.contrast).into_pyarray(py).into_any(),
    ))
}

/// `instrument_view(dark, shape, margin)`: the pipeline's field of view
/// (`chromaseg::instrument::field_of_view`); `dark` None: the whole frame.
#[pyfunction]
fn instrument_view<'py>(
    py: Python<'py>,
    dark: Option<PyReadonlyArray2<'py, bool>>,
    shape: (usize, usize),
    margin: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let d = dark.as_ref().map(|d| d.as_array());
    let out = run(py, || core::field_of_view(d, shape, margin))?;
    Ok(out.into_pyarray(py).into_any())
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(instrument_view, m)?)?;
    m.add_function(wrap_pyfunction!(instrument_level, m)?)?;
    m.add_function(wrap_pyfunction!(instrument_grow, m)?)?;
    m.add_function(wrap_pyfunction!(instrument_line_pairs, m)?)?;
    m.add_function(wrap_pyfunction!(instrument_longest_run, m)?)?;
    Ok(())
}
