//! The grey-ness maps of the instrument pipeline in one pass: the 8-bit
//! feature that is thresholded (purity or scene chroma), and the
//! high-intensity and dark masks of the pixels whose feature means nothing.

use super::pixelwise::map_rgb;
use super::rgb_input;
use crate::error::{Error, Result};
use crate::parallel::reduce_rows;
use crate::sample::Sample;
use ndarray::{Array2, ArrayView3};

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
/// The purity is 255·S' rounded half up, exactly (f32 suffices for `u8`,
/// see `purity8`; other dtypes use f64). The scene chroma is rounded half
/// up from f32 (`u8`) or f64 arithmetic, so it may differ by 1 from an
/// exact evaluation at a rounding boundary.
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
        GreyFeature::SceneChroma(None) => scene_direction::<T>(s, h, w, &classify),
    };
    let mut feature = Array2::<u8>::zeros((h, w));
    let mut high = Array2::<bool>::default((h, w));
    let mut dark = Array2::<bool>::default((h, w));
    let fs = feature.as_slice_mut().expect("fresh");
    let hs = high.as_slice_mut().expect("fresh");
    let ds = dark.as_slice_mut().expect("fresh");
    // Three vectorised passes (the shared per-pixel engine) beat one scalar
    // pass that writes three planes.
    match params.feature {
        GreyFeature::Purity => map_rgb(s, w, fs, |r, g, b| [purity8(r, g, b)]),
        GreyFeature::SceneChroma(_) => {
            let (u1, u2) = direction;
            // c·u·255/128 on the 8-bit scale, folded into two weights on the
            // raw integers 2R − G − B and G − B
            let scale = (255.0 / T::FULL) * (255.0 / 128.0);
            let wa = (0.5 * u1 * scale) as f32;
            let wb = (HALF_SQRT3 * u2 * scale) as f32;
            let (wa64, wb64) = (0.5 * u1 * scale, HALF_SQRT3 * u2 * scale);
            map_rgb(s, w, fs, move |r, g, b| {
                if T::FULL == 255.0 {
                    let (r, g, b) = (r.to_f32(), g.to_f32(), b.to_f32());
                    let v = (2.0 * r - g - b) * wa + (g - b) * wb;
                    [(v.clamp(0.0, 255.0) + 0.5) as u8]
                } else {
                    let (r, g, b) = (r.to_f64(), g.to_f64(), b.to_f64());
                    let v = (2.0 * r - g - b) * wa64 + (g - b) * wb64;
                    [(v.clamp(0.0, 255.0) + 0.5) as u8]
                }
            })
        }
    }
    if T::INTEGER {
        let t3 = t3 as f32;
        map_rgb(s, w, hs, move |r, g, b| {
            [r.to_f32() + g.to_f32() + b.to_f32() > t3]
        });
    } else {
        map_rgb(s, w, hs, move |r, g, b| {
            [r.to_f64() + g.to_f64() + b.to_f64() > t3]
        });
    }
    if let Some(t) = t_dark {
        map_rgb(s, w, ds, move |r, g, b| {
            [max3(r.to_f64(), g.to_f64(), b.to_f64()) < t]
        });
    }
    Ok(GreyMaps {
        feature,
        high,
        dark,
        direction,
    })
}

/// 255·S' rounded half up. For 8-bit samples f32 is exact: the fraction of
/// 255·(max − min)/max is a multiple of 1/max, so it is at least 1/510 away
/// from ½ unless it is ½ exactly (then the division is exact), far more
/// than the f32 rounding error. Wider samples use f64.
#[inline(always)]
fn purity8<T: Sample>(r: T, g: T, b: T) -> u8 {
    if T::FULL == 255.0 {
        let (r, g, b) = (r.to_f32(), g.to_f32(), b.to_f32());
        let mx = r.max(g).max(b);
        let mn = r.min(g).min(b);
        let v = 255.0 * (mx - mn) / mx.max(f32::MIN_POSITIVE);
        (v + 0.5) as u8
    } else {
        let (r, g, b) = (r.to_f64(), g.to_f64(), b.to_f64());
        let mx = max3(r, g, b);
        let mn = min3(r, g, b);
        let v = 255.0 * (mx - mn) / mx.max(f64::MIN_POSITIVE);
        (v.min(255.0) + 0.5) as u8
    }
}

