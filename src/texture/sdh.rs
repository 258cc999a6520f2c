//! Unser's sum and difference codes (Unser, IEEE PAMI 8(1), 1986), sheet
//! D.10.
//!
//! Samples are quantised to `G` levels, `q = ⌊v · G / 256⌋`. For each
//! displacement `(Δrow, Δcol)` the pixel `(r, c)` pairs with
//! `(r + Δrow, c + Δcol)`; the two code planes of the displacement are the
//! sum `s = q1 + q2 ∈ 0..=2(G−1)` and the shifted difference
//! `d = q1 − q2 + (G − 1) ∈ 0..=2(G−1)`: `2G − 1` bins each. Their
//! histograms over the pixels whose partner lies inside the image are the
//! marginals of the co-occurrence matrix. A partner outside the image is
//! read with the border rule ([`Border`]): clamped coordinates
//! (`Nearest`) or the value 0 (`Constant`).

use super::border::{contiguous, dispatch};
use super::Border;
use crate::error::{Error, Result};
use ndarray::{Array3, ArrayView3};

/// Parameters of [`sdh`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SdhParams {
    /// Displacements `(Δrow, Δcol)`, at least one, none `(0, 0)`, each
    /// component at most 2³¹ − 1 in magnitude. Default: distance 1 at 0°,
    /// 45°, 90°, 135°: `(0, 1), (1, 1), (1, 0), (1, −1)`.
    pub displacements: Vec<(isize, isize)>,
    /// Grey levels `G`, 2..=256 (default 32).
    pub levels: u32,
    /// How a partner outside the image is read (default
    /// [`Border::Nearest`]).
    pub mode: Border,
}

impl Default for SdhParams {
    fn default() -> Self {
        SdhParams {
            displacements: vec![(0, 1), (1, 1), (1, 0), (1, -1)],
            levels: 32,
            mode: Border::Nearest,
        }
    }
}

/// SDH codes: `u8` when `2G − 1 ≤ 256` (G ≤ 128), else `u16`.
#[derive(Clone, Debug, PartialEq)]
pub enum SdhCodes {
    /// Codes of at most 256 bins.
    U8(Array3<u8>),
    /// Codes of more than 256 bins.
    U16(Array3<u16>),
}

trait Code: Copy + Default + Send + Sync {
    fn from_u16(v: u16) -> Self;
    /// The slice as bytes when `Self` is `u8` (the packed fast path).
    fn as_bytes(s: &mut [Self]) -> Option<&mut [u8]>;
    /// `n` zeros, allocated zeroed (no fill pass).
    fn zeros(n: usize) -> Vec<Self>;
}
impl Code for u8 {
    #[inline(always)]
    fn from_u16(v: u16) -> Self {
        v as u8
    }
    fn as_bytes(s: &mut [Self]) -> Option<&mut [u8]> {
        Some(s)
    }
    fn zeros(n: usize) -> Vec<Self> {
        vec![0; n]
    }
}
impl Code for u16 {
    #[inline(always)]
    fn from_u16(v: u16) -> Self {
        v
    }
    fn as_bytes(_: &mut [Self]) -> Option<&mut [u8]> {
        None
    }
    fn zeros(n: usize) -> Vec<Self> {
        vec![0; n]
    }
}

fn check(p: &SdhParams) -> Result<()> {
    if !(2..=256).contains(&p.levels) {
        return Err(Error::param(
            "levels",
            format!("must lie in 2..=256, got {}", p.levels),
        ));
    }
    if p.displacements.is_empty() {
        return Err(Error::param(
            "displacements",
            "must hold at least one (drow, dcol)",
        ));
    }
    for &(dr, dc) in &p.displacements {
        if dr == 0 && dc == 0 {
            return Err(Error::param(
                "displacements",
                "(0, 0) pairs each pixel with itself",
            ));
        }
        let lim = i32::MAX as isize;
        if dr.abs() > lim || dc.abs() > lim {
            return Err(Error::param(
                "displacements",
                format!("components must be at most {lim} in magnitude, got ({dr}, {dc})"),
            ));
        }
    }
    Ok(())
}

