//! The region adjacency graph of a label image, in one pass over the
//! pixels, and merging of regions on it.
//!
//! Lengths are counted in pixel sides ("cracks"): the perimeter of a region
//! is the number of sides of its pixels that face another region or the
//! outside of the image, its border length the number of those on the image
//! border, and an edge's length the number of sides two regions share. The
//! instrument pipeline's ratio ρ is `border_length / perimeter`.

use super::{labels_input, Labels};
use crate::error::{Error, Result};
use crate::parallel::{map_indices, PIXELS_PER_TASK};
use crate::sample::Sample;
use ndarray::{Array2, ArrayView2, ArrayView3};
use std::cmp::Ordering;
use std::collections::{BTreeSet, BinaryHeap};

/// Per-region statistics and the adjacency of a label image.
#[derive(Clone, Debug, PartialEq)]
pub struct RegionGraph {
    /// Number of regions `R` (labels `0..R`).
    pub n_regions: usize,
    /// Pixels per region.
    pub area: Vec<u64>,
    /// `(min_row, min_col, max_row + 1, max_col + 1)`; zeros for a region
    /// without pixels.
    pub bbox: Vec<[u32; 4]>,
    /// `(row, col)` mean position; zeros for a region without pixels.
    pub centroid: Vec<[f64; 2]>,
    /// Pixel sides facing another region or the outside of the image.
    pub perimeter: Vec<u64>,
    /// Pixel sides on the image border.
    pub border_length: Vec<u64>,
    /// `(R, C)` per-channel mean of the image over each region (`C = 0`
    /// when no image was given).
    pub mean: Array2<f64>,
    /// `(R, C)` per-channel population variance.
    pub var: Array2<f64>,
    /// Adjacent region pairs `(a, b)`, `a < b`, sorted.
    pub edges: Vec<[u32; 2]>,
    /// Shared boundary length of each edge, in pixel sides.
    pub edge_length: Vec<u64>,
}

/// Open-addressing map from an edge key `a << 32 | b` to its length.
struct EdgeMap {
    keys: Vec<u64>,
    vals: Vec<u64>,
    len: usize,
}

const EMPTY: u64 = u64::MAX;

impl EdgeMap {
    fn new() -> Self {
        EdgeMap {
            keys: vec![EMPTY; 256],
            vals: vec![0; 256],
            len: 0,
        }
    }

    #[inline]
    fn slot(&self, key: u64) -> usize {
        let mask = self.keys.len() - 1;
        let mut i = (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as usize & mask;
        loop {
            let k = self.keys[i];
            if k == key || k == EMPTY {
                return i;
            }
            i = (i + 1) & mask;
        }
    }

    #[inline]
    fn add(&mut self, a: u32, b: u32, count: u64) {
        let (a, b) = if a < b { (a, b) } else { (b, a) };
        let key = (a as u64) << 32 | b as u64;
        let i = self.slot(key);
        if self.keys[i] == EMPTY {
            self.keys[i] = key;
            self.len += 1;
            if 2 * self.len > self.keys.len() {
                self.vals[i] = count;
                self.grow();
                return;
            }
        }
        self.vals[i] += count;
    }

    fn grow(&mut self) {
        let keys = std::mem::replace(&mut self.keys, vec![EMPTY; 0]);
        let vals = std::mem::take(&mut self.vals);
        self.keys = vec![EMPTY; 2 * keys.len()];
        self.vals = vec![0; 2 * keys.len()];
        for (k, v) in keys.into_iter().zip(vals) {
            if k != EMPTY {
                let i = self.slot(k);
                self.keys[i] = k;
                self.vals[i] = v;
            }
        }
    }

    fn iter(&self) -> impl Iterator<Item = (u64, u64)> + '_ {
        self.keys
            .iter()
            .zip(&self.vals)
            .filter(|(k, _)| **k != EMPTY)
            .map(|(k, v)| (*k, *v))
    }
}

/// Partial statistics of a block of rows.
struct Part {
    area: Vec<u64>,
    bbox: Vec<[u32; 4]>,
    sum_r: Vec<u64>,
    sum_c: Vec<u64>,
    perimeter: Vec<u64>,
    border: Vec<u64>,
    vsum: Vec<f64>,
    vsq: Vec<f64>,
    edges: EdgeMap,
}

