//! OpenCV-compatible REDUCE (`pyrDown`) and EXPAND (`pyrUp`) on `f32`.

use super::{geom, reflect101, samples, wide, Geom};
use crate::parallel::for_each_dst_chunk;
use crate::{Error, Result};
use ndarray::{Array, ArrayView, Dimension, IxDyn};
use std::mem::MaybeUninit;

/// Output size of REDUCE along one axis: `(n + 1) / 2`.
#[inline]
pub(crate) fn down_len(n: usize) -> usize {
    n.div_ceil(2)
}

/// REDUCE on raw samples: 5-tap binomial `[1 4 6 4 1]/16` per axis,
/// BORDER_REFLECT_101, every second sample kept.
pub(crate) fn pyr_down_raw(src: &[f32], g: Geom) -> (Vec<f32>, Geom) {
    let d = down_geom(g);
    let mut dst = uninit_vec(d.len());
    pyr_down_into(src, g, &mut dst);
    // SAFETY: `pyr_down_into` writes every sample.
    (unsafe { assume_init_vec(dst) }, d)
}

/// The geometry of REDUCE of `g`.
#[inline]
pub(crate) fn down_geom(g: Geom) -> Geom {
    Geom {
        h: down_len(g.h),
        w: down_len(g.w),
        c: g.c,
    }
}

/// [`pyr_down_raw`] into `dst` (`down_geom(g).len()` samples, all written).
pub(crate) fn pyr_down_into(src: &[f32], g: Geom, dst: &mut [MaybeUninit<f32>]) {
    let (h, w, c) = (g.h, g.w, g.c);
    let d = down_geom(g);
    let row = g.row();
    let drow = d.row();
    for_each_dst_chunk(dst, drow, d.w, |rows, out| {
        wide(
            #[inline(always)]
            || {
                let mut pad = vec![0.0f32; (w + 4) * c];
                let mut full = vec![0.0f32; row];
                for (j, y) in rows.enumerate() {
                    let r = |dy: isize| {
                        let sy = reflect101(2 * y as isize + dy, h);
                        &src[sy * row..(sy + 1) * row]
                    };
                    let (a, b, m, e, f) = (r(-2), r(-1), r(0), r(1), r(2));
                    {
                        let t = &mut pad[2 * c..(w + 2) * c];
                        for i in 0..row {
                            t[i] = (a[i] + f[i]) + 4.0 * (b[i] + e[i]) + 6.0 * m[i];
                        }
                    }
                    down_horizontal(&mut pad, &mut full, w, c, &mut out[j * drow..(j + 1) * drow]);
                }
            },
        )
    });
}

const S: f32 = 1.0 / 256.0;

/// Horizontal half of REDUCE: `pad` holds the vertically filtered row at
/// offset `2c`; its reflected borders are filled, the row filtered at full
/// resolution (contiguous) and every second pixel written to `o`.
#[inline(always)]
fn down_horizontal(pad: &mut [f32], full: &mut [f32], w: usize, c: usize, o: &mut [MaybeUninit<f32>]) {
    let row = w * c;
    for p in [0usize, 1, w + 2, w + 3] {
        let sx = reflect101(p as isize - 2, w);
        pad.copy_within((sx + 2) * c..(sx + 3) * c, p * c);
    }
    {
        let (p0, p1, p2, p3, p4) = (
            &pad[..row],
            &pad[c..c + row],
            &pad[2 * c..2 * c + row],
            &pad[3 * c..3 * c + row],
            &pad[4 * c..4 * c + row],
        );
        for i in 0..row {
            full[i] = ((p0[i] + p4[i]) + 4.0 * (p1[i] + p3[i]) + 6.0 * p2[i]) * S;
        }
    }
    // Every sample of `o` (⌈w/2⌉ pixels) is written.
    match c {
        1 => decimate::<1>(full, o),
        3 => decimate::<3>(full, o),
        _ => {
            for (x, o) in o.chunks_exact_mut(c).enumerate() {
                for (o, &v) in o.iter_mut().zip(&full[2 * x * c..2 * x * c + c]) {
                    o.write(v);
                }
            }
        }
    }
}

