//! Per-pixel kernels of the saturation-detection and exposure-fusion
//! pipeline (Kim & Kim; algorithm sheet H): the saturation classes of a
//! frame from its luma and pixel activity, the fusion weights of two
//! exposures, and per-channel histograms for the radiometric alignment.
//!
//! The pixel activity itself, the median filter and the pyramids are in
//! [`crate::fusion`]; these kernels take their outputs.

pub mod engine;

use crate::error::{Error, Result};
use crate::parallel::{for_each_dst_chunk, reduce_rows};
use ndarray::{Array2, ArrayView2, ArrayView3};

/// Saturation class of a pixel in [`saturation_classes`]' output.
pub mod class {
    /// Properly exposed (or not saturated).
    pub const NONE: u8 = 0;
    /// Over-exposed.
    pub const OVER: u8 = 1;
    /// Under-exposed.
    pub const UNDER: u8 = 2;
}

/// Parameters of [`saturation_classes`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SaturationParams {
    /// Near-zero activity threshold (the paper's 0.1).
    pub threshold: f32,
    /// `true`: the threshold applies to |a| / max |a| over the frame (sheet
    /// H.1's reading of the paper); `false`: to the raw |a|.
    pub normalised: bool,
    /// A low-activity pixel is over-exposed when its luma is at least this.
    pub high: f32,
    /// A low-activity pixel is under-exposed when its luma is at most this.
    pub low: f32,
    /// Clipped pixels are over-exposed whatever their activity (luma at
    /// least this); `> 1` disables the rule.
    pub clip_high: f32,
    /// Clipped dark pixels are under-exposed whatever their activity (luma
    /// at most this); `< 0` disables the rule.
    pub clip_low: f32,
}

impl Default for SaturationParams {
    fn default() -> Self {
        SaturationParams {
            threshold: 0.1,
            normalised: true,
            high: 0.85,
            low: 0.15,
            clip_high: 0.97,
            clip_low: 0.03,
        }
    }
}

/// |a| at or below this is zero activity in the normalised mode: the
/// float32 activity of a flat frame is rounding noise of ~1e-8, which must
/// not be normalised into structure.
pub const ZERO_ACTIVITY: f32 = 1e-6;

/// Saturation classes and their counts.
#[derive(Clone, Debug)]
pub struct SaturationClasses {
    /// `(M, N)` classes, see [`class`].
    pub classes: Array2<u8>,
    /// Number of over-exposed pixels.
    pub over: u64,
    /// Number of under-exposed pixels.
    pub under: u64,
    /// max |a| over the frame (the normaliser).
    pub max_activity: f32,
}

fn same_shape(what: &'static str, a: (usize, usize), b: (usize, usize)) -> Result<()> {
    if a != b {
        return Err(Error::Shape {
            what,
            expected: format!("{b:?} (the shape of the luma)"),
            got: format!("{a:?}"),
        });
    }
    Ok(())
}

fn max_abs(s: &[f32], h: usize, w: usize) -> f32 {
    reduce_rows(
        h,
        w,
        0.0f32,
        |rows| {
            // NaN-free inputs (checked by the callers): a plain compare
            // vectorises where f32::max does not
            crate::fusion::wide(
                #[inline(always)]
                || {
                    s[rows.start * w..rows.end * w]
                        .iter()
                        .fold(0.0f32, |m, &v| if v.abs() > m { v.abs() } else { m })
                },
            )
        },
        f32::max,
    )
}