impl Part {
    fn new(r: usize, c: usize) -> Self {
        Part {
            area: vec![0; r],
            bbox: vec![[u32::MAX, u32::MAX, 0, 0]; r],
            sum_r: vec![0; r],
            sum_c: vec![0; r],
            perimeter: vec![0; r],
            border: vec![0; r],
            vsum: vec![0.0; r * c],
            vsq: vec![0.0; r * c],
            edges: EdgeMap::new(),
        }
    }

    fn absorb(&mut self, o: Part) {
        for i in 0..self.area.len() {
            self.area[i] += o.area[i];
            let (a, b) = (&mut self.bbox[i], o.bbox[i]);
            a[0] = a[0].min(b[0]);
            a[1] = a[1].min(b[1]);
            a[2] = a[2].max(b[2]);
            a[3] = a[3].max(b[3]);
            self.sum_r[i] += o.sum_r[i];
            self.sum_c[i] += o.sum_c[i];
            self.perimeter[i] += o.perimeter[i];
            self.border[i] += o.border[i];
        }
        for (a, b) in self.vsum.iter_mut().zip(&o.vsum) {
            *a += b;
        }
        for (a, b) in self.vsq.iter_mut().zip(&o.vsq) {
            *a += b;
        }
        for (k, v) in o.edges.iter() {
            self.edges.add((k >> 32) as u32, k as u32, v);
        }
    }
}

/// Add the sums and sums of squares of a run of pixels (`c` channels) to
/// `sum` and `sq`. Integer samples are summed exactly in `u64` within the
/// run (one-cycle adds instead of a chain of float adds); float samples in
/// per-run `f64` accumulators.
#[inline]
fn run_sums<T: Sample>(px: &[T], c: usize, sum: &mut [f64], sq: &mut [f64]) {
    if c == 3 {
        run_sums_n::<T, 3>(px, sum, sq)
    } else if c == 1 {
        run_sums_n::<T, 1>(px, sum, sq)
    } else {
        for k in 0..c {
            let (mut s, mut q) = (0.0f64, 0.0f64);
            for p in px.chunks_exact(c) {
                let x = p[k].to_f64();
                s += x;
                q += x * x;
            }
            sum[k] += s;
            sq[k] += q;
        }
    }
}

#[inline(always)]
fn run_sums_n<T: Sample, const C: usize>(px: &[T], sum: &mut [f64], sq: &mut [f64]) {
    if T::INTEGER {
        let (mut s, mut q) = ([0u64; C], [0u64; C]);
        for p in px.chunks_exact(C) {
            for k in 0..C {
                let x = p[k].index() as u64;
                s[k] += x;
                q[k] += x * x;
            }
        }
        for k in 0..C {
            sum[k] += s[k] as f64;
            sq[k] += q[k] as f64;
        }
    } else {
        let (mut s, mut q) = ([0.0f64; C], [0.0f64; C]);
        for p in px.chunks_exact(C) {
            for k in 0..C {
                let x = p[k].to_f64();
                s[k] += x;
                q[k] += x * x;
            }
        }
        for k in 0..C {
            sum[k] += s[k];
            sq[k] += q[k];
        }
    }
}