/// REDUCE of an image whose rows are produced on demand, into `dst`
/// (`down_geom(g).len()` samples, all written): `make_row(sy, buf)` writes
/// source row `sy` (geometry `g`). Each worker keeps the last five rows in
/// a ring, so a row is made about once per chunk of output rows instead of
/// being stored as a full image.
pub(crate) fn pyr_down_gen_into<F>(g: Geom, make_row: F, dst: &mut [MaybeUninit<f32>])
where
    F: Fn(usize, &mut [f32]) + Sync,
{
    let (h, w, c) = (g.h, g.w, g.c);
    let d = down_geom(g);
    let row = g.row();
    let drow = d.row();
    for_each_dst_chunk(dst, drow, d.w, |rows, out| {
        wide(
            #[inline(always)]
            || {
                let mut pad = vec![0.0f32; (w + 4) * c];
                let mut full = vec![0.0f32; row];
                // Five consecutive (reflected) rows are distinct modulo 5.
                let mut ring = vec![0.0f32; 5 * row];
                let mut tag = [usize::MAX; 5];
                for (j, y) in rows.enumerate() {
                    let mut slots = [0usize; 5];
                    for (k, dy) in (-2isize..=2).enumerate() {
                        let sy = reflect101(2 * y as isize + dy, h);
                        let slot = sy % 5;
                        if tag[slot] != sy {
                            make_row(sy, &mut ring[slot * row..(slot + 1) * row]);
                            tag[slot] = sy;
                        }
                        slots[k] = slot;
                    }
                    {
                        let r = |k: usize| &ring[slots[k] * row..(slots[k] + 1) * row];
                        let (a, b, m, e, f) = (r(0), r(1), r(2), r(3), r(4));
                        let t = &mut pad[2 * c..(w + 2) * c];
                        for i in 0..row {
                            t[i] = (a[i] + f[i]) + 4.0 * (b[i] + e[i]) + 6.0 * m[i];
                        }
                    }
                    down_horizontal(&mut pad, &mut full, w, c, &mut out[j * drow..(j + 1) * drow]);
                }
            },
        )
    });
}

#[inline(always)]
fn decimate<const C: usize>(full: &[f32], o: &mut [MaybeUninit<f32>]) {
    for (o, f) in o.chunks_exact_mut(C).zip(full.chunks(2 * C)) {
        for k in 0..C {
            o[k].write(f[k]);
        }
    }
}

/// Whether `dst` is a valid EXPAND size for `src` along one axis:
/// `|dst − 2·src| ≤ dst mod 2`.
#[inline]
pub(crate) fn up_len_ok(src: usize, dst: usize) -> bool {
    dst >= 1 && dst.abs_diff(2 * src) <= dst % 2
}

/// Scratch rows of one EXPAND worker.
pub(crate) struct UpScratch {
    pad: Vec<f32>,
    zero: Vec<f32>,
}

impl UpScratch {
    pub(crate) fn new(g: Geom) -> Self {
        UpScratch {
            pad: vec![0.0; (g.w + 2) * g.c],
            zero: vec![0.0; (2 * g.w + 4) * g.c],
        }
    }
}

