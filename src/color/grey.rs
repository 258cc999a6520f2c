//! The grey-ness maps of the instrument pipeline in one pass: the 8-bit
//! feature that is thresholded (purity or scene chroma), and the
//! high-intensity and dark masks of the pixels whose feature means nothing.

use super::rgb_input;
use crate::error::{Error, Result};
use crate::sample::Sample;
use ndarray::{Array2, ArrayView3};
use rayon::prelude::*;

/// Rows per parallel task (a 640-pixel row is about 2 µs of work).
const ROWS_PER_TASK: usize = 16;

/// Which grey-ness measure [`grey_maps`] computes (low = grey).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GreyFeature {
    /// Purity S' = 1 − min/max on the 8-bit scale, rounded half up (the
    /// grey-regions paper's eq. 2). Black gives 0.
    Purity,
    /// chromaseg's scene chroma: the hexcone chroma vector
    /// c = (R − (G + B)/2, √3/2·(G − B)) on the 8-bit scale, projected on a
    /// unit direction u (the scene's dominant hue), clipped to [0, 128] and
    /// scaled to 0–255, rounded half up. `None` takes u from the mean chroma
    /// of the meaningful pixels (red when that mean is shorter than 1).
    SceneChroma(Option<(f64, f64)>),
}

/// Parameters of [`grey_maps`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GreyParams {
    /// The measure.
    pub feature: GreyFeature,
    /// High intensity: (R + G + B)/3 strictly above this fraction of full
    /// scale (the paper's 0.9), as [`crate::color::high_intensity_mask`] with
    /// the intensity measure.
    pub high_intensity: f64,
    /// Dark: max(R, G, B) strictly below this fraction of full scale; `None`
    /// disables the rule.
    pub dark_level: Option<f64>,
}

impl Default for GreyParams {
    fn default() -> Self {
        GreyParams {
            feature: GreyFeature::Purity,
            high_intensity: 0.9,
            dark_level: None,
        }
    }
}

/// The outputs of [`grey_maps`].
#[derive(Clone, Debug)]
pub struct GreyMaps {
    /// `(M, N)` 8-bit feature.
    pub feature: Array2<u8>,
    /// High-intensity pixels.
    pub high: Array2<bool>,
    /// Dark pixels (all false without a dark rule).
    pub dark: Array2<bool>,
    /// The chroma direction used (`(1, 0)` for purity).
    pub direction: (f64, f64),
}

const HALF_SQRT3: f64 = 0.866_025_403_784_438_6;

#[inline(always)]
fn max3(a: f64, b: f64, c: f64) -> f64 {
    a.max(b).max(c)
}

#[inline(always)]
fn min3(a: f64, b: f64, c: f64) -> f64 {
    a.min(b).min(c)
}

