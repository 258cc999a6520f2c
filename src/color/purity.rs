//! Purity, saturation, luminance, the high-intensity mask and the HSI purity
//! display (Doignon, Nageotte, de Mathelin, eqs. 1–2 and Fig. 2).

use super::pixelwise::map_rgb;
use super::{check_dst, rgb_input};
use crate::error::{Error, Result};
use crate::sample::{Real, Sample};
use ndarray::{Array2, Array3, ArrayView3, ArrayViewMut2, ArrayViewMut3, Dimension};

/// Run `f` on a C-contiguous slice of `dst`, going through a temporary when
/// `dst` is not contiguous.
pub(crate) fn with_slice_mut<O: Copy + Default, D: Dimension>(
    dst: &mut ndarray::ArrayViewMut<'_, O, D>,
    f: impl FnOnce(&mut [O]),
) {
    if let Some(s) = dst.as_slice_mut() {
        f(s);
    } else {
        let mut tmp = ndarray::Array::<O, D>::default(dst.raw_dim());
        f(tmp.as_slice_mut().expect("fresh array is contiguous"));
        dst.assign(&tmp);
    }
}

/// Per-pixel map from an `(M, N, 3)` image to an `(M, N)` plane; `f`
/// receives the raw samples.
fn map_rgb_plane<T: Sample, O: Copy + Default + Send + Sync>(
    src: ArrayView3<'_, T>,
    mut dst: ArrayViewMut2<'_, O>,
    what: &'static str,
    f: impl Fn(T, T, T) -> O + Sync,
) -> Result<()> {
    let img = rgb_input(&src, what, 3)?;
    let (h, w, _) = img.dim();
    check_dst("dst", dst.shape(), &[h, w])?;
    let s = img.as_slice().expect("standard layout");
    with_slice_mut(&mut dst, |d| map_rgb(s, w, d, |r, g, b| [f(r, g, b)]));
    Ok(())
}

#[inline(always)]
fn min3<T: PartialOrd + Copy>(a: T, b: T, c: T) -> T {
    let m = if b < a { b } else { a };
    if c < m {
        c
    } else {
        m
    }
}

#[inline(always)]
fn max3<T: PartialOrd + Copy>(a: T, b: T, c: T) -> T {
    let m = if b > a { b } else { a };
    if c > m {
        c
    } else {
        m
    }
}

/// Colour purity S' = 1 − min(R, G, B) / max(R, G, B) (the grey-regions
/// paper's eq. 2), written into `dst` of shape `(M, N)`.
///
/// S' is 0 for achromatic pixels and 1 when a channel is zero; it is
/// invariant to intensity scaling. Black pixels (max = 0) give 0. Computed
/// as (max − min) / max in the output precision (within 1 ulp of the
/// correctly rounded value).
///
/// # Arguments
/// * `src` — `(M, N, 3)` RGB image.
/// * `dst` — `(M, N)` output in `[0, 1]`.
///
/// # Errors
/// [`Error::Channels`] unless `src` has 3 channels, [`Error::Empty`] for an
/// empty image, [`Error::Shape`] for a mismatched `dst`,
/// [`Error::OutOfRange`] / [`Error::NonFinite`] for bad float samples.
pub fn purity_into<T: Sample, O: Real>(src: ArrayView3<'_, T>, dst: ArrayViewMut2<'_, O>) -> Result<()> {
    // (max - min) / max, with max clamped away from 0 so that black gives
    // 0 without a branch (the loop then vectorises).
    map_rgb_plane(src, dst, "image", |r, g, b| {
        let mx = O::from_sample(max3(r, g, b));
        let mn = O::from_sample(min3(r, g, b));
        (mx - mn) / mx.max_of(O::MIN_POSITIVE)
    })
}

/// Allocating form of [`purity_into`].
///
/// ```
/// use ndarray::array;
/// let img = array![[[3u8, 6, 3], [3, 4, 5]]];
/// let p: ndarray::Array2<f64> = chromaseg::color::purity(img.view()).unwrap();
/// assert_eq!(p[[0, 0]], 0.5); // the paper's example: S' = 1/2
/// assert!((p[[0, 1]] - 0.4).abs() < 1e-12); // and 2/5
/// ```
///
/// # Errors
/// As [`purity_into`].
pub fn purity<T: Sample, O: Real>(src: ArrayView3<'_, T>) -> Result<Array2<O>> {
    let mut out = Array2::default((src.dim().0, src.dim().1));
    purity_into(src, out.view_mut())?;
    Ok(out)
}