/// Classify each pixel as over-exposed, under-exposed or neither from its
/// luma `f` (unit scale) and its (enhanced) activity `a`.
///
/// A pixel is *low-activity* when |a| ≤ max(t·max|a|, [`ZERO_ACTIVITY`])
/// (or |a| ≤ t in raw mode).
/// It is over-exposed when it is low-activity with f ≥ `high`, or clipped
/// (f ≥ `clip_high`); under-exposed when low-activity with f ≤ `low`, or
/// f ≤ `clip_low`. Over wins when both hold (only possible with crossed
/// levels). A frame whose activity is zero everywhere (constant) is
/// low-activity everywhere.
///
/// # Errors
/// [`Error::Shape`] when `a` and `f` differ in shape.
///
/// # Example
/// ```
/// use chromaseg::exposure::{saturation_classes, SaturationParams, class};
/// let f = ndarray::array![[1.0f32, 0.5], [0.0, 0.5]];
/// let a = ndarray::array![[0.0f32, 1.0], [0.0, 0.05]];
/// let c = saturation_classes(f.view(), a.view(), &SaturationParams::default()).unwrap();
/// assert_eq!(c.classes, ndarray::array![[class::OVER, class::NONE], [class::UNDER, class::NONE]]);
/// ```
pub fn saturation_classes(
    f: ArrayView2<'_, f32>,
    a: ArrayView2<'_, f32>,
    p: &SaturationParams,
) -> Result<SaturationClasses> {
    same_shape("activity", a.dim(), f.dim())?;
    let (h, w) = f.dim();
    let fs = f.as_standard_layout();
    let as_ = a.as_standard_layout();
    let fs = fs.as_slice().expect("standard layout");
    let av = as_.as_slice().expect("standard layout");
    let mut out = vec![0u8; h * w];
    let (over, under, amax) = classes_into(fs, av, h, w, p, &mut out);
    let classes = Array2::from_shape_vec((h, w), out).expect("length matches");
    Ok(SaturationClasses {
        classes,
        over,
        under,
        max_activity: amax,
    })
}

/// The kernel of [`saturation_classes`] on unchecked `h × w` planes, into
/// `out`; returns (over count, under count, max |a|).
pub(crate) fn classes_into(
    fs: &[f32],
    av: &[f32],
    h: usize,
    w: usize,
    p: &SaturationParams,
    out: &mut [u8],
) -> (u64, u64, f32) {
    let amax = max_abs(av, h, w);
    let lim = if p.normalised {
        p.threshold * amax
    } else {
        p.threshold
    };
    for_each_dst_chunk(out, w, w, |rows, d| {
        let off = rows.start * w;
        let (fr, ar) = (&fs[off..off + d.len()], &av[off..off + d.len()]);
        // branch-free so that the loop vectorises
        for ((o, &v), &a) in d.iter_mut().zip(fr).zip(ar) {
            let low_act = a.abs() <= lim;
            let over = (low_act & (v >= p.high)) | (v >= p.clip_high);
            let under = (low_act & (v <= p.low)) | (v <= p.clip_low);
            *o = (over as u8) * class::OVER + ((under & !over) as u8) * class::UNDER;
        }
    });
    let (over, under) = reduce_rows(
        h,
        w,
        (0u64, 0u64),
        |rows| {
            let mut c = (0u64, 0u64);
            for &v in &out[rows.start * w..rows.end * w] {
                c.0 += (v == class::OVER) as u64;
                c.1 += (v == class::UNDER) as u64;
            }
            c
        },
        |x, y| (x.0 + y.0, x.1 + y.1),
    );
    (over, under, amax)
}

/// [`classes_into`] writing the over- and under-exposed masks directly
/// (the fusion engine's form): one pass after the max, counting as it
/// classifies. Returns (over count, under count, max |a|).
#[allow(clippy::too_many_arguments)]
pub(crate) fn class_masks_into(
    fs: &[f32],
    av: &[f32],
    h: usize,
    w: usize,
    p: &SaturationParams,
    over: &mut [bool],
    under: &mut [bool],
) -> (u64, u64, f32) {
    let amax = max_abs(av, h, w);
    let lim = if p.normalised {
        p.threshold * amax
    } else {
        p.threshold
    };
    let per = crate::parallel::rows_per_task(w) * w;
    let under_rows: Vec<std::sync::Mutex<&mut [bool]>> =
        under.chunks_mut(per.max(1)).map(std::sync::Mutex::new).collect();
    let counts = crate::parallel::map_chunks_mut(over, per, |i, d| {
        let off = i * per;
        let mut u = under_rows[i].lock().unwrap_or_else(|e| e.into_inner());
        let (fr, ar) = (&fs[off..off + d.len()], &av[off..off + d.len()]);
        crate::fusion::wide(
            #[inline(always)]
            || {
                let (mut no, mut nu) = (0u32, 0u32);
                // branch-free so that the loop vectorises
                for (((o, uo), &v), &a) in d.iter_mut().zip(u.iter_mut()).zip(fr).zip(ar) {
                    let low_act = a.abs() <= lim;
                    let ov = (low_act & (v >= p.high)) | (v >= p.clip_high);
                    let un = ((low_act & (v <= p.low)) | (v <= p.clip_low)) & !ov;
                    *o = ov;
                    *uo = un;
                    no += ov as u32;
                    nu += un as u32;
                }
                (no as u64, nu as u64)
            },
        )
    });
    let (no, nu) = counts
        .into_iter()
        .fold((0u64, 0u64), |x, y| (x.0 + y.0, x.1 + y.1));
    (no, nu, amax)
}