/// Scan rows `rows` of the label image into a partial.
fn scan<T: Sample>(lab: &Labels<'_>, values: Option<(&[T], usize)>, rows: std::ops::Range<usize>) -> Part {
    let (h, w) = (lab.h, lab.w);
    let s = lab.slice();
    let c = values.map_or(0, |v| v.1);
    let mut part = Part::new(lab.n_regions, c);
    for r in rows {
        let row = &s[r * w..(r + 1) * w];
        let up = (r > 0).then(|| &s[(r - 1) * w..r * w]);
        let down = (r + 1 < h).then(|| &s[(r + 1) * w..(r + 2) * w]);
        // Run-length of the current lower edge, flushed when it changes.
        let mut pending: Option<(u32, u32, u64)> = None;
        let mut c0 = 0;
        while c0 < w {
            let l = row[c0];
            let mut c1 = c0 + 1;
            while c1 < w && row[c1] == l {
                c1 += 1;
            }
            let li = l as usize;
            let len = (c1 - c0) as u64;
            part.area[li] += len;
            part.sum_r[li] += r as u64 * len;
            part.sum_c[li] += (c0 + c1 - 1) as u64 * len / 2;
            let b = &mut part.bbox[li];
            b[0] = b[0].min(r as u32);
            b[1] = b[1].min(c0 as u32);
            b[2] = b[2].max(r as u32 + 1);
            b[3] = b[3].max(c1 as u32);
            // Left and right sides of the run.
            let mut per = 2;
            let mut bord = (c0 == 0) as u64 + (c1 == w) as u64;
            if c1 < w {
                part.edges.add(l, row[c1], 1);
            }
            match up {
                None => {
                    per += len;
                    bord += len;
                }
                Some(u) => per += u[c0..c1].iter().filter(|&&x| x != l).count() as u64,
            }
            match down {
                None => {
                    per += len;
                    bord += len;
                }
                Some(d) => {
                    for &x in &d[c0..c1] {
                        if x != l {
                            per += 1;
                            match &mut pending {
                                Some((a, b, n)) if *a == l && *b == x => *n += 1,
                                _ => {
                                    if let Some((a, b, n)) = pending {
                                        part.edges.add(a, b, n);
                                    }
                                    pending = Some((l, x, 1));
                                }
                            }
                        } else if let Some((a, b, n)) = pending.take() {
                            part.edges.add(a, b, n);
                        }
                    }
                }
            }
            part.perimeter[li] += per;
            part.border[li] += bord;
            if let Some((v, c)) = values {
                let px = &v[(r * w + c0) * c..(r * w + c1) * c];
                let sum = &mut part.vsum[li * c..li * c + c];
                let sq = &mut part.vsq[li * c..li * c + c];
                run_sums(px, c, sum, sq);
            }
            c0 = c1;
        }
        if let Some((a, b, n)) = pending {
            part.edges.add(a, b, n);
        }
    }
    part
}

/// Build the region adjacency graph of a label image, with per-region
/// statistics of `image` when given.
///
/// # Arguments
/// * `labels` — `(rows, cols)` labels; there are `n_regions` regions
///   (default: the largest label + 1); absent labels get zero statistics.
/// * `image` — optional `(rows, cols, C)` samples (any [`Sample`] type, raw
///   values) whose per-region mean and variance are computed.
///
/// Sums are exact for integer images (they stay below 2⁵³); for float
/// images the variance is `E[x²] − E[x]²` in `f64`, clamped at 0. Rows are
/// processed in blocks whose number depends on the image and region count
/// only, so the result does not depend on the thread count.
///
/// # Errors
/// [`Error::Empty`] for an empty label image, [`Error::Shape`] when the
/// image does not match, [`Error::Parameter`] for a too small `n_regions`,
/// [`Error::NonFinite`] for NaN or infinite float samples.
///
/// # Example
/// ```
/// use ndarray::array;
/// let labels = array![[0u32, 0, 1], [0, 0, 1]];
/// let g = chromaseg::region::region_graph::<u8>(labels.view(), None, None).unwrap();
/// assert_eq!(g.area, vec![4, 2]);
/// assert_eq!(g.perimeter, vec![8, 6]);
/// assert_eq!(g.border_length, vec![6, 4]);
/// assert_eq!(g.edges, vec![[0, 1]]);
/// assert_eq!(g.edge_length, vec![2]);
/// assert_eq!(g.bbox[1], [0, 2, 2, 3]);
/// ```
pub fn region_graph<T: Sample>(
    labels: ArrayView2<'_, u32>,
    image: Option<ArrayView3<'_, T>>,
    n_regions: Option<usize>,
) -> Result<RegionGraph> {
    let lab = labels_input(&labels, n_regions)?;
    let (h, w, r) = (lab.h, lab.w, lab.n_regions);
    let img = match &image {
        None => None,
        Some(im) => {
            let sh = im.shape();
            if sh[0] != h || sh[1] != w {
                return Err(Error::Shape {
                    what: "image",
                    expected: format!("({h}, {w}, C) to match the labels"),
                    got: crate::error::fmt_shape(sh),
                });
            }
            let cow = im.as_standard_layout();
            crate::color::check_samples(cow.as_slice().expect("standard layout"), "image", false)?;
            Some(cow)
        }
    };
    let c = image.as_ref().map_or(0, |im| im.dim().2);
    let values = img.as_ref().map(|v| (v.as_slice().expect("standard layout"), c));
    // Each block holds R-entry partials: at most ~1 block per 2R pixels.
    let n = h * w;
    let blocks = n
        .div_ceil(2 * PIXELS_PER_TASK)
        .min((n / (2 * r * (1 + c / 2))).max(1))
        .min(h);
    let rows = h.div_ceil(blocks);
    let blocks = h.div_ceil(rows);
    let parts = map_indices(blocks, |k| scan(&lab, values, k * rows..((k + 1) * rows).min(h)));
    let mut it = parts.into_iter();
    let mut acc = it.next().expect("at least one block");
    for p in it {
        acc.absorb(p);
    }
    let mut mean = Array2::<f64>::zeros((r, c));
    let mut var = Array2::<f64>::zeros((r, c));
    let mut centroid = vec![[0.0; 2]; r];
    for i in 0..r {
        let a = acc.area[i];
        if a == 0 {
            acc.bbox[i] = [0; 4];
            continue;
        }
        let af = a as f64;
        centroid[i] = [acc.sum_r[i] as f64 / af, acc.sum_c[i] as f64 / af];
        for k in 0..c {
            let m = acc.vsum[i * c + k] / af;
            mean[[i, k]] = m;
            var[[i, k]] = (acc.vsq[i * c + k] / af - m * m).max(0.0);
        }
    }
    let mut e: Vec<(u64, u64)> = acc.edges.iter().collect();
    e.sort_unstable_by_key(|x| x.0);
    Ok(RegionGraph {
        n_regions: r,
        area: acc.area,
        bbox: acc.bbox,
        centroid,
        perimeter: acc.perimeter,
        border_length: acc.border,
        mean,
        var,
        edges: e.iter().map(|&(k, _)| [(k >> 32) as u32, k as u32]).collect(),
        edge_length: e.iter().map(|&(_, v)| v).collect(),
    })
}

