//! Second-order local derivative pattern (Zhang, Gao, Zhao, Liu, IEEE TIP
//! 19(2), 2010), sheet D.7.
//!
//! For each direction α ∈ {0°, 45°, 90°, 135°} the first-order derivative
//! at a pixel Z is the backward difference `I'_α(Z) = I(Z) − I(Z + o_α)`
//! with `o_0 = (0, +1)` (right), `o_45 = (−1, +1)` (up-right),
//! `o_90 = (−1, 0)` (up) and `o_135 = (−1, −1)` (up-left), as `(Δrow, Δcol)`.
//! The code of `Z0 = (r, c)` in direction α has one bit per neighbour
//! `Z1 … Z8` = (r−1, c−1), (r−1, c), (r−1, c+1), (r, c+1), (r+1, c+1),
//! (r+1, c), (r+1, c−1), (r, c−1), `Z1` the most significant:
//! bit = 1 iff `I'_α(Z0) · I'_α(Zi) ≤ 0` (the paper), or `< 0` with
//! [`LdpParams::strict`] (the rule of Sebastien Paris's reco toolbox).
//!
//! The derivatives reach two pixels up, left and right of `Z0`, so the
//! image is padded by two pixels with the border rule ([`Border`]) before
//! the derivatives are taken: with [`Border::Nearest`] every interior
//! pixel (two pixels from each side) has exactly the paper's code.

use super::border::{contiguous, dispatch, padded_rows};
use super::Border;
use crate::error::Result;
use ndarray::{Array3, ArrayView3};

/// Code planes per channel: one per direction (0°, 45°, 90°, 135°).
pub const LDP_PLANES: usize = 4;

/// Parameters of [`ldp`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct LdpParams {
    /// Border rule of the 2-pixel padding (default [`Border::Nearest`]).
    pub mode: Border,
    /// `false` (default): bit = 1 iff `a · b ≤ 0` (the paper); `true`:
    /// iff `a · b < 0` (reco toolbox). The two differ wherever a
    /// derivative is 0, which is common on flat 8-bit areas.
    pub strict: bool,
}

/// Derivative offsets `(Δrow, Δcol)` of the four directions.
const OFFSETS: [(isize, isize); LDP_PLANES] = [(0, 1), (-1, 1), (-1, 0), (-1, -1)];

