//! Perspective warp with bilinear interpolation, by inverse mapping.
//!
//! The 3 × 3 matrix `H` maps source pixels to destination pixels (the
//! convention of OpenCV's `warpPerspective` without `WARP_INVERSE_MAP`):
//! a destination pixel `(x, y)` (x = column, y = row, pixel centres at
//! integer coordinates) takes the source value at
//! `(u, v) = (a / c, b / c)` with `(a, b, c) = H⁻¹ · (x, y, 1)`,
//! interpolated bilinearly from the four pixels around `(u, v)`.
//!
//! Borders: [`WarpBorder::Constant`] gives taps outside the source the value
//! 0 (so pixels near the edge blend with black, as OpenCV's
//! `BORDER_CONSTANT`); [`WarpBorder::Replicate`] clamps taps to the nearest
//! edge pixel (`BORDER_REPLICATE`). A destination pixel is *valid* when
//! every tap with a non-zero weight lies inside the source, i.e. when
//! `0 ≤ u ≤ cols − 1` and `0 ≤ v ≤ rows − 1`; its value then owes nothing
//! to the border rule. A point at infinity (`c = 0`) or a non-finite
//! coordinate counts as far outside.
//!
//! Arithmetic: `H⁻¹` (scaled so that its last entry is 1) and the source
//! coordinates are computed in `f64`; the bilinear combination in `f32` for
//! `u8`, `u16` and `f32` samples (as OpenCV 5 does), in `f64` for `f64`.
//! Integer outputs are rounded half to even and saturated (OpenCV's
//! `saturate_cast`). Against OpenCV 5's `warpPerspective` (`INTER_LINEAR`),
//! `u8` results are identical on more than 99.5 % of the pixels and differ
//! by 1 on the rest (values within ~1e-5 of a rounding tie, where OpenCV's
//! own coordinate arithmetic decides). OpenCV 4 instead quantised
//! coordinates to 1/32 pixel (`INTER_BITS = 5`) with 15-bit fixed-point
//! weights, and differs from both by a few levels on sharp detail.
//!
//! Rows of the destination are processed in parallel chunks; every pixel
//! is computed independently, so results do not depend on the thread count.

use crate::error::{fmt_shape, Error, Result};
use crate::parallel::for_each_dst_chunk;
use crate::sample::Sample;
use ndarray::{Array2, Array3, ArrayView3};

/// How taps outside the source image are filled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum WarpBorder {
    /// Taps outside the image are 0 (OpenCV `BORDER_CONSTANT`, value 0).
    #[default]
    Constant,
    /// Taps outside the image take the nearest edge pixel (OpenCV
    /// `BORDER_REPLICATE`).
    Replicate,
}

/// A sample type the warp can interpolate.
pub trait WarpSample: Sample {
    /// Bilinear combination of the taps `[p00, p01, p10, p11]` (top-left,
    /// top-right, bottom-left, bottom-right) at fractions `fx`, `fy` in
    /// `[0, 1)`: `(1 − fy)((1 − fx) p00 + fx p01) + fy((1 − fx) p10 + fx p11)`.
    /// `u8`, `u16` and `f32` compute it in `f32` (as OpenCV 5 does) and round
    /// integers half to even with saturation; `f64` computes in `f64`.
    fn bilinear(p: [Self; 4], fx: f64, fy: f64) -> Self;
}

#[inline(always)]
fn bilinear_f32(p: [f32; 4], fx: f64, fy: f64) -> f32 {
    let (fx, fy) = (fx as f32, fy as f32);
    let (gx, gy) = (1.0 - fx, 1.0 - fy);
    gy * (gx * p[0] + fx * p[1]) + fy * (gx * p[2] + fx * p[3])
}

/// Round a value in `[0, 2²³)` half to even: adding and removing 2²³ leaves
/// the nearest integer under the default rounding mode (`f32::round_ties_even`
/// is a libm call on baseline x86-64). The `as` cast that follows saturates.
#[inline(always)]
fn round_even(v: f32) -> f32 {
    const MAGIC: f32 = 8_388_608.0;
    if v < MAGIC {
        (v + MAGIC) - MAGIC
    } else {
        v
    }
}

macro_rules! impl_warp_int {
    ($t:ty) => {
        impl WarpSample for $t {
            #[inline(always)]
            fn bilinear(p: [Self; 4], fx: f64, fy: f64) -> Self {
                round_even(bilinear_f32(p.map(|v| v as f32), fx, fy)) as $t
            }
        }
    };
}
impl_warp_int!(u8);
impl_warp_int!(u16);

