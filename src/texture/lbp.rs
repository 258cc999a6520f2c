//! Circular-neighbourhood operators: LBP with its mappings (D.1), CS-LBP
//! (D.2) and OC-LBP (D.8).

use super::{finite_at_least, run_kernel, Border, Code, CodeImage, Padded, RowKernel};
use crate::error::{Error, Result};
use ndarray::{Array3, ArrayView3};

/// Denominator of the 5-decimal sample offsets (scikit-image rounds them
/// with `np.round(x, 5)`).
const GRID: i64 = 100_000;
/// Sum of the four bilinear weights (`GRID²`): samples are scaled by it so
/// that every product and sum is an integer below 2⁵³, exact in `f64`.
const SCALE: f64 = (GRID * GRID) as f64;
/// Largest accepted radius.
const MAX_RADIUS: f64 = 64.0;

/// How the `P` neighbours are sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Sampling {
    /// On the circle of radius `R`, bilinearly interpolated (scikit-image,
    /// Oulu `lbp.m`).
    #[default]
    Circular,
    /// The 8 pixels at Chebyshev distance `R` (integer) in the 8 compass
    /// directions, no interpolation (`P = 8` only; `R = 1` is the 3×3
    /// square).
    Square,
}

/// The label mapping applied to the raw `P`-bit LBP code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LbpMethod {
    /// The raw code, `0 .. 2^P − 1`.
    #[default]
    Default,
    /// Rotation invariant (ri): the minimum over the `P` circular rotations
    /// (values up to `2^P − 1`, 36 distinct for `P = 8`).
    Ror,
    /// Rotation-invariant uniform (riu2): the number of ones of a uniform
    /// code (at most 2 circular 0/1 transitions), `P + 1` for the others;
    /// `P + 2` labels.
    Uniform,
    /// Uniform (u2) with scikit-image's `'nri_uniform'` label order:
    /// 0 for all zeros, `P(P−1) + 1` for all ones, `1 + (n−1)·P + rot` for
    /// `n` ones rotated by `rot`, `P(P−1) + 2` for non-uniform codes.
    NriUniform,
    /// Uniform (u2) with the Oulu `getmapping(P, 'u2')` order: uniform codes
    /// numbered 0, 1, 2, … in increasing code order, non-uniform codes
    /// `P(P−1) + 2`.
    U2,
}

/// Parameters of [`lbp`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LbpParams {
    /// Number of neighbours `P`, 4..=16 (8 for square sampling).
    pub points: usize,
    /// Radius `R`, in `(0, 64]` (a positive integer for square sampling).
    pub radius: f64,
    /// The label mapping.
    pub method: LbpMethod,
    /// Circular (interpolated) or square sampling.
    pub sampling: Sampling,
    /// The border rule.
    pub border: Border,
}

impl Default for LbpParams {
    fn default() -> Self {
        LbpParams {
            points: 8,
            radius: 1.0,
            method: LbpMethod::Default,
            sampling: Sampling::Circular,
            border: Border::Nearest,
        }
    }
}

/// Parameters of [`cs_lbp`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CsLbpParams {
    /// Number of neighbours `P`, even, 4..=16.
    pub points: usize,
    /// Radius `R`, in `(0, 64]`.
    pub radius: f64,
    /// `T ≥ 0` on the 8-bit scale: bit `i` is set iff `g_i − g_{i+P/2} > T`.
    pub threshold: f64,
    /// The border rule.
    pub border: Border,
}

impl Default for CsLbpParams {
    fn default() -> Self {
        CsLbpParams {
            points: 8,
            radius: 1.0,
            threshold: 0.0,
            border: Border::Nearest,
        }
    }
}

/// Parameters of [`oc_lbp`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OcLbpParams {
    /// Number of neighbours `P`, a multiple of 4 in 4..=16.
    pub points: usize,
    /// Radius `R`, in `(0, 64]`.
    pub radius: f64,
    /// The border rule.
    pub border: Border,
}

impl Default for OcLbpParams {
    fn default() -> Self {
        OcLbpParams {
            points: 8,
            radius: 1.0,
            border: Border::Nearest,
        }
    }
}

/// A neighbour's position: row `r + row + drow / GRID`, column
/// `c + col + dcol / GRID`, with `0 ≤ drow, dcol < GRID`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Geo {
    row: i64,
    drow: i64,
    col: i64,
    dcol: i64,
}

