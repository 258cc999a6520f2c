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
//!
//! Implementation: one padded array holds, per pixel, its state (region,
//! boundary, blocked, or unlabelled with the set of regions among its
//! labelled neighbours — none, one, several — kept up to date as pixels
//! join) and its queue bound; seed labels are compacted to `0..n` in
//! increasing order. The bucket queue is a flat pool of FIFO lists; the
//! heap queue has small heaps in 4096 buckets per octave of δ. One and
//! three channels have their own code paths. The result does not depend
//! on any of this: the order of pops is the one defined above.

use super::components::Connectivity;
use crate::error::{fmt_shape, Error, Result};
use crate::sample::Sample;
use ndarray::{Array2, ArrayView2, ArrayView3};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The label of pixels on which regions meet with [`Ties::Boundary`].
pub const SRG_BOUNDARY: u32 = u32::MAX;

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

/// Packed per-pixel state of the padded image. Regions are the compact
/// indices `0..n` (seed labels in increasing order). Unlabelled growable
/// pixels have the top bit set and carry the regions among their labelled
/// neighbours, kept up to date as pixels join: [`NONE`] (no region yet),
/// `UNL | r` (region `r` only) or [`MULTI`] (two or more). Labels never
/// change once set, so this summary is exactly the set the rules consult.
const UNL: u32 = 0x8000_0000;
/// Unlabelled, no labelled neighbour.
const NONE: u32 = u32::MAX;
/// Unlabelled, next to two regions or more.
const MULTI: u32 = u32::MAX - 1;
/// Outside the image (padding ring) or the mask.
const BLOCKED: u32 = UNL - 1;
/// A boundary pixel ([`Ties::Boundary`]).
const BOUND: u32 = UNL - 2;

/// A priority queue of padded pixel indices. Each pixel keeps a `best`
/// word (next to its state): a bound on the smallest key it has queued,
/// 0 when no later push can be popped first ("settled").
trait Ssl {
    /// The `best` word of a pixel with no entry.
    const NO_ENTRY: u32;
    /// Push `q` with priority `delta`, unless `q` already has an entry that
    /// would be popped first.
    fn push(&mut self, delta: f64, q: u32, best: &mut u32);
    /// The next entry.
    fn pop(&mut self) -> Option<u32>;
}

/// Two-level bitmap of the non-empty buckets, with a lower bound on the
/// first non-empty summary word.
struct Occupancy {
    words: Vec<u64>,
    summary: Vec<u64>,
    lo: usize,
}

impl Occupancy {
    fn new(n: usize) -> Self {
        let words = n.div_ceil(64);
        Occupancy {
            words: vec![0; words],
            summary: vec![0; words.div_ceil(64)],
            lo: 0,
        }
    }
    #[inline(always)]
    fn set(&mut self, k: usize) {
        self.words[k / 64] |= 1 << (k % 64);
        self.summary[k / 4096] |= 1 << ((k / 64) % 64);
        self.lo = self.lo.min(k / 4096);
    }
    #[inline(always)]
    fn unset(&mut self, k: usize) {
        let w = &mut self.words[k / 64];
        *w &= !(1 << (k % 64));
        if *w == 0 {
            self.summary[k / 4096] &= !(1 << ((k / 64) % 64));
        }
    }
    /// The lowest non-empty bucket.
    #[inline(always)]
    fn first(&mut self) -> Option<usize> {
        while self.lo < self.summary.len() {
            let s = self.summary[self.lo];
            if s != 0 {
                let wi = self.lo * 64 + s.trailing_zeros() as usize;
                return Some(wi * 64 + self.words[wi].trailing_zeros() as usize);
            }
            self.lo += 1;
        }
        None
    }
}

/// Bucket index of δ (monotone in δ), clamped to the last bucket.
///
/// `⌊δ · scale⌋` through the signed conversion (one instruction on x86-64
/// where the unsigned one takes two): for every `x` it gives the value of
/// `(x as usize).min(n − 1)` — the same floor below 2⁶³, 0 for negative
/// values and NaN, the last bucket above.
#[inline(always)]
fn bucket_of(delta: f64, scale: f64, n: usize) -> usize {
    (((delta * scale) as i64).max(0) as usize).min(n - 1)
}

