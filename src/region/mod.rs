//! Region kernels: Statistical Region Merging, the region adjacency graph
//! and per-region histograms.
//!
//! Label images are `(rows, cols)` arrays of `u32`; every value `0..R` is a
//! region (there is no background label: exclude pixels with a valid mask
//! instead). Labels may have gaps: a label that does not occur is a region
//! of area 0, with zero statistics and an all-zero histogram.

mod classes;
mod components;
mod graph;
mod histogram;
mod srg;
mod srm;

pub use classes::{pixel_classes, ColorTable};
pub use components::{label, remove_small_holes, remove_small_objects, Components, Connectivity};
pub use graph::{merge_labels, merge_similar, region_graph, MergeCriterion, RegionGraph};
pub use histogram::{code_histograms, color_histograms, HistogramNorm, RegionHistograms};
pub use srg::{seeded_region_growing, SrgParams, SrgQueue, Ties, SRG_BOUNDARY};
pub use srm::{srm, LogDelta, Segmentation, SmallRegions, SrmParams, TieOrder};

use crate::error::{fmt_shape, Error, Result};
use crate::parallel::{map_indices, PIXELS_PER_TASK};
use crate::sample::Sample;
use ndarray::{Array3, ArrayView2, ArrayView3, CowArray, Ix2};

/// A raw pointer that tasks may share to write disjoint ranges.
#[derive(Clone, Copy)]
pub(crate) struct SyncPtr<T>(pub(crate) *mut T);
// SAFETY: only used to write disjoint index ranges from parallel tasks, each
// use documents why its ranges are disjoint.
unsafe impl<T: Send> Send for SyncPtr<T> {}
unsafe impl<T: Send> Sync for SyncPtr<T> {}
impl<T> SyncPtr<T> {
    /// The pointer (a method, so closures capture the whole `Sync` wrapper).
    #[inline(always)]
    pub(crate) fn get(self) -> *mut T {
        self.0
    }
}

/// Pixel indices and labels are `u32`.
pub(crate) fn check_labels_fit(n: usize) -> Result<()> {
    if n > u32::MAX as usize {
        return Err(Error::LabelOverflow(format!(
            "{n} pixels do not fit uint32 pixel indices and labels (at most {})",
            u32::MAX
        )));
    }
    Ok(())
}

/// A validated label image: C-contiguous, non-empty, with its region count.
pub(crate) struct Labels<'a> {
    pub(crate) data: CowArray<'a, u32, Ix2>,
    pub(crate) h: usize,
    pub(crate) w: usize,
    pub(crate) n_regions: usize,
}

impl Labels<'_> {
    pub(crate) fn slice(&self) -> &[u32] {
        self.data.as_slice().expect("standard layout")
    }
}

/// Fewest regions a label image may always declare, whatever its size.
pub const MIN_REGION_LIMIT: usize = 1024;

/// Most regions (largest label + 1, or `n_regions`) a label image of
/// `pixels` pixels may declare: `max(pixels, MIN_REGION_LIMIT)`. A label
/// image cannot hold more distinct regions than pixels, so this only refuses
/// sparse label ids, and it keeps every per-region output (and the memory
/// and time spent on it) proportional to the image, never to a label value.
pub fn max_regions(pixels: usize) -> usize {
    pixels.max(MIN_REGION_LIMIT)
}

/// Check a region count against [`max_regions`].
pub(crate) fn check_region_count(n: usize, pixels: usize, what: &'static str) -> Result<()> {
    let limit = max_regions(pixels);
    if n > limit {
        return Err(Error::LabelOverflow(format!(
            "{what} declares {n} regions, more than the {limit} allowed for {pixels} pixels \
             (max(pixels, {MIN_REGION_LIMIT})); relabel sparse ids compactly, e.g. with \
             numpy.unique(labels, return_inverse=True)"
        )));
    }
    Ok(())
}