/// Output row `y` (of `o.len() / c` columns) of EXPAND of `src`, written
/// in full into `o` (which may be uninitialised), returned initialised.
#[inline(always)]
pub(crate) fn up_row<'o>(
    src: &[f32],
    g: Geom,
    y: usize,
    s: &mut UpScratch,
    o: &'o mut [MaybeUninit<f32>],
) -> &'o mut [f32] {
    const S: f32 = 1.0 / 64.0;
    let (h, w, c) = (g.h, g.w, g.c);
    let row = g.row();
    // Source row of virtual row k of the zero-inserted 2h grid (OpenCV:
    // borderInterpolate(2k, 2h, REFLECT_101) / 2); columns likewise.
    let vr = |k: isize| reflect101(2 * k, 2 * h) / 2;
    let sy = (y / 2) as isize;
    {
        let t = &mut s.pad[c..(w + 1) * c];
        if y % 2 == 0 {
            let (a, m, b) = (vr(sy - 1), vr(sy), vr(sy + 1));
            let (a, m, b) = (
                &src[a * row..][..row],
                &src[m * row..][..row],
                &src[b * row..][..row],
            );
            for i in 0..row {
                t[i] = (a[i] + b[i]) + 6.0 * m[i];
            }
        } else {
            let (m, b) = (vr(sy), vr(sy + 1));
            let (m, b) = (&src[m * row..][..row], &src[b * row..][..row]);
            for i in 0..row {
                t[i] = 4.0 * (m[i] + b[i]);
            }
        }
    }
    // The zero-inserted row of the 2w grid, from virtual column −2 to
    // 2w + 1: source samples on the even slots (odd slots stay 0), the
    // BORDER_REFLECT_101 slots −2 and 2w copied in.
    let (l, r) = (reflect101(-2, 2 * w) / 2, reflect101(2 * w as isize, 2 * w) / 2);
    let t = &s.pad[c..(w + 1) * c];
    let z = &mut s.zero;
    match c {
        1 => scatter::<1>(t, &mut z[2..]),
        3 => scatter::<3>(t, &mut z[6..]),
        _ => {
            for (x, v) in t.chunks_exact(c).enumerate() {
                z[(2 * x + 2) * c..(2 * x + 3) * c].copy_from_slice(v);
            }
        }
    }
    z.copy_within((2 * l + 2) * c..(2 * l + 3) * c, 0);
    z.copy_within((2 * r + 2) * c..(2 * r + 3) * c, (2 * w + 2) * c);
    // The 5-tap [1 4 6 4 1] on the zero-inserted row, contiguous: even
    // columns get (t[x−1] + t[x+1]) + 6·t[x], odd ones 4·(t[x] + t[x+1]).
    let dw = o.len() / c;
    let n = dw.min(2 * w) * c;
    {
        let (z0, z1, z2, z3, z4) = (
            &z[..n],
            &z[c..c + n],
            &z[2 * c..2 * c + n],
            &z[3 * c..3 * c + n],
            &z[4 * c..4 * c + n],
        );
        let o = &mut o[..n];
        for i in 0..n {
            o[i].write((((z0[i] + z4[i]) + 4.0 * (z1[i] + z3[i])) + 6.0 * z2[i]) * S);
        }
    }
    if dw > 2 * w {
        // dw = 2w + 1 repeats column 2w − 1, as OpenCV does.
        for i in 0..c {
            let v = o[(2 * w - 1) * c + i];
            o[2 * w * c + i] = v;
        }
    }
    // SAFETY: dw ≤ 2w + 1 (valid EXPAND sizes), so the loop above wrote
    // o[..min(dw, 2w)·c] and the copy the last c samples when dw = 2w + 1:
    // every sample of `o` is initialised.
    unsafe { assume_init_mut(o) }
}

/// An output buffer of `len` samples, each written exactly once by the
/// kernel before [`assume_init_vec`] (no zero-filling pass).
pub(crate) fn uninit_vec(len: usize) -> Vec<MaybeUninit<f32>> {
    let mut v = Vec::with_capacity(len);
    // SAFETY: MaybeUninit needs no initialisation.
    unsafe { v.set_len(len) };
    v
}

/// `&mut [MaybeUninit<f32>]` as `&mut [f32]`.
///
/// # Safety
/// Every element must be initialised.
#[inline(always)]
pub(crate) unsafe fn assume_init_mut(o: &mut [MaybeUninit<f32>]) -> &mut [f32] {
    // SAFETY: same layout; initialised per the caller's contract.
    unsafe { &mut *(o as *mut [MaybeUninit<f32>] as *mut [f32]) }
}

