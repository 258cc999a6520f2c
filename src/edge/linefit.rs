//! Robust straight-line fitting, sheet J.3.
//!
//! Total least squares: the line passes through the weighted centroid along
//! the principal eigenvector of the weighted 2 × 2 scatter matrix (angle
//! `½·atan2(2 s_xy, s_xx − s_yy)` in the `(x = col, y = row)` frame,
//! computed without trigonometry so that axis-aligned lines come out
//! exactly).
//! Robust losses are fitted by iteratively reweighted least squares (IRLS)
//! from the plain (user-weighted) fit: each iteration computes the signed
//! distances `r_i` to the current line, the scale `s`, the robust weights
//! and refits with `user weight × robust weight`:
//!
//! * Huber: `w = 1` if `|r| ≤ k·s`, else `k·s / |r|`, `k = 1.345`;
//! * Tukey (biweight): `w = (1 − (r / (c·s))²)²` if `|r| < c·s`, else 0,
//!   `c = 4.685`;
//! * the scale `s` is the caller's (in pixels) or, by default,
//!   `1.4826 · median |r_i|` (MAD about the line, over the points of
//!   positive user weight), floored at `1e-6` px.
//!
//! Iteration stops after `max_iter` refits, or earlier when the line moves
//! by less than `1e-12` (angle, radians, and offset, pixels) or the robust
//! weights would all be zero (the previous line is kept).

use crate::error::{Error, Result};
use ndarray::{ArrayView1, ArrayView2};

/// Loss of [`fit_line`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Loss {
    /// Plain total least squares.
    L2,
    /// Huber (`k = 1.345` scales).
    #[default]
    Huber,
    /// Tukey's biweight (`c = 4.685` scales).
    Tukey,
}

/// Parameters of [`fit_line`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitParams {
    /// The loss.
    pub loss: Loss,
    /// Fixed scale in pixels; `None`: MAD-based, re-estimated each
    /// iteration.
    pub scale: Option<f64>,
    /// Largest number of IRLS refits (default 5).
    pub max_iter: usize,
}

impl Default for FitParams {
    fn default() -> Self {
        FitParams {
            loss: Loss::Huber,
            scale: None,
            max_iter: 5,
        }
    }
}

const HUBER_K: f64 = 1.345;
const TUKEY_C: f64 = 4.685;
const MAD_FACTOR: f64 = 1.482_602_218_505_602;
const MIN_SCALE: f64 = 1e-6;

/// A fitted line.
#[derive(Clone, Debug, PartialEq)]
pub struct LineFit {
    /// The weighted centroid `(row, col)`, a point of the line.
    pub point: [f64; 2],
    /// Unit direction `(d_row, d_col) = (cos θ, −sin θ)`: pointing down
    /// the image, or to the right for a horizontal line.
    pub direction: [f64; 2],
    /// Signed distance of the line from the origin, `ρ = x cos θ + y sin θ`.
    pub rho: f64,
    /// Angle of the line's normal in `[−π/2, π/2)` (scikit-image's
    /// `hough_line` convention).
    pub theta: f64,
    /// Final robust weight of each point, in `[0, 1]` (1 for `L2`).
    pub weights: Vec<f64>,
    /// `√(Σ w r² / Σ w)` over the final weights (user × robust) and the
    /// final line.
    pub rms: f64,
    /// Points of positive user weight within the loss's cut-off of the
    /// final line (`k·s` for Huber, `c·s` for Tukey; all of them for `L2`).
    pub n_inliers: usize,
    /// The scale of the last iteration (pixels; 0 for `L2`).
    pub scale: f64,
    /// Number of IRLS refits done.
    pub iterations: usize,
}

/// A line refined from a Hough peak, with its segment.
#[derive(Clone, Debug, PartialEq)]
pub struct RefinedLine {
    /// The robust fit of the points within `ε` of the Hough line.
    pub fit: LineFit,
    /// Extreme inlier projections onto the refined line `(row, col)`: the
    /// end with the smaller coordinate along `direction` first.
    pub start: [f64; 2],
    /// The other end.
    pub end: [f64; 2],
    /// Points within `ε` of the refined line.
    pub n_inliers: usize,
    /// Which points are those inliers.
    pub inliers: Vec<bool>,
}

