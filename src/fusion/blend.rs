//! Laplacian pyramid blending (Burt & Adelson 1983) and `f32 → u8`.

use super::pyramid::{
    down_geom, down_len, fill_vec, pyr_down_gen_into, pyr_down_into, pyr_up2_into, reshape_like, uninit_vec,
    up_row, UpScratch,
};
use super::{geom, samples, wide, FusionSample, Geom};
use crate::error::fmt_shape;
use crate::parallel::{for_each_dst_chunk, map_indices};
use crate::{Error, Result};
use ndarray::{Array, ArrayView, ArrayView2, ArrayViewD, Dimension};

/// The largest useful number of pyramid levels for an `h × w` image: one
/// more than the number of REDUCE steps until both sides are 1 (further
/// levels would all be the same 1 × 1 image).
///
/// ```
/// assert_eq!(chromaseg::fusion::max_levels(480, 640), 11);
/// assert_eq!(chromaseg::fusion::max_levels(1, 1), 1);
/// assert_eq!(chromaseg::fusion::max_levels(1, 3), 3);
/// ```
pub fn max_levels(h: usize, w: usize) -> usize {
    let (mut h, mut w, mut n) = (h.max(1), w.max(1), 1);
    while h > 1 || w > 1 {
        h = down_len(h);
        w = down_len(w);
        n += 1;
    }
    n
}