/// Union–find over regions (root = smallest label of the set).
struct Dsu(Vec<u32>);

impl Dsu {
    fn new(r: usize) -> Self {
        Dsu((0..r as u32).collect())
    }
    fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let g = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = g;
            x = g;
        }
        x
    }
    fn unite(&mut self, a: u32, b: u32) -> u32 {
        let (a, b) = (self.find(a), self.find(b));
        let (r, o) = if a < b { (a, b) } else { (b, a) };
        self.0[o as usize] = r;
        r
    }
}

/// Relabel after merging: new labels in raster order of each merged
/// region's first pixel; merged groups without pixels come after, in order
/// of their smallest old label. Returns the label image and `old → new`.
fn relabel(lab: &Labels<'_>, dsu: &mut Dsu) -> (Array2<u32>, Vec<u32>) {
    let r = lab.n_regions;
    let root: Vec<u32> = (0..r as u32).map(|i| dsu.find(i)).collect();
    let mut new_of_root = vec![u32::MAX; r];
    let mut next = 0u32;
    let s = lab.slice();
    let mut out = vec![0u32; s.len()];
    for (o, &l) in out.iter_mut().zip(s) {
        let rt = root[l as usize] as usize;
        if new_of_root[rt] == u32::MAX {
            new_of_root[rt] = next;
            next += 1;
        }
        *o = new_of_root[rt];
    }
    let mapping = (0..r)
        .map(|i| {
            let rt = root[i] as usize;
            if new_of_root[rt] == u32::MAX {
                new_of_root[rt] = next;
                next += 1;
            }
            new_of_root[rt]
        })
        .collect();
    (
        Array2::from_shape_vec((lab.h, lab.w), out).expect("same shape"),
        mapping,
    )
}