/// The SDH code image: two planes (sum, difference) per displacement and
/// channel.
///
/// # Arguments
/// * `image` — `(rows, cols, channels)` 8-bit samples.
/// * `params` — see [`SdhParams`].
///
/// Returns `(rows, cols, channels · 2D)` for `D` displacements: plane
/// `c·2D + 2k` is the sum and `c·2D + 2k + 1` the difference code of
/// displacement `k` for channel `c`, each in `0..=2(G−1)` (`2G − 1` bins).
///
/// # Errors
/// [`Error::Empty`] for an image without pixels, [`Error::Parameter`] for
/// `levels` outside 2..=256, no displacement, a `(0, 0)` displacement or
/// one beyond 2³¹ − 1.
///
/// # Example
/// ```
/// use chromaseg::texture::{sdh, SdhCodes, SdhParams};
/// use ndarray::array;
/// let img = array![[[0u8], [128], [255]]];
/// let p = SdhParams { displacements: vec![(0, 1)], levels: 2, ..Default::default() };
/// let SdhCodes::U8(codes) = sdh(img.view(), &p).unwrap() else { unreachable!() };
/// // q = 0, 1, 1; partners (clamped) 1, 1, 1.
/// assert_eq!(codes.into_raw_vec_and_offset().0, vec![1, 0, 2, 1, 2, 1]);
/// ```
pub fn sdh(image: ArrayView3<'_, u8>, params: &SdhParams) -> Result<SdhCodes> {
    check(params)?;
    if 2 * params.levels - 1 <= 256 {
        Ok(SdhCodes::U8(run::<u8>(image, params)?))
    } else {
        Ok(SdhCodes::U16(run::<u16>(image, params)?))
    }
}

fn run<T: Code>(image: ArrayView3<'_, u8>, params: &SdhParams) -> Result<Array3<T>> {
    let (src, h, w, c) = contiguous(&image)?;
    let g = params.levels;
    // Quantised image, layout (row, channel, col).
    let mut q = vec![0u8; h * c * w];
    let quant = |v: u8| ((v as u32 * g) >> 8) as u8;
    crate::parallel::for_each_row_chunk(&src, w * c, &mut q, w * c, w * c, |_, s, d| {
        for (srow, drow) in s.chunks_exact(w * c).zip(d.chunks_exact_mut(w * c)) {
            if c == 3 {
                // One pass over the interleaved row (vectorised loads).
                let (d0, rest) = drow.split_at_mut(w);
                let (d1, d2) = rest.split_at_mut(w);
                for (((px, a), b), e) in srow.chunks_exact(3).zip(d0).zip(d1).zip(d2) {
                    *a = quant(px[0]);
                    *b = quant(px[1]);
                    *e = quant(px[2]);
                }
            } else {
                for ch in 0..c {
                    for (o, px) in drow[ch * w..(ch + 1) * w].iter_mut().zip(srow.chunks_exact(c)) {
                        *o = quant(px[ch]);
                    }
                }
            }
        }
    });
    let nd = params.displacements.len();
    let planes = 2 * nd * c;
    let shift = (g - 1) as u16;
    let mode = params.mode;
    let mut out = T::zeros(h * w * planes);
    crate::parallel::for_each_dst_chunk(&mut out, w * planes, w * c, |rows, dst| {
        let mut partner = vec![0u8; nd * w];
        let mut words = vec![0u64; w];
        for (i, r) in rows.clone().enumerate() {
            for ch in 0..c {
                let here = &q[(r * c + ch) * w..(r * c + ch + 1) * w];
                for (k, &(dr, dc)) in params.displacements.iter().enumerate() {
                    partner_row(&q, h, w, c, ch, r, dr, dc, mode, &mut partner[k * w..(k + 1) * w]);
                }
                // The 2D codes of a pixel and channel are adjacent. For
                // 8-bit codes of 4 displacements they are packed into one
                // u64 per pixel (vectorised) and stored at once.
                let block = 2 * nd;
                let orow = &mut dst[i * w * planes..(i + 1) * w * planes];
                match T::as_bytes(orow) {
                    Some(bytes) if nd == 4 => {
                        dispatch!(pack4, pack4_avx2, (here, &partner, shift as u64, &mut words));
                        for (px, word) in bytes.chunks_exact_mut(planes).zip(&words) {
                            px[ch * 8..ch * 8 + 8].copy_from_slice(&word.to_le_bytes());
                        }
                    }
                    _ => {
                        let orow = &mut dst[i * w * planes..(i + 1) * w * planes];
                        for (x, px) in orow.chunks_exact_mut(planes).enumerate() {
                            let px = &mut px[ch * block..(ch + 1) * block];
                            let a = here[x] as u16;
                            for k in 0..nd {
                                let b = partner[k * w + x] as u16;
                                px[2 * k] = T::from_u16(a + b);
                                px[2 * k + 1] = T::from_u16(a + shift - b);
                            }
                        }
                    }
                }
            }
        }
    });
    Ok(Array3::from_shape_vec((h, w, planes), out).expect("h × w × planes"))
}