/// Parameters of [`fusion_weights`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WeightParams {
    /// Width σ of the well-exposedness term exp(−(f − ½)² / 2σ²).
    pub sigma: f32,
    /// Floor added to the normalised activity, so that flat, well-exposed
    /// pixels keep a weight.
    pub floor: f32,
    /// Clip rule: where one exposure is clipped (luma ≥ `clip_high` or
    /// ≤ `clip_low`) and the other is not, the weight goes wholly to the
    /// other. Disabled with `clip_high > 1` and `clip_low < 0`.
    pub clip_high: f32,
    /// See `clip_high`.
    pub clip_low: f32,
}

impl Default for WeightParams {
    fn default() -> Self {
        WeightParams {
            sigma: 0.2,
            floor: 0.02,
            clip_high: 0.97,
            clip_low: 0.03,
        }
    }
}

/// e^x for x ≤ 0 in f32 without a libm call, so that loops vectorise:
/// 2^(x·log₂e) split into an integer power (built in the exponent bits)
/// and a degree-6 polynomial of the fraction in [−½, ½]; relative error
/// below 4e-7·(1 + |x|) for x ≥ −87, 0 below.
#[inline(always)]
fn exp_neg(x: f32) -> f32 {
    let y = (x * std::f32::consts::LOG2_E).clamp(-126.0, 0.0);
    // round to nearest by truncation of −y + ½ (y ≤ 0): f32 → i32 conversions
    // vectorise on baseline x86-64, `round` / `floor` are libm calls there
    // SAFETY: y ∈ [−126, 0] (NaN-free inputs), so 0.5 − y ∈ [0.5, 126.5]
    // fits an i32; the unchecked conversion vectorises where `as` (a
    // saturating conversion) does not, with the same result in range.
    let ni = -unsafe { (0.5 - y).to_int_unchecked::<i32>() };
    let f = y - ni as f32; // in [-1/2, 1/2]
                           // 2^f by the Taylor series of e^(f ln 2), truncated after f^6
    let l = std::f32::consts::LN_2;
    let p = 1.0
        + f * (l + f
            * (l * l / 2.0
                + f * (l * l * l / 6.0
                    + f * (l * l * l * l / 24.0
                        + f * (l * l * l * l * l / 120.0 + f * (l * l * l * l * l * l / 720.0))))));
    let bits = ((ni + 127) as u32) << 23;
    let r = p * f32::from_bits(bits);
    if x < -87.0 {
        0.0
    } else {
        r
    }
}

