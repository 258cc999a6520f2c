//! Array extraction: the few dtypes the Python layer passes in.

use numpy::{PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;

/// Run `$body` (with `$v` bound to the image view) detached, whatever the
/// image's sample type; every arm must produce the same type.
macro_rules! on_image {
    ($py:expr, $image:expr, |$v:ident| $body:expr) => {
        on_image!(@arms $py, $image, $v, $body, |out| out)
    };
    // Each arm's result (an array of the sample type) handed to numpy.
    ($py:expr, $image:expr, |$v:ident| $body:expr, to_numpy) => {
        on_image!(@arms $py, $image, $v, $body, |out| numpy::IntoPyArray::into_pyarray(out, $py).into_any())
    };
    (@arms $py:expr, $image:expr, $v:ident, $body:expr, |$out:ident| $conv:expr) => {
        match $image {
            $crate::python::convert::Image3::U8(a) => {
                let $v = a.as_array();
                let $out = $crate::python::runtime::run($py, || $body)?;
                $conv
            }
            $crate::python::convert::Image3::U16(a) => {
                let $v = a.as_array();
                let $out = $crate::python::runtime::run($py, || $body)?;
                $conv
            }
            $crate::python::convert::Image3::F32(a) => {
                let $v = a.as_array();
                let $out = $crate::python::runtime::run($py, || $body)?;
                $conv
            }
            $crate::python::convert::Image3::F64(a) => {
                let $v = a.as_array();
                let $out = $crate::python::runtime::run($py, || $body)?;
                $conv
            }
        }
    };
}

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
