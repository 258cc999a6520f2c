//! Bindings for `chromaseg::color`.

use super::convert::{Image3, Mask, Real3};
use super::runtime::run;
use crate::color::{
    self as core, ComprehensiveMethod, ExpTransformParams, IntensityMeasure, Invariant, InvariantParams,
};
use crate::Error;
use numpy::IntoPyArray;
use pyo3::prelude::*;

/// Dispatch a per-pixel plane kernel on the sample type: float64 in gives
/// float64 out, every other type float32.
macro_rules! plane_kernel {
    ($name:ident, $core:ident) => {
        #[pyfunction]
        fn $name<'py>(py: Python<'py>, image: Image3<'py>) -> PyResult<Bound<'py, PyAny>> {
            Ok(match image {
                Image3::U8(a) => {
                    let v = a.as_array();
                    run(py, || core::$core::<u8, f32>(v))?
                        .into_pyarray(py)
                        .into_any()
                }
                Image3::U16(a) => {
                    let v = a.as_array();
                    run(py, || core::$core::<u16, f32>(v))?
                        .into_pyarray(py)
                        .into_any()
                }
                Image3::F32(a) => {
                    let v = a.as_array();
                    run(py, || core::$core::<f32, f32>(v))?
                        .into_pyarray(py)
                        .into_any()
                }
                Image3::F64(a) => {
                    let v = a.as_array();
                    run(py, || core::$core::<f64, f64>(v))?
                        .into_pyarray(py)
                        .into_any()
                }
            })
        }
    };
}

plane_kernel!(purity, purity);
plane_kernel!(saturation, saturation);
plane_kernel!(luminance, luminance);

fn measure_from(name: &str) -> crate::Result<IntensityMeasure> {
    match name {
        "intensity" => Ok(IntensityMeasure::Intensity),
        "max" => Ok(IntensityMeasure::Max),
        "luminance" => Ok(IntensityMeasure::Luminance),
        other => Err(Error::param(
            "measure",
            format!("expected 'intensity', 'max' or 'luminance', got {other:?}"),
        )),
    }
}

#[pyfunction]
fn high_intensity_mask<'py>(
    py: Python<'py>,
    image: Image3<'py>,
    threshold: f64,
    measure: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let m = measure_from(measure).map_err(|e| super::errors::to_py(py, e))?;
    let out = match image {
        Image3::U8(a) => {
            let v = a.as_array();
            run(py, || core::high_intensity_mask(v, threshold, m))?
        }
        Image3::U16(a) => {
            let v = a.as_array();
            run(py, || core::high_intensity_mask(v, threshold, m))?
        }
        Image3::F32(a) => {
            let v = a.as_array();
            run(py, || core::high_intensity_mask(v, threshold, m))?
        }
        Image3::F64(a) => {
            let v = a.as_array();
            run(py, || core::high_intensity_mask(v, threshold, m))?
        }
    };
    Ok(out.into_pyarray(py).into_any())
}

/// `grey_maps(image, feature, high_intensity, dark_level, direction)` ->
/// `(feature u8, high bool, dark bool, (u1, u2))`.
#[pyfunction]
#[pyo3(signature = (image, feature, high_intensity, dark_level=None, direction=None))]
fn grey_maps<'py>(
    py: Python<'py>,
    image: Image3<'py>,
    feature: &str,
    high_intensity: f64,
    dark_level: Option<f64>,
    direction: Option<(f64, f64)>,
) -> PyResult<Bound<'py, PyAny>> {
    let feature = match feature {
        "purity" => core::GreyFeature::Purity,
        "scene_chroma" => core::GreyFeature::SceneChroma(direction),
        other => {
            return Err(super::errors::to_py(
                py,
                Error::param(
                    "feature",
                    format!("expected 'purity' or 'scene_chroma', got {other:?}"),
                ),
            ))
        }
    };
    let params = core::GreyParams {
        feature,
        high_intensity,
        dark_level,
    };
    let maps = on_image!(py, image, |v| core::grey_maps(v, &params));
    let dir = maps.direction;
    let t = (
        maps.feature.into_pyarray(py),
        maps.high.into_pyarray(py),
        maps.dark.into_pyarray(py),
        dir,
    );
    Ok(t.into_pyobject(py)?.into_any())
}

