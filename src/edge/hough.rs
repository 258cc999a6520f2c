//! The standard Hough transform for lines and scikit-image's peak picking,
//! sheet J.2.
//!
//! Accumulator: `(2D + 1, n_θ)` counts with `D = ⌈√(rows² + cols²)⌉`; the
//! edge pixel `(x = col, y = row)` votes, for every angle `θ_j`, in the bin
//! `round(cos θ_j · x + sin θ_j · y) + D`, where `round` halves away from
//! zero (`(r + 0.5)` truncated for `r > 0`, `(r − 0.5)` truncated
//! otherwise) and the product-sum is evaluated in `f64` in that order —
//! scikit-image 0.26's `hough_line`, bit for bit given the same `cos` /
//! `sin` tables (see [`HoughAngles::with_tables`]).
//!
//! Oriented voting (O'Gorman & Clowes 1976): with a per-pixel direction `φ`
//! (the normal of the edge, e.g. the Di Zenzo direction), a pixel votes
//! only for the angles with `|θ_j − φ| ≤ tolerance` modulo π.
//!
//! Parallelism: the angles are split into blocks of [`ANGLES_PER_TASK`];
//! each task owns its block's columns of the accumulator, so there is no
//! per-thread copy of the accumulator to sum and counts are exact whatever
//! the number of threads.

use super::dizenzo::dispatch;
use crate::error::{Error, Result};
use ndarray::{Array2, ArrayView2};

/// Angles per parallel task: 8 angles × the edge pixels is the unit of
/// work (about 40 µs for 5 000 pixels), and the task's accumulator block
/// (8 × (2D + 1) counts, 51 KB at 640 × 480) stays in L2.
pub const ANGLES_PER_TASK: usize = 8;

/// The angle grid of a Hough transform with its cosine and sine tables.
#[derive(Clone, Debug, PartialEq)]
pub struct HoughAngles {
    theta: Vec<f64>,
    cos: Vec<f64>,
    sin: Vec<f64>,
}

impl HoughAngles {
    /// Angles in radians, tables computed with Rust's `cos` / `sin`.
    ///
    /// # Errors
    /// [`Error::Parameter`] if an angle is not finite.
    pub fn new(theta: &[f64]) -> Result<Self> {
        let cos = theta.iter().map(|t| t.cos()).collect();
        let sin = theta.iter().map(|t| t.sin()).collect();
        Self::with_tables(theta.to_vec(), cos, sin)
    }

    /// Angles with caller-supplied tables (e.g. numpy's `np.cos(theta)`,
    /// `np.sin(theta)`, for bit-identical results with scikit-image).
    ///
    /// # Errors
    /// [`Error::Parameter`] for tables of another length or non-finite
    /// values.
    pub fn with_tables(theta: Vec<f64>, cos: Vec<f64>, sin: Vec<f64>) -> Result<Self> {
        if cos.len() != theta.len() || sin.len() != theta.len() {
            return Err(Error::param(
                "theta",
                "cos and sin tables must have the length of theta",
            ));
        }
        if let Some(v) = theta.iter().chain(&cos).chain(&sin).find(|v| !v.is_finite()) {
            return Err(Error::param("theta", format!("angles must be finite, got {v}")));
        }
        if let Some(v) = cos.iter().chain(&sin).find(|v| v.abs() > 1.0) {
            return Err(Error::param(
                "theta",
                format!("cos / sin tables must lie in [-1, 1], got {v}"),
            ));
        }
        Ok(HoughAngles { theta, cos, sin })
    }

    /// scikit-image's default grid: 180 angles `−π/2 + k·π/180`, as
    /// `np.linspace(-π/2, π/2, 180, endpoint=False)` computes them.
    pub fn skimage_default() -> Self {
        let step = std::f64::consts::PI / 180.0;
        let theta: Vec<f64> = (0..180)
            .map(|k| k as f64 * step + -std::f64::consts::FRAC_PI_2)
            .collect();
        Self::new(&theta).expect("finite")
    }

    /// The angles, radians.
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// Number of angles.
    pub fn len(&self) -> usize {
        self.theta.len()
    }

    /// Whether there is no angle.
    pub fn is_empty(&self) -> bool {
        self.theta.is_empty()
    }
}

