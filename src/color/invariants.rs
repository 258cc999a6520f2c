//! The 21 colorimetric invariants of El Merabet et al. (2017), Table 1.
//!
//! Definitions, fallbacks and scopes follow the algorithm sheet (section B).
//! All invariants are computed on the 8-bit scale (R, G, B in `[0, 255]`),
//! whatever the sample type, so a `u8` image and its float equivalent give
//! the same values. Per-image statistics (means, deviations, maxima, ranks)
//! are taken over the valid pixels of an optional mask; pixels outside the
//! mask are transformed with the statistics of the valid ones.

use super::pixelwise::map_rgb;
use super::purity::with_slice_mut;
use super::{check_dst, mask_input, rgb_input};
use crate::error::{Error, Result};
use crate::parallel::{
    for_each_chunk_mut, for_each_dst_chunk, for_each_row_chunk, map_chunks_mut, map_indices, reduce_rows,
    rows_per_task,
};
use crate::sample::{Real, Sample};
use ndarray::{Array3, ArrayView2, ArrayView3, ArrayViewMut3};

/// One of the 21 colorimetric invariants, named by its Table 1 acronym.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Invariant {
    /// Affine normalisation (C − μ)/σ per channel, per image or local window.
    Affine,
    /// Greyworld normalisation C / μ(C).
    Greyworld,
    /// RGB-rank: the per-channel empirical CDF #{q : C(q) ≤ C(p)} / N.
    RgbRank,
    /// Colour constant colour indexing: 4-neighbour Laplacian of ln(C + offset).
    Ccci,
    /// MaxRGB (white patch) C / max(C).
    MaxRgb,
    /// Chromaticity (intensity normalisation) C / (R + G + B).
    Chromaticity,
    /// Comprehensive colour normalisation (Finlayson, Schiele, Crowley 1998).
    Comprehensive,
    /// c1c2c3 angles (Gevers & Smeulders).
    C1C2C3,
    /// m1m2m3: gradient magnitude of the log channel ratios.
    M1M2M3,
    /// l1l2l3 (Gevers & Smeulders).
    L1L2L3,
    /// l4l5l6: the L1 analogue of l1l2l3 (provisional candidate).
    L4L5L6,
    /// c4c5c6: c1c2c3 of the greyworld-normalised image (chromaseg's definition).
    C4C5C6,
    /// CrCgCb: colour differences from BT.601 luma (provisional candidate).
    CrCgCb,
    /// m4m5m6: signed horizontal log cross-ratios (chromaseg's definition).
    M4M5M6,
    /// A1A2A3: 2-D chromaticity angles of the affine-normalised image
    /// (chromaseg's definition).
    A1A2A3,
    /// Standard L2 normalisation C / ‖(R, G, B)‖.
    L2,
    /// Maximum-intensity normalisation C / max(R, G, B).
    MIntensity,
    /// HSL (double hexcone), channels (H, S, L) in `[0, 1]`.
    Hsl,
    /// CrCb of full-range BT.601 YCbCr (JPEG), two channels (Cr, Cb).
    CrCb,
    /// Opponent colours o1 = (R − G)/√2, o2 = (R + G − 2B)/√6, two channels.
    O1O2,
    /// Reduced coordinates: global per-channel z-score (provisional candidate).
    RedCoord,
}

impl Invariant {
    /// All 21 invariants in the order of the paper's Table 1.
    pub const ALL: [Invariant; 21] = [
        Invariant::Affine,
        Invariant::Greyworld,
        Invariant::RgbRank,
        Invariant::Ccci,
        Invariant::MaxRgb,
        Invariant::Chromaticity,
        Invariant::Comprehensive,
        Invariant::C1C2C3,
        Invariant::M1M2M3,
        Invariant::L1L2L3,
        Invariant::L4L5L6,
        Invariant::C4C5C6,
        Invariant::CrCgCb,
        Invariant::M4M5M6,
        Invariant::A1A2A3,
        Invariant::L2,
        Invariant::MIntensity,
        Invariant::Hsl,
        Invariant::CrCb,
        Invariant::O1O2,
        Invariant::RedCoord,
    ];

    /// The invariant's name (lower-case Table 1 acronym).
    pub fn name(self) -> &'static str {
        match self {
            Invariant::Affine => "affine",
            Invariant::Greyworld => "greyworld",
            Invariant::RgbRank => "rgb_rank",
            Invariant::Ccci => "ccci",
            Invariant::MaxRgb => "maxrgb",
            Invariant::Chromaticity => "chromaticity",
            Invariant::Comprehensive => "comprehensive",
            Invariant::C1C2C3 => "c1c2c3",
            Invariant::M1M2M3 => "m1m2m3",
            Invariant::L1L2L3 => "l1l2l3",
            Invariant::L4L5L6 => "l4l5l6",
            Invariant::C4C5C6 => "c4c5c6",
            Invariant::CrCgCb => "crcgcb",
            Invariant::M4M5M6 => "m4m5m6",
            Invariant::A1A2A3 => "a1a2a3",
            Invariant::L2 => "l2",
            Invariant::MIntensity => "mintensity",
            Invariant::Hsl => "hsl",
            Invariant::CrCb => "crcb",
            Invariant::O1O2 => "o1o2",
            Invariant::RedCoord => "redcoord",
        }
    }

    /// Look an invariant up by [`name`](Invariant::name) (case-insensitive).
    ///
    /// # Errors
    /// [`Error::Parameter`] naming the valid choices for an unknown name.
    pub fn from_name(name: &str) -> Result<Self> {
        let lower = name.to_ascii_lowercase();
        Invariant::ALL
            .iter()
            .copied()
            .find(|i| i.name() == lower)
            .ok_or_else(|| {
                let names: Vec<&str> = Invariant::ALL.iter().map(|i| i.name()).collect();
                Error::param(
                    "name",
                    format!("unknown invariant {name:?}; expected one of {}", names.join(", ")),
                )
            })
    }

    /// Number of output channels (2 for CrCb and o1o2, 3 otherwise).
    pub fn channels(self) -> usize {
        match self {
            Invariant::CrCb | Invariant::O1O2 => 2,
            _ => 3,
        }
    }
}

