//! Spatial pixel activity (algorithm sheet H.1) as one fused blur kernel.

use super::blur::{gaussian_kernel, separable};
use super::{geom, samples, FusionSample};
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
/// Blur, subtraction and scaling are fused per output row (no
/// intermediate image); the arithmetic is `f32`. `N = 0` gives zeros.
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
        separable(&src, g, &k, |_, s, o| {
            for (o, &s) in o.iter_mut().zip(s) {
                *o = (*o - s.to_f32()) * factor;
            }
        })
    };
    Array2::from_shape_vec((g.h, g.w), out).map_err(|e| Error::Unsupported(e.to_string()))
}
