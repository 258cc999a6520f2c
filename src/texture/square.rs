//! 3×3 square-neighbourhood operators: LTP (D.3), ILTP (D.4), LQP (D.5)
//! and Huang's 3D-LBP (D.6).
//!
//! The eight neighbours are in LBP order: `p = 0` east, then
//! counter-clockwise (north-east, north, north-west, west, south-west,
//! south, south-east), bit `p` with weight `2^p`. All arithmetic is on
//! integers, so the tie rules hold exactly.

use super::{finite_at_least, lbp_mapping, run_kernel, Border, LbpMethod, Padded, RowKernel};
use crate::error::{Error, Result};
use ndarray::{Array3, ArrayView3};

/// `(row, col)` offsets of the 8 neighbours, in LBP order.
const SQUARE: [(isize, isize); 8] = [
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
    (1, 0),
    (1, 1),
];

fn offsets(stride: usize) -> [isize; 8] {
    SQUARE.map(|(dy, dx)| dy * stride as isize + dx)
}

/// Thresholds compare with integer differences: `d ≥ t ⇔ d ≥ ⌈t⌉`; and
/// since |d| ≤ 255 (ILTP: ≤ 2040 after scaling), clamping keeps them in
/// `i16`.
fn ceil_clamped(t: f64, max: i16) -> i16 {
    t.ceil().min(max as f64) as i16
}

/// Label mapping of the two LTP codes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LtpMapping {
    /// The raw 8-bit codes (256 bins per plane).
    #[default]
    None,
    /// The Oulu `getmapping(8, 'u2')` labels (59 bins per plane).
    U2,
}

/// Parameters of [`ltp`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LtpParams {
    /// `t ≥ 0` on the 8-bit scale (default 5).
    pub threshold: f64,
    /// The label mapping applied to both codes.
    pub mapping: LtpMapping,
    /// The border rule.
    pub border: Border,
}

impl Default for LtpParams {
    fn default() -> Self {
        LtpParams {
            threshold: 5.0,
            mapping: LtpMapping::None,
            border: Border::Nearest,
        }
    }
}

/// Parameters of [`iltp`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IltpParams {
    /// `t ≥ 0` on the 8-bit scale (default 5).
    pub threshold: f64,
    /// The border rule.
    pub border: Border,
}

impl Default for IltpParams {
    fn default() -> Self {
        IltpParams {
            threshold: 5.0,
            border: Border::Nearest,
        }
    }
}

/// Parameters of [`lqp`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LqpParams {
    /// `(τ1, τ2)` with `0 < τ1 < τ2`, on the 8-bit scale (default (3, 10)).
    pub thresholds: (f64, f64),
    /// The border rule.
    pub border: Border,
}

impl Default for LqpParams {
    fn default() -> Self {
        LqpParams {
            thresholds: (3.0, 10.0),
            border: Border::Nearest,
        }
    }
}

/// Parameters of [`lbp3d`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lbp3dParams {
    /// Quantisation step `q ≥ 1` of the magnitudes: `min(⌊|DD| / q⌋, 7)`.
    pub step: u32,
    /// The border rule.
    pub border: Border,
}

impl Default for Lbp3dParams {
    fn default() -> Self {
        Lbp3dParams {
            step: 1,
            border: Border::Nearest,
        }
    }
}

/// `x ≥ t` for `x ∈ 0..=255` as `x > t − 1` in `u8` (`t ≥ 1`; `t ≥ 256`
/// never holds).
fn ge_u8(t: i16) -> u8 {
    (t.clamp(1, 256) - 1) as u8
}

/// LTP: bit `p` of plane 0 when `d ≥ t`, of plane 1 when `d ≤ −t`; in
/// `u8` lanes with `v ⊖ c` (saturating) for `d ≥ t ≥ 1`.
struct Ternary {
    t: i16,
}

impl RowKernel for Ternary {
    type C = u8;

    fn planes(&self) -> usize {
        2
    }

