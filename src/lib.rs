//! # chromaseg
//!
//! Colour-image segmentation kernels for robot vision under hard lighting:
//! grey-region detection (surgical instruments), saturation detection and
//! exposure fusion (visual SLAM) and sky / not-sky region classification
//! (fisheye GNSS).
//!
//! This crate is the pure-Rust core. Every kernel works on [`ndarray`] views,
//! is parallelised with [`rayon`] over row chunks and returns a
//! [`Result`] instead of panicking on caller-controlled input.
//! The Python package `chromaseg` wraps it through the optional `python`
//! feature (the `python` module); nothing outside `src/python/` knows about
//! Python, so `cargo test` and `cargo bench` need no interpreter.
//!
//! ## Conventions
//! * Images are row-major `(rows, cols, channels)` arrays, channel-last,
//!   row 0 at the top.
//! * Sample types implement [`Sample`]: `u8` (0–255), `u16` (0–65535),
//!   `f32` and `f64` (0–1). Float inputs outside `[0, 1]` or non-finite are
//!   rejected with [`Error::OutOfRange`] / [`Error::NonFinite`].
//! * Float outputs implement [`Real`] (`f32` or `f64`); they never contain
//!   NaN or infinity: every ratio has a documented fallback.
//! * Results never depend on the number of threads: reductions are computed
//!   per fixed-size chunk and combined in a fixed order.
//!
//! ```
//! use ndarray::array;
//! let img = array![[[200u8, 100, 50], [90, 90, 90]]];
//! let p: ndarray::Array2<f32> = chromaseg::color::purity(img.view()).unwrap();
//! assert!((p[[0, 0]] - 0.75).abs() < 1e-6);
//! assert_eq!(p[[0, 1]], 0.0);
//! ```
#![deny(missing_docs)]
#![warn(clippy::all)]
// Channel loops `for c in 0..3` index several parallel arrays at once;
// iterator zips would hide the channel index that the formulas are written in.
#![allow(clippy::needless_range_loop)]

pub mod color;
pub mod edge;
pub mod error;
pub mod exposure;
pub mod filter;
pub mod fusion;
pub mod geometry;
pub mod instrument;
pub mod io;
pub mod parallel;
pub mod region;
mod sample;
pub mod sky;
pub mod texture;

#[cfg(feature = "python")]
mod python;

pub use error::{Error, Result};
pub use sample::{Real, Sample};
