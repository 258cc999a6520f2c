//! Similarity search of region histograms against a sparse learning database.
//!
//! Region histograms are square-rooted and normalised, so the Bhattacharyya
//! coefficient of two regions is the dot product of their rows. A region of
//! a frame fills a few dozen of the 4 096 bins of a 16³ RGB histogram, and
//! the regions of one frame share a few hundred bins at most. The database
//! is stored by bin (a CSC matrix: for every bin, the learning regions where
//! it is nonzero and their values); for each frame, the rows of the bins its
//! regions use are expanded into a dense `|U| × N` block, and each query
//! region accumulates, over its own nonzero bins only, `q_b · d_{b,·}` into
//! one f64 similarity per learning region with a vectorised streaming
//! update: `Σ_r nnz(q_r) · N` multiply-adds instead of `R · B · N`, on data
//! that stays in cache, and no BLAS threads.
//!
//! Queries are processed in parallel over fixed chunks of regions; every
//! region's sums are taken in the same order (bins ascending, postings in
//! stored order) whatever the thread count, so results are bit-identical
//! across pools.

use crate::{Error, Result};
use ndarray::ArrayView2;

/// A learning database by histogram bin (compressed sparse columns).
///
/// Bin `b`'s nonzero entries are `rows[indptr[b]..indptr[b + 1]]` (learning
/// region indices) with values `vals[..]` at the same positions. `sky[j]` is
/// learning region `j`'s class.
#[derive(Debug, Clone, Copy)]
pub struct SparseDatabase<'a> {
    indptr: &'a [u64],
    rows: &'a [u32],
    vals: &'a [f32],
    sky: &'a [bool],
    n_sky: usize,
}

impl<'a> SparseDatabase<'a> {
    /// Check and wrap the index of a database of `sky.len()` regions.
    ///
    /// # Errors
    /// [`Error::Parameter`] when `indptr` is empty, does not start at 0, is
    /// not non-decreasing or does not end at `rows.len()`; when `rows` and
    /// `vals` differ in length; when a row index is not below `sky.len()`;
    /// when a value is negative or not finite.
    pub fn new(indptr: &'a [u64], rows: &'a [u32], vals: &'a [f32], sky: &'a [bool]) -> Result<Self> {
        if indptr.is_empty() || indptr[0] != 0 {
            return Err(Error::param(
                "indptr",
                "expected at least one entry, starting at 0",
            ));
        }
        if indptr.windows(2).any(|w| w[1] < w[0]) {
            return Err(Error::param("indptr", "expected non-decreasing offsets"));
        }
        let nnz = *indptr.last().expect("non-empty");
        if rows.len() != vals.len() || nnz != rows.len() as u64 {
            return Err(Error::param(
                "indptr",
                format!(
                    "the last offset ({nnz}), rows ({}) and vals ({}) must agree",
                    rows.len(),
                    vals.len()
                ),
            ));
        }
        let n = sky.len();
        if rows.iter().any(|&r| r as usize >= n) {
            return Err(Error::param(
                "rows",
                format!("learning region indices must be below {n}"),
            ));
        }
        let sorted = indptr.windows(2).all(|w| {
            let list = &rows[w[0] as usize..w[1] as usize];
            list.windows(2).all(|p| p[0] < p[1])
        });
        if !sorted {
            return Err(Error::param(
                "rows",
                "expected strictly increasing indices within each bin",
            ));
        }
        if vals.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(Error::param("vals", "histogram values must be finite and >= 0"));
        }
        let n_sky = sky.iter().filter(|&&s| s).count();
        Ok(SparseDatabase {
            indptr,
            rows,
            vals,
            sky,
            n_sky,
        })
    }

    /// Number of histogram bins.
    pub fn n_bins(&self) -> usize {
        self.indptr.len() - 1
    }

    /// Number of learning regions.
    pub fn len(&self) -> usize {
        self.sky.len()
    }

    /// Whether the database has no learning region.
    pub fn is_empty(&self) -> bool {
        self.sky.is_empty()
    }

    /// Number of sky learning regions.
    pub fn n_sky(&self) -> usize {
        self.n_sky
    }
}

/// The decision rule applied to a region's similarities.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rule {
    /// MSRC (El Merabet et al. 2017, eq. 7): each class scores the mean of
    /// its K largest similarities (all of them when it has fewer); sky when
    /// `score_sky >= score_other`.
    Msrc,
    /// K nearest neighbours pooled over both classes vote; a tied vote goes
    /// to the class with the larger summed similarity among the K, then to
    /// sky. Equal similarities at the K-th place are taken in database
    /// order (the lower index first).
    Knn,
}

