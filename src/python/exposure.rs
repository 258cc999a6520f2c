//! Bindings for `chromaseg::exposure`.

use super::runtime::run;
use crate::exposure::engine::{Alignment, EngineParams, FusionWorkspace, WeightMode};
use crate::exposure::{self as core, SaturationParams, WeightParams};
use numpy::ndarray::{Array2, ArrayD, IxDyn};
use numpy::{IntoPyArray, PyReadonlyArray2, PyReadonlyArray3, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// `(classes, over, under, max_activity)`.
type Classes<'py> = (Bound<'py, PyAny>, u64, u64, f32);

#[pyfunction]
#[pyo3(signature = (luma, activity, threshold, normalised, high, low, clip_high, clip_low))]
#[allow(clippy::too_many_arguments)]
fn saturation_classes<'py>(
    py: Python<'py>,
    luma: PyReadonlyArray2<'py, f32>,
    activity: PyReadonlyArray2<'py, f32>,
    threshold: f32,
    normalised: bool,
    high: f32,
    low: f32,
    clip_high: f32,
    clip_low: f32,
) -> PyResult<Classes<'py>> {
    let p = SaturationParams {
        threshold,
        normalised,
        high,
        low,
        clip_high,
        clip_low,
    };
    let (f, a) = (luma.as_array(), activity.as_array());
    let c = run(py, || core::saturation_classes(f, a, &p))?;
    Ok((
        c.classes.into_pyarray(py).into_any(),
        c.over,
        c.under,
        c.max_activity,
    ))
}

#[pyfunction]
#[pyo3(signature = (luma_primary, luma_secondary, activity_primary, activity_secondary, sigma, floor, clip_high, clip_low))]
#[allow(clippy::too_many_arguments)]
fn fusion_weights<'py>(
    py: Python<'py>,
    luma_primary: PyReadonlyArray2<'py, f32>,
    luma_secondary: PyReadonlyArray2<'py, f32>,
    activity_primary: PyReadonlyArray2<'py, f32>,
    activity_secondary: PyReadonlyArray2<'py, f32>,
    sigma: f32,
    floor: f32,
    clip_high: f32,
    clip_low: f32,
) -> PyResult<Bound<'py, PyAny>> {
    let p = WeightParams {
        sigma,
        floor,
        clip_high,
        clip_low,
    };
    let (fp, fs) = (luma_primary.as_array(), luma_secondary.as_array());
    let (ap, as_) = (activity_primary.as_array(), activity_secondary.as_array());
    let m = run(py, || core::fusion_weights(fp, fs, ap, as_, &p))?;
    Ok(m.into_pyarray(py).into_any())
}

#[pyfunction]
fn channel_histograms<'py>(py: Python<'py>, image: PyReadonlyArray3<'py, u8>) -> PyResult<Bound<'py, PyAny>> {
    let v = image.as_array();
    let h = run(py, || Ok(core::channel_histograms(v)))?;
    Ok(h.into_pyarray(py).into_any())
}

#[pyfunction]
fn apply_lut<'py>(
    py: Python<'py>,
    image: PyReadonlyArray3<'py, u8>,
    lut: PyReadonlyArray2<'py, f32>,
) -> PyResult<Bound<'py, PyAny>> {
    let (v, t) = (image.as_array(), lut.as_array());
    let out = run(py, || core::apply_lut(v, t))?;
    Ok(out.into_pyarray(py).into_any())
}

#[pyfunction]
#[pyo3(signature = (image, weights=None, protect=None))]
fn finish_u8<'py>(
    py: Python<'py>,
    image: PyReadonlyArray3<'py, f32>,
    weights: Option<PyReadonlyArray2<'py, f32>>,
    protect: Option<(f32, f32, bool)>,
) -> PyResult<Bound<'py, PyAny>> {
    let x = image.as_array();
    let w = weights.as_ref().map(|w| w.as_array());
    let p = protect.map(|(knee, top, highlights)| core::Protect {
        knee,
        top,
        highlights,
    });
    let out = run(py, || core::finish_u8(x, w, p))?;
    Ok(out.into_pyarray(py).into_any())
}

/// The fused exposure-fusion engine on a workspace for one frame shape
/// (`chromaseg.exposure` keeps one per shape; see `FusionWorkspace`).
#[pyclass(module = "chromaseg._core")]
struct FusionEngine {
    ws: FusionWorkspace,
}