/// Laplacian pyramid blend of `a` and `b` under `mask` (1 = take `a`).
///
/// `a`, `b`: the same shape `(H, W)` or `(H, W, C)`, both `u8` or both
/// `f32`; `mask`: `f32` `(H, W)` in `[0, 1]`, shared by the channels;
/// `levels ≥ 1`: pyramid levels including the base (1 is the per-pixel
/// mix `M·A + (1 − M)·B`), capped at [`max_levels`]`(H, W)`. `lut_a`
/// (`u8` input only): `f32` table of shape `(256,)` or `(C, 256)` applied
/// to `a` per channel before blending (`A = lut[a]`, values may exceed
/// 255), for the radiometric alignment of a secondary exposure.
///
/// The result equals Burt–Adelson's `LS_l = G^M_l·L^A_l + (1 − G^M_l)·L^B_l`
/// collapsed with EXPAND, where the pyramids are those of
/// [`pyr_down`](super::pyr_down) / [`pyr_up`](super::pyr_up) (OpenCV's).
/// By linearity it is computed as `B + collapse(G^M_l · L^{A−B}_l)`: one
/// Laplacian pyramid of `D = A − B` instead of two, equal to the textbook
/// formula to float rounding. The output is `f32` for both input types
/// (for `u8`, on the 0–255 scale and not clamped; see [`to_u8`]).
///
/// # Errors
/// [`Error::Shape`] for mismatched shapes or a bad table shape,
/// [`Error::Empty`] for no pixel, [`Error::Parameter`] for `levels = 0`
/// or a table with `f32` input, [`Error::OutOfRange`] /
/// [`Error::NonFinite`] for mask values outside `[0, 1]`.
///
/// ```
/// use chromaseg::fusion::laplacian_blend;
/// let a = ndarray::Array2::<u8>::from_elem((4, 6), 200);
/// let b = ndarray::Array2::<u8>::from_elem((4, 6), 100);
/// let m = ndarray::Array2::<f32>::from_elem((4, 6), 0.25);
/// let out = laplacian_blend(a.view(), b.view(), m.view(), 3, None).unwrap();
/// assert!(out.iter().all(|&v| (v - 125.0).abs() < 1e-3));
/// ```
pub fn laplacian_blend<T: FusionSample, D: Dimension>(
    a: ArrayView<'_, T, D>,
    b: ArrayView<'_, T, D>,
    mask: ArrayView2<'_, f32>,
    levels: usize,
    lut_a: Option<ArrayViewD<'_, f32>>,
) -> Result<Array<f32, D>> {
    let g = geom(a.shape(), "a")?;
    if b.shape() != a.shape() {
        return Err(Error::Shape {
            what: "b",
            expected: fmt_shape(a.shape()),
            got: fmt_shape(b.shape()),
        });
    }
    if mask.shape() != [g.h, g.w] {
        return Err(Error::Shape {
            what: "mask",
            expected: fmt_shape(&[g.h, g.w]),
            got: fmt_shape(mask.shape()),
        });
    }
    if levels == 0 {
        return Err(Error::param("levels", "must be >= 1, got 0"));
    }
    let levels = levels.min(max_levels(g.h, g.w));
    let lut = match lut_a {
        None => None,
        Some(_) if !T::IS_U8 => {
            return Err(Error::param(
                "lut_a",
                "a lookup table applies to uint8 images only",
            ))
        }
        Some(t) => Some(table(&t, g.c)?),
    };
    let m = samples(&mask);
    if let Some(i) = first_outside_unit(&m) {
        let v = m[i] as f64;
        return Err(if v.is_finite() {
            Error::OutOfRange {
                what: "mask",
                value: v,
                index: i,
            }
        } else {
            Error::NonFinite {
                what: "mask",
                value: v,
                index: i,
            }
        });
    }
    let (sa, sb) = (samples(&a), samples(&b));
    let row = g.row();
    let c = g.c;
    // D = A − B (A through the table), one row range at a time.
    let diff = row_fn::<T, _>(
        #[inline(always)]
        |ra: &[T], rb: &[T], out: &mut [f32]| match &lut {
            None => {
                for ((o, &x), &y) in out.iter_mut().zip(ra).zip(rb) {
                    *o = x.to_f32() - y.to_f32();
                }
            }
            Some(t) if c == 3 => {
                let (t0, t1, t2) = (&t[..256], &t[256..512], &t[512..768]);
                for ((o, x), y) in out
                    .chunks_exact_mut(3)
                    .zip(ra.chunks_exact(3))
                    .zip(rb.chunks_exact(3))
                {
                    o[0] = t0[x[0].index() & 255] - y[0].to_f32();
                    o[1] = t1[x[1].index() & 255] - y[1].to_f32();
                    o[2] = t2[x[2].index() & 255] - y[2].to_f32();
                }
            }
            Some(t) => {
                for ((o, x), y) in out
                    .chunks_exact_mut(c)
                    .zip(ra.chunks_exact(c))
                    .zip(rb.chunks_exact(c))
                {
                    for ch in 0..c {
                        o[ch] = t[ch * 256 + (x[ch].index() & 255)] - y[ch].to_f32();
                    }
                }
            }
        },
    );
    let mut scratch = BlendScratch::default();
    let mut out = Vec::new();
    blend_into(
        g,
        levels,
        &m,
        #[inline(always)]
        |y: usize, buf: &mut [f32]| diff(&sa[y * row..(y + 1) * row], &sb[y * row..(y + 1) * row], buf),
        #[inline(always)]
        |y: usize, buf: &mut [f32]| {
            for (o, &v) in buf.iter_mut().zip(&sb[y * row..(y + 1) * row]) {
                *o = v.to_f32();
            }
        },
        &mut scratch,
        &mut out,
    );
    reshape_like(a.raw_dim(), g, out)
}

/// Reusable pyramid buffers of [`blend_into`] (the Gaussian pyramids of D
/// and of the mask, and two collapse levels); kept by the fusion
/// workspace so that a stream of frames of one shape allocates them once.
#[derive(Debug, Default)]
pub(crate) struct BlendScratch {
    gd: Vec<Vec<f32>>,
    gm: Vec<Vec<f32>>,
    s: Vec<f32>,
    t: Vec<f32>,
}

/// The blend of [`laplacian_blend`] on unchecked inputs, into `out`:
/// `B + collapse(G^M_l · L^D_l)` with the rows of `D = A − B` made on
/// demand by `d_row(y, buf)` and those of `B` by `b_row(y, buf)` (both
/// `g.row()` samples), `m` the `(H, W)` mask in `[0, 1]`, `levels ≥ 1`.
/// The arithmetic is that of [`laplacian_blend`], operation for
/// operation, so both give the same bits.
pub(crate) fn blend_into<DR, BR>(
    g: Geom,
    levels: usize,
    m: &[f32],
    d_row: DR,
    b_row: BR,
    sc: &mut BlendScratch,
    out: &mut Vec<f32>,
) where
    DR: Fn(usize, &mut [f32]) + Sync,
    BR: Fn(usize, &mut [f32]) + Sync,
{
    // the rows blend_map finishes are stored as they are
    out.clear();
    out.resize(g.len(), 0.0);
    blend_map(
        g,
        levels,
        m,
        d_row,
        b_row,
        sc,
        out,
        g.row(),
        #[inline(always)]
        |_: usize, r: &mut [f32], o: &mut [f32]| o.copy_from_slice(r),
    );
}