/// HSI saturation S = 1 − 3·min(R, G, B) / (R + G + B) (the grey-regions
/// paper's eq. 1), written into `dst` of shape `(M, N)`. Black pixels give 0.
///
/// # Errors
/// As [`purity_into`].
pub fn saturation_into<T: Sample, O: Real>(src: ArrayView3<'_, T>, dst: ArrayViewMut2<'_, O>) -> Result<()> {
    let three = O::from_f64(3.0);
    map_rgb_plane(src, dst, "image", |r, g, b| {
        let sum = O::from_sample(r) + O::from_sample(g) + O::from_sample(b);
        (sum - three * O::from_sample(min3(r, g, b))) / sum.max_of(O::MIN_POSITIVE)
    })
}

/// Allocating form of [`saturation_into`].
///
/// ```
/// use ndarray::array;
/// let img = array![[[3u8, 6, 3]]];
/// let s: ndarray::Array2<f64> = chromaseg::color::saturation(img.view()).unwrap();
/// assert!((s[[0, 0]] - 0.25).abs() < 1e-12); // the paper's example: S = 1/4
/// ```
///
/// # Errors
/// As [`purity_into`].
pub fn saturation<T: Sample, O: Real>(src: ArrayView3<'_, T>) -> Result<Array2<O>> {
    let mut out = Array2::default((src.dim().0, src.dim().1));
    saturation_into(src, out.view_mut())?;
    Ok(out)
}

/// Luma Y = 0.299 R + 0.587 G + 0.114 B (ITU-R BT.601) on the unit scale
/// `[0, 1]`, written into `dst` of shape `(M, N)`.
///
/// # Errors
/// As [`purity_into`].
pub fn luminance_into<T: Sample, O: Real>(src: ArrayView3<'_, T>, dst: ArrayViewMut2<'_, O>) -> Result<()> {
    let (wr, wg, wb) = (
        O::from_f64(0.299 / T::FULL),
        O::from_f64(0.587 / T::FULL),
        O::from_f64(0.114 / T::FULL),
    );
    map_rgb_plane(src, dst, "image", |r, g, b| {
        wr * O::from_sample(r) + wg * O::from_sample(g) + wb * O::from_sample(b)
    })
}

/// Allocating form of [`luminance_into`].
///
/// ```
/// use ndarray::array;
/// let img = array![[[255u8, 255, 255], [255, 0, 0]]];
/// let y: ndarray::Array2<f64> = chromaseg::color::luminance(img.view()).unwrap();
/// assert!((y[[0, 0]] - 1.0).abs() < 1e-12);
/// assert!((y[[0, 1]] - 0.299).abs() < 1e-12);
/// ```
///
/// # Errors
/// As [`purity_into`].
pub fn luminance<T: Sample, O: Real>(src: ArrayView3<'_, T>) -> Result<Array2<O>> {
    let mut out = Array2::default((src.dim().0, src.dim().1));
    luminance_into(src, out.view_mut())?;
    Ok(out)
}

/// The brightness measure compared with the high-intensity threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IntensityMeasure {
    /// HSI intensity (R + G + B) / 3, as in Ikonomakis et al., whom the
    /// grey-regions paper follows (default).
    #[default]
    Intensity,
    /// HSV value max(R, G, B): flags a pixel as soon as one channel clips.
    Max,
    /// BT.601 luma 0.299 R + 0.587 G + 0.114 B.
    Luminance,
}

/// Pixels too bright for purity to mean anything: `measure > threshold ×
/// full scale` (strictly). The grey-regions paper labels pixels above 90 %
/// of full scale as meaningless (`threshold = 0.9`).
///
/// # Errors
/// [`Error::Parameter`] unless `0 ≤ threshold ≤ 1`; otherwise as
/// [`purity_into`].
pub fn high_intensity_mask_into<T: Sample>(
    src: ArrayView3<'_, T>,
    threshold: f64,
    measure: IntensityMeasure,
    dst: ArrayViewMut2<'_, bool>,
) -> Result<()> {
    if !(0.0..=1.0).contains(&threshold) {
        return Err(Error::param(
            "threshold",
            format!("must be a fraction of full scale in [0, 1], got {threshold}"),
        ));
    }
    let t = threshold * T::FULL;
    match measure {
        // Sums of up to three 16-bit samples are exact in f32, so integer
        // images compare in f32 (twice the SIMD lanes); floats use f64.
        IntensityMeasure::Intensity if T::INTEGER => {
            let t3 = (3.0 * t).floor() as f32; // integer sums: s > 3t iff s > floor(3t)
            map_rgb_plane(src, dst, "image", |r, g, b| {
                r.to_f32() + g.to_f32() + b.to_f32() > t3
            })
        }
        IntensityMeasure::Intensity => map_rgb_plane(src, dst, "image", |r, g, b| {
            r.to_f64() + g.to_f64() + b.to_f64() > 3.0 * t
        }),
        IntensityMeasure::Max => map_rgb_plane(src, dst, "image", |r, g, b| max3(r, g, b).to_f64() > t),
        IntensityMeasure::Luminance => map_rgb_plane(src, dst, "image", |r, g, b| {
            0.299 * r.to_f64() + 0.587 * g.to_f64() + 0.114 * b.to_f64() > t
        }),
    }
}