/// `D = ⌈√(rows² + cols²)⌉`: distances run over `−D..=D`.
pub fn hough_size(rows: usize, cols: usize) -> usize {
    let (h, w) = (rows as f64, cols as f64);
    (h * h + w * w).sqrt().ceil() as usize
}

/// Oriented voting: the edge normal of every pixel and the tolerance.
#[derive(Clone, Copy, Debug)]
pub struct HoughVoting<'a> {
    /// One direction per edge point (radians, any value; taken modulo π).
    pub orientation: &'a [f32],
    /// Largest angular distance, modulo π, between a vote's angle and the
    /// point's direction (radians, `≥ 0`).
    pub tolerance: f64,
}

/// Hough transform of the edge points `(rows[i], cols[i])` of a
/// `shape = (rows, cols)` image.
///
/// # Arguments
/// * `rows`, `cols` — point coordinates, same length, inside the image.
/// * `shape` — the image size, which sets `D`.
/// * `angles` — the `θ` grid.
/// * `oriented` — optional oriented voting, one direction per point.
///
/// Returns the `(2D + 1, n_θ)` accumulator (row `i` is distance `i − D`).
///
/// # Errors
/// [`Error::Parameter`] for mismatched lengths, a point outside the image,
/// or a negative / non-finite tolerance; [`Error::Empty`] for an empty
/// shape.
///
/// # Example
/// ```
/// use chromaseg::edge::{hough_line_points, hough_size, HoughAngles};
/// // Three pixels of the horizontal line row = 2 in a 5 × 5 image.
/// let acc = hough_line_points(&[2, 2, 2], &[0, 1, 4], (5, 5), &HoughAngles::skimage_default(), None).unwrap();
/// let d = hough_size(5, 5) as i64; // 8
/// // θ = −π/2 (column 0): ρ = −y = −2.
/// assert_eq!(acc[[(d - 2) as usize, 0]], 3);
/// ```
pub fn hough_line_points(
    rows: &[usize],
    cols: &[usize],
    shape: (usize, usize),
    angles: &HoughAngles,
    oriented: Option<HoughVoting<'_>>,
) -> Result<Array2<u64>> {
    let (h, w) = shape;
    if h == 0 || w == 0 {
        return Err(Error::Empty {
            what: "image",
            shape: format!("({h}, {w})"),
        });
    }
    if rows.len() != cols.len() {
        return Err(Error::param(
            "rows",
            format!(
                "rows and cols must have the same length, got {} and {}",
                rows.len(),
                cols.len()
            ),
        ));
    }
    if let Some(i) = rows.iter().zip(cols).position(|(&r, &c)| r >= h || c >= w) {
        return Err(Error::param(
            "rows",
            format!(
                "point {i} = ({}, {}) is outside the {h} × {w} image",
                rows[i], cols[i]
            ),
        ));
    }
    if let Some(o) = &oriented {
        if o.orientation.len() != rows.len() {
            return Err(Error::param(
                "orientation",
                format!(
                    "expected one direction per point ({}), got {}",
                    rows.len(),
                    o.orientation.len()
                ),
            ));
        }
        if !(o.tolerance.is_finite() && o.tolerance >= 0.0) {
            return Err(Error::param(
                "angle_tolerance",
                format!("must be finite and >= 0, got {}", o.tolerance),
            ));
        }
        if let Some(v) = o.orientation.iter().find(|v| !v.is_finite()) {
            return Err(Error::param("orientation", format!("must be finite, got {v}")));
        }
    }
    if h.saturating_add(w) >= 1 << 30 {
        return Err(Error::param(
            "shape",
            format!("image too large for the Hough transform: {h} × {w}"),
        ));
    }
    let xs: Vec<f64> = cols.iter().map(|&c| c as f64).collect();
    let ys: Vec<f64> = rows.iter().map(|&r| r as f64).collect();
    Ok(vote(&xs, &ys, oriented, angles, hough_size(h, w)))
}