/// [`blend_into`] with the last pass handing each finished row to
/// `fin(y, row, out_row)`, which writes output row `y` (`out_row`
/// samples of `out`, any type): the blend and its conversion (the
/// roll-off and rounding of the fusion engine) in one pass, without a
/// full-frame `f32` result. `levels ≥ 1`; the rows `fin` receives are the
/// bits [`blend_into`] would store.
#[allow(clippy::too_many_arguments)]
pub(crate) fn blend_map<O, DR, BR, FIN>(
    g: Geom,
    levels: usize,
    m: &[f32],
    d_row: DR,
    b_row: BR,
    sc: &mut BlendScratch,
    out: &mut [O],
    out_row: usize,
    fin: FIN,
) where
    O: Send,
    DR: Fn(usize, &mut [f32]) + Sync,
    BR: Fn(usize, &mut [f32]) + Sync,
    FIN: Fn(usize, &mut [f32], &mut [O]) + Sync,
{
    let (row, c, w) = (g.row(), g.c, g.w);
    let levels = levels.clamp(1, max_levels(g.h, g.w));
    let geoms = if levels > 1 {
        collapse_to_one(g, levels, m, &d_row, sc)
    } else {
        vec![g]
    };
    let BlendScratch { gd, s, .. } = sc;
    let src: &[f32] = s;
    let up = if levels > 1 {
        Some((&gd[1][..], geoms[1]))
    } else {
        None
    };
    for_each_dst_chunk(out, out_row, w, |rows, o| {
        wide(
            #[inline(always)]
            || {
                let mut mbuf = MEXP.with(|cell| cell.take());
                let mut dr = DROW.with(|cell| cell.take());
                let mut br = BROW.with(|cell| cell.take());
                dr.resize(row, 0.0);
                br.resize(row, 0.0);
                let mut scratch = up.map(|(_, gg)| UpScratch::new(gg));
                let mut ua = uninit_vec(row);
                let mut ub = uninit_vec(row);
                for (j, y) in rows.enumerate() {
                    let me = expand_mask(&m[y * w..(y + 1) * w], c, &mut mbuf);
                    d_row(y, &mut dr);
                    b_row(y, &mut br);
                    let orow = &mut o[j * out_row..(j + 1) * out_row];
                    match (up, scratch.as_mut()) {
                        (Some((gn, gg)), Some(sc)) => {
                            let u = up_row(gn, gg, y, sc, &mut ua);
                            let ob = up_row(src, gg, y, sc, &mut ub);
                            for ((((o, &u), &dv), &mv), &bv) in
                                ob.iter_mut().zip(u.iter()).zip(dr.iter()).zip(me).zip(br.iter())
                            {
                                *o += mv * (dv - u) + bv;
                            }
                            fin(y, ob, orow);
                        }
                        _ => {
                            for ((d, &mv), &bv) in dr.iter_mut().zip(me).zip(br.iter()) {
                                *d = mv * *d + bv;
                            }
                            fin(y, &mut dr, orow);
                        }
                    }
                }
                DROW.with(|cell| cell.replace(dr));
                BROW.with(|cell| cell.replace(br));
                MEXP.with(|cell| cell.replace(mbuf));
            },
        )
    });
}

