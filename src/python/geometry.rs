//! Bindings for `chromaseg::geometry`.

use super::convert::Image3;
use super::errors::to_py;
use crate::geometry::{self as core, WarpBorder};
use crate::Error;
use numpy::IntoPyArray;
use pyo3::prelude::*;

/// The warped image, and the validity mask when asked for.
#[pyfunction]
#[pyo3(signature = (image, matrix, out_h, out_w, border, return_valid))]
fn warp_homography<'py>(
    py: Python<'py>,
    image: Image3<'py>,
    matrix: [[f64; 3]; 3],
    out_h: usize,
    out_w: usize,
    border: &str,
    return_valid: bool,
) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>)> {
    let border = match border {
        "constant" => WarpBorder::Constant,
        "replicate" => WarpBorder::Replicate,
        other => {
            return Err(to_py(
                py,
                Error::param(
                    "border",
                    format!("expected 'constant' or 'replicate', got {other:?}"),
                ),
            ))
        }
    };
    macro_rules! go {
        ($a:expr) => {{
            let v = $a.as_array();
            if return_valid {
                let (out, valid) = super::runtime::run(py, || {
                    core::warp_homography_valid(v, &matrix, out_h, out_w, border)
                })?;
                (
                    out.into_pyarray(py).into_any(),
                    Some(valid.into_pyarray(py).into_any()),
                )
            } else {
                let out =
                    super::runtime::run(py, || core::warp_homography(v, &matrix, out_h, out_w, border))?;
                (out.into_pyarray(py).into_any(), None)
            }
        }};
    }
    Ok(match image {
        Image3::U8(a) => go!(a),
        Image3::U16(a) => go!(a),
        Image3::F32(a) => go!(a),
        Image3::F64(a) => go!(a),
    })
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(warp_homography, m)?)?;
    Ok(())
}
