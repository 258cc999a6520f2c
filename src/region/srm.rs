//! Statistical Region Merging (Nock & Nielsen, IEEE TPAMI 26(11), 2004).
//!
//! The algorithm (sheet A.2): every 4-connected pair of pixels is keyed by
//! the largest channel difference, the pairs are sorted by a stable counting
//! sort with `g` buckets (O(n + g)), and scanned in that order with a
//! union–find; two regions merge when, for every channel, the squared
//! difference of their means is within `b²(R) + b²(R')`, where
//!
//! ```text
//! b²(R) = factor · g² / (2 Q |R|) · [ min(|R|, g) · ln(|R| + 1) + ln(1/δ) ].
//! ```
//!
//! The sort and the per-pair keys run in parallel; the merge scan is
//! sequential by nature (each decision depends on every earlier merge).

use super::{check_labels_fit, SyncPtr};
use crate::error::{fmt_shape, Error, Result};
use crate::parallel::{for_each_index, map_indices, rows_per_task};
use crate::sample::Sample;
use ndarray::{Array2, ArrayView3};

/// The `ln(1/δ)` term of the merge bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LogDelta {
    /// The paper's `δ = 1/(6 n²)`: `ln(1/δ) = ln 6 + 2 ln n`.
    #[default]
    Paper,
    /// The reference codes' `2 ln(6 n)` (Nielsen's `srg.cpp`, Fiji, dpm-srm):
    /// a δ six times smaller than the paper's.
    Reference,
}

/// The order of equal-key pairs in the stable sort, which changes the
/// partition (sheet A.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TieOrder {
    /// Fiji / dpm-srm: pixels in raster order, each pixel's right pair
    /// before its down pair.
    #[default]
    Fiji,
    /// Nielsen's `srg.cpp`: the interior pixels (not on the last row or
    /// column) in raster order, right then down; then the down pairs of the
    /// last column; then the right pairs of the last row.
    Nielsen,
}

/// How regions smaller than [`SrmParams::min_size`] are merged after the
/// main scan (no predicate is tested).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SmallRegions {
    /// Nielsen's post-pass: visit each row left to right and merge a pixel
    /// with its left neighbour when their regions differ and either has
    /// fewer than `min_size` pixels.
    #[default]
    Nielsen,
    /// Walk the sorted pairs once more and merge the two regions of a pair
    /// when either has fewer than `min_size` pixels: a small region joins
    /// the neighbour it is most similar to along their common boundary,
    /// which keeps boundaries where the image has edges.
    Sorted,
}

/// Parameters of [`srm`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SrmParams {
    /// Coarseness `Q > 0`: small `Q` gives few large regions (default 32,
    /// Nielsen's value).
    pub q: f64,
    /// Number of levels `g` per channel (default 256); every sample must be
    /// below it.
    pub levels: u32,
    /// The `ln(1/δ)` term (default the paper's).
    pub log_delta: LogDelta,
    /// Factor on the right side of the predicate (default 1; Fiji and
    /// dpm-srm use 0.1, the same as ten times `Q`).
    pub factor: f64,
    /// Strict comparison `<` as in the reference codes (default `false`: the
    /// paper's `≤`).
    pub strict: bool,
    /// Order of equal keys in the sort (default [`TieOrder::Fiji`]).
    pub tie_order: TieOrder,
    /// Regions smaller than this many pixels are merged after the scan
    /// (default 0: off; Nielsen uses `⌊0.001 n⌋`).
    pub min_size: usize,
    /// How small regions are merged.
    pub small_regions: SmallRegions,
}

impl Default for SrmParams {
    fn default() -> Self {
        SrmParams {
            q: 32.0,
            levels: 256,
            log_delta: LogDelta::Paper,
            factor: 1.0,
            strict: false,
            tie_order: TieOrder::Fiji,
            min_size: 0,
            small_regions: SmallRegions::Nielsen,
        }
    }
}

/// The result of [`srm`].
#[derive(Clone, Debug, PartialEq)]
pub struct Segmentation {
    /// `(rows, cols)` labels `0..n_regions`, numbered in raster order of each
    /// region's first pixel.
    pub labels: Array2<u32>,
    /// `(n_regions, channels)` mean of each channel over each region.
    pub means: Array2<f64>,
}

impl Segmentation {
    /// Number of regions.
    pub fn n_regions(&self) -> usize {
        self.means.nrows()
    }
}

