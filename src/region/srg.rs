//! Seeded region growing (Adams & Bischof, IEEE PAMI 16(6), 1994), sheet G.1.
//!
//! Regions start from labelled seed pixels and grow one pixel at a time:
//! the unlabelled pixel `x` next to the regions with the smallest
//! `δ(x) = min_i |g(x) − mean(A_i)|` (over the regions `A_i` among its
//! labelled neighbours; Euclidean norm over channels, raw sample values)
//! joins a region, whose mean is updated at once.
//!
//! **Exact rules** (those of the test transcription `tests/reference_grow.py`):
//! 1. Seeds `1..` are the regions; seed pixels outside the mask are dropped.
//!    Region sums start over the seed pixels in raster order.
//! 2. Every unlabelled growable pixel with a labelled neighbour is pushed,
//!    in raster order, with its δ from the seed means.
//! 3. Pop the entry of smallest key; pixels already decided are skipped.
//!    If all labelled neighbours are in one region, the pixel joins it.
//!    Otherwise [`Ties::Nearest`] joins the region of smallest δ (current
//!    means; then the smallest label) and [`Ties::Boundary`] marks it
//!    [`SRG_BOUNDARY`] (it joins nothing and does not grow).
//! 4. After a join, the region's sums are updated and every unlabelled
//!    growable neighbour `y` (neighbours in raster order: row above left to
//!    right, left, right, row below) is pushed with `δ(y)` from the current
//!    means. Entries keep the δ they were pushed with.
//! 5. Keys: [`SrgQueue::Heap`] orders by `(δ, insertion counter)`, exact
//!    and first in first out on equal δ. [`SrgQueue::Bucket`] orders by
//!    `(⌊δ₈ / step⌋, insertion counter)` with `δ₈` the δ on the 8-bit
//!    scale: entries within one bucket are taken first in first out
//!    whatever their exact δ. The two orders are the same whenever the
//!    entries sharing a bucket have equal δ (integer δ with `step ≤ 1`, as
//!    on piecewise-constant integer images whose region means stay
//!    integers); otherwise the bucket queue processes pixels whose δ differ
//!    by less than `step` in insertion order, which can change the labels
//!    of pixels near region borders.
//!
//! A push that cannot be popped before an entry the pixel already has (its
//! key is not smaller) is skipped: the first entry popped decides a pixel
//! and later ones are discarded, so this changes nothing but the queue
//! size. Pixels never reached (outside the mask, or cut off from every
//! seed) are 0.

use super::components::Connectivity;
use crate::error::{fmt_shape, Error, Result};
use crate::sample::Sample;
use ndarray::{Array2, ArrayView2, ArrayView3};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The label of pixels on which regions meet with [`Ties::Boundary`].
pub const SRG_BOUNDARY: u32 = u32::MAX;
/// Internal labels: 0 unlabelled growable, [`BLOCKED`] outside the image or
/// the mask, [`BOUND`] a boundary pixel, `FIRST + i` the `i`-th region
/// (seed labels in increasing order). Their means are +∞ below `FIRST`, so
/// δ is a branch-free minimum over all neighbours.
const BLOCKED: u32 = 1;
const BOUND: u32 = 2;
const FIRST: u32 = 3;

/// What a pixel next to two or more regions becomes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Ties {
    /// Joins the adjacent region of smallest δ, then of smallest label.
    #[default]
    Nearest,
    /// Labelled [`SRG_BOUNDARY`]; it joins no region and does not grow.
    Boundary,
}

/// The sequentially sorted list's implementation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SrgQueue {
    /// Binary heap on `(δ, insertion counter)`: exact.
    #[default]
    Heap,
    /// Bucket queue on `(⌊δ₈ / step⌋, insertion counter)`: approximate.
    Bucket,
}

/// Parameters of [`seeded_region_growing`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SrgParams {
    /// Neighbourhood (default 8).
    pub connectivity: Connectivity,
    /// See [`Ties`].
    pub ties: Ties,
    /// See [`SrgQueue`].
    pub queue: SrgQueue,
    /// Bucket width on the 8-bit scale (δ · 255 / full scale), default
    /// 0.25; used by [`SrgQueue::Bucket`] only.
    pub bucket_step: f64,
}