/// Validate a label image; `n_regions` (if given) must exceed every label,
/// and the region count must not exceed [`max_regions`].
pub(crate) fn labels_input<'a>(
    labels: &'a ArrayView2<'a, u32>,
    n_regions: Option<usize>,
) -> Result<Labels<'a>> {
    let (h, w) = labels.dim();
    if h == 0 || w == 0 {
        return Err(Error::Empty {
            what: "labels",
            shape: fmt_shape(labels.shape()),
        });
    }
    check_labels_fit(h * w)?;
    let data = labels.as_standard_layout();
    let s = data.as_slice().expect("standard layout");
    let max = map_indices(s.len().div_ceil(4 * PIXELS_PER_TASK), |i| {
        let lo = i * 4 * PIXELS_PER_TASK;
        s[lo..(lo + 4 * PIXELS_PER_TASK).min(s.len())]
            .iter()
            .copied()
            .max()
            .unwrap_or(0)
    })
    .into_iter()
    .max()
    .unwrap_or(0) as usize;
    let n = match n_regions {
        None => max + 1,
        Some(r) if r > max => r,
        Some(r) => {
            return Err(Error::param(
                "n_regions",
                format!("must exceed the largest label {max}, got {r}"),
            ))
        }
    };
    check_region_count(
        n,
        h * w,
        if n_regions.is_some() && n > max + 1 {
            "n_regions"
        } else {
            "the largest label + 1"
        },
    )?;
    Ok(Labels {
        data,
        h,
        w,
        n_regions: n,
    })
}

/// Quantise a float image to `levels` integer levels for [`srm`]:
/// `q = round((v − lo) / (hi − lo) · (levels − 1))`, clipped to
/// `0..levels`. `lo` maps to 0 and `hi` to `levels − 1`, so integer-valued
/// data on `[0, levels − 1]` (an exponential transform to `[0, 255]`, say)
/// is kept exactly.
///
/// # Errors
/// [`Error::Parameter`] unless `lo < hi` are finite and `levels` lies in
/// `2..=65536`; [`Error::NonFinite`] for a NaN or infinite sample;
/// [`Error::Empty`] for an image without pixels.
///
/// # Example
/// ```
/// use ndarray::array;
/// let img = array![[[0.0f32], [127.6], [255.0], [300.0]]];
/// let q = chromaseg::region::quantize(img.view(), 0.0, 255.0, 256).unwrap();
/// assert_eq!(q.iter().copied().collect::<Vec<u16>>(), vec![0, 128, 255, 255]);
/// ```
pub fn quantize<T: Sample>(image: ArrayView3<'_, T>, lo: f64, hi: f64, levels: u32) -> Result<Array3<u16>> {
    if image.is_empty() {
        return Err(Error::Empty {
            what: "image",
            shape: fmt_shape(image.shape()),
        });
    }
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(Error::param(
            "data_range",
            format!("must be finite with low < high, got ({lo}, {hi})"),
        ));
    }
    if !(2..=65536).contains(&levels) {
        return Err(Error::param(
            "levels",
            format!("must lie in 2..=65536, got {levels}"),
        ));
    }
    let src = image.as_standard_layout();
    let s = src.as_slice().expect("standard layout");
    crate::color::check_samples(s, "image", false)?;
    let top = (levels - 1) as f64;
    let scale = top / (hi - lo);
    let mut out = vec![0u16; s.len()];
    crate::parallel::for_each_chunk_mut(&mut out, PIXELS_PER_TASK, |i, d| {
        let base = i * PIXELS_PER_TASK;
        for (k, o) in d.iter_mut().enumerate() {
            let v = ((s[base + k].to_f64() - lo) * scale).clamp(0.0, top);
            *o = (v + 0.5).floor() as u16;
        }
    });
    Ok(Array3::from_shape_vec(image.raw_dim(), out).expect("same number of samples"))
}