/// Merge the regions joined by `pairs` (each `(a, b)` unites the two, in any
/// number and order) and relabel: new labels are numbered in raster order
/// of each merged region's first pixel (labels without pixels come last).
/// Returns the new label image and the map `old label → new label`.
///
/// # Errors
/// As [`region_graph`] for the labels; [`Error::Parameter`] for a pair
/// naming a label `≥ n_regions`.
///
/// # Example
/// ```
/// use ndarray::array;
/// let labels = array![[0u32, 1, 2], [3, 3, 2]];
/// let (new, map) = chromaseg::region::merge_labels(labels.view(), &[[1, 2]], None).unwrap();
/// assert_eq!(new, array![[0u32, 1, 1], [2, 2, 1]]);
/// assert_eq!(map, vec![0, 1, 1, 2]);
/// ```
pub fn merge_labels(
    labels: ArrayView2<'_, u32>,
    pairs: &[[u32; 2]],
    n_regions: Option<usize>,
) -> Result<(Array2<u32>, Vec<u32>)> {
    let lab = labels_input(&labels, n_regions)?;
    let r = lab.n_regions;
    let mut dsu = Dsu::new(r);
    for (i, &[a, b]) in pairs.iter().enumerate() {
        if a as usize >= r || b as usize >= r {
            return Err(Error::param(
                "pairs",
                format!("pair {i} = ({a}, {b}) names a label ≥ n_regions = {r}"),
            ));
        }
        dsu.unite(a, b);
    }
    Ok(relabel(&lab, &mut dsu))
}

/// How [`merge_similar`] measures the dissimilarity of two regions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MergeCriterion {
    /// Euclidean distance between the region means.
    #[default]
    MeanDistance,
    /// Largest absolute difference of the channel means (SRM's key).
    MaxChannelDifference,
}

#[derive(PartialEq)]
struct Entry {
    d: f64,
    a: u32,
    b: u32,
    va: u32,
    vb: u32,
}
impl Eq for Entry {}
impl Ord for Entry {
    // Min-heap on (d, a, b): the most similar pair first, ties by labels.
    fn cmp(&self, o: &Self) -> Ordering {
        o.d.total_cmp(&self.d)
            .then(o.a.cmp(&self.a))
            .then(o.b.cmp(&self.b))
            .then(o.va.cmp(&self.va))
            .then(o.vb.cmp(&self.vb))
    }
}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// Region statistics while merging on the graph.
struct MergeState {
    c: usize,
    criterion: MergeCriterion,
    area: Vec<f64>,
    sums: Vec<f64>,
    version: Vec<u32>,
    adj: Vec<BTreeSet<u32>>,
    dsu: Dsu,
}

impl MergeState {
    fn dist(&self, a: usize, b: usize) -> f64 {
        let (na, nb, c) = (self.area[a], self.area[b], self.c);
        let mut acc = 0.0f64;
        for k in 0..c {
            let d = self.sums[a * c + k] / na - self.sums[b * c + k] / nb;
            acc = match self.criterion {
                MergeCriterion::MeanDistance => acc + d * d,
                MergeCriterion::MaxChannelDifference => acc.max(d.abs()),
            };
        }
        match self.criterion {
            MergeCriterion::MeanDistance => acc.sqrt(),
            MergeCriterion::MaxChannelDifference => acc,
        }
    }

    /// The heap entry of the pair `{a, b}`, if both regions have pixels.
    fn entry(&self, a: usize, b: usize) -> Option<Entry> {
        let (a, b) = if a < b { (a, b) } else { (b, a) };
        (self.area[a] > 0.0 && self.area[b] > 0.0).then(|| Entry {
            d: self.dist(a, b),
            a: a as u32,
            b: b as u32,
            va: self.version[a],
            vb: self.version[b],
        })
    }

    /// Merge two regions; the smaller label keeps the statistics. Returns it.
    fn merge(&mut self, a: usize, b: usize) -> usize {
        let (a, b) = if a < b { (a, b) } else { (b, a) };
        let c = self.c;
        self.dsu.unite(a as u32, b as u32);
        self.area[a] += self.area[b];
        self.area[b] = 0.0;
        for k in 0..c {
            self.sums[a * c + k] += self.sums[b * c + k];
        }
        let nb = std::mem::take(&mut self.adj[b]);
        for &x in &nb {
            self.adj[x as usize].remove(&(b as u32));
            if x as usize != a {
                self.adj[x as usize].insert(a as u32);
                self.adj[a].insert(x);
            }
        }
        self.adj[a].remove(&(b as u32));
        self.version[a] += 1;
        self.version[b] += 1;
        a
    }
}