/// The pyramids of [`blend_into`] and the collapse from the top level
/// down to level 1: afterwards `sc.s` holds S_1 and `sc.gd[1]` G_1.
/// Returns the geometry of every level. `levels ≥ 2`.
fn collapse_to_one<DR>(g: Geom, levels: usize, m: &[f32], d_row: &DR, sc: &mut BlendScratch) -> Vec<Geom>
where
    DR: Fn(usize, &mut [f32]) + Sync,
{
    let c = g.c;
    let mut geoms = Vec::with_capacity(levels);
    geoms.push(g);
    for l in 1..levels {
        geoms.push(down_geom(geoms[l - 1]));
    }
    let mgeom = |l: usize| Geom {
        h: geoms[l].h,
        w: geoms[l].w,
        c: 1,
    };
    let BlendScratch { gd, gm, s, t } = sc;
    gd.resize_with(levels, Vec::new);
    gm.resize_with(levels, Vec::new);
    // Gaussian pyramids of D (level 0 made row by row where needed) and of the mask.
    fill_vec(&mut gd[1], geoms[1].len(), |dst| pyr_down_gen_into(g, d_row, dst));
    fill_vec(&mut gm[1], geoms[1].h * geoms[1].w, |dst| {
        pyr_down_into(m, mgeom(0), dst)
    });
    for l in 2..levels {
        let (lo, hi) = gd.split_at_mut(l);
        fill_vec(&mut hi[0], geoms[l].len(), |dst| {
            pyr_down_into(&lo[l - 1], geoms[l - 1], dst)
        });
        let (lo, hi) = gm.split_at_mut(l);
        fill_vec(&mut hi[0], geoms[l].h * geoms[l].w, |dst| {
            pyr_down_into(&lo[l - 1], mgeom(l - 1), dst)
        });
    }
    // S_top = M_top · G_top; then S_l = M_l · (G_l − EXPAND G_{l+1}) + EXPAND S_{l+1},
    // the base adding B.
    let top = levels - 1;
    mixed_into(&gd[top], geoms[top], &gm[top], s);
    for l in (1..top).rev() {
        let (gg, gng) = (geoms[l], geoms[l + 1]);
        let ml: &[f32] = &gm[l];
        let gl: &[f32] = &gd[l];
        let gn: &[f32] = &gd[l + 1];
        let (lrow, lw) = (gg.row(), gg.w);
        let src: &[f32] = s;
        // One pass per level: EXPAND of G_{l+1} (u) and of S_{l+1} (o).
        fill_vec(t, gg.len(), |dst| {
            pyr_up2_into(
                gn,
                src,
                gng,
                gg.h,
                gg.w,
                #[inline(always)]
                |y, u, o| {
                    let mr = &ml[y * lw..(y + 1) * lw];
                    // Scratch rows taken out of the thread-locals so that the loops
                    // below are compiled inline here (AVX2), not inside `with`.
                    let mut mbuf = MEXP.with(|cell| cell.take());
                    let me = expand_mask(mr, c, &mut mbuf);
                    let gr = &gl[y * lrow..(y + 1) * lrow];
                    for (((o, &u), &gp), &mv) in o.iter_mut().zip(u).zip(gr).zip(me) {
                        *o += mv * (gp - u);
                    }
                    MEXP.with(|cell| cell.replace(mbuf));
                },
                dst,
            )
        });
        std::mem::swap(s, t);
    }
    geoms
}

/// Identity, giving a row closure its signature (and room for
/// `#[inline(always)]` on it, so it compiles into its AVX2 callers).
#[inline(always)]
fn row_fn<T, F: Fn(&[T], &[T], &mut [f32])>(f: F) -> F {
    f
}

/// `M · G` with the mask broadcast over channels, into `out`.
fn mixed_into(gv: &[f32], g: Geom, m: &[f32], out: &mut Vec<f32>) {
    let (row, c, w) = (g.row(), g.c, g.w);
    fill_vec(out, g.len(), |dst| {
        for_each_dst_chunk(dst, row, w, |rows, o| {
            let gr = &gv[rows.start * row..rows.end * row];
            let mr = &m[rows.start * w..rows.end * w];
            let mut me = MEXP.with(|cell| cell.take());
            let mev = expand_mask(mr, c, &mut me);
            wide(
                #[inline(always)]
                || {
                    for ((o, &gp), &mv) in o.iter_mut().zip(gr).zip(mev) {
                        o.write(mv * gp);
                    }
                },
            );
            MEXP.with(|cell| cell.replace(me));
        })
    });
}

