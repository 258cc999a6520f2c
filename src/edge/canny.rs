//! Colour Canny: non-maximum suppression along the Di Zenzo direction, then
//! hysteresis (sheet J.1, "thin edges").
//!
//! The rule is scikit-image's `canny` with the grey gradient `(g_x, g_y)`
//! replaced by the principal eigenvector `v` of the Di Zenzo tensor, taken
//! without cancellation as `v = (r + a, b)` when `a ≥ 0` and `v = (b, r − a)`
//! otherwise (`a = g_xx − g_yy`, `b = 2 g_xy`, `r = √(a² + b²)`); on a grey
//! image `v` is a multiple of `(g_x, g_y)` and the interpolation weights are
//! the same correctly rounded ratio `|g_y| / |g_x|` (or its inverse).
//!
//! * Candidates: pixels off the one-pixel image border (inside the mask
//!   eroded by a 3 × 3 square, when a mask is given) with `m ≥ low` and
//!   `m > 0`, where `m = √λ+` in `f64`.
//! * Non-maximum suppression (bilinear): with `v = (v_x, v_y)`, the two
//!   neighbours on each side of the pixel along `±v` are interpolated with
//!   weight `w = min(|v_x|, |v_y|) / max(|v_x|, |v_y|)` (scikit-image's
//!   octant rule, `v_y ≤ 0` / `v_x ≤ 0` counting as "down" / "left"); the
//!   pixel survives when both interpolated values are `≤ m`.
//! * Hysteresis: survivors with `m ≥ high` are edges, and so is every
//!   survivor 8-connected to an edge through survivors.

use super::dizenzo::source;
use crate::error::{Error, Result};
use crate::sample::Sample;
use ndarray::{Array2, ArrayView2, ArrayView3};

/// Thresholds of [`color_canny`], on the magnitude `√λ+` (raw input units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CannyParams {
    /// Weak threshold: non-maximum survivors need `m ≥ low`.
    pub low: f64,
    /// Strong threshold: hysteresis starts from survivors with `m ≥ high`.
    pub high: f64,
}

impl Default for CannyParams {
    /// `low = 20`, `high = 40` (8-bit scale, an unsmoothed Sobel of a
    /// clean step of 5–10 levels).
    fn default() -> Self {
        CannyParams {
            low: 20.0,
            high: 40.0,
        }
    }
}

/// Thin colour edges (see the module notes for the exact rule).
///
/// # Arguments
/// * `image` — `(rows, cols, channels)` of any [`Sample`] type.
/// * `mask` — optional `(rows, cols)`: the gradient is computed on it only
///   and edges lie inside it, eroded by one pixel.
/// * `params` — the thresholds.
///
/// # Errors
/// As [`super::di_zenzo`], and [`Error::Parameter`] when `low` or `high`
/// is negative or not finite, or `low > high`.
///
/// # Example
/// ```
/// use ndarray::Array3;
/// use chromaseg::edge::{color_canny, CannyParams};
/// let mut img = Array3::<u8>::zeros((6, 8, 3));
/// for r in 0..6 { for c in 4..8 { img[[r, c, 1]] = 100; } }
/// let e = color_canny(img.view(), None, &CannyParams { low: 50.0, high: 100.0 }).unwrap();
/// // A step between columns 3 and 4: both columns have the same strength,
/// // the tie keeps both (the `≤` rule); the border rows are never edges.
/// assert!(e[[2, 3]] && e[[2, 4]] && !e[[2, 2]] && !e[[0, 3]]);
/// ```
pub fn color_canny<T: Sample>(
    image: ArrayView3<'_, T>,
    mask: Option<ArrayView2<'_, bool>>,
    params: &CannyParams,
) -> Result<Array2<bool>> {
    let CannyParams { low, high } = *params;
    for (name, v) in [("low", low), ("high", high)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::param(name, format!("must be finite and >= 0, got {v}")));
        }
    }
    if low > high {
        return Err(Error::param(
            "low",
            format!("must be <= high ({high}), got {low}"),
        ));
    }
    let image = image.as_standard_layout();
    let image = image.view();
    let mask = mask.map(|m| m.as_standard_layout().to_owned());
    let mview = mask.as_ref().map(|m| m.view());
    let (src, mask) = source(&image, mview.as_ref())?;
    let (h, w) = (src.h, src.w);
    // Magnitude and eigenvector, f64.
    let mut mag = vec![0f64; h * w];
    let mut vec2 = vec![[0f64; 2]; h * w];
    let rows = crate::parallel::rows_per_task(w);
    super::for_each_rows2(&mut mag, &mut vec2, w, rows, |r0, m, v| {
        let r1 = r0 + m.len() / w;
        src.for_each_run(r0, r1, mask, |r, x0, gxx, gyy, gxy| {
            let o = (r - r0) * w + x0;
            for i in 0..gxx.len() {
                let a = gxx[i] - gyy[i];
                let b = 2.0 * gxy[i];
                let rr = (a * a + b * b).sqrt();
                m[o + i] = (0.5 * ((gxx[i] + gyy[i]) + rr)).sqrt();
                v[o + i] = if a >= 0.0 { [rr + a, b] } else { [b, rr - a] };
            }
        });
    });
    // Non-maximum suppression: 0 = no, 1 = weak survivor, 2 = strong.
    let mut state = vec![0u8; h * w];
    if h >= 3 && w >= 3 {
        let valid = |r: usize, c: usize| match mask {
            None => true,
            Some(ms) => (r - 1..=r + 1).all(|rr| ms[rr * w + c - 1..=rr * w + c + 1].iter().all(|&b| b)),
        };
        let mag = &mag;
        let vec2 = &vec2;
        crate::parallel::for_each_chunk_mut(&mut state, rows * w, |i, st| {
            let r0 = i * rows;
            for (k, srow) in st.chunks_mut(w).enumerate() {
                let r = r0 + k;
                if r == 0 || r + 1 >= h {
                    continue;
                }
                for c in 1..w - 1 {
                    let m = mag[r * w + c];
                    if !(m >= low && m > 0.0 && valid(r, c)) {
                        continue;
                    }
                    if survives(mag, w, r, c, m, vec2[r * w + c]) {
                        srow[c] = if m >= high { 2 } else { 1 };
                    }
                }
            }
        });
    }
    Ok(hysteresis(state, h, w))
}