/// The weight of the secondary exposure at each pixel, from the luma and
/// (enhanced) activity of both exposures.
///
/// wₓ = (|aₓ| / A + floor) · exp(−(fₓ − ½)² / 2σ²) with A the largest |a|
/// over both frames (the exponential in f32, relative error ≤ 1e-6 here), and
/// M = w_s / (w_p + w_s) (½ when both are zero), then
/// the clip rule of [`WeightParams`]. M = 1 takes the secondary. This is the
/// soft form of the paper's saturation mask: the secondary wins where the
/// primary has lost its activity (information) and its exposure.
///
/// # Errors
/// [`Error::Shape`] when the four maps differ in shape.
///
/// # Example
/// ```
/// use chromaseg::exposure::{fusion_weights, WeightParams};
/// let fp = ndarray::array![[1.0f32, 0.5]];
/// let fs = ndarray::array![[0.6f32, 0.5]];
/// let a = ndarray::array![[0.0f32, 0.1]];
/// let m = fusion_weights(fp.view(), fs.view(), a.view(), a.view(), &WeightParams::default()).unwrap();
/// assert_eq!(m[[0, 0]], 1.0); // primary clipped, secondary not
/// assert_eq!(m[[0, 1]], 0.5); // identical exposures
/// ```
pub fn fusion_weights(
    fp: ArrayView2<'_, f32>,
    fs: ArrayView2<'_, f32>,
    ap: ArrayView2<'_, f32>,
    as_: ArrayView2<'_, f32>,
    p: &WeightParams,
) -> Result<Array2<f32>> {
    let dim = fp.dim();
    same_shape("secondary luma", fs.dim(), dim)?;
    same_shape("primary activity", ap.dim(), dim)?;
    same_shape("secondary activity", as_.dim(), dim)?;
    let (h, w) = dim;
    let fp = fp.as_standard_layout();
    let fs = fs.as_standard_layout();
    let ap = ap.as_standard_layout();
    let as_ = as_.as_standard_layout();
    let (fp, fs, ap, as_) = (
        fp.as_slice().expect("std"),
        fs.as_slice().expect("std"),
        ap.as_slice().expect("std"),
        as_.as_slice().expect("std"),
    );
    let mut out = vec![0f32; h * w];
    weights_into(fp, fs, ap, as_, h, w, p, None, &mut out);
    Ok(Array2::from_shape_vec((h, w), out).expect("length matches"))
}

/// The kernel of [`fusion_weights`] on unchecked `h × w` planes, into `out`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn weights_into(
    fp: &[f32],
    fs: &[f32],
    ap: &[f32],
    as_: &[f32],
    h: usize,
    w: usize,
    p: &WeightParams,
    amax_p: Option<f32>,
    out: &mut [f32],
) {
    // max |a_p| is known to the fusion engine from the saturation classes
    let amax = amax_p
        .unwrap_or_else(|| max_abs(ap, h, w))
        .max(max_abs(as_, h, w));
    let inv = if amax > ZERO_ACTIVITY { 1.0 / amax } else { 0.0 };
    let k = -0.5 / (p.sigma * p.sigma).max(1e-12);
    for_each_dst_chunk(out, w, w, |rows, d| {
        let off = rows.start * w;
        let n = d.len();
        let (fpr, fsr) = (&fp[off..off + n], &fs[off..off + n]);
        let (apr, asr) = (&ap[off..off + n], &as_[off..off + n]);
        crate::fusion::wide(
            #[inline(always)]
            || {
                let (fpr, fsr, apr, asr) = (&fpr[..n], &fsr[..n], &apr[..n], &asr[..n]);
                for i in 0..n {
                    let (vp, vs) = (fpr[i], fsr[i]);
                    let wp = (apr[i].abs() * inv + p.floor) * exp_neg(k * (vp - 0.5) * (vp - 0.5));
                    let ws = (asr[i].abs() * inv + p.floor) * exp_neg(k * (vs - 0.5) * (vs - 0.5));
                    let sum = wp + ws;
                    let m = ws / sum.max(f32::MIN_POSITIVE);
                    let m = if sum > 0.0 { m } else { 0.5 };
                    let cp = (vp >= p.clip_high) | (vp <= p.clip_low);
                    let cs = (vs >= p.clip_high) | (vs <= p.clip_low);
                    let m = if cp & !cs { 1.0 } else { m };
                    d[i] = if cs & !cp { 0.0 } else { m };
                }
            },
        );
    });
}