/// Mantissa bits of δ in the heap queue's bucket index (2^HEAP_BITS
/// buckets per octave of δ).
const HEAP_BITS: u32 = 12;

/// A heap entry: δ bits (δ ≥ 0 orders like its bits), insertion counter,
/// pixel.
type HeapEntry = Reverse<(u64, u64, u32)>;

/// The exact queue: buckets of δ (a monotone map of δ's bits, so bucket
/// order never contradicts δ order), each a binary heap on
/// `(δ, counter)`. Pops follow
/// `(δ, counter)` exactly, as one heap would, with small heaps.
///
/// A pixel's `best` word is the bits of an `f32` not below the smallest δ
/// it has queued (δ rounded up): a push of δ at least that large cannot
/// be popped first and is skipped; others are pushed (at worst an extra
/// entry that is popped after the pixel is decided, and discarded).
struct HeapQueue<'a> {
    heaps: &'a mut [BinaryHeap<HeapEntry>],
    occ: Occupancy,
    /// `δ bits >> (52 − HEAP_BITS)` of the first bucket.
    lo: u64,
    counter: u64,
}

impl Ssl for HeapQueue<'_> {
    const NO_ENTRY: u32 = 0x7f80_0000; // +∞
    #[inline(always)]
    fn push(&mut self, delta: f64, q: u32, best: &mut u32) {
        if delta < f32::from_bits(*best) as f64 {
            let f = delta as f32;
            // The smallest f32 not below δ (δ ≥ 0 and finite).
            *best = f.to_bits() + ((f as f64) < delta) as u32;
            let key = delta.to_bits();
            let k = ((key >> (52 - HEAP_BITS)).saturating_sub(self.lo) as usize).min(self.heaps.len() - 1);
            self.heaps[k].push(Reverse((key, self.counter, q)));
            self.occ.set(k);
            self.counter += 1;
        }
    }
    #[inline(always)]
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

/// No entry (end of a bucket's list).
const NIL: u32 = u32::MAX;

/// The approximate queue: buckets of δ, first in first out within one, as
/// singly linked lists threaded through one flat pool of `(pixel, next)`
/// entries.
///
/// A pixel's `best` word is the smallest bucket it has queued.
///
/// Pops usually take the next entry of the bucket popped last: when no
/// push since went to a lower bucket, that bucket, if not empty, is still
/// the lowest one (every lower bucket was empty), and the bitmap is not
/// searched.
struct BucketQueue {
    head: Vec<u32>,
    tail: Vec<u32>,
    pool: Vec<[u32; 2]>,
    occ: Occupancy,
    scale: f64,
    /// The bucket of the last pop (`head.len()` before the first).
    cur: usize,
    /// The lowest bucket pushed to since the last pop.
    low: usize,
}

impl Ssl for BucketQueue {
    const NO_ENTRY: u32 = u32::MAX;
    #[inline(always)]
    fn push(&mut self, delta: f64, q: u32, best: &mut u32) {
        let k = bucket_of(delta, self.scale, self.head.len());
        if (k as u32) < *best {
            *best = k as u32;
            let id = self.pool.len() as u32;
            self.pool.push([q, NIL]);
            let t = self.tail[k];
            if t == NIL {
                self.head[k] = id;
                self.occ.set(k);
            } else {
                self.pool[t as usize][1] = id;
            }
            self.tail[k] = id;
            self.low = self.low.min(k);
        }
    }
    #[inline(always)]
    fn pop(&mut self) -> Option<u32> {
        let k = if self.low >= self.cur && self.cur < self.head.len() && self.head[self.cur] != NIL {
            self.cur
        } else {
            self.occ.first()?
        };
        self.cur = k;
        self.low = usize::MAX;
        let [q, next] = self.pool[self.head[k] as usize];
        self.head[k] = next;
        if next == NIL {
            self.tail[k] = NIL;
            self.occ.unset(k);
        }
        Some(q)
    }
}