/// Which comprehensive colour normalisation to compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ComprehensiveMethod {
    /// The iterative form of Finlayson, Schiele and Crowley (1998): alternate
    /// per-pixel and per-channel normalisation until convergence (default).
    #[default]
    Iterative,
    /// The non-iterative log-domain form (Finlayson & Xu 2002) as in
    /// Kovesi's `logcolournormalization.m`, on the unit scale.
    Log,
}

/// Parameters of [`invariant`]; `Default` gives the sheet's defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InvariantParams {
    /// Affine normalisation (and A1A2A3) window: `None` for per-image
    /// statistics (default), `Some(2r + 1)` for a local odd-sized window,
    /// clipped at the image border and restricted to valid pixels.
    pub window: Option<usize>,
    /// Offset added before logarithms (CCCI, m1m2m3, m4m5m6), on the 8-bit
    /// scale; must be > 0. Default 1.
    pub offset: f64,
    /// Comprehensive normalisation: stop when the largest change of any value
    /// is below this (default 1e-7).
    pub tolerance: f64,
    /// Comprehensive normalisation: maximum iterations (default 50).
    pub max_iter: usize,
    /// Comprehensive normalisation method (default iterative).
    pub comprehensive: ComprehensiveMethod,
}

impl Default for InvariantParams {
    fn default() -> Self {
        InvariantParams {
            window: None,
            offset: 1.0,
            tolerance: 1e-7,
            max_iter: 50,
            comprehensive: ComprehensiveMethod::Iterative,
        }
    }
}

impl InvariantParams {
    fn validate(&self) -> Result<()> {
        if let Some(w) = self.window {
            if w == 0 || w % 2 == 0 {
                return Err(Error::param(
                    "window",
                    format!("must be a positive odd size (2r + 1), got {w}"),
                ));
            }
        }
        if !(self.offset.is_finite() && self.offset > 0.0) {
            return Err(Error::param(
                "offset",
                format!("must be a finite number > 0, got {}", self.offset),
            ));
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(Error::param(
                "tolerance",
                format!("must be a finite number > 0, got {}", self.tolerance),
            ));
        }
        if self.max_iter == 0 {
            return Err(Error::param("max_iter", "must be at least 1"));
        }
        Ok(())
    }
}

const FRAC_1_SQRT_3: f64 = 0.577_350_269_189_625_8;

/// Per-channel statistics over the valid pixels.
#[derive(Debug, Clone, Copy)]
struct Stats {
    mean: [f64; 3],
    std: [f64; 3],
    max: [f64; 3],
}

/// Per-channel mean, population standard deviation and maximum over the
/// valid pixels of an `(h, w, 3)` 8-bit-scale source given by `get`.
fn channel_stats<F>(h: usize, w: usize, mask: Option<&[bool]>, get: F) -> Stats
where
    F: Fn(usize) -> [f64; 3] + Sync,
{
    let valid = |i: usize| mask.is_none_or(|m| m[i]);
    let (n, sum, max) = reduce_rows(
        h,
        w,
        (0usize, [0.0f64; 3], [f64::NEG_INFINITY; 3]),
        |rows| {
            let mut acc = (0usize, [0.0f64; 3], [f64::NEG_INFINITY; 3]);
            for i in rows.start * w..rows.end * w {
                if valid(i) {
                    let v = get(i);
                    acc.0 += 1;
                    for c in 0..3 {
                        acc.1[c] += v[c];
                        acc.2[c] = acc.2[c].max(v[c]);
                    }
                }
            }
            acc
        },
        |a, b| {
            (
                a.0 + b.0,
                [a.1[0] + b.1[0], a.1[1] + b.1[1], a.1[2] + b.1[2]],
                [a.2[0].max(b.2[0]), a.2[1].max(b.2[1]), a.2[2].max(b.2[2])],
            )
        },
    );
    let nf = n.max(1) as f64;
    let mean = [sum[0] / nf, sum[1] / nf, sum[2] / nf];
    let ss = masked_sum3(h, w, mask, |i| {
        let v = get(i);
        [0, 1, 2].map(|c| (v[c] - mean[c]) * (v[c] - mean[c]))
    });
    let std = [(ss[0] / nf).sqrt(), (ss[1] / nf).sqrt(), (ss[2] / nf).sqrt()];
    Stats { mean, std, max }
}

/// Per-channel sums of `get(i)` over the valid pixels, in a fixed order.
fn masked_sum3(
    h: usize,
    w: usize,
    mask: Option<&[bool]>,
    get: impl Fn(usize) -> [f64; 3] + Sync,
) -> [f64; 3] {
    reduce_rows(
        h,
        w,
        [0.0f64; 3],
        |rows| {
            let mut acc = [0.0f64; 3];
            for i in rows.start * w..rows.end * w {
                if mask.is_none_or(|m| m[i]) {
                    let v = get(i);
                    for c in 0..3 {
                        acc[c] += v[c];
                    }
                }
            }
            acc
        },
        |a, b| [a[0] + b[0], a[1] + b[1], a[2] + b[2]],
    )
}