/// Per-region decisions of [`classify`].
#[derive(Debug, Clone, PartialEq)]
pub struct Decisions {
    /// Sky (true) or not, per query region.
    pub sky: Vec<bool>,
    /// `(sky, other)` per query region: MSRC's mean similarities, or KNN's
    /// vote fractions.
    pub scores: Vec<[f64; 2]>,
}

/// Query regions per parallel task of the top-K selection.
const QUERIES_PER_TASK: usize = 8;

/// Largest K of the one-pass MSRC selection (larger K: a partial sort).
const SMALL_K: usize = 32;

/// Query regions whose similarities are held at once (memory: `GROUP × N`
/// f64 values).
const GROUP: usize = 512;

/// Learning regions per parallel task of the similarity product.
const COLS: usize = 256;

/// Classify every row of `query` (square-rooted normalised histograms,
/// `(R, B)`) against `db` with `rule` and `k`.
///
/// Similarities are `clip(Σ_b q_b · d_b, 0, 1)` summed in f64 over the
/// query's nonzero bins: the Bhattacharyya coefficient of eq. 6, computed
/// more accurately than a float32 product.
///
/// # Errors
/// [`Error::Shape`] when `query` does not have the database's number of
/// bins; [`Error::Parameter`] when `k` is 0, the database is empty, or MSRC
/// is asked with a class that has no learning region; [`Error::NonFinite`]
/// for a NaN or infinite query value.
///
/// # Examples
/// ```
/// use chromaseg::sky::{classify, Rule, SparseDatabase};
/// use ndarray::array;
/// // Two learning regions over 2 bins: region 0 (sky) is bin 0, region 1 bin 1.
/// let (indptr, rows, vals, sky) = ([0u64, 1, 2], [0u32, 1], [1.0f32, 1.0], [true, false]);
/// let db = SparseDatabase::new(&indptr, &rows, &vals, &sky).unwrap();
/// let q = array![[0.9f32, 0.1], [0.2, 0.8]];
/// let d = classify(q.view(), &db, 1, Rule::Msrc).unwrap();
/// assert_eq!(d.sky, vec![true, false]);
/// assert!((d.scores[0][0] - 0.9f32 as f64).abs() < 1e-12);
/// ```
pub fn classify(
    query: ArrayView2<'_, f32>,
    db: &SparseDatabase<'_>,
    k: usize,
    rule: Rule,
) -> Result<Decisions> {
    let (r, b) = query.dim();
    if b != db.n_bins() {
        return Err(Error::Shape {
            what: "query",
            expected: format!("(R, {})", db.n_bins()),
            got: format!("({r}, {b})"),
        });
    }
    if k == 0 {
        return Err(Error::param("k", "expected k >= 1"));
    }
    if db.is_empty() {
        return Err(Error::param("database", "has no learning region"));
    }
    if rule == Rule::Msrc && (db.n_sky == 0 || db.n_sky == db.len()) {
        return Err(Error::param(
            "database",
            "MSRC needs learning regions of both classes",
        ));
    }
    if let Some((i, v)) = query.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::NonFinite {
            what: "query",
            value: f64::from(*v),
            index: i,
        });
    }
    if r == 0 {
        return Ok(Decisions {
            sky: Vec::new(),
            scores: Vec::new(),
        });
    }
    // The database restricted to the bins that some query uses, dense
    // (`|U| × N`, zero-filled): a frame's regions share few bins, and a
    // dense row per bin turns each (query bin, learning region) product into
    // a vectorised streaming update instead of a scattered one.
    let n = db.len();
    let mut slot = vec![u32::MAX; b];
    let mut used: Vec<usize> = Vec::new();
    let mut wanted = vec![false; b];
    for row in query.rows() {
        for (w, &v) in wanted.iter_mut().zip(row) {
            *w |= v != 0.0;
        }
    }
    for (bin, _) in wanted.iter().enumerate().filter(|(_, &w)| w) {
        slot[bin] = used.len() as u32;
        used.push(bin);
    }
    let mut dense = vec![0f32; used.len() * n];
    for (u, &bin) in used.iter().enumerate() {
        let (s, e) = (db.indptr[bin] as usize, db.indptr[bin + 1] as usize);
        let row = &mut dense[u * n..(u + 1) * n];
        for (&j, &v) in db.rows[s..e].iter().zip(&db.vals[s..e]) {
            row[j as usize] = v;
        }
    }
    let rows_of: Vec<Vec<(u32, f64)>> = (0..r)
        .map(|i| {
            query
                .row(i)
                .iter()
                .enumerate()
                .filter(|(_, &v)| v != 0.0)
                .map(|(bin, &v)| (slot[bin], f64::from(v)))
                .collect()
        })
        .collect();
    let mut sky = Vec::with_capacity(r);
    let mut scores = Vec::with_capacity(r);
    // Groups of queries bound the similarity buffer to `GROUP × N` values.
    let mut sims = vec![0f64; GROUP.min(r) * n];
    for g0 in (0..r).step_by(GROUP) {
        let rows_g = &rows_of[g0..(g0 + GROUP).min(r)];
        let rg = rows_g.len();
        let sims = &mut sims[..rg * n];
        if g0 > 0 {
            sims.fill(0.0);
        }
        // Similarities by blocks of learning regions: a task owns `COLS`
        // columns of every query's row, so that its slice of the dense block
        // (`|U| × COLS` floats) stays in cache while every query streams
        // through it. Stored block-major: `[block][query][column]`.
        crate::parallel::for_each_chunk_mut(sims, rg * COLS, |blk, chunk| {
            let j0 = blk * COLS;
            let width = chunk.len() / rg;
            for (q, acc) in rows_g.iter().zip(chunk.chunks_exact_mut(width)) {
                for &(u, qv) in q {
                    let start = u as usize * n + j0;
                    axpy(qv, &dense[start..start + width], acc);
                }
            }
        });
        let sims: &[f64] = sims;
        let chunks = rg.div_ceil(QUERIES_PER_TASK);
        let parts = crate::parallel::map_indices(chunks, |c| {
            let lo = c * QUERIES_PER_TASK;
            let hi = (lo + QUERIES_PER_TASK).min(rg);
            let mut acc = vec![0f64; n];
            let mut scratch: Vec<(f64, u32)> = Vec::with_capacity(n);
            let mut out = Vec::with_capacity(hi - lo);
            for i in lo..hi {
                for (blk, j0) in (0..n).step_by(COLS).enumerate() {
                    let width = COLS.min(n - j0);
                    let src = &sims[blk * rg * COLS + i * width..][..width];
                    for (a, &v) in acc[j0..j0 + width].iter_mut().zip(src) {
                        *a = v.clamp(0.0, 1.0);
                    }
                }
                out.push(match rule {
                    Rule::Msrc => msrc_one(&acc, db.sky, k, &mut scratch),
                    Rule::Knn => knn_one(&acc, db.sky, k, &mut scratch),
                });
            }
            out
        });
        for (s, sc) in parts.into_iter().flatten() {
            sky.push(s);
            scores.push(sc);
        }
    }
    Ok(Decisions { sky, scores })
}