impl WarpSample for f32 {
    #[inline(always)]
    fn bilinear(p: [Self; 4], fx: f64, fy: f64) -> Self {
        bilinear_f32(p, fx, fy)
    }
}

impl WarpSample for f64 {
    #[inline(always)]
    fn bilinear(p: [Self; 4], fx: f64, fy: f64) -> Self {
        let (gx, gy) = (1.0 - fx, 1.0 - fy);
        gy * (gx * p[0] + fx * p[1]) + fy * (gx * p[2] + fx * p[3])
    }
}

/// The inverse of a 3 × 3 homography, by the adjugate.
///
/// # Errors
/// [`Error::Parameter`] (`matrix`) when an entry is not finite or the matrix
/// is singular: `|det| ≤ 1e-12 · max|hᵢⱼ|³`.
///
/// # Example
/// ```
/// use chromaseg::geometry::invert_homography;
/// let t = [[1.0, 0.0, 5.0], [0.0, 1.0, -2.0], [0.0, 0.0, 1.0]];
/// let inv = invert_homography(&t).unwrap();
/// assert_eq!(inv[0][2], -5.0);
/// assert_eq!(inv[1][2], 2.0);
/// assert!(invert_homography(&[[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 1.0]]).is_err());
/// ```
pub fn invert_homography(h: &[[f64; 3]; 3]) -> Result<[[f64; 3]; 3]> {
    if h.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Error::param("matrix", "entries must be finite"));
    }
    let m = |r: usize, c: usize| h[r][c];
    let cof = [
        [
            m(1, 1) * m(2, 2) - m(1, 2) * m(2, 1),
            m(0, 2) * m(2, 1) - m(0, 1) * m(2, 2),
            m(0, 1) * m(1, 2) - m(0, 2) * m(1, 1),
        ],
        [
            m(1, 2) * m(2, 0) - m(1, 0) * m(2, 2),
            m(0, 0) * m(2, 2) - m(0, 2) * m(2, 0),
            m(0, 2) * m(1, 0) - m(0, 0) * m(1, 2),
        ],
        [
            m(1, 0) * m(2, 1) - m(1, 1) * m(2, 0),
            m(0, 1) * m(2, 0) - m(0, 0) * m(2, 1),
            m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0),
        ],
    ];
    let det = m(0, 0) * cof[0][0] + m(0, 1) * cof[1][0] + m(0, 2) * cof[2][0];
    let scale = h.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    if !det.is_finite() || det.abs() <= 1e-12 * scale * scale * scale {
        return Err(Error::param(
            "matrix",
            format!("the homography is singular (determinant {det:e}), it has no inverse"),
        ));
    }
    let mut inv = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            inv[r][c] = cof[r][c] / det;
        }
    }
    Ok(inv)
}

/// Warp an image by a homography, bilinear, by inverse mapping.
///
/// # Arguments
/// * `image` — `(rows, cols, channels)` source samples.
/// * `h` — row-major 3 × 3 matrix mapping source to destination
///   coordinates (x = column, y = row), as for OpenCV's `warpPerspective`.
/// * `out_h`, `out_w` — destination size in pixels.
/// * `border` — see [`WarpBorder`].
///
/// Returns the `(out_h, out_w, channels)` destination, same sample type.
///
/// # Errors
/// [`Error::Empty`] for a source or destination without pixels,
/// [`Error::Parameter`] for a singular or non-finite matrix,
/// [`Error::NonFinite`] for a NaN or infinite float sample.
///
/// # Example
/// ```
/// use ndarray::Array3;
/// use chromaseg::geometry::{warp_homography, WarpBorder};
/// let img = Array3::from_shape_fn((3, 4, 1), |(r, c, _)| (10 * r + c) as u8);
/// // Shift right by one pixel: destination column x shows source x − 1.
/// let h = [[1.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
/// let out = warp_homography(img.view(), &h, 3, 4, WarpBorder::Constant).unwrap();
/// assert_eq!(out[[2, 3, 0]], 22);
/// assert_eq!(out[[2, 0, 0]], 0); // outside the source: border value
/// let rep = warp_homography(img.view(), &h, 3, 4, WarpBorder::Replicate).unwrap();
/// assert_eq!(rep[[2, 0, 0]], 20);
/// ```
pub fn warp_homography<T: WarpSample>(
    image: ArrayView3<'_, T>,
    h: &[[f64; 3]; 3],
    out_h: usize,
    out_w: usize,
    border: WarpBorder,
) -> Result<Array3<T>> {
    warp(image, h, out_h, out_w, border, false).map(|(out, _)| out)
}