/// Merge adjacent regions greedily, most similar pair first, while their
/// dissimilarity is at most `threshold`; then merge every region smaller
/// than `min_area` pixels into its most similar neighbour (smallest region
/// first). Means are updated after every merge (area-weighted). Ties go to
/// the smaller labels. Returns the new label image (raster order) and the
/// map `old → new`.
///
/// # Arguments
/// * `labels` and `graph` — a label image and its [`region_graph`] built
///   with an image (the means are needed).
///
/// # Errors
/// [`Error::Parameter`] when the graph has no means, does not match the
/// labels, or `threshold` is NaN.
///
/// # Example
/// ```
/// use ndarray::{array, Array3};
/// use chromaseg::region::{merge_similar, region_graph, MergeCriterion};
/// let labels = array![[0u32, 1, 2]];
/// let img = Array3::from_shape_vec((1, 3, 1), vec![10u8, 12, 200]).unwrap();
/// let g = region_graph(labels.view(), Some(img.view()), None).unwrap();
/// let (new, _) = merge_similar(labels.view(), &g, 5.0, 0, MergeCriterion::MeanDistance).unwrap();
/// assert_eq!(new, array![[0u32, 0, 1]]);
/// ```
pub fn merge_similar(
    labels: ArrayView2<'_, u32>,
    graph: &RegionGraph,
    threshold: f64,
    min_area: u64,
    criterion: MergeCriterion,
) -> Result<(Array2<u32>, Vec<u32>)> {
    let lab = labels_input(&labels, Some(graph.n_regions))?;
    let r = graph.n_regions;
    if lab.n_regions != r || graph.area.len() != r {
        return Err(Error::param("graph", "does not match the labels"));
    }
    let c = graph.mean.ncols();
    if c == 0 {
        return Err(Error::param(
            "graph",
            "has no region means: build it with an image",
        ));
    }
    if threshold.is_nan() {
        return Err(Error::param("threshold", "must not be NaN"));
    }
    let area: Vec<f64> = graph.area.iter().map(|&a| a as f64).collect();
    let sums: Vec<f64> = (0..r * c)
        .map(|i| graph.mean[[i / c, i % c]] * area[i / c])
        .collect();
    let mut adj: Vec<BTreeSet<u32>> = vec![BTreeSet::new(); r];
    for &[a, b] in &graph.edges {
        if a as usize >= r || b as usize >= r {
            return Err(Error::param("graph", "an edge names a label ≥ n_regions"));
        }
        adj[a as usize].insert(b);
        adj[b as usize].insert(a);
    }
    let mut st = MergeState {
        c,
        criterion,
        area,
        sums,
        version: vec![0; r],
        adj,
        dsu: Dsu::new(r),
    };
    let mut heap = BinaryHeap::new();
    for &[a, b] in &graph.edges {
        if let Some(e) = st.entry(a as usize, b as usize) {
            heap.push(e);
        }
    }
    while let Some(e) = heap.pop() {
        if e.d > threshold {
            break;
        }
        let (a, b) = (e.a as usize, e.b as usize);
        if st.version[a] != e.va || st.version[b] != e.vb || st.area[a] == 0.0 || st.area[b] == 0.0 {
            continue;
        }
        let m = st.merge(a, b);
        let nb: Vec<u32> = st.adj[m].iter().copied().collect();
        for x in nb {
            if let Some(e) = st.entry(m, x as usize) {
                heap.push(e);
            }
        }
    }
    if min_area > 1 {
        let small = min_area as f64;
        // Smallest region first (ties: smaller label), re-queued as it grows.
        let mut queue: BinaryHeap<std::cmp::Reverse<(u64, u32, u32)>> = (0..r)
            .filter(|&i| st.area[i] > 0.0 && st.area[i] < small)
            .map(|i| std::cmp::Reverse((st.area[i] as u64, i as u32, st.version[i])))
            .collect();
        while let Some(std::cmp::Reverse((_, i, v))) = queue.pop() {
            let i = i as usize;
            if st.version[i] != v || st.area[i] == 0.0 || st.area[i] >= small {
                continue;
            }
            let best = st.adj[i]
                .iter()
                .map(|&x| (st.dist(i, x as usize), x))
                .min_by(|p, q| p.0.total_cmp(&q.0).then(p.1.cmp(&q.1)));
            let Some((_, x)) = best else { continue };
            let m = st.merge(i, x as usize);
            if st.area[m] < small {
                queue.push(std::cmp::Reverse((st.area[m] as u64, m as u32, st.version[m])));
            }
        }
    }
    let mut dsu = st.dsu;
    Ok(relabel(&lab, &mut dsu))
}