/// The buffer of [`uninit_vec`] once every element is written.
///
/// # Safety
/// Every element must be initialised.
pub(crate) unsafe fn assume_init_vec(v: Vec<MaybeUninit<f32>>) -> Vec<f32> {
    let mut v = std::mem::ManuallyDrop::new(v);
    // SAFETY: same layout, length and capacity, allocation handed over.
    unsafe { Vec::from_raw_parts(v.as_mut_ptr().cast::<f32>(), v.len(), v.capacity()) }
}

#[inline(always)]
fn scatter<const C: usize>(t: &[f32], z: &mut [f32]) {
    for (zz, v) in z.chunks_exact_mut(2 * C).zip(t.chunks_exact(C)) {
        zz[..C].copy_from_slice(v);
    }
}

/// EXPAND on raw samples to `dh × dw` (valid sizes assumed), OpenCV's
/// semantics; `post(y, out_row)` runs on every finished output row.
pub(crate) fn pyr_up_raw<P>(src: &[f32], g: Geom, dh: usize, dw: usize, post: P) -> Vec<f32>
where
    P: Fn(usize, &mut [f32]) + Sync,
{
    let mut dst = uninit_vec(dh * dw * g.c);
    pyr_up_into(src, g, dh, dw, post, &mut dst);
    // SAFETY: `pyr_up_into` writes every sample.
    unsafe { assume_init_vec(dst) }
}

/// [`pyr_up_raw`] into `dst` (`dh · dw · c` samples, all written).
pub(crate) fn pyr_up_into<P>(
    src: &[f32],
    g: Geom,
    dh: usize,
    dw: usize,
    post: P,
    dst: &mut [MaybeUninit<f32>],
) where
    P: Fn(usize, &mut [f32]) + Sync,
{
    let drow = dw * g.c;
    debug_assert_eq!(dst.len(), dh * drow);
    for_each_dst_chunk(dst, drow, dw, |rows, out| {
        wide(
            #[inline(always)]
            || {
                let mut s = UpScratch::new(g);
                for (j, y) in rows.enumerate() {
                    let o = up_row(src, g, y, &mut s, &mut out[j * drow..(j + 1) * drow]);
                    post(y, o);
                }
            },
        )
    });
}

/// EXPAND of two images of the same geometry in one pass, into `dst`
/// (`dh · dw · c` samples, all written): `post(y, row_of_expand_a,
/// row_of_expand_b)` turns the second row into the output row.
pub(crate) fn pyr_up2_into<P>(
    a: &[f32],
    b: &[f32],
    g: Geom,
    dh: usize,
    dw: usize,
    post: P,
    dst: &mut [MaybeUninit<f32>],
) where
    P: Fn(usize, &[f32], &mut [f32]) + Sync,
{
    let drow = dw * g.c;
    debug_assert_eq!(dst.len(), dh * drow);
    for_each_dst_chunk(dst, drow, dw, |rows, out| {
        wide(
            #[inline(always)]
            || {
                let mut s = UpScratch::new(g);
                let mut ra = uninit_vec(drow);
                for (j, y) in rows.enumerate() {
                    let ea = up_row(a, g, y, &mut s, &mut ra);
                    let o = up_row(b, g, y, &mut s, &mut out[j * drow..(j + 1) * drow]);
                    post(y, ea, o);
                }
            },
        )
    });
}

/// REDUCE, exactly `cv2.pyrDown` on `float32` (to float rounding): the
/// 5-tap binomial `[1 4 6 4 1]/16` on both axes with BORDER_REFLECT_101,
/// keeping every second row and column; the output has `(H + 1) / 2` rows
/// and `(W + 1) / 2` columns (so 1 × 1 stays 1 × 1). Channels of an
/// `(H, W, C)` image are filtered independently.
///
/// # Errors
/// [`Error::Shape`] unless 2-D or 3-D, [`Error::Empty`] for no pixel.
///
/// ```
/// use chromaseg::fusion::pyr_down;
/// let img = ndarray::Array2::<f32>::from_elem((5, 3), 2.0);
/// let out = pyr_down(img.view()).unwrap();
/// assert_eq!(out.shape(), &[3, 2]);
/// assert!(out.iter().all(|&v| (v - 2.0).abs() < 1e-6));
/// ```
pub fn pyr_down<D: Dimension>(image: ArrayView<'_, f32, D>) -> Result<Array<f32, D>> {
    let g = geom(image.shape(), "image")?;
    let src = samples(&image);
    let (out, d) = pyr_down_raw(&src, g);
    reshape_like(image.raw_dim(), d, out)
}