/// [`channel_stats`] of the image itself. 8-bit images take one pass of
/// per-task 256-bin histograms and exact integer sums; other types the
/// two-pass floating-point form.
fn sample_stats<T: Sample>(
    s: &[T],
    h: usize,
    w: usize,
    m: Option<&[bool]>,
    px: &(impl Fn(usize) -> [f64; 3] + Sync),
) -> Stats {
    if !(T::INTEGER && T::FULL == 255.0) {
        return channel_stats(h, w, m, px);
    }
    let hist = reduce_rows(
        h,
        w,
        vec![0u64; 3 * 256],
        |rows| {
            let mut acc = vec![0u64; 3 * 256];
            let (a, z) = (rows.start * w, rows.end * w);
            match m {
                None => {
                    for p in s[3 * a..3 * z].chunks_exact(3) {
                        acc[p[0].index()] += 1;
                        acc[256 + p[1].index()] += 1;
                        acc[512 + p[2].index()] += 1;
                    }
                }
                Some(m) => {
                    for (p, _) in s[3 * a..3 * z].chunks_exact(3).zip(&m[a..z]).filter(|(_, &v)| v) {
                        acc[p[0].index()] += 1;
                        acc[256 + p[1].index()] += 1;
                        acc[512 + p[2].index()] += 1;
                    }
                }
            }
            acc
        },
        |mut x, y| {
            x.iter_mut().zip(y).for_each(|(a, b)| *a += b);
            x
        },
    );
    hist_stats(&hist)
}

/// [`Stats`] of 8-bit samples from their per-channel histograms
/// (`hist[256 c + v]`, exact integer sums).
fn hist_stats(hist: &[u64]) -> Stats {
    let mut st = Stats {
        mean: [0.0; 3],
        std: [0.0; 3],
        max: [0.0; 3],
    };
    for c in 0..3 {
        let hc = &hist[256 * c..256 * (c + 1)];
        let n: u64 = hc.iter().sum();
        let sum: u64 = hc.iter().enumerate().map(|(v, &k)| v as u64 * k).sum();
        let nf = n.max(1) as f64;
        let mean = sum as f64 / nf;
        let ss: f64 = hc
            .iter()
            .enumerate()
            .map(|(v, &k)| k as f64 * (v as f64 - mean).powi(2))
            .sum();
        st.mean[c] = mean;
        st.std[c] = (ss / nf).sqrt();
        st.max[c] = hc.iter().rposition(|&k| k > 0).unwrap_or(0) as f64;
    }
    st
}

/// The global affine normalisation of 8-bit samples as one table per
/// channel: `lut[c][v]` is, bit for bit, what [`invariant`] with
/// [`Invariant::Affine`], no window and `f32` output gives a pixel whose
/// channel `c` is `v`, for an image whose valid pixels have the per-channel
/// histograms `hist` (`hist[256 c + v]`).
pub(crate) fn affine_lut_u8(hist: &[u64]) -> [[f32; 256]; 3] {
    let st = hist_stats(hist);
    let mu: [f32; 3] = st.mean.map(<f32 as Real>::from_f64);
    let f: [f32; 3] = st.std.map(recip_or_zero);
    let mut lut = [[0.0f32; 256]; 3];
    for c in 0..3 {
        for v in 0..256 {
            // map_pixels: the sample as f32 times 255 / 255, then (x − μ)·(1/σ).
            let x = <f32 as Real>::from_sample(v as u8) * <f32 as Real>::from_f64(1.0);
            lut[c][v] = (x - mu[c]) * f[c];
        }
    }
    lut
}

#[inline(always)]
fn ratio(num: f64, den: f64, fallback: f64) -> f64 {
    if den != 0.0 {
        num / den
    } else {
        fallback
    }
}

/// atan2 with the sheet's conventions: atan2(0, 0) = 0 and no negative zero.
#[inline(always)]
fn angle(y: f64, x: f64) -> f64 {
    (y + 0.0).atan2(x + 0.0)
}

/// Compute `inv` of an `(M, N, 3)` image into `dst` of shape
/// `(M, N, inv.channels())`.
///
/// # Arguments
/// * `src` — RGB image of any [`Sample`] type.
/// * `mask` — optional `(M, N)` valid-pixel mask for per-image statistics.
/// * `inv`, `params` — which invariant and its parameters.
///
/// # Errors
/// [`Error::Channels`], [`Error::Empty`], [`Error::OutOfRange`],
/// [`Error::NonFinite`] for bad images; [`Error::Shape`] for a mismatched
/// mask or destination; [`Error::EmptyMask`] for an all-False mask;
/// [`Error::Parameter`] for invalid parameters.
pub fn invariant_into<T: Sample, O: Real>(
    src: ArrayView3<'_, T>,
    mask: Option<ArrayView2<'_, bool>>,
    inv: Invariant,
    params: &InvariantParams,
    mut dst: ArrayViewMut3<'_, O>,
) -> Result<()> {
    params.validate()?;
    let img = rgb_input(&src, "image", 3)?;
    let (h, w, _) = img.dim();
    let k = inv.channels();
    check_dst("dst", dst.shape(), &[h, w, k])?;
    let mask_cow = mask_input(mask.as_ref(), h, w)?;
    let m = mask_cow.as_ref().map(|c| c.as_slice().expect("standard layout"));
    let s = img.as_slice().expect("standard layout");
    let px = |i: usize| [s[3 * i].to_8bit(), s[3 * i + 1].to_8bit(), s[3 * i + 2].to_8bit()];
    with_slice_mut(&mut dst, |d| compute(inv, params, s, m, h, w, &px, d));
    Ok(())
}