/// Allocating form of [`high_intensity_mask_into`].
///
/// ```
/// use ndarray::array;
/// use chromaseg::color::{high_intensity_mask, IntensityMeasure};
/// let img = array![[[250u8, 240, 235], [250, 20, 20]]];
/// let m = high_intensity_mask(img.view(), 0.9, IntensityMeasure::Intensity).unwrap();
/// assert_eq!(m, array![[true, false]]);
/// ```
///
/// # Errors
/// As [`high_intensity_mask_into`].
pub fn high_intensity_mask<T: Sample>(
    src: ArrayView3<'_, T>,
    threshold: f64,
    measure: IntensityMeasure,
) -> Result<Array2<bool>> {
    let mut out = Array2::default((src.dim().0, src.dim().1));
    high_intensity_mask_into(src, threshold, measure, out.view_mut())?;
    Ok(out)
}

/// The grey-regions paper's Fig. 2 display: the image converted to HSI, its
/// saturation S replaced by the purity S', and converted back to RGB.
///
/// For fixed hue H and intensity I the HSI inverse is affine in S
/// (every channel equals I + S·I·d(H)), so the round trip is computed
/// exactly as `C' = I + (S'/S)·(C − I)`; achromatic pixels (S = 0) are
/// unchanged. Since S' ≥ S, some colours leave the RGB cube: each channel is
/// clipped to `[0, full scale]` (which can shift the hue of those pixels).
/// Integer outputs are rounded half up.
///
/// # Errors
/// As [`purity_into`], and [`Error::Shape`] for a mismatched `dst`.
pub fn purity_display_into<T: Sample>(src: ArrayView3<'_, T>, mut dst: ArrayViewMut3<'_, T>) -> Result<()> {
    let img = rgb_input(&src, "image", 3)?;
    let (h, w, _) = img.dim();
    check_dst("dst", dst.shape(), &[h, w, 3])?;
    let s = img.as_slice().expect("standard layout");
    with_slice_mut(&mut dst, |d| {
        if T::INTEGER {
            map_rgb(s, w, d, display_int)
        } else {
            map_rgb(s, w, d, display_float)
        }
    });
    Ok(())
}

/// Exact form of the display for 8- and 16-bit samples, so that results
/// that are exactly halves round up as documented:
/// `C' = I + (S'/S)(C − I)` is `N / D` with `D = 3·max·(sum − 3·min)` and
/// `N = sum·max·(sum − 3·min) + (max − min)·sum·(3C − sum)`. Both are
/// integers below 2⁵³ for 16-bit samples, hence exact in `f64`, and
/// `⌊(2N + D) / 2D⌋` of a correctly rounded quotient of exact integers is
/// exact too (the quotient is never within 2⁻⁵³ of an integer unless it is
/// one). Written without branches so that it vectorises.
#[inline(always)]
fn display_int<T: Sample>(r: T, g: T, b: T) -> [T; 3] {
    let c = [r.to_f64(), g.to_f64(), b.to_f64()];
    let sum = c[0] + c[1] + c[2];
    let mn = c[0].min(c[1]).min(c[2]);
    let mx = c[0].max(c[1]).max(c[2]);
    let grey = mx == mn; // includes black
    let span = sum - 3.0 * mn;
    let d = 3.0 * mx * span;
    let d2 = if grey { 1.0 } else { 2.0 * d };
    let base = sum * mx * span;
    let mut o = [r, g, b];
    for ch in 0..3 {
        let n = base + (mx - mn) * sum * (3.0 * c[ch] - sum);
        let q = (2.0 * n + d) / d2;
        // Clamp first; truncation is then the floor of a non-negative value.
        let q = q.clamp(0.0, T::FULL);
        o[ch] = if grey { o[ch] } else { T::from_raw(q as u32) };
    }
    o
}