/// `acc += a · x` (x widened to f64), vectorised with AVX2 when the CPU has
/// it: a separate multiply and add, never a fused one, so that the result is
/// the same on every machine.
fn axpy(a: f64, x: &[f32], acc: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { axpy_avx2(a, x, acc) };
            return;
        }
    }
    axpy_body(a, x, acc);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn axpy_avx2(a: f64, x: &[f32], acc: &mut [f64]) {
    axpy_body(a, x, acc)
}

#[inline(always)]
fn axpy_body(a: f64, x: &[f32], acc: &mut [f64]) {
    for (s, &v) in acc.iter_mut().zip(x) {
        *s += a * f64::from(v);
    }
}

/// Descending similarity, then ascending database index.
fn before(a: &(f64, u32), b: &(f64, u32)) -> std::cmp::Ordering {
    b.0.total_cmp(&a.0).then(a.1.cmp(&b.1))
}

/// The `k` best of `items` (in the order of [`before`]) moved to the front.
fn top(items: &mut [(f64, u32)], k: usize) -> &mut [(f64, u32)] {
    let k = k.min(items.len());
    if k < items.len() {
        items.select_nth_unstable_by(k, before);
    }
    let head = &mut items[..k];
    head.sort_unstable_by(before);
    head
}

fn top_mean(items: &mut [(f64, u32)], k: usize) -> f64 {
    let head = top(items, k);
    if head.is_empty() {
        return 0.0;
    }
    head.iter().map(|x| x.0).sum::<f64>() / head.len() as f64
}