impl Default for SrgParams {
    fn default() -> Self {
        SrgParams {
            connectivity: Connectivity::Eight,
            ties: Ties::Nearest,
            queue: SrgQueue::Heap,
            bucket_step: 0.25,
        }
    }
}

/// Most buckets a bucket queue may have.
const MAX_BUCKETS: f64 = (1u64 << 24) as f64;

/// A priority queue of padded pixel indices.
trait Ssl {
    /// Push `q` with priority `delta`, unless `q` already has an entry that
    /// would be popped first.
    fn push(&mut self, delta: f64, q: u32);
    /// The next entry.
    fn pop(&mut self) -> Option<u32>;
}

/// Two-level bitmap of the non-empty buckets.
struct Occupancy {
    words: Vec<u64>,
    summary: Vec<u64>,
}

impl Occupancy {
    fn new(n: usize) -> Self {
        let words = n.div_ceil(64);
        Occupancy {
            words: vec![0; words],
            summary: vec![0; words.div_ceil(64)],
        }
    }
    #[inline]
    fn set(&mut self, k: usize) {
        self.words[k / 64] |= 1 << (k % 64);
        self.summary[k / 4096] |= 1 << ((k / 64) % 64);
    }
    #[inline]
    fn unset(&mut self, k: usize) {
        let w = &mut self.words[k / 64];
        *w &= !(1 << (k % 64));
        if *w == 0 {
            self.summary[k / 4096] &= !(1 << ((k / 64) % 64));
        }
    }
    /// The lowest non-empty bucket.
    #[inline]
    fn first(&self) -> Option<usize> {
        for (i, &s) in self.summary.iter().enumerate() {
            if s != 0 {
                let wi = i * 64 + s.trailing_zeros() as usize;
                return Some(wi * 64 + self.words[wi].trailing_zeros() as usize);
            }
        }
        None
    }
}

/// Bucket index of δ (monotone in δ), clamped to the last bucket.
#[inline(always)]
fn bucket_of(delta: f64, scale: f64, n: usize) -> usize {
    ((delta * scale) as usize).min(n - 1)
}

/// The exact queue: buckets of δ (a monotone map, so bucket order never
/// contradicts δ order), each a binary heap on `(δ, counter)`. Pops follow
/// `(δ, counter)` exactly, as one heap would, with small heaps.
struct HeapQueue<'a> {
    heaps: Vec<BinaryHeap<Reverse<(u64, u64, u32)>>>,
    occ: Occupancy,
    scale: f64,
    counter: u64,
    /// Smallest δ bits queued per pixel (`u64::MAX`: none).
    best: &'a mut [u64],
}

impl Ssl for HeapQueue<'_> {
    #[inline]
    fn push(&mut self, delta: f64, q: u32) {
        // δ ≥ 0: the bit pattern orders like the value.
        let key = delta.to_bits();
        let b = &mut self.best[q as usize];
        if key < *b {
            *b = key;
            let k = bucket_of(delta, self.scale, self.heaps.len());
            self.heaps[k].push(Reverse((key, self.counter, q)));
            self.occ.set(k);
            self.counter += 1;
        }
    }
    #[inline]
    fn pop(&mut self) -> Option<u32> {
        let k = self.occ.first()?;
        let heap = &mut self.heaps[k];
        let Reverse((_, _, q)) = heap.pop().expect("occupied bucket");
        if heap.is_empty() {
            self.occ.unset(k);
        }
        Some(q)
    }
}

/// The approximate queue: buckets of δ, first in first out within one.
struct BucketQueue<'a> {
    buckets: Vec<Vec<u32>>,
    head: Vec<u32>,
    occ: Occupancy,
    scale: f64,
    /// Smallest bucket queued per pixel (`u32::MAX`: none).
    best: &'a mut [u32],
}

