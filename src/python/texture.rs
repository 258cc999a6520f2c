//! Bindings for `chromaseg::texture` (the LBP family of code images).

use super::errors::to_py;
use super::runtime::run;
use crate::texture::{
    self as core, Border, CodeImage, CsLbpParams, IltpParams, Lbp3dParams, LbpMethod, LbpParams, LqpParams,
    LtpMapping, LtpParams, OcLbpParams, Sampling,
};
use crate::Error;
use numpy::{IntoPyArray, PyReadonlyArray3};
use pyo3::prelude::*;

fn bad(py: Python<'_>, name: &'static str, expected: &str, got: &str) -> PyErr {
    to_py(
        py,
        Error::param(name, format!("expected {expected}, got {got:?}")),
    )
}

fn border(py: Python<'_>, mode: &str) -> PyResult<Border> {
    match mode {
        "nearest" => Ok(Border::Nearest),
        "constant" => Ok(Border::Constant),
        other => Err(bad(py, "mode", "'nearest' or 'constant'", other)),
    }
}

#[pyfunction]
#[pyo3(signature = (image, points, radius, method, sampling, mode))]
fn lbp<'py>(
    py: Python<'py>,
    image: PyReadonlyArray3<'py, u8>,
    points: usize,
    radius: f64,
    method: &str,
    sampling: &str,
    mode: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let method = match method {
        "default" => LbpMethod::Default,
        "ror" => LbpMethod::Ror,
        "uniform" => LbpMethod::Uniform,
        "nri_uniform" => LbpMethod::NriUniform,
        "u2" => LbpMethod::U2,
        other => {
            return Err(bad(
                py,
                "method",
                "'default', 'ror', 'uniform', 'nri_uniform' or 'u2'",
                other,
            ))
        }
    };
    let sampling = match sampling {
        "circular" => Sampling::Circular,
        "square" => Sampling::Square,
        other => return Err(bad(py, "sampling", "'circular' or 'square'", other)),
    };
    let p = LbpParams {
        points,
        radius,
        method,
        sampling,
        border: border(py, mode)?,
    };
    let v = image.as_array();
    Ok(match run(py, || core::lbp(v, &p))? {
        CodeImage::U8(a) => a.into_pyarray(py).into_any(),
        CodeImage::U16(a) => a.into_pyarray(py).into_any(),
    })
}

#[pyfunction]
#[pyo3(signature = (image, points, radius, threshold, mode))]
fn cs_lbp<'py>(
    py: Python<'py>,
    image: PyReadonlyArray3<'py, u8>,
    points: usize,
    radius: f64,
    threshold: f64,
    mode: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let p = CsLbpParams {
        points,
        radius,
        threshold,
        border: border(py, mode)?,
    };
    let v = image.as_array();
    Ok(run(py, || core::cs_lbp(v, &p))?.into_pyarray(py).into_any())
}

#[pyfunction]
#[pyo3(signature = (image, points, radius, mode))]
fn oc_lbp<'py>(
    py: Python<'py>,
    image: PyReadonlyArray3<'py, u8>,
    points: usize,
    radius: f64,
    mode: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let p = OcLbpParams {
        points,
        radius,
        border: border(py, mode)?,
    };
    let v = image.as_array();
    Ok(run(py, || core::oc_lbp(v, &p))?.into_pyarray(py).into_any())
}

#[pyfunction]
#[pyo3(signature = (image, threshold, mapping, mode))]
fn ltp<'py>(
    py: Python<'py>,
    image: PyReadonlyArray3<'py, u8>,
    threshold: f64,
    mapping: Option<&str>,
    mode: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let mapping = match mapping {
        None => LtpMapping::None,
        Some("u2") => LtpMapping::U2,
        Some(other) => return Err(bad(py, "mapping", "None or 'u2'", other)),
    };
    let p = LtpParams {
        threshold,
        mapping,
        border: border(py, mode)?,
    };
    let v = image.as_array();
    Ok(run(py, || core::ltp(v, &p))?.into_pyarray(py).into_any())
}

#[pyfunction]
#[pyo3(signature = (image, threshold, mode))]
fn iltp<'py>(
    py: Python<'py>,
    image: PyReadonlyArray3<'py, u8>,
    threshold: f64,
    mode: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let p = IltpParams {
        threshold,
        border: border(py, mode)?,
    };
    let v = image.as_array();
    Ok(run(py, || core::iltp(v, &p))?.into_pyarray(py).into_any())
}

#[pyfunction]
#[pyo3(signature = (image, t1, t2, mode))]
fn lqp<'py>(
    py: Python<'py>,
    image: PyReadonlyArray3<'py, u8>,
    t1: f64,
    t2: f64,
    mode: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let p = LqpParams {
        thresholds: (t1, t2),
        border: border(py, mode)?,
    };
    let v = image.as_array();
    Ok(run(py, || core::lqp(v, &p))?.into_pyarray(py).into_any())
}

#[pyfunction]
#[pyo3(signature = (image, step, mode))]
fn lbp3d<'py>(
    py: Python<'py>,
    image: PyReadonlyArray3<'py, u8>,
    step: u32,
    mode: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let p = Lbp3dParams {
        step,
        border: border(py, mode)?,
    };
    let v = image.as_array();
    Ok(run(py, || core::lbp3d(v, &p))?.into_pyarray(py).into_any())
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(lbp, m)?)?;
    m.add_function(wrap_pyfunction!(cs_lbp, m)?)?;
    m.add_function(wrap_pyfunction!(oc_lbp, m)?)?;
    m.add_function(wrap_pyfunction!(ltp, m)?)?;
    m.add_function(wrap_pyfunction!(iltp, m)?)?;
    m.add_function(wrap_pyfunction!(lqp, m)?)?;
    m.add_function(wrap_pyfunction!(lbp3d, m)?)?;
    Ok(())
}