/// Compute the feature and the two masks of an `(M, N, 3)` RGB image.
///
/// For `u8` input the purity is computed exactly in integers:
/// ⌊(255·(max − min) + max/2) / max⌋ rounds 255·S' half up. Other dtypes
/// work in f64 on the 8-bit scale, ⌊v + 1/2⌋.
///
/// The scene direction (when not given) is the mean of c over the pixels
/// that are neither high-intensity nor dark, summed exactly in integers for
/// `u8` / `u16` and in f64 per fixed chunk of rows otherwise, so it does not
/// depend on the thread count.
///
/// ```
/// use chromaseg::color::{grey_maps, GreyFeature, GreyParams};
/// let img = ndarray::array![[[200u8, 100, 100], [90, 90, 90], [255, 250, 250]]];
/// let m = grey_maps(img.view(), &GreyParams::default()).unwrap();
/// assert_eq!(m.feature.as_slice().unwrap(), &[128, 0, 5]);
/// assert_eq!(m.high.as_slice().unwrap(), &[false, false, true]);
/// let p = GreyParams { feature: GreyFeature::SceneChroma(None), ..GreyParams::default() };
/// let s = grey_maps(img.view(), &p).unwrap();
/// assert_eq!(s.feature[[0, 0]], 199); // 100 * 255 / 128, rounded
/// ```
///
/// # Errors
/// [`Error::Channels`] unless 3 channels, [`Error::Empty`], bad float
/// samples, and [`Error::Parameter`] for fractions outside [0, 1] or a
/// non-finite direction.
pub fn grey_maps<T: Sample>(src: ArrayView3<'_, T>, params: &GreyParams) -> Result<GreyMaps> {
    if !(0.0..=1.0).contains(&params.high_intensity) {
        return Err(Error::param(
            "high_intensity",
            format!("must be a fraction in [0, 1], got {}", params.high_intensity),
        ));
    }
    if let Some(d) = params.dark_level {
        if !(0.0..=1.0).contains(&d) {
            return Err(Error::param(
                "dark_level",
                format!("must be a fraction in [0, 1], got {d}"),
            ));
        }
    }
    if let GreyFeature::SceneChroma(Some((a, b))) = params.feature {
        if !(a.is_finite() && b.is_finite()) || a.hypot(b) == 0.0 {
            return Err(Error::param(
                "direction",
                format!("must be a finite nonzero vector, got ({a}, {b})"),
            ));
        }
    }
    let img = rgb_input(&src, "image", 3)?;
    let (h, w, _) = img.dim();
    let s = img.as_slice().expect("standard layout");
    // Thresholds on the raw scale: integer sums compare exactly against the
    // floor, as the high-intensity kernel does.
    let t_high = params.high_intensity * T::FULL;
    let t3 = if T::INTEGER {
        (3.0 * t_high).floor()
    } else {
        3.0 * t_high
    };
    let t_dark = params.dark_level.map(|d| d * T::FULL);
    let classify = move |r: f64, g: f64, b: f64| -> (bool, bool) {
        let high = r + g + b > t3;
        let dark = match t_dark {
            Some(t) => max3(r, g, b) < t,
            None => false,
        };
        (high, dark)
    };
    let direction = match params.feature {
        GreyFeature::Purity => (1.0, 0.0),
        GreyFeature::SceneChroma(Some((a, b))) => {
            let n = a.hypot(b);
            (a / n, b / n)
        }
        GreyFeature::SceneChroma(None) => scene_direction::<T>(s, w, &classify),
    };
    let mut feature = Array2::<u8>::zeros((h, w));
    let mut high = Array2::<bool>::default((h, w));
    let mut dark = Array2::<bool>::default((h, w));
    let scale = 255.0 / T::FULL;
    let (u1, u2) = direction;
    let chroma_gain = 255.0 / 128.0;
    let feat = params.feature;
    let fs = feature.as_slice_mut().expect("fresh");
    let hs = high.as_slice_mut().expect("fresh");
    let ds = dark.as_slice_mut().expect("fresh");
    let rows = ROWS_PER_TASK * w.max(1);
    s.par_chunks(3 * rows)
        .zip(fs.par_chunks_mut(rows))
        .zip(hs.par_chunks_mut(rows).zip(ds.par_chunks_mut(rows)))
        .for_each(|((sc, fc), (hc, dc))| {
            for (i, p) in sc.chunks_exact(3).enumerate() {
                let (r, g, b) = (p[0].to_f64(), p[1].to_f64(), p[2].to_f64());
                let (hi, dk) = classify(r, g, b);
                hc[i] = hi;
                dc[i] = dk;
                fc[i] = match feat {
                    GreyFeature::Purity => {
                        if T::INTEGER && T::FULL == 255.0 {
                            let (r, g, b) = (p[0].index() as u32, p[1].index() as u32, p[2].index() as u32);
                            let mx = r.max(g).max(b);
                            let mn = r.min(g).min(b);
                            if mx == 0 {
                                0
                            } else {
                                ((255 * (mx - mn) * 2 + mx) / (2 * mx)) as u8
                            }
                        } else {
                            let mx = max3(r, g, b);
                            let mn = min3(r, g, b);
                            if mx <= 0.0 {
                                0
                            } else {
                                (255.0 * (mx - mn) / mx + 0.5).floor().clamp(0.0, 255.0) as u8
                            }
                        }
                    }
                    GreyFeature::SceneChroma(_) => {
                        let (r, g, b) = (r * scale, g * scale, b * scale);
                        let c1 = r - 0.5 * (g + b);
                        let c2 = HALF_SQRT3 * (g - b);
                        let v = (c1 * u1 + c2 * u2) * chroma_gain;
                        (v.clamp(0.0, 255.0) + 0.5).floor() as u8
                    }
                };
            }
        });
    Ok(GreyMaps {
        feature,
        high,
        dark,
        direction,
    })
}

