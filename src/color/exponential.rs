//! The exponential transform (El Merabet et al. 2017, eq. 1; sheet C).

use super::purity::with_slice_mut;
use super::{check_dst, mask_input};
use crate::error::{fmt_shape, Error, Result};
use crate::parallel::{for_each_row_chunk, map_indices, position_first, reduce_rows};
use crate::sample::Real;
use ndarray::{Array3, ArrayView2, ArrayView3, ArrayViewMut3};

/// Parameters of [`exponential_transform`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExpTransformParams {
    /// Lowest output value I'_min (default 0).
    pub out_min: f64,
    /// Highest output value I'_max (default 255, so that SRM sees g = 256
    /// levels).
    pub out_max: f64,
    /// Robust variant: take I_min and I_max as these percentiles (in percent,
    /// numpy's linear interpolation) of each channel's valid values and clip
    /// to them. `None` (default) uses the plain minimum and maximum.
    pub percentiles: Option<(f64, f64)>,
}

impl Default for ExpTransformParams {
    fn default() -> Self {
        ExpTransformParams {
            out_min: 0.0,
            out_max: 255.0,
            percentiles: None,
        }
    }
}

/// Percentile with numpy's default (linear) interpolation of a sorted slice.
fn percentile_sorted(v: &[f64], q: f64) -> f64 {
    let pos = q / 100.0 * (v.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = (lo + 1).min(v.len() - 1);
    let t = pos - lo as f64;
    v[lo] + (v[hi] - v[lo]) * t
}

/// Apply the exponential transform per channel:
/// `I' = exp(χ/ξ) − 1 + I'_min` with `χ = I − I_min` and
/// `ξ = (I_max − I_min) / ln(I'_max − I'_min + 1)`, where I_min and I_max are
/// the channel's extremes (or percentiles) over the valid pixels.
///
/// The map is convex and increasing: it compresses dark values and stretches
/// bright ones (the sky). A flat channel maps to I'_min. Pixels outside the
/// mask, and values beyond the percentiles, are clipped to the output range.
///
/// # Arguments
/// * `src` — `(M, N, C)` real-valued image (any C ≥ 1, any finite values).
/// * `mask` — optional `(M, N)` valid-pixel mask.
/// * `dst` — `(M, N, C)` output in `[I'_min, I'_max]`.
///
/// # Errors
/// [`Error::Parameter`] when `out_max ≤ out_min` or the percentiles are not
/// `0 ≤ lo < hi ≤ 100`; [`Error::NonFinite`] for NaN or infinite samples;
/// [`Error::Empty`], [`Error::Shape`], [`Error::EmptyMask`] as usual.
pub fn exponential_transform_into<T, O>(
    src: ArrayView3<'_, T>,
    mask: Option<ArrayView2<'_, bool>>,
    params: &ExpTransformParams,
    mut dst: ArrayViewMut3<'_, O>,
) -> Result<()>
where
    T: Copy + Send + Sync + Into<f64>,
    O: Real,
{
    let (lo_out, hi_out) = (params.out_min, params.out_max);
    if !(lo_out.is_finite() && hi_out.is_finite() && hi_out > lo_out) {
        return Err(Error::param(
            "out_range",
            format!("must be finite with max > min, got ({lo_out}, {hi_out})"),
        ));
    }
    if let Some((a, b)) = params.percentiles {
        if !(0.0..=100.0).contains(&a) || !(0.0..=100.0).contains(&b) || a >= b {
            return Err(Error::param(
                "percentiles",
                format!("must satisfy 0 <= low < high <= 100, got ({a}, {b})"),
            ));
        }
    }
    let (h, w, c) = src.dim();
    if h == 0 || w == 0 || c == 0 {
        return Err(Error::Empty {
            what: "image",
            shape: fmt_shape(src.shape()),
        });
    }
    check_dst("dst", dst.shape(), &[h, w, c])?;
    let img = src.as_standard_layout();
    let s = img.as_slice().expect("standard layout");
    let mask_cow = mask_input(mask.as_ref(), h, w)?;
    let m = mask_cow.as_ref().map(|c| c.as_slice().expect("standard layout"));
    let valid = |i: usize| m.is_none_or(|m| m[i]);

    // One pass: per-channel extremes over the valid pixels, and whether any
    // sample at all is non-finite (then located for the error message).
    let (ext_min, ext_max, finite) = reduce_rows(
        h,
        w,
        (vec![f64::INFINITY; c], vec![f64::NEG_INFINITY; c], true),
        |rows| {
            let block = &s[rows.start * w * c..rows.end * w * c];
            let mrow = m.map(|m| &m[rows.start * w..rows.end * w]);
            match c {
                1 => extremes::<T, 1>(block, mrow),
                2 => extremes::<T, 2>(block, mrow),
                3 => extremes::<T, 3>(block, mrow),
                4 => extremes::<T, 4>(block, mrow),
                _ => extremes_dyn(block, c, mrow),
            }
        },
        |(a0, a1, af), (b0, b1, bf)| {
            (
                a0.iter().zip(&b0).map(|(x, y)| x.min(*y)).collect(),
                a1.iter().zip(&b1).map(|(x, y)| x.max(*y)).collect(),
                af && bf,
            )
        },
    );
    if !finite {
        let index = position_first(s, |v| !Into::<f64>::into(*v).is_finite()).unwrap_or(0);
        return Err(Error::NonFinite {
            what: "image",
            value: s[index].into(),
            index,
        });
    }

    let (mins, maxs): (Vec<f64>, Vec<f64>) = match params.percentiles {
        None => (ext_min, ext_max),
        Some((qa, qb)) => map_indices(c, |ch| {
            let mut v: Vec<f64> = (0..h * w)
                .filter(|&i| valid(i))
                .map(|i| s[i * c + ch].into())
                .collect();
            v.sort_unstable_by(f64::total_cmp);
            (percentile_sorted(&v, qa), percentile_sorted(&v, qb))
        })
        .into_iter()
        .unzip(),
    };
    let log_range = (hi_out - lo_out + 1.0).ln();
    let slopes: Vec<f64> = mins
        .iter()
        .zip(&maxs)
        .map(|(mn, mx)| if mx > mn { log_range / (mx - mn) } else { 0.0 })
        .collect();
    // Blocks of BLOCK pixels are de-interleaved channel by channel into
    // contiguous lanes, so that the transform (with its vectorisable f32
    // exponential) runs SIMD-wide; a flat channel has slope 0 and so maps to
    // I'_min.
    let p: Vec<[O; 3]> = (0..c)
        .map(|ch| {
            [
                O::from_f64(mins[ch]),
                O::from_f64(maxs[ch]),
                O::from_f64(slopes[ch]),
            ]
        })
        .collect();
    let (lo, hi) = (O::from_f64(lo_out), O::from_f64(hi_out));
    with_slice_mut(&mut dst, |d| {
        for_each_row_chunk(s, c * w, d, c * w, w, |_, sc, dc| {
            #[cfg(target_arch = "x86_64")]
            {
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2 (checked just above).
                    unsafe { et_rows_avx2(sc, dc, &p, lo, hi) };
                    return;
                }
            }
            et_rows(sc, dc, &p, lo, hi);
        })
    });
    Ok(())
}

