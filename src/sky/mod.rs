//! Kernels of the sky / not-sky classifier (`chromaseg.sky`).
//!
//! * [`search`]: the similarity search of a frame's region histograms
//!   against a learning database held as an inverted index (one posting
//!   list per histogram bin), with the MSRC and KNN decision rules. It
//!   replaces a dense `(R, B) × (B, N)` matrix product, which is memory-bound
//!   on the database and ran on numpy's BLAS threads.

pub mod search;

pub use search::{classify, Decisions, Rule, SparseDatabase};
