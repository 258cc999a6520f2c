//! Geometric transforms: the perspective (homography) warp.

mod warp;

pub use warp::{invert_homography, warp_homography, warp_homography_valid, WarpBorder, WarpSample};
