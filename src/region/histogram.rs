//! Per-region histograms: a joint colour histogram with `l` levels per
//! channel, and per-channel histograms of integer code images (texture
//! codes), as `(regions, bins)` `f32` matrices.
//!
//! Both group the valid pixels by region with a counting sort (O(n + R)),
//! then fill each region's row in parallel, touching only the bins that
//! occur: the cost is linear in the pixels, not in `regions × bins`.

use super::{labels_input, pixel_lists, SyncPtr};
use crate::error::{fmt_shape, Error, Result};
use crate::parallel::PIXELS_PER_TASK;
use crate::sample::Sample;
use ndarray::{Array2, ArrayView2, ArrayView3};

/// How histogram rows are scaled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HistogramNorm {
    /// Divide each row by its number of valid pixels, so that it sums to 1
    /// (for code histograms of `K` channels, each channel's block sums to
    /// `1/K`). Rows of regions without valid pixels stay zero.
    pub normalize: bool,
    /// Take the square root of every bin after normalising: rows become
    /// unit vectors and the Bhattacharyya coefficient of two regions is the
    /// dot product of their rows (sheet I.1; for `K` blocks, the mean of
    /// the per-block coefficients).
    pub sqrt: bool,
}

impl Default for HistogramNorm {
    fn default() -> Self {
        HistogramNorm {
            normalize: true,
            sqrt: false,
        }
    }
}

/// Per-region histograms and the number of valid pixels of each region.
#[derive(Clone, Debug, PartialEq)]
pub struct RegionHistograms {
    /// `(regions, bins)` histogram rows.
    pub hist: Array2<f32>,
    /// Valid pixels per region (0 flags a region without a histogram).
    pub counts: Vec<u64>,
}

/// An integer code sample (texture code images).
pub trait Code: Copy + Send + Sync + 'static {
    /// The code as an index.
    fn code(self) -> usize;
}
impl Code for u8 {
    #[inline(always)]
    fn code(self) -> usize {
        self as usize
    }
}
impl Code for u16 {
    #[inline(always)]
    fn code(self) -> usize {
        self as usize
    }
}
impl Code for u32 {
    #[inline(always)]
    fn code(self) -> usize {
        self as usize
    }
}

/// Largest number of bins per row.
const MAX_BINS: usize = 1 << 24;

/// Most cells (regions × bins) of one histogram table: 2²⁷, 512 MiB of
/// `f32`, so that the output stays bounded whatever the region count and
/// bin count asked for.
pub const MAX_CELLS: usize = 1 << 27;

fn check_cells(regions: usize, bins: usize) -> Result<()> {
    if regions.saturating_mul(bins) > MAX_CELLS {
        return Err(Error::param(
            "levels",
            format!(
                "{regions} regions × {bins} bins = {} histogram cells exceed the limit of 2^27 \
                 (fewer bins or fewer regions)",
                regions.saturating_mul(bins)
            ),
        ));
    }
    Ok(())
}

/// A zeroed `f32` buffer obtained from the allocator's zeroed pages (no
/// writes for bins that stay zero), or an error when it cannot be had.
fn zeroed(len: usize) -> Result<Vec<f32>> {
    if len == 0 {
        return Ok(Vec::new());
    }
    let layout = std::alloc::Layout::array::<f32>(len)
        .map_err(|_| Error::Unsupported(format!("a histogram matrix of {len} bins is too large")))?;
    // SAFETY: layout has non-zero size; the pointer is checked for null and
    // handed to a Vec with the same layout (f32 has no invalid bit patterns,
    // so zeroed memory is initialised).
    unsafe {
        let ptr = std::alloc::alloc_zeroed(layout) as *mut f32;
        if ptr.is_null() {
            return Err(Error::Unsupported(format!(
                "cannot allocate a histogram matrix of {len} float32 bins ({} MiB)",
                (len * 4) >> 20
            )));
        }
        Ok(Vec::from_raw_parts(ptr, len, len))
    }
}