fn check_radius(radius: f64) -> Result<f64> {
    if !radius.is_finite() || radius <= 0.0 || radius > MAX_RADIUS {
        return Err(Error::param(
            "R",
            format!("expected a radius in (0, {MAX_RADIUS}], got {radius}"),
        ));
    }
    Ok(radius)
}

fn check_points(points: usize, multiple: usize) -> Result<usize> {
    if !(4..=16).contains(&points) || points % multiple != 0 {
        let what = match multiple {
            1 => String::new(),
            2 => " and even".into(),
            m => format!(" and a multiple of {m}"),
        };
        return Err(Error::param(
            "P",
            format!("expected 4 <= P <= 16{what}, got {points}"),
        ));
    }
    Ok(points)
}

/// The circle's neighbours (scikit-image's offsets rounded to 5 decimals).
fn circle(points: usize, radius: f64) -> Vec<Geo> {
    (0..points)
        .map(|p| {
            let a = 2.0 * std::f64::consts::PI * p as f64 / points as f64;
            let nr = (-radius * a.sin() * GRID as f64).round_ties_even() as i64;
            let nc = (radius * a.cos() * GRID as f64).round_ties_even() as i64;
            Geo {
                row: nr.div_euclid(GRID),
                drow: nr.rem_euclid(GRID),
                col: nc.div_euclid(GRID),
                dcol: nc.rem_euclid(GRID),
            }
        })
        .collect()
}

/// The square's 8 neighbours at Chebyshev distance `r`, in LBP order.
fn square(r: i64) -> Vec<Geo> {
    [
        (0, 1),
        (-1, 1),
        (-1, 0),
        (-1, -1),
        (0, -1),
        (1, -1),
        (1, 0),
        (1, 1),
    ]
    .iter()
    .map(|&(dy, dx)| Geo {
        row: dy * r,
        drow: 0,
        col: dx * r,
        dcol: 0,
    })
    .collect()
}

/// Padding margin that keeps every corner inside the padded plane.
fn margin(geo: &[Geo]) -> usize {
    geo.iter()
        .map(|g| {
            // Interpolated samples also read row + 1 and column + 1.
            let e = (g.drow != 0 || g.dcol != 0) as i64;
            g.row.abs().max(g.row + e).max(g.col.abs()).max(g.col + e)
        })
        .max()
        .unwrap_or(1) as usize
}

/// The bilinear corners of a neighbour: `(row, col)` offsets from the
/// centre and integer weights summing to `SCALE`.
fn corners(g: &Geo) -> Vec<((i64, i64), i64)> {
    let (wr1, wc1) = (g.drow, g.dcol);
    let (wr0, wc0) = (GRID - wr1, GRID - wc1);
    if wr1 == 0 && wc1 == 0 {
        return vec![((g.row, g.col), GRID * GRID)];
    }
    vec![
        ((g.row, g.col), wr0 * wc0),
        ((g.row, g.col + 1), wr0 * wc1),
        ((g.row + 1, g.col), wr1 * wc0),
        ((g.row + 1, g.col + 1), wr1 * wc1),
    ]
}

fn gcd(a: i64, b: i64) -> i64 {
    if b == 0 {
        a.abs()
    } else {
        gcd(b, a % b)
    }
}

/// A bit test `Σ_k w_k·(v_k − g_c) > thr` on the raw samples `v_k` at
/// offsets `off_k` from the centre `g_c`: exact, in `i32` when the reduced
/// weights allow it (LBP(8, 1), every square offset), else in `f64` (whose
/// integer arithmetic below 2⁵³ is exact as well).
#[derive(Clone, Debug)]
enum Form {
    /// A single neighbour at `off`: `v ≥ g_c`.
    Ge(isize),
    /// `i32`, `len ≤ 4` terms (unused ones have weight 0 at offset 0).
    I32x4 {
        len: usize,
        off: [isize; 4],
        wt: [i32; 4],
        thr: i32,
    },
    /// `i32` accumulation, any number of terms.
    I32 { terms: Vec<(isize, i32)>, thr: i32 },
    /// `f64` accumulation.
    F64 { terms: Vec<(isize, f64)>, thr: f64 },
}

