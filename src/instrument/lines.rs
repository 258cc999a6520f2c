//! The line stage: the shaft's candidate limbs and the pairs that may bound
//! it, from the edge points of one candidate region.

use crate::edge::{
    fit_line, hough_line_points, hough_size, refine_line, FitParams, HoughAngles, HoughVoting,
};
use crate::error::{Error, Result};
use ndarray::{ArrayView2, Axis};

/// A fitted segment: `ρ = x cos θ + y sin θ` (x = column, y = row), its end
/// points `(row, col)`, its support and the rms distance of the fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Distance of the line from the origin (px).
    pub rho: f64,
    /// Angle of the normal, radians.
    pub theta: f64,
    /// First end point `(row, col)`.
    pub p0: [f64; 2],
    /// Second end point `(row, col)`.
    pub p1: [f64; 2],
    /// Points of the run the segment was fitted to.
    pub n_inliers: usize,
    /// RMS distance of the fit, px.
    pub rms: f64,
}

impl Segment {
    /// Unit direction `(d_row, d_col) = (cos θ, −sin θ)`.
    fn direction(&self) -> [f64; 2] {
        [self.theta.cos(), -self.theta.sin()]
    }
    /// Signed distance of `(row, col)` from the line.
    fn distance_at(&self, row: f64, col: f64) -> f64 {
        col * self.theta.cos() + row * self.theta.sin() - self.rho
    }
}

/// Parameters of [`line_candidates`] (those of
/// `chromaseg.instrument.fit_line_pair`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairParams {
    /// Hough peaks examined.
    pub num_peaks: usize,
    /// Inlier distance of the refinement (px, > 0).
    pub epsilon: f64,
    /// Largest angle between the two lines, degrees.
    pub max_pair_angle: f64,
    /// Smallest distance between the two lines at their common middle, px.
    pub min_pair_width: f64,
    /// Peaks must reach this fraction of the highest accumulator cell.
    pub peak_threshold: f64,
    /// Gap splitting distance, px.
    pub max_gap: f64,
    /// Lines with fewer points in their run are dropped.
    pub min_inliers: usize,
    /// Share of the points between the lines that must lie in the region.
    pub min_fill: f64,
    /// Largest share of the points just outside the lines in the region.
    pub max_outside_fill: f64,
}

/// The lines of a candidate and the pairs of them that pass the tests.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct LineCandidates {
    /// The refined, gap-split lines, in the order of their Hough peaks.
    pub lines: Vec<Segment>,
    /// `(i, j)`, `i < j`, in loop order: the pairs of [`lines`](Self::lines)
    /// that pass the angle, width, overlap and region tests.
    pub pairs: Vec<(usize, usize)>,
}

const FIT: FitParams = FitParams {
    loss: crate::edge::Loss::Huber,
    scale: None,
    max_iter: 5,
};

/// The longest gap-free run of collinear points, refitted.
///
/// The points (`(row, col)`) are fitted (Huber total least squares),
/// projected onto the fit and sorted by projection (stably); the run of
/// consecutive projections at most `max_gap` apart with the most points
/// (the first such) is refitted on its own, in projection order. The
/// segment spans the run's projections onto the refit. `None` for fewer
/// than two points, in the input or the run.
///
/// # Errors
/// Those of [`fit_line`] (non-finite coordinates).
pub fn longest_run(points: ArrayView2<'_, f64>, max_gap: f64) -> Result<Option<Segment>> {
    let n = points.nrows();
    if n < 2 {
        return Ok(None);
    }
    if points.ncols() != 2 {
        return Err(Error::param(
            "points",
            format!("expected (K, 2), got {} columns", points.ncols()),
        ));
    }
    let fit = fit_line(points, None, &FIT)?;
    let (d, c) = (fit.direction, fit.point);
    let t: Vec<f64> = points
        .axis_iter(Axis(0))
        .map(|p| (p[0] - c[0]) * d[0] + (p[1] - c[1]) * d[1])
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| t[a].partial_cmp(&t[b]).unwrap_or(std::cmp::Ordering::Equal));
    let (mut best_s, mut best_len, mut s) = (0usize, 0usize, 0usize);
    for i in 1..=n {
        if i == n || t[order[i]] - t[order[i - 1]] > max_gap {
            if i - s > best_len {
                (best_s, best_len) = (s, i - s);
            }
            s = i;
        }
    }
    if best_len < 2 {
        return Ok(None);
    }
    let mut run = ndarray::Array2::<f64>::zeros((best_len, 2));
    for (k, &i) in order[best_s..best_s + best_len].iter().enumerate() {
        run[[k, 0]] = points[[i, 0]];
        run[[k, 1]] = points[[i, 1]];
    }
    let fit = fit_line(run.view(), None, &FIT)?;
    let (d, c) = (fit.direction, fit.point);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in run.axis_iter(Axis(0)) {
        let tt = (p[0] - c[0]) * d[0] + (p[1] - c[1]) * d[1];
        lo = lo.min(tt);
        hi = hi.max(tt);
    }
    Ok(Some(Segment {
        rho: fit.rho,
        theta: fit.theta,
        p0: [c[0] + d[0] * lo, c[1] + d[1] * lo],
        p1: [c[0] + d[0] * hi, c[1] + d[1] * hi],
        n_inliers: best_len,
        rms: fit.rms,
    }))
}