/// Fill the rows: `bins_of(p)` lists the bins pixel `p` contributes to
/// (`per_pixel` of them).
fn fill<F, I>(
    labels: &super::Labels<'_>,
    mask: Option<&[bool]>,
    n_bins: usize,
    per_pixel: usize,
    norm: HistogramNorm,
    bins_of: F,
) -> Result<RegionHistograms>
where
    F: Fn(usize) -> I + Sync,
    I: IntoIterator<Item = usize>,
{
    let r = labels.n_regions;
    let len = r
        .checked_mul(n_bins)
        .ok_or_else(|| Error::Unsupported(format!("{r} regions × {n_bins} bins overflow")))?;
    let n = labels.h * labels.w;
    if len <= DENSE_LIMIT && (n * per_pixel) as u64 <= u32::MAX as u64 {
        return fill_dense(labels, mask, n_bins, per_pixel, norm, bins_of);
    }
    let lists = pixel_lists(labels, mask);
    let mut out = zeroed(len)?;
    // Tasks: runs of consecutive small regions with about PIECE pixels in
    // all, filled straight into their rows; and pieces of PIECE pixels of
    // the large regions, counted into private integer histograms that are
    // summed afterwards (integer counts: the order of the sums does not
    // matter, so the result does not depend on the thread count).
    const PIECE: usize = PIXELS_PER_TASK;
    let piece = (PIECE / per_pixel.max(1)).max(1);
    enum Task {
        Small(usize, usize),
        Piece(usize, usize, usize),
    }
    let mut tasks: Vec<Task> = Vec::new();
    let mut start = 0usize;
    let mut acc = 0usize;
    for reg in 0..r {
        let (lo, hi) = (lists.offset[reg], lists.offset[reg + 1]);
        if hi - lo > piece {
            if start < reg {
                tasks.push(Task::Small(start, reg));
            }
            let mut p = lo;
            while p < hi {
                tasks.push(Task::Piece(reg, p, (p + piece).min(hi)));
                p += piece;
            }
            start = reg + 1;
            acc = 0;
            continue;
        }
        acc += hi - lo;
        if acc >= piece {
            tasks.push(Task::Small(start, reg + 1));
            start = reg + 1;
            acc = 0;
        }
    }
    if start < r {
        tasks.push(Task::Small(start, r));
    }
    let scale_of = |reg: usize| -> f64 {
        let total = ((lists.offset[reg + 1] - lists.offset[reg]) * per_pixel) as f64;
        if norm.normalize {
            1.0 / total
        } else {
            1.0
        }
    };
    let finish = |count: f64, scale: f64| -> f32 {
        let v = count * scale;
        (if norm.sqrt { v.sqrt() } else { v }) as f32
    };
    let op = SyncPtr(out.as_mut_ptr());
    let partials: Vec<Option<(usize, Vec<u32>)>> =
        crate::parallel::map_indices(tasks.len(), |t| match tasks[t] {
            Task::Piece(reg, lo, hi) => {
                // Two interleaved histograms halve the store-to-load chains of
                // runs of equal bins (flat areas).
                let mut h = vec![0u32; 2 * n_bins];
                let (h0, h1) = h.split_at_mut(n_bins);
                let px = &lists.index[lo..hi];
                let mut pairs = px.chunks_exact(2);
                for pp in &mut pairs {
                    bins_of(pp[0] as usize).into_iter().for_each(|b| h0[b] += 1);
                    bins_of(pp[1] as usize).into_iter().for_each(|b| h1[b] += 1);
                }
                for &p in pairs.remainder() {
                    bins_of(p as usize).into_iter().for_each(|b| h0[b] += 1);
                }
                for (a, b) in h0.iter_mut().zip(h1.iter()) {
                    *a += b;
                }
                h.truncate(n_bins);
                Some((reg, h))
            }
            Task::Small(r0, r1) => {
                for reg in r0..r1 {
                    let px = &lists.index[lists.offset[reg]..lists.offset[reg + 1]];
                    if px.is_empty() {
                        continue;
                    }
                    // SAFETY: row `reg` belongs to this task alone (tasks cover
                    // disjoint regions) and lies inside the r × n_bins buffer.
                    let row = unsafe { std::slice::from_raw_parts_mut(op.get().add(reg * n_bins), n_bins) };
                    let scale = scale_of(reg);
                    // Counts (below 2^24 here, exact in f32) are kept negative
                    // until finished, so the second walk converts each touched
                    // bin exactly once.
                    for &p in px {
                        bins_of(p as usize).into_iter().for_each(|b| row[b] -= 1.0);
                    }
                    for &p in px {
                        for b in bins_of(p as usize) {
                            if row[b] < 0.0 {
                                row[b] = finish(-(row[b] as f64), scale);
                            }
                        }
                    }
                }
                None
            }
        });
    // Sum the pieces of each large region (they come in region order).
    let mut it = partials.into_iter().flatten().peekable();
    while let Some((reg, mut h)) = it.next() {
        while let Some((_, more)) = it.next_if(|(r2, _)| *r2 == reg) {
            for (a, b) in h.iter_mut().zip(&more) {
                *a += b;
            }
        }
        let scale = scale_of(reg);
        let row = &mut out[reg * n_bins..(reg + 1) * n_bins];
        for (o, &c) in row.iter_mut().zip(&h) {
            if c > 0 {
                *o = finish(c as f64, scale);
            }
        }
    }
    let counts = (0..r)
        .map(|reg| (lists.offset[reg + 1] - lists.offset[reg]) as u64)
        .collect();
    Ok(RegionHistograms {
        hist: Array2::from_shape_vec((r, n_bins), out).expect("r × n_bins"),
        counts,
    })
}