/// Line through `(cx, cy)` with normal angle `θ ∈ [−π/2, π/2)`.
#[derive(Clone, Copy)]
struct Line {
    cx: f64,
    cy: f64,
    nx: f64,
    ny: f64,
}

impl Line {
    #[inline]
    fn residual(&self, x: f64, y: f64) -> f64 {
        (x - self.cx) * self.nx + (y - self.cy) * self.ny
    }
}

/// Weighted TLS; `None` if the weights sum to 0.
fn tls(xs: &[f64], ys: &[f64], w: &[f64]) -> Option<Line> {
    let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for ((&x, &y), &wi) in xs.iter().zip(ys).zip(w) {
        sw += wi;
        sx += wi * x;
        sy += wi * y;
    }
    // Weights are finite and >= 0, so the sum is either positive or 0.
    if sw <= 0.0 {
        return None;
    }
    let (cx, cy) = (sx / sw, sy / sw);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for ((&x, &y), &wi) in xs.iter().zip(ys).zip(w) {
        let (dx, dy) = (x - cx, y - cy);
        sxx += wi * dx * dx;
        syy += wi * dy * dy;
        sxy += wi * dx * dy;
    }
    // Principal eigenvector without cancellation: (r + a, b) if a ≥ 0,
    // else (b, r − a), with a = s_xx − s_yy, b = 2 s_xy, r = √(a² + b²);
    // an isotropic scatter (r = 0) takes the x axis.
    let (a, b) = (sxx - syy, 2.0 * sxy);
    let r = a.hypot(b);
    let (mut vx, mut vy) = if a >= 0.0 { (r + a, b) } else { (b, r - a) };
    let len = vx.hypot(vy);
    if len > 0.0 {
        (vx, vy) = (vx / len, vy / len);
    } else {
        (vx, vy) = (1.0, 0.0);
    }
    // Normal (−v_y, v_x), made canonical: nx > 0, or nx = 0 and ny < 0.
    let (mut nx, mut ny) = (-vy + 0.0, vx + 0.0);
    if nx < 0.0 || (nx == 0.0 && ny > 0.0) {
        nx = -nx;
        ny = -ny;
    }
    Some(Line { cx, cy, nx, ny })
}

/// Median of non-negative finite values given as their bit patterns
/// (which order like the values), averaging the two middle ones.
fn median_bits(v: &mut [u64]) -> f64 {
    let n = v.len();
    if n == 0 {
        return 0.0;
    }
    let (_, &mut hi, _) = v.select_nth_unstable(n / 2);
    let hi = f64::from_bits(hi);
    if n % 2 == 1 {
        hi
    } else {
        let lo = f64::from_bits(v[..n / 2].iter().copied().max().unwrap_or(0));
        0.5 * (lo + hi)
    }
}

/// Robust total least-squares line through `(row, col)` points.
///
/// # Arguments
/// * `points` — `(K, 2)` `(row, col)` coordinates, finite, `K ≥ 2`.
/// * `weights` — optional `(K,)` non-negative finite weights.
/// * `params` — loss, scale and iterations.
///
/// # Errors
/// [`Error::Shape`] for points not `(K, 2)` or weights not `(K,)`;
/// [`Error::Parameter`] for fewer than 2 points, non-finite values,
/// negative weights, weights summing to 0, or a non-positive scale.
///
/// # Example
/// ```
/// use ndarray::array;
/// use chromaseg::edge::{fit_line, FitParams};
/// let pts = array![[0.0, 1.0], [1.0, 1.0], [2.0, 1.0], [3.0, 1.0]]; // col = 1
/// let f = fit_line(pts.view(), None, &FitParams::default()).unwrap();
/// assert!(f.theta.abs() < 1e-12 && (f.rho - 1.0).abs() < 1e-12);
/// assert_eq!(f.direction, [1.0, 0.0]);
/// ```
pub fn fit_line(
    points: ArrayView2<'_, f64>,
    weights: Option<ArrayView1<'_, f64>>,
    params: &FitParams,
) -> Result<LineFit> {
    let (xs, ys) = split_points(points)?;
    let uw: Vec<f64> = match weights {
        None => vec![1.0; xs.len()],
        Some(w) => {
            if w.len() != xs.len() {
                return Err(Error::Shape {
                    what: "weights",
                    expected: format!("({},) to match the points", xs.len()),
                    got: crate::error::fmt_shape(w.shape()),
                });
            }
            if let Some(v) = w.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
                return Err(Error::param(
                    "weights",
                    format!("must be finite and >= 0, got {v}"),
                ));
            }
            w.to_vec()
        }
    };
    fit_xy(&xs, &ys, &uw, params)
}

