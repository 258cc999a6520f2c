//! The PyO3 binding layer: `chromaseg._core`.
//!
//! Thin by design. Each function extracts and validates its arguments while
//! attached to the interpreter, runs the Rust kernel detached (inside
//! chromaseg's own rayon pool, with panics caught), and hands the freshly
//! allocated result to numpy without a copy. The Python package
//! (`python/chromaseg/`) normalises dtypes, strides and `channel_axis` before
//! calling in here, so this layer sees C-contiguous arrays of a few dtypes.

use pyo3::prelude::*;

#[macro_use]
mod convert;
mod color;
mod edge;
mod errors;
mod exposure;
mod filter;
mod fusion;
mod geometry;
mod grow;
mod instrument;
mod io;
mod morphology;
mod region;
mod runtime;
mod sky;
mod texture;
mod texture_ext;

/// The native core of chromaseg.
#[pymodule(gil_used = false)]
#[pyo3(name = "_core")]
fn core_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    color::register(m)?;
    edge::register(m)?;
    io::register(m)?;
    region::register(m)?;
    filter::register(m)?;
    exposure::register(m)?;
    fusion::register(m)?;
    geometry::register(m)?;
    grow::register(m)?;
    instrument::register(m)?;
    morphology::register(m)?;
    runtime::register(m)?;
    sky::register(m)?;
    texture::register(m)?;
    texture_ext::register(m)?;
    Ok(())
}
