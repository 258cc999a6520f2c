//! Spatial pixel activity (algorithm sheet H.1) as one fused blur kernel.

use super::blur::{gaussian_kernel, sym_rows, sym_rows_into};
use super::pyramid::{assume_init_vec, uninit_vec};
use super::{geom, reflect, samples, wide, FusionSample};
use crate::parallel::for_each_dst_chunk;
use crate::{Error, Result};
use ndarray::{Array2, ArrayView2};

/// Parameters of [`activity_spatial`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActivityParams {
    /// Diffusion time N (≥ 0); the equivalent blur is σ = √(2N) pixels.
    pub n: f64,
    /// f = image · scale (1/255 for uint8 grey levels to [0, 1]).
    pub scale: f64,
    /// Kernel radius `floor(truncate · σ + 0.5)`, as in
    /// [`gaussian_kernel`](super::gaussian_kernel).
    pub truncate: f64,
}

impl Default for ActivityParams {
    fn default() -> Self {
        ActivityParams {
            n: 5.0,
            scale: 1.0 / 255.0,
            truncate: 4.0,
        }
    }
}

/// Spatial pixel activity `a = (G_σ ∗ f − f) / (2π)`, `f = image · scale`,
/// `σ = √(2N)`, of a grey `(H, W)` image (`u8` or `f32`).
///
/// This is the heat-diffusion activity of Kim & Kim,
/// `F⁻¹{F{f}·(exp(−N(u²+v²)) − 1)}/(2π)` with angular frequencies, computed
/// in the spatial domain with no-flux (half-sample symmetric) borders
/// instead of an FFT: negative on bright details, positive on dark ones.
/// Blur, subtraction and scaling are fused per output row, with no
/// intermediate image: the vertical pass (symmetric taps paired before the
/// multiply; `u8` rows converted to `f32` once per row chunk) makes one blurred row,
/// the horizontal pass filters it, then `(blur − f) · scale / 2π`. The
/// arithmetic is `f32` in a fixed order (independent of threads and vector
/// width). `N = 0` gives zeros.
///
/// # Errors
/// [`Error::Empty`] for no pixel, [`Error::Parameter`] for a negative or
/// non-finite `n` or `scale`, or a bad `truncate`.
///
/// ```
/// use chromaseg::fusion::{activity_spatial, ActivityParams};
/// let mut img = ndarray::Array2::<u8>::zeros((9, 9));
/// img[[4, 4]] = 255;
/// let a = activity_spatial(img.view(), &ActivityParams::default()).unwrap();
/// assert!(a[[4, 4]] < 0.0 && a[[0, 0]] >= 0.0);
/// ```
pub fn activity_spatial<T: FusionSample>(
    image: ArrayView2<'_, T>,
    params: &ActivityParams,
) -> Result<Array2<f32>> {
    let g = geom(image.shape(), "image")?;
    if !(params.n.is_finite() && params.n >= 0.0) {
        return Err(Error::param(
            "n",
            format!("must be finite and >= 0, got {}", params.n),
        ));
    }
    if !params.scale.is_finite() {
        return Err(Error::param(
            "scale",
            format!("must be finite, got {}", params.scale),
        ));
    }
    let k = gaussian_kernel((2.0 * params.n).sqrt(), params.truncate)?;
    let src = samples(&image);
    let factor = (params.scale / (2.0 * std::f64::consts::PI)) as f32;
    let out = if k.len() == 1 {
        vec![0.0f32; g.len()]
    } else {
        fused_rows(&src, g.h, g.w, &k, factor)
    };
    Array2::from_shape_vec((g.h, g.w), out).map_err(|e| Error::Unsupported(e.to_string()))
}

/// Every output row: vertical pass from the `2r + 1` (reflected) source
/// rows into a padded row, its reflected borders filled, the horizontal
/// pass, then `(· − f) · factor`.
fn fused_rows<T: FusionSample>(src: &[T], h: usize, w: usize, k: &[f32], factor: f32) -> Vec<f32> {
    let mut dst = uninit_vec(h * w);
    activity_into(src, h, w, k, factor, &mut dst);
    // SAFETY: `activity_into` writes every sample.
    unsafe { assume_init_vec(dst) }
}

/// The kernel of [`activity_spatial`] on unchecked inputs: `src` an
/// `h × w` plane, `k` the Gaussian taps (odd length ≥ 3), `factor` =
/// scale / 2π; every sample of `dst` (`h · w`) is written.
pub(crate) fn activity_into<T: FusionSample>(
    src: &[T],
    h: usize,
    w: usize,
    k: &[f32],
    factor: f32,
    dst: &mut [std::mem::MaybeUninit<f32>],
) {
    let r = k.len() / 2;
    for_each_dst_chunk(dst, w, w, |rows, out| {
        wide(
            #[inline(always)]
            || {
                let mut pad = vec![0.0f32; w + 2 * r];
                // u8 sources: the chunk's source rows (with the halo of r
                // rows) converted to f32 once, not once per tap.
                let (y0, y1) = (rows.start as isize - r as isize, rows.end as isize + r as isize);
                let conv: Vec<f32> = if T::IS_U8 {
                    let mut c = Vec::with_capacity((y1 - y0) as usize * w);
                    for yy in y0..y1 {
                        let sy = reflect(yy, h);
                        c.extend(src[sy * w..(sy + 1) * w].iter().map(|v| v.to_f32()));
                    }
                    c
                } else {
                    Vec::new()
                };
                let mut taps: Vec<&[f32]> = Vec::with_capacity(2 * r + 1);
                for (j, y) in rows.clone().enumerate() {
                    taps.clear();
                    if T::IS_U8 {
                        taps.extend((0..=2 * r).map(|t| &conv[(j + t) * w..(j + t + 1) * w]));
                    } else {
                        taps.extend((0..=2 * r).map(|t| {
                            let sy = reflect(y as isize + t as isize - r as isize, h);
                            T::as_f32(&src[sy * w..(sy + 1) * w]).unwrap_or(&[])
                        }));
                    }
                    sym_rows(&taps, k, &mut pad[r..r + w]);
                    for p in (0..r).chain(r + w..w + 2 * r) {
                        pad[p] = pad[r + reflect(p as isize - r as isize, w)];
                    }
                    let shifted: Vec<&[f32]> = (0..=2 * r).map(|t| &pad[t..t + w]).collect();
                    let o = sym_rows_into(&shifted, k, &mut out[j * w..(j + 1) * w]);
                    let s = &src[y * w..(y + 1) * w];
                    for (o, &s) in o.iter_mut().zip(s) {
                        *o = (*o - s.to_f32()) * factor;
                    }
                }
            },
        )
    });
}