/// EXPAND, exactly `cv2.pyrUp(image, dstsize=(dst_w, dst_h))` on `float32`
/// (to float rounding): zeros inserted between the samples, then the
/// kernel `4 · [1 4 6 4 1]/16` per axis, BORDER_REFLECT_101 on the
/// doubled grid. Each axis needs `|dst − 2·src| ≤ dst mod 2` (so `2n`, or
/// `2n ± 1`). For `dst = 2n + 1` the extra last row is computed as OpenCV
/// does (the next even row, reflected) and the extra last column repeats
/// column `2n − 1` (OpenCV's row rule); OpenCV 5.1 leaves that column
/// undefined when the source has a single column, here it is the same
/// repetition.
///
/// # Errors
/// [`Error::Shape`] for a bad destination size or dimension,
/// [`Error::Empty`] for no pixel.
///
/// ```
/// use chromaseg::fusion::pyr_up;
/// let img = ndarray::Array2::<f32>::from_elem((2, 3), 1.5);
/// let out = pyr_up(img.view(), 4, 5).unwrap();
/// assert_eq!(out.shape(), &[4, 5]);
/// assert!(out.iter().all(|&v| (v - 1.5).abs() < 1e-6));
/// assert!(pyr_up(img.view(), 6, 6).is_err());
/// ```
pub fn pyr_up<D: Dimension>(
    image: ArrayView<'_, f32, D>,
    dst_h: usize,
    dst_w: usize,
) -> Result<Array<f32, D>> {
    let g = geom(image.shape(), "image")?;
    check_up(g, dst_h, dst_w)?;
    let src = samples(&image);
    let out = pyr_up_raw(&src, g, dst_h, dst_w, |_, _| {});
    reshape_like(
        image.raw_dim(),
        Geom {
            h: dst_h,
            w: dst_w,
            c: g.c,
        },
        out,
    )
}

pub(crate) fn check_up(g: Geom, dst_h: usize, dst_w: usize) -> Result<()> {
    if up_len_ok(g.h, dst_h) && up_len_ok(g.w, dst_w) {
        Ok(())
    } else {
        Err(Error::Shape {
            what: "dst size",
            expected: format!(
                "rows in {{2·{h}}} or 2·{h} ± 1 if odd, columns likewise for {w} (|dst − 2·src| ≤ dst mod 2)",
                h = g.h,
                w = g.w
            ),
            got: format!("({dst_h}, {dst_w})"),
        })
    }
}

/// An output of geometry `g` with the dimensionality of `like`.
pub(crate) fn reshape_like<D: Dimension>(like: D, g: Geom, data: Vec<f32>) -> Result<Array<f32, D>> {
    let dims: Vec<usize> = if like.ndim() == 2 {
        vec![g.h, g.w]
    } else {
        vec![g.h, g.w, g.c]
    };
    Array::from_shape_vec(IxDyn(&dims), data)
        .map_err(|e| Error::Unsupported(e.to_string()))?
        .into_dimensionality::<D>()
        .map_err(|e| Error::Unsupported(e.to_string()))
}

/// Fill `v` with `len` samples written by `f` (every sample must be
/// written), reusing its allocation: the workspace form of
/// [`uninit_vec`] + [`assume_init_vec`].
pub(crate) fn fill_vec(v: &mut Vec<f32>, len: usize, f: impl FnOnce(&mut [MaybeUninit<f32>])) {
    v.clear();
    v.reserve(len);
    f(&mut v.spare_capacity_mut()[..len]);
    // SAFETY: `f` wrote every one of the `len` samples (the callers'
    // kernels write whole rows covering the buffer).
    unsafe { v.set_len(len) };
}
