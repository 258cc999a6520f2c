//! The growing stage: all candidates grown in one call.

use crate::error::{fmt_shape, Error, Result};
use crate::region::{
    label, remove_small_holes, seeded_region_growing, Connectivity, SrgParams, SrgQueue, Ties,
};
use crate::sample::Sample;
use ndarray::{Array2, ArrayView2, ArrayView3};

/// Parameters of [`grow_candidates`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GrowStage {
    /// Block size `k` of the reduced growing image (1 = full resolution).
    pub scale: usize,
    /// Neighbourhood of the background components and of the growing.
    pub connectivity: Connectivity,
    /// Priority queue of the growing ([`SrgQueue::Bucket`]: δ quantised in
    /// steps of 0.25 on the 8-bit scale).
    pub queue: SrgQueue,
    /// Feature level above which pixels seed the background; `None`: the
    /// complement of the cores seeds it.
    pub background_threshold: Option<u8>,
    /// Holes of at most this many pixels (4-connected background
    /// components) are filled after growing; `None`: no filling.
    pub fill_max: Option<u64>,
}

/// Grow the ranked cores (labels `1..=n`) of the instrument pipeline and
/// fill their holes, as `chromaseg.instrument`'s Python reference does
/// step by step:
///
/// 1. on `k × k` blocks (`k = scale`), the background seeds are the blocks
///    whose pixels all lie in the view and above `background_threshold` on
///    `feature` (or all outside the cores), each connected component of
///    them its own region `n + 1, n + 2, ...` (the background is
///    multi-modal); blocks entirely inside the cores are seeded with the
///    label of their top-left pixel (a fully covered block lies in one
///    core); blocks with at least half of their pixels outside the view are
///    not grown;
/// 2. seeded region growing ([`seeded_region_growing`], ties to the
///    nearest region) of `small` (the reduced growing image, `(⌊M/k⌋,
///    ⌊N/k⌋, C)`) from those seeds;
/// 3. the candidate labels (`<= n`) expanded back to `(M, N)` (the rows
///    and columns past the last full block repeat it), the full-resolution
///    cores kept (`k > 1`), nothing outside the view;
/// 4. with `fill_max`, holes of at most `fill_max` pixels filled (inside
///    the view); a filled pixel takes the label of the nearest labelled
///    pixel to its left in its row (the largest label when there is none,
///    or 1 when only one label exists).
///
/// Without `small` step 1–3 are skipped (the cores are only hole-filled).
///
/// # Errors
/// [`Error::Shape`] when `feature`, `cores`, `view` or `small` disagree in
/// size, [`Error::Parameter`] for `scale == 0` or larger than the frame, and
/// the errors of the growing.
pub fn grow_candidates<T: Sample>(
    small: Option<ArrayView3<'_, T>>,
    feature: ArrayView2<'_, u8>,
    cores: ArrayView2<'_, u32>,
    view: ArrayView2<'_, bool>,
    p: &GrowStage,
) -> Result<Array2<u32>> {
    let (h, w) = cores.dim();
    for (what, dim) in [("feature", feature.dim()), ("view", view.dim())] {
        if dim != (h, w) {
            return Err(Error::Shape {
                what,
                expected: format!("({h}, {w}) to match the cores"),
                got: format!("({}, {})", dim.0, dim.1),
            });
        }
    }
    let k = p.scale;
    if k == 0 {
        return Err(Error::param("grow_scale", "must be >= 1, got 0"));
    }
    let cores = cores.as_standard_layout();
    let c = cores.as_slice().expect("standard layout");
    let view = view.as_standard_layout();
    let v = view.as_slice().expect("standard layout");
    let mut out = match small {
        Some(small) => grow(small, feature, c, v, h, w, p)?,
        None => cores.to_owned(),
    };
    if let Some(max) = p.fill_max {
        fill(&mut out, v, max)?;
    }
    Ok(out)
}