/// Segment an image with Statistical Region Merging.
///
/// # Arguments
/// * `image` — `(rows, cols, channels)` integer samples (`u8` or `u16`),
///   any number of channels; each sample must be below `params.levels`.
///   Quantise float images first (see [`quantize`](super::quantize)).
/// * `params` — see [`SrmParams`].
///
/// # Errors
/// [`Error::Empty`] for an image without pixels, [`Error::Parameter`] for
/// `q ≤ 0`, a non-finite or non-positive `factor`, `levels` outside
/// `2..=65536` or a sample `≥ levels`, [`Error::Unsupported`] for float
/// samples or more than 16 channels, [`Error::LabelOverflow`] above 2³² − 1
/// pixels.
///
/// # Example
/// ```
/// use ndarray::Array3;
/// use chromaseg::region::{srm, SrmParams};
/// let mut img = Array3::<u8>::zeros((4, 6, 3));
/// img.slice_mut(ndarray::s![.., 3.., ..]).fill(250);
/// let seg = srm(img.view(), &SrmParams::default()).unwrap();
/// assert_eq!(seg.n_regions(), 2);
/// assert_eq!(seg.labels[[0, 0]], 0);
/// assert_eq!(seg.labels[[3, 5]], 1);
/// assert_eq!(seg.means[[1, 0]], 250.0);
/// ```
pub fn srm<T: Sample>(image: ArrayView3<'_, T>, params: &SrmParams) -> Result<Segmentation> {
    let (h, w, c) = image.dim();
    if h == 0 || w == 0 {
        return Err(Error::Empty {
            what: "image",
            shape: fmt_shape(image.shape()),
        });
    }
    if !T::INTEGER {
        return Err(Error::Unsupported(
            "srm needs integer levels (uint8 or uint16); quantise float images to g levels first".into(),
        ));
    }
    check_params(params)?;
    check_labels_fit(h * w)?;
    let img = image.as_standard_layout();
    let data = img.as_slice().expect("standard layout");
    if let Some(index) = crate::parallel::position_first(data, |v| v.index() >= params.levels as usize) {
        return Err(Error::param(
            "levels",
            format!(
                "every sample must be below levels = {}; found {} at flat index {index}",
                params.levels,
                data[index].index()
            ),
        ));
    }
    match c {
        0 => Err(Error::Channels {
            what: "image",
            expected: "at least 1".into(),
            got: 0,
        }),
        1 => Ok(run::<T, 1>(data, h, w, c, params)),
        2 => Ok(run::<T, 2>(data, h, w, c, params)),
        3 => Ok(run::<T, 3>(data, h, w, c, params)),
        4 => Ok(run::<T, 4>(data, h, w, c, params)),
        5..=8 => Ok(run::<T, 8>(data, h, w, c, params)),
        9..=16 => Ok(run::<T, 16>(data, h, w, c, params)),
        _ => Err(Error::Channels {
            what: "image",
            expected: "1 to 16".into(),
            got: c,
        }),
    }
}

fn check_params(p: &SrmParams) -> Result<()> {
    if !(p.q.is_finite() && p.q > 0.0) {
        return Err(Error::param(
            "q",
            format!("must be a finite number > 0, got {}", p.q),
        ));
    }
    if !(p.factor.is_finite() && p.factor > 0.0) {
        return Err(Error::param(
            "factor",
            format!("must be a finite number > 0, got {}", p.factor),
        ));
    }
    if !(2..=65536).contains(&p.levels) {
        return Err(Error::param(
            "levels",
            format!("must lie in 2..=65536, got {}", p.levels),
        ));
    }
    Ok(())
}

/// The merge bound `b²(R)` as a function of the region size.
struct Bound {
    /// `factor · g² / (2Q)`.
    scale: f64,
    g: f64,
    log_delta: f64,
}

impl Bound {
    fn new(p: &SrmParams, n: usize) -> Self {
        let g = p.levels as f64;
        let n = n as f64;
        let log_delta = match p.log_delta {
            LogDelta::Paper => (6.0 * n * n).ln(),
            LogDelta::Reference => 2.0 * (6.0 * n).ln(),
        };
        Bound {
            scale: p.factor * g * g / (2.0 * p.q),
            g,
            log_delta,
        }
    }

    #[inline]
    fn b2(&self, size: u32) -> f64 {
        let s = size as f64;
        self.scale / s * (s.min(self.g) * (s + 1.0).ln() + self.log_delta)
    }
}

/// Union–find over pixels with per-root statistics. The root of a set is
/// always its smallest pixel index (as in Fiji), so `parent[p] ≤ p`.
struct Regions<const N: usize> {
    parent: Vec<u32>,
    size: Vec<u32>,
    /// Per root: channel sums (exact: integer samples, fewer than 2⁵³).
    sums: Vec<[f64; N]>,
    /// Per root: `b²` for its current size.
    b2: Vec<f64>,
    bound: Bound,
    strict: bool,
}