/// [`warp_homography`], also returning the `(out_h, out_w)` validity mask:
/// `true` where every tap with a non-zero weight lies inside the source
/// (see the module documentation), for either border rule.
///
/// # Errors
/// As [`warp_homography`].
///
/// # Example
/// ```
/// use ndarray::Array3;
/// use chromaseg::geometry::{warp_homography_valid, WarpBorder};
/// let img = Array3::<f32>::from_elem((4, 4, 3), 0.5);
/// let h = [[1.0, 0.0, 0.5], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
/// let (out, valid) = warp_homography_valid(img.view(), &h, 4, 4, WarpBorder::Constant).unwrap();
/// assert_eq!(out[[1, 0, 0]], 0.25); // half of it comes from the black border
/// assert!(!valid[[1, 0]] && valid[[1, 1]] && valid[[1, 3]]);
/// ```
pub fn warp_homography_valid<T: WarpSample>(
    image: ArrayView3<'_, T>,
    h: &[[f64; 3]; 3],
    out_h: usize,
    out_w: usize,
    border: WarpBorder,
) -> Result<(Array3<T>, Array2<bool>)> {
    let (out, valid) = warp(image, h, out_h, out_w, border, true)?;
    Ok((out, valid.expect("requested")))
}

/// A source coordinate clamped to `[−2, hi]` (NaN to −2): far-away points
/// keep their border behaviour and stay representable as integers.
#[inline(always)]
fn clamp_coord(u: f64, hi: f64) -> f64 {
    if u >= -2.0 {
        u.min(hi)
    } else {
        -2.0
    }
}

/// What every destination row needs.
struct Ctx<'a, T> {
    s: &'a [T],
    sw: usize,
    sh: usize,
    c: usize,
    inv: [[f64; 3]; 3],
    border: WarpBorder,
}

impl<T: WarpSample> Ctx<'_, T> {
    /// One destination row `y`; `C` is the channel count (0: `self.c`).
    #[inline(always)]
    fn row<const C: usize>(
        &self,
        y: usize,
        drow: &mut [T],
        mut mrow: Option<&mut [bool]>,
        coords: &mut [(f64, f64)],
    ) {
        let (sw, sh, inv) = (self.sw, self.sh, &self.inv);
        let nc = if C > 0 { C } else { self.c };
        // Pass 1: the source points of the row (branch-free, vectorisable).
        let yf = y as f64;
        let (ra, rb, rw) = (
            inv[0][1] * yf + inv[0][2],
            inv[1][1] * yf + inv[1][2],
            inv[2][1] * yf + inv[2][2],
        );
        let (hi_u, hi_v) = (sw as f64 + 1.0, sh as f64 + 1.0);
        for (x, uv) in coords.iter_mut().enumerate() {
            let xf = x as f64;
            let w = inv[2][0] * xf + rw;
            // w = 0 (a point at infinity) gives a non-finite coordinate, which
            // the clamp sends outside.
            let iw = 1.0 / w;
            let u = (inv[0][0] * xf + ra) * iw;
            let v = (inv[1][0] * xf + rb) * iw;
            // Clamp to [−2, n + 1] (NaN to −2): far points keep their border
            // behaviour and convert to integers safely.
            *uv = (clamp_coord(u, hi_u), clamp_coord(v, hi_v));
        }
        // Pass 2: interpolate.
        let s = self.s;
        for (x, &(u, v)) in coords.iter().enumerate() {
            let out = &mut drow[x * nc..(x + 1) * nc];
            if let Some(m) = mrow.as_deref_mut() {
                m[x] = u >= 0.0 && u <= (sw - 1) as f64 && v >= 0.0 && v <= (sh - 1) as f64;
            }
            // floor by truncation of the (positive) shifted coordinate:
            // `f64::floor` is a libm call on baseline x86-64.
            let x0 = (u + 2.0) as isize - 2;
            let y0 = (v + 2.0) as isize - 2;
            let fx = u - x0 as f64;
            let fy = v - y0 as f64;
            if x0 >= 0 && y0 >= 0 && (x0 as usize) + 1 < sw && (y0 as usize) + 1 < sh {
                let i00 = (y0 as usize * sw + x0 as usize) * nc;
                let i10 = i00 + sw * nc;
                let (t, b) = (&s[i00..i00 + 2 * nc], &s[i10..i10 + 2 * nc]);
                for k in 0..nc {
                    out[k] = T::bilinear([t[k], t[nc + k], b[k], b[nc + k]], fx, fy);
                }
            } else {
                self.border_pixel(x0, y0, fx, fy, out);
            }
        }
    }

    /// A pixel with a tap outside the source: per-tap border rule.
    #[inline(never)]
    fn border_pixel(&self, x0: isize, y0: isize, fx: f64, fy: f64, out: &mut [T]) {
        let (sw, sh, c) = (self.sw, self.sh, self.c);
        let taps = [(y0, x0), (y0, x0 + 1), (y0 + 1, x0), (y0 + 1, x0 + 1)];
        let idx = taps.map(|(ty, tx)| {
            let inside_tap = ty >= 0 && tx >= 0 && (ty as usize) < sh && (tx as usize) < sw;
            match (inside_tap, self.border) {
                (true, _) => Some((ty as usize * sw + tx as usize) * c),
                (false, WarpBorder::Constant) => None, // the constant 0
                (false, WarpBorder::Replicate) => {
                    let cy = ty.clamp(0, sh as isize - 1) as usize;
                    let cx = tx.clamp(0, sw as isize - 1) as usize;
                    Some((cy * sw + cx) * c)
                }
            }
        });
        for (k, o) in out.iter_mut().enumerate() {
            let p = idx.map(|i| i.map_or_else(T::default, |i| self.s[i + k]));
            *o = T::bilinear(p, fx, fy);
        }
    }
}

