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
    if h * w >= ROOT as usize {
        return Err(Error::LabelOverflow(format!(
            "srm handles images below 2^31 pixels, got {}",
            h * w
        )));
    }
    let img = image.as_standard_layout();
    let data = img.as_slice().expect("standard layout");
    // Only needed when the type can hold a sample ≥ levels.
    let can_exceed = (params.levels as f64) <= T::FULL;
    let bad = if can_exceed {
        crate::parallel::position_first(data, |v| v.index() >= params.levels as usize)
    } else {
        None
    };
    if let Some(index) = bad {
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

/// A channel-sum accumulator: `u32` when every sum fits (8-bit levels on
/// images below 16.8 Mpixel), else `f64` (exact below 2⁵³).
trait Acc: Copy + Default + Send + Sync + 'static {
    fn from_level(v: usize) -> Self;
    fn add(self, o: Self) -> Self;
    fn get(self) -> f64;
}
impl Acc for u32 {
    #[inline(always)]
    fn from_level(v: usize) -> Self {
        v as u32
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self + o
    }
    #[inline(always)]
    fn get(self) -> f64 {
        self as f64
    }
}
impl Acc for f64 {
    #[inline(always)]
    fn from_level(v: usize) -> Self {
        v as f64
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self + o
    }
    #[inline(always)]
    fn get(self) -> f64 {
        self
    }
}

/// The statistics of a region of two or more pixels.
#[derive(Clone, Copy)]
#[repr(C)]
struct Rec<S, const N: usize> {
    /// `b²` for the current size.
    b2: f64,
    size: u32,
    sums: [S; N],
}

/// Buffers kept by each calling thread between calls (about 24 bytes per
/// pixel of the largest image segmented so far): on the virtual machines
/// measured, first-touch page faults cost ~1.4 µs per 4 KiB page, ~2.5 ms
/// for fresh buffers at 640×480. Reused, they are already mapped.
#[derive(Default)]
struct Workspace {
    pairs: Vec<u32>,
    parent: Vec<u32>,
    /// Records, as 8-byte words (every `Rec` is 8-byte aligned POD).
    recs: Vec<u64>,
}

thread_local! {
    static WORKSPACE: std::cell::RefCell<Workspace> = std::cell::RefCell::new(Workspace::default());
}

/// `b²` of the small sizes, looked up instead of a logarithm per merge.
const B2_TABLE: usize = 4096;

/// Marks a root in `parent`: the low bits hold its record, or [`SINGLE`].
const ROOT: u32 = 1 << 31;
/// The record field of a one-pixel region (its statistics are its pixel).
const SINGLE: u32 = ROOT - 1;

/// Union–find over pixels. `parent[p]` is the parent pixel (always `< p`:
/// the root of a set is its smallest pixel, as in Fiji), or, at a root,
/// [`ROOT`] | the index of the region's record. One-pixel regions have no
/// record: their statistics are read from the image. This layout measured
/// as fast as one record per pixel (the scan is bound by its branches, not
/// by memory) and needs about 12 bytes less per pixel.
struct Regions<'w, 'd, T, S, const N: usize> {
    parent: &'w mut [u32],
    recs: &'w mut [Rec<S, N>],
    n_recs: usize,
    data: &'d [T],
    c: usize,
    b1: f64,
    table: Vec<f64>,
    bound: Bound,
    strict: bool,
}