/// Mean chroma direction of the meaningful pixels, exactly summed.
fn scene_direction<T: Sample>(
    s: &[T],
    h: usize,
    w: usize,
    classify: &(impl Fn(f64, f64, f64) -> (bool, bool) + Sync),
) -> (f64, f64) {
    // (Σ (2R − G − B), Σ (G − B), count) per row chunk, combined in row
    // order; integer samples sum exactly in i64, floats in f64.
    type Acc = (f64, f64, i64, i64, u64);
    let (fa, fb, ia, ib, n) = reduce_rows(
        h,
        w,
        (0.0, 0.0, 0, 0, 0),
        |rows| {
            let mut acc: Acc = (0.0, 0.0, 0, 0, 0);
            for p in s[rows.start * 3 * w..rows.end * 3 * w].chunks_exact(3) {
                let (r, g, b) = (p[0].to_f64(), p[1].to_f64(), p[2].to_f64());
                let (hi, dk) = classify(r, g, b);
                if hi || dk {
                    continue;
                }
                acc.4 += 1;
                if T::INTEGER {
                    let (r, g, b) = (p[0].index() as i64, p[1].index() as i64, p[2].index() as i64);
                    acc.2 += 2 * r - g - b;
                    acc.3 += g - b;
                } else {
                    acc.0 += 2.0 * r - g - b;
                    acc.1 += g - b;
                }
            }
            acc
        },
        |a: Acc, b: Acc| (a.0 + b.0, a.1 + b.1, a.2 + b.2, a.3 + b.3, a.4 + b.4),
    );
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

/// Histogram of an 8-bit image over an optional mask: 256 counts.
///
/// Counted per row chunk with four interleaved counter sets (no
/// store-forwarding chains on runs of equal values), combined in row order.
///
/// ```
/// let img = ndarray::array![[0u8, 1, 1], [255, 1, 0]];
/// let m = ndarray::array![[true, true, false], [true, true, true]];
/// let h = chromaseg::color::masked_histogram(img.view(), Some(m.view())).unwrap();
/// assert_eq!((h[0], h[1], h[255]), (2, 2, 1));
/// ```
///
/// # Errors
/// [`Error::Shape`] when the mask does not match the image.
pub fn masked_histogram(
    image: ndarray::ArrayView2<'_, u8>,
    mask: Option<ndarray::ArrayView2<'_, bool>>,
) -> Result<Vec<u64>> {
    let (h, w) = image.dim();
    if let Some(m) = &mask {
        if m.dim() != (h, w) {
            return Err(Error::Shape {
                what: "mask",
                expected: format!("({h}, {w})"),
                got: format!("{:?}", m.dim()),
            });
        }
    }
    let img = image.as_standard_layout();
    let s = img.as_slice().expect("standard layout");
    let mstd = mask.map(|m| m.as_standard_layout().into_owned());
    let ms = mstd.as_ref().map(|m| m.as_slice().expect("standard layout"));
    let total = reduce_rows(
        h,
        w,
        vec![0u64; 256],
        |rows| {
            let mut c = [[0u32; 256]; 4];
            let px = &s[rows.start * w..rows.end * w];
            match ms {
                None => {
                    let mut it = px.chunks_exact(4);
                    for q in &mut it {
                        c[0][q[0] as usize] += 1;
                        c[1][q[1] as usize] += 1;
                        c[2][q[2] as usize] += 1;
                        c[3][q[3] as usize] += 1;
                    }
                    for &v in it.remainder() {
                        c[0][v as usize] += 1;
                    }
                }
                Some(m) => {
                    let mk = &m[rows.start * w..rows.end * w];
                    for (i, (&v, &k)) in px.iter().zip(mk).enumerate() {
                        c[i & 3][v as usize] += k as u32;
                    }
                }
            }
            (0..256)
                .map(|b| (c[0][b] + c[1][b] + c[2][b] + c[3][b]) as u64)
                .collect::<Vec<u64>>()
        },
        |mut a, b| {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
            a
        },
    );
    Ok(total)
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