impl Form {
    /// `terms`: `(offset, weight)` in `SCALE` units; the test is
    /// `Σ w·(v − g_c) > thr_scaled`, or `≥ 0` when `thr_scaled` is `None`.
    fn new(terms: &[((i64, i64), i64)], stride: usize, thr_scaled: Option<f64>) -> Form {
        // Merge equal offsets; drop the centre (v − g_c = 0) and zero weights.
        let mut merged: Vec<((i64, i64), i64)> = Vec::new();
        for &(o, w) in terms {
            match merged.iter_mut().find(|(m, _)| *m == o) {
                Some(e) => e.1 += w,
                None => merged.push((o, w)),
            }
        }
        merged.retain(|&(o, w)| o != (0, 0) && w != 0);
        let off = |(r, c): (i64, i64)| r as isize * stride as isize + c as isize;
        if thr_scaled.is_none() && merged.len() == 1 && merged[0].1 > 0 {
            return Form::Ge(off(merged[0].0));
        }
        let g = merged.iter().fold(0, |g, &(_, w)| gcd(g, w)).max(1);
        let sum: i64 = merged.iter().map(|&(_, w)| (w / g).abs()).sum();
        // For integer sums E: E >= 0 ⇔ E > −1; E·g > t ⇔ E > ⌊t / g⌋.
        let thr_i = thr_scaled.map_or(-1.0, |t| (t / g as f64).floor());
        if sum * 255 <= i32::MAX as i64 && thr_i.abs() <= i32::MAX as f64 {
            let terms: Vec<(isize, i32)> = merged.iter().map(|&(o, w)| (off(o), (w / g) as i32)).collect();
            if terms.len() <= 4 {
                let (mut o4, mut w4) = ([0isize; 4], [0i32; 4]);
                for (i, &(o, w)) in terms.iter().enumerate() {
                    (o4[i], w4[i]) = (o, w);
                }
                return Form::I32x4 {
                    len: terms.len(),
                    off: o4,
                    wt: w4,
                    thr: thr_i as i32,
                };
            }
            return Form::I32 {
                terms,
                thr: thr_i as i32,
            };
        }
        Form::F64 {
            terms: merged.iter().map(|&(o, w)| (off(o), w as f64)).collect(),
            thr: thr_scaled.unwrap_or(-0.5),
        }
    }
}

/// `dst |= [Σ_{k<N} wt_k·(v_k − g_c) > thr] << sh` over a block, the `N`
/// terms fused in one loop.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn small<const N: usize>(
    pad: &Padded,
    st: usize,
    ce: &[u8],
    off: &[isize; 4],
    wt: &[i32; 4],
    thr: i32,
    sh: u16,
    dst: &mut [u16],
) {
    let n = ce.len();
    let v: [&[u8]; N] = std::array::from_fn(|k| pad.at(st, off[k], n));
    for x in 0..n {
        let c = ce[x] as i32;
        let mut s = 0i32;
        for k in 0..N {
            s += wt[k] * (v[k][x] as i32 - c);
        }
        dst[x] |= ((s > thr) as u16) << sh;
    }
}

/// Sets bit `bit[i]` of plane `plane[i]` where form `i` holds.
struct FormBits {
    forms: Vec<Form>,
    plane: Vec<usize>,
    bit: Vec<u16>,
    planes: usize,
}

impl RowKernel for FormBits {
    type C = u16;

    fn planes(&self) -> usize {
        self.planes
    }