impl<'w, 'd, T: Sample, S: Acc, const N: usize> Regions<'w, 'd, T, S, N> {
    fn new(data: &'d [T], c: usize, ws: &'w mut Workspace, bound: Bound, strict: bool) -> Self {
        let n = data.len() / c;
        const { assert!(std::mem::align_of::<Rec<u32, 1>>() == 8) };
        // At most n / 2 records are ever created (each joins two one-pixel
        // regions), plus one for n = 1.
        let n_recs = n / 2 + 1;
        let words = n_recs * std::mem::size_of::<Rec<S, N>>() / 8;
        // Grown (zero-filled) only when too small: a reused buffer keeps
        // its old, initialised contents, which are overwritten before use.
        if ws.recs.len() < words {
            ws.recs.resize(words, 0);
        }
        // SAFETY: the buffer holds at least n_recs·size_of::<Rec>()
        // initialised bytes, 8-byte aligned (Rec contains an f64, so its
        // alignment is 8 and its size a multiple of 8), and Rec is plain old
        // data (u32, f64 and u32/f64 sums), so any bit pattern is a value.
        let recs: &mut [Rec<S, N>] =
            unsafe { std::slice::from_raw_parts_mut(ws.recs.as_mut_ptr() as *mut Rec<S, N>, n_recs) };
        ws.parent.clear();
        ws.parent.resize(n, ROOT | SINGLE);
        let table: Vec<f64> = (0..=B2_TABLE.min(n) as u32)
            .map(|s| if s == 0 { 0.0 } else { bound.b2(s) })
            .collect();
        Regions {
            parent: &mut ws.parent,
            recs,
            n_recs: 0,
            data,
            c,
            b1: bound.b2(1),
            table,
            bound,
            strict,
        }
    }

    /// Channel count (a constant for the exact instantiations).
    #[inline(always)]
    fn channels(&self) -> usize {
        if N <= 4 {
            N
        } else {
            self.c
        }
    }

    #[inline(always)]
    fn find(&mut self, mut x: u32) -> u32 {
        // Path halving.
        loop {
            let p = self.parent[x as usize];
            if p & ROOT != 0 {
                return x;
            }
            let gp = self.parent[p as usize];
            if gp & ROOT != 0 {
                return p;
            }
            self.parent[x as usize] = gp;
            x = gp;
        }
    }

    /// Size of the region rooted at `r`.
    #[inline(always)]
    fn size(&self, r: u32) -> usize {
        match self.parent[r as usize] & !ROOT {
            SINGLE => 1,
            i => self.recs[i as usize].size as usize,
        }
    }

    /// `(b², size, sums)` of the region rooted at `r`.
    #[inline(always)]
    fn stats(&self, r: u32) -> (f64, u32, [S; N]) {
        match self.parent[r as usize] & !ROOT {
            SINGLE => {
                let c = self.channels();
                let mut s = [S::default(); N];
                for k in 0..c {
                    s[k] = S::from_level(self.data[r as usize * c + k].index());
                }
                (self.b1, 1, s)
            }
            i => {
                let rec = &self.recs[i as usize];
                (rec.b2, rec.size, rec.sums)
            }
        }
    }

    #[inline(always)]
    fn predicate(&self, a: u32, b: u32) -> bool {
        let (ba, na, sa) = self.stats(a);
        let (bb, nb, sb) = self.stats(b);
        let bound = ba + bb;
        let (ia, ib) = (1.0 / na as f64, 1.0 / nb as f64);
        let mut ok = true;
        for k in 0..N {
            let d = sa[k].get() * ia - sb[k].get() * ib;
            let d2 = d * d;
            ok &= if self.strict { d2 < bound } else { d2 <= bound };
        }
        ok
    }

    /// The record of the region rooted at `r`, created for a one-pixel one.
    #[inline(always)]
    fn record(&mut self, r: u32) -> u32 {
        match self.parent[r as usize] & !ROOT {
            SINGLE => {
                let c = self.channels();
                let mut sums = [S::default(); N];
                for k in 0..c {
                    sums[k] = S::from_level(self.data[r as usize * c + k].index());
                }
                let i = self.n_recs;
                self.recs[i] = Rec {
                    b2: self.b1,
                    size: 1,
                    sums,
                };
                self.n_recs += 1;
                i as u32
            }
            i => i,
        }
    }