/// Matrices up to this many bins are filled densely (see [`fill_dense`]).
const DENSE_LIMIT: usize = 1 << 22;

thread_local! {
    static DENSE_SCRATCH: std::cell::RefCell<Vec<Vec<f32>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The dense path, for matrices of at most [`DENSE_LIMIT`] bins: chunks of
/// rows are counted straight into a full matrix of `u32` counts (held in
/// the output's memory for the first thread, in reused per-thread scratch
/// matrices for the others), then the matrices are summed and each count
/// is scaled into an `f32` in place. Integer counts are exact, so the
/// result does not depend on which thread counted which rows.
fn fill_dense<F, I>(
    labels: &super::Labels<'_>,
    mask: Option<&[bool]>,
    n_bins: usize,
    per_pixel: usize,
    norm: HistogramNorm,
    bins_of: F,
) -> Result<RegionHistograms>
where
    F: Fn(usize) -> I + Sync,
    I: IntoIterator<Item = usize>,
{
    let (r, h, w) = (labels.n_regions, labels.h, labels.w);
    let lab = labels.slice();
    let len = r * n_bins;
    let slots_n = crate::parallel::current_threads().clamp(1, 8);
    let mut out = zeroed(len)?;
    let mut scratch: Vec<Vec<f32>> = DENSE_SCRATCH.with(|s| std::mem::take(&mut *s.borrow_mut()));
    scratch.truncate(slots_n - 1);
    while scratch.len() < slots_n - 1 {
        scratch.push(Vec::new());
    }
    // Matrices are handed out to whichever thread takes the next chunk of
    // rows (at most one per running thread); a scratch matrix is cleared by
    // the first thread that takes it, and skipped if no thread did.
    struct Slot<'m> {
        mat: &'m mut [f32],
        cnt: Vec<u32>,
        used: bool,
        scratch: bool,
    }
    let mut slots: Vec<std::sync::Mutex<Slot<'_>>> = Vec::with_capacity(slots_n);
    slots.push(std::sync::Mutex::new(Slot {
        mat: &mut out[..],
        cnt: vec![0; r],
        used: true,
        scratch: false,
    }));
    for m in scratch.iter_mut() {
        m.resize(len, 0.0);
        slots.push(std::sync::Mutex::new(Slot {
            mat: &mut m[..],
            cnt: Vec::new(),
            used: false,
            scratch: true,
        }));
    }
    // Free slots, the output's on top so a lone caller never needs scratch.
    let free: std::sync::Mutex<Vec<usize>> = std::sync::Mutex::new((0..slots_n).rev().collect());
    let rows = crate::parallel::rows_per_task(w);
    crate::parallel::for_each_index(h.div_ceil(rows), |t| {
        let k = free
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .pop()
            .expect("one slot per running thread");
        {
            let mut slot = slots[k].lock().unwrap_or_else(|e| e.into_inner());
            let slot = &mut *slot;
            if !slot.used {
                slot.mat.fill(0.0);
                slot.cnt = vec![0; r];
                slot.used = true;
            }
            let (lo, hi) = (t * rows * w, ((t + 1) * rows).min(h) * w);
            // Counted as u32 in the matrix's memory (converted to f32 in
            // the finish pass): an integer add shortens the chain of
            // increments of one bin in flat areas. Labels are taken run by
            // run.
            // SAFETY: f32 and u32 have the same size and alignment and
            // every bit pattern is valid for both; zeros are zeros.
            let mat: &mut [u32] =
                unsafe { std::slice::from_raw_parts_mut(slot.mat.as_mut_ptr() as *mut u32, slot.mat.len()) };
            let mut p = lo;
            while p < hi {
                let l = lab[p] as usize;
                let mut q = p + 1;
                while q < hi && lab[q] as usize == l {
                    q += 1;
                }
                let row = &mut mat[l * n_bins..(l + 1) * n_bins];
                let mut n = 0u32;
                for x in p..q {
                    if mask.is_some_and(|m| !m[x]) {
                        continue;
                    }
                    n += 1;
                    for b in bins_of(x) {
                        row[b] += 1;
                    }
                }
                slot.cnt[l] += n;
                p = q;
            }
        }
        free.lock().unwrap_or_else(|e| e.into_inner()).push(k);
    });
    let mut total = vec![0u64; r];
    let mut used_scratch = Vec::new();
    for (k, m) in slots.into_iter().enumerate() {
        let slot = m.into_inner().unwrap_or_else(|e| e.into_inner());
        if slot.used {
            for (t, &v) in total.iter_mut().zip(&slot.cnt) {
                *t += v as u64;
            }
            if slot.scratch {
                used_scratch.push(k - 1);
            }
        }
    }
    let used: Vec<&[f32]> = used_scratch.iter().map(|&i| &scratch[i][..]).collect();
    let scratch_ref = &used;
    let total_ref = &total;
    crate::parallel::for_each_chunk_mut(&mut out, n_bins * (PIXELS_PER_TASK / n_bins).max(1), |i, d| {
        let per = (PIXELS_PER_TASK / n_bins).max(1);
        for (j, row) in d.chunks_mut(n_bins).enumerate() {
            let reg = i * per + j;
            let off = reg * n_bins;
            // SAFETY: as in the counting pass, the buffers hold u32 counts.
            let row: &mut [u32] =
                unsafe { std::slice::from_raw_parts_mut(row.as_mut_ptr() as *mut u32, n_bins) };
            for m in scratch_ref {
                let m: &[u32] =
                    unsafe { std::slice::from_raw_parts(m[off..].as_ptr() as *const u32, n_bins) };
                for (a, b) in row.iter_mut().zip(m) {
                    *a += b;
                }
            }
            let t = total_ref[reg] as f64 * per_pixel as f64;
            if t == 0.0 {
                continue;
            }
            // As `finish` in the other path: f64, so both paths agree.
            let scale = if norm.normalize { 1.0 / t } else { 1.0 };
            for v in row.iter_mut().filter(|v| **v != 0) {
                let x = *v as f64 * scale;
                *v = (if norm.sqrt { x.sqrt() } else { x } as f32).to_bits();
            }
        }
    });
    DENSE_SCRATCH.with(|s| *s.borrow_mut() = scratch);
    Ok(RegionHistograms {
        hist: Array2::from_shape_vec((r, n_bins), out).expect("r × n_bins"),
        counts: total,
    })
}