    #[inline(always)]
    fn row(&self, pad: &Padded, start: usize, codes: &mut [u16]) {
        // Accumulators per block of pixels stay in L1.
        const BLK: usize = 512;
        let w = pad.w;
        let mut acc_i = [0i32; BLK];
        let mut acc_f = [0f64; BLK];
        let mut x0 = 0;
        while x0 < w {
            let n = BLK.min(w - x0);
            let st = start + x0;
            let ce = pad.at(st, 0, n);
            for (i, form) in self.forms.iter().enumerate() {
                let sh = self.bit[i];
                let dst = &mut codes[self.plane[i] * w + x0..][..n];
                match form {
                    Form::Ge(off) => {
                        for ((d, &v), &c) in dst.iter_mut().zip(pad.at(st, *off, n)).zip(ce) {
                            *d |= ((v >= c) as u16) << sh;
                        }
                    }
                    Form::I32x4 { len, off, wt, thr } => match len {
                        2 => small::<2>(pad, st, ce, off, wt, *thr, sh, dst),
                        3 => small::<3>(pad, st, ce, off, wt, *thr, sh, dst),
                        _ => small::<4>(pad, st, ce, off, wt, *thr, sh, dst),
                    },
                    Form::I32 { terms, thr } => {
                        let acc = &mut acc_i[..n];
                        acc.fill(0);
                        for &(off, wt) in terms {
                            for ((a, &v), &c) in acc.iter_mut().zip(pad.at(st, off, n)).zip(ce) {
                                *a += wt * (v as i32 - c as i32);
                            }
                        }
                        for (d, &a) in dst.iter_mut().zip(&*acc) {
                            *d |= ((a > *thr) as u16) << sh;
                        }
                    }
                    Form::F64 { terms, thr } => {
                        let acc = &mut acc_f[..n];
                        acc.fill(0.0);
                        for &(off, wt) in terms {
                            for ((a, &v), &c) in acc.iter_mut().zip(pad.at(st, off, n)).zip(ce) {
                                *a += wt * (v as i32 - c as i32) as f64;
                            }
                        }
                        for (d, &a) in dst.iter_mut().zip(&*acc) {
                            *d |= ((a > *thr) as u16) << sh;
                        }
                    }
                }
            }
            x0 += n;
        }
    }
}

/// Number of labels of an LBP method for `P` neighbours (bins per plane).
///
/// # Errors
/// [`Error::Parameter`] when `P` is outside 4..=16.
///
/// ```
/// use chromaseg::texture::{lbp_bins, LbpMethod};
/// assert_eq!(lbp_bins(8, LbpMethod::Default).unwrap(), 256);
/// assert_eq!(lbp_bins(8, LbpMethod::Uniform).unwrap(), 10);
/// assert_eq!(lbp_bins(8, LbpMethod::U2).unwrap(), 59);
/// ```
pub fn lbp_bins(points: usize, method: LbpMethod) -> Result<usize> {
    let p = check_points(points, 1)?;
    Ok(match method {
        LbpMethod::Default | LbpMethod::Ror => 1 << p,
        LbpMethod::Uniform => p + 2,
        LbpMethod::NriUniform | LbpMethod::U2 => p * (p - 1) + 3,
    })
}

/// Circular 0/1 transitions of a `p`-bit code.
fn transitions(code: u32, p: usize) -> u32 {
    let rot = ((code << 1) | (code >> (p - 1))) & ((1u32 << p) - 1);
    (code ^ rot).count_ones()
}

/// The label of every raw `P`-bit code under `method` (a table of `2^P`
/// entries; the identity for [`LbpMethod::Default`]).
///
/// # Errors
/// [`Error::Parameter`] when `P` is outside 4..=16.
///
/// ```
/// use chromaseg::texture::{lbp_mapping, LbpMethod};
/// let u2 = lbp_mapping(8, LbpMethod::U2).unwrap();
/// assert_eq!((u2[2], u2[8], u2[5]), (2, 7, 58)); // 5 = 0b101 is not uniform
/// let nri = lbp_mapping(8, LbpMethod::NriUniform).unwrap();
/// assert_eq!((nri[2], nri[8]), (8, 6)); // scikit-image's order
/// ```
pub fn lbp_mapping(points: usize, method: LbpMethod) -> Result<Vec<u16>> {
    let p = check_points(points, 1)?;
    let n = 1u32 << p;
    let mask = n - 1;
    let non_uniform = (p * (p - 1) + 2) as u16;
    let mut next_u2 = 0u16;
    Ok((0..n)
        .map(|code| {
            let uniform = transitions(code, p) <= 2;
            match method {
                LbpMethod::Default => code as u16,
                LbpMethod::Ror => (0..p)
                    .map(|k| ((code >> k) | (code << (p - k))) & mask)
                    .min()
                    .unwrap_or(code) as u16,
                LbpMethod::Uniform => {
                    if uniform {
                        code.count_ones() as u16
                    } else {
                        (p + 1) as u16
                    }
                }
                LbpMethod::U2 => {
                    if uniform {
                        next_u2 += 1;
                        next_u2 - 1
                    } else {
                        non_uniform
                    }
                }
                LbpMethod::NriUniform => {
                    if !uniform {
                        return non_uniform;
                    }
                    let ones = code.count_ones() as usize;
                    if ones == 0 {
                        return 0;
                    }
                    if ones == p {
                        return (p * (p - 1) + 1) as u16;
                    }
                    // scikit-image: first set bit and first clear bit.
                    let first_one = (0..p).find(|&i| code >> i & 1 == 1).unwrap_or(0);
                    let first_zero = (0..p).find(|&i| code >> i & 1 == 0).unwrap_or(0);
                    let rot = if first_one == 0 {
                        ones - first_zero
                    } else {
                        p - first_one
                    };
                    (1 + (ones - 1) * p + rot) as u16
                }
            }
        })
        .collect())
}

