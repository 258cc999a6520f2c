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
    Ok(())
}