impl Ssl for BucketQueue<'_> {
    #[inline]
    fn push(&mut self, delta: f64, q: u32) {
        let k = bucket_of(delta, self.scale, self.buckets.len());
        let b = &mut self.best[q as usize];
        if (k as u32) < *b {
            *b = k as u32;
            self.buckets[k].push(q);
            self.occ.set(k);
        }
    }
    #[inline]
    fn pop(&mut self) -> Option<u32> {
        let k = self.occ.first()?;
        let h = self.head[k] as usize;
        let bucket = &mut self.buckets[k];
        let q = bucket[h];
        if h + 1 == bucket.len() {
            bucket.clear();
            self.head[k] = 0;
            self.occ.unset(k);
        } else {
            self.head[k] = h as u32 + 1;
        }
        Some(q)
    }
}

/// The growing state: padded label image, region statistics, pixel values,
/// the `N` neighbour offsets.
///
/// Indexing is unchecked in the hot loops. Invariants that make it sound:
/// every index `q` handled is an interior pixel of the padded image (only
/// growable pixels, never the padding ring, are queued), so `q + o` lies in
/// `0..lab.len()` for every offset; `vals` has `lab.len() · c` samples;
/// every label in `lab` is below `count.len()` and `mean` has
/// `count.len() · c` entries.
struct Grower<'a, T, const N: usize> {
    lab: &'a mut [u32],
    vals: &'a [T],
    c: usize,
    sum: Vec<f64>,
    count: Vec<f64>,
    mean: Vec<f64>,
    offsets: [isize; N],
}

impl<T: Sample, const N: usize> Grower<'_, T, N> {
    #[inline(always)]
    fn label_at(&self, q: usize, o: isize) -> u32 {
        let i = (q as isize + o) as usize;
        debug_assert!(i < self.lab.len());
        // SAFETY: see the struct invariants.
        unsafe { *self.lab.get_unchecked(i) }
    }

    /// Distance of pixel `q` to the mean of (internal) label `l`: +∞ for
    /// labels that are not regions.
    #[inline(always)]
    fn dist(&self, q: usize, l: u32) -> f64 {
        let l = l as usize;
        if self.c == 1 {
            debug_assert!(q < self.vals.len() && l < self.mean.len());
            // SAFETY: see the struct invariants.
            unsafe { (self.vals.get_unchecked(q).to_f64() - self.mean.get_unchecked(l)).abs() }
        } else {
            let mut s = 0.0;
            for ch in 0..self.c {
                let d = self.vals[q * self.c + ch].to_f64() - self.mean[l * self.c + ch];
                s += d * d;
            }
            s.sqrt()
        }
    }

    /// δ(q): min over the regions among q's neighbours (+∞ when none).
    #[inline(always)]
    fn delta(&self, q: usize) -> f64 {
        let mut best = f64::INFINITY;
        for o in self.offsets {
            let d = self.dist(q, self.label_at(q, o));
            best = if d < best { d } else { best };
        }
        best
    }

    /// The region pixel `q` joins: `Some(l)`, or `None` for a boundary
    /// pixel (two regions or more with `boundary`).
    #[inline(always)]
    fn decide(&self, q: usize, ties: Ties) -> Option<u32> {
        let mut first = 0u32;
        let mut several = false;
        for o in self.offsets {
            let l = self.label_at(q, o);
            if l >= FIRST {
                several |= first != 0 && l != first;
                if first == 0 {
                    first = l;
                }
            }
        }
        if !several {
            return Some(first);
        }
        if ties == Ties::Boundary {
            return None;
        }
        let (mut bl, mut bd) = (u32::MAX, f64::INFINITY);
        for o in self.offsets {
            let l = self.label_at(q, o);
            if l < FIRST {
                continue;
            }
            let d = self.dist(q, l);
            if d < bd || (d == bd && l < bl) {
                bl = l;
                bd = d;
            }
        }
        Some(bl)
    }

    #[inline(always)]
    fn join(&mut self, q: usize, l: u32) {
        self.lab[q] = l;
        let li = l as usize;
        self.count[li] += 1.0;
        for ch in 0..self.c {
            let s = &mut self.sum[li * self.c + ch];
            *s += self.vals[q * self.c + ch].to_f64();
            self.mean[li * self.c + ch] = *s / self.count[li];
        }
    }

    fn run<Q: Ssl>(&mut self, queue: &mut Q, ties: Ties, inner: &[u32]) {
        for &q in inner {
            let d = self.delta(q as usize);
            if d.is_finite() {
                queue.push(d, q);
            }
        }
        while let Some(q) = queue.pop() {
            let q = q as usize;
            if self.lab[q] != 0 {
                continue;
            }
            match self.decide(q, ties) {
                None => self.lab[q] = BOUND,
                Some(l) => {
                    self.join(q, l);
                    for o in self.offsets {
                        let y = (q as isize + o) as usize;
                        if self.label_at(q, o) == 0 {
                            // Only region l around y: δ(y) is its distance
                            // to l (the same value the full minimum gives).
                            let mut other = false;
                            for o2 in self.offsets {
                                let l2 = self.label_at(y, o2);
                                other |= l2 >= FIRST && l2 != l;
                            }
                            let d = if other { self.delta(y) } else { self.dist(y, l) };
                            queue.push(d, y as u32);
                        }
                    }
                }
            }
        }
    }
}