fn sign_bits<O: Code>(
    img: ArrayView3<u8>,
    geo: Vec<Geo>,
    border: Border,
    plane: Vec<usize>,
    bit: Vec<u16>,
    planes: usize,
    table: Option<&[u16]>,
) -> Result<Array3<O>> {
    let pad = Padded::new(img, margin(&geo), border)?;
    let kern = FormBits {
        forms: geo
            .iter()
            .map(|g| Form::new(&corners(g), pad.stride, None))
            .collect(),
        plane,
        bit,
        planes,
    };
    Ok(run_kernel(&pad, &kern, table))
}

/// Local binary patterns of every channel (sheet D.1):
/// `LBP = Σ_p s(g_p − g_c)·2^p` with `s(x) = 1` iff `x ≥ 0`, then the
/// label mapping of `params.method`.
///
/// # Arguments
/// * `img` — `(H, W, C)` 8-bit image.
/// * `params` — `P`, `R`, mapping, sampling and border rule.
///
/// Returns `(H, W, C)` codes: `u8` when the method has at most 256 labels
/// (see [`lbp_bins`]), else `u16`.
///
/// # Errors
/// [`Error::Empty`] for an image without pixels, [`Error::Parameter`] for
/// `P` outside 4..=16, `R` outside `(0, 64]`, or square sampling with
/// `P ≠ 8` or a non-integer `R`.
///
/// # Example
/// ```
/// use chromaseg::texture::{lbp, CodeImage, LbpParams};
/// use ndarray::Array3;
/// let mut img = Array3::<u8>::from_elem((3, 3, 1), 10);
/// img[[1, 2, 0]] = 50; // east neighbour brighter, the rest equal
/// let CodeImage::U8(codes) = lbp(img.view(), &LbpParams::default()).unwrap() else { panic!() };
/// assert_eq!(codes[[1, 1, 0]], 255); // flat neighbours count as >= (bit p = 1)
/// img[[1, 2, 0]] = 0; // east darker: bit 0 and the diagonals sampling it (1, 7) clear
/// let CodeImage::U8(codes) = lbp(img.view(), &LbpParams::default()).unwrap() else { panic!() };
/// assert_eq!(codes[[1, 1, 0]], 0b0111_1100);
/// ```
pub fn lbp(img: ArrayView3<u8>, params: &LbpParams) -> Result<CodeImage> {
    let p = check_points(params.points, 1)?;
    let r = check_radius(params.radius)?;
    let geo = match params.sampling {
        Sampling::Circular => circle(p, r),
        Sampling::Square => {
            if p != 8 {
                return Err(Error::param("P", format!("square sampling needs P = 8, got {p}")));
            }
            if r.fract() != 0.0 {
                return Err(Error::param(
                    "R",
                    format!("square sampling needs an integer radius, got {r}"),
                ));
            }
            square(r as i64)
        }
    };
    let table = match params.method {
        LbpMethod::Default => None,
        m => Some(lbp_mapping(p, m)?),
    };
    let bins = lbp_bins(p, params.method)?;
    let plane = vec![0; p];
    let bit: Vec<u16> = (0..p as u16).collect();
    if bins <= 256 {
        sign_bits::<u8>(img, geo, params.border, plane, bit, 1, table.as_deref()).map(CodeImage::U8)
    } else {
        sign_bits::<u16>(img, geo, params.border, plane, bit, 1, table.as_deref()).map(CodeImage::U16)
    }
}