#[pyfunction]
fn purity_display<'py>(py: Python<'py>, image: Image3<'py>) -> PyResult<Bound<'py, PyAny>> {
    Ok(match image {
        Image3::U8(a) => {
            let v = a.as_array();
            run(py, || core::purity_display(v))?.into_pyarray(py).into_any()
        }
        Image3::U16(a) => {
            let v = a.as_array();
            run(py, || core::purity_display(v))?.into_pyarray(py).into_any()
        }
        Image3::F32(a) => {
            let v = a.as_array();
            run(py, || core::purity_display(v))?.into_pyarray(py).into_any()
        }
        Image3::F64(a) => {
            let v = a.as_array();
            run(py, || core::purity_display(v))?.into_pyarray(py).into_any()
        }
    })
}

#[pyfunction]
#[pyo3(signature = (image, name, mask=None, window=None, offset=1.0, tolerance=1e-7, max_iter=50, method="iterative"))]
#[allow(clippy::too_many_arguments)]
fn invariant<'py>(
    py: Python<'py>,
    image: Image3<'py>,
    name: &str,
    mask: Mask<'py>,
    window: Option<usize>,
    offset: f64,
    tolerance: f64,
    max_iter: usize,
    method: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let inv = Invariant::from_name(name).map_err(|e| super::errors::to_py(py, e))?;
    let comprehensive = match method {
        "iterative" => ComprehensiveMethod::Iterative,
        "log" => ComprehensiveMethod::Log,
        other => {
            return Err(super::errors::to_py(
                py,
                Error::param("method", format!("expected 'iterative' or 'log', got {other:?}")),
            ))
        }
    };
    let params = InvariantParams {
        window,
        offset,
        tolerance,
        max_iter,
        comprehensive,
    };
    let mask_view = mask.as_ref().map(|m| m.as_array());
    Ok(match image {
        Image3::U8(a) => {
            let v = a.as_array();
            run(py, || core::invariant::<u8, f32>(v, mask_view, inv, &params))?
                .into_pyarray(py)
                .into_any()
        }
        Image3::U16(a) => {
            let v = a.as_array();
            run(py, || core::invariant::<u16, f32>(v, mask_view, inv, &params))?
                .into_pyarray(py)
                .into_any()
        }
        Image3::F32(a) => {
            let v = a.as_array();
            run(py, || core::invariant::<f32, f32>(v, mask_view, inv, &params))?
                .into_pyarray(py)
                .into_any()
        }
        Image3::F64(a) => {
            let v = a.as_array();
            run(py, || core::invariant::<f64, f64>(v, mask_view, inv, &params))?
                .into_pyarray(py)
                .into_any()
        }
    })
}

#[pyfunction]
#[pyo3(signature = (image, out_min=0.0, out_max=255.0, mask=None, percentiles=None))]
fn exponential_transform<'py>(
    py: Python<'py>,
    image: Real3<'py>,
    out_min: f64,
    out_max: f64,
    mask: Mask<'py>,
    percentiles: Option<(f64, f64)>,
) -> PyResult<Bound<'py, PyAny>> {
    let params = ExpTransformParams {
        out_min,
        out_max,
        percentiles,
    };
    let mask_view = mask.as_ref().map(|m| m.as_array());
    Ok(match image {
        Real3::F32(a) => {
            let v = a.as_array();
            run(py, || {
                core::exponential_transform::<f32, f32>(v, mask_view, &params)
            })?
            .into_pyarray(py)
            .into_any()
        }
        Real3::F64(a) => {
            let v = a.as_array();
            run(py, || {
                core::exponential_transform::<f64, f64>(v, mask_view, &params)
            })?
            .into_pyarray(py)
            .into_any()
        }
    })
}

/// The invariant names in Table 1 order, with their channel counts.
#[pyfunction]
fn invariant_names() -> Vec<(&'static str, usize)> {
    Invariant::ALL.iter().map(|i| (i.name(), i.channels())).collect()
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(purity, m)?)?;
    m.add_function(wrap_pyfunction!(saturation, m)?)?;
    m.add_function(wrap_pyfunction!(luminance, m)?)?;
    m.add_function(wrap_pyfunction!(high_intensity_mask, m)?)?;
    m.add_function(wrap_pyfunction!(purity_display, m)?)?;
    m.add_function(wrap_pyfunction!(grey_maps, m)?)?;
    m.add_function(wrap_pyfunction!(invariant, m)?)?;
    m.add_function(wrap_pyfunction!(exponential_transform, m)?)?;
    m.add_function(wrap_pyfunction!(invariant_names, m)?)?;
    Ok(())
}