/// Region tables: sums, counts and means per internal label.
struct Tables {
    sum: Vec<f64>,
    count: Vec<f64>,
    mean: Vec<f64>,
}

/// Everything [`seeded_region_growing`] hands to the growing loop.
struct Growth<'a, T> {
    vals: &'a [T],
    c: usize,
    inner: &'a [u32],
    params: &'a SrgParams,
    n_buckets: usize,
    full: f64,
}

impl<T: Sample> Growth<'_, T> {
    fn run<const N: usize>(
        &self,
        lab: &mut [u32],
        best64: &mut Vec<u64>,
        best32: &mut Vec<u32>,
        t: Tables,
        offsets: [isize; N],
    ) {
        let np = lab.len();
        let c = self.c;
        let mut g = Grower {
            lab,
            vals: self.vals,
            c,
            sum: t.sum,
            count: t.count,
            mean: t.mean,
            offsets,
        };
        match self.params.queue {
            SrgQueue::Heap => {
                best64.clear();
                best64.resize(np, u64::MAX);
                // Buckets of 1/16 of an 8-bit level (at most 2^20 of
                // them): the heaps stay small.
                let top = (255.0 * 16.0 * (c as f64).sqrt()).min((1u32 << 20) as f64);
                let n = top as usize + 2;
                let mut q = HeapQueue {
                    heaps: (0..n).map(|_| BinaryHeap::new()).collect(),
                    occ: Occupancy::new(n),
                    scale: top / ((c as f64).sqrt() * self.full),
                    counter: 0,
                    best: best64,
                };
                g.run(&mut q, self.params.ties, self.inner);
            }
            SrgQueue::Bucket => {
                let n = self.n_buckets;
                best32.clear();
                best32.resize(np, u32::MAX);
                let mut q = BucketQueue {
                    buckets: vec![Vec::new(); n],
                    head: vec![0; n],
                    occ: Occupancy::new(n),
                    scale: 255.0 / self.full / self.params.bucket_step,
                    best: best32,
                };
                g.run(&mut q, self.params.ties, self.inner);
            }
        }
    }
}

thread_local! {
    static WORK: std::cell::RefCell<(Vec<u32>, Vec<u64>, Vec<u32>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new(), Vec::new())) };
}