    #[inline(always)]
    fn row(&self, pad: &Padded, start: usize, codes: &mut [u8]) {
        let ce = pad.at(start, 0, pad.w);
        let (up, lo) = codes.split_at_mut(pad.w);
        let tm1 = ge_u8(self.t);
        for (p, &off) in offsets(pad.stride).iter().enumerate() {
            let s = pad.at(start, off, pad.w);
            if self.t <= 0 {
                for (((u, l), &v), &c) in up.iter_mut().zip(lo.iter_mut()).zip(s).zip(ce) {
                    *u |= ((v >= c) as u8) << p;
                    *l |= ((v <= c) as u8) << p;
                }
            } else {
                for (((u, l), &v), &c) in up.iter_mut().zip(lo.iter_mut()).zip(s).zip(ce) {
                    *u |= ((v.saturating_sub(c) > tm1) as u8) << p;
                    *l |= ((c.saturating_sub(v) > tm1) as u8) << p;
                }
            }
        }
    }
}

/// ILTP: the 9 pixels (centre = bit 8) against the patch mean, on
/// `9·q − Σ` to stay in integers.
struct MeanTernary {
    /// `⌈9t⌉`.
    t9: i16,
}

impl RowKernel for MeanTernary {
    type C = u16;

    fn planes(&self) -> usize {
        2
    }

    #[inline(always)]
    fn row(&self, pad: &Padded, start: usize, codes: &mut [u16]) {
        const BLK: usize = 128;
        let w = pad.w;
        let offs = offsets(pad.stride);
        let all: [isize; 9] = [
            offs[0], offs[1], offs[2], offs[3], offs[4], offs[5], offs[6], offs[7], 0,
        ];
        let (up, lo) = codes.split_at_mut(w);
        let mut sum = [0i16; BLK];
        let mut x0 = 0;
        while x0 < w {
            let n = BLK.min(w - x0);
            let sum = &mut sum[..n];
            sum.fill(0);
            for &off in &all {
                for (s, &v) in sum.iter_mut().zip(pad.at(start + x0, off, n)) {
                    *s += v as i16;
                }
            }
            for (j, &off) in all.iter().enumerate() {
                let src = pad.at(start + x0, off, n);
                for (((u, l), &v), &s) in up[x0..x0 + n]
                    .iter_mut()
                    .zip(&mut lo[x0..x0 + n])
                    .zip(src)
                    .zip(&*sum)
                {
                    let d = 9 * v as i16 - s;
                    *u |= ((d >= self.t9) as u16) << j;
                    *l |= ((d <= -self.t9) as u16) << j;
                }
            }
            x0 += n;
        }
    }
}

/// LQP: planes for q = 2, 1, −1, −2 (`t1 ≥ 1`), in `u8` lanes.
struct Quinary {
    t1: i16,
    t2: i16,
}

impl RowKernel for Quinary {
    type C = u8;

    fn planes(&self) -> usize {
        4
    }

    #[inline(always)]
    fn row(&self, pad: &Padded, start: usize, codes: &mut [u8]) {
        let w = pad.w;
        let ce = pad.at(start, 0, w);
        let (p2, rest) = codes.split_at_mut(w);
        let (p1, rest) = rest.split_at_mut(w);
        let (m1, m2) = rest.split_at_mut(w);
        let (a1, a2) = (ge_u8(self.t1), ge_u8(self.t2));
        for (p, &off) in offsets(pad.stride).iter().enumerate() {
            let s = pad.at(start, off, w);
            for x in 0..w {
                let (v, c) = (s[x], ce[x]);
                let (pos, neg) = (v.saturating_sub(c), c.saturating_sub(v));
                p2[x] |= ((pos > a2) as u8) << p;
                p1[x] |= ((pos > a1 && pos <= a2) as u8) << p;
                m1[x] |= ((neg > a1 && neg <= a2) as u8) << p;
                m2[x] |= ((neg > a2) as u8) << p;
            }
        }
    }
}

