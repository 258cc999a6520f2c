//! The sky classifier's front end in one native call: simplification
//! (colour invariant + exponential transform), Gaussian-pyramid reduction
//! and quantisation to SRM's 256 levels.
//!
//! For the invariants that are a per-channel function of an 8-bit sample
//! given per-image statistics — the image itself (`None`) and the global
//! affine normalisation (the paper's choice) — the invariant and the
//! exponential transform collapse into one 256-entry table per channel,
//! built from the per-channel histograms of the valid pixels: the frame is
//! read once for the histograms and once through the table, instead of
//! being written and read back as two float images. The table holds, bit for
//! bit, what [`crate::color::invariant`] followed by
//! [`crate::color::exponential_transform`] (`f32`) give. Other invariants run
//! those two kernels. The reduction is [`crate::fusion::pyr_down`], the
//! quantisation [`crate::region::quantize`].

use crate::color::{exponential_transform, invariant, ExpTransformParams, Invariant, InvariantParams};
use crate::error::{fmt_shape, Error, Result};
use crate::parallel::{for_each_dst_chunk, reduce_rows};
use ndarray::{Array2, Array3, ArrayView2, ArrayView3};

/// Options of [`front_end`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrontEndParams {
    /// The colour invariant; `None` keeps the RGB values (as `f32`, 0–255).
    pub invariant: Option<Invariant>,
    /// Local window of the affine / A1A2A3 invariant (`None`: per image).
    pub window: Option<usize>,
    /// Apply the exponential transform onto `[0, 255]` after the invariant.
    pub exponential: bool,
    /// Pyramid reductions: 1 (none), 2 (one) or 4 (two).
    pub scale: usize,
}

/// Simplify, reduce and quantise an 8-bit RGB frame for SRM.
///
/// Returns the `(⌈H/s⌉, ⌈W/s⌉, K)` image of levels `0..=255` (K = 3, or 2
/// for the 2-channel invariants) that `chromaseg.sky.segment` hands to SRM:
/// with the exponential transform the levels quantise `[0, 255]`; without
/// it, the reduced image's own range (`[lo, lo + 1]` when flat).
///
/// # Errors
/// [`Error::Channels`] / [`Error::Empty`] for a bad frame, [`Error::Shape`]
/// for a mask of another size, [`Error::EmptyMask`] for an all-False mask,
/// [`Error::Parameter`] for a scale other than 1, 2, 4 and for invariant
/// parameters the invariant refuses.
///
/// # Examples
/// ```
/// use chromaseg::color::Invariant;
/// use chromaseg::sky::{front_end, FrontEndParams};
/// let mut img = ndarray::Array3::<u8>::zeros((4, 4, 3));
/// img.slice_mut(ndarray::s![.., 2.., ..]).fill(200);
/// let p = FrontEndParams { invariant: Some(Invariant::Affine), window: None, exponential: true, scale: 1 };
/// let q = front_end(img.view(), None, &p).unwrap();
/// assert_eq!((q[[0, 0, 0]], q[[0, 3, 0]]), (0, 255));
/// ```
pub fn front_end(
    rgb: ArrayView3<'_, u8>,
    roi: Option<ArrayView2<'_, bool>>,
    p: &FrontEndParams,
) -> Result<Array3<u16>> {
    let (h, w, c) = rgb.dim();
    if c != 3 {
        return Err(Error::Channels {
            what: "image",
            expected: "3".into(),
            got: c,
        });
    }
    if h == 0 || w == 0 {
        return Err(Error::Empty {
            what: "image",
            shape: fmt_shape(rgb.shape()),
        });
    }
    if ![1, 2, 4].contains(&p.scale) {
        return Err(Error::param(
            "scale",
            format!("expected 1, 2 or 4, got {}", p.scale),
        ));
    }
    if let Some(m) = &roi {
        if m.dim() != (h, w) {
            return Err(Error::Shape {
                what: "roi",
                expected: format!("({h}, {w}) to match the image"),
                got: fmt_shape(m.shape()),
            });
        }
    }
    let src = rgb.as_standard_layout();
    let mask = roi.as_ref().map(|m| m.as_standard_layout());
    let s = src.as_slice().expect("standard layout");
    let m = mask.as_ref().map(|m| m.as_slice().expect("standard layout"));
    if let Some(m) = m {
        if !m.iter().any(|&v| v) {
            return Err(Error::EmptyMask);
        }
    }
    let tabulated = match p.invariant {
        None => true,
        Some(Invariant::Affine) => p.window.is_none(),
        Some(_) => false,
    };
    let mut x: Array3<f32> = if tabulated {
        through_table(s, m, h, w, p)
    } else {
        let inv = p.invariant.expect("not tabulated");
        let params = InvariantParams {
            window: p.window,
            ..InvariantParams::default()
        };
        let v: Array3<f32> = invariant(src.view(), roi, inv, &params)?;
        if p.exponential {
            exponential_transform::<f32, f32>(v.view(), roi, &ExpTransformParams::default())?
        } else {
            v
        }
    };
    for _ in 0..[0, 1, 0, 2][p.scale - 1] {
        x = crate::fusion::pyr_down(x.view())?;
    }
    let (lo, hi) = if p.exponential {
        (0.0, 255.0)
    } else {
        let lo = x.iter().fold(f32::INFINITY, |a, &v| a.min(v)) as f64;
        let hi = x.iter().fold(f32::NEG_INFINITY, |a, &v| a.max(v)) as f64;
        (lo, if hi <= lo { lo + 1.0 } else { hi })
    };
    crate::region::quantize(x.view(), lo, hi, 256)
}

