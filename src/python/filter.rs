//! Bindings for `chromaseg::filter`.

use super::convert::Image3;
use super::errors::to_py;
use crate::filter::{self as core, SigmaFallback, SigmaParams};
use crate::Error;
use pyo3::prelude::*;

#[pyfunction]
#[pyo3(signature = (image, half_window, sigma, range_factor, min_fraction, min_count, fallback, iterations))]
#[allow(clippy::too_many_arguments)]
fn sigma_filter<'py>(
    py: Python<'py>,
    image: Image3<'py>,
    half_window: usize,
    sigma: f64,
    range_factor: f64,
    min_fraction: f64,
    min_count: Option<usize>,
    fallback: &str,
    iterations: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let fallback = match fallback {
        "keep" => SigmaFallback::Keep,
        "neighbour_mean" => SigmaFallback::NeighbourMean,
        other => {
            return Err(to_py(
                py,
                Error::param(
                    "fallback",
                    format!("expected 'keep' or 'neighbour_mean', got {other:?}"),
                ),
            ))
        }
    };
    let p = SigmaParams {
        half_window,
        sigma,
        range_factor,
        min_fraction,
        min_count,
        fallback,
        iterations,
    };
    Ok(on_image!(py, image, |v| core::sigma_filter(v, &p), to_numpy))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sigma_filter, m)?)?;
    Ok(())
}