const BLOCK: usize = 16;

/// Per-channel extremes of the valid pixels of a block of `C`-channel
/// pixels, and whether every sample is finite. Branch-free: an invalid
/// pixel contributes (+inf, -inf).
fn extremes<T: Copy + Into<f64>, const C: usize>(
    block: &[T],
    mask: Option<&[bool]>,
) -> (Vec<f64>, Vec<f64>, bool) {
    let mut mn = [f64::INFINITY; C];
    let mut mx = [f64::NEG_INFINITY; C];
    let mut finite = true;
    match mask {
        None => {
            for px in block.chunks_exact(C) {
                for ch in 0..C {
                    let v: f64 = px[ch].into();
                    finite &= v.is_finite();
                    mn[ch] = mn[ch].min(v);
                    mx[ch] = mx[ch].max(v);
                }
            }
        }
        Some(m) => {
            for (px, &ok) in block.chunks_exact(C).zip(m) {
                for ch in 0..C {
                    let v: f64 = px[ch].into();
                    finite &= v.is_finite();
                    let (lo, hi) = if ok {
                        (v, v)
                    } else {
                        (f64::INFINITY, f64::NEG_INFINITY)
                    };
                    mn[ch] = mn[ch].min(lo);
                    mx[ch] = mx[ch].max(hi);
                }
            }
        }
    }
    (mn.to_vec(), mx.to_vec(), finite)
}