/// Centre-symmetric LBP of every channel (sheet D.2):
/// `Σ_{i<P/2} s(g_i − g_{i+P/2})·2^i` with `s(x) = 1` iff `x > T`
/// (strict), on circularly sampled neighbours.
///
/// Returns `(H, W, C)` codes in `0 .. 2^(P/2) − 1`.
///
/// # Errors
/// [`Error::Empty`], or [`Error::Parameter`] for `P` not even in 4..=16,
/// `R` outside `(0, 64]`, or `T` negative or not finite.
///
/// # Example
/// ```
/// use chromaseg::texture::{cs_lbp, CsLbpParams};
/// use ndarray::Array3;
/// let mut img = Array3::<u8>::from_elem((3, 3, 1), 10);
/// assert_eq!(cs_lbp(img.view(), &CsLbpParams::default()).unwrap()[[1, 1, 0]], 0); // ties: 0
/// img[[1, 2, 0]] = 20; // east (p = 0) > west (p = 4); up-right (1, interpolated) > down-left (5)
/// assert_eq!(cs_lbp(img.view(), &CsLbpParams::default()).unwrap()[[1, 1, 0]], 0b0011);
/// ```
pub fn cs_lbp(img: ArrayView3<u8>, params: &CsLbpParams) -> Result<Array3<u8>> {
    let p = check_points(params.points, 2)?;
    let r = check_radius(params.radius)?;
    let t = finite_at_least("threshold", params.threshold, 0.0)?.min(256.0);
    let geo = circle(p, r);
    let pad = Padded::new(img, margin(&geo), params.border)?;
    let half = p / 2;
    let forms = (0..half)
        .map(|i| {
            let mut terms = corners(&geo[i]);
            terms.extend(corners(&geo[i + half]).into_iter().map(|(o, w)| (o, -w)));
            Form::new(&terms, pad.stride, Some(t * SCALE))
        })
        .collect();
    let kern = FormBits {
        forms,
        plane: vec![0; half],
        bit: (0..half as u16).collect(),
        planes: 1,
    };
    Ok(run_kernel(&pad, &kern, None))
}

