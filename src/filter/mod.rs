//! Filters: Lee's sigma filter, binary morphology.

mod morphology;
mod sigma;

pub use morphology::{binary_dilation, binary_erosion, boundary_band, Footprint, MorphParams};
pub use sigma::{sigma_filter, SigmaFallback, SigmaParams};