fn msrc_one(acc: &[f64], sky: &[bool], k: usize, scratch: &mut Vec<(f64, u32)>) -> (bool, [f64; 2]) {
    let mut sc = [0.0; 2];
    if k <= SMALL_K {
        // One pass, the K best of each class kept sorted (descending).
        let mut best = [[f64::NEG_INFINITY; SMALL_K]; 2];
        let mut len = [0usize; 2];
        for (&a, &s) in acc.iter().zip(sky) {
            let c = usize::from(!s);
            let (top, l) = (&mut best[c], &mut len[c]);
            if *l < k {
                *l += 1;
            } else if a <= top[k - 1] {
                continue;
            }
            let mut p = *l - 1;
            while p > 0 && top[p - 1] < a {
                top[p] = top[p - 1];
                p -= 1;
            }
            top[p] = a;
        }
        for c in 0..2 {
            if len[c] > 0 {
                sc[c] = best[c][..len[c]].iter().sum::<f64>() / len[c] as f64;
            }
        }
        return (sc[0] >= sc[1], sc);
    }
    for (c, want) in [(0usize, true), (1, false)] {
        scratch.clear();
        scratch.extend(
            acc.iter()
                .zip(sky)
                .enumerate()
                .filter(|(_, (_, &s))| s == want)
                .map(|(j, (&a, _))| (a, j as u32)),
        );
        sc[c] = top_mean(scratch, k);
    }
    (sc[0] >= sc[1], sc)
}

fn knn_one(acc: &[f64], sky: &[bool], k: usize, scratch: &mut Vec<(f64, u32)>) -> (bool, [f64; 2]) {
    scratch.clear();
    scratch.extend(acc.iter().enumerate().map(|(j, &a)| (a, j as u32)));
    let head = top(scratch, k);
    let kk = head.len();
    let (mut n_sky, mut w_sky, mut w_oth) = (0usize, 0.0f64, 0.0f64);
    for &(s, j) in head.iter() {
        if sky[j as usize] {
            n_sky += 1;
            w_sky += s;
        } else {
            w_oth += s;
        }
    }
    let out = 2 * n_sky > kk || (2 * n_sky == kk && w_sky >= w_oth);
    let f = n_sky as f64 / kk as f64;
    (out, [f, 1.0 - f])
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    fn dense_db(h: &Array2<f32>) -> (Vec<u64>, Vec<u32>, Vec<f32>) {
        let (n, b) = h.dim();
        let (mut indptr, mut rows, mut vals) = (vec![0u64], vec![], vec![]);
        for bin in 0..b {
            for j in 0..n {
                if h[[j, bin]] != 0.0 {
                    rows.push(j as u32);
                    vals.push(h[[j, bin]]);
                }
            }
            indptr.push(rows.len() as u64);
        }
        (indptr, rows, vals)
    }

    #[test]
    fn knn_ties_take_the_lower_index_and_msrc_ties_go_to_sky() {
        // Three identical learning regions: sky, other, other; K = 1 picks index 0.
        let h = Array2::from_shape_vec((3, 2), vec![1.0f32, 0.0, 1.0, 0.0, 1.0, 0.0]).unwrap();
        let (p, r, v) = dense_db(&h);
        let sky = [true, false, false];
        let db = SparseDatabase::new(&p, &r, &v, &sky).unwrap();
        let q = Array2::from_shape_vec((1, 2), vec![1.0f32, 0.0]).unwrap();
        assert_eq!(classify(q.view(), &db, 1, Rule::Knn).unwrap().sky, vec![true]);
        assert_eq!(classify(q.view(), &db, 3, Rule::Knn).unwrap().sky, vec![false]);
        let d = classify(q.view(), &db, 1, Rule::Msrc).unwrap();
        assert_eq!((d.sky[0], d.scores[0]), (true, [1.0, 1.0]));
    }

    #[test]
    fn bad_indexes_are_refused() {
        let sky = [true, false];
        assert!(SparseDatabase::new(&[0, 2], &[0, 2], &[0.5, 0.5], &sky).is_err());
        assert!(SparseDatabase::new(&[0, 3], &[0, 1], &[0.5, 0.5], &sky).is_err());
        assert!(SparseDatabase::new(&[1, 2], &[0, 1], &[0.5, 0.5], &sky).is_err());
        assert!(SparseDatabase::new(&[0, 1, 0, 2], &[0, 1], &[0.5, 0.5], &sky).is_err());
        assert!(SparseDatabase::new(&[0, 2], &[0, 1], &[0.5, f32::NAN], &sky).is_err());
        let db = SparseDatabase::new(&[0, 2], &[0, 1], &[0.5, 0.5], &sky).unwrap();
        let q = Array2::<f32>::zeros((1, 3));
        assert!(classify(q.view(), &db, 1, Rule::Msrc).is_err());
        let q = Array2::<f32>::zeros((1, 1));
        assert!(classify(q.view(), &db, 0, Rule::Msrc).is_err());
    }
}