/// The growing state: packed padded state image, region statistics, pixel
/// values, the `N` neighbour offsets; `C` channels (0: `c` at run time).
///
/// Indexing is unchecked in the hot loops. Invariants that make it sound:
/// every index `q` handled is an interior pixel of the padded image (only
/// growable pixels, never the padding ring, are queued), so `q + o` lies in
/// `0..lab.len()` for every offset; `vals` has `lab.len() · c` samples;
/// every region index in `lab` (a value below [`BOUND`]) is below
/// `count.len()`, `sum` has `count.len() · c` entries and `mean` one row
/// more (+∞, read for the non-regions).
struct Grower<'a, T, const N: usize, const C: usize> {
    /// Per padded pixel: the packed state and the queue's `best` word.
    lab: &'a mut [[u32; 2]],
    vals: &'a [T],
    c: usize,
    sum: Vec<f64>,
    count: Vec<f64>,
    mean: Vec<f64>,
    offsets: [isize; N],
}

impl<T: Sample, const N: usize, const C: usize> Grower<'_, T, N, C> {
    #[inline(always)]
    fn channels(&self) -> usize {
        if C > 0 {
            C
        } else {
            self.c
        }
    }

    #[inline(always)]
    fn at(&self, i: usize) -> u32 {
        debug_assert!(i < self.lab.len());
        // SAFETY: see the struct invariants.
        unsafe { self.lab.get_unchecked(i)[0] }
    }

    #[inline(always)]
    fn nb(q: usize, o: isize) -> usize {
        (q as isize + o) as usize
    }

    /// The distance of pixel `q` to row `r` of the mean table before the
    /// final square root (colour): `|g − m|` for one channel, `Σ (g − m)²`
    /// in channel order otherwise. Row `count.len()` is +∞.
    #[inline(always)]
    fn raw(&self, q: usize, r: usize) -> f64 {
        let c = self.channels();
        debug_assert!((q + 1) * c <= self.vals.len() && (r + 1) * c <= self.mean.len());
        // SAFETY: see the struct invariants.
        unsafe {
            if c == 1 {
                (self.vals.get_unchecked(q).to_f64() - self.mean.get_unchecked(r)).abs()
            } else {
                let mut s = 0.0;
                for ch in 0..c {
                    let d =
                        self.vals.get_unchecked(q * c + ch).to_f64() - self.mean.get_unchecked(r * c + ch);
                    s += d * d;
                }
                s
            }
        }
    }

    #[inline(always)]
    fn finish(&self, raw: f64) -> f64 {
        if self.channels() == 1 {
            raw
        } else {
            raw.sqrt()
        }
    }

    /// Distance of pixel `q` to the mean of region `r`.
    #[inline(always)]
    fn dist(&self, q: usize, r: u32) -> f64 {
        self.finish(self.raw(q, r as usize))
    }

    /// δ(q): the minimum over the regions among q's neighbours. Branch
    /// free: non-regions read the +∞ row; the square root is monotone and
    /// correctly rounded, so it is taken once, of the smallest sum.
    #[inline(always)]
    fn delta(&self, q: usize) -> f64 {
        let inf = self.count.len() as u32;
        let mut best = f64::INFINITY;
        for o in self.offsets {
            let l = self.at(Self::nb(q, o)).min(inf);
            let d = self.raw(q, l as usize);
            best = if d < best { d } else { best };
        }
        self.finish(best)
    }

    /// The region of smallest δ among q's neighbours, then smallest index.
    #[inline(always)]
    fn nearest(&self, q: usize) -> u32 {
        // Non-regions read the +∞ row: they can only be chosen before a
        // region is seen, and q has two regions or more around it.
        let inf = self.count.len() as u32;
        let (mut bl, mut bd) = (u32::MAX, f64::INFINITY);
        for o in self.offsets {
            let l = self.at(Self::nb(q, o)).min(inf);
            let d = self.dist(q, l);
            let better = d < bd || (d == bd && l < bl);
            bl = if better { l } else { bl };
            bd = if better { d } else { bd };
        }
        debug_assert!(bl < inf);
        bl
    }

    #[inline(always)]
    fn join(&mut self, q: usize, r: u32) {
        let c = self.channels();
        let ri = r as usize;
        debug_assert!(ri < self.count.len() && (q + 1) * c <= self.vals.len());
        // SAFETY: see the struct invariants.
        unsafe {
            self.lab.get_unchecked_mut(q)[0] = r;
            let n = self.count.get_unchecked_mut(ri);
            *n += 1.0;
            let n = *n;
            for ch in 0..c {
                let s = self.sum.get_unchecked_mut(ri * c + ch);
                *s += self.vals.get_unchecked(q * c + ch).to_f64();
                *self.mean.get_unchecked_mut(ri * c + ch) = *s / n;
            }
        }
    }

    /// Initial summaries of the unlabelled pixels and the first pushes, in
    /// raster order (padded indices increase with raster order).
    fn seed<Q: Ssl>(&mut self, queue: &mut Q) {
        // Only interior pixels are unlabelled (the padding ring is blocked).
        for q in 0..self.lab.len() {
            if self.at(q) < UNL {
                continue;
            }
            let mut s = NONE;
            for o in self.offsets {
                let l = self.at(Self::nb(q, o));
                if l < BOUND {
                    s = if s == NONE || s == (UNL | l) {
                        UNL | l
                    } else {
                        MULTI
                    };
                }
            }
            self.lab[q][0] = s;
            if s != NONE {
                let d = if s == MULTI {
                    self.delta(q)
                } else {
                    self.dist(q, s & !UNL)
                };
                queue.push(d, q as u32, &mut self.lab[q][1]);
            }
        }
    }

    fn run<Q: Ssl>(&mut self, queue: &mut Q, ties: Ties) {
        self.seed(queue);
        while let Some(q) = queue.pop() {
            let q = q as usize;
            let s = self.at(q);
            if s < UNL {
                continue; // decided
            }
            let r = if s != MULTI {
                s & !UNL
            } else if ties == Ties::Boundary {
                self.lab[q][0] = BOUND;
                continue;
            } else {
                self.nearest(q)
            };
            self.join(q, r);
            for o in self.offsets {
                let y = Self::nb(q, o);
                let v = self.at(y);
                if v < UNL {
                    continue;
                }
                let nv = if v == NONE || v == (UNL | r) {
                    UNL | r
                } else {
                    MULTI
                };
                // SAFETY: see the struct invariants.
                let sy = unsafe { self.lab.get_unchecked_mut(y) };
                sy[0] = nv;
                if sy[1] == 0 {
                    continue; // settled: no push could be popped first
                }
                // Only region r around y: δ(y) is its distance to r.
                let d = if nv == MULTI {
                    self.delta(y)
                } else {
                    self.dist(y, r)
                };
                // SAFETY: as above.
                queue.push(d, y as u32, unsafe { &mut self.lab.get_unchecked_mut(y)[1] });
            }
        }
    }
}