/// The kernel of [`channel_histograms`] on an unchecked `h × w × c` slice:
/// `c · 256` counts, channel-major.
pub(crate) fn histograms_of(s: &[u8], h: usize, w: usize, c: usize) -> Vec<u64> {
    let row = w * c;
    let v = reduce_rows(
        h,
        w,
        vec![0u64; 256 * c],
        |rows| {
            let src = &s[rows.start * row..rows.end * row];
            let mut t = vec![0u32; 256 * c];
            if c == 3 {
                // two tables per channel, alternating by pixel, so that equal
                // neighbours do not serialise on one counter
                let mut u = vec![0u32; 2 * 768];
                let (a, b) = u.split_at_mut(768);
                let mut pairs = src.chunks_exact(6);
                for px in &mut pairs {
                    a[px[0] as usize] += 1;
                    a[256 + px[1] as usize] += 1;
                    a[512 + px[2] as usize] += 1;
                    b[px[3] as usize] += 1;
                    b[256 + px[4] as usize] += 1;
                    b[512 + px[5] as usize] += 1;
                }
                let rest = pairs.remainder();
                if rest.len() == 3 {
                    a[rest[0] as usize] += 1;
                    a[256 + rest[1] as usize] += 1;
                    a[512 + rest[2] as usize] += 1;
                }
                for ((o, &x), &y) in t.iter_mut().zip(a.iter()).zip(b.iter()) {
                    *o = x + y;
                }
            } else {
                for px in src.chunks_exact(c.max(1)) {
                    for (ch, &x) in px.iter().enumerate() {
                        t[ch * 256 + x as usize] += 1;
                    }
                }
            }
            t.into_iter().map(u64::from).collect()
        },
        |mut a, b| {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
            a
        },
    );
    v
}

/// Pixels of an `(M, N)` or `(M, N, C)` `u8` frame whose luma (unit
/// scale) is at least `high` or at most `low`: the clipped-pixel count of a
/// stream's pre-check, in one pass without a luma plane. The luma is
/// [`luminance`](crate::color::luminance)'s (`f32`, Rec. 601) for three
/// channels, `v / 255` for one; other channel counts use the first.
///
/// ```
/// let f = ndarray::Array3::<u8>::from_shape_vec((1, 3, 3), vec![255, 255, 255, 0, 0, 0, 90, 90, 90]).unwrap();
/// assert_eq!(chromaseg::exposure::clipped_count(f.view(), 0.97, 0.03), 2);
/// ```
pub fn clipped_count(image: ArrayView3<'_, u8>, high: f32, low: f32) -> u64 {
    let (h, w, c) = image.dim();
    let img = image.as_standard_layout();
    let s = img.as_slice().expect("standard layout");
    let row = w * c;
    let (wr, wg, wb) = (
        (0.299 / 255.0) as f32,
        (0.587 / 255.0) as f32,
        (0.114 / 255.0) as f32,
    );
    let unit: [f32; 256] = std::array::from_fn(|i| i as f32 / 255.0);
    reduce_rows(
        h,
        w,
        0u64,
        |rows| {
            let src = &s[rows.start * row..rows.end * row];
            crate::fusion::wide(
                #[inline(always)]
                || {
                    let mut n = 0u64;
                    if c == 3 {
                        for px in src.chunks_exact(3) {
                            let y = wr * px[0] as f32 + wg * px[1] as f32 + wb * px[2] as f32;
                            n += ((y >= high) | (y <= low)) as u64;
                        }
                    } else {
                        for px in src.chunks_exact(c.max(1)) {
                            let y = unit[px[0] as usize];
                            n += ((y >= high) | (y <= low)) as u64;
                        }
                    }
                    n
                },
            )
        },
        |a, b| a + b,
    )
}

/// Histograms of each channel of an `(M, N, C)` u8 image: a `C × 256`
/// table of counts, row c for channel c.
///
/// # Example
/// ```
/// let img = ndarray::Array3::<u8>::from_shape_vec((1, 2, 2), vec![0, 255, 0, 7]).unwrap();
/// let h = chromaseg::exposure::channel_histograms(img.view());
/// assert_eq!((h[[0, 0]], h[[1, 255]], h[[1, 7]]), (2, 1, 1));
/// ```
pub fn channel_histograms(image: ArrayView3<'_, u8>) -> Array2<u64> {
    let (h, w, c) = image.dim();
    let img = image.as_standard_layout();
    let s = img.as_slice().expect("standard layout");
    let v = histograms_of(s, h, w, c);
    Array2::from_shape_vec((c, 256), v).expect("length matches")
}

