//! OpenCV-compatible REDUCE (`pyrDown`) and EXPAND (`pyrUp`) on `f32`.

use super::{geom, reflect101, samples, wide, Geom};
use crate::parallel::for_each_dst_chunk;
use crate::{Error, Result};
use ndarray::{Array, ArrayView, Dimension, IxDyn};

/// Output size of REDUCE along one axis: `(n + 1) / 2`.
#[inline]
pub(crate) fn down_len(n: usize) -> usize {
    n.div_ceil(2)
}

/// REDUCE on raw samples: 5-tap binomial `[1 4 6 4 1]/16` per axis,
/// BORDER_REFLECT_101, every second sample kept.
pub(crate) fn pyr_down_raw(src: &[f32], g: Geom) -> (Vec<f32>, Geom) {
    let (h, w, c) = (g.h, g.w, g.c);
    let d = Geom {
        h: down_len(h),
        w: down_len(w),
        c,
    };
    let row = g.row();
    let drow = d.row();
    let mut dst = vec![0.0f32; d.len()];
    for_each_dst_chunk(&mut dst, drow, d.w, |rows, out| {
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
                    for p in [0usize, 1, w + 2, w + 3] {
                        let sx = reflect101(p as isize - 2, w);
                        pad.copy_within((sx + 2) * c..(sx + 3) * c, p * c);
                    }
                    // Horizontal filter at full resolution (contiguous, vectorised),
                    // then every second pixel kept.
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
                    let o = &mut out[j * drow..(j + 1) * drow];
                    match c {
                        1 => decimate::<1>(&full, o),
                        3 => decimate::<3>(&full, o),
                        _ => {
                            for (x, o) in o.chunks_exact_mut(c).enumerate() {
                                o.copy_from_slice(&full[2 * x * c..2 * x * c + c]);
                            }
                        }
                    }
                }
            },
        )
    });
    (dst, d)
}

const S: f32 = 1.0 / 256.0;

#[inline(always)]
fn decimate<const C: usize>(full: &[f32], o: &mut [f32]) {
    for (o, f) in o.chunks_exact_mut(C).zip(full.chunks(2 * C)) {
        o.copy_from_slice(&f[..C]);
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
    even: Vec<f32>,
    odd: Vec<f32>,
}

impl UpScratch {
    pub(crate) fn new(g: Geom) -> Self {
        UpScratch {
            pad: vec![0.0; (g.w + 2) * g.c],
            even: vec![0.0; g.row()],
            odd: vec![0.0; g.row()],
        }
    }
}

/// Output row `y` (of `o.len() / c` columns) of EXPAND of `src`.
#[inline(always)]
pub(crate) fn up_row(src: &[f32], g: Geom, y: usize, s: &mut UpScratch, o: &mut [f32]) {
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
    let (l, r) = (reflect101(-2, 2 * w) / 2, reflect101(2 * w as isize, 2 * w) / 2);
    let pad = &mut s.pad;
    pad.copy_within((l + 1) * c..(l + 2) * c, 0);
    pad.copy_within((r + 1) * c..(r + 2) * c, (w + 1) * c);
    // Even and odd output columns of every source column, contiguous.
    {
        let (p0, p1, p2) = (&pad[..row], &pad[c..c + row], &pad[2 * c..2 * c + row]);
        let (e, od) = (&mut s.even[..row], &mut s.odd[..row]);
        for i in 0..row {
            e[i] = ((p0[i] + p2[i]) + 6.0 * p1[i]) * S;
            od[i] = (4.0 * (p1[i] + p2[i])) * S;
        }
    }
    let dw = o.len() / c;
    let pairs = dw.min(2 * w) / 2;
    let (head, rest) = o.split_at_mut(pairs * 2 * c);
    match c {
        1 => interleave::<1>(&s.even, &s.odd, head),
        3 => interleave::<3>(&s.even, &s.odd, head),
        _ => {
            for (x, o) in head.chunks_exact_mut(2 * c).enumerate() {
                o[..c].copy_from_slice(&s.even[x * c..(x + 1) * c]);
                o[c..].copy_from_slice(&s.odd[x * c..(x + 1) * c]);
            }
        }
    }
    if !rest.is_empty() {
        // dw = 2w − 1 ends on the even column of source column w − 1;
        // dw = 2w + 1 repeats column 2w − 1 (the odd one), as OpenCV does.
        let from = if pairs < w { &s.even } else { &s.odd };
        rest.copy_from_slice(&from[(w - 1) * c..w * c]);
    }
}

#[inline(always)]
fn interleave<const C: usize>(e: &[f32], od: &[f32], o: &mut [f32]) {
    for ((o, e), od) in o
        .chunks_exact_mut(2 * C)
        .zip(e.chunks_exact(C))
        .zip(od.chunks_exact(C))
    {
        o[..C].copy_from_slice(e);
        o[C..].copy_from_slice(od);
    }
}

/// EXPAND on raw samples to `dh × dw` (valid sizes assumed), OpenCV's
/// semantics; `post(y, out_row)` runs on every finished output row.
pub(crate) fn pyr_up_raw<P>(src: &[f32], g: Geom, dh: usize, dw: usize, post: P) -> Vec<f32>
where
    P: Fn(usize, &mut [f32]) + Sync,
{
    let drow = dw * g.c;
    let mut dst = vec![0.0f32; dh * drow];
    for_each_dst_chunk(&mut dst, drow, dw, |rows, out| {
        wide(
            #[inline(always)]
            || {
                let mut s = UpScratch::new(g);
                for (j, y) in rows.enumerate() {
                    let o = &mut out[j * drow..(j + 1) * drow];
                    up_row(src, g, y, &mut s, o);
                    post(y, o);
                }
            },
        )
    });
    dst
}

/// EXPAND of two images of the same geometry in one pass:
/// `post(y, row_of_expand_a, row_of_expand_b)` turns the second row into
/// the output row.
pub(crate) fn pyr_up2_raw<P>(a: &[f32], b: &[f32], g: Geom, dh: usize, dw: usize, post: P) -> Vec<f32>
where
    P: Fn(usize, &[f32], &mut [f32]) + Sync,
{
    let drow = dw * g.c;
    let mut dst = vec![0.0f32; dh * drow];
    for_each_dst_chunk(&mut dst, drow, dw, |rows, out| {
        wide(
            #[inline(always)]
            || {
                let mut s = UpScratch::new(g);
                let mut ra = vec![0.0f32; drow];
                for (j, y) in rows.enumerate() {
                    let o = &mut out[j * drow..(j + 1) * drow];
                    up_row(a, g, y, &mut s, &mut ra);
                    up_row(b, g, y, &mut s, o);
                    post(y, &ra, o);
                }
            },
        )
    });
    dst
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
