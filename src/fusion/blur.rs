//! Separable Gaussian blur with scipy's "reflect" border.

use super::{geom, reflect, samples, wide, FusionSample, Geom};
use crate::parallel::for_each_dst_chunk;
use crate::{Error, Result};
use ndarray::{Array, ArrayView, Dimension};
use std::mem::MaybeUninit;

/// Parameters of [`gaussian_blur`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlurParams {
    /// Standard deviation in pixels (same on both axes); 0 copies.
    pub sigma: f64,
    /// The kernel radius is `floor(truncate · sigma + 0.5)` (scipy's rule).
    pub truncate: f64,
}

impl Default for BlurParams {
    fn default() -> Self {
        BlurParams {
            sigma: 1.0,
            truncate: 4.0,
        }
    }
}

/// The normalised sampled Gaussian `exp(−x²/2σ²)`, `x = −r..=r`, with
/// `r = floor(truncate · σ + 0.5)` as `scipy.ndimage.gaussian_filter`
/// computes it (weights in `f64`, normalised to sum 1, then rounded to
/// `f32`). `σ = 0` gives `[1.0]`.
///
/// ```
/// let k = chromaseg::fusion::gaussian_kernel(1.0, 4.0).unwrap();
/// assert_eq!(k.len(), 9);
/// assert!((k.iter().sum::<f32>() - 1.0).abs() < 1e-6);
/// ```
pub fn gaussian_kernel(sigma: f64, truncate: f64) -> Result<Vec<f32>> {
    if !(sigma.is_finite() && sigma >= 0.0) {
        return Err(Error::param(
            "sigma",
            format!("must be finite and >= 0, got {sigma}"),
        ));
    }
    if !(truncate.is_finite() && truncate > 0.0) {
        return Err(Error::param(
            "truncate",
            format!("must be finite and > 0, got {truncate}"),
        ));
    }
    if sigma == 0.0 {
        return Ok(vec![1.0]);
    }
    let rf = (truncate * sigma + 0.5).floor();
    if rf > 1.0e6 {
        return Err(Error::param(
            "sigma",
            format!(
                "truncate · sigma = {} gives a kernel radius above 10^6",
                truncate * sigma
            ),
        ));
    }
    let r = rf as isize;
    let w: Vec<f64> = (-r..=r)
        .map(|x| (-0.5 * (x as f64 / sigma).powi(2)).exp())
        .collect();
    let s: f64 = w.iter().sum();
    Ok(w.iter().map(|v| (v / s) as f32).collect())
}

/// Samples accumulated in registers per block of a row.
const BLK: usize = 128;

/// `out[i] = k[r]·c[i] + Σ_{d=1..r} k[r+d]·(lo_d[i] + hi_d[i])` for the
/// `2r + 1` input rows `taps` (`taps[r]` the centre), accumulated per
/// block of [`BLK`] samples in a fixed order (so the blocking changes no
/// result).
#[inline(always)]
pub(crate) fn sym_rows<T: FusionSample>(taps: &[&[T]], k: &[f32], out: &mut [f32]) {
    // SAFETY: `MaybeUninit<f32>` has the layout of `f32`, and
    // `sym_rows_into` only writes initialised values.
    let out = unsafe { &mut *(out as *mut [f32] as *mut [MaybeUninit<f32>]) };
    sym_rows_into(taps, k, out);
}

/// [`sym_rows`] into a possibly uninitialised row, every sample written;
/// returns it initialised.
#[inline(always)]
pub(crate) fn sym_rows_into<'o, T: FusionSample>(
    taps: &[&[T]],
    k: &[f32],
    out: &'o mut [MaybeUninit<f32>],
) -> &'o mut [f32] {
    let r = k.len() / 2;
    let n = out.len();
    let full = n / BLK * BLK;
    for base in (0..full).step_by(BLK) {
        let mut acc = [0.0f32; BLK];
        let c = &taps[r][base..base + BLK];
        for i in 0..BLK {
            acc[i] = k[r] * c[i].to_f32();
        }
        for d in 1..=r {
            let (a, b) = (&taps[r - d][base..base + BLK], &taps[r + d][base..base + BLK]);
            let kd = k[r + d];
            for i in 0..BLK {
                acc[i] += kd * T::pair_f32(a[i], b[i]);
            }
        }
        for (o, &v) in out[base..base + BLK].iter_mut().zip(&acc) {
            o.write(v);
        }
    }
    for i in full..n {
        let mut acc = k[r] * taps[r][i].to_f32();
        for d in 1..=r {
            acc += k[r + d] * T::pair_f32(taps[r - d][i], taps[r + d][i]);
        }
        out[i].write(acc);
    }
    // SAFETY: the blocks and the tail loop wrote out[0..n].
    unsafe { &mut *(out as *mut [MaybeUninit<f32>] as *mut [f32]) }
}