/// Sum and difference codes of four displacements packed little-endian:
/// byte `2k` of `words[x]` is `a + b_k`, byte `2k + 1` is `a + shift − b_k`.
#[inline(always)]
fn pack4(here: &[u8], partner: &[u8], shift: u64, words: &mut [u64]) {
    let w = words.len();
    let (p0, p1, p2, p3) = (
        &partner[..w],
        &partner[w..2 * w],
        &partner[2 * w..3 * w],
        &partner[3 * w..4 * w],
    );
    let here = &here[..w];
    for x in 0..w {
        let a = here[x] as u64;
        let pair = |b: u8| {
            let b = b as u64;
            (a + b) | ((a + shift - b) << 8)
        };
        words[x] = pair(p0[x]) | (pair(p1[x]) << 16) | (pair(p2[x]) << 32) | (pair(p3[x]) << 48);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn pack4_avx2(here: &[u8], partner: &[u8], shift: u64, words: &mut [u64]) {
    pack4(here, partner, shift, words)
}

/// The quantised partners `(r + dr, x + dc)` of row `r`, channel `ch`.
#[allow(clippy::too_many_arguments)]
fn partner_row(
    q: &[u8],
    h: usize,
    w: usize,
    c: usize,
    ch: usize,
    r: usize,
    dr: isize,
    dc: isize,
    mode: Border,
    out: &mut [u8],
) {
    let pr = r as isize + dr;
    let row_inside = pr >= 0 && pr < h as isize;
    if !row_inside && mode == Border::Constant {
        out.fill(0);
        return;
    }
    let pr = pr.clamp(0, h as isize - 1) as usize;
    let line = &q[(pr * c + ch) * w..(pr * c + ch + 1) * w];
    let wi = w as isize;
    // Columns x with 0 <= x + dc < w: x in lo..hi.
    let lo = (-dc).clamp(0, wi) as usize;
    let hi = (wi - dc).clamp(0, wi) as usize;
    let (edge_l, edge_r) = match mode {
        Border::Nearest => (line[0], line[w - 1]),
        Border::Constant => (0, 0),
    };
    if lo < hi {
        let start = (lo as isize + dc) as usize;
        out[lo..hi].copy_from_slice(&line[start..start + (hi - lo)]);
        out[..lo].fill(edge_l);
        out[hi..].fill(edge_r);
    } else if dc > 0 {
        out.fill(edge_r);
    } else {
        out.fill(edge_l);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_direct_pairs() {
        let mut state = 99u64;
        let img = Array3::from_shape_fn((11, 13, 2), |_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as u8
        });
        let disp = vec![(0, 1), (1, 1), (1, 0), (1, -1), (-3, 20), (2, -5)];
        for levels in [2u32, 32, 129, 256] {
            for mode in [Border::Nearest, Border::Constant] {
                let p = SdhParams {
                    displacements: disp.clone(),
                    levels,
                    mode,
                };
                let got: Vec<u16> = match sdh(img.view(), &p).unwrap() {
                    SdhCodes::U8(a) => {
                        assert!(levels <= 128);
                        a.iter().map(|&v| v as u16).collect()
                    }
                    SdhCodes::U16(a) => a.iter().copied().collect(),
                };
                let (h, w, c) = img.dim();
                let qv = |v: u8| (v as u32 * levels / 256) as u16;
                let mut i = 0;
                for r in 0..h as isize {
                    for x in 0..w as isize {
                        for ch in 0..c {
                            for &(dr, dc) in &disp {
                                let (pr, px) = (r + dr, x + dc);
                                let inside = pr >= 0 && px >= 0 && pr < h as isize && px < w as isize;
                                let b = if !inside && mode == Border::Constant {
                                    0
                                } else {
                                    let (pr, px) = (pr.clamp(0, h as isize - 1), px.clamp(0, w as isize - 1));
                                    qv(img[[pr as usize, px as usize, ch]])
                                };
                                let a = qv(img[[r as usize, x as usize, ch]]);
                                assert_eq!(got[i], a + b);
                                assert_eq!(got[i + 1], a + levels as u16 - 1 - b);
                                i += 2;
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn rejects_bad_parameters() {
        let img = Array3::<u8>::zeros((2, 2, 1));
        for p in [
            SdhParams {
                levels: 1,
                ..Default::default()
            },
            SdhParams {
                levels: 257,
                ..Default::default()
            },
            SdhParams {
                displacements: vec![],
                ..Default::default()
            },
            SdhParams {
                displacements: vec![(0, 0)],
                ..Default::default()
            },
        ] {
            assert!(matches!(sdh(img.view(), &p), Err(Error::Parameter { .. })));
        }
    }
}
