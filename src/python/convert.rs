//! Array extraction: the few dtypes the Python layer passes in.

use numpy::{PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;

/// A 3-D colour image of one of the accepted sample types.
#[derive(FromPyObject)]
pub(crate) enum Image3<'py> {
    /// uint8, 0–255.
    U8(PyReadonlyArray3<'py, u8>),
    /// uint16, 0–65535.
    U16(PyReadonlyArray3<'py, u16>),
    /// float32, 0–1.
    F32(PyReadonlyArray3<'py, f32>),
    /// float64, 0–1.
    F64(PyReadonlyArray3<'py, f64>),
}

/// A 3-D real-valued image (exponential transform input).
#[derive(FromPyObject)]
pub(crate) enum Real3<'py> {
    /// float32.
    F32(PyReadonlyArray3<'py, f32>),
    /// float64.
    F64(PyReadonlyArray3<'py, f64>),
}

/// An optional boolean mask.
pub(crate) type Mask<'py> = Option<PyReadonlyArray2<'py, bool>>;
