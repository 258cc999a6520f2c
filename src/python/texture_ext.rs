//! Bindings for the LDP, LPQ and SDH kernels of `chromaseg::texture`.

use super::errors::to_py;
use super::runtime::run;
use crate::texture::{self as core, Border, FreqEstimation, LdpParams, LpqParams, SdhCodes, SdhParams};
use crate::Error;
use ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;

fn pad_mode(mode: &str) -> crate::Result<Border> {
    match mode {
        "nearest" => Ok(Border::Nearest),
        "constant" => Ok(Border::Constant),
        other => Err(Error::param(
            "mode",
            format!("expected 'nearest' or 'constant', got {other:?}"),
        )),
    }
}

fn freq(name: &str) -> crate::Result<FreqEstimation> {
    match name {
        "uniform" => Ok(FreqEstimation::Uniform),
        "gaussian" => Ok(FreqEstimation::Gaussian),
        "derivative" => Ok(FreqEstimation::Derivative),
        other => Err(Error::param(
            "freq_estimation",
            format!("expected 'uniform', 'gaussian' or 'derivative', got {other:?}"),
        )),
    }
}

#[pyfunction]
#[pyo3(signature = (image, mode, strict))]
fn ldp<'py>(
    py: Python<'py>,
    image: PyReadonlyArray3<'py, u8>,
    mode: &str,
    strict: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let p = LdpParams {
        mode: pad_mode(mode).map_err(|e| to_py(py, e))?,
        strict,
    };
    let v = image.as_array();
    let out = run(py, || core::ldp(v, &p))?;
    Ok(out.into_pyarray(py).into_any())
}

#[pyfunction]
#[pyo3(signature = (window, rho, freq_estimation))]
fn lpq_covariance<'py>(
    py: Python<'py>,
    window: usize,
    rho: f64,
    freq_estimation: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let f = freq(freq_estimation).map_err(|e| to_py(py, e))?;
    let d = core::lpq_covariance(window, rho, f).map_err(|e| to_py(py, e))?;
    let a = Array2::from_shape_fn((8, 8), |(i, j)| d[i][j]);
    Ok(a.into_pyarray(py).into_any())
}

#[pyfunction]
#[pyo3(signature = (image, window, freq_estimation, whitening, mode))]
fn lpq<'py>(
    py: Python<'py>,
    image: PyReadonlyArray3<'py, u8>,
    window: usize,
    freq_estimation: &str,
    whitening: Option<PyReadonlyArray2<'py, f64>>,
    mode: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let parse = || -> crate::Result<LpqParams> {
        let whitening = match &whitening {
            None => None,
            Some(m) => {
                let m = m.as_array();
                if m.dim() != (8, 8) {
                    return Err(Error::Shape {
                        what: "whitening",
                        expected: "(8, 8)".into(),
                        got: format!("{:?}", m.dim()),
                    });
                }
                let mut v = [[0.0; 8]; 8];
                for i in 0..8 {
                    for j in 0..8 {
                        v[i][j] = m[[i, j]];
                    }
                }
                Some(v)
            }
        };
        Ok(LpqParams {
            window,
            freq_estimation: freq(freq_estimation)?,
            whitening,
            mode: pad_mode(mode)?,
        })
    };
    let p = parse().map_err(|e| to_py(py, e))?;
    let v = image.as_array();
    let out = run(py, || core::lpq(v, &p))?;
    Ok(out.into_pyarray(py).into_any())
}

#[pyfunction]
#[pyo3(signature = (image, displacements, levels, mode))]
fn sdh<'py>(
    py: Python<'py>,
    image: PyReadonlyArray3<'py, u8>,
    displacements: Vec<(isize, isize)>,
    levels: u32,
    mode: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let p = SdhParams {
        displacements,
        levels,
        mode: pad_mode(mode).map_err(|e| to_py(py, e))?,
    };
    let v = image.as_array();
    Ok(match run(py, || core::sdh(v, &p))? {
        SdhCodes::U8(a) => a.into_pyarray(py).into_any(),
        SdhCodes::U16(a) => a.into_pyarray(py).into_any(),
    })
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(ldp, m)?)?;
    m.add_function(wrap_pyfunction!(lpq, m)?)?;
    m.add_function(wrap_pyfunction!(lpq_covariance, m)?)?;
    m.add_function(wrap_pyfunction!(sdh, m)?)?;
    Ok(())
}