/// [`extremes`] for any channel count.
fn extremes_dyn<T: Copy + Into<f64>>(
    block: &[T],
    c: usize,
    mask: Option<&[bool]>,
) -> (Vec<f64>, Vec<f64>, bool) {
    let mut mn = vec![f64::INFINITY; c];
    let mut mx = vec![f64::NEG_INFINITY; c];
    let mut finite = true;
    for (j, px) in block.chunks_exact(c).enumerate() {
        let ok = mask.is_none_or(|m| m[j]);
        for ch in 0..c {
            let v: f64 = px[ch].into();
            finite &= v.is_finite();
            if ok {
                mn[ch] = mn[ch].min(v);
                mx[ch] = mx[ch].max(v);
            }
        }
    }
    (mn, mx, finite)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn et_rows_avx2<T: Copy + Into<f64>, O: Real>(sc: &[T], dc: &mut [O], p: &[[O; 3]], lo: O, hi: O) {
    et_rows(sc, dc, p, lo, hi)
}

/// The transform of one value; `pc = [I_min, I_max, slope]`.
#[inline(always)]
fn et_one<O: Real>(x: O, [mn, mx, sl]: [O; 3], lo: O, hi: O) -> O {
    (((x.max_of(mn).min_of(mx) - mn) * sl).exp() - O::ONE + lo)
        .max_of(lo)
        .min_of(hi)
}

/// The exponential transform of `f32` values whose channel extremes over the
/// valid pixels are `min`, `max`, into `[out_min, out_max]`: bit for bit the
/// value [`exponential_transform`] (`f32` in and out) gives a sample `x` of
/// that channel.
pub(crate) fn et_map_f32(x: &mut [f32], min: f64, max: f64, out_min: f64, out_max: f64) {
    // As `exponential_transform_into`: the slope in f64, then every
    // parameter rounded to the output type.
    let log_range = (out_max - out_min + 1.0).ln();
    let slope = if max > min { log_range / (max - min) } else { 0.0 };
    let pc = [min, max, slope].map(<f32 as Real>::from_f64);
    let (lo, hi) = (<f32 as Real>::from_f64(out_min), <f32 as Real>::from_f64(out_max));
    for v in x.iter_mut() {
        *v = et_one(*v, pc, lo, hi);
    }
}

/// The transform of whole rows; `p[ch] = [I_min, I_max, slope]`.
#[inline(always)]
fn et_rows<T: Copy + Into<f64>, O: Real>(sc: &[T], dc: &mut [O], p: &[[O; 3]], lo: O, hi: O) {
    let c = p.len();
    let et = |x: O, pc: [O; 3]| et_one(x, pc, lo, hi);
    let mut src_blocks = sc.chunks_exact(c * BLOCK);
    let mut dst_blocks = dc.chunks_exact_mut(c * BLOCK);
    for (sb, db) in src_blocks.by_ref().zip(dst_blocks.by_ref()) {
        for (ch, &pc) in p.iter().enumerate() {
            let mut lane = [O::ZERO; BLOCK];
            for k in 0..BLOCK {
                lane[k] = O::from_f64(sb[k * c + ch].into());
            }
            for v in lane.iter_mut() {
                *v = et(*v, pc);
            }
            for k in 0..BLOCK {
                db[k * c + ch] = lane[k];
            }
        }
    }
    let rest = src_blocks
        .remainder()
        .chunks_exact(c)
        .zip(dst_blocks.into_remainder().chunks_exact_mut(c));
    for (sp, dp) in rest {
        for ch in 0..c {
            dp[ch] = et(O::from_f64(sp[ch].into()), p[ch]);
        }
    }
}

/// Allocating form of [`exponential_transform_into`].
///
/// ```
/// use ndarray::array;
/// use chromaseg::color::{exponential_transform, ExpTransformParams};
/// let ramp = array![[[0.0f64], [0.5], [1.0]]];
/// let out: ndarray::Array3<f64> =
///     exponential_transform(ramp.view(), None, &ExpTransformParams::default()).unwrap();
/// assert_eq!(out[[0, 0, 0]], 0.0);
/// assert!((out[[0, 2, 0]] - 255.0).abs() < 1e-9);
/// assert!((out[[0, 1, 0]] - 15.0).abs() < 1e-9); // sqrt(256) - 1: convex
/// ```
///
/// # Errors
/// As [`exponential_transform_into`].
pub fn exponential_transform<T, O>(
    src: ArrayView3<'_, T>,
    mask: Option<ArrayView2<'_, bool>>,
    params: &ExpTransformParams,
) -> Result<Array3<O>>
where
    T: Copy + Send + Sync + Into<f64>,
    O: Real,
{
    let mut out = Array3::default(src.raw_dim());
    exponential_transform_into(src, mask, params, out.view_mut())?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_channel_gives_out_min() {
        let img = Array3::<f32>::from_elem((3, 3, 2), 0.25);
        let p = ExpTransformParams {
            out_min: 10.0,
            out_max: 20.0,
            percentiles: None,
        };
        let out: Array3<f64> = exponential_transform(img.view(), None, &p).unwrap();
        assert!(out.iter().all(|&v| v == 10.0));
    }

    #[test]
    fn rejects_bad_ranges() {
        let img = Array3::<f32>::zeros((2, 2, 1));
        let p = ExpTransformParams {
            out_min: 5.0,
            out_max: 5.0,
            percentiles: None,
        };
        assert!(exponential_transform::<f32, f64>(img.view(), None, &p).is_err());
        let p = ExpTransformParams {
            percentiles: Some((60.0, 40.0)),
            ..Default::default()
        };
        assert!(exponential_transform::<f32, f64>(img.view(), None, &p).is_err());
    }

    #[test]
    fn monotone() {
        let img = Array3::from_shape_fn((1, 50, 1), |(_, x, _)| (x as f64 * 0.37).sin());
        let out: Array3<f64> =
            exponential_transform(img.view(), None, &ExpTransformParams::default()).unwrap();
        for a in 0..50 {
            for b in 0..50 {
                if img[[0, a, 0]] < img[[0, b, 0]] {
                    assert!(out[[0, a, 0]] <= out[[0, b, 0]]);
                }
            }
        }
    }
}
