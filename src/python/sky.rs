//! Bindings for `chromaseg::sky`.

use super::convert::Mask;
use super::errors::to_py;
use super::runtime::run;
use crate::color::Invariant;
use crate::sky::{self as core, FrontEndParams, Rule, SparseDatabase};
use crate::Error;
use ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;

/// MSRC / KNN decisions of the query regions against a database index
/// (`indptr`, `rows`, `vals`: the database's histograms by bin, CSC).
#[pyfunction]
#[pyo3(signature = (query, indptr, rows, vals, sky, k, rule))]
#[allow(clippy::too_many_arguments)]
fn sky_search<'py>(
    py: Python<'py>,
    query: PyReadonlyArray2<'py, f32>,
    indptr: PyReadonlyArray1<'py, u64>,
    rows: PyReadonlyArray1<'py, u32>,
    vals: PyReadonlyArray1<'py, f32>,
    sky: PyReadonlyArray1<'py, bool>,
    k: usize,
    rule: &str,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let slice = |name: &'static str, e: numpy::AsSliceError| to_py(py, Error::param(name, e.to_string()));
    let indptr = indptr.as_slice().map_err(|e| slice("indptr", e))?;
    let rows = rows.as_slice().map_err(|e| slice("rows", e))?;
    let vals = vals.as_slice().map_err(|e| slice("vals", e))?;
    let sky = sky.as_slice().map_err(|e| slice("sky", e))?;
    let rule = match rule {
        "msrc" => Rule::Msrc,
        "knn" => Rule::Knn,
        other => {
            return Err(to_py(
                py,
                Error::param("rule", format!("expected 'msrc' or 'knn', got {other:?}")),
            ))
        }
    };
    let q = query.as_array();
    let d = run(py, || {
        let db = SparseDatabase::new(indptr, rows, vals, sky)?;
        core::classify(q, &db, k, rule)
    })?;
    let n = d.sky.len();
    let scores = Array2::from_shape_vec((n, 2), d.scores.into_iter().flatten().collect()).expect("n × 2");
    Ok((
        Array1::from(d.sky).into_pyarray(py).into_any(),
        scores.into_pyarray(py).into_any(),
    ))
}

/// Simplify (invariant + ET), reduce and quantise a uint8 RGB frame for SRM.
#[pyfunction]
#[pyo3(signature = (rgb, roi, invariant, window, exponential, scale))]
fn sky_front_end<'py>(
    py: Python<'py>,
    rgb: PyReadonlyArray3<'py, u8>,
    roi: Mask<'py>,
    invariant: Option<&str>,
    window: Option<usize>,
    exponential: bool,
    scale: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let inv = match invariant {
        None => None,
        Some(name) => Some(Invariant::from_name(name).map_err(|e| to_py(py, e))?),
    };
    let p = FrontEndParams {
        invariant: inv,
        window,
        exponential,
        scale,
    };
    let v = rgb.as_array();
    let r = roi.as_ref().map(|m| m.as_array());
    let out = run(py, || core::front_end(v, r, &p))?;
    Ok(out.into_pyarray(py).into_any())
}

/// Labels of a reduced image repeated back to (h, w).
#[pyfunction]
fn sky_upsample_labels<'py>(
    py: Python<'py>,
    labels: PyReadonlyArray2<'py, u32>,
    scale: usize,
    h: usize,
    w: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let l = labels.as_array();
    let out = run(py, || core::upsample_labels(l, scale, h, w))?;
    Ok(out.into_pyarray(py).into_any())
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sky_search, m)?)?;
    m.add_function(wrap_pyfunction!(sky_front_end, m)?)?;
    m.add_function(wrap_pyfunction!(sky_upsample_labels, m)?)?;
    Ok(())
}