/// Allocating form of [`invariant_into`].
///
/// ```
/// use ndarray::array;
/// use chromaseg::color::{invariant, Invariant, InvariantParams};
/// let img = array![[[200u8, 100, 0], [0, 0, 0]]];
/// let c: ndarray::Array3<f64> =
///     invariant(img.view(), None, Invariant::Chromaticity, &InvariantParams::default()).unwrap();
/// assert!((c[[0, 0, 0]] - 2.0 / 3.0).abs() < 1e-12);
/// assert!((c[[0, 1, 2]] - 1.0 / 3.0).abs() < 1e-12); // black: the 1/3 fallback
/// ```
///
/// # Errors
/// As [`invariant_into`].
pub fn invariant<T: Sample, O: Real>(
    src: ArrayView3<'_, T>,
    mask: Option<ArrayView2<'_, bool>>,
    inv: Invariant,
    params: &InvariantParams,
) -> Result<Array3<O>> {
    let (h, w, _) = src.dim();
    let mut out = Array3::default((h, w, inv.channels()));
    invariant_into(src, mask, inv, params, out.view_mut())?;
    Ok(out)
}

/// Write a per-pixel function of the 8-bit-scale pixel into `d`.
fn per_pixel<O: Real>(n_px: usize, w: usize, k: usize, d: &mut [O], f: impl Fn(usize) -> [f64; 3] + Sync) {
    debug_assert_eq!(d.len(), n_px * k);
    for_each_dst_chunk(d, w * k, w, |rows, dc| {
        for (j, o) in dc.chunks_exact_mut(k).enumerate() {
            let v = f(rows.start * w + j);
            for c in 0..k {
                o[c] = O::from_f64(v[c]);
            }
        }
    });
}

/// A `(h, w, 3)` f64 plane computed per pixel, in parallel.
fn plane(n_px: usize, w: usize, f: impl Fn(usize) -> [f64; 3] + Sync) -> Vec<f64> {
    let mut p = vec![0.0f64; n_px * 3];
    for_each_dst_chunk(&mut p, 3 * w, w, |rows, dc| {
        for (j, o) in dc.chunks_exact_mut(3).enumerate() {
            o.copy_from_slice(&f(rows.start * w + j));
        }
    });
    p
}

/// Per-pixel map from an `(M, N, 3)` image to `(M, N, K)`, computed in the
/// output precision `O`. `f` receives R, G, B on the 8-bit scale.
fn map_pixels<T: Sample, O: Real, const K: usize>(
    s: &[T],
    w: usize,
    d: &mut [O],
    f: impl Fn(O, O, O) -> [O; K] + Sync,
) {
    let scale = O::from_f64(255.0 / T::FULL);
    let conv = |v: T| O::from_sample(v) * scale;
    map_rgb(s, w, d, |r, g, b| f(conv(r), conv(g), conv(b)))
}

/// `1 / v`, or 0 when `v` is 0 (the sheet's fallback for every per-image ratio).
#[inline]
fn recip_or_zero<O: Real>(v: f64) -> O {
    // Below the output type's smallest normal value 1 / v would overflow it.
    O::from_f64(if v.abs() >= O::MIN_POSITIVE.to_f64() {
        1.0 / v
    } else {
        0.0
    })
}

#[inline(always)]
fn c1c2c3_r<O: Real>(r: O, g: O, b: O) -> [O; 3] {
    [r.atan2(g.max_of(b)), g.atan2(r.max_of(b)), b.atan2(r.max_of(g))]
}

/// HSL as Python's `colorsys.rgb_to_hls` on unit-scale inputs, returned in
/// the order (H, S, L), written with selects so that it vectorises.
#[inline(always)]
fn hsl_r<O: Real>(r: O, g: O, b: O) -> [O; 3] {
    let (one, two, half) = (O::ONE, O::from_f64(2.0), O::from_f64(0.5));
    let mx = r.max_of(g).max_of(b);
    let mn = r.min_of(g).min_of(b);
    let l = (mx + mn) * half;
    let d = mx - mn;
    // A subnormal spread counts as grey: 1 / d would overflow.
    if d < O::MIN_POSITIVE {
        return [O::ZERO, O::ZERO, l];
    }
    let den = if l <= half { mx + mn } else { two - mx - mn };
    let s = d / den;
    let inv_d = one / d;
    let rc = (mx - r) * inv_d;
    let gc = (mx - g) * inv_d;
    let bc = (mx - b) * inv_d;
    let h = if r == mx {
        bc - gc
    } else if g == mx {
        two + rc - bc
    } else {
        O::from_f64(4.0) + gc - rc
    };
    // h / 6 lies in [-1/6, 5/6]: wrap the negative part (no fmod needed).
    let h = h * O::from_f64(1.0 / 6.0);
    let h = if h < O::ZERO { h + one } else { h };
    // A tiny negative h wraps to 1.0 in floating point; keep H in [0, 1).
    let h = if h >= one { O::ZERO } else { h };
    [h, s, l]
}