/// Highest accumulator cells first (ties in raster order), each
/// suppressing a 9-distance × 10-angle window around it, the window
/// wrapping in angle with the distance mirrored (θ and θ ± π are the same
/// line with −ρ). Returns `(distance index, angle index)` pairs.
fn greedy_peaks(acc: &ndarray::Array2<u64>, num_peaks: usize, threshold: f64) -> Vec<(usize, usize)> {
    let (n_d, n_a) = acc.dim();
    let flat = acc.as_slice().expect("standard layout");
    let mut cand: Vec<u32> = (0..flat.len() as u32)
        .filter(|&i| flat[i as usize] as f64 >= threshold)
        .collect();
    cand.sort_by(|&a, &b| flat[b as usize].cmp(&flat[a as usize]).then(a.cmp(&b)));
    let (rd, ra) = (4usize, 5usize);
    let mut chosen: Vec<(usize, usize)> = Vec::new();
    for idx in cand {
        let (d, a) = (idx as usize / n_a, idx as usize % n_a);
        let ok = chosen.iter().all(|&(cd, ca)| {
            let da = a.abs_diff(ca);
            !((da <= ra && d.abs_diff(cd) <= rd) || (n_a - da <= ra && (n_d - 1 - d).abs_diff(cd) <= rd))
        });
        if ok {
            chosen.push((d, a));
            if chosen.len() >= num_peaks {
                break;
            }
        }
    }
    chosen
}