    /// Merge two distinct roots; the smaller index stays the root.
    #[inline(always)]
    fn unite(&mut self, a: u32, b: u32) {
        let (r, o) = if a < b { (a, b) } else { (b, a) };
        // The surviving record: the root's if it has one, else the other's
        // (so that merging two single pixels creates one record, not two).
        let (keep, gone) = match (self.parent[r as usize] & !ROOT, self.parent[o as usize] & !ROOT) {
            (SINGLE, SINGLE) => (self.record(r), None),
            (SINGLE, j) => (j, Some(r)),
            (i, _) => (i, Some(o)),
        };
        let (_, size, sums) = self.stats(gone.unwrap_or(o));
        let size = self.recs[keep as usize].size + size;
        let b2 = match self.table.get(size as usize) {
            Some(&v) => v,
            None => self.bound.b2(size),
        };
        let rec = &mut self.recs[keep as usize];
        rec.size = size;
        rec.b2 = b2;
        for k in 0..N {
            rec.sums[k] = rec.sums[k].add(sums[k]);
        }
        self.parent[o as usize] = r;
        self.parent[r as usize] = ROOT | keep;
    }

    /// `(size, sums)` of the region rooted at `r`.
    fn totals(&self, r: u32) -> (f64, [S; N]) {
        let (_, size, s) = self.stats(r);
        (size as f64, s)
    }
}

/// Sorted pair ids `2·p + dir` (`dir` 0 = right, 1 = down).
///
/// A stable counting sort in parallel: the pairs are generated in tie order
/// by consecutive segments; each segment counts its keys, the global offsets
/// are prefix sums in (key, segment) order, and each segment scatters into its
/// own reserved slots, so the result equals a sequential stable sort.
fn sorted_pairs<T: Sample, const N: usize>(
    data: &[T],
    h: usize,
    w: usize,
    c: usize,
    p: &SrmParams,
    out: &mut Vec<u32>,
) {
    if c == N {
        let key = |a: usize, b: usize| -> usize {
            let (pa, pb) = (&data[a * N..a * N + N], &data[b * N..b * N + N]);
            let mut m = 0usize;
            for k in 0..N {
                m = m.max(pa[k].index().abs_diff(pb[k].index()));
            }
            m
        };
        sort_by_key(key, h, w, p, out)
    } else {
        let key = |a: usize, b: usize| -> usize {
            let (pa, pb) = (&data[a * c..a * c + c], &data[b * c..b * c + c]);
            let mut m = 0usize;
            for k in 0..c {
                m = m.max(pa[k].index().abs_diff(pb[k].index()));
            }
            m
        };
        sort_by_key(key, h, w, p, out)
    }
}

