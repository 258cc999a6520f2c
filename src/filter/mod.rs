//! Filters: Lee's sigma filter.

mod sigma;

pub use sigma::{sigma_filter, SigmaFallback, SigmaParams};