impl<const N: usize> Regions<N> {
    fn new<T: Sample>(data: &[T], n: usize, c: usize, bound: Bound, strict: bool) -> Self {
        let mut parent: Vec<u32> = Vec::with_capacity(n);
        let mut sums: Vec<[f64; N]> = vec![[0.0; N]; n];
        let chunk = crate::parallel::PIXELS_PER_TASK;
        // SAFETY of the writes below: each task writes only its own range.
        let sp = SyncPtr(sums.as_mut_ptr());
        // The sequential fill of `parent` is cheaper than a parallel one.
        parent.extend(0..n as u32);
        for_each_index(n.div_ceil(chunk), |t| {
            let lo = t * chunk;
            let hi = (lo + chunk).min(n);
            for p in lo..hi {
                let mut s = [0.0; N];
                for k in 0..c {
                    s[k] = data[p * c + k].to_f64();
                }
                // SAFETY: p < n and ranges of different tasks are disjoint.
                unsafe { sp.get().add(p).write(s) };
            }
        });
        let b1 = bound.b2(1);
        Regions {
            parent,
            size: vec![1; n],
            sums,
            b2: vec![b1; n],
            bound,
            strict,
        }
    }

    #[inline]
    fn find(&mut self, mut x: u32) -> u32 {
        // Path halving.
        loop {
            let p = self.parent[x as usize];
            if p == x {
                return x;
            }
            let gp = self.parent[p as usize];
            self.parent[x as usize] = gp;
            x = gp;
        }
    }

    #[inline]
    fn predicate(&self, a: u32, b: u32) -> bool {
        let (a, b) = (a as usize, b as usize);
        let bound = self.b2[a] + self.b2[b];
        let (na, nb) = (self.size[a] as f64, self.size[b] as f64);
        let (sa, sb) = (&self.sums[a], &self.sums[b]);
        let mut ok = true;
        for k in 0..N {
            let d = sa[k] / na - sb[k] / nb;
            let d2 = d * d;
            ok &= if self.strict { d2 < bound } else { d2 <= bound };
        }
        ok
    }

    /// Merge two distinct roots; the smaller index stays the root.
    #[inline]
    fn unite(&mut self, a: u32, b: u32) {
        let (r, o) = if a < b { (a, b) } else { (b, a) };
        let (r, o) = (r as usize, o as usize);
        self.parent[o] = r as u32;
        let size = self.size[r] + self.size[o];
        self.size[r] = size;
        let so = self.sums[o];
        let sr = &mut self.sums[r];
        for k in 0..N {
            sr[k] += so[k];
        }
        self.b2[r] = self.bound.b2(size);
    }
}