fn grow<T: Sample>(
    small: ArrayView3<'_, T>,
    feature: ArrayView2<'_, u8>,
    c: &[u32],
    v: &[bool],
    h: usize,
    w: usize,
    p: &GrowStage,
) -> Result<Array2<u32>> {
    let k = p.scale;
    let (hb, wb) = (h / k, w / k);
    if hb == 0 || wb == 0 {
        return Err(Error::param(
            "grow_scale",
            format!("{k} is larger than the frame ({h}x{w}): no {k}x{k} block to grow on"),
        ));
    }
    if (small.dim().0, small.dim().1) != (hb, wb) {
        return Err(Error::Shape {
            what: "small",
            expected: format!("({hb}, {wb}, C): the frame reduced by {k}"),
            got: fmt_shape(small.shape()),
        });
    }
    let feature = feature.as_standard_layout();
    let f = feature.as_slice().expect("standard layout");
    let n = c.iter().copied().max().unwrap_or(0);
    let blocks = Blocks { w, k, hb, wb };
    let (bg, full, growable) = blocks.classify(f, c, v, p.background_threshold);
    let bgl = label(bg.view(), p.connectivity)?;
    let mut seeds = Array2::<u32>::zeros((hb, wb));
    {
        let s = seeds.as_slice_mut().expect("standard layout");
        let b = bg.as_slice().expect("standard layout");
        let l = bgl.labels.as_slice().expect("standard layout");
        for bi in 0..hb {
            let row = bi * wb..(bi + 1) * wb;
            // the top-left pixel of each block of this block row
            let corners = c[bi * k * w..].iter().step_by(k);
            let blocks = s[row.clone()]
                .iter_mut()
                .zip(&b[row.clone()])
                .zip(&l[row.clone()])
                .zip(&full[row]);
            for ((((s, &b), &l), &full), &corner) in blocks.zip(corners) {
                // a fully covered block lies in one core
                if full {
                    *s = corner;
                } else if b {
                    *s = l + n;
                }
            }
        }
    }
    let sp = SrgParams {
        connectivity: p.connectivity,
        ties: Ties::Nearest,
        queue: p.queue,
        bucket_step: 0.25,
    };
    let grown = seeded_region_growing(small, seeds.view(), Some(growable.view()), &sp)?;
    let g = grown.as_slice().expect("standard layout");
    Ok(blocks.expand(g, c, v, h, n))
}

/// The block grid of the reduced growing image: `hb × wb` blocks of
/// `k × k` pixels of a frame `w` pixels wide.
struct Blocks {
    w: usize,
    k: usize,
    hb: usize,
    wb: usize,
}

impl Blocks {
    /// Per block: all background (in the view and above the threshold, or
    /// outside the cores), all core, growable (less than half of its pixels
    /// outside the view). One pass over the frame's rows, counts per block.
    fn classify(
        &self,
        f: &[u8],
        c: &[u32],
        v: &[bool],
        threshold: Option<u8>,
    ) -> (Array2<bool>, Vec<bool>, Array2<bool>) {
        let Blocks { w, k, hb, wb } = *self;
        let kk = k * k;
        let half = ((0.5 * kk as f64) - 1e-9).ceil() as usize;
        let (by_feature, t) = match threshold {
            Some(t) => (true, t),
            None => (false, 0),
        };
        let mut bg = Vec::with_capacity(hb * wb);
        let mut full = Vec::with_capacity(hb * wb);
        let mut growable = Vec::with_capacity(hb * wb);
        // per column of a block row: background pixels in the view, core
        // pixels, pixels outside the view
        let ww = wb * k;
        let (mut nb, mut nc, mut no) = (vec![0u32; ww], vec![0u32; ww], vec![0u32; ww]);
        for bi in 0..hb {
            nb.fill(0);
            nc.fill(0);
            no.fill(0);
            for r in bi * k..bi * k + k {
                let span = r * w..r * w + ww;
                let (fr, cr, vr) = (&f[span.clone()], &c[span.clone()], &v[span]);
                if by_feature {
                    for ((n, &fv), &inside) in nb.iter_mut().zip(fr).zip(vr) {
                        *n += u32::from((fv > t) & inside);
                    }
                } else {
                    for ((n, &cv), &inside) in nb.iter_mut().zip(cr).zip(vr) {
                        *n += u32::from((cv == 0) & inside);
                    }
                }
                for (n, &cv) in nc.iter_mut().zip(cr) {
                    *n += u32::from(cv > 0);
                }
                for (n, &inside) in no.iter_mut().zip(vr) {
                    *n += u32::from(!inside);
                }
            }
            if k == 2 {
                // the pipeline's default block: two columns, no inner loop
                let sum = |col: &[u32]| col[0] as usize + col[1] as usize;
                for ((b, c), o) in nb.chunks_exact(2).zip(nc.chunks_exact(2)).zip(no.chunks_exact(2)) {
                    bg.push(sum(b) == kk);
                    full.push(sum(c) == kk);
                    growable.push(sum(o) < half);
                }
            } else {
                let sum = |col: &[u32]| col.iter().map(|&n| n as usize).sum::<usize>();
                for ((b, c), o) in nb.chunks_exact(k).zip(nc.chunks_exact(k)).zip(no.chunks_exact(k)) {
                    bg.push(sum(b) == kk);
                    full.push(sum(c) == kk);
                    growable.push(sum(o) < half);
                }
            }
        }
        let grid = |v| Array2::from_shape_vec((hb, wb), v).expect("hb × wb");
        (grid(bg), full, grid(growable))
    }