fn check_image_shape(what: &'static str, got: &[usize], h: usize, w: usize) -> Result<()> {
    if got[0] != h || got[1] != w || got[2] == 0 {
        return Err(Error::Shape {
            what,
            expected: format!("({h}, {w}, K) with K ≥ 1, to match the labels"),
            got: fmt_shape(got),
        });
    }
    Ok(())
}

/// Joint colour histogram of every region: `levels` bins per channel,
/// `levels^C` bins in all, channel 0 most significant (bin
/// `(b₀·l + b₁)·l + b₂` for RGB, as numpy's `ravel_multi_index`).
///
/// A sample's bin is `⌊v·l / 2^bits⌋` for `u8` / `u16` and
/// `min(⌊v·l⌋, l − 1)` for floats in `[0, 1]`.
///
/// # Arguments
/// * `labels` — `(rows, cols)` region labels; there are `n_regions`
///   regions (default: the largest label + 1).
/// * `image` — `(rows, cols, C)` samples.
/// * `levels` — bins per channel, `levels^C ≤ 2²⁴`.
/// * `mask` — optional valid pixels; others are not counted.
///
/// # Errors
/// [`Error::Shape`] when the arrays disagree, [`Error::Parameter`] for
/// `levels < 1`, too many bins or a too small `n_regions`,
/// [`Error::OutOfRange`] / [`Error::NonFinite`] for float samples outside
/// `[0, 1]`.
///
/// # Example
/// ```
/// use ndarray::array;
/// use chromaseg::region::{color_histograms, HistogramNorm};
/// let labels = array![[0u32, 0, 1]];
/// let img = array![[[0u8, 0, 0], [255, 0, 0], [255, 255, 255]]];
/// let h = color_histograms(labels.view(), img.view(), 2, None, None, HistogramNorm::default()).unwrap();
/// assert_eq!(h.hist.shape(), &[2, 8]);
/// assert_eq!(h.hist.row(0).to_vec(), vec![0.5, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0]);
/// assert_eq!(h.hist[[1, 7]], 1.0);
/// ```
pub fn color_histograms<T: Sample>(
    labels: ArrayView2<'_, u32>,
    image: ArrayView3<'_, T>,
    levels: usize,
    mask: Option<ArrayView2<'_, bool>>,
    n_regions: Option<usize>,
    norm: HistogramNorm,
) -> Result<RegionHistograms> {
    let lab = labels_input(&labels, n_regions)?;
    check_image_shape("image", image.shape(), lab.h, lab.w)?;
    let c = image.dim().2;
    if levels == 0 {
        return Err(Error::param("levels", "must be at least 1"));
    }
    let n_bins = (0..c)
        .try_fold(1usize, |acc, _| {
            acc.checked_mul(levels).filter(|&b| b <= MAX_BINS)
        })
        .ok_or_else(|| {
            Error::param(
                "levels",
                format!("levels^channels = {levels}^{c} exceeds 2^24 bins"),
            )
        })?;
    check_cells(lab.n_regions, n_bins)?;
    let img = image.as_standard_layout();
    let s = img.as_slice().expect("standard layout");
    crate::color::check_samples(s, "image", true)?;
    let m = crate::color::mask_shaped(mask.as_ref(), lab.h, lab.w, "the labels")?;
    let ms = m.as_ref().map(|m| m.as_slice().expect("standard layout"));
    let bin = |v: T| -> usize {
        if T::INTEGER {
            v.index() * levels / (T::FULL as usize + 1)
        } else {
            ((v.to_f64() * levels as f64) as usize).min(levels - 1)
        }
    };
    match c {
        3 if T::INTEGER && T::FULL == 255.0 => {
            // 8-bit RGB: each channel's share of the joint bin from a table.
            let lut: Vec<[u32; 3]> = (0..256u32)
                .map(|v| {
                    let b = (v as usize * levels / 256) as u32;
                    [b * (levels * levels) as u32, b * levels as u32, b]
                })
                .collect();
            fill(&lab, ms, n_bins, 1, norm, |p| {
                let q = &s[3 * p..3 * p + 3];
                [(lut[q[0].index()][0] + lut[q[1].index()][1] + lut[q[2].index()][2]) as usize]
            })
        }
        3 => fill(&lab, ms, n_bins, 1, norm, |p| {
            let q = &s[3 * p..3 * p + 3];
            [(bin(q[0]) * levels + bin(q[1])) * levels + bin(q[2])]
        }),
        _ => fill(&lab, ms, n_bins, 1, norm, |p| {
            let mut b = 0;
            for &v in &s[c * p..c * p + c] {
                b = b * levels + bin(v);
            }
            [b]
        }),
    }
}

