//! OpenCV-compatible REDUCE (`pyrDown`) and EXPAND (`pyrUp`) on `f32`.

use super::{geom, reflect101, samples, Geom};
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
        let mut pad = vec![0.0f32; (w + 4) * c];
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
            let o = &mut out[j * drow..(j + 1) * drow];
            match c {
                1 => down_row::<1>(&pad, o),
                3 => down_row::<3>(&pad, o),
                _ => down_row_dyn(&pad, c, o),
            }
        }
    });
    (dst, d)
}

#[inline(always)]
fn down_row<const C: usize>(pad: &[f32], o: &mut [f32]) {
    const S: f32 = 1.0 / 256.0;
    for (x, o) in o.chunks_exact_mut(C).enumerate() {
        let p = &pad[2 * x * C..2 * x * C + 5 * C];
        for ch in 0..C {
            o[ch] = ((p[ch] + p[4 * C + ch]) + 4.0 * (p[C + ch] + p[3 * C + ch]) + 6.0 * p[2 * C + ch]) * S;
        }
    }
}

fn down_row_dyn(pad: &[f32], c: usize, o: &mut [f32]) {
    const S: f32 = 1.0 / 256.0;
    for (x, o) in o.chunks_exact_mut(c).enumerate() {
        let p = &pad[2 * x * c..2 * x * c + 5 * c];
        for ch in 0..c {
            o[ch] = ((p[ch] + p[4 * c + ch]) + 4.0 * (p[c + ch] + p[3 * c + ch]) + 6.0 * p[2 * c + ch]) * S;
        }
    }
}

/// Whether `dst` is a valid EXPAND size for `src` along one axis:
/// `|dst − 2·src| ≤ dst mod 2`.
#[inline]
pub(crate) fn up_len_ok(src: usize, dst: usize) -> bool {
    dst >= 1 && dst.abs_diff(2 * src) <= dst % 2
}

/// EXPAND on raw samples to `dh × dw` (valid sizes assumed), OpenCV's
/// semantics; `post(y, out_row)` runs on every finished output row.
pub(crate) fn pyr_up_raw<P>(src: &[f32], g: Geom, dh: usize, dw: usize, post: P) -> Vec<f32>
where
    P: Fn(usize, &mut [f32]) + Sync,
{
    let (h, w, c) = (g.h, g.w, g.c);
    let row = g.row();
    let drow = dw * c;
    // Source row of virtual row k of the zero-inserted 2h grid (OpenCV:
    // borderInterpolate(2k, 2h, REFLECT_101) / 2).
    let vr = |k: isize| reflect101(2 * k, 2 * h) / 2;
    let mut dst = vec![0.0f32; dh * drow];
    for_each_dst_chunk(&mut dst, drow, dw, |rows, out| {
        let mut pad = vec![0.0f32; (w + 2) * c];
        for (j, y) in rows.enumerate() {
            let sy = (y / 2) as isize;
            let t = &mut pad[c..(w + 1) * c];
            if y % 2 == 0 {
                let (a, m, b) = (vr(sy - 1), vr(sy), vr(sy + 1));
                let (a, m, b) = (&src[a * row..][..row], &src[m * row..][..row], &src[b * row..][..row]);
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
            // Virtual columns −1 and w of the 2w grid, as for rows.
            let (l, r) = (reflect101(-2, 2 * w) / 2, reflect101(2 * w as isize, 2 * w) / 2);
            pad.copy_within((l + 1) * c..(l + 2) * c, 0);
            pad.copy_within((r + 1) * c..(r + 2) * c, (w + 1) * c);
            let o = &mut out[j * drow..(j + 1) * drow];
            match c {
                1 => up_row::<1>(&pad, w, o),
                3 => up_row::<3>(&pad, w, o),
                _ => up_row_dyn(&pad, w, c, o),
            }
            post(y, o);
        }
    });
    dst
}

#[inline(always)]
fn up_row<const C: usize>(pad: &[f32], w: usize, o: &mut [f32]) {
    const S: f32 = 1.0 / 64.0;
    let dw = o.len() / C;
    let full = dw.min(2 * w) / 2;
    let (pairs, rest) = o.split_at_mut(full * 2 * C);
    for (x, o) in pairs.chunks_exact_mut(2 * C).enumerate() {
        let p = &pad[x * C..x * C + 3 * C];
        for ch in 0..C {
            o[ch] = ((p[ch] + p[2 * C + ch]) + 6.0 * p[C + ch]) * S;
            o[C + ch] = (4.0 * (p[C + ch] + p[2 * C + ch])) * S;
        }
    }
    up_tail(pad, w, C, full, rest);
}

fn up_row_dyn(pad: &[f32], w: usize, c: usize, o: &mut [f32]) {
    const S: f32 = 1.0 / 64.0;
    let dw = o.len() / c;
    let full = dw.min(2 * w) / 2;
    let (pairs, rest) = o.split_at_mut(full * 2 * c);
    for (x, o) in pairs.chunks_exact_mut(2 * c).enumerate() {
        let p = &pad[x * c..x * c + 3 * c];
        for ch in 0..c {
            o[ch] = ((p[ch] + p[2 * c + ch]) + 6.0 * p[c + ch]) * S;
            o[c + ch] = (4.0 * (p[c + ch] + p[2 * c + ch])) * S;
        }
    }
    up_tail(pad, w, c, full, rest);
}

/// The last column(s) after the full pairs: `dw = 2w − 1` leaves one even
/// column (source column w − 1); `dw = 2w + 1` repeats column 2w − 1, as
/// OpenCV does.
#[inline(always)]
fn up_tail(pad: &[f32], w: usize, c: usize, full: usize, rest: &mut [f32]) {
    const S: f32 = 1.0 / 64.0;
    if rest.is_empty() {
        return;
    }
    if full < w {
        // dw = 2w − 1: even column 2(w − 1).
        let p = &pad[(w - 1) * c..(w + 2) * c];
        for ch in 0..c {
            rest[ch] = ((p[ch] + p[2 * c + ch]) + 6.0 * p[c + ch]) * S;
        }
    } else {
        let p = &pad[(w - 1) * c..(w + 2) * c];
        for ch in 0..c {
            rest[ch] = (4.0 * (p[c + ch] + p[2 * c + ch])) * S;
        }
    }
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
