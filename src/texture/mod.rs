//! Texture code images (sheet D): local derivative patterns, local phase
//! quantisation and Unser's sum and difference codes.
//!
//! Every kernel takes an `(rows, cols, channels)` `u8` view and returns a
//! full-size code image `(rows, cols, channels · K)`, channel-major: plane
//! `c · K + k` is code `k` of channel `c`, ready for
//! [`crate::region::code_histograms`].

mod border;
mod ldp;
mod lpq;
mod sdh;

pub use border::PadMode;
pub use ldp::{ldp, LdpParams, LDP_PLANES};
pub use lpq::{lpq, lpq_covariance, lpq_filters, FreqEstimation, LpqFilters, LpqParams};
pub use sdh::{sdh, SdhCodes, SdhParams};
