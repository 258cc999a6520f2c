//! Filters: Lee's sigma filter, binary morphology, block reductions.

mod block;
mod morphology;
mod sigma;

pub use block::{block_counts, opponent_blocks};
pub(crate) use morphology::open_then_dilate;
pub use morphology::{binary_dilation, binary_erosion, boundary_band, Footprint, MorphParams};
pub use sigma::{sigma_filter, SigmaFallback, SigmaParams};