/// Map each sample of an `(M, N, C)` u8 image through its channel's row of
/// a `C × 256` (or `1 × 256`, shared) table: out[y, x, c] = lut[c, v].
///
/// # Errors
/// [`Error::Shape`] when the table is not `C × 256` or `1 × 256`.
///
/// # Example
/// ```
/// let img = ndarray::Array3::<u8>::from_shape_vec((1, 1, 2), vec![1, 2]).unwrap();
/// let lut = ndarray::Array2::<f32>::from_shape_fn((2, 256), |(c, v)| (c * 1000 + v) as f32);
/// let out = chromaseg::exposure::apply_lut(img.view(), lut.view()).unwrap();
/// assert_eq!(out.into_raw_vec_and_offset().0, vec![1.0, 1002.0]);
/// ```
pub fn apply_lut(image: ArrayView3<'_, u8>, lut: ArrayView2<'_, f32>) -> Result<ndarray::Array3<f32>> {
    let (h, w, c) = image.dim();
    let rows = lut.dim().0;
    if lut.dim().1 != 256 || (rows != c && rows != 1) {
        return Err(Error::Shape {
            what: "lut",
            expected: format!("({c}, 256) or (1, 256)"),
            got: format!("{:?}", lut.dim()),
        });
    }
    let img = image.as_standard_layout();
    let s = img.as_slice().expect("standard layout");
    let t = lut.as_standard_layout();
    let t = t.as_slice().expect("standard layout");
    let row = w * c;
    let mut out = vec![0f32; h * row];
    for_each_dst_chunk(&mut out, row, w, |rows_, d| {
        let src = &s[rows_.start * row..rows_.end * row];
        if rows == 1 {
            let t: &[f32; 256] = t[..256].try_into().expect("256 entries");
            for (o, &v) in d.iter_mut().zip(src) {
                *o = t[v as usize];
            }
        } else if c == 3 {
            let (t0, rest) = t.split_at(256);
            let (t1, t2) = rest.split_at(256);
            let (t0, t1, t2): (&[f32; 256], &[f32; 256], &[f32; 256]) = (
                t0.try_into().expect("256"),
                t1.try_into().expect("256"),
                t2[..256].try_into().expect("256"),
            );
            for (op, sp) in d.chunks_exact_mut(3).zip(src.chunks_exact(3)) {
                op[0] = t0[sp[0] as usize];
                op[1] = t1[sp[1] as usize];
                op[2] = t2[sp[2] as usize];
            }
        } else {
            for (op, sp) in d.chunks_exact_mut(c).zip(src.chunks_exact(c)) {
                for (ch, (o, &v)) in op.iter_mut().zip(sp).enumerate() {
                    *o = t[ch * 256 + v as usize];
                }
            }
        }
    });
    Ok(ndarray::Array3::from_shape_vec((h, w, c), out).expect("length matches"))
}

/// The roll-off of restored values applied by [`finish_u8`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Protect {
    /// Values beyond this level (8-bit scale) are rolled off: above it for
    /// highlights, below `255 − knee` for shadows.
    pub knee: f32,
    /// The level the roll-off tends to (`255 − top` for shadows).
    pub top: f32,
    /// Highlights (`true`) or shadows.
    pub highlights: bool,
}

#[inline(always)]
fn soft(x: f32, p: &Protect) -> f32 {
    let span = p.top - p.knee;
    if p.highlights {
        if x > p.knee {
            return p.knee + span * (1.0 - exp_neg(-(x - p.knee) / span));
        }
    } else {
        let toe = 255.0 - p.knee;
        if x < toe {
            return toe - span * (1.0 - exp_neg(-(toe - x) / span));
        }
    }
    x
}

