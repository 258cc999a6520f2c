//! Bindings for `chromaseg::exposure`.

use super::runtime::run;
use crate::exposure::{self as core, SaturationParams, WeightParams};
use numpy::{IntoPyArray, PyReadonlyArray2, PyReadonlyArray3};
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

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(saturation_classes, m)?)?;
    m.add_function(wrap_pyfunction!(fusion_weights, m)?)?;
    m.add_function(wrap_pyfunction!(channel_histograms, m)?)?;
    m.add_function(wrap_pyfunction!(apply_lut, m)?)?;
    m.add_function(wrap_pyfunction!(finish_u8, m)?)?;
    Ok(())
}