/// The second-order LDP code image, four 8-bit codes per channel.
///
/// # Arguments
/// * `image` — `(rows, cols, channels)` 8-bit samples.
/// * `params` — see [`LdpParams`].
///
/// Returns `(rows, cols, 4 · channels)`: plane `4c + k` is direction
/// `k` (0°, 45°, 90°, 135°) of channel `c`; codes 0..=255, 256 bins per
/// plane. A constant image has every derivative 0, hence the code 255
/// (`≤`) or 0 (strict).
///
/// # Errors
/// [`crate::Error::Empty`] for an image without pixels.
///
/// # Example
/// ```
/// use chromaseg::texture::{ldp, LdpParams};
/// use ndarray::Array3;
/// let flat = Array3::<u8>::from_elem((3, 4, 1), 7);
/// let codes = ldp(flat.view(), &LdpParams::default()).unwrap();
/// assert_eq!(codes.dim(), (3, 4, 4));
/// assert!(codes.iter().all(|&v| v == 255));
/// let strict = ldp(flat.view(), &LdpParams { strict: true, ..Default::default() }).unwrap();
/// assert!(strict.iter().all(|&v| v == 0));
/// ```
pub fn ldp(image: ArrayView3<'_, u8>, params: &LdpParams) -> Result<Array3<u8>> {
    let (src, h, w, c) = contiguous(&image)?;
    let planes = LDP_PLANES * c;
    let mut out = vec![0u8; h * w * planes];
    let strict = params.strict;
    let mode = params.mode;
    // Chunks of about PIXELS_PER_TASK pixels of one channel: each chunk
    // recomputes two rows of derivative signs above and below it, so
    // taller chunks waste less.
    crate::parallel::for_each_dst_chunk(&mut out, w * planes, w, |rows, dst| {
        let n = rows.len();
        let pw = w + 4;
        let sw = w + 2;
        // Padded rows rows.start .. rows.end + 3 (image rows r0 − 2 .. r1 + 1).
        let mut pad = vec![0u8; (n + 3) * pw];
        // Derivative signs at padded rows r0 + 1 .. r1 + 2, columns 1 ..= w + 2.
        let mut sign = vec![0i8; LDP_PLANES * (n + 2) * sw];
        let mut codes = vec![0u8; LDP_PLANES * w];
        let mut words = vec![0u32; w];
        for ch in 0..c {
            padded_rows(&src, h, w, c, ch, 2, rows.start..rows.end + 3, mode, &mut pad);
            for (k, &(dy, dx)) in OFFSETS.iter().enumerate() {
                let plane = &mut sign[k * (n + 2) * sw..(k + 1) * (n + 2) * sw];
                for (i, srow) in plane.chunks_exact_mut(sw).enumerate() {
                    let y = i + 1;
                    let here = &pad[y * pw + 1..y * pw + 1 + sw];
                    let ny = (y as isize + dy) as usize;
                    let nx = (1 + dx) as usize;
                    let there = &pad[ny * pw + nx..ny * pw + nx + sw];
                    dispatch!(sign_row, sign_row_avx2, (here, there, srow));
                }
            }
            for i in 0..n {
                for k in 0..LDP_PLANES {
                    let plane = &sign[k * (n + 2) * sw..(k + 1) * (n + 2) * sw];
                    let up = &plane[i * sw..(i + 1) * sw];
                    let mid = &plane[(i + 1) * sw..(i + 2) * sw];
                    let down = &plane[(i + 2) * sw..(i + 3) * sw];
                    let out = &mut codes[k * w..(k + 1) * w];
                    if strict {
                        dispatch!(code_row::<true>, code_row_avx2::<true>, (up, mid, down, out));
                    } else {
                        dispatch!(code_row::<false>, code_row_avx2::<false>, (up, mid, down, out));
                    }
                }
                // The four codes of a pixel are adjacent: packed into one
                // u32 per pixel (vectorised), then one 4-byte store each.
                dispatch!(pack4, pack4_avx2, (&codes, &mut words));
                let orow = &mut dst[i * w * planes..(i + 1) * w * planes];
                for (px, wd) in orow.chunks_exact_mut(planes).zip(&words) {
                    px[ch * 4..ch * 4 + 4].copy_from_slice(&wd.to_le_bytes());
                }
            }
        }
    });
    Ok(Array3::from_shape_vec((h, w, planes), out).expect("h × w × planes"))
}

