//! Exhaustive mapping from [`crate::Error`] to Python exceptions.
//!
//! The exception classes live in `chromaseg.errors` (Python), so that they
//! can inherit from both `ChromasegError` and the matching built-in
//! (`ValueError`, `TypeError`, `OSError`).

use crate::Error;
use pyo3::exceptions::{PyFileNotFoundError, PyIsADirectoryError, PyOSError, PyPermissionError};
use pyo3::prelude::*;

/// Build an instance of `chromaseg.errors.<class>` carrying `message`.
pub(crate) fn chromaseg_error(py: Python<'_>, class: &str, message: String) -> PyErr {
    match py.import("chromaseg.errors").and_then(|m| m.getattr(class)) {
        Ok(cls) => match cls.call1((message.clone(),)) {
            Ok(inst) => PyErr::from_value(inst),
            Err(e) => e,
        },
        // The package is always importable when the extension is; fall back
        // to a plain ValueError rather than masking the original problem.
        Err(_) => pyo3::exceptions::PyValueError::new_err(message),
    }
}

/// Convert a core error into the matching Python exception.
pub(crate) fn to_py(py: Python<'_>, e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::Shape { .. }
        | Error::Channels { .. }
        | Error::Empty { .. }
        | Error::Parameter { .. }
        | Error::OutOfRange { .. }
        | Error::NonFinite { .. }
        | Error::EmptyMask
        | Error::LabelOverflow(_)
        | Error::Unsupported(_) => chromaseg_error(py, "InvalidInputError", msg),
        Error::Decode { .. } => chromaseg_error(py, "DecodeError", msg),
        Error::TooLarge { .. } => chromaseg_error(py, "ImageTooLargeError", msg),
        Error::Encode { .. } => chromaseg_error(py, "EncodeError", msg),
        Error::Io { kind, .. } => match kind {
            std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(msg),
            std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(msg),
            std::io::ErrorKind::IsADirectory => PyIsADirectoryError::new_err(msg),
            _ => PyOSError::new_err(msg),
        },
    }
}
