//! Bindings for binary morphology (`chromaseg::filter`).

use super::errors::to_py;
use super::runtime::run;
use crate::filter::{self as core, Footprint, MorphParams};
use crate::Error;
use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::prelude::*;

fn footprint(shape: &str) -> crate::Result<Footprint> {
    match shape {
        "square" => Ok(Footprint::Square),
        "cross" => Ok(Footprint::Cross),
        "disk" => Ok(Footprint::Disk),
        other => Err(Error::param(
            "shape",
            format!("expected 'square', 'cross' or 'disk', got {other:?}"),
        )),
    }
}

#[pyfunction]
fn binary_morphology<'py>(
    py: Python<'py>,
    mask: PyReadonlyArray2<'py, bool>,
    radius: usize,
    shape: &str,
    iterations: usize,
    dilate: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let p = MorphParams {
        radius,
        shape: footprint(shape).map_err(|e| to_py(py, e))?,
        iterations,
    };
    let m = mask.as_array();
    let out = run(py, || {
        if dilate {
            core::binary_dilation(m, &p)
        } else {
            core::binary_erosion(m, &p)
        }
    })?;
    Ok(out.into_pyarray(py).into_any())
}

#[pyfunction]
fn block_counts<'py>(
    py: Python<'py>,
    mask: PyReadonlyArray2<'py, bool>,
    factor: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let m = mask.as_array();
    let out = run(py, || core::block_counts(m, factor))?;
    Ok(out.into_pyarray(py).into_any())
}

#[pyfunction]
fn opponent_blocks<'py>(
    py: Python<'py>,
    image: super::convert::Image3<'py>,
    factor: usize,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(on_image!(py, image, |v| core::opponent_blocks(v, factor))
        .into_pyarray(py)
        .into_any())
}

#[pyfunction]
#[pyo3(signature = (image, mask=None))]
fn masked_histogram<'py>(
    py: Python<'py>,
    image: numpy::PyReadonlyArray2<'py, u8>,
    mask: Option<PyReadonlyArray2<'py, bool>>,
) -> PyResult<Bound<'py, PyAny>> {
    let v = image.as_array();
    let m = mask.as_ref().map(|m| m.as_array());
    let out = run(py, || crate::color::masked_histogram(v, m))?;
    Ok(out.into_pyarray(py).into_any())
}

#[pyfunction]
fn boundary_band<'py>(
    py: Python<'py>,
    mask: PyReadonlyArray2<'py, bool>,
    inner: usize,
    outer: usize,
    shape: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let shape = footprint(shape).map_err(|e| to_py(py, e))?;
    let m = mask.as_array();
    let out = run(py, || core::boundary_band(m, inner, outer, shape))?;
    Ok(out.into_pyarray(py).into_any())
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(binary_morphology, m)?)?;
    m.add_function(wrap_pyfunction!(boundary_band, m)?)?;
    m.add_function(wrap_pyfunction!(block_counts, m)?)?;
    m.add_function(wrap_pyfunction!(opponent_blocks, m)?)?;
    m.add_function(wrap_pyfunction!(masked_histogram, m)?)?;
    Ok(())
}