/// Region tables: sums, counts and means per compact region.
struct Tables {
    sum: Vec<f64>,
    count: Vec<f64>,
    mean: Vec<f64>,
}

/// Reusable buffers of one thread.
#[derive(Default)]
struct Work {
    lab: Vec<[u32; 2]>,
    pool: Vec<[u32; 2]>,
    heaps: Vec<BinaryHeap<HeapEntry>>,
}

/// Everything [`seeded_region_growing`] hands to the growing loop.
struct Growth<'a, T> {
    vals: &'a [T],
    c: usize,
    params: &'a SrgParams,
    n_buckets: usize,
    full: f64,
}

impl<T: Sample> Growth<'_, T> {
    fn run<const N: usize>(&self, work: &mut Work, t: Tables, offsets: [isize; N]) {
        match self.c {
            1 => self.run_c::<N, 1>(work, t, offsets),
            3 => self.run_c::<N, 3>(work, t, offsets),
            _ => self.run_c::<N, 0>(work, t, offsets),
        }
    }

    fn run_c<const N: usize, const C: usize>(&self, work: &mut Work, t: Tables, offsets: [isize; N]) {
        let Work { lab, pool, heaps } = work;
        let c = self.c;
        let mut g = Grower::<T, N, C> {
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
                // Logarithmic buckets on the bits of δ: 2^HEAP_BITS per
                // octave from full · 2^-24 (below: bucket 0) to twice the
                // largest δ, full · √C.
                let lo = (self.full * 2f64.powi(-24)).to_bits() >> (52 - HEAP_BITS);
                let hi = (self.full * (c as f64).sqrt() * 2.0).to_bits() >> (52 - HEAP_BITS);
                let n = (hi - lo) as usize + 2;
                if heaps.len() < n {
                    heaps.resize_with(n, BinaryHeap::new);
                }
                let mut q = HeapQueue {
                    heaps: &mut heaps[..n],
                    occ: Occupancy::new(n),
                    lo,
                    counter: 0,
                };
                g.run(&mut q, self.params.ties);
            }
            SrgQueue::Bucket => {
                let n = self.n_buckets;
                pool.clear();
                let mut q = BucketQueue {
                    head: vec![NIL; n],
                    tail: vec![NIL; n],
                    pool: std::mem::take(pool),
                    occ: Occupancy::new(n),
                    scale: 255.0 / self.full / self.params.bucket_step,
                    cur: n,
                    low: usize::MAX,
                };
                g.run(&mut q, self.params.ties);
                *pool = q.pool;
            }
        }
    }
}

