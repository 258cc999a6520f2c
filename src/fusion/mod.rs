//! Exposure-fusion kernels: separable Gaussian blur, spatial pixel
//! activity, median filtering, OpenCV-compatible image pyramids and
//! Laplacian pyramid blending (algorithm sheet, sections H.1 and H.2).
//!
//! Every kernel takes `(H, W)` or `(H, W, C)` channel-interleaved arrays
//! (any memory layout; non-standard layouts are copied once), works in
//! `f32`, runs in parallel over chunks of whole output rows (see
//! [`crate::parallel`]) and is bit-identical whatever the number of threads:
//! each output row is computed by one thread in a fixed order of operations.

mod activity;
mod blend;
mod blur;
mod median;
mod pyramid;

pub use activity::{activity_spatial, ActivityParams};
pub use blend::{laplacian_blend, max_levels, to_u8};
pub use blur::{gaussian_blur, gaussian_kernel, BlurParams};
pub use median::median_filter;
pub use pyramid::{pyr_down, pyr_up};

pub(crate) use activity::activity_into;
pub(crate) use blend::{blend_map, BlendScratch};
pub(crate) use median::median_into;
pub(crate) use pyramid::{down_geom, fill_vec, pyr_down_gen_into, pyr_down_into, pyr_up_into};

use crate::error::fmt_shape;
use crate::{Error, Result};
use ndarray::{ArrayView, Dimension};
use std::borrow::Cow;

/// Run `f`, compiled for AVX2 when the CPU has it. Results are the same
/// either way: only the vector width changes (no FMA contraction, the
/// order of every sum is fixed by the source).
#[inline(always)]
pub(crate) fn wide<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { wide_avx2(f) };
        }
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn wide_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// Sample types the fusion kernels read (converted to `f32` on load).
pub trait FusionSample: Copy + Send + Sync + 'static {
    /// Whether the type is `u8` (a lookup table may then apply).
    const IS_U8: bool;
    /// The sample as `f32` (exact for `u8`).
    fn to_f32(self) -> f32;
    /// The sample as a table index (`u8` only; 0 for floats).
    fn index(self) -> usize;
    /// `a.to_f32() + b.to_f32()`, bit for bit (for `u8` the sum is
    /// exact, so it is formed on integers and converted once).
    fn pair_f32(a: Self, b: Self) -> f32;
    /// The samples as `f32` without conversion (`None` unless `f32`).
    fn as_f32(s: &[Self]) -> Option<&[f32]>;
}

impl FusionSample for u8 {
    const IS_U8: bool = true;
    #[inline(always)]
    fn index(self) -> usize {
        self as usize
    }
    #[inline(always)]
    fn pair_f32(a: Self, b: Self) -> f32 {
        (a as i32 + b as i32) as f32
    }
    #[inline(always)]
    fn as_f32(_: &[Self]) -> Option<&[f32]> {
        None
    }
    #[inline(always)]
    fn to_f32(self) -> f32 {
        self as f32
    }
}

impl FusionSample for f32 {
    const IS_U8: bool = false;
    #[inline(always)]
    fn index(self) -> usize {
        0
    }
    #[inline(always)]
    fn pair_f32(a: Self, b: Self) -> f32 {
        a + b
    }
    #[inline(always)]
    fn as_f32(s: &[Self]) -> Option<&[f32]> {
        Some(s)
    }
    #[inline(always)]
    fn to_f32(self) -> f32 {
        self
    }
}

/// Image geometry: rows, columns, interleaved channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Geom {
    pub h: usize,
    pub w: usize,
    pub c: usize,
}

impl Geom {
    /// Samples per row.
    #[inline]
    pub fn row(&self) -> usize {
        self.w * self.c
    }
    /// Samples in the image.
    #[inline]
    pub fn len(&self) -> usize {
        self.h * self.w * self.c
    }
}

/// The geometry of a non-empty `(H, W)` or `(H, W, C)` array.
pub(crate) fn geom(shape: &[usize], what: &'static str) -> Result<Geom> {
    let g = match *shape {
        [h, w] => Geom { h, w, c: 1 },
        [h, w, c] => Geom { h, w, c },
        _ => {
            return Err(Error::Shape {
                what,
                expected: "(H, W) or (H, W, C)".into(),
                got: fmt_shape(shape),
            })
        }
    };
    if g.len() == 0 {
        return Err(Error::Empty {
            what,
            shape: fmt_shape(shape),
        });
    }
    Ok(g)
}

/// The samples of `v` in row-major order, borrowed when already standard.
pub(crate) fn samples<'a, T: Clone, D: Dimension>(v: &'a ArrayView<'_, T, D>) -> Cow<'a, [T]> {
    match v.as_slice() {
        Some(s) => Cow::Borrowed(s),
        None => Cow::Owned(v.iter().cloned().collect()),
    }
}

/// Half-sample symmetric index (`d c b a | a b c d`, scipy's "reflect"),
/// repeating with period `2n` for offsets beyond the image.
#[inline]
pub(crate) fn reflect(i: isize, n: usize) -> usize {
    let n = n as isize;
    let p = 2 * n;
    let m = i.rem_euclid(p);
    (if m >= n { p - 1 - m } else { m }) as usize
}

/// Whole-sample symmetric index (`c b | a b c`, OpenCV's BORDER_REFLECT_101),
/// repeating with period `2n − 2`; a length-1 axis maps everything to 0.
#[inline]
pub(crate) fn reflect101(i: isize, n: usize) -> usize {
    if n == 1 {
        return 0;
    }
    let n = n as isize;
    let p = 2 * n - 2;
    let m = i.rem_euclid(p);
    (if m >= n { p - m } else { m }) as usize
}

/// Replicated index (`a a | a b c`, scipy's "nearest").
#[inline]
pub(crate) fn clamp_index(i: isize, n: usize) -> usize {
    i.clamp(0, n as isize - 1) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn border_indices() {
        let r: Vec<usize> = (-5..8).map(|i| reflect(i, 3)).collect();
        assert_eq!(r, vec![1, 2, 2, 1, 0, 0, 1, 2, 2, 1, 0, 0, 1]);
        let r: Vec<usize> = (-4..7).map(|i| reflect101(i, 3)).collect();
        assert_eq!(r, vec![0, 1, 2, 1, 0, 1, 2, 1, 0, 1, 2]);
        assert_eq!(reflect101(-2, 2), 0);
        assert_eq!(reflect101(5, 1), 0);
        assert_eq!(reflect(-3, 1), 0);
        assert_eq!(clamp_index(-3, 4), 0);
        assert_eq!(clamp_index(9, 4), 3);
    }
}