/// Sorted pair ids `2·p + dir` (`dir` 0 = right, 1 = down).
///
/// A stable counting sort in parallel: the pairs are generated in tie order
/// by consecutive segments; each segment counts its keys, the global offsets
/// are prefix sums in (key, segment) order, and each segment scatters into its
/// own reserved slots, so the result equals a sequential stable sort.
fn sorted_pairs<T: Sample>(data: &[T], h: usize, w: usize, c: usize, p: &SrmParams) -> Vec<u32> {
    let g = p.levels as usize;
    let key = |a: usize, b: usize| -> usize {
        let (pa, pb) = (&data[a * c..a * c + c], &data[b * c..b * c + c]);
        let mut m = 0usize;
        for k in 0..c {
            m = m.max(pa[k].index().abs_diff(pb[k].index()));
        }
        m
    };
    // A segment enumerates pairs in tie order: `(row range, column range,
    // right?, down?)` visited row by row, each pixel's right pair first.
    #[derive(Clone, Copy)]
    struct Seg {
        rows: (usize, usize),
        cols: (usize, usize),
        right: bool,
        down: bool,
    }
    let rpt = rows_per_task(w);
    let mut segs: Vec<Seg> = Vec::new();
    let push_rows =
        |r0: usize, r1: usize, cols: (usize, usize), right: bool, down: bool, v: &mut Vec<Seg>| {
            let mut r = r0;
            while r < r1 {
                let e = (r + rpt).min(r1);
                v.push(Seg {
                    rows: (r, e),
                    cols,
                    right,
                    down,
                });
                r = e;
            }
        };
    match p.tie_order {
        TieOrder::Fiji => push_rows(0, h, (0, w), true, true, &mut segs),
        TieOrder::Nielsen => {
            push_rows(0, h - 1, (0, w - 1), true, true, &mut segs);
            // Down pairs of the last column.
            push_rows(0, h - 1, (w - 1, w), false, true, &mut segs);
            // Right pairs of the last row.
            push_rows(h - 1, h, (0, w - 1), true, false, &mut segs);
        }
    }
    let visit = |s: &Seg, f: &mut dyn FnMut(u32, usize)| {
        for r in s.rows.0..s.rows.1 {
            for col in s.cols.0..s.cols.1 {
                let i = r * w + col;
                if s.right && col + 1 < w {
                    f((2 * i) as u32, key(i, i + 1));
                }
                if s.down && r + 1 < h {
                    f((2 * i + 1) as u32, key(i, i + w));
                }
            }
        }
    };
    let counts: Vec<Vec<u32>> = map_indices(segs.len(), |k| {
        let mut cnt = vec![0u32; g];
        visit(&segs[k], &mut |_, key| cnt[key] += 1);
        cnt
    });
    let n_pairs = 2 * w * h - w - h;
    // offsets[k][key] = first slot of segment k's pairs with this key.
    let mut offsets: Vec<Vec<u32>> = vec![vec![0; g]; segs.len()];
    let mut acc = 0u32;
    for key in 0..g {
        for k in 0..segs.len() {
            offsets[k][key] = acc;
            acc += counts[k][key];
        }
    }
    debug_assert_eq!(acc as usize, n_pairs);
    let mut out: Vec<u32> = Vec::with_capacity(n_pairs);
    let op = SyncPtr(out.as_mut_ptr());
    for_each_index(segs.len(), |k| {
        let mut off = offsets[k].clone();
        visit(&segs[k], &mut |id, key| {
            // SAFETY: the slots [offsets[k][key], offsets[k][key] + counts[k][key])
            // belong to segment k alone and lie below n_pairs = capacity.
            unsafe { op.get().add(off[key] as usize).write(id) };
            off[key] += 1;
        });
    });
    // SAFETY: every slot below n_pairs was written exactly once above.
    unsafe { out.set_len(n_pairs) };
    out
}

fn run<T: Sample, const N: usize>(data: &[T], h: usize, w: usize, c: usize, p: &SrmParams) -> Segmentation {
    let n = h * w;
    let pairs = sorted_pairs(data, h, w, c, p);
    let mut reg: Regions<N> = Regions::new(data, n, c, Bound::new(p, n), p.strict);
    let other = |id: u32| -> (u32, u32) {
        let i = id >> 1;
        (i, if id & 1 == 0 { i + 1 } else { i + w as u32 })
    };
    for &id in &pairs {
        let (a, b) = other(id);
        let (ra, rb) = (reg.find(a), reg.find(b));
        if ra != rb && reg.predicate(ra, rb) {
            reg.unite(ra, rb);
        }
    }
    if p.min_size > 1 {
        let small = |reg: &Regions<N>, r: u32| (reg.size[r as usize] as usize) < p.min_size;
        match p.small_regions {
            SmallRegions::Nielsen => {
                for r in 0..h {
                    for col in 1..w {
                        let i = (r * w + col) as u32;
                        let (ra, rb) = (reg.find(i), reg.find(i - 1));
                        if ra != rb && (small(&reg, ra) || small(&reg, rb)) {
                            reg.unite(ra, rb);
                        }
                    }
                }
            }
            SmallRegions::Sorted => {
                for &id in &pairs {
                    let (a, b) = other(id);
                    let (ra, rb) = (reg.find(a), reg.find(b));
                    if ra != rb && (small(&reg, ra) || small(&reg, rb)) {
                        reg.unite(ra, rb);
                    }
                }
            }
        }
    }
    drop(pairs);
    // Raster-order labels in one forward pass: parent[p] ≤ p, and a root is
    // the first pixel of its region, so lab[parent[p]] is already final.
    let mut lab: Vec<u32> = reg.parent;
    let mut roots: Vec<u32> = Vec::new();
    for i in 0..n {
        let par = lab[i] as usize;
        if par == i {
            lab[i] = roots.len() as u32;
            roots.push(i as u32);
        } else {
            lab[i] = lab[par];
        }
    }
    let mut means = Array2::<f64>::zeros((roots.len(), c));
    for (k, &r) in roots.iter().enumerate() {
        let s = reg.size[r as usize] as f64;
        for ch in 0..c {
            means[[k, ch]] = reg.sums[r as usize][ch] / s;
        }
    }
    Segmentation {
        labels: Array2::from_shape_vec((h, w), lab).expect("n = h·w labels"),
        means,
    }
}
