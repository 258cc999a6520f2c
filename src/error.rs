//! The crate's error type.
//!
//! One enum, a variant per failure a caller can cause. The Python layer maps
//! every variant to a specific exception class (see `chromaseg.errors`).

use thiserror::Error as ThisError;

/// Everything that can go wrong in a chromaseg kernel.
#[non_exhaustive]
#[derive(Debug, Clone, PartialEq, ThisError)]
pub enum Error {
    /// An array had the wrong shape (dimensions or extent).
    #[error("{what}: expected shape {expected}, got {got}")]
    Shape {
        /// Which argument.
        what: &'static str,
        /// What was expected, in words (e.g. "(M, N, 3)").
        expected: String,
        /// What was given.
        got: String,
    },
    /// An image had the wrong number of channels.
    #[error("{what}: expected {expected} channel(s), got {got}")]
    Channels {
        /// Which argument.
        what: &'static str,
        /// Expected channel count, in words ("3", "1 or 3").
        expected: String,
        /// Given channel count.
        got: usize,
    },
    /// An image had no pixels.
    #[error("{what}: the image is empty (shape {shape})")]
    Empty {
        /// Which argument.
        what: &'static str,
        /// The shape that was given.
        shape: String,
    },
    /// A parameter was outside its valid range.
    #[error("parameter `{name}`: {message}")]
    Parameter {
        /// Parameter name as the user spells it.
        name: &'static str,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A float sample was outside the documented `[0, 1]` range.
    #[error("{what}: float samples must lie in [0, 1]; found {value} at flat index {index}")]
    OutOfRange {
        /// Which argument.
        what: &'static str,
        /// The first offending value.
        value: f64,
        /// Its index in the flattened (C-order) array.
        index: usize,
    },
    /// A float sample was NaN or infinite.
    #[error("{what}: samples must be finite; found {value} at flat index {index}")]
    NonFinite {
        /// Which argument.
        what: &'static str,
        /// The first offending value.
        value: f64,
        /// Its index in the flattened (C-order) array.
        index: usize,
    },
    /// A valid-pixel mask selected no pixel at all.
    #[error("mask: no pixel is valid (the mask is all False), so per-image statistics are undefined")]
    EmptyMask,
    /// A label count exceeded what the label type can hold.
    #[error("label overflow: {0}")]
    LabelOverflow(String),
    /// An operation is not supported for this input (format, dtype, ...).
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// A file could not be decoded as an image.
    #[error("cannot decode {path}: {message}")]
    Decode {
        /// The file (or `<memory>`).
        path: String,
        /// The decoder's message.
        message: String,
    },
    /// A file declares more pixels or bytes than the reading limits allow.
    #[error("cannot decode {path}: too large: {message}")]
    TooLarge {
        /// The file.
        path: String,
        /// What was declared and what the limit is.
        message: String,
    },
    /// An image could not be encoded or written.
    #[error("cannot encode {path}: {message}")]
    Encode {
        /// The file.
        path: String,
        /// The encoder's message.
        message: String,
    },
    /// An operating-system I/O error (file not found, permission denied, ...).
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What happened.
        kind: std::io::ErrorKind,
        /// The OS message.
        message: String,
    },
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Shorthand for [`Error::Parameter`].
    pub fn param(name: &'static str, message: impl Into<String>) -> Self {
        Error::Parameter {
            name,
            message: message.into(),
        }
    }
}

/// Format an array shape as `(a, b, c)`.
pub(crate) fn fmt_shape(shape: &[usize]) -> String {
    let parts: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    if parts.len() == 1 {
        format!("({},)", parts[0])
    } else {
        format!("({})", parts.join(", "))
    }
}