/// Grow the seeded regions over the image.
///
/// # Arguments
/// * `image` — `(rows, cols, C)` samples of any [`Sample`] type; δ is on
///   the raw scale (0–255 for `u8`, 0–1 for floats).
/// * `seeds` — `(rows, cols)` labels: 0 unlabelled, `1..` the regions
///   (`u32::MAX` is reserved for [`SRG_BOUNDARY`]).
/// * `mask` — optional `(rows, cols)` growable pixels; pixels outside are
///   never labelled (0), seeds there included.
/// * `params` — see [`SrgParams`].
///
/// Returns the labels: each pixel's region, [`SRG_BOUNDARY`] for boundary
/// pixels ([`Ties::Boundary`]), 0 for pixels no region reached. The
/// algorithm is sequential; see the module notes for its exact rules.
///
/// # Errors
/// [`Error::Empty`], [`Error::Shape`] for mismatched inputs,
/// [`Error::Parameter`] for the reserved seed label `u32::MAX` or a bucket step that is
/// not positive or gives more than 2²⁴ buckets, [`Error::OutOfRange`] /
/// [`Error::NonFinite`] for float samples outside `[0, 1]`.
///
/// # Example
/// ```
/// use ndarray::{array, Array3};
/// use chromaseg::region::{seeded_region_growing, SrgParams};
/// let img = Array3::from_shape_vec((1, 6, 1), vec![10u8, 12, 11, 200, 198, 201]).unwrap();
/// let seeds = array![[1u32, 0, 0, 0, 0, 2]];
/// let out = seeded_region_growing(img.view(), seeds.view(), None, &SrgParams::default()).unwrap();
/// assert_eq!(out, array![[1u32, 1, 1, 2, 2, 2]]);
/// ```
pub fn seeded_region_growing<T: Sample>(
    image: ArrayView3<'_, T>,
    seeds: ArrayView2<'_, u32>,
    mask: Option<ArrayView2<'_, bool>>,
    params: &SrgParams,
) -> Result<Array2<u32>> {
    let (h, w, c) = image.dim();
    if h == 0 || w == 0 || c == 0 {
        return Err(Error::Empty {
            what: "image",
            shape: fmt_shape(image.shape()),
        });
    }
    if seeds.dim() != (h, w) {
        return Err(Error::Shape {
            what: "seeds",
            expected: format!("({h}, {w}) to match the image"),
            got: fmt_shape(seeds.shape()),
        });
    }
    let mask = crate::color::mask_shaped(mask.as_ref(), h, w, "the image")?;
    super::check_labels_fit((h + 2) * (w + 2))?;
    let src = image.as_standard_layout();
    let s = src.as_slice().expect("standard layout");
    crate::color::check_samples(s, "image", true)?;
    let seeds = seeds.as_standard_layout();
    let sd = seeds.as_slice().expect("standard layout");
    // Seed labels -> internal labels FIRST.. (dense tables; sparse large
    // labels are compacted, keeping their order).
    let max_seed = sd.iter().copied().max().unwrap_or(0);
    let (to_internal, from_internal): (Option<std::collections::HashMap<u32, u32>>, Vec<u32>) =
        if (max_seed as usize) <= 2 * h * w + 1024 {
            (None, (0..=max_seed).collect())
        } else {
            let mut seen: Vec<u32> = sd.iter().copied().filter(|&l| l != 0).collect();
            seen.sort_unstable();
            seen.dedup();
            let map = seen.iter().enumerate().map(|(i, &l)| (l, i as u32 + 1)).collect();
            seen.insert(0, 0);
            (Some(map), seen)
        };
    if max_seed == SRG_BOUNDARY {
        return Err(Error::param(
            "seeds",
            format!("label {SRG_BOUNDARY} (u32::MAX) is reserved for boundary pixels"),
        ));
    }
    let n_labels = from_internal.len();
    if n_labels as u64 + FIRST as u64 > u32::MAX as u64 {
        return Err(Error::LabelOverflow(format!("{n_labels} seed labels")));
    }
    let n_buckets = if params.queue == SrgQueue::Bucket {
        let step = params.bucket_step;
        let n = 255.0 * (c as f64).sqrt() / step;
        if !(step.is_finite() && step > 0.0) || n + 2.0 > MAX_BUCKETS {
            return Err(Error::param(
                "bucket_step",
                format!("must be positive and give at most 2^24 buckets, got {step}"),
            ));
        }
        n as usize + 2
    } else {
        0
    };
    let m = mask.as_ref().map(|m| m.as_slice().expect("standard layout"));
    let pw = w + 2;
    let np = (h + 2) * pw;
    // Padded pixel values.
    let mut vals = vec![T::default(); np * c];
    for y in 0..h {
        let d = &mut vals[((y + 1) * pw + 1) * c..((y + 1) * pw + 1 + w) * c];
        d.copy_from_slice(&s[y * w * c..(y + 1) * w * c]);
    }
    let pwi = pw as isize;
    // Table rows: internal labels 0..FIRST (not regions) and the regions.
    let n_reg = n_labels - 1 + FIRST as usize;
    WORK.with(|work| {
        let mut work = work.borrow_mut();
        let (lab, best64, best32) = &mut *work;
        lab.clear();
        lab.resize(np, BLOCKED);
        let mut sum = vec![0.0f64; n_reg * c];
        let mut count = vec![0.0f64; n_reg];
        let mut inner: Vec<u32> = Vec::with_capacity(h * w / 2);
        for y in 0..h {
            for x in 0..w {
                let p = y * w + x;
                let q = (y + 1) * pw + x + 1;
                if m.is_some_and(|m| !m[p]) {
                    continue;
                }
                let l = sd[p];
                if l == 0 {
                    lab[q] = 0;
                    inner.push(q as u32);
                } else {
                    let i = match &to_internal {
                        None => l,
                        Some(map) => map[&l],
                    } + FIRST
                        - 1;
                    lab[q] = i;
                    count[i as usize] += 1.0;
                    for ch in 0..c {
                        sum[i as usize * c + ch] += s[p * c + ch].to_f64();
                    }
                }
            }
        }
        let mean: Vec<f64> = (0..n_reg * c)
            .map(|i| {
                if i / c < FIRST as usize {
                    f64::INFINITY
                } else if count[i / c] > 0.0 {
                    sum[i] / count[i / c]
                } else {
                    0.0
                }
            })
            .collect();
        let tables = Tables { sum, count, mean };
        let grow = Growth {
            vals: &vals,
            c,
            inner: &inner,
            params,
            n_buckets,
            full: T::FULL,
        };
        match params.connectivity {
            Connectivity::Four => grow.run(lab, best64, best32, tables, [-pwi, -1, 1, pwi]),
            Connectivity::Eight => grow.run(
                lab,
                best64,
                best32,
                tables,
                [-pwi - 1, -pwi, -pwi + 1, -1, 1, pwi - 1, pwi, pwi + 1],
            ),
        }
        let mut out = vec![0u32; h * w];
        for y in 0..h {
            let row = &lab[(y + 1) * pw + 1..(y + 1) * pw + 1 + w];
            for (o, &l) in out[y * w..(y + 1) * w].iter_mut().zip(row) {
                *o = match l {
                    0 | BLOCKED => 0,
                    BOUND => SRG_BOUNDARY,
                    l => from_internal[(l - FIRST + 1) as usize],
                };
            }
        }
        Ok(Array2::from_shape_vec((h, w), out).expect("h × w"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;

    #[test]
    fn pieces_are_recovered() {
        // Four constant quadrants, one seed each, any queue and ties.
        let (h, w) = (20, 30);
        let img = Array3::from_shape_fn((h, w, 1), |(y, x, _)| [10u8, 60, 120, 250][(y / 10) * 2 + x / 15]);
        let mut seeds = Array2::<u32>::zeros((h, w));
        seeds[[3, 4]] = 1;
        seeds[[2, 20]] = 2;
        seeds[[15, 1]] = 3;
        seeds[[19, 29]] = 4;
        let want = Array2::from_shape_fn((h, w), |(y, x)| ((y / 10) * 2 + x / 15 + 1) as u32);
        for queue in [SrgQueue::Heap, SrgQueue::Bucket] {
            for connectivity in [Connectivity::Four, Connectivity::Eight] {
                let p = SrgParams {
                    queue,
                    connectivity,
                    ..Default::default()
                };
                let out = seeded_region_growing(img.view(), seeds.view(), None, &p).unwrap();
                assert_eq!(out, want, "{queue:?} {connectivity:?}");
            }
        }
    }

    #[test]
    fn mask_blocks_growth_and_no_seed_gives_zeros() {
        let img = Array3::<u8>::zeros((3, 5, 1));
        let mut seeds = Array2::<u32>::zeros((3, 5));
        seeds[[1, 0]] = 7;
        let mut mask = Array2::from_elem((3, 5), true);
        mask.column_mut(2).fill(false);
        let out = seeded_region_growing(img.view(), seeds.view(), Some(mask.view()), &SrgParams::default())
            .unwrap();
        for y in 0..3 {
            assert_eq!(out.row(y).to_vec(), vec![7, 7, 0, 0, 0]);
        }
        let none = Array2::<u32>::zeros((3, 5));
        let out = seeded_region_growing(img.view(), none.view(), None, &SrgParams::default()).unwrap();
        assert!(out.iter().all(|&v| v == 0));
    }
}