/// Separable symmetric convolution of `src` (geometry `g`) with the odd
/// kernel `k` on both axes, border half-sample symmetric. `post(y, src_row,
/// out_row)` runs on every finished output row.
///
/// Two parallel passes: each source row is converted to `f32` once,
/// padded and filtered horizontally into an intermediate image; then each
/// output row is the vertical filter of that image, finished by `post`.
pub(crate) fn separable<T, P>(src: &[T], g: Geom, k: &[f32], post: P) -> Vec<f32>
where
    T: FusionSample,
    P: Fn(usize, &[T], &mut [f32]) + Sync,
{
    let r = k.len() / 2;
    let (h, w, c) = (g.h, g.w, g.c);
    let row = g.row();
    let mut horiz = vec![0.0f32; g.len()];
    for_each_dst_chunk(&mut horiz, row, w, |rows, out| {
        wide(
            #[inline(always)]
            || {
                let mut pad = vec![0.0f32; (w + 2 * r) * c];
                for (j, y) in rows.enumerate() {
                    let s = &src[y * row..(y + 1) * row];
                    for (p, &v) in pad[r * c..(r + w) * c].iter_mut().zip(s) {
                        *p = v.to_f32();
                    }
                    for p in (0..r).chain(r + w..w + 2 * r) {
                        let sx = reflect(p as isize - r as isize, w);
                        pad.copy_within((r + sx) * c..(r + sx + 1) * c, p * c);
                    }
                    let shifted: Vec<&[f32]> = (0..=2 * r).map(|t| &pad[t * c..t * c + row]).collect();
                    sym_rows(&shifted, k, &mut out[j * row..(j + 1) * row]);
                }
            },
        )
    });
    let mut dst = vec![0.0f32; g.len()];
    for_each_dst_chunk(&mut dst, row, w, |rows, out| {
        wide(
            #[inline(always)]
            || {
                let mut taps: Vec<&[f32]> = Vec::with_capacity(2 * r + 1);
                for (j, y) in rows.enumerate() {
                    taps.clear();
                    taps.extend((0..=2 * r).map(|t| {
                        let sy = reflect(y as isize + t as isize - r as isize, h);
                        &horiz[sy * row..(sy + 1) * row]
                    }));
                    let o = &mut out[j * row..(j + 1) * row];
                    sym_rows(&taps, k, o);
                    post(y, &src[y * row..(y + 1) * row], o);
                }
            },
        )
    });
    dst
}

/// Gaussian blur of an `f32` image of shape `(H, W)` or `(H, W, C)`
/// (channels filtered independently), equal to
/// `scipy.ndimage.gaussian_filter(image, (σ, σ[, 0]), mode="reflect",
/// truncate=truncate)` to float rounding.
///
/// The kernel is [`gaussian_kernel`]; the border is half-sample symmetric
/// (`d c b a | a b c d`), repeated when the radius exceeds the image.
/// `σ = 0` returns a copy. Vertical then horizontal pass per output row,
/// in `f32`.
///
/// # Errors
/// [`Error::Shape`] for other dimensions, [`Error::Empty`] for no pixel,
/// [`Error::Parameter`] for a negative or non-finite `sigma` or a
/// non-positive `truncate`.
///
/// ```
/// use chromaseg::fusion::{gaussian_blur, BlurParams};
/// let img = ndarray::array![[0.0f32, 0.0, 0.0], [0.0, 9.0, 0.0], [0.0, 0.0, 0.0]];
/// let out = gaussian_blur(img.view(), &BlurParams { sigma: 1.0, truncate: 4.0 }).unwrap();
/// assert!((out.sum() - 9.0).abs() < 1e-4); // reflection keeps the mass
/// assert!(out[[1, 1]] > out[[0, 1]] && out[[0, 1]] > out[[0, 0]]);
/// ```
pub fn gaussian_blur<D: Dimension>(
    image: ArrayView<'_, f32, D>,
    params: &BlurParams,
) -> Result<Array<f32, D>> {
    let g = geom(image.shape(), "image")?;
    let k = gaussian_kernel(params.sigma, params.truncate)?;
    let src = samples(&image);
    let out = if k.len() == 1 {
        src.to_vec()
    } else {
        separable(&src, g, &k, |_, _, _| {})
    };
    Array::from_shape_vec(image.raw_dim(), out).map_err(|e| Error::Unsupported(e.to_string()))
}