#[allow(clippy::type_complexity)]
fn warp<T: WarpSample>(
    image: ArrayView3<'_, T>,
    h: &[[f64; 3]; 3],
    out_h: usize,
    out_w: usize,
    border: WarpBorder,
    want_valid: bool,
) -> Result<(Array3<T>, Option<Array2<bool>>)> {
    let (sh, sw, c) = image.dim();
    if sh == 0 || sw == 0 || c == 0 {
        return Err(Error::Empty {
            what: "image",
            shape: fmt_shape(image.shape()),
        });
    }
    if out_h == 0 || out_w == 0 {
        return Err(Error::param(
            "output_shape",
            format!("must be positive, got ({out_h}, {out_w})"),
        ));
    }
    let mut inv = invert_homography(h)?;
    // Scale H⁻¹ so that its last entry is 1 when it can be: the homogeneous
    // coordinate is then exactly 1 for affine maps (an identity or integer
    // shift given with any scale is exact).
    let k = inv[2][2];
    if k != 0.0 {
        inv = inv.map(|r| r.map(|v| v / k));
    }
    let src = image.as_standard_layout();
    let s = src.as_slice().expect("standard layout");
    crate::color::check_samples(s, "image", false)?;

    let row = out_w * c;
    let mut dst = vec![T::default(); out_h * row];
    let mut valid = if want_valid {
        vec![false; out_h * out_w]
    } else {
        Vec::new()
    };
    let ctx = Ctx {
        s,
        sw,
        sh,
        c,
        inv,
        border,
    };
    // Channel counts 1, 3 and 4 get their own unrolled inner loop.
    let rows_of = |y0: usize, d: &mut [T], mut m: Option<&mut [bool]>| {
        let mut coords = vec![(0.0f64, 0.0f64); out_w];
        for (j, drow) in d.chunks_mut(row).enumerate() {
            let mrow = m.as_deref_mut().map(|m| &mut m[j * out_w..(j + 1) * out_w]);
            match c {
                1 => ctx.row::<1>(y0 + j, drow, mrow, &mut coords),
                3 => ctx.row::<3>(y0 + j, drow, mrow, &mut coords),
                4 => ctx.row::<4>(y0 + j, drow, mrow, &mut coords),
                _ => ctx.row::<0>(y0 + j, drow, mrow, &mut coords),
            }
        }
    };
    if want_valid {
        // Pixel values and the mask in one pass: chunk the mask alongside.
        let rows_per = crate::parallel::rows_per_task(out_w);
        let cells: Vec<std::sync::Mutex<(&mut [T], &mut [bool])>> = dst
            .chunks_mut(rows_per * row)
            .zip(valid.chunks_mut(rows_per * out_w))
            .map(std::sync::Mutex::new)
            .collect();
        crate::parallel::for_each_index(cells.len(), |i| {
            let mut guard = cells[i].lock().unwrap_or_else(|e| e.into_inner());
            let (d, m) = &mut *guard;
            rows_of(i * rows_per, d, Some(m));
        });
    } else {
        for_each_dst_chunk(&mut dst, row, out_w, |rows, d| rows_of(rows.start, d, None));
    }
    let out = Array3::from_shape_vec((out_h, out_w, c), dst).expect("sizes match");
    let valid = want_valid.then(|| Array2::from_shape_vec((out_h, out_w), valid).expect("sizes match"));
    Ok((out, valid))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;

    fn ramp(h: usize, w: usize, c: usize) -> Array3<u8> {
        Array3::from_shape_fn((h, w, c), |(r, x, k)| ((r * 31 + x * 17 + k * 70) % 256) as u8)
    }

    #[test]
    fn identity_is_exact() {
        let img = ramp(9, 13, 3);
        let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        for border in [WarpBorder::Constant, WarpBorder::Replicate] {
            let (out, valid) = warp_homography_valid(img.view(), &id, 9, 13, border).unwrap();
            assert_eq!(out, img);
            assert!(valid.iter().all(|&v| v));
        }
    }

    #[test]
    fn integer_translation_shifts_and_scaling_the_matrix_changes_nothing() {
        let img = ramp(10, 12, 1);
        let t = [[1.0, 0.0, 3.0], [0.0, 1.0, -2.0], [0.0, 0.0, 1.0]];
        let t5 = [[5.0, 0.0, 15.0], [0.0, 5.0, -10.0], [0.0, 0.0, 5.0]];
        let out = warp_homography(img.view(), &t, 10, 12, WarpBorder::Constant).unwrap();
        let out5 = warp_homography(img.view(), &t5, 10, 12, WarpBorder::Constant).unwrap();
        assert_eq!(out, out5);
        for y in 0..10 {
            for x in 0..12 {
                let (sx, sy) = (x as isize - 3, y as isize + 2);
                let want = if (0..12).contains(&sx) && (0..10).contains(&sy) {
                    img[[sy as usize, sx as usize, 0]]
                } else {
                    0
                };
                assert_eq!(out[[y, x, 0]], want, "({y}, {x})");
            }
        }
    }

    #[test]
    fn errors() {
        let img = ramp(4, 4, 1);
        let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let zero = [[0.0; 3]; 3];
        assert!(matches!(
            warp_homography(img.view(), &zero, 4, 4, WarpBorder::Constant),
            Err(Error::Parameter { name: "matrix", .. })
        ));
        let mut nan = id;
        nan[0][1] = f64::NAN;
        assert!(warp_homography(img.view(), &nan, 4, 4, WarpBorder::Constant).is_err());
        assert!(warp_homography(img.view(), &id, 0, 4, WarpBorder::Constant).is_err());
        let empty = Array3::<u8>::zeros((0, 4, 1));
        assert!(matches!(
            warp_homography(empty.view(), &id, 4, 4, WarpBorder::Constant),
            Err(Error::Empty { .. })
        ));
        let mut f = Array3::<f32>::zeros((3, 3, 1));
        f[[1, 1, 0]] = f32::INFINITY;
        assert!(matches!(
            warp_homography(f.view(), &id, 3, 3, WarpBorder::Constant),
            Err(Error::NonFinite { .. })
        ));
    }

    #[test]
    fn points_at_infinity_are_outside() {
        let img = Array3::<u8>::from_elem((5, 5, 1), 200);
        // The last row of H⁻¹ is (1, 0, -2): w = 0 on column x = 2.
        let hinv = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, -2.0]];
        let h = invert_homography(&hinv).unwrap();
        let (out, valid) = warp_homography_valid(img.view(), &h, 5, 5, WarpBorder::Constant).unwrap();
        assert_eq!(out[[0, 2, 0]], 0);
        assert!(!valid[[0, 2]]);
        let rep = warp_homography(img.view(), &h, 5, 5, WarpBorder::Replicate).unwrap();
        assert!(rep.iter().all(|&v| v == 200));
    }

    #[test]
    fn thread_count_does_not_matter() {
        let img = ramp(200, 150, 3);
        let h = [[0.9, 0.2, 4.0], [-0.1, 1.1, 2.0], [1e-4, -2e-4, 1.0]];
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let a =
            one.install(|| warp_homography_valid(img.view(), &h, 180, 170, WarpBorder::Replicate).unwrap());
        let b = warp_homography_valid(img.view(), &h, 180, 170, WarpBorder::Replicate).unwrap();
        assert_eq!(a, b);
    }
}