/// Turn a blended float image (8-bit scale, `(M, N, C)`) into u8: values
/// are optionally rolled off in proportion to the per-pixel weight `w`
/// (y = x + min(1, 2w)·(soft(x) − x), see [`Protect`]: wholly where the
/// secondary dominates, not at all where it has no weight), then rounded
/// half away from zero and clamped to 0–255; NaN becomes 0.
///
/// # Errors
/// [`Error::Shape`] when `w` is not `(M, N)`; [`Error::Parameter`] when
/// `top ≤ knee`.
///
/// # Example
/// ```
/// let x = ndarray::Array3::<f32>::from_shape_vec((1, 2, 1), vec![100.4, 300.0]).unwrap();
/// let out = chromaseg::exposure::finish_u8(x.view(), None, None).unwrap();
/// assert_eq!(out.into_raw_vec_and_offset().0, vec![100, 255]);
/// ```
pub fn finish_u8(
    x: ArrayView3<'_, f32>,
    w: Option<ArrayView2<'_, f32>>,
    protect: Option<Protect>,
) -> Result<ndarray::Array3<u8>> {
    let (h, wd, c) = x.dim();
    if let Some(p) = &protect {
        let ordered = p.knee.is_finite() && p.top.is_finite() && p.top > p.knee;
        if !ordered {
            return Err(Error::param(
                "protect",
                format!("top ({}) must exceed knee ({})", p.top, p.knee),
            ));
        }
    }
    let ws = match &w {
        Some(m) => {
            if m.dim() != (h, wd) {
                return Err(Error::Shape {
                    what: "weights",
                    expected: format!("({h}, {wd})"),
                    got: format!("{:?}", m.dim()),
                });
            }
            Some(m.as_standard_layout().into_owned())
        }
        None => None,
    };
    let xs = x.as_standard_layout();
    let xs = xs.as_slice().expect("standard layout");
    let wsl = ws.as_ref().map(|m| m.as_slice().expect("standard layout"));
    let mut out = vec![0u8; h * wd * c];
    finish_into(xs, wd, c, wsl, protect, &mut out);
    Ok(ndarray::Array3::from_shape_vec((h, wd, c), out).expect("length matches"))
}

/// The kernel of [`finish_u8`] on unchecked slices (`x`: `h · wd · c`
/// samples, `w`: `h · wd` weights, a checked `protect`), into `out`.
pub(crate) fn finish_into(
    xs: &[f32],
    wd: usize,
    c: usize,
    wsl: Option<&[f32]>,
    protect: Option<Protect>,
    out: &mut [u8],
) {
    let row = wd * c;
    for_each_dst_chunk(out, row, wd, |rows, d| {
        let off = rows.start * row;
        let wrow = wsl.map(|wv| &wv[rows.start * wd..rows.end * wd]);
        crate::fusion::wide(
            #[inline(always)]
            || finish_rows(&xs[off..off + d.len()], wrow, c, protect.as_ref(), d),
        )
    });
}

