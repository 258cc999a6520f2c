//! Bindings for `chromaseg::io`.

use super::runtime::run;
use crate::io::{self as core, Decoded};
use numpy::{IntoPyArray, PyReadonlyArray3};
use pyo3::prelude::*;
use std::path::PathBuf;

/// Decode an image file into a `(M, N, C)` array as stored; `max_pixels`
/// 0 means no pixel limit.
#[pyfunction]
#[pyo3(signature = (path, max_pixels = core::ReadLimits::DEFAULT_MAX_PIXELS))]
fn imread<'py>(py: Python<'py>, path: PathBuf, max_pixels: u64) -> PyResult<Bound<'py, PyAny>> {
    let limits = core::ReadLimits {
        max_pixels: (max_pixels > 0).then_some(max_pixels),
        ..core::ReadLimits::default()
    };
    let decoded = run(py, || core::read_image_with(&path, &limits))?;
    Ok(match decoded {
        Decoded::U8(a) => a.into_pyarray(py).into_any(),
        Decoded::U16(a) => a.into_pyarray(py).into_any(),
        Decoded::F32(a) => a.into_pyarray(py).into_any(),
    })
}

/// An 8- or 16-bit image to encode.
#[derive(FromPyObject)]
enum PngImage<'py> {
    U8(PyReadonlyArray3<'py, u8>),
    U16(PyReadonlyArray3<'py, u16>),
}

/// Encode a `(M, N, C)` uint8/uint16 array as PNG.
#[pyfunction]
fn imwrite_png(py: Python<'_>, path: PathBuf, image: PngImage<'_>) -> PyResult<()> {
    match image {
        PngImage::U8(a) => {
            let v = a.as_array();
            run(py, || core::write_png(&path, v))
        }
        PngImage::U16(a) => {
            let v = a.as_array();
            run(py, || core::write_png(&path, v))
        }
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(imread, m)?)?;
    m.add_function(wrap_pyfunction!(imwrite_png, m)?)?;
    Ok(())
}