#[allow(clippy::too_many_arguments)]
fn compute<T: Sample, O: Real>(
    inv: Invariant,
    params: &InvariantParams,
    s: &[T],
    m: Option<&[bool]>,
    h: usize,
    w: usize,
    px: &(impl Fn(usize) -> [f64; 3] + Sync),
    d: &mut [O],
) {
    let n = h * w;
    let c = O::from_f64;
    match inv {
        Invariant::Chromaticity => map_pixels(s, w, d, |r, g, b| {
            let sum = r + g + b;
            // Subnormal denominators count as zero: 1 / x would overflow.
            if sum >= O::MIN_POSITIVE {
                let k = O::ONE / sum;
                [r * k, g * k, b * k]
            } else {
                [c(1.0 / 3.0); 3]
            }
        }),
        Invariant::C1C2C3 => map_pixels(s, w, d, c1c2c3_r),
        Invariant::L1L2L3 => map_pixels(s, w, d, |r, g, b| {
            let (x, y, z) = ((r - g) * (r - g), (r - b) * (r - b), (g - b) * (g - b));
            let den = x + y + z;
            // Subnormal denominators count as zero: 1 / x would overflow.
            if den >= O::MIN_POSITIVE {
                let k = O::ONE / den;
                [x * k, y * k, z * k]
            } else {
                [c(1.0 / 3.0); 3]
            }
        }),
        Invariant::L4L5L6 => map_pixels(s, w, d, |r, g, b| {
            let (x, y, z) = ((r - g).abs(), (r - b).abs(), (g - b).abs());
            let den = x + y + z;
            // Subnormal denominators count as zero: 1 / x would overflow.
            if den >= O::MIN_POSITIVE {
                let k = O::ONE / den;
                [x * k, y * k, z * k]
            } else {
                [c(1.0 / 3.0); 3]
            }
        }),
        Invariant::CrCgCb => {
            // Y = 0.299 R + 0.587 G + 0.114 B written as R + 0.587 (G − R) +
            // 0.114 (B − R) (the weights sum to 1), so that grey pixels give
            // exactly 0 in any precision.
            let (wg, wb) = (c(0.587), c(0.114));
            map_pixels(s, w, d, |r, g, b| {
                let y = r + wg * (g - r) + wb * (b - r);
                [r - y, g - y, b - y]
            })
        }
        Invariant::L2 => map_pixels(s, w, d, |r, g, b| {
            let norm = (r * r + g * g + b * b).sqrt();
            // Subnormal denominators count as zero: 1 / x would overflow.
            if norm >= O::MIN_POSITIVE {
                let k = O::ONE / norm;
                [r * k, g * k, b * k]
            } else {
                [c(FRAC_1_SQRT_3); 3]
            }
        }),
        Invariant::MIntensity => map_pixels(s, w, d, |r, g, b| {
            let mx = r.max_of(g).max_of(b);
            // Subnormal denominators count as zero: 1 / x would overflow.
            if mx >= O::MIN_POSITIVE {
                let k = O::ONE / mx;
                [r * k, g * k, b * k]
            } else {
                [O::ZERO; 3]
            }
        }),
        Invariant::Hsl => {
            let u = c(1.0 / 255.0);
            map_pixels(s, w, d, |r, g, b| hsl_r(r * u, g * u, b * u))
        }
        Invariant::CrCb => {
            let (k0, a, b0, c0) = (c(128.0), c(0.5), c(0.418688), c(0.081312));
            let (d0, e0) = (c(0.168736), c(0.331264));
            map_pixels(s, w, d, |r, g, b| {
                [k0 + a * r - b0 * g - c0 * b, k0 - d0 * r - e0 * g + a * b]
            })
        }
        Invariant::O1O2 => {
            let (s2, s6) = (c(std::f64::consts::FRAC_1_SQRT_2), c(1.0 / 6.0f64.sqrt()));
            let two = c(2.0);
            map_pixels(s, w, d, |r, g, b| [(r - g) * s2, (r + g - two * b) * s6])
        }
        Invariant::Greyworld | Invariant::C4C5C6 | Invariant::MaxRgb => {
            let st = sample_stats(s, h, w, m, px);
            let base = if inv == Invariant::MaxRgb { st.max } else { st.mean };
            let f: [O; 3] = base.map(recip_or_zero);
            if inv == Invariant::C4C5C6 {
                map_pixels(s, w, d, |r, g, b| c1c2c3_r(r * f[0], g * f[1], b * f[2]))
            } else {
                map_pixels(s, w, d, |r, g, b| [r * f[0], g * f[1], b * f[2]])
            }
        }
        Invariant::RedCoord | Invariant::Affine | Invariant::A1A2A3
            if inv == Invariant::RedCoord || params.window.is_none() =>
        {
            let st = sample_stats(s, h, w, m, px);
            let mu: [O; 3] = st.mean.map(c);
            let f: [O; 3] = st.std.map(recip_or_zero);
            if inv == Invariant::A1A2A3 {
                map_pixels(s, w, d, |r, g, b| {
                    let (r, g, b) = ((r - mu[0]) * f[0], (g - mu[1]) * f[1], (b - mu[2]) * f[2]);
                    [g.atan2(r), b.atan2(g), r.atan2(b)]
                })
            } else {
                map_pixels(s, w, d, |r, g, b| {
                    [(r - mu[0]) * f[0], (g - mu[1]) * f[1], (b - mu[2]) * f[2]]
                })
            }
        }
        Invariant::Affine | Invariant::A1A2A3 | Invariant::RedCoord => {
            let r = params.window.unwrap_or(1) / 2;
            if inv == Invariant::A1A2A3 {
                local_affine(h, w, m, px, r, d, |[r, g, b]| {
                    [angle(g, r), angle(b, g), angle(r, b)]
                })
            } else {
                local_affine(h, w, m, px, r, d, |z| z)
            }
        }
        Invariant::RgbRank => rgb_rank(s, m, w, d),
        Invariant::Comprehensive => match params.comprehensive {
            ComprehensiveMethod::Iterative => comprehensive(n, w, m, px, params, d),
            ComprehensiveMethod::Log => comprehensive_log(h, w, m, px, d),
        },
        Invariant::Ccci => {
            let p = log_plane::<T, O>(s, w, params.offset, |l| l);
            stencil(&p, h, w, d, |up, mid, dn, l, r| up + dn + l + r - c(4.0) * mid)
        }
        Invariant::M1M2M3 | Invariant::M4M5M6 => {
            let p = log_plane::<T, O>(s, w, params.offset, |[r, g, b]| [r - g, r - b, g - b]);
            let half = c(0.5);
            if inv == Invariant::M1M2M3 {
                stencil(&p, h, w, d, |up, _, dn, l, r| {
                    let dx = (r - l) * half;
                    let dy = (dn - up) * half;
                    (dx * dx + dy * dy).sqrt()
                })
            } else {
                stencil(&p, h, w, d, |_, _, _, l, r| (r - l) * half)
            }
        }
    }
}