fn split_points(points: ArrayView2<'_, f64>) -> Result<(Vec<f64>, Vec<f64>)> {
    if points.ncols() != 2 {
        return Err(Error::Shape {
            what: "points",
            expected: "(K, 2) (row, col) pairs".into(),
            got: crate::error::fmt_shape(points.shape()),
        });
    }
    if let Some(v) = points.iter().find(|v| !v.is_finite()) {
        return Err(Error::param("points", format!("must be finite, got {v}")));
    }
    let ys = points.column(0).to_vec();
    let xs = points.column(1).to_vec();
    Ok((xs, ys))
}

fn fit_xy(xs: &[f64], ys: &[f64], uw: &[f64], params: &FitParams) -> Result<LineFit> {
    let n = xs.len();
    if n < 2 {
        return Err(Error::param("points", format!("need at least 2 points, got {n}")));
    }
    if let Some(s) = params.scale {
        if !(s.is_finite() && s > 0.0) {
            return Err(Error::param("scale", format!("must be finite and > 0, got {s}")));
        }
    }
    let mut line = tls(xs, ys, uw).ok_or_else(|| Error::param("weights", "the weights sum to 0"))?;
    let mut rob = vec![1.0; n];
    let mut scale = 0.0;
    let mut iterations = 0;
    let mut res = vec![0.0; n];
    let mut absr = Vec::with_capacity(n);
    let cutoff = |s: f64| match params.loss {
        Loss::Huber => HUBER_K * s,
        Loss::Tukey => TUKEY_C * s,
        Loss::L2 => f64::INFINITY,
    };
    if params.loss != Loss::L2 {
        let mut tw = vec![0.0; n];
        let mut new_rob = vec![0.0; n];
        for _ in 0..params.max_iter {
            for ((r, &x), &y) in res.iter_mut().zip(xs).zip(ys) {
                *r = line.residual(x, y);
            }
            let s = match params.scale {
                Some(s) => s,
                None => {
                    absr.clear();
                    absr.extend((0..n).filter(|&i| uw[i] > 0.0).map(|i| res[i].abs().to_bits()));
                    (MAD_FACTOR * median_bits(&mut absr)).max(MIN_SCALE)
                }
            };
            let c = cutoff(s);
            // Branch-free weights (the loops vectorise): Huber c / max(|r|, c)
            // is exactly 1 for |r| <= c; Tukey max(1 − u², 0)² is 0 for
            // |r| >= c.
            let it = new_rob.iter_mut().zip(tw.iter_mut()).zip(res.iter().zip(uw));
            match params.loss {
                Loss::Huber => {
                    for ((nr, t), (&r, &u)) in it {
                        *nr = c / r.abs().max(c);
                        *t = u * *nr;
                    }
                }
                Loss::Tukey => {
                    for ((nr, t), (&r, &u)) in it {
                        let q = r.abs() / c;
                        let v = (1.0 - q * q).max(0.0);
                        *nr = v * v;
                        *t = u * *nr;
                    }
                }
                Loss::L2 => {}
            }
            let Some(next) = tls(xs, ys, &tw) else { break };
            scale = s;
            iterations += 1;
            std::mem::swap(&mut rob, &mut new_rob);
            let moved = (next.nx - line.nx).abs() + (next.ny - line.ny).abs();
            let shift = line.residual(next.cx, next.cy).abs() + next.residual(line.cx, line.cy).abs();
            line = next;
            if moved < 1e-12 && shift < 1e-12 {
                break;
            }
        }
    }
    // Final residuals, rms, inliers.
    let c = if params.loss == Loss::L2 {
        f64::INFINITY
    } else {
        cutoff(scale)
    };
    let (mut swr, mut sw) = (0.0, 0.0);
    let mut n_in = 0;
    for i in 0..n {
        let r = line.residual(xs[i], ys[i]);
        let w = uw[i] * rob[i];
        swr += w * r * r;
        sw += w;
        if uw[i] > 0.0 && r.abs() <= c {
            n_in += 1;
        }
    }
    let rms = if sw > 0.0 { (swr / sw).sqrt() } else { 0.0 };
    let theta = line.ny.atan2(line.nx) + 0.0;
    Ok(LineFit {
        point: [line.cy, line.cx],
        direction: [line.nx, -line.ny],
        rho: line.cx * line.nx + line.cy * line.ny + 0.0,
        theta,
        weights: rob,
        rms,
        n_inliers: n_in,
        scale,
        iterations,
    })
}