thread_local! {
    /// A mask row repeated per channel (scratch of the row kernels).
    static MEXP: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
    /// A row of D = A − B (scratch of the last blend pass).
    static DROW: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
    /// A row of B as `f32` (scratch of the last blend pass).
    static BROW: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The mask values `m` repeated `c` times each (into `buf`), so that the
/// per-sample loops run over contiguous slices.
#[inline(always)]
fn expand_mask<'b>(m: &[f32], c: usize, buf: &'b mut Vec<f32>) -> &'b [f32] {
    buf.resize(m.len() * c, 0.0);
    match c {
        1 => buf.copy_from_slice(m),
        3 => {
            for (o, &v) in buf.chunks_exact_mut(3).zip(m) {
                o[0] = v;
                o[1] = v;
                o[2] = v;
            }
        }
        _ => {
            for (o, &v) in buf.chunks_exact_mut(c).zip(m) {
                o.fill(v);
            }
        }
    }
    &buf[..]
}

/// Index of the first value outside `[0, 1]` (or NaN), checked per chunk
/// with a branch-free test first.
fn first_outside_unit(m: &[f32]) -> Option<usize> {
    let len = 4 * crate::parallel::PIXELS_PER_TASK;
    map_indices(m.len().div_ceil(len), |i| {
        let ch = &m[i * len..((i + 1) * len).min(m.len())];
        let ok = ch.iter().fold(true, |acc, v| acc & (0.0..=1.0).contains(v));
        if ok {
            None
        } else {
            ch.iter()
                .position(|v| !(0.0..=1.0).contains(v))
                .map(|p| i * len + p)
        }
    })
    .into_iter()
    .flatten()
    .next()
}

/// A `(C, 256)` table from `(256,)` (shared) or `(C, 256)`.
fn table(t: &ArrayViewD<'_, f32>, c: usize) -> Result<Vec<f32>> {
    let ok = match t.shape() {
        [256] => true,
        [n, 256] => *n == c,
        _ => false,
    };
    if !ok {
        return Err(Error::Shape {
            what: "lut_a",
            expected: format!("(256,) or ({c}, 256)"),
            got: fmt_shape(t.shape()),
        });
    }
    if let Some(v) = t.iter().find(|v| !v.is_finite()) {
        return Err(Error::NonFinite {
            what: "lut_a",
            value: *v as f64,
            index: t.iter().position(|x| !x.is_finite()).unwrap_or(0),
        });
    }
    let flat: Vec<f32> = t.iter().copied().collect();
    Ok(if t.ndim() == 1 {
        flat.iter().copied().cycle().take(256 * c).collect()
    } else {
        flat
    })
}

/// `f32 → u8` for any shape: round half away from zero, clamp to 0–255,
/// NaN → 0. Parallel over chunks.
///
/// ```
/// let x = ndarray::array![[-3.0f32, 0.5, 1.49], [254.5, 300.0, f32::NAN]];
/// let y = chromaseg::fusion::to_u8(x.view());
/// assert_eq!(y, ndarray::array![[0u8, 1, 1], [255, 255, 0]]);
/// ```
pub fn to_u8<D: Dimension>(x: ArrayView<'_, f32, D>) -> Array<u8, D> {
    let src = samples(&x);
    let mut out = vec![0u8; src.len()];
    let len = 3 * crate::parallel::PIXELS_PER_TASK;
    crate::parallel::for_each_chunk_mut(&mut out, len, |i, o| {
        wide(
            #[inline(always)]
            || {
                let s = &src[i * len..i * len + o.len()];
                for (o, &v) in o.iter_mut().zip(s) {
                    // NaN fails the comparison and becomes 0; then round half away
                    // from zero of a value in [0, 255] (x − trunc x is exact).
                    let c = if v > 0.0 { v } else { 0.0 };
                    let c = if c < 255.0 { c } else { 255.0 };
                    // SAFETY: c is finite and in [0, 255], so it fits an i32.
                    let t = unsafe { c.to_int_unchecked::<i32>() };
                    let r = t + ((c - t as f32) >= 0.5) as i32;
                    *o = r as u8;
                }
            },
        )
    });
    Array::from_shape_vec(x.raw_dim(), out).unwrap_or_else(|_| Array::zeros(x.raw_dim()))
}