thread_local! {
    static INDEX_BUFFER: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Pixels of each region, valid pixels only, in raster order within a
/// region: `index[offset[r]..offset[r + 1]]` lists region `r`'s pixels.
pub(crate) struct PixelLists {
    pub(crate) offset: Vec<usize>,
    pub(crate) index: Vec<u32>,
}

impl Drop for PixelLists {
    /// Hand the index buffer back to the thread for the next call.
    fn drop(&mut self) {
        let index = std::mem::take(&mut self.index);
        INDEX_BUFFER.with(|b| {
            if let Ok(mut b) = b.try_borrow_mut() {
                if b.capacity() < index.capacity() {
                    *b = index;
                }
            }
        });
    }
}

/// Group the (valid) pixels by label with a parallel stable counting sort.
/// The chunking depends on the image and the region count only, never on
/// the thread count.
pub(crate) fn pixel_lists(labels: &Labels<'_>, mask: Option<&[bool]>) -> PixelLists {
    let lab = labels.slice();
    let n = lab.len();
    let r = labels.n_regions;
    // Each chunk keeps an r-entry count array: bound the chunk count so that
    // this stays below ~2 words per pixel.
    let chunks = n
        .div_ceil(2 * PIXELS_PER_TASK)
        .min((2 * n / r.max(1)).max(1))
        .max(1);
    let len = n.div_ceil(chunks);
    let chunks = n.div_ceil(len);
    // Labels come in runs: count and scatter run by run (a per-pixel
    // increment of the same counter is a chain of store-to-load waits).
    let runs = |lo: usize, hi: usize, f: &mut dyn FnMut(usize, usize, u32)| {
        let mut p = lo;
        while p < hi {
            let l = lab[p];
            let mut q = p + 1;
            while q < hi && lab[q] == l {
                q += 1;
            }
            match mask {
                None => f(p, q, l),
                Some(m) => {
                    let mut a = p;
                    while a < q {
                        while a < q && !m[a] {
                            a += 1;
                        }
                        let mut b = a;
                        while b < q && m[b] {
                            b += 1;
                        }
                        if a < b {
                            f(a, b, l);
                        }
                        a = b;
                    }
                }
            }
            p = q;
        }
    };
    let counts: Vec<Vec<u32>> = map_indices(chunks, |k| {
        let mut c = vec![0u32; r];
        runs(k * len, ((k + 1) * len).min(n), &mut |a, b, l| {
            c[l as usize] += (b - a) as u32
        });
        c
    });
    let mut offset = vec![0usize; r + 1];
    let mut starts: Vec<Vec<u32>> = vec![vec![0; r]; chunks];
    let mut acc = 0usize;
    for reg in 0..r {
        offset[reg] = acc;
        for k in 0..chunks {
            starts[k][reg] = acc as u32;
            acc += counts[k][reg] as usize;
        }
    }
    offset[r] = acc;
    drop(counts);
    // A buffer kept by the calling thread: fresh pages cost ~1.4 µs each
    // to fault in on the virtual machines measured (0.4 ms at 640×480).
    let mut index: Vec<u32> = INDEX_BUFFER.with(|b| std::mem::take(&mut *b.borrow_mut()));
    index.clear();
    index.reserve(acc);
    let ip = SyncPtr(index.as_mut_ptr());
    crate::parallel::for_each_index(chunks, |k| {
        let mut next = starts[k].clone();
        runs(k * len, ((k + 1) * len).min(n), &mut |a, b, l| {
            let slot = &mut next[l as usize];
            for (j, p) in (a..b).enumerate() {
                // SAFETY: chunk k owns the slots starts[k][reg]..+counts[k][reg]
                // of every region, all below acc = capacity.
                unsafe { ip.get().add(*slot as usize + j).write(p as u32) };
            }
            *slot += (b - a) as u32;
        });
    });
    // SAFETY: every slot below acc was written exactly once.
    unsafe { index.set_len(acc) };
    PixelLists { offset, index }
}