/// `f32 → u8` of whole rows with the optional roll-off (weighted by
/// `min(1, 2w)` when weights are given): the arithmetic of [`finish_u8`].
#[inline(always)]
pub(crate) fn finish_rows(
    src: &[f32],
    wrow: Option<&[f32]>,
    c: usize,
    protect: Option<&Protect>,
    d: &mut [u8],
) {
    let q = |v: f32| -> u8 {
        if v.is_nan() {
            0
        } else {
            (v + 0.5).clamp(0.0, 255.0) as u8
        }
    };
    match (protect, wrow) {
        (Some(p), Some(wrow)) => {
            for ((op, sp), &k) in d.chunks_exact_mut(c).zip(src.chunks_exact(c)).zip(wrow) {
                let k = (2.0 * k).min(1.0);
                for (o, &v) in op.iter_mut().zip(sp) {
                    *o = if k > 0.0 {
                        q(v + k * (soft(v, p) - v))
                    } else {
                        q(v)
                    };
                }
            }
        }
        (Some(p), None) => {
            for (o, &v) in d.iter_mut().zip(src) {
                *o = q(soft(v, p));
            }
        }
        _ => {
            for (o, &v) in d.iter_mut().zip(src) {
                *o = q(v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    #[test]
    fn finish_rounds_clamps_and_protects_by_weight() {
        let x = ndarray::Array3::from_shape_vec((1, 2, 3), vec![-3.0f32, 0.5, 254.6, 300.0, f32::NAN, 250.0])
            .unwrap();
        let out = finish_u8(x.view(), None, None).unwrap();
        assert_eq!(out.into_raw_vec_and_offset().0, vec![0, 1, 255, 255, 0, 250]);
        let p = Protect {
            knee: 200.0,
            top: 230.0,
            highlights: true,
        };
        let w = ndarray::array![[0.0f32, 0.5]];
        let out = finish_u8(x.view(), Some(w.view()), Some(p)).unwrap();
        let v = out.into_raw_vec_and_offset().0;
        assert_eq!(&v[..3], &[0, 1, 255]); // weight 0: untouched
        let expect = |x: f32| (200.0 + 30.0 * (1.0 - (-(x - 200.0) / 30.0).exp()) + 0.5) as u8;
        assert_eq!(v[3], expect(300.0));
        assert_eq!(v[5], expect(250.0));
        let bad = Protect {
            knee: 200.0,
            top: 100.0,
            highlights: true,
        };
        assert!(finish_u8(x.view(), None, Some(bad)).is_err());
    }

    #[test]
    fn lut_rows_per_channel_and_shared() {
        let img = ndarray::Array3::<u8>::from_shape_fn((2, 3, 3), |(y, x, c)| (y * 9 + x * 3 + c) as u8);
        let lut = ndarray::Array2::<f32>::from_shape_fn((3, 256), |(c, v)| (c * 1000 + v) as f32);
        let out = apply_lut(img.view(), lut.view()).unwrap();
        for ((y, x, c), &v) in out.indexed_iter() {
            assert_eq!(v, (c * 1000) as f32 + img[[y, x, c]] as f32);
        }
        let shared = ndarray::Array2::<f32>::from_shape_fn((1, 256), |(_, v)| v as f32 * 2.0);
        let out = apply_lut(img.view(), shared.view()).unwrap();
        assert!(out.iter().zip(img.iter()).all(|(&o, &i)| o == 2.0 * i as f32));
        assert!(apply_lut(img.view(), ndarray::Array2::<f32>::zeros((2, 256)).view()).is_err());
    }

    #[test]
    fn constant_frame_is_low_activity() {
        let f = Array2::from_elem((3, 4), 1.0f32);
        let a = Array2::zeros((3, 4));
        let c = saturation_classes(f.view(), a.view(), &SaturationParams::default()).unwrap();
        assert_eq!(c.over, 12);
        let f = Array2::from_elem((3, 4), 0.5f32);
        let c = saturation_classes(f.view(), a.view(), &SaturationParams::default()).unwrap();
        assert_eq!((c.over, c.under), (0, 0));
    }

    #[test]
    fn shapes_are_checked() {
        let f = Array2::<f32>::zeros((3, 4));
        let a = Array2::<f32>::zeros((4, 3));
        assert!(saturation_classes(f.view(), a.view(), &SaturationParams::default()).is_err());
        assert!(fusion_weights(f.view(), f.view(), f.view(), a.view(), &WeightParams::default()).is_err());
    }

    #[test]
    fn weights_favour_the_active_well_exposed_frame() {
        let fp = ndarray::array![[0.9f32]];
        let fs = ndarray::array![[0.5f32]];
        let ap = ndarray::array![[0.0f32]];
        let as_ = ndarray::array![[1.0f32]];
        let p = WeightParams::default();
        let m = fusion_weights(fp.view(), fs.view(), ap.view(), as_.view(), &p).unwrap();
        let wp = 0.02 * (-(0.4f32 * 0.4) / (2.0 * 0.04)).exp();
        let ws = 1.02f32;
        assert!((m[[0, 0]] - ws / (ws + wp)).abs() < 1e-6);
        for i in 0..=2000 {
            let x = -(i as f64) * 0.043; // 0 .. −86
            let e = x.exp();
            let got = f64::from(exp_neg(x as f32));
            assert!(
                (got - e).abs() <= 4e-7 * (1.0 - x) * e + 1e-38,
                "{x}: {got} vs {e}"
            );
        }
    }
}