/// 3D-LBP: sign plane, then the magnitude's bits 2, 1, 0, in `u8` lanes.
struct SignMagnitude {
    /// `k·q − 1` for k = 1..=7 (`|d| ≥ k·q ⇔ |d| > k·q − 1`), clamped.
    levels: [u8; 7],
}

impl RowKernel for SignMagnitude {
    type C = u8;

    fn planes(&self) -> usize {
        4
    }

    #[inline(always)]
    fn row(&self, pad: &Padded, start: usize, codes: &mut [u8]) {
        let w = pad.w;
        let ce = pad.at(start, 0, w);
        let (sg, rest) = codes.split_at_mut(w);
        let (b2, rest) = rest.split_at_mut(w);
        let (b1, b0) = rest.split_at_mut(w);
        let lv = self.levels;
        let unit = lv == [0, 1, 2, 3, 4, 5, 6]; // q = 1: m = min(|d|, 7)
        for (p, &off) in offsets(pad.stride).iter().enumerate() {
            let s = pad.at(start, off, w);
            if unit {
                for x in 0..w {
                    let (v, c) = (s[x], ce[x]);
                    let m = v.abs_diff(c).min(7);
                    sg[x] |= ((v >= c) as u8) << p;
                    b2[x] |= (m >> 2 & 1) << p;
                    b1[x] |= (m >> 1 & 1) << p;
                    b0[x] |= (m & 1) << p;
                }
                continue;
            }
            for x in 0..w {
                let (v, c) = (s[x], ce[x]);
                let a = v.abs_diff(c);
                let mut m = 0u8;
                for &l in &lv {
                    m += (a > l) as u8;
                }
                sg[x] |= ((v >= c) as u8) << p;
                b2[x] |= (m >> 2 & 1) << p;
                b1[x] |= (m >> 1 & 1) << p;
                b0[x] |= (m & 1) << p;
            }
        }
    }
}

/// Local ternary patterns of every channel (sheet D.3, Tan & Triggs):
/// with `d = g_p − g_c` over the 3×3 square, the upper code has bit `p`
/// set iff `d ≥ t` and the lower code iff `d ≤ −t` (for `t = 0` a tie sets
/// both).
///
/// Returns `(H, W, 2C)` `u8` codes, plane `2c` upper and `2c + 1` lower of
/// channel `c`; 0..=255, or the u2 labels 0..=58.
///
/// # Errors
/// [`Error::Empty`], or [`Error::Parameter`] for a negative or non-finite
/// `t`.
///
/// # Example
/// ```
/// use chromaseg::texture::{ltp, LtpParams};
/// use ndarray::Array3;
/// let mut img = Array3::<u8>::from_elem((3, 3, 1), 100);
/// img[[1, 2, 0]] = 105; // east: +5 (upper bit 0)
/// img[[1, 0, 0]] = 96; // west: -4 (neither: |d| < 5)
/// img[[2, 1, 0]] = 90; // south: -10 (lower bit 6)
/// let c = ltp(img.view(), &LtpParams::default()).unwrap();
/// assert_eq!((c[[1, 1, 0]], c[[1, 1, 1]]), (1, 64));
/// ```
pub fn ltp(img: ArrayView3<u8>, params: &LtpParams) -> Result<Array3<u8>> {
    let t = finite_at_least("threshold", params.threshold, 0.0)?;
    let pad = Padded::new(img, 1, params.border)?;
    let kern = Ternary {
        t: ceil_clamped(t, 256),
    };
    let table = match params.mapping {
        LtpMapping::None => None,
        LtpMapping::U2 => Some(lbp_mapping(8, LbpMethod::U2)?),
    };
    Ok(run_kernel(&pad, &kern, table.as_deref()))
}