/// Hough transform of the `true` pixels of an edge map (in raster order).
///
/// `orientation`, if given, is an `(rows, cols)` direction map (e.g. the
/// Di Zenzo direction) read at the edge pixels, with `tolerance`.
///
/// # Errors
/// As [`hough_line_points`], and [`Error::Shape`] for an orientation map
/// of another shape.
///
/// # Example
/// ```
/// use ndarray::Array2;
/// use chromaseg::edge::{hough_line, hough_size, HoughAngles};
/// let mut e = Array2::from_elem((4, 6), false);
/// for r in 0..4 { e[[r, 3]] = true; } // the vertical line x = 3
/// let acc = hough_line(e.view(), &HoughAngles::skimage_default(), None).unwrap();
/// let d = hough_size(4, 6); // 8
/// assert_eq!(acc[[d + 3, 90]], 4); // θ = 0, ρ = 3
/// ```
pub fn hough_line(
    edges: ArrayView2<'_, bool>,
    angles: &HoughAngles,
    orientation: Option<(ArrayView2<'_, f32>, f64)>,
) -> Result<Array2<u64>> {
    let (h, w) = edges.dim();
    if let Some((o, _)) = &orientation {
        if o.dim() != (h, w) {
            return Err(Error::Shape {
                what: "orientation",
                expected: format!("({h}, {w}) to match the image"),
                got: crate::error::fmt_shape(o.shape()),
            });
        }
    }
    let (mut rows, mut cols) = (Vec::new(), Vec::new());
    let std_edges = edges.as_standard_layout();
    let flat = std_edges.as_slice().expect("standard layout");
    let mut runs = Vec::new();
    for r in 0..h {
        super::dizenzo::mask_runs(&flat[r * w..(r + 1) * w], &mut runs);
        for &(x0, x1) in &runs {
            rows.extend(std::iter::repeat_n(r, x1 - x0));
            cols.extend(x0..x1);
        }
    }
    let dirs: Option<(Vec<f32>, f64)> =
        orientation.map(|(o, tol)| (rows.iter().zip(&cols).map(|(&r, &c)| o[[r, c]]).collect(), tol));
    let voting = dirs.as_ref().map(|(d, tol)| HoughVoting {
        orientation: d,
        tolerance: *tol,
    });
    hough_line_points(&rows, &cols, (h, w), angles, voting)
}

/// The voting proper, parallel over angle blocks.
fn vote(
    xs: &[f64],
    ys: &[f64],
    oriented: Option<HoughVoting<'_>>,
    angles: &HoughAngles,
    d: usize,
) -> Array2<u64> {
    let nt = angles.len();
    let nr = 2 * d + 1;
    let n = xs.len();
    let nblocks = nt.div_ceil(ANGLES_PER_TASK);
    let dirs: Option<Vec<f64>> =
        oriented.map(|o| o.orientation.iter().map(|&v| reduce_angle(v as f64)).collect());
    let tol = oriented.map_or(0.0, |o| o.tolerance);
    let mut out: Vec<u64> = Vec::with_capacity(nr * nt);
    let dst = OutPtr(out.as_mut_ptr());
    crate::parallel::for_each_index(nblocks, |b| {
        let j0 = b * ANGLES_PER_TASK;
        let j1 = (j0 + ANGLES_PER_TASK).min(nt);
        let bw = j1 - j0;
        let mut local = vec![0u32; bw * nr];
        let mut idx = vec![0i32; n];
        let mut half = vec![0u32; 2 * nr];
        let off = d as i32;
        for j in j0..j1 {
            let (c, s) = (angles.cos[j], angles.sin[j]);
            dispatch!(bins_body, bins_avx2(c, s, off, xs, ys, &mut idx));
            let acc = &mut local[(j - j0) * nr..(j - j0 + 1) * nr];
            match &dirs {
                None => {
                    // Alternate points between two histograms, so that runs
                    // of points voting in one bin (neighbours along an edge)
                    // do not chain each increment on the previous store.
                    let (h0, h1) = half.split_at_mut(nr);
                    h0.fill(0);
                    h1.fill(0);
                    let mut pairs = idx.chunks_exact(2);
                    for p in &mut pairs {
                        h0[p[0] as usize] += 1;
                        h1[p[1] as usize] += 1;
                    }
                    for &k in pairs.remainder() {
                        h0[k as usize] += 1;
                    }
                    for ((a, &u), &v) in acc.iter_mut().zip(h0.iter()).zip(h1.iter()) {
                        *a = u + v;
                    }
                }
                Some(phi) => {
                    let t = reduce_angle(angles.theta[j]);
                    let pi = std::f64::consts::PI;
                    for (&k, &p) in idx.iter().zip(phi) {
                        // Both in [−π/2, π/2): the difference modulo π is
                        // min(|t − p|, π − |t − p|).
                        let a = (t - p).abs();
                        // Branch-free: a point's vote is as unpredictable as
                        // its direction.
                        acc[k as usize] += u32::from(a.min(pi - a) <= tol);
                    }
                }
            }
        }
        // Write this block's columns j0..j1 of every distance row.
        let base = dst.get();
        for rho in 0..nr {
            for jj in 0..bw {
                // SAFETY: `out` has capacity nr·nt; blocks partition the
                // columns, so this (rho, j0 + jj) element is written by this
                // task only, exactly once; nothing reads `out` before
                // `set_len` below, after every task has finished.
                unsafe { base.add(rho * nt + j0 + jj).write(local[jj * nr + rho] as u64) };
            }
        }
    });
    // SAFETY: every one of the nr·nt elements was written above (the blocks
    // cover all columns and each writes all rows); `for_each_index` returns
    // only after every index ran (a panic propagates before this point).
    unsafe { out.set_len(nr * nt) };
    Array2::from_shape_vec((nr, nt), out).expect("nr × nt")
}

/// `idx[i] = round(c·x[i] + s·y[i]) + off`, half away from zero.
#[inline(always)]
fn bins_body(c: f64, s: f64, off: i32, xs: &[f64], ys: &[f64], idx: &mut [i32]) {
    for ((k, &x), &y) in idx.iter_mut().zip(xs).zip(ys) {
        let r = c * x + s * y;
        // SAFETY: x, y are pixel coordinates and c, s finite table values
        // with |c|, |s| ≤ 1 (validated), so r is finite and |r| + 0.5 is
        // below rows + cols + 1 ≤ 2³⁰ (checked by the caller): the truncation is in range. (The
        // checked `as` conversion would not vectorise.)
        *k = unsafe { (r + 0.5f64.copysign(r)).to_int_unchecked::<i32>() } + off;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn bins_avx2(c: f64, s: f64, off: i32, xs: &[f64], ys: &[f64], idx: &mut [i32]) {
    bins_body(c, s, off, xs, ys, idx)
}

/// The accumulator's base pointer, shared by the angle-block tasks (each
/// writes only its own columns).
struct OutPtr(*mut u64);
// SAFETY: the tasks write disjoint elements through it (see `vote`).
unsafe impl Sync for OutPtr {}
impl OutPtr {
    fn get(&self) -> *mut u64 {
        self.0
    }
}

/// An angle reduced modulo π to `[−π/2, π/2)`.
#[inline]
fn reduce_angle(a: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    let r = (a + FRAC_PI_2).rem_euclid(PI) - FRAC_PI_2;
    if r >= FRAC_PI_2 {
        r - PI
    } else {
        r
    }
}

/// Peaks of a Hough accumulator, as indices into it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HoughPeaks {
    /// Accumulator value of each peak (after the suppression of stronger
    /// peaks' neighbourhoods, as scikit-image reads it).
    pub values: Vec<u64>,
    /// Row (distance) index of each peak.
    pub dist_idx: Vec<usize>,
    /// Column (angle) index of each peak.
    pub angle_idx: Vec<usize>,
}

/// scikit-image 0.26's `hough_line_peaks` (its `_prominent_peaks`), quirks
/// included.
///
/// 1. `min_angle` is clipped to the number of angles; the threshold
///    defaults to `0.5 · max`.
/// 2. `img_max` = maximum filter of size `2·min_distance + 1` along the
///    distances, then `2·min_angle + 1` along the angles (zero padding).
/// 3. Candidates: pixels equal to `img_max` and `> threshold`, grouped in
///    8-connected components, labelled in raster order of their first
///    pixel; each is represented by its centroid rounded half to even.
/// 4. Components are visited by decreasing maximum of `img_max`; equal
///    maxima: the later label first (a stable ascending sort reversed).
/// 5. A visit reads `img_max` at the rounded centroid (as modified by the
///    earlier visits); if it is `> threshold` it is a peak, and the
///    `(2·min_distance + 1) × (2·min_angle + 1)` window around it is zeroed
///    in `img_max`, keeping only distance rows `> 0` (row 0 is never
///    suppressed) and `< rows`, with angle columns wrapped around: a column
///    past either end moves to the other end and its row `i` to
///    `rows − i`.
/// 6. With more than `num_peaks` peaks, the `num_peaks` largest are kept,
///    equal values ordered as a stable ascending sort reversed (numpy's
///    quicksort agrees with this for at most 16 peaks; beyond, its order of
///    equal values is unspecified).
///
/// # Errors
/// [`Error::Parameter`] for a non-finite threshold.
///
/// # Example
/// ```
/// use ndarray::Array2;
/// use chromaseg::edge::hough_line_peaks;
/// let mut acc = Array2::<u64>::zeros((21, 30));
/// acc[[5, 3]] = 9;
/// acc[[15, 20]] = 7;
/// acc[[6, 4]] = 8; // within the window of the first peak: suppressed
/// let p = hough_line_peaks(acc.view(), 9, 10, None, None).unwrap();
/// assert_eq!(p.values, vec![9, 7]);
/// assert_eq!((p.dist_idx[1], p.angle_idx[1]), (15, 20));
/// ```
pub fn hough_line_peaks(
    hspace: ArrayView2<'_, u64>,
    min_distance: usize,
    min_angle: usize,
    threshold: Option<f64>,
    num_peaks: Option<usize>,
) -> Result<HoughPeaks> {
    let (rows, cols) = hspace.dim();
    if rows == 0 || cols == 0 {
        return Ok(HoughPeaks::default());
    }
    let min_angle = min_angle.min(cols);
    let img = hspace.as_standard_layout();
    let img = img.as_slice().expect("standard layout");
    let max = img.iter().copied().max().unwrap_or(0);
    let threshold = threshold.unwrap_or(0.5 * max as f64);
    if threshold.is_nan() {
        return Err(Error::param("threshold", "must not be NaN"));
    }
    // Separable maximum filter, zero padding (= truncation for counts).
    let mut tmp = vec![0u64; rows * cols];
    let mut line = Vec::new();
    let mut filt = Vec::new();
    for c in 0..cols {
        line.clear();
        line.extend((0..rows).map(|r| img[r * cols + c]));
        max_filter_1d(&line, min_distance, &mut filt);
        for r in 0..rows {
            tmp[r * cols + c] = filt[r];
        }
    }
    let mut img_max = vec![0u64; rows * cols];
    for r in 0..rows {
        max_filter_1d(&tmp[r * cols..(r + 1) * cols], min_angle, &mut filt);
        img_max[r * cols..(r + 1) * cols].copy_from_slice(&filt);
    }
    // Candidates and their 8-connected components in raster order.
    let cand: Vec<bool> = img
        .iter()
        .zip(&img_max)
        .map(|(&v, &m)| v == m && (v as f64) > threshold)
        .collect();
    let mut label = vec![0u32; rows * cols];
    // (intensity max, label, rounded centroid row, col)
    let mut comps: Vec<(u64, usize, usize, usize)> = Vec::new();
    let mut stack = Vec::new();
    for start in 0..rows * cols {
        if !cand[start] || label[start] != 0 {
            continue;
        }
        let id = comps.len() + 1;
        label[start] = id as u32;
        stack.push(start);
        let (mut sr, mut sc, mut n, mut imax) = (0u64, 0u64, 0u64, 0u64);
        while let Some(p) = stack.pop() {
            let (r, c) = (p / cols, p % cols);
            sr += r as u64;
            sc += c as u64;
            n += 1;
            imax = imax.max(img_max[p]);
            for rr in r.saturating_sub(1)..(r + 2).min(rows) {
                for cc in c.saturating_sub(1)..(c + 2).min(cols) {
                    let q = rr * cols + cc;
                    if cand[q] && label[q] == 0 {
                        label[q] = id as u32;
                        stack.push(q);
                    }
                }
            }
        }
        let cr = (sr as f64 / n as f64).round_ties_even() as usize;
        let cc = (sc as f64 / n as f64).round_ties_even() as usize;
        comps.push((imax, id, cr, cc));
    }
    comps.sort_by(|a, b| b.0.cmp(&a.0).then(b.1.cmp(&a.1)));
    let mut peaks = HoughPeaks::default();
    let (md, ma) = (min_distance as isize, min_angle as isize);
    let (ri, ci) = (rows as isize, cols as isize);
    for &(_, _, y, x) in &comps {
        let accum = img_max[y * cols + x];
        if (accum as f64) <= threshold {
            continue;
        }
        for dy in -md..=md {
            let yy = y as isize + dy;
            if yy <= 0 || yy >= ri {
                continue;
            }
            for dx in -ma..=ma {
                let (mut yn, mut xn) = (yy, x as isize + dx);
                if xn < 0 {
                    yn = ri - yn;
                    xn += ci;
                } else if xn >= ci {
                    yn = ri - yn;
                    xn -= ci;
                }
                img_max[yn as usize * cols + xn as usize] = 0;
            }
        }
        peaks.values.push(accum);
        peaks.dist_idx.push(y);
        peaks.angle_idx.push(x);
    }
    if let Some(k) = num_peaks {
        if k < peaks.values.len() {
            let mut order: Vec<usize> = (0..peaks.values.len()).collect();
            order.sort_by(|&a, &b| peaks.values[a].cmp(&peaks.values[b]).then(a.cmp(&b)));
            order.reverse();
            order.truncate(k);
            peaks = HoughPeaks {
                values: order.iter().map(|&i| peaks.values[i]).collect(),
                dist_idx: order.iter().map(|&i| peaks.dist_idx[i]).collect(),
                angle_idx: order.iter().map(|&i| peaks.angle_idx[i]).collect(),
            };
        }
    }
    Ok(peaks)
}

/// Sliding maximum over `[i − r, i + r]` (truncated at the ends), van Herk
/// / Gil–Werman: O(1) per sample whatever `r`.
fn max_filter_1d(a: &[u64], r: usize, out: &mut Vec<u64>) {
    let n = a.len();
    out.clear();
    out.resize(n, 0);
    if r == 0 || n == 0 {
        out.copy_from_slice(a);
        return;
    }
    let k = 2 * r + 1;
    // Padded with r zeros on both sides: p[j] = a[j − r].
    let len = n + 2 * r;
    let p = |j: usize| if j >= r && j - r < n { a[j - r] } else { 0 };
    let mut g = vec![0u64; len];
    let mut hh = vec![0u64; len];
    // Blocks of k samples start at multiples of k (tracked with a counter,
    // not a division per sample).
    let mut phase = 0;
    for j in 0..len {
        g[j] = if phase == 0 { p(j) } else { g[j - 1].max(p(j)) };
        phase += 1;
        if phase == k {
            phase = 0;
        }
    }
    let mut phase = (len - 1) % k;
    for j in (0..len).rev() {
        let block_end = phase == k - 1 || j == len - 1;
        hh[j] = if block_end { p(j) } else { hh[j + 1].max(p(j)) };
        phase = if phase == 0 { k - 1 } else { phase - 1 };
    }
    // The window of output i is p[i .. i + k].
    for (i, o) in out.iter_mut().enumerate() {
        *o = hh[i].max(g[i + k - 1]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn max_filter_matches_brute_force() {
        let a: Vec<u64> = (0..37u64).map(|i| (i * 7919) % 23).collect();
        let mut out = Vec::new();
        for r in 0..45 {
            max_filter_1d(&a, r, &mut out);
            for i in 0..a.len() {
                let want = a[i.saturating_sub(r)..(i + r + 1).min(a.len())]
                    .iter()
                    .max()
                    .copied()
                    .unwrap();
                assert_eq!(out[i], want, "r={r} i={i}");
            }
        }
    }

    #[test]
    fn votes_are_independent_of_pool_size() {
        let rows: Vec<usize> = (0..500).map(|i| (i * 37) % 60).collect();
        let cols: Vec<usize> = (0..500).map(|i| (i * 91) % 80).collect();
        let ang = HoughAngles::skimage_default();
        let run = |t: usize| {
            let pool = std::sync::Arc::new(rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap());
            crate::parallel::with_pool(pool, || {
                hough_line_points(&rows, &cols, (60, 80), &ang, None).unwrap()
            })
        };
        let one = run(1);
        assert_eq!(one.sum(), 500 * 180);
        assert_eq!(one, run(3));
    }
}