/// Per-channel histograms of an integer code image (e.g. LBP codes of each
/// colour channel): channel `k`'s counts fill columns `k·n_bins ..
/// (k+1)·n_bins` of each region's row.
///
/// # Arguments
/// * `labels` — `(rows, cols)` region labels; `n_regions` as in
///   [`color_histograms`].
/// * `codes` — `(rows, cols, K)` codes, each below `n_bins`.
/// * `n_bins` — bins per channel.
/// * `mask` — optional valid pixels (e.g. codes defined away from the
///   border only).
///
/// # Errors
/// [`Error::Shape`] when the arrays disagree, [`Error::Parameter`] for a
/// code `≥ n_bins`, `n_bins = 0`, `K · n_bins > 2²⁴` or a too small
/// `n_regions`.
///
/// # Example
/// ```
/// use ndarray::array;
/// use chromaseg::region::{code_histograms, HistogramNorm};
/// let labels = array![[0u32, 0, 0, 1]];
/// let codes = array![[[1u8], [1], [3], [0]]];
/// let norm = HistogramNorm { normalize: false, sqrt: false };
/// let h = code_histograms(labels.view(), codes.view(), 4, None, None, norm).unwrap();
/// assert_eq!(h.hist.row(0).to_vec(), vec![0.0, 2.0, 0.0, 1.0]);
/// assert_eq!(h.hist.row(1).to_vec(), vec![1.0, 0.0, 0.0, 0.0]);
/// ```
pub fn code_histograms<C: Code>(
    labels: ArrayView2<'_, u32>,
    codes: ArrayView3<'_, C>,
    n_bins: usize,
    mask: Option<ArrayView2<'_, bool>>,
    n_regions: Option<usize>,
    norm: HistogramNorm,
) -> Result<RegionHistograms> {
    let lab = labels_input(&labels, n_regions)?;
    check_image_shape("codes", codes.shape(), lab.h, lab.w)?;
    let k = codes.dim().2;
    if n_bins == 0 || k.saturating_mul(n_bins) > MAX_BINS {
        return Err(Error::param(
            "n_bins",
            format!("must be ≥ 1 with channels × n_bins ≤ 2^24, got {n_bins} for {k} channel(s)"),
        ));
    }
    check_cells(lab.n_regions, k * n_bins)?;
    let cd = codes.as_standard_layout();
    let s = cd.as_slice().expect("standard layout");
    if let Some(i) = crate::parallel::position_first(s, |v| v.code() >= n_bins) {
        return Err(Error::param(
            "n_bins",
            format!(
                "every code must be below n_bins = {n_bins}; found {} at flat index {i}",
                s[i].code()
            ),
        ));
    }
    let m = crate::color::mask_shaped(mask.as_ref(), lab.h, lab.w, "the labels")?;
    let ms = m.as_ref().map(|m| m.as_slice().expect("standard layout"));
    fill(&lab, ms, k * n_bins, k, norm, |p| {
        s[k * p..k * p + k]
            .iter()
            .enumerate()
            .map(move |(j, &v)| j * n_bins + v.code())
    })
}