/// The display for float samples (unit scale, clipped).
#[inline(always)]
fn display_float<T: Sample>(r: T, g: T, b: T) -> [T; 3] {
    let (rf, gf, bf) = (r.to_unit(), g.to_unit(), b.to_unit());
    let sum = rf + gf + bf;
    let mn = rf.min(gf).min(bf);
    let mx = rf.max(gf).max(bf);
    if sum <= 0.0 || mx == mn {
        return [r, g, b];
    }
    let i = sum / 3.0;
    let k = (1.0 - mn / mx) / (1.0 - mn / i);
    [
        T::from_unit(i + k * (rf - i)),
        T::from_unit(i + k * (gf - i)),
        T::from_unit(i + k * (bf - i)),
    ]
}

/// Allocating form of [`purity_display_into`].
///
/// ```
/// use ndarray::array;
/// let img = array![[[128u8, 128, 128], [200, 100, 100]]];
/// let d = chromaseg::color::purity_display(img.view()).unwrap();
/// assert_eq!(d[[0, 0, 0]], 128); // grey stays grey
/// assert!(d[[0, 1, 0]] > 200 && d[[0, 1, 1]] < 100); // colour is purified
/// ```
///
/// # Errors
/// As [`purity_display_into`].
pub fn purity_display<T: Sample>(src: ArrayView3<'_, T>) -> Result<Array3<T>> {
    let mut out = Array3::default(src.raw_dim());
    purity_display_into(src, out.view_mut())?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{array, Array3};

    #[test]
    fn degenerate_pixels() {
        let img = array![[[0u8, 0, 0], [255, 255, 255], [255, 0, 0], [7, 7, 7]]];
        let p: Array2<f64> = purity(img.view()).unwrap();
        assert_eq!(p, array![[0.0, 0.0, 1.0, 0.0]]);
        let s: Array2<f64> = saturation(img.view()).unwrap();
        assert_eq!(s, array![[0.0, 0.0, 1.0, 0.0]]);
    }

    #[test]
    fn purity_dominates_saturation() {
        let img = Array3::from_shape_fn((16, 16, 3), |(y, x, c)| ((y * 37 + x * 11 + c * 101) % 256) as u8);
        let p: Array2<f64> = purity(img.view()).unwrap();
        let s: Array2<f64> = saturation(img.view()).unwrap();
        assert!(p.iter().zip(s.iter()).all(|(p, s)| p + 1e-12 >= *s));
    }

    #[test]
    fn float_and_u8_agree() {
        let img = Array3::from_shape_fn((5, 7, 3), |(y, x, c)| ((y * 53 + x * 29 + c * 71) % 256) as u8);
        let f = img.mapv(|v| v as f64 / 255.0);
        let a: Array2<f64> = purity(img.view()).unwrap();
        let b: Array2<f64> = purity(f.view()).unwrap();
        assert!(a.iter().zip(b.iter()).all(|(a, b)| (a - b).abs() < 1e-12));
    }

    #[test]
    fn errors_instead_of_panics() {
        let two = Array3::<u8>::zeros((4, 4, 2));
        assert!(matches!(
            purity::<u8, f32>(two.view()),
            Err(Error::Channels { got: 2, .. })
        ));
        let empty = Array3::<u8>::zeros((0, 4, 3));
        assert!(matches!(
            purity::<u8, f32>(empty.view()),
            Err(Error::Empty { .. })
        ));
        let bad = array![[[0.5f32, 1.5, 0.0]]];
        assert!(matches!(
            purity::<f32, f32>(bad.view()),
            Err(Error::OutOfRange { index: 1, .. })
        ));
        let nan = array![[[0.5f64, f64::NAN, 0.0]]];
        assert!(matches!(
            purity::<f64, f64>(nan.view()),
            Err(Error::NonFinite { .. })
        ));
        let img = Array3::<u8>::zeros((2, 2, 3));
        let mut wrong = Array2::<f32>::zeros((3, 2));
        assert!(matches!(
            purity_into(img.view(), wrong.view_mut()),
            Err(Error::Shape { .. })
        ));
        assert!(high_intensity_mask(img.view(), 1.5, IntensityMeasure::Max).is_err());
    }

    #[test]
    fn non_contiguous_views() {
        let img = Array3::from_shape_fn((6, 8, 3), |(y, x, c)| ((y * 13 + x * 7 + c * 91) % 256) as u8);
        let flipped = img.slice(ndarray::s![..;-1, ..;2, ..]);
        let a: Array2<f32> = purity(flipped).unwrap();
        let b: Array2<f32> = purity(flipped.to_owned().view()).unwrap();
        assert_eq!(a, b);
        let mut dst = Array2::<f32>::zeros((4, 6));
        purity_into(flipped, dst.view_mut().reversed_axes()).unwrap();
        assert_eq!(dst.t(), a);
    }
}