/// Angle between two line normals modulo π, in [0, π/2].
fn angle_diff(t1: f64, t2: f64) -> f64 {
    let d = (t1 - t2).abs() % std::f64::consts::PI;
    d.min(std::f64::consts::PI - d)
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn overlap(a: &Segment, b: &Segment) -> bool {
    let d = a.direction();
    let (a0, a1) = (dot(a.p0, d), dot(a.p1, d));
    let (b0, b1) = (dot(b.p0, d), dot(b.p1, d));
    let (sa0, sa1) = if a0 <= a1 { (a0, a1) } else { (a1, a0) };
    let (sb0, sb1) = if b0 <= b1 { (b0, b1) } else { (b1, b0) };
    sa1.min(sb1) > sa0.max(sb0)
}

/// numpy's `linspace(0.1, 0.9, 24)`.
fn samples() -> [f64; 24] {
    let step = (0.9 - 0.1) / 23.0;
    let mut s = [0.0; 24];
    for (i, v) in s.iter_mut().enumerate() {
        *v = i as f64 * step + 0.1;
    }
    s[23] = 0.9;
    s
}

fn round_index(v: f64) -> i64 {
    v.round_ties_even() as i64
}

/// Share of 72 points between the two lines (at 30, 50 and 70 % of the way
/// between matched samples) inside the region.
fn fill(a: &Segment, b: &Segment, region: ArrayView2<'_, bool>) -> f64 {
    let (h, w) = region.dim();
    let da = a.direction();
    let (pb0, pb1) = if dot([b.p1[0] - b.p0[0], b.p1[1] - b.p0[1]], da) < 0.0 {
        (b.p1, b.p0)
    } else {
        (b.p0, b.p1)
    };
    let s = samples();
    let mut inside = 0usize;
    for f in [0.3, 0.5, 0.7] {
        for &si in &s {
            let qa = [
                a.p0[0] + (a.p1[0] - a.p0[0]) * si,
                a.p0[1] + (a.p1[1] - a.p0[1]) * si,
            ];
            let qb = [pb0[0] + (pb1[0] - pb0[0]) * si, pb0[1] + (pb1[1] - pb0[1]) * si];
            let r = round_index(qa[0] + (qb[0] - qa[0]) * f).clamp(0, h as i64 - 1) as usize;
            let c = round_index(qa[1] + (qb[1] - qa[1]) * f).clamp(0, w as i64 - 1) as usize;
            inside += usize::from(region[[r, c]]);
        }
    }
    inside as f64 / 72.0
}

/// Share of the points 5 px outside each line (away from the other one)
/// that lie in the region, over the points inside the image (0 if none).
fn outside_fill(a: &Segment, b: &Segment, region: ArrayView2<'_, bool>) -> f64 {
    let (h, w) = region.dim();
    let s = samples();
    let (mut hits, mut total) = (0usize, 0usize);
    for (ln, other) in [(a, b), (b, a)] {
        let mut nrm = [ln.theta.sin(), ln.theta.cos()];
        let mid = [
            0.5 * (other.p0[0] + other.p1[0]),
            0.5 * (other.p0[1] + other.p1[1]),
        ];
        if dot([mid[0] - ln.p0[0], mid[1] - ln.p0[1]], nrm) > 0.0 {
            nrm = [-nrm[0], -nrm[1]];
        }
        for &si in &s {
            let q0 = ln.p0[0] + (ln.p1[0] - ln.p0[0]) * si + 5.0 * nrm[0];
            let q1 = ln.p0[1] + (ln.p1[1] - ln.p0[1]) * si + 5.0 * nrm[1];
            let (r, c) = (round_index(q0), round_index(q1));
            if r >= 0 && r < h as i64 && c >= 0 && c < w as i64 {
                total += 1;
                hits += usize::from(region[[r as usize, c as usize]]);
            }
        }
    }
    if total == 0 {
        0.0
    } else {
        hits as f64 / total as f64
    }
}

/// The lines of one candidate's edge points and the pairs that may bound it.
///
/// Hough transform of the points (`angles`, 1 px in ρ, optional oriented
/// voting), greedy peaks (see `chromaseg.instrument.fit_line_pair`) down to
/// `max(peak_threshold · top, 2)`, each refined ([`refine_line`], Huber,
/// `epsilon`) and cut to its [`longest_run`], kept with at least
/// `min_inliers` points. A pair passes when the angle between its lines is
/// at most `max_pair_angle`, their distance at the middle of the four end
/// points at least `min_pair_width`, their extents overlap along the first
/// line, and, with a region, at least `min_fill` of the points between them
/// and at most `max_outside_fill` of those 5 px outside lie in it.
///
/// # Errors
/// [`Error::Parameter`] for points outside `shape` or not `(K, 2)`, and the
/// errors of the Hough transform and the fits.
pub fn line_candidates(
    points: ArrayView2<'_, f64>,
    shape: (usize, usize),
    angles: &HoughAngles,
    voting: Option<HoughVoting<'_>>,
    region: Option<ArrayView2<'_, bool>>,
    p: &PairParams,
) -> Result<LineCandidates> {
    if points.ncols() != 2 {
        return Err(Error::param(
            "points",
            format!("expected (K, 2), got {} columns", points.ncols()),
        ));
    }
    if let Some(r) = region {
        if r.dim() != shape {
            return Err(Error::Shape {
                what: "region",
                expected: format!("{shape:?}"),
                got: format!("{:?}", r.dim()),
            });
        }
    }
    let mut out = LineCandidates::default();
    if points.nrows() < 4 {
        return Ok(out);
    }
    let mut rows = Vec::with_capacity(points.nrows());
    let mut cols = Vec::with_capacity(points.nrows());
    for q in points.axis_iter(Axis(0)) {
        if !(q[0] >= 0.0 && q[1] >= 0.0 && q[0] < shape.0 as f64 && q[1] < shape.1 as f64) {
            return Err(Error::param(
                "points",
                format!("({}, {}) lies outside the image {shape:?}", q[0], q[1]),
            ));
        }
        rows.push(q[0] as usize);
        cols.push(q[1] as usize);
    }
    let acc = hough_line_points(&rows, &cols, shape, angles, voting)?;
    let top = acc.iter().copied().max().unwrap_or(0) as f64;
    let d = hough_size(shape.0, shape.1) as f64;
    let theta = angles.theta();
    let pts = points.as_standard_layout();
    for (di, ai) in greedy_peaks(&acc, p.num_peaks, (p.peak_threshold * top).max(2.0)) {
        let Some(r) = refine_line(pts.view(), di as f64 - d, theta[ai], p.epsilon, &FIT)? else {
            continue;
        };
        if r.n_inliers < 2 {
            continue;
        }
        let sel: Vec<usize> = (0..r.inliers.len()).filter(|&i| r.inliers[i]).collect();
        let sub = pts.select(Axis(0), &sel);
        if let Some(ln) = longest_run(sub.view(), p.max_gap)? {
            if ln.n_inliers >= p.min_inliers {
                out.lines.push(ln);
            }
        }
    }
    let max_angle = p.max_pair_angle * (std::f64::consts::PI / 180.0);
    let lines = &out.lines;
    for i in 0..lines.len() {
        for j in i + 1..lines.len() {
            let (a, b) = (&lines[i], &lines[j]);
            if angle_diff(a.theta, b.theta) > max_angle {
                continue;
            }
            let mid = [
                0.25 * (a.p0[0] + a.p1[0] + b.p0[0] + b.p1[0]),
                0.25 * (a.p0[1] + a.p1[1] + b.p0[1] + b.p1[1]),
            ];
            let na = [a.theta.cos(), a.theta.sin()];
            let nb = [b.theta.cos(), b.theta.sin()];
            let same = if dot(na, nb) >= 0.0 { 1.0 } else { -1.0 };
            let width = (a.distance_at(mid[0], mid[1]) - b.distance_at(mid[0], mid[1]) * same).abs();
            if width < p.min_pair_width || !overlap(a, b) {
                continue;
            }
            if let Some(reg) = region {
                if fill(a, b, reg) < p.min_fill || outside_fill(a, b, reg) > p.max_outside_fill {
                    continue;
                }
            }
            out.pairs.push((i, j));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    fn params() -> PairParams {
        PairParams {
            num_peaks: 8,
            epsilon: 1.5,
            max_pair_angle: 15.0,
            min_pair_width: 6.0,
            peak_threshold: 0.25,
            max_gap: 10.0,
            min_inliers: 20,
            min_fill: 0.7,
            max_outside_fill: 0.5,
        }
    }

    #[test]
    fn finds_the_two_limbs_of_a_band() {
        // rows 20 and 40 of a 60 × 100 image, columns 10..90
        let mut pts = Vec::new();
        for r in [20.0, 40.0] {
            for c in 10..90 {
                pts.extend([r, c as f64]);
            }
        }
        let a = Array2::from_shape_vec((pts.len() / 2, 2), pts).unwrap();
        let mut region = Array2::from_elem((60, 100), false);
        region.slice_mut(ndarray::s![20..41, 10..90]).fill(true);
        let out = line_candidates(
            a.view(),
            (60, 100),
            &HoughAngles::skimage_default(),
            None,
            Some(region.view()),
            &params(),
        )
        .unwrap();
        assert_eq!(out.lines.len(), 2);
        assert_eq!(out.pairs, vec![(0, 1)]);
        let rows: Vec<f64> = out.lines.iter().map(|l| 0.5 * (l.p0[0] + l.p1[0])).collect();
        assert!(
            rows.iter().any(|&r| (r - 20.0).abs() < 1e-9) && rows.iter().any(|&r| (r - 40.0).abs() < 1e-9)
        );
    }

    #[test]
    fn longest_run_keeps_the_larger_part() {
        // 30 points on row 5 at columns 0..30, then 10 more after a gap of 20
        let mut pts = Vec::new();
        for c in (0..30).chain(50..60) {
            pts.extend([5.0, c as f64]);
        }
        let a = Array2::from_shape_vec((40, 2), pts).unwrap();
        let s = longest_run(a.view(), 10.0).unwrap().unwrap();
        assert_eq!(s.n_inliers, 30);
        let (lo, hi) = (s.p0[1].min(s.p1[1]), s.p0[1].max(s.p1[1]));
        assert!((lo - 0.0).abs() < 1e-9 && (hi - 29.0).abs() < 1e-9);
    }

    #[test]
    fn rejects_points_outside_the_image() {
        let a = Array2::from_shape_vec((4, 2), vec![0.0, 0.0, 1.0, 1.0, 2.0, 2.0, 9.0, 9.0]).unwrap();
        let e = line_candidates(
            a.view(),
            (5, 5),
            &HoughAngles::skimage_default(),
            None,
            None,
            &params(),
        );
        assert!(matches!(e, Err(Error::Parameter { .. })));
    }
}
