//! Bindings for `chromaseg::fusion` (blur, activity, median, pyramids,
//! Laplacian blending).

use super::errors::to_py;
use super::runtime::run;
use crate::fusion::{self as core, ActivityParams, BlurParams};
use crate::Error;
use numpy::{IntoPyArray, PyReadonlyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// A uint8 or float32 array of any dimension.
#[derive(FromPyObject)]
enum U8OrF32<'py> {
    U8(PyReadonlyArrayDyn<'py, u8>),
    F32(PyReadonlyArrayDyn<'py, f32>),
}

#[pyfunction]
fn gaussian_blur_f32<'py>(
    py: Python<'py>,
    image: PyReadonlyArrayDyn<'py, f32>,
    sigma: f64,
    truncate: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let v = image.as_array();
    let p = BlurParams { sigma, truncate };
    let out = run(py, || core::gaussian_blur(v, &p))?;
    Ok(out.into_pyarray(py).into_any())
}

#[pyfunction]
fn activity_spatial<'py>(
    py: Python<'py>,
    image: U8OrF32<'py>,
    n: f64,
    scale: f64,
    truncate: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let p = ActivityParams { n, scale, truncate };
    let out = match &image {
        U8OrF32::U8(a) => {
            let v = a
                .as_array()
                .into_dimensionality()
                .map_err(|_| not_2d(py, a.ndim()))?;
            run(py, || core::activity_spatial::<u8>(v, &p))?
        }
        U8OrF32::F32(a) => {
            let v = a
                .as_array()
                .into_dimensionality()
                .map_err(|_| not_2d(py, a.ndim()))?;
            run(py, || core::activity_spatial::<f32>(v, &p))?
        }
    };
    Ok(out.into_pyarray(py).into_any())
}

fn not_2d(py: Python<'_>, ndim: usize) -> PyErr {
    to_py(
        py,
        Error::Shape {
            what: "image",
            expected: "(H, W)".into(),
            got: format!("an array with {ndim} dimension(s)"),
        },
    )
}

#[pyfunction]
fn median_filter_f32<'py>(
    py: Python<'py>,
    image: PyReadonlyArray2<'py, f32>,
    size: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let v = image.as_array();
    let out = run(py, || core::median_filter(v, size))?;
    Ok(out.into_pyarray(py).into_any())
}

#[pyfunction]
fn pyr_down_f32<'py>(py: Python<'py>, image: PyReadonlyArrayDyn<'py, f32>) -> PyResult<Bound<'py, PyAny>> {
    let v = image.as_array();
    let out = run(py, || core::pyr_down(v))?;
    Ok(out.into_pyarray(py).into_any())
}

#[pyfunction]
fn pyr_up_f32<'py>(
    py: Python<'py>,
    image: PyReadonlyArrayDyn<'py, f32>,
    dst_h: usize,
    dst_w: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let v = image.as_array();
    let out = run(py, || core::pyr_up(v, dst_h, dst_w))?;
    Ok(out.into_pyarray(py).into_any())
}

#[pyfunction]
#[pyo3(signature = (a, b, mask, levels, lut_a=None))]
fn laplacian_blend<'py>(
    py: Python<'py>,
    a: U8OrF32<'py>,
    b: U8OrF32<'py>,
    mask: PyReadonlyArray2<'py, f32>,
    levels: usize,
    lut_a: Option<PyReadonlyArrayDyn<'py, f32>>,
) -> PyResult<Bound<'py, PyAny>> {
    let m = mask.as_array();
    let lut = lut_a.as_ref().map(|t| t.as_array());
    let out = match (&a, &b) {
        (U8OrF32::U8(a), U8OrF32::U8(b)) => {
            let (a, b) = (a.as_array(), b.as_array());
            run(py, || core::laplacian_blend(a, b, m, levels, lut))?
        }
        (U8OrF32::F32(a), U8OrF32::F32(b)) => {
            let (a, b) = (a.as_array(), b.as_array());
            run(py, || core::laplacian_blend(a, b, m, levels, lut))?
        }
        _ => {
            return Err(to_py(
                py,
                Error::Unsupported("a and b must have the same dtype (both uint8 or both float32)".into()),
            ))
        }
    };
    Ok(out.into_pyarray(py).into_any())
}

#[pyfunction]
fn to_u8<'py>(py: Python<'py>, image: PyReadonlyArrayDyn<'py, f32>) -> PyResult<Bound<'py, PyAny>> {
    let v = image.as_array();
    let out = run(py, || Ok(core::to_u8(v)))?;
    Ok(out.into_pyarray(py).into_any())
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(gaussian_blur_f32, m)?)?;
    m.add_function(wrap_pyfunction!(activity_spatial, m)?)?;
    m.add_function(wrap_pyfunction!(median_filter_f32, m)?)?;
    m.add_function(wrap_pyfunction!(pyr_down_f32, m)?)?;
    m.add_function(wrap_pyfunction!(pyr_up_f32, m)?)?;
    m.add_function(wrap_pyfunction!(laplacian_blend, m)?)?;
    m.add_function(wrap_pyfunction!(to_u8, m)?)?;
    Ok(())
}