/// `words[x]` = the four code rows' bytes at `x`, little-endian.
#[inline(always)]
fn pack4(codes: &[u8], words: &mut [u32]) {
    let w = words.len();
    let (c0, c1, c2, c3) = (
        &codes[..w],
        &codes[w..2 * w],
        &codes[2 * w..3 * w],
        &codes[3 * w..4 * w],
    );
    for x in 0..w {
        words[x] = c0[x] as u32 | (c1[x] as u32) << 8 | (c2[x] as u32) << 16 | (c3[x] as u32) << 24;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn pack4_avx2(codes: &[u8], words: &mut [u32]) {
    pack4(codes, words)
}

/// `sign(a − b)` element-wise.
#[inline(always)]
fn sign_row(a: &[u8], b: &[u8], out: &mut [i8]) {
    for ((o, &x), &y) in out.iter_mut().zip(a).zip(b) {
        *o = (x > y) as i8 - (x < y) as i8;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sign_row_avx2(a: &[u8], b: &[u8], out: &mut [i8]) {
    sign_row(a, b, out)
}

/// One row of codes from three rows of derivative signs (each two longer
/// than the output: entry `x + 1` is the centre column `x`).
#[inline(always)]
fn code_row<const STRICT: bool>(up: &[i8], mid: &[i8], down: &[i8], out: &mut [u8]) {
    let w = out.len();
    let (u0, u1, u2) = (&up[..w], &up[1..w + 1], &up[2..w + 2]);
    let (m0, m1, m2) = (&mid[..w], &mid[1..w + 1], &mid[2..w + 2]);
    let (d0, d1, d2) = (&down[..w], &down[1..w + 1], &down[2..w + 2]);
    #[inline(always)]
    fn bit<const STRICT: bool>(a: i8, b: i8) -> u8 {
        // a, b ∈ {−1, 0, 1} are the signs of I'(Z0), I'(Zi): the product
        // is > 0 iff a = b ≠ 0, and < 0 iff a = −b ≠ 0 (byte compares
        // only, no multiply).
        if STRICT {
            ((a != 0) & (a == -b)) as u8
        } else {
            ((a != b) | (a == 0)) as u8
        }
    }
    for x in 0..w {
        let a = m1[x];
        out[x] = (bit::<STRICT>(a, u0[x]) << 7)
            | (bit::<STRICT>(a, u1[x]) << 6)
            | (bit::<STRICT>(a, u2[x]) << 5)
            | (bit::<STRICT>(a, m2[x]) << 4)
            | (bit::<STRICT>(a, d2[x]) << 3)
            | (bit::<STRICT>(a, d1[x]) << 2)
            | (bit::<STRICT>(a, d0[x]) << 1)
            | bit::<STRICT>(a, m0[x]);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn code_row_avx2<const STRICT: bool>(up: &[i8], mid: &[i8], down: &[i8], out: &mut [u8]) {
    code_row::<STRICT>(up, mid, down, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct transcription of the definition on a clamped image.
    fn slow(img: &Array3<u8>, strict: bool, mode: Border) -> Array3<u8> {
        let (h, w, c) = img.dim();
        let get = |y: isize, x: isize, ch: usize| -> i32 {
            let inside = y >= 0 && x >= 0 && y < h as isize && x < w as isize;
            if !inside && mode == Border::Constant {
                return 0;
            }
            let yy = y.clamp(0, h as isize - 1) as usize;
            let xx = x.clamp(0, w as isize - 1) as usize;
            img[[yy, xx, ch]] as i32
        };
        let nb: [(isize, isize); 8] = [
            (-1, -1),
            (-1, 0),
            (-1, 1),
            (0, 1),
            (1, 1),
            (1, 0),
            (1, -1),
            (0, -1),
        ];
        let mut out = Array3::<u8>::zeros((h, w, 4 * c));
        for ch in 0..c {
            for (k, &(dy, dx)) in OFFSETS.iter().enumerate() {
                let der = |y: isize, x: isize| get(y, x, ch) - get(y + dy, x + dx, ch);
                for r in 0..h as isize {
                    for x in 0..w as isize {
                        let a = der(r, x);
                        let mut code = 0u8;
                        for (i, &(ny, nx)) in nb.iter().enumerate() {
                            let p = a * der(r + ny, x + nx);
                            let b = if strict { p < 0 } else { p <= 0 };
                            code |= (b as u8) << (7 - i);
                        }
                        out[[r as usize, x as usize, 4 * ch + k]] = code;
                    }
                }
            }
        }
        out
    }

    #[test]
    fn matches_the_definition() {
        let mut state = 12345u64;
        for &(h, w, c) in &[(1, 1, 1), (1, 7, 2), (9, 1, 1), (13, 17, 3), (40, 33, 1)] {
            let img = Array3::from_shape_fn((h, w, c), |_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 33) % 5) as u8 * 40
            });
            for strict in [false, true] {
                for mode in [Border::Nearest, Border::Constant] {
                    let got = ldp(img.view(), &LdpParams { mode, strict }).unwrap();
                    assert_eq!(
                        got,
                        slow(&img, strict, mode),
                        "{h}x{w}x{c} strict={strict} {mode:?}"
                    );
                }
            }
        }
    }
}