/// Mean chroma direction of the meaningful pixels, exactly summed.
fn scene_direction<T: Sample>(
    s: &[T],
    w: usize,
    classify: &(impl Fn(f64, f64, f64) -> (bool, bool) + Sync),
) -> (f64, f64) {
    let rows = ROWS_PER_TASK * w.max(1);
    // (Σ (2R − G − B), Σ (G − B), count) per chunk; integer samples sum
    // exactly in i64 (|term| < 2^18 for u16, n < 2^40), floats in f64.
    let parts: Vec<(f64, f64, i64, i64, u64)> = s
        .par_chunks(3 * rows)
        .map(|sc| {
            let (mut fa, mut fb, mut ia, mut ib, mut n) = (0.0f64, 0.0f64, 0i64, 0i64, 0u64);
            for p in sc.chunks_exact(3) {
                let (r, g, b) = (p[0].to_f64(), p[1].to_f64(), p[2].to_f64());
                let (hi, dk) = classify(r, g, b);
                if hi || dk {
                    continue;
                }
                n += 1;
                if T::INTEGER {
                    let (r, g, b) = (p[0].index() as i64, p[1].index() as i64, p[2].index() as i64);
                    ia += 2 * r - g - b;
                    ib += g - b;
                } else {
                    fa += 2.0 * r - g - b;
                    fb += g - b;
                }
            }
            (fa, fb, ia, ib, n)
        })
        .collect();
    let (mut fa, mut fb, mut ia, mut ib, mut n) = (0.0f64, 0.0f64, 0i64, 0i64, 0u64);
    for (a, b, c, d, k) in parts {
        fa += a;
        fb += b;
        ia += c;
        ib += d;
        n += k;
    }
    if n == 0 {
        return (1.0, 0.0);
    }
    let scale = 255.0 / T::FULL;
    let (sa, sb) = if T::INTEGER {
        (ia as f64, ib as f64)
    } else {
        (fa, fb)
    };
    let m1 = 0.5 * sa / n as f64 * scale;
    let m2 = HALF_SQRT3 * sb / n as f64 * scale;
    let norm = m1.hypot(m2);
    if norm < 1.0 {
        (1.0, 0.0)
    } else {
        (m1 / norm, m2 / norm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;

    #[test]
    fn purity_u8_is_exactly_rounded() {
        let mut img = Array3::<u8>::zeros((1, 256 * 4, 3));
        let mut k = 0;
        for mx in [1u32, 7, 128, 255] {
            for mn in 0..256u32 {
                let mn = mn.min(mx);
                img[[0, k, 0]] = mx as u8;
                img[[0, k, 1]] = mn as u8;
                img[[0, k, 2]] = mx as u8;
                k += 1;
            }
        }
        let m = grey_maps(img.view(), &GreyParams::default()).unwrap();
        for k in 0..img.dim().1 {
            let mx = img[[0, k, 0]] as f64;
            let mn = img[[0, k, 1]] as f64;
            let exact = 255.0 * (mx - mn) / mx;
            // round half up of the rational value
            let want = (exact + 0.5).floor();
            assert_eq!(m.feature[[0, k]] as f64, want, "max {mx} min {mn}");
        }
    }

    #[test]
    fn direction_follows_the_scene_hue() {
        let mut img = Array3::<u8>::zeros((4, 4, 3));
        img.slice_mut(ndarray::s![.., .., 1]).fill(150); // green scene
        img.slice_mut(ndarray::s![.., .., 0]).fill(50);
        img.slice_mut(ndarray::s![.., .., 2]).fill(50);
        let p = GreyParams {
            feature: GreyFeature::SceneChroma(None),
            ..GreyParams::default()
        };
        let m = grey_maps(img.view(), &p).unwrap();
        let (a, b) = m.direction;
        assert!(
            (a - (-0.5)).abs() < 1e-12 && (b - HALF_SQRT3).abs() < 1e-12,
            "{a} {b}"
        );
        assert_eq!(m.feature[[0, 0]], 199); // |c| = 100 -> 100 * 255/128 rounded
    }

    #[test]
    fn bad_parameters_are_errors() {
        let img = Array3::<u8>::zeros((2, 2, 3));
        let p = GreyParams {
            high_intensity: 1.5,
            ..GreyParams::default()
        };
        assert!(grey_maps(img.view(), &p).is_err());
        let p = GreyParams {
            feature: GreyFeature::SceneChroma(Some((0.0, 0.0))),
            ..GreyParams::default()
        };
        assert!(grey_maps(img.view(), &p).is_err());
    }
}