/// scikit-image's bilinear octant rule with `(isobel, jsobel) = (v_y, v_x)`.
#[inline]
fn survives(mag: &[f64], w: usize, r: usize, c: usize, m: f64, v: [f64; 2]) -> bool {
    let (vx, vy) = (v[0], v[1]);
    let at = |dr: isize, dc: isize| mag[(r as isize + dr) as usize * w + (c as isize + dc) as usize];
    let is_down = vy <= 0.0;
    let is_left = vx <= 0.0;
    let cond1 = (!is_down && !is_left) || (is_down && is_left);
    let (ai, aj) = (vy.abs(), vx.abs());
    let (wt, n11, n12, n21, n22);
    if cond1 {
        if ai > aj {
            wt = aj / ai;
            (n11, n12, n21, n22) = (at(1, 0), at(1, 1), at(-1, 0), at(-1, -1));
        } else {
            wt = ai / aj;
            (n11, n12, n21, n22) = (at(0, 1), at(1, 1), at(0, -1), at(-1, -1));
        }
    } else if ai < aj {
        wt = ai / aj;
        (n11, n12, n21, n22) = (at(0, 1), at(-1, 1), at(0, -1), at(1, -1));
    } else {
        wt = aj / ai;
        (n11, n12, n21, n22) = (at(-1, 0), at(-1, 1), at(1, 0), at(1, -1));
    }
    (n12 * wt + n11 * (1.0 - wt)) <= m && (n22 * wt + n21 * (1.0 - wt)) <= m
}

/// Keep the weak survivors 8-connected to a strong one (iterative flood
/// fill from every strong pixel; the result does not depend on the order).
fn hysteresis(mut state: Vec<u8>, h: usize, w: usize) -> Array2<bool> {
    let mut out = vec![false; h * w];
    let mut stack: Vec<usize> = Vec::new();
    for start in 0..h * w {
        if state[start] != 2 {
            continue;
        }
        state[start] = 0;
        out[start] = true;
        stack.push(start);
        while let Some(p) = stack.pop() {
            let (r, c) = (p / w, p % w);
            for rr in r.saturating_sub(1)..(r + 2).min(h) {
                for cc in c.saturating_sub(1)..(c + 2).min(w) {
                    let q = rr * w + cc;
                    if state[q] != 0 {
                        state[q] = 0;
                        out[q] = true;
                        stack.push(q);
                    }
                }
            }
        }
    }
    Array2::from_shape_vec((h, w), out).expect("h × w")
}