thread_local! {
    static WORK: std::cell::RefCell<Work> = std::cell::RefCell::new(Work::default());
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
/// [`Error::NonFinite`] for float samples outside `[0, 1]`,
/// [`Error::LabelOverflow`] for images of more than 2³² padded pixels (the
/// bucket queue: 2³² / 9 pixels) or 2³¹ − 2 distinct seed labels.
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
    let pw = w + 2;
    let np = (h + 2) * pw;
    // Padded pixel values, checked on the way (the error, if any, from
    // the shared check).
    let mut vals: Vec<T> = Vec::with_capacity(np * c);
    vals.resize((pw + 1) * c, T::default());
    let mut in_range = true;
    for y in 0..h {
        let row = &s[y * w * c..(y + 1) * w * c];
        if !T::INTEGER {
            in_range &= row.iter().fold(true, |a, v| a & v.in_range());
        }
        vals.extend_from_slice(row);
        vals.resize(vals.len() + 2 * c, T::default());
    }
    vals.resize(np * c, T::default());
    if !in_range {
        crate::color::check_samples(s, "image", true)?;
    }
    let seeds = seeds.as_standard_layout();
    let sd = seeds.as_slice().expect("standard layout");
    let max_seed = sd.iter().copied().max().unwrap_or(0);
    if max_seed == SRG_BOUNDARY {
        return Err(Error::param(
            "seeds",
            format!("label {SRG_BOUNDARY} (u32::MAX) is reserved for boundary pixels"),
        ));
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
        // Entries are u32 pool indices: at most one initial push and one
        // per neighbour join per pixel.
        if (h * w) as u64 * 9 >= u32::MAX as u64 {
            return Err(Error::LabelOverflow(format!(
                "{h} × {w} pixels: the bucket queue holds at most {} entries",
                u32::MAX
            )));
        }
        n as usize + 2
    } else {
        0
    };
    let m = mask.as_ref().map(|m| m.as_slice().expect("standard layout"));
    let growable = |p: usize| m.is_none_or(|m| m[p]);
    // Seed labels inside the mask -> compact regions 0.. in label order.
    let (to_compact, from_compact): (Compact, Vec<u32>) = if (max_seed as usize) <= 2 * h * w + 1024 {
        let mut idx = vec![0u32; max_seed as usize + 1];
        for (p, &l) in sd.iter().enumerate() {
            if l != 0 && growable(p) {
                idx[l as usize] = 1;
            }
        }
        let mut from = Vec::new();
        for (l, v) in idx.iter_mut().enumerate() {
            if *v != 0 {
                *v = from.len() as u32;
                from.push(l as u32);
            }
        }
        (Compact::Dense(idx), from)
    } else {
        let mut seen: Vec<u32> = (0..h * w)
            .filter(|&p| sd[p] != 0 && growable(p))
            .map(|p| sd[p])
            .collect();
        seen.sort_unstable();
        seen.dedup();
        let map = seen.iter().enumerate().map(|(i, &l)| (l, i as u32)).collect();
        (Compact::Sparse(map), seen)
    };
    let n_reg = from_compact.len();
    if n_reg >= BOUND as usize {
        return Err(Error::LabelOverflow(format!("{n_reg} seed labels")));
    }
    let pwi = pw as isize;
    WORK.with(|work| {
        let mut work = work.borrow_mut();
        let lab = &mut work.lab;
        let no_entry = match params.queue {
            SrgQueue::Heap => HeapQueue::NO_ENTRY,
            SrgQueue::Bucket => BucketQueue::NO_ENTRY,
        };
        lab.clear();
        lab.resize(np, [BLOCKED, no_entry]);
        // Region sums over the seed pixels in raster order.
        let mut sum = vec![0.0f64; n_reg * c];
        let mut count = vec![0.0f64; n_reg];
        // Runs of one seed label are summed in registers, in the same
        // order (the same additions); `u32::MAX` is never a seed label.
        let (mut cur, mut ci, mut run) = (u32::MAX, 0usize, 0.0f64);
        let mut acc = [0.0f64; 4];
        let small = c <= acc.len();
        let mut flush = |ci: usize, run: f64, acc: &[f64; 4], sum: &mut [f64]| {
            count[ci] += run;
            if small {
                sum[ci * c..(ci + 1) * c].copy_from_slice(&acc[..c]);
            }
        };
        for y in 0..h {
            let row = &mut lab[(y + 1) * pw + 1..(y + 1) * pw + 1 + w];
            let srow = &sd[y * w..(y + 1) * w];
            let mrow = m.map(|m| &m[y * w..(y + 1) * w]);
            for (x, ([v, _], &l)) in row.iter_mut().zip(srow).enumerate() {
                if mrow.is_some_and(|m| !m[x]) {
                    continue;
                }
                if l == 0 {
                    *v = NONE;
                    continue;
                }
                if l != cur {
                    if cur != u32::MAX {
                        flush(ci, run, &acc, &mut sum);
                    }
                    cur = l;
                    ci = match &to_compact {
                        Compact::Dense(idx) => idx[l as usize],
                        Compact::Sparse(map) => map[&l],
                    } as usize;
                    run = 0.0;
                    if small {
                        acc[..c].copy_from_slice(&sum[ci * c..(ci + 1) * c]);
                    }
                }
                *v = ci as u32;
                run += 1.0;
                let px = &s[(y * w + x) * c..(y * w + x + 1) * c];
                if small {
                    for (a, v) in acc.iter_mut().zip(px) {
                        *a += v.to_f64();
                    }
                } else {
                    for (a, v) in sum[ci * c..(ci + 1) * c].iter_mut().zip(px) {
                        *a += v.to_f64();
                    }
                }
            }
        }
        if cur != u32::MAX {
            flush(ci, run, &acc, &mut sum);
        }
        // Plus a row of +∞ for the non-regions.
        let mean: Vec<f64> = (0..(n_reg + 1) * c)
            .map(|i| {
                if i < n_reg * c {
                    sum[i] / count[i / c]
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        let tables = Tables { sum, count, mean };
        let grow = Growth {
            vals: &vals,
            c,
            params,
            n_buckets,
            full: T::FULL,
        };
        match params.connectivity {
            Connectivity::Four => grow.run(&mut work, tables, [-pwi, -1, 1, pwi]),
            Connectivity::Eight => grow.run(
                &mut work,
                tables,
                [-pwi - 1, -pwi, -pwi + 1, -1, 1, pwi - 1, pwi, pwi + 1],
            ),
        }
        let lab = &work.lab;
        let mut out = vec![0u32; h * w];
        for y in 0..h {
            let row = &lab[(y + 1) * pw + 1..(y + 1) * pw + 1 + w];
            for (o, &[l, _]) in out[y * w..(y + 1) * w].iter_mut().zip(row) {
                *o = if l < BOUND {
                    from_compact[l as usize]
                } else if l == BOUND {
                    SRG_BOUNDARY
                } else {
                    0
                };
            }
        }
        Ok(Array2::from_shape_vec((h, w), out).expect("h × w"))
    })
}

/// Seed label -> compact region index.
enum Compact {
    /// Indexed by label (labels up to about twice the pixel count).
    Dense(Vec<u32>),
    /// Sparse large labels.
    Sparse(std::collections::HashMap<u32, u32>),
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
    fn bucket_index_equals_the_unsigned_conversion() {
        // the former formula, `(x as usize).min(n − 1)`, on every kind of value
        let n = 1770;
        let old = |d: f64, s: f64| ((d * s) as usize).min(n - 1);
        let mut xs = vec![
            0.0,
            -0.0,
            -1.0,
            0.999_999_999,
            1.0,
            1768.999,
            1769.0,
            1769.5,
            1e300,
            2f64.powi(63),
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
        ];
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..10_000 {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            xs.push((s >> 11) as f64 / (1u64 << 53) as f64 * 2.0);
        }
        for scale in [1020.0, 588.9, 1.0] {
            for &x in &xs {
                assert_eq!(bucket_of(x, scale, n), old(x, scale), "{x} · {scale}");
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