/// An `(h, w, 3)` plane of `f(ln(C + offset))` in the output precision.
/// Integer samples read the logarithm from a table of all their values.
fn log_plane<T: Sample, O: Real>(
    s: &[T],
    w: usize,
    offset: f64,
    f: impl Fn([O; 3]) -> [O; 3] + Sync,
) -> Vec<O> {
    let mut p = vec![O::ZERO; s.len()];
    let scale = 255.0 / T::FULL;
    let lut: Vec<O> = if T::INTEGER {
        (0..=T::FULL as usize)
            .map(|v| O::from_f64((v as f64 * scale + offset).ln()))
            .collect()
    } else {
        Vec::new()
    };
    let ln = |v: T| {
        if T::INTEGER {
            lut[v.index()]
        } else {
            O::from_f64((v.to_f64() * scale + offset).ln())
        }
    };
    for_each_row_chunk(s, 3 * w, &mut p, 3 * w, w, |_, sc, dc| {
        for (px, o) in sc.chunks_exact(3).zip(dc.chunks_exact_mut(3)) {
            o.copy_from_slice(&f([ln(px[0]), ln(px[1]), ln(px[2])]));
        }
    });
    p
}

/// A 3×3 stencil over an `(h, w, 3)` plane with replicated (edge) borders:
/// `f(up, centre, down, left, right)` per sample.
fn stencil<O: Real>(p: &[O], h: usize, w: usize, d: &mut [O], f: impl Fn(O, O, O, O, O) -> O + Sync) {
    let row = 3 * w;
    for_each_dst_chunk(d, row, w, |rows, dc| {
        for (y, out) in rows.zip(dc.chunks_exact_mut(row)) {
            let mid = &p[y * row..(y + 1) * row];
            let up = &p[y.saturating_sub(1) * row..][..row];
            let dn = &p[(y + 1).min(h - 1) * row..][..row];
            // Border columns: the missing neighbour is the pixel itself.
            let first = 3.min(row - 3);
            for c in 0..3 {
                let r = mid[first + c];
                out[c] = f(up[c], mid[c], dn[c], mid[c], r);
                let last = row - 3 + c;
                let l = mid[last.saturating_sub(3).max(c)];
                out[last] = f(up[last], mid[last], dn[last], l, mid[last]);
            }
            if w > 2 {
                #[cfg(target_arch = "x86_64")]
                {
                    if std::arch::is_x86_feature_detected!("avx2") {
                        // SAFETY: the CPU supports AVX2 (checked just above).
                        unsafe { stencil_interior_avx2(up, mid, dn, out, &f) };
                        continue;
                    }
                }
                stencil_interior(up, mid, dn, out, &f);
            }
        }
    });
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn stencil_interior_avx2<O: Real>(
    up: &[O],
    mid: &[O],
    dn: &[O],
    out: &mut [O],
    f: &impl Fn(O, O, O, O, O) -> O,
) {
    stencil_interior(up, mid, dn, out, f)
}

/// The interior of one row: neighbours are ±3 samples away. Written as
/// zipped slices (no bounds checks), so it vectorises.
#[inline(always)]
fn stencil_interior<O: Real>(up: &[O], mid: &[O], dn: &[O], out: &mut [O], f: &impl Fn(O, O, O, O, O) -> O) {
    let row = mid.len();
    let inner = 3..row - 3;
    let centre = out[inner.clone()]
        .iter_mut()
        .zip(&up[inner.clone()])
        .zip(&mid[inner.clone()])
        .zip(&dn[inner]);
    for ((((o, u), m), d), (l, r)) in centre.zip(mid[..row - 6].iter().zip(&mid[6..])) {
        *o = f(*u, *m, *d, *l, *r);
    }
}

/// Local affine normalisation over a `(2r + 1)²` window clipped at the
/// border and restricted to valid pixels, then `post`, written into `d`.
///
/// Box sums of the count, the values and their squares (each channel shifted
/// by its global mean for numerical stability) are computed separably: a
/// sliding window along each row, then down each chunk of rows (a chunk
/// first sums the `2r + 1` rows around its first row), both in parallel, so
/// the cost is O(N) whatever `r`. A window whose variance is below 1e-9 (on
/// the 8-bit scale, values ≤ 255²) counts as flat and gives 0.
fn local_affine<O: Real>(
    h: usize,
    w: usize,
    m: Option<&[bool]>,
    px: &(impl Fn(usize) -> [f64; 3] + Sync),
    r: usize,
    d: &mut [O],
    post: impl Fn([f64; 3]) -> [f64; 3] + Sync,
) {
    const Q: usize = 7; // count, 3 sums, 3 sums of squares
    let shift = channel_stats(h, w, m, px).mean;
    let q = |i: usize| -> [f64; Q] {
        if m.is_none_or(|m| m[i]) {
            let v = px(i);
            let (a, b, c) = (v[0] - shift[0], v[1] - shift[1], v[2] - shift[2]);
            [1.0, a, b, c, a * a, b * b, c * c]
        } else {
            [0.0; Q]
        }
    };
    let add = |acc: &mut [f64], v: &[f64]| acc.iter_mut().zip(v).for_each(|(a, v)| *a += v);
    let sub = |acc: &mut [f64], v: &[f64]| acc.iter_mut().zip(v).for_each(|(a, v)| *a -= v);
    // Horizontal box sums, row by row.
    let mut hs = vec![0.0f64; h * w * Q];
    for_each_dst_chunk(&mut hs, Q * w, w, |rows, chunk| {
        for (y, row) in rows.zip(chunk.chunks_exact_mut(Q * w)) {
            let mut acc = [0.0f64; Q];
            for x in 0..=r.min(w - 1) {
                add(&mut acc, &q(y * w + x));
            }
            for x in 0..w {
                row[Q * x..Q * x + Q].copy_from_slice(&acc);
                if x + r + 1 < w {
                    add(&mut acc, &q(y * w + x + r + 1));
                }
                if x >= r {
                    sub(&mut acc, &q(y * w + x - r));
                }
            }
        }
    });
    // Vertical box sums of those, then the z-score, chunk of rows by chunk.
    let hrow = |y: usize| &hs[y * Q * w..(y + 1) * Q * w];
    for_each_dst_chunk(d, 3 * w, w, |rows, chunk| {
        let mut acc = vec![0.0f64; Q * w];
        for y in rows.start.saturating_sub(r)..=(rows.start + r).min(h - 1) {
            add(&mut acc, hrow(y));
        }
        for (y, out) in rows.zip(chunk.chunks_exact_mut(3 * w)) {
            for x in 0..w {
                let a = &acc[Q * x..Q * x + Q];
                let mut z = [0.0f64; 3];
                if a[0] >= 0.5 {
                    let v = px(y * w + x);
                    for c in 0..3 {
                        let mean = a[1 + c] / a[0];
                        let var = a[4 + c] / a[0] - mean * mean;
                        if var > 1e-9 {
                            z[c] = (v[c] - shift[c] - mean) / var.sqrt();
                        }
                    }
                }
                let o = post(z);
                for c in 0..3 {
                    out[3 * x + c] = O::from_f64(o[c]);
                }
            }
            if y + r + 1 < h {
                add(&mut acc, hrow(y + r + 1));
            }
            if y >= r {
                sub(&mut acc, hrow(y - r));
            }
        }
    });
}

/// Per-channel empirical CDF over the valid pixels.
fn rgb_rank<T: Sample, O: Real>(s: &[T], m: Option<&[bool]>, w: usize, d: &mut [O]) {
    let n_px = s.len() / 3;
    let valid = |i: usize| m.is_none_or(|m| m[i]);
    if T::INTEGER {
        let bins = T::FULL as usize + 1;
        let h = n_px / w;
        let hist = reduce_rows(
            h,
            w,
            vec![0u64; 3 * bins],
            |rows| {
                let mut acc = vec![0u64; 3 * bins];
                for i in rows.start * w..rows.end * w {
                    if valid(i) {
                        for c in 0..3 {
                            acc[c * bins + s[3 * i + c].index()] += 1;
                        }
                    }
                }
                acc
            },
            |mut a, b| {
                a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
                a
            },
        );
        let total = hist[..bins].iter().sum::<u64>() as f64;
        let mut cdf = vec![0.0f64; 3 * bins];
        for c in 0..3 {
            let mut run = 0u64;
            for v in 0..bins {
                run += hist[c * bins + v];
                cdf[c * bins + v] = run as f64 / total;
            }
        }
        for_each_row_chunk(s, 3 * w, d, 3 * w, w, |_, sc, dc| {
            for (p, o) in sc.chunks_exact(3).zip(dc.chunks_exact_mut(3)) {
                for c in 0..3 {
                    o[c] = O::from_f64(cdf[c * bins + p[c].index()]);
                }
            }
        });
    } else {
        let sorted: Vec<Vec<f64>> = map_indices(3, |c| {
            let mut v: Vec<f64> = (0..n_px)
                .filter(|&i| valid(i))
                .map(|i| s[3 * i + c].to_f64())
                .collect();
            v.sort_unstable_by(f64::total_cmp);
            v
        });
        let total = sorted[0].len() as f64;
        for_each_row_chunk(s, 3 * w, d, 3 * w, w, |_, sc, dc| {
            for (p, o) in sc.chunks_exact(3).zip(dc.chunks_exact_mut(3)) {
                for c in 0..3 {
                    let v = p[c].to_f64();
                    let rank = sorted[c].partition_point(|&q| q <= v);
                    o[c] = O::from_f64(rank as f64 / total);
                }
            }
        });
    }
}

/// Iterative comprehensive colour normalisation (Finlayson, Schiele,
/// Crowley 1998).
fn comprehensive<O: Real>(
    n_px: usize,
    w: usize,
    m: Option<&[bool]>,
    px: &(impl Fn(usize) -> [f64; 3] + Sync),
    params: &InvariantParams,
    d: &mut [O],
) {
    let h = n_px / w;
    let valid = |i: usize| m.is_none_or(|m| m[i]);
    let mut x = plane(n_px, w, px);
    let n_valid = reduce_rows(
        h,
        w,
        0usize,
        |r| (r.start * w..r.end * w).filter(|&i| valid(i)).count(),
        |a, b| a + b,
    ) as f64;
    let mut next = vec![0.0f64; x.len()];
    for _ in 0..params.max_iter {
        // (i) per-pixel normalisation; black pixels keep 1/3.
        let xs = &x;
        for_each_dst_chunk(&mut next, 3 * w, w, |rows, dc| {
            for (j, o) in dc.chunks_exact_mut(3).enumerate() {
                let i = rows.start * w + j;
                let v = &xs[3 * i..3 * i + 3];
                let sum = v[0] + v[1] + v[2];
                if sum > 0.0 {
                    o.iter_mut().zip(v).for_each(|(o, v)| *o = v / sum);
                } else {
                    o.fill(1.0 / 3.0);
                }
            }
        });
        // (ii) per-channel normalisation over the valid pixels.
        let nx = &next;
        let sums = masked_sum3(h, w, m, |i| [nx[3 * i], nx[3 * i + 1], nx[3 * i + 2]]);
        let gain = sums.map(|s| ratio(n_valid / 3.0, s, 0.0));
        let xs = &x;
        let len = 3 * w * rows_per_task(w);
        let change = map_chunks_mut(&mut next, len, |ci, chunk| {
            let base = ci * len;
            let mut mx = 0.0f64;
            for (j, v) in chunk.iter_mut().enumerate() {
                *v *= gain[j % 3];
                mx = mx.max((*v - xs[base + j]).abs());
            }
            mx
        })
        .into_iter()
        .fold(0.0, f64::max);
        std::mem::swap(&mut x, &mut next);
        if change < params.tolerance {
            break;
        }
    }
    let len = 3 * w * rows_per_task(w);
    for_each_chunk_mut(d, len, |ci, chunk| {
        for (o, v) in chunk.iter_mut().zip(&x[ci * len..]) {
            *o = O::from_f64(*v);
        }
    });
}

/// Log-domain comprehensive normalisation (Finlayson & Xu 2002), as Kovesi's
/// `logcolournormalization.m`: on unit-scale values, ln(C + 0.01) minus the
/// per-pixel channel mean minus the per-channel image mean, exponentiated,
/// less 0.01, divided by 3 and clipped to `[0, 1]`.
fn comprehensive_log<O: Real>(
    h: usize,
    w: usize,
    m: Option<&[bool]>,
    px: &(impl Fn(usize) -> [f64; 3] + Sync),
    d: &mut [O],
) {
    let n = h * w;
    let l = plane(n, w, |i| {
        let v = px(i).map(|v| (v / 255.0 + 0.01).ln());
        let mean = (v[0] + v[1] + v[2]) / 3.0;
        v.map(|x| x - mean)
    });
    let st = channel_stats(h, w, m, |i| [l[3 * i], l[3 * i + 1], l[3 * i + 2]]);
    per_pixel(n, w, 3, d, |i| {
        let mut o = [0.0; 3];
        for c in 0..3 {
            o[c] = (((l[3 * i + c] - st.mean[c]).exp() - 0.01) / 3.0).clamp(0.0, 1.0);
        }
        o
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array2, Array3};

    fn random_image(h: usize, w: usize, seed: u64) -> Array3<u8> {
        let mut state = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        Array3::from_shape_fn((h, w, 3), |_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 56) as u8
        })
    }

    #[test]
    fn names_round_trip() {
        for inv in Invariant::ALL {
            assert_eq!(Invariant::from_name(inv.name()).unwrap(), inv);
        }
        assert!(Invariant::from_name("nope").is_err());
    }

    #[test]
    fn all_finite_on_degenerate_images() {
        let p = InvariantParams::default();
        for img in [
            Array3::<u8>::zeros((3, 4, 3)),
            Array3::<u8>::from_elem((1, 1, 3), 255),
            Array3::<u8>::from_elem((1, 5, 3), 128),
            random_image(7, 1, 3),
        ] {
            for inv in Invariant::ALL {
                let out: Array3<f64> = invariant(img.view(), None, inv, &p).unwrap();
                assert!(out.iter().all(|v| v.is_finite()), "{}", inv.name());
            }
        }
    }

    #[test]
    fn local_affine_with_full_window_equals_global() {
        let img = random_image(9, 11, 5);
        let p = InvariantParams::default();
        let global: Array3<f64> = invariant(img.view(), None, Invariant::Affine, &p).unwrap();
        let local_p = InvariantParams {
            window: Some(41),
            ..p
        };
        let local: Array3<f64> = invariant(img.view(), None, Invariant::Affine, &local_p).unwrap();
        for (a, b) in global.iter().zip(local.iter()) {
            assert!((a - b).abs() < 1e-9);
        }
    }

    #[test]
    fn mask_restricts_statistics() {
        let mut img = random_image(8, 8, 9);
        let mask = Array2::from_shape_fn((8, 8), |(y, _)| y < 4);
        let p = InvariantParams::default();
        let a: Array3<f64> = invariant(img.view(), Some(mask.view()), Invariant::Greyworld, &p).unwrap();
        img.slice_mut(ndarray::s![4.., .., ..]).fill(255);
        let b: Array3<f64> = invariant(img.view(), Some(mask.view()), Invariant::Greyworld, &p).unwrap();
        assert_eq!(
            a.slice(ndarray::s![..4, .., ..]),
            b.slice(ndarray::s![..4, .., ..])
        );
        let none = Array2::from_elem((8, 8), false);
        assert_eq!(
            invariant::<u8, f64>(img.view(), Some(none.view()), Invariant::Greyworld, &p).unwrap_err(),
            Error::EmptyMask
        );
    }

    #[test]
    fn rank_matches_for_int_and_float() {
        let img = random_image(6, 5, 1);
        let f = img.mapv(|v| v as f64 / 255.0);
        let p = InvariantParams::default();
        let a: Array3<f64> = invariant(img.view(), None, Invariant::RgbRank, &p).unwrap();
        let b: Array3<f64> = invariant(f.view(), None, Invariant::RgbRank, &p).unwrap();
        assert_eq!(a, b);
    }
}