/// Refine a Hough line `(ρ, θ)`: fit the points within `epsilon` of it
/// robustly, then report the points within `epsilon` of the refined line,
/// their count and their extent along it.
///
/// Returns `None` when fewer than 2 points lie within `epsilon` of the
/// Hough line (no line, sheet J.3).
///
/// # Errors
/// As [`fit_line`], and [`Error::Parameter`] for a non-finite `rho` /
/// `theta` or an `epsilon` that is not finite and positive.
///
/// # Example
/// ```
/// use ndarray::Array2;
/// use chromaseg::edge::{refine_line, FitParams};
/// // Points on col = 5 (θ = 0, ρ = 5) from row 2 to row 9, and an outlier.
/// let mut pts: Vec<[f64; 2]> = (2..10).map(|r| [r as f64, 5.0]).collect();
/// pts.push([0.0, 30.0]);
/// let a = Array2::from_shape_vec((9, 2), pts.concat()).unwrap();
/// let l = refine_line(a.view(), 5.4, 0.02, 1.5, &FitParams::default()).unwrap().unwrap();
/// assert_eq!(l.n_inliers, 8);
/// assert!((l.fit.rho - 5.0).abs() < 1e-9 && l.fit.theta.abs() < 1e-9);
/// assert!((l.start[0] - 2.0).abs() < 1e-9 && (l.end[0] - 9.0).abs() < 1e-9);
/// ```
pub fn refine_line(
    points: ArrayView2<'_, f64>,
    rho: f64,
    theta: f64,
    epsilon: f64,
    params: &FitParams,
) -> Result<Option<RefinedLine>> {
    if !(rho.is_finite() && theta.is_finite()) {
        return Err(Error::param(
            "rho",
            format!("rho and theta must be finite, got {rho}, {theta}"),
        ));
    }
    if !(epsilon.is_finite() && epsilon > 0.0) {
        return Err(Error::param(
            "epsilon",
            format!("must be finite and > 0, got {epsilon}"),
        ));
    }
    let (xs, ys) = split_points(points)?;
    let (c, s) = (theta.cos(), theta.sin());
    let (mut sx, mut sy) = (Vec::new(), Vec::new());
    for i in 0..xs.len() {
        if (xs[i] * c + ys[i] * s - rho).abs() <= epsilon {
            sx.push(xs[i]);
            sy.push(ys[i]);
        }
    }
    if sx.len() < 2 {
        return Ok(None);
    }
    let ones = vec![1.0; sx.len()];
    let fit = fit_xy(&sx, &sy, &ones, params)?;
    let (py, px) = (fit.point[0], fit.point[1]);
    let (dy, dx) = (fit.direction[0], fit.direction[1]);
    let (nx, ny) = (fit.theta.cos(), fit.theta.sin());
    let mut inliers = vec![false; xs.len()];
    let (mut tmin, mut tmax, mut count) = (f64::INFINITY, f64::NEG_INFINITY, 0);
    for i in 0..xs.len() {
        let (ex, ey) = (xs[i] - px, ys[i] - py);
        if (ex * nx + ey * ny).abs() <= epsilon {
            inliers[i] = true;
            count += 1;
            let t = ex * dx + ey * dy;
            tmin = tmin.min(t);
            tmax = tmax.max(t);
        }
    }
    if count == 0 {
        (tmin, tmax) = (0.0, 0.0);
    }
    Ok(Some(RefinedLine {
        start: [py + tmin * dy, px + tmin * dx],
        end: [py + tmax * dy, px + tmax * dx],
        n_inliers: count,
        inliers,
        fit,
    }))
}