/// Improved local ternary patterns of every channel (sheet D.4, Nanni et
/// al.): the 9 pixels `q` of the 3×3 patch, centre included, against the
/// patch mean `μ`: upper bit set iff `q ≥ μ + t`, lower iff `q ≤ μ − t`.
/// Neighbours are bits 0..=7 in LBP order, the centre is bit 8. Computed
/// exactly as `9q − Σ ≥ ⌈9t⌉`.
///
/// Returns `(H, W, 2C)` `u16` codes in 0..=511, plane `2c` upper and
/// `2c + 1` lower.
///
/// # Errors
/// [`Error::Empty`], or [`Error::Parameter`] for a negative or non-finite
/// `t`.
///
/// # Example
/// ```
/// use chromaseg::texture::{iltp, IltpParams};
/// use ndarray::Array3;
/// let mut img = Array3::<u8>::from_elem((3, 3, 1), 100);
/// img[[1, 1, 0]] = 190; // the centre: mean 110, 190 >= 115, 100 > 105 is false
/// let c = iltp(img.view(), &IltpParams::default()).unwrap();
/// assert_eq!((c[[1, 1, 0]], c[[1, 1, 1]]), (256, 255));
/// ```
pub fn iltp(img: ArrayView3<u8>, params: &IltpParams) -> Result<Array3<u16>> {
    let t = finite_at_least("threshold", params.threshold, 0.0)?;
    let pad = Padded::new(img, 1, params.border)?;
    let kern = MeanTernary {
        t9: ceil_clamped(9.0 * t, 2304),
    };
    Ok(run_kernel(&pad, &kern, None))
}

/// Local quinary patterns of every channel (sheet D.5, Nanni et al.):
/// with `d = g_p − g_c`, `q(d)` is 2 if `d ≥ τ2`, 1 if `τ1 ≤ d < τ2`, 0 if
/// `|d| < τ1`, −1 if `−τ2 < d ≤ −τ1`, −2 if `d ≤ −τ2`; plane `k` has bit
/// `p` set iff `q(d_p) = k`, for `k = 2, 1, −1, −2` in that order.
///
/// Returns `(H, W, 4C)` `u8` codes in 0..=255.
///
/// # Errors
/// [`Error::Empty`], or [`Error::Parameter`] unless `0 < τ1 < τ2`, both
/// finite.
///
/// # Example
/// ```
/// use chromaseg::texture::{lqp, LqpParams};
/// use ndarray::Array3;
/// let mut img = Array3::<u8>::from_elem((3, 3, 1), 100);
/// img[[1, 2, 0]] = 110; // east: +10 → q = 2
/// img[[0, 1, 0]] = 97; // north: −3 → q = −1
/// let c = lqp(img.view(), &LqpParams::default()).unwrap();
/// assert_eq!([c[[1, 1, 0]], c[[1, 1, 1]], c[[1, 1, 2]], c[[1, 1, 3]]], [1, 0, 4, 0]);
/// ```
pub fn lqp(img: ArrayView3<u8>, params: &LqpParams) -> Result<Array3<u8>> {
    let (t1, t2) = params.thresholds;
    if !(t1.is_finite() && t2.is_finite() && 0.0 < t1 && t1 < t2) {
        return Err(Error::param(
            "thresholds",
            format!("expected finite (t1, t2) with 0 < t1 < t2, got ({t1}, {t2})"),
        ));
    }
    let pad = Padded::new(img, 1, params.border)?;
    let kern = Quinary {
        t1: ceil_clamped(t1, 256),
        t2: ceil_clamped(t2, 256),
    };
    Ok(run_kernel(&pad, &kern, None))
}

