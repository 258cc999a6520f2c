//! The candidates stage: the grey components at one threshold and their
//! statistics.

use crate::error::{Error, Result};
use crate::filter::{binary_dilation, binary_erosion, Footprint, MorphParams};
use crate::region::{label, region_graph, remove_small_holes, remove_small_objects, Connectivity};
use crate::sample::Sample;
use ndarray::{s, Array2, Array3, ArrayView2, ArrayView3, Zip};

/// Parameters of [`level_candidates`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelParams {
    /// The feature level: pixels at or below it are grey.
    pub threshold: u8,
    /// Minor-region removal: components and holes with fewer pixels are
    /// removed / filled (0: none).
    pub min_region: u64,
    /// Neighbourhood of the components.
    pub connectivity: Connectivity,
    /// Compute each region's elongation.
    pub elongation: bool,
    /// Compute each region's contour contrast (needs the frame).
    pub contrast: bool,
}

/// The grey components at one threshold and their statistics; every
/// per-region vector has `n + 1` entries (entry 0: the background inside
/// the view, whose values the pipeline does not use).
#[derive(Clone, Debug, PartialEq)]
pub struct LevelCandidates {
    /// Components `1..=n` in raster order of their first pixel, 0 elsewhere.
    pub labels: Array2<u32>,
    /// Number of components `n`.
    pub n: usize,
    /// The border ratio ρ = border / perimeter (0 for the background and
    /// for regions without perimeter).
    pub rho: Vec<f64>,
    /// Contour sides on the image border or next to a pixel outside the view.
    pub border: Vec<u64>,
    /// Contour sides (pixel sides facing anything else).
    pub perimeter: Vec<u64>,
    /// Pixels per region.
    pub area: Vec<u64>,
    /// `√(λ₁/λ₂)` of the covariance of each region's pixel coordinates (1
    /// for regions of fewer than 2 pixels); empty unless requested.
    pub elongation: Vec<f64>,
    /// Mean Di Zenzo magnitude (8-bit scale) on each region's inner
    /// contour, the image border and the view's edge excluded; empty unless
    /// requested.
    pub contrast: Vec<f64>,
}

/// The instrument pipeline's candidates at one level, in one call:
///
/// 1. grey pixels: `(feature ≤ threshold or high) and view`;
/// 2. minor-region removal: components (of `connectivity`) and holes
///    (4-connected, border-touching background included, as
///    [`remove_small_holes`]) of fewer than `min_region` pixels removed /
///    filled, then the view applied again;
/// 3. components ([`label`]);
/// 4. per component: area, perimeter and border sides (the outside of the
///    view counts as border: its shared boundary is added) and ρ, from
///    [`region_graph`];
/// 5. optionally the elongation (the [`region_graph`] variances of the
///    coordinates `(row, col, row + col)` as `f32`: `cov = (var(r + c) −
///    var(r) − var(c)) / 2`, eigenvalues of the 2 × 2 covariance) and the
///    contour contrast (inner contour = region pixels with a 4-neighbour
///    outside it, minus the image's outer ring and, when the view is not
///    the whole frame, minus the outside of the view dilated by 2 (square);
///    mean of the Di Zenzo magnitude there, times 255 / full scale, summed
///    in raster order).
///
/// # Errors
/// [`Error::Shape`] for inputs of different sizes, [`Error::Parameter`]
/// when the contrast is requested without a frame, and the kernels' errors.
pub fn level_candidates<T: Sample>(
    feature: ArrayView2<'_, u8>,
    high: ArrayView2<'_, bool>,
    view: ArrayView2<'_, bool>,
    image: Option<ArrayView3<'_, T>>,
    p: &LevelParams,
) -> Result<LevelCandidates> {
    let (h, w) = feature.dim();
    for (what, dim) in [("high", high.dim()), ("view", view.dim())] {
        if dim != (h, w) {
            return Err(Error::Shape {
                what,
                expected: format!("({h}, {w}) to match the feature"),
                got: format!("({}, {})", dim.0, dim.1),
            });
        }
    }
    if let Some(img) = &image {
        if (img.dim().0, img.dim().1) != (h, w) {
            return Err(Error::Shape {
                what: "image",
                expected: format!("({h}, {w}, 3) to match the feature"),
                got: format!("{:?}", img.dim()),
            });
        }
    }
    if p.contrast && image.is_none() {
        return Err(Error::param("image", "the contour contrast needs the frame"));
    }
    let t = p.threshold;
    let mut grey = Array2::<bool>::from_elem((h, w), false);
    Zip::from(&mut grey)
        .and(&feature)
        .and(&high)
        .and(&view)
        .for_each(|g, &f, &hi, &v| *g = (f <= t || hi) && v);
    if p.min_region > 0 {
        let g = remove_small_objects(grey.view(), p.connectivity, p.min_region - 1)?;
        grey = remove_small_holes(g.view(), Connectivity::Four, p.min_region - 1)?;
        grey.zip_mut_with(&view, |g, &v| *g &= v);
    }
    let comp = label(grey.view(), p.connectivity)?;
    let n = comp.n;
    let labels = comp.labels;
    let outside = view.iter().any(|&v| !v);
    let (mut border, perimeter, area) = if outside {
        let out_label = n as u32 + 1;
        let mut lab2 = Array2::<u32>::zeros((h, w));
        Zip::from(&mut lab2)
            .and(&labels)
            .and(&view)
            .for_each(|o, &l, &v| *o = if v { l } else { out_label });
        let g = region_graph::<u8>(lab2.view(), None, Some(n + 2))?;
        let mut border = g.border_length[..=n].to_vec();
        for (e, &len) in g.edges.iter().zip(&g.edge_length) {
            if e[1] == out_label {
                border[e[0] as usize] += len;
            }
        }
        (border, g.perimeter[..=n].to_vec(), g.area[..=n].to_vec())
    } else {
        let g = region_graph::<u8>(labels.view(), None, Some(n + 1))?;
        (g.border_length, g.perimeter, g.area)
    };
    border.truncate(n + 1);
    let mut rho: Vec<f64> = (0..=n)
        .map(|i| {
            if perimeter[i] > 0 {
                border[i] as f64 / perimeter[i] as f64
            } else {
                0.0
            }
        })
        .collect();
    rho[0] = 0.0;
    let elongation = if p.elongation {
        elongation(&labels, n)?
    } else {
        Vec::new()
    };
    let contrast = match (&image, p.contrast) {
        (Some(img), true) => contrast(img.view(), &labels, n, view, outside)?,
        _ => Vec::new(),
    };
    Ok(LevelCandidates {
        labels,
        n,
        rho,
        border,
        perimeter,
        area,
        elongation,
        contrast,
    })
}