    /// The candidate labels (`<= n`) of the grown blocks `g` expanded back
    /// to the `h × w` frame (rows and columns past the last full block
    /// repeat it), the cores kept when `k > 1`, nothing outside the view.
    fn expand(&self, g: &[u32], c: &[u32], v: &[bool], h: usize, n: u32) -> Array2<u32> {
        let Blocks { w, k, hb, wb } = *self;
        let mut out = vec![0u32; h * w];
        // one block row's labels, expanded to a frame row
        let mut row = vec![0u32; w];
        for bi in 0..hb {
            for (e, &lab) in row.chunks_exact_mut(k).zip(&g[bi * wb..(bi + 1) * wb]) {
                e.fill(if lab <= n { lab } else { 0 });
            }
            let last = row[wb * k - 1];
            row[wb * k..].fill(last);
            let end = if bi + 1 == hb { h } else { (bi + 1) * k };
            for r in bi * k..end {
                let span = r * w..(r + 1) * w;
                let pixels = out[span.clone()].iter_mut().zip(&c[span.clone()]).zip(&v[span]);
                if k > 1 {
                    for (((o, &cv), &inside), &lab) in pixels.zip(&row) {
                        // all ones inside the view, 0 outside (branch free)
                        let keep = u32::from(inside).wrapping_neg();
                        *o = keep & if cv > 0 { cv } else { lab };
                    }
                } else {
                    for (((o, _), &inside), &lab) in pixels.zip(&row) {
                        *o = u32::from(inside).wrapping_neg() & lab;
                    }
                }
            }
        }
        Array2::from_shape_vec((h, w), out).expect("h × w")
    }
}

/// Fill the holes of at most `max` pixels of the labelled mask (inside the
/// view) with the label of the nearest labelled pixel to their left.
fn fill(out: &mut Array2<u32>, v: &[bool], max: u64) -> Result<()> {
    let (h, w) = out.dim();
    let mask = out.mapv(|l| l > 0);
    let filled = remove_small_holes(mask.view(), Connectivity::Four, max)?;
    let fl = filled.as_slice().expect("standard layout");
    let o = out.as_slice_mut().expect("standard layout");
    let top = o.iter().copied().max().unwrap_or(0);
    for r in 0..h {
        let span = r * w..(r + 1) * w;
        // most rows have no hole to fill: one branch-free test of the row
        let holes = o[span.clone()]
            .iter()
            .zip(&fl[span.clone()])
            .zip(&v[span])
            .fold(false, |any, ((&lab, &f), &inside)| {
                any | ((lab == 0) & f & inside)
            });
        if !holes {
            continue;
        }
        let mut last = 0u32;
        for col in 0..w {
            let i = r * w + col;
            let lab = o[i];
            if lab > 0 {
                last = lab;
            } else if fl[i] && v[i] {
                o[i] = if top == 1 {
                    1
                } else if last > 0 {
                    last
                } else {
                    top
                };
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{array, Array3};

    fn stage(scale: usize, fill_max: Option<u64>) -> GrowStage {
        GrowStage {
            scale,
            connectivity: Connectivity::Eight,
            queue: SrgQueue::Heap,
            background_threshold: Some(100),
            fill_max,
        }
    }

    #[test]
    fn grows_a_core_over_its_similar_pixels() {
        // one row: a core at the left, similar values, then a bright background
        let vals = [10u8, 11, 12, 11, 200, 201];
        let small = Array3::from_shape_fn((1, 6, 1), |(_, j, _)| vals[j]);
        let feat = array![[10u8, 11, 12, 11, 200, 201]];
        let cores = array![[1u32, 0, 0, 0, 0, 0]];
        let view = Array2::from_elem((1, 6), true);
        let out = grow_candidates(
            Some(small.view()),
            feat.view(),
            cores.view(),
            view.view(),
            &stage(1, None),
        )
        .unwrap();
        assert_eq!(out, array![[1u32, 1, 1, 1, 0, 0]]);
    }

    #[test]
    fn fills_holes_with_the_label_on_their_left() {
        let cores = array![[1u32, 1, 1, 2, 2], [1, 0, 1, 2, 2], [1, 1, 1, 2, 2]];
        let feat = Array2::<u8>::zeros((3, 5));
        let view = Array2::from_elem((3, 5), true);
        let out = grow_candidates(
            None::<ArrayView3<'_, u8>>,
            feat.view(),
            cores.view(),
            view.view(),
            &stage(1, Some(1)),
        )
        .unwrap();
        assert_eq!(out[[1, 1]], 1);
    }

    #[test]
    fn rejects_mismatched_shapes() {
        let cores = Array2::<u32>::zeros((4, 4));
        let feat = Array2::<u8>::zeros((4, 5));
        let view = Array2::from_elem((4, 4), true);
        let e = grow_candidates(
            None::<ArrayView3<'_, u8>>,
            feat.view(),
            cores.view(),
            view.view(),
            &stage(1, None),
        );
        assert!(matches!(e, Err(Error::Shape { .. })));
    }
}