/// Huang, Wang & Tan's 3D-LBP of every channel (sheet D.6): each
/// difference `DD_p = g_p − g_c` of the 3×3 square is coded on 4 bits, a
/// sign bit `[DD_p ≥ 0]` and the 3 bits of `m_p = min(⌊|DD_p| / q⌋, 7)`;
/// collecting bit `p` of each over the 8 neighbours gives four 8-bit codes.
///
/// Returns `(H, W, 4C)` `u8` codes in 0..=255: per channel the sign code,
/// then the codes of `m`'s bit 2 (most significant), bit 1 and bit 0.
///
/// # Errors
/// [`Error::Empty`], or [`Error::Parameter`] for `q = 0`.
///
/// # Example
/// ```
/// use chromaseg::texture::{lbp3d, Lbp3dParams};
/// use ndarray::Array3;
/// let mut img = Array3::<u8>::from_elem((3, 3, 1), 100);
/// img[[1, 2, 0]] = 105; // east (bit 0): +5 = 0b101
/// img[[0, 1, 0]] = 97; // north (bit 2): -3 = sign 0, 0b011
/// let c = lbp3d(img.view(), &Lbp3dParams::default()).unwrap();
/// assert_eq!([c[[1, 1, 0]], c[[1, 1, 1]], c[[1, 1, 2]], c[[1, 1, 3]]], [0b1111_1011, 1, 4, 5]);
/// ```
pub fn lbp3d(img: ArrayView3<u8>, params: &Lbp3dParams) -> Result<Array3<u8>> {
    if params.step == 0 {
        return Err(Error::param("step", "expected an integer >= 1, got 0"));
    }
    let pad = Padded::new(img, 1, params.border)?;
    let q = params.step.min(256) as i16;
    let kern = SignMagnitude {
        levels: std::array::from_fn(|k| ge_u8(q * (k as i16 + 1))),
    };
    Ok(run_kernel(&pad, &kern, None))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_images_follow_the_tie_rules() {
        for (h, w) in [(1, 1), (1, 5), (5, 1), (4, 6)] {
            let img = ndarray::Array3::<u8>::from_elem((h, w, 1), 77);
            for border in [Border::Nearest, Border::Constant] {
                let l = ltp(
                    img.view(),
                    &LtpParams {
                        border,
                        ..LtpParams::default()
                    },
                )
                .unwrap();
                let i = iltp(
                    img.view(),
                    &IltpParams {
                        border,
                        ..IltpParams::default()
                    },
                )
                .unwrap();
                let q = lqp(
                    img.view(),
                    &LqpParams {
                        border,
                        ..LqpParams::default()
                    },
                )
                .unwrap();
                let d = lbp3d(
                    img.view(),
                    &Lbp3dParams {
                        border,
                        ..Lbp3dParams::default()
                    },
                )
                .unwrap();
                assert_eq!(
                    (l.dim(), i.dim(), q.dim(), d.dim()),
                    ((h, w, 2), (h, w, 2), (h, w, 4), (h, w, 4))
                );
                if border == Border::Nearest {
                    assert!(
                        l.iter().all(|&v| v == 0) && i.iter().all(|&v| v == 0) && q.iter().all(|&v| v == 0)
                    );
                    assert!(d
                        .outer_iter()
                        .all(|r| r.outer_iter().all(|p| p.to_vec() == [255, 0, 0, 0])));
                }
            }
            let zero = ltp(
                img.view(),
                &LtpParams {
                    threshold: 0.0,
                    ..LtpParams::default()
                },
            )
            .unwrap();
            assert!(zero.iter().all(|&v| v == 255)); // t = 0: a tie sets both codes' bits
        }
    }

    #[test]
    fn bad_parameters() {
        let img = ndarray::Array3::<u8>::zeros((2, 2, 1));
        assert!(ltp(
            img.view(),
            &LtpParams {
                threshold: -1.0,
                ..LtpParams::default()
            }
        )
        .is_err());
        assert!(iltp(
            img.view(),
            &IltpParams {
                threshold: f64::NAN,
                ..IltpParams::default()
            }
        )
        .is_err());
        for t in [(0.0, 3.0), (5.0, 5.0), (4.0, 2.0), (1.0, f64::INFINITY)] {
            assert!(lqp(
                img.view(),
                &LqpParams {
                    thresholds: t,
                    ..LqpParams::default()
                }
            )
            .is_err());
        }
        assert!(lbp3d(
            img.view(),
            &Lbp3dParams {
                step: 0,
                ..Lbp3dParams::default()
            }
        )
        .is_err());
    }
}