fn sort_by_key<K: Fn(usize, usize) -> usize + Sync>(
    key: K,
    h: usize,
    w: usize,
    p: &SrmParams,
    out: &mut Vec<u32>,
) {
    let g = p.levels as usize;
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
    #[inline(always)]
    fn visit<K: Fn(usize, usize) -> usize>(
        s: &Seg,
        w: usize,
        h: usize,
        key: &K,
        mut f: impl FnMut(u32, usize),
    ) {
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
    }
    let counts: Vec<Vec<u32>> = map_indices(segs.len(), |k| {
        // Four interleaved counters: neighbouring pairs tend to share a key,
        // and one counter would make every increment wait for the last.
        let mut cnt = vec![0u32; 4 * g];
        let mut j = 0usize;
        visit(&segs[k], w, h, &key, |_, k| {
            cnt[j * g + k] += 1;
            j = (j + 1) & 3;
        });
        let (a, rest) = cnt.split_at_mut(g);
        for part in rest.chunks_exact(g) {
            for (x, y) in a.iter_mut().zip(part) {
                *x += y;
            }
        }
        cnt.truncate(g);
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
    out.clear();
    out.reserve(n_pairs);
    let op = SyncPtr(out.as_mut_ptr());
    for_each_index(segs.len(), |k| {
        let mut off = offsets[k].clone();
        visit(&segs[k], w, h, &key, |id, key| {
            // SAFETY: the slots [offsets[k][key], offsets[k][key] + counts[k][key])
            // belong to segment k alone and lie below n_pairs = capacity.
            unsafe { op.get().add(off[key] as usize).write(id) };
            off[key] += 1;
        });
    });
    // SAFETY: every slot below n_pairs was written exactly once above.
    unsafe { out.set_len(n_pairs) };
}

fn run<T: Sample, const N: usize>(data: &[T], h: usize, w: usize, c: usize, p: &SrmParams) -> Segmentation {
    let fits_u32 = (p.levels as u64 - 1) * (h * w) as u64 <= u32::MAX as u64;
    WORKSPACE.with(|ws| {
        let mut ws = ws.borrow_mut();
        if fits_u32 {
            run_with::<T, u32, N>(data, h, w, c, p, &mut ws)
        } else {
            run_with::<T, f64, N>(data, h, w, c, p, &mut ws)
        }
    })
}

fn run_with<T: Sample, S: Acc, const N: usize>(
    data: &[T],
    h: usize,
    w: usize,
    c: usize,
    p: &SrmParams,
    ws: &mut Workspace,
) -> Segmentation {
    let n = h * w;
    let mut pairs = std::mem::take(&mut ws.pairs);
    sorted_pairs::<T, N>(data, h, w, c, p, &mut pairs);
    let mut reg: Regions<T, S, N> = Regions::new(data, c, ws, Bound::new(p, n), p.strict);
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
        let small = |reg: &Regions<T, S, N>, r: u32| reg.size(r) < p.min_size;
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
    // Raster-order labels in one forward pass: parent[p] ≤ p, and a root is
    // the first pixel of its region, so lab[parent[p]] is already final.
    let mut lab: Vec<u32> = Vec::with_capacity(n);
    let mut roots: Vec<u32> = Vec::new();
    for (i, &par) in reg.parent.iter().enumerate() {
        let l = if par & ROOT != 0 {
            roots.push(i as u32);
            roots.len() as u32 - 1
        } else {
            lab[par as usize]
        };
        lab.push(l);
    }
    let mut means = Array2::<f64>::zeros((roots.len(), c));
    for (k, &r) in roots.iter().enumerate() {
        let (size, sums) = reg.totals(r);
        for ch in 0..c {
            means[[k, ch]] = sums[ch].get() / size;
        }
    }
    ws.pairs = pairs;
    Segmentation {
        labels: Array2::from_shape_vec((h, w), lab).expect("n = h·w labels"),
        means,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let img = Array3::<u8>::zeros((3, 4, 3));
        let bad = |p: SrmParams| srm(img.view(), &p).unwrap_err();
        assert!(matches!(
            bad(SrmParams {
                q: 0.0,
                ..Default::default()
            }),
            Error::Parameter { name: "q", .. }
        ));
        assert!(matches!(
            bad(SrmParams {
                factor: f64::NAN,
                ..Default::default()
            }),
            Error::Parameter { name: "factor", .. }
        ));
        assert!(matches!(
            bad(SrmParams {
                levels: 1,
                ..Default::default()
            }),
            Error::Parameter { name: "levels", .. }
        ));
        let hi = Array3::<u8>::from_elem((2, 2, 1), 200);
        let p = SrmParams {
            levels: 100,
            ..Default::default()
        };
        assert!(matches!(
            srm(hi.view(), &p),
            Err(Error::Parameter { name: "levels", .. })
        ));
        let f = Array3::<f32>::zeros((2, 2, 3));
        assert!(matches!(
            srm(f.view(), &SrmParams::default()),
            Err(Error::Unsupported(_))
        ));
        let wide = Array3::<u8>::zeros((2, 2, 17));
        assert!(matches!(
            srm(wide.view(), &SrmParams::default()),
            Err(Error::Channels { .. })
        ));
        let empty = Array3::<u8>::zeros((0, 2, 3));
        assert!(matches!(
            srm(empty.view(), &SrmParams::default()),
            Err(Error::Empty { .. })
        ));
    }

    #[test]
    fn u16_levels_and_padded_channels() {
        // 5 channels run on the 8-channel instantiation with zero padding.
        let mut img = Array3::<u16>::zeros((4, 6, 5));
        img.slice_mut(ndarray::s![.., 3.., 4]).fill(60000);
        let p = SrmParams {
            levels: 65536,
            ..Default::default()
        };
        let seg = srm(img.view(), &p).unwrap();
        assert_eq!(seg.n_regions(), 2);
        assert_eq!(seg.means.shape(), &[2, 5]);
        assert_eq!(seg.means[[1, 4]], 60000.0);
    }
}