fn elongation(labels: &Array2<u32>, n: usize) -> Result<Vec<f64>> {
    let (h, w) = labels.dim();
    let mut coords = Array3::<f32>::zeros((h, w, 3));
    for (r, mut row) in coords.outer_iter_mut().enumerate() {
        for (c, mut px) in row.outer_iter_mut().enumerate() {
            px[0] = r as f32;
            px[1] = c as f32;
            px[2] = r as f32 + c as f32;
        }
    }
    let g = region_graph(labels.view(), Some(coords.view()), Some(n + 1))?;
    Ok((0..=n)
        .map(|i| {
            if g.area[i] < 2 {
                return 1.0;
            }
            let (vr, vc, vs) = (g.var[[i, 0]], g.var[[i, 1]], g.var[[i, 2]]);
            let cov = 0.5 * (vs - vr - vc);
            let tr = vr + vc;
            let det = vr * vc - cov * cov;
            let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
            let l1 = tr / 2.0 + disc;
            let l2 = (tr / 2.0 - disc).max(1e-9);
            (l1.max(1e-9) / l2).sqrt()
        })
        .collect())
}

fn contrast<T: Sample>(
    image: ArrayView3<'_, T>,
    labels: &Array2<u32>,
    n: usize,
    view: ArrayView2<'_, bool>,
    outside: bool,
) -> Result<Vec<f64>> {
    let (h, w) = labels.dim();
    let fg = labels.mapv(|l| l > 0);
    let er = binary_erosion(
        fg.view(),
        &MorphParams {
            radius: 1,
            shape: Footprint::Cross,
            iterations: 1,
        },
    )?;
    let mut inner = Array2::<bool>::from_elem((h, w), false);
    Zip::from(&mut inner)
        .and(&fg)
        .and(&er)
        .for_each(|i, &f, &e| *i = f && !e);
    inner.slice_mut(s![0, ..]).fill(false);
    inner.slice_mut(s![h - 1, ..]).fill(false);
    inner.slice_mut(s![.., 0]).fill(false);
    inner.slice_mut(s![.., w - 1]).fill(false);
    if outside {
        let out = view.mapv(|v| !v);
        let near = binary_dilation(
            out.view(),
            &MorphParams {
                radius: 2,
                shape: Footprint::Square,
                iterations: 1,
            },
        )?;
        inner.zip_mut_with(&near, |i, &d| *i &= !d);
    }
    let image = image.as_standard_layout();
    let data = image.as_slice().expect("standard layout");
    if !T::INTEGER {
        crate::color::check_samples(data, "image", false)?;
    }
    let ch = image.dim().2;
    let scale = 255.0 / T::FULL;
    let mut tot = vec![0.0f64; n + 1];
    let mut cnt = vec![0u64; n + 1];
    for ((r, c), &i) in inner.indexed_iter() {
        if i {
            let l = labels[[r, c]] as usize;
            tot[l] += di_zenzo_at(data, h, w, ch, r, c) as f64 * scale;
            cnt[l] += 1;
        }
    }
    Ok((0..=n)
        .map(|i| if cnt[i] > 0 { tot[i] / cnt[i] as f64 } else { 0.0 })
        .collect())
}

/// The Di Zenzo magnitude of [`crate::edge::di_zenzo`] at one pixel:
/// Sobel derivatives per channel with replicated borders, the tensor summed
/// in channel order and `√λ+`, with the same operations in the same order
/// (for `u8` images the kernel accumulates in `f32`, where every value is
/// an exact integer, so `f64` gives the same numbers).
fn di_zenzo_at<T: Sample>(data: &[T], h: usize, w: usize, ch: usize, r: usize, c: usize) -> f32 {
    let (rt, rb) = (r.saturating_sub(1), (r + 1).min(h - 1));
    let (cl, cr) = (c.saturating_sub(1), (c + 1).min(w - 1));
    let at = |y: usize, x: usize, k: usize| data[(y * w + x) * ch + k].to_f64();
    let (mut xx, mut yy, mut xy) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..ch {
        let s = |x: usize| at(rt, x, k) + 2.0 * at(r, x, k) + at(rb, x, k);
        let d = |x: usize| at(rb, x, k) - at(rt, x, k);
        let gx = s(cr) - s(cl);
        let gy = d(cl) + 2.0 * d(c) + d(cr);
        xx += gx * gx;
        yy += gy * gy;
        xy += gx * gy;
    }
    let a = xx - yy;
    let b = 2.0 * xy;
    let rr = (a * a + b * b).sqrt();
    let lam = 0.5 * ((xx + yy) + rr);
    lam.sqrt() as f32
}
