//! Kernels of the sky / not-sky classifier (`chromaseg.sky`).
//!
//! * [`frontend`]: simplification, pyramid reduction and quantisation of a
//!   frame for SRM in one call (a table per channel for the default
//!   invariant), and the labels' way back to full size.
//! * [`search`]: the similarity search of a frame's region histograms
//!   against a learning database held as an inverted index (one posting
//!   list per histogram bin), with the MSRC and KNN decision rules. It
//!   replaces a dense `(R, B) × (B, N)` matrix product, which is memory-bound
//!   on the database and ran on numpy's BLAS threads.

pub mod frontend;
pub mod search;

pub use frontend::{front_end, upsample_labels, FrontEndParams};
pub use search::{classify, Decisions, Rule, SparseDatabase};