/// A C-contiguous `u8` frame's samples, its shape checked against the
/// workspace's `(h, w)` / `(h, w, c)`.
fn frame_slice<'a>(
    a: &'a PyReadonlyArrayDyn<'_, u8>,
    what: &str,
    shape: (usize, usize, usize),
) -> PyResult<&'a [u8]> {
    let (h, w, c) = shape;
    let ok = match a.shape() {
        [y, x] => (*y, *x, 1) == (h, w, c),
        [y, x, k] => (*y, *x, *k) == (h, w, c),
        _ => false,
    };
    if !ok {
        return Err(PyValueError::new_err(format!(
            "{what}: shape {:?} does not match the workspace's ({h}, {w}, {c})",
            a.shape()
        )));
    }
    a.as_slice()
        .map_err(|_| PyValueError::new_err(format!("{what}: expected a C-contiguous uint8 array")))
}

#[pyfunction]
fn clipped_count(py: Python<'_>, image: PyReadonlyArray3<'_, u8>, high: f32, low: f32) -> PyResult<u64> {
    let v = image.as_array();
    run(py, || Ok(core::clipped_count(v, high, low)))
}

#[pymethods]
impl FusionEngine {
    #[new]
    #[pyo3(signature = (h, w, c, *, n, truncate, median_size, threshold, normalised, high, low, clip_high, clip_low,
                        opening, dilation, weights, sigma, floor, feather, levels, alignment_level))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        h: usize,
        w: usize,
        c: usize,
        n: f64,
        truncate: f64,
        median_size: usize,
        threshold: f32,
        normalised: bool,
        high: f32,
        low: f32,
        clip_high: f32,
        clip_low: f32,
        opening: usize,
        dilation: usize,
        weights: &str,
        sigma: f32,
        floor: f32,
        feather: f64,
        levels: usize,
        alignment_level: usize,
    ) -> PyResult<Self> {
        let saturation = SaturationParams {
            threshold,
            normalised,
            high,
            low,
            clip_high,
            clip_low,
        };
        let weights = match weights {
            "activity" => WeightMode::Activity(WeightParams {
                sigma,
                floor,
                clip_high,
                clip_low,
            }),
            "mask" => WeightMode::Mask { feather },
            other => {
                return Err(PyValueError::new_err(format!(
                    "weights: expected 'activity' or 'mask', got {other:?}"
                )))
            }
        };
        let params = EngineParams {
            n,
            truncate,
            median_size,
            saturation,
            opening,
            dilation,
            weights,
            levels,
            alignment_level,
        };
        let ws = FusionWorkspace::new(h, w, c, params).map_err(|e| super::errors::to_py(py, e))?;
        Ok(FusionEngine { ws })
    }

    /// Seconds per pass of the last `detect` and `blend`: a dict keyed by
    /// pass name.
    fn pass_times(&self) -> Vec<(&'static str, f64)> {
        crate::exposure::engine::PASSES
            .iter()
            .copied()
            .zip(self.ws.pass_times().iter().copied())
            .collect()
    }

    /// `(h, w, c)`.
    #[getter]
    fn shape(&self) -> (usize, usize, usize) {
        self.ws.shape()
    }

    /// Detect the primary's saturation (and count both frames'
    /// histograms): `(over, under, max_activity)`.
    #[pyo3(signature = (primary, secondary=None, activity=None))]
    fn detect(
        &mut self,
        py: Python<'_>,
        primary: PyReadonlyArrayDyn<'_, u8>,
        secondary: Option<PyReadonlyArrayDyn<'_, u8>>,
        activity: Option<PyReadonlyArray2<'_, f32>>,
    ) -> PyResult<(u64, u64, f32)> {
        let p = frame_slice(&primary, "primary", self.ws.shape())?;
        let s = match &secondary {
            Some(a) => Some(frame_slice(a, "secondary", self.ws.shape())?),
            None => None,
        };
        let act = match &activity {
            Some(a) => Some(
                a.as_slice()
                    .map_err(|_| PyValueError::new_err("activity: expected a C-contiguous float32 array"))?,
            ),
            None => None,
        };
        let ws = &mut self.ws;
        let d = run(py, move || ws.detect(p, s, act))?;
        Ok((d.over, d.under, d.max_activity))
    }

    /// Fresh copies of the last detection: `(over, under, activity)`.
    fn masks<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (h, w, _) = self.ws.shape();
        let plane = |v: &[bool]| Array2::from_shape_vec((h, w), v.to_vec());
        let err = |e: numpy::ndarray::ShapeError| PyValueError::new_err(e.to_string());
        let over = plane(self.ws.over()).map_err(err)?;
        let under = plane(self.ws.under()).map_err(err)?;
        let act = Array2::from_shape_vec((h, w), self.ws.activity().to_vec()).map_err(err)?;
        Ok((
            over.into_pyarray(py).into_any(),
            under.into_pyarray(py).into_any(),
            act.into_pyarray(py).into_any(),
        ))
    }

    /// The channel histograms `(C, 256)` of the last detection's primary
    /// and secondary (`None` if the secondary was not given).
    fn histograms<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>)> {
        let (_, _, c) = self.ws.shape();
        let (hp, hs) = self.ws.histograms();
        let err = |e: numpy::ndarray::ShapeError| PyValueError::new_err(e.to_string());
        let a = Array2::from_shape_vec((c, 256), hp.to_vec()).map_err(err)?;
        let b = if hs.is_empty() {
            None
        } else {
            Some(
                Array2::from_shape_vec((c, 256), hs.to_vec())
                    .map_err(err)?
                    .into_pyarray(py)
                    .into_any(),
            )
        };
        Ok((a.into_pyarray(py).into_any(), b))
    }

    /// Blend after `detect` on the same primary: `(image, weights)`.
    /// `alignment`: "none", "full" (`table` = the aligned table) or "base"
    /// (`table` = λ·(g − identity)).
    #[pyo3(signature = (primary, secondary, alignment, table=None, activity=None, cover=None, protect=None))]
    #[allow(clippy::too_many_arguments)]
    fn blend<'py>(
        &mut self,
        py: Python<'py>,
        primary: PyReadonlyArrayDyn<'py, u8>,
        secondary: PyReadonlyArrayDyn<'py, u8>,
        alignment: &str,
        table: Option<PyReadonlyArray2<'py, f32>>,
        activity: Option<PyReadonlyArray2<'py, f32>>,
        cover: Option<PyReadonlyArray2<'py, bool>>,
        protect: Option<(f32, f32, bool)>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let p = frame_slice(&primary, "primary", self.ws.shape())?;
        let s = frame_slice(&secondary, "secondary", self.ws.shape())?;
        let t = match &table {
            Some(a) => Some(
                a.as_slice()
                    .map_err(|_| PyValueError::new_err("table: expected a C-contiguous float32 array"))?,
            ),
            None => None,
        };
        let al = match (alignment, t) {
            ("none", _) => Alignment::None,
            ("full", Some(t)) => Alignment::Full(t),
            ("base", Some(t)) => Alignment::Base(t),
            (other, _) => {
                return Err(PyValueError::new_err(format!(
                    "alignment: expected 'none', or 'full' / 'base' with a table, got {other:?}"
                )))
            }
        };
        let act = match &activity {
            Some(a) => Some(
                a.as_slice()
                    .map_err(|_| PyValueError::new_err("activity: expected a C-contiguous float32 array"))?,
            ),
            None => None,
        };
        let cov = match &cover {
            Some(a) => Some(
                a.as_slice()
                    .map_err(|_| PyValueError::new_err("cover: expected a C-contiguous bool array"))?,
            ),
            None => None,
        };
        let pr = protect.map(|(knee, top, highlights)| core::Protect {
            knee,
            top,
            highlights,
        });
        let (h, w, c) = self.ws.shape();
        let dims: Vec<usize> = primary.shape().to_vec();
        let ws = &mut self.ws;
        let (img, wts) = run(py, move || {
            let mut out = vec![0u8; h * w * c];
            let mut weights = vec![0f32; h * w];
            ws.blend(p, s, al, act, cov, pr, &mut weights, &mut out)?;
            Ok((out, weights))
        })?;
        let err = |e: numpy::ndarray::ShapeError| PyValueError::new_err(e.to_string());
        let img = ArrayD::from_shape_vec(IxDyn(&dims), img).map_err(err)?;
        let wts = Array2::from_shape_vec((h, w), wts).map_err(err)?;
        Ok((img.into_pyarray(py).into_any(), wts.into_pyarray(py).into_any()))
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<FusionEngine>()?;
    m.add_function(wrap_pyfunction!(clipped_count, m)?)?;
    m.add_function(wrap_pyfunction!(saturation_classes, m)?)?;
    m.add_function(wrap_pyfunction!(fusion_weights, m)?)?;
    m.add_function(wrap_pyfunction!(channel_histograms, m)?)?;
    m.add_function(wrap_pyfunction!(apply_lut, m)?)?;
    m.add_function(wrap_pyfunction!(finish_u8, m)?)?;
    Ok(())
}