/// The tabulated invariant (+ exponential transform) of every pixel.
fn through_table(s: &[u8], m: Option<&[bool]>, h: usize, w: usize, p: &FrontEndParams) -> Array3<f32> {
    let hist = reduce_rows(
        h,
        w,
        vec![0u64; 3 * 256],
        |rows| {
            let mut acc = vec![0u64; 3 * 256];
            let (a, z) = (rows.start * w, rows.end * w);
            for (i, px) in (a..z).zip(s[3 * a..3 * z].chunks_exact(3)) {
                if m.is_none_or(|m| m[i]) {
                    acc[px[0] as usize] += 1;
                    acc[256 + px[1] as usize] += 1;
                    acc[512 + px[2] as usize] += 1;
                }
            }
            acc
        },
        |mut x, y| {
            x.iter_mut().zip(y).for_each(|(a, b)| *a += b);
            x
        },
    );
    let mut lut: [[f32; 256]; 3] = match p.invariant {
        Some(_) => crate::color::affine_lut_u8(&hist),
        None => std::array::from_fn(|_| std::array::from_fn(|v| v as f32)),
    };
    if p.exponential {
        for (c, t) in lut.iter_mut().enumerate() {
            let present = |v: &usize| hist[256 * c + v] > 0;
            let (mn, mx) = (0..256)
                .filter(present)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(t[v] as f64), b.max(t[v] as f64))
                });
            crate::color::et_map_f32(t, mn, mx, 0.0, 255.0);
        }
    }
    let mut out = vec![0f32; h * w * 3];
    for_each_dst_chunk(&mut out, 3 * w, w, |rows, d| {
        let src = &s[3 * rows.start * w..3 * rows.end * w];
        for (o, px) in d.chunks_exact_mut(3).zip(src.chunks_exact(3)) {
            o[0] = lut[0][px[0] as usize];
            o[1] = lut[1][px[1] as usize];
            o[2] = lut[2][px[2] as usize];
        }
    });
    Array3::from_shape_vec((h, w, 3), out).expect("h × w × 3")
}

/// Labels of a reduced image repeated back to `(h, w)`: pixel `(y, x)` takes
/// `labels[y / scale, x / scale]` (`chromaseg.sky.segment`'s up-sampling).
///
/// # Errors
/// [`Error::Shape`] unless `labels` is `(⌈h/scale⌉, ⌈w/scale⌉)`;
/// [`Error::Parameter`] for a scale of 0.
pub fn upsample_labels(labels: ArrayView2<'_, u32>, scale: usize, h: usize, w: usize) -> Result<Array2<u32>> {
    if scale == 0 {
        return Err(Error::param("scale", "expected >= 1"));
    }
    let (lh, lw) = labels.dim();
    if lh != h.div_ceil(scale) || lw != w.div_ceil(scale) {
        return Err(Error::Shape {
            what: "labels",
            expected: format!("({}, {})", h.div_ceil(scale), w.div_ceil(scale)),
            got: fmt_shape(labels.shape()),
        });
    }
    let mut out = vec![0u32; h * w];
    for_each_dst_chunk(&mut out, w, w, |rows, d| {
        for (y, row) in rows.zip(d.chunks_exact_mut(w)) {
            let src = labels.row(y / scale);
            for (x, o) in row.iter_mut().enumerate() {
                *o = src[x / scale];
            }
        }
    });
    Ok(Array2::from_shape_vec((h, w), out).expect("h × w"))
}