/// Orthogonal combination of LBP of every channel (sheet D.8): the `P`
/// neighbours split into `P/4` groups `{i, i + P/4, i + P/2, i + 3P/4}`,
/// each coded like an LBP (`≥`, circular sampling) into 4 bits, bit `j`
/// for neighbour `i + j·P/4`.
///
/// Returns `(H, W, C·P/4)` codes in `0..=15`, plane `c·P/4 + i` for group
/// `i` of channel `c`.
///
/// # Errors
/// [`Error::Empty`], or [`Error::Parameter`] for `P` not a multiple of 4
/// in 4..=16 or `R` outside `(0, 64]`.
///
/// # Example
/// ```
/// use chromaseg::texture::{oc_lbp, OcLbpParams};
/// use ndarray::Array3;
/// let mut img = Array3::<u8>::from_elem((3, 3, 1), 10);
/// img[[0, 1, 0]] = 0; // north (p = 2: group 0, bit 1) darker, and so the
/// // interpolated diagonals next to it (p = 1, 3: group 1, bits 0 and 1)
/// let codes = oc_lbp(img.view(), &OcLbpParams::default()).unwrap();
/// assert_eq!((codes[[1, 1, 0]], codes[[1, 1, 1]]), (0b1101, 0b1100));
/// ```
pub fn oc_lbp(img: ArrayView3<u8>, params: &OcLbpParams) -> Result<Array3<u8>> {
    let p = check_points(params.points, 4)?;
    let r = check_radius(params.radius)?;
    let groups = p / 4;
    let plane = (0..p).map(|q| q % groups).collect();
    let bit = (0..p).map(|q| (q / groups) as u16).collect();
    sign_bits::<u8>(img, circle(p, r), params.border, plane, bit, groups, None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    fn distinct(t: &[u16]) -> usize {
        t.iter().collect::<BTreeSet<_>>().len()
    }

    #[test]
    fn mapping_label_counts() {
        assert_eq!(distinct(&lbp_mapping(8, LbpMethod::U2).unwrap()), 59);
        assert_eq!(distinct(&lbp_mapping(8, LbpMethod::NriUniform).unwrap()), 59);
        assert_eq!(distinct(&lbp_mapping(8, LbpMethod::Uniform).unwrap()), 10);
        assert_eq!(distinct(&lbp_mapping(8, LbpMethod::Ror).unwrap()), 36);
        assert_eq!(distinct(&lbp_mapping(8, LbpMethod::Default).unwrap()), 256);
        for p in 4..=16 {
            for m in [LbpMethod::U2, LbpMethod::NriUniform, LbpMethod::Uniform] {
                let t = lbp_mapping(p, m).unwrap();
                let bins = lbp_bins(p, m).unwrap();
                assert_eq!(distinct(&t), bins, "P = {p}, {m:?}");
                assert!(t.iter().all(|&v| (v as usize) < bins));
            }
        }
    }

    #[test]
    fn u2_and_nri_are_permutations_and_ror_is_minimal() {
        let u2 = lbp_mapping(8, LbpMethod::U2).unwrap();
        let nri = lbp_mapping(8, LbpMethod::NriUniform).unwrap();
        let mut perm = std::collections::BTreeMap::new();
        for (a, b) in u2.iter().zip(&nri) {
            assert_eq!(*perm.entry(*a).or_insert(*b), *b);
        }
        let ror = lbp_mapping(8, LbpMethod::Ror).unwrap();
        assert_eq!((ror[0b1000_0000], ror[0b0110_0000], ror[255]), (1, 3, 255));
        assert_eq!(lbp_mapping(8, LbpMethod::Uniform).unwrap()[0b0111_0000], 3);
    }

    #[test]
    fn circle_offsets_match_the_sheet() {
        let g = circle(8, 1.0);
        assert_eq!(
            g[0],
            Geo {
                row: 0,
                drow: 0,
                col: 1,
                dcol: 0
            }
        );
        assert_eq!(
            g[2],
            Geo {
                row: -1,
                drow: 0,
                col: 0,
                dcol: 0
            }
        );
        // p = 1: (-0.70711, +0.70711).
        assert_eq!(
            g[1],
            Geo {
                row: -1,
                drow: 29289,
                col: 0,
                dcol: 70711
            }
        );
        assert_eq!(margin(&g), 1);
        assert_eq!(margin(&circle(8, 1.5)), 2);
    }

    #[test]
    fn degenerate_images_and_bad_parameters() {
        for (h, w) in [(1, 1), (1, 7), (7, 1)] {
            let img = ndarray::Array3::<u8>::from_elem((h, w, 2), 9);
            for border in [Border::Nearest, Border::Constant] {
                let p = LbpParams {
                    border,
                    ..LbpParams::default()
                };
                let c = lbp(img.view(), &p).unwrap().to_u16();
                assert_eq!(c.dim(), (h, w, 2));
                if border == Border::Nearest {
                    assert!(c.iter().all(|&v| v == 255));
                }
            }
        }
        let img = ndarray::Array3::<u8>::zeros((0, 3, 1));
        assert!(matches!(
            lbp(img.view(), &LbpParams::default()),
            Err(Error::Empty { .. })
        ));
        let img = ndarray::Array3::<u8>::zeros((3, 3, 1));
        for p in [
            LbpParams {
                points: 3,
                ..LbpParams::default()
            },
            LbpParams {
                radius: 0.0,
                ..LbpParams::default()
            },
            LbpParams {
                radius: f64::NAN,
                ..LbpParams::default()
            },
            LbpParams {
                sampling: Sampling::Square,
                points: 12,
                ..LbpParams::default()
            },
            LbpParams {
                sampling: Sampling::Square,
                radius: 1.5,
                ..LbpParams::default()
            },
        ] {
            assert!(matches!(lbp(img.view(), &p), Err(Error::Parameter { .. })));
        }
        let bad = CsLbpParams {
            points: 6,
            threshold: -1.0,
            ..CsLbpParams::default()
        };
        assert!(cs_lbp(img.view(), &bad).is_err());
        assert!(oc_lbp(
            img.view(),
            &OcLbpParams {
                points: 6,
                ..OcLbpParams::default()
            }
        )
        .is_err());
    }

    #[test]
    fn thread_count_does_not_change_codes() {
        let mut img = ndarray::Array3::<u8>::zeros((300, 200, 3));
        let mut s = 12345u32;
        img.iter_mut().for_each(|v| {
            s = s.wrapping_mul(1_103_515_245).wrapping_add(12345);
            *v = (s >> 24) as u8;
        });
        let p = LbpParams {
            radius: 1.5,
            method: LbpMethod::U2,
            ..LbpParams::default()
        };
        let run = |t: usize| {
            let pool = std::sync::Arc::new(rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap());
            crate::parallel::with_pool(pool, || lbp(img.view(), &p).unwrap())
        };
        assert_eq!(run(1), run(3));
    }
}
