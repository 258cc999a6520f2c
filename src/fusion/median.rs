//! Median filter on `f32` with replicated borders.

use super::{clamp_index, geom, samples, wide};
use crate::parallel::for_each_dst_chunk;
use crate::{Error, Result};
use ndarray::{Array2, ArrayView2};

#[inline(always)]
fn mn(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

#[inline(always)]
fn mx(a: f32, b: f32) -> f32 {
    if a < b {
        b
    } else {
        a
    }
}

/// Median filter of a finite `f32` `(H, W)` image over the `size × size`
/// square (odd `size`; 1 copies), border replicated — equal to
/// `scipy.ndimage.median_filter(image, size, mode="nearest")`.
///
/// The result is exact: every output is an element of its window. Sizes 3
/// and 5 use branch-free min/max networks vectorised across columns (3: the
/// column-sort network, median of the maxima of the minima, the medians and
/// the minima of the maxima; 5: each column of five sorted once per output
/// row, then a 60-comparator network on the 5 sorted columns of a window);
/// other sizes select the middle element of the gathered window
/// ([`slice::select_nth_unstable_by`] with [`f32::total_cmp`]). Inputs must
/// be finite (NaN has no median; the Python layer checks): with NaN the
/// result is unspecified but never a panic.
///
/// # Errors
/// [`Error::Empty`] for no pixel, [`Error::Parameter`] for an even size or 0.
///
/// ```
/// use chromaseg::fusion::median_filter;
/// let img = ndarray::array![[1.0f32, 1.0, 1.0], [1.0, 9.0, 1.0], [1.0, 1.0, 2.0]];
/// let out = median_filter(img.view(), 3).unwrap();
/// assert_eq!(out[[1, 1]], 1.0);
/// ```
pub fn median_filter(image: ArrayView2<'_, f32>, size: usize) -> Result<Array2<f32>> {
    let g = geom(image.shape(), "image")?;
    if size == 0 || size % 2 == 0 {
        return Err(Error::param("size", format!("must be odd and >= 1, got {size}")));
    }
    if size > 1001 {
        return Err(Error::param("size", format!("must be <= 1001, got {size}")));
    }
    let src = samples(&image);
    let (h, w) = (g.h, g.w);
    if size == 1 {
        return Array2::from_shape_vec((h, w), src.to_vec()).map_err(|e| Error::Unsupported(e.to_string()));
    }
    let mut dst = vec![0.0f32; h * w];
    median_into(&src, h, w, size, &mut dst);
    Array2::from_shape_vec((h, w), dst).map_err(|e| Error::Unsupported(e.to_string()))
}

/// The kernel of [`median_filter`] on unchecked inputs: `src` an `h × w`
/// plane, `size` odd and ≥ 3, `dst` of `h · w` samples (all written).
pub(crate) fn median_into(src: &[f32], h: usize, w: usize, size: usize, dst: &mut [f32]) {
    let r = size / 2;
    for_each_dst_chunk(dst, w, w, |rows, out| {
        wide(
            #[inline(always)]
            || {
                // The `size` source rows of an output row, padded by replication.
                let pw = w + 2 * r;
                let mut padded = vec![0.0f32; size * pw];
                let mut scratch = vec![0.0f32; size * size];
                let mut cols = vec![0.0f32; 3 * pw];
                for (j, y) in rows.enumerate() {
                    let o = &mut out[j * w..(j + 1) * w];
                    if size == 5 {
                        let row = |dy: isize| {
                            let sy = clamp_index(y as isize + dy, h);
                            &src[sy * w..(sy + 1) * w]
                        };
                        let rows5 = [row(-2), row(-1), row(0), row(1), row(2)];
                        sort5_cols(&rows5, &mut padded, pw);
                        median5_row(&padded, pw, o);
                        continue;
                    }
                    for dy in 0..size {
                        let sy = clamp_index(y as isize + dy as isize - r as isize, h);
                        let s = &src[sy * w..(sy + 1) * w];
                        let p = &mut padded[dy * pw..(dy + 1) * pw];
                        p[r..r + w].copy_from_slice(s);
                        p[..r].fill(s[0]);
                        p[r + w..].fill(s[w - 1]);
                    }
                    match size {
                        3 => median3_row(&padded, pw, &mut cols, o),
                        _ => median_generic_row(&padded, pw, size, &mut scratch, o),
                    }
                }
            },
        )
    });
}

/// 3 × 3: sort each padded column, then med3(max3 lo, med3 mid, min3 hi).
#[inline(always)]
fn median3_row(padded: &[f32], pw: usize, cols: &mut [f32], o: &mut [f32]) {
    let w = o.len();
    let (r0, rest) = padded.split_at(pw);
    let (r1, r2) = rest.split_at(pw);
    let (lo, rest) = cols.split_at_mut(pw);
    let (md, hi) = rest.split_at_mut(pw);
    for p in 0..pw {
        let (a, b, c) = (r0[p], r1[p], r2[p]);
        let (a, b) = (mn(a, b), mx(a, b));
        let (b, c) = (mn(b, c), mx(b, c));
        let (a, b) = (mn(a, b), mx(a, b));
        lo[p] = a;
        md[p] = b;
        hi[p] = c;
    }
    let (l0, l1, l2) = (&lo[..w], &lo[1..w + 1], &lo[2..w + 2]);
    let (m0, m1, m2) = (&md[..w], &md[1..w + 1], &md[2..w + 2]);
    let (h0, h1, h2) = (&hi[..w], &hi[1..w + 1], &hi[2..w + 2]);
    for x in 0..w {
        let a = mx(mx(l0[x], l1[x]), l2[x]);
        let c = mn(mn(h0[x], h1[x]), h2[x]);
        let (p, q, s) = (m0[x], m1[x], m2[x]);
        let b = mx(mn(p, q), mn(mx(p, q), s));
        o[x] = mx(mn(a, b), mn(mx(a, b), c));
    }
}

/// Columns processed together by the 5 × 5 network (one AVX2 vector).
const LANES: usize = 8;

/// Compare-exchange of wires `$a < $b`: min to `$a`, max to `$b`.
macro_rules! cx {
    ($v:ident, $mn:ident, $mx:ident, $a:literal, $b:literal) => {{
        let (x, y) = ($v[$a], $v[$b]);
        $v[$a] = $mn(x, y);
        $v[$b] = $mx(x, y);
    }};
}
/// Half comparator whose max is never read: min to `$a`.
macro_rules! lo {
    ($v:ident, $mn:ident, $a:literal, $b:literal) => {{
        $v[$a] = $mn($v[$a], $v[$b]);
    }};
}
/// Half comparator whose min is never read: max to `$b`.
macro_rules! hi {
    ($v:ident, $mx:ident, $a:literal, $b:literal) => {{
        $v[$b] = $mx($v[$a], $v[$b]);
    }};
}

/// The median (left in wire 12) of the 5 × 5 window held in `$v`, wire
/// `5·i + j` = rank `i` of column `j`, each column already sorted
/// ascending. The network sorts the five rank rows, keeps the 13 elements
/// of the doubly sorted matrix that can still be the median (six are
/// provably smaller, six provably larger) and selects their middle one
/// with Batcher's odd–even merge network on 16 wires; it was then pruned
/// greedily to 60 comparators (96 min/max) while staying exact on every
/// 0–1 input with sorted columns, which by the 0–1 principle proves it for
/// all inputs with sorted columns (re-checked by the unit test below).
macro_rules! median25_sorted_cols {
    ($v:ident, $mn:ident, $mx:ident) => {{
        cx!($v, $mn, $mx, 0, 1);
        cx!($v, $mn, $mx, 3, 4);
        hi!($v, $mx, 2, 3);
        hi!($v, $mx, 0, 3);
        cx!($v, $mn, $mx, 1, 4);
        hi!($v, $mx, 1, 3);
        cx!($v, $mn, $mx, 5, 6);
        cx!($v, $mn, $mx, 8, 9);
        cx!($v, $mn, $mx, 7, 9);
        cx!($v, $mn, $mx, 7, 8);
        hi!($v, $mx, 5, 8);
        cx!($v, $mn, $mx, 6, 9);
        cx!($v, $mn, $mx, 6, 8);
        hi!($v, $mx, 6, 7);
        cx!($v, $mn, $mx, 10, 11);
        cx!($v, $mn, $mx, 13, 14);
        cx!($v, $mn, $mx, 12, 14);
        cx!($v, $mn, $mx, 10, 13);
        hi!($v, $mx, 10, 12);
        lo!($v, $mn, 11, 14);
        cx!($v, $mn, $mx, 15, 16);
        cx!($v, $mn, $mx, 18, 19);
        cx!($v, $mn, $mx, 17, 18);
        cx!($v, $mn, $mx, 15, 18);
        cx!($v, $mn, $mx, 15, 17);
        lo!($v, $mn, 16, 19);
        lo!($v, $mn, 16, 18);
        cx!($v, $mn, $mx, 16, 17);
        cx!($v, $mn, $mx, 20, 21);
        cx!($v, $mn, $mx, 23, 24);
        cx!($v, $mn, $mx, 20, 23);
        lo!($v, $mn, 21, 24);
        lo!($v, $mn, 21, 23);
        lo!($v, $mn, 21, 22);
        cx!($v, $mn, $mx, 3, 4);
        cx!($v, $mn, $mx, 9, 11);
        cx!($v, $mn, $mx, 12, 13);
        cx!($v, $mn, $mx, 17, 20);
        hi!($v, $mx, 3, 7);
        cx!($v, $mn, $mx, 4, 8);
        cx!($v, $mn, $mx, 9, 12);
        lo!($v, $mn, 11, 13);
        cx!($v, $mn, $mx, 4, 7);
        cx!($v, $mn, $mx, 11, 12);
        cx!($v, $mn, $mx, 4, 11);
        hi!($v, $mx, 7, 9);
        cx!($v, $mn, $mx, 8, 11);
        cx!($v, $mn, $mx, 17, 21);
        cx!($v, $mn, $mx, 8, 9);
        cx!($v, $mn, $mx, 11, 12);
        cx!($v, $mn, $mx, 16, 17);
        lo!($v, $mn, 20, 21);
        hi!($v, $mx, 4, 16);
        lo!($v, $mn, 8, 20);
        hi!($v, $mx, 9, 15);
        lo!($v, $mn, 11, 16);
        lo!($v, $mn, 12, 17);
        hi!($v, $mx, 8, 11);
        lo!($v, $mn, 12, 15);
        hi!($v, $mx, 11, 12);
    }};
}

/// The five source rows of an output row (`w` samples each) sorted
/// element-wise into the five rank rows of `sorted` (`pw = w + 4` samples
/// each, the optimal 9-comparator network), at offset 2, with the two
/// replicated border columns on each side copied (a replicated column
/// sorts to the same ranks): `sorted[i·pw + 2 + x]` is rank `i` of column `x`.
#[inline(always)]
fn sort5_cols(rows: &[&[f32]; 5], sorted: &mut [f32], pw: usize) {
    let w = pw - 4;
    let (r0, rest) = sorted.split_at_mut(pw);
    let (r1, rest) = rest.split_at_mut(pw);
    let (r2, rest) = rest.split_at_mut(pw);
    let (r3, r4) = rest.split_at_mut(pw);
    let r4 = &mut r4[..pw];
    let (s0, s1, s2, s3, s4) = (
        &rows[0][..w],
        &rows[1][..w],
        &rows[2][..w],
        &rows[3][..w],
        &rows[4][..w],
    );
    {
        let (r0, r1, r2, r3, r4) = (
            &mut r0[2..2 + w],
            &mut r1[2..2 + w],
            &mut r2[2..2 + w],
            &mut r3[2..2 + w],
            &mut r4[2..2 + w],
        );
        for p in 0..w {
            let mut v = [s0[p], s1[p], s2[p], s3[p], s4[p]];
            cx!(v, mn, mx, 0, 1);
            cx!(v, mn, mx, 3, 4);
            cx!(v, mn, mx, 2, 4);
            cx!(v, mn, mx, 2, 3);
            cx!(v, mn, mx, 0, 3);
            cx!(v, mn, mx, 0, 2);
            cx!(v, mn, mx, 1, 4);
            cx!(v, mn, mx, 1, 3);
            cx!(v, mn, mx, 1, 2);
            r0[p] = v[0];
            r1[p] = v[1];
            r2[p] = v[2];
            r3[p] = v[3];
            r4[p] = v[4];
        }
    }
    for r in [r0, r1, r2, r3, r4] {
        let (first, last) = (r[2], r[w + 1]);
        r[..2].fill(first);
        r[w + 2..].fill(last);
    }
}

/// 5 × 5 of one output row from the rank rows of [`sort5_cols`] (each
/// sorted column is shared by the five windows that contain it).
#[inline(always)]
fn median5_row(padded: &[f32], pw: usize, o: &mut [f32]) {
    let w = o.len();
    #[cfg(target_arch = "x86_64")]
    {
        if w >= LANES && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { median5_row_avx2(padded, pw, o) };
            return;
        }
    }
    for (x, o) in o.iter_mut().enumerate() {
        let mut v = [0.0f32; 25];
        for i in 0..5 {
            v[i * 5..i * 5 + 5].copy_from_slice(&padded[i * pw + x..i * pw + x + 5]);
        }
        median25_sorted_cols!(v, mn, mx);
        *o = v[12];
    }
}

/// [`median5_row`]'s network on blocks of [`LANES`] columns; the last block
/// overlaps the previous one (requires `w >= LANES`). `_mm256_min_ps(a, b)`
/// is `a < b ? a : b` and `_mm256_max_ps(b, a)` is `b > a ? b : a`, i.e.
/// exactly [`mn`] and [`mx`], so the result is the scalar path's, bit for
/// bit.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn median5_row_avx2(sorted: &[f32], pw: usize, o: &mut [f32]) {
    use std::arch::x86_64::{__m256, _mm256_loadu_ps, _mm256_max_ps, _mm256_min_ps, _mm256_storeu_ps};
    #[inline]
    #[target_feature(enable = "avx2")]
    fn vmn(a: __m256, b: __m256) -> __m256 {
        _mm256_min_ps(a, b)
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    fn vmx(a: __m256, b: __m256) -> __m256 {
        _mm256_max_ps(b, a)
    }
    let w = o.len();
    assert!(w >= LANES && sorted.len() >= 5 * pw && pw >= w + 4);
    let mut x0 = 0;
    loop {
        let x = x0.min(w - LANES);
        // SAFETY: x + j + LANES ≤ w + 4 ≤ pw for j ≤ 4, so every load stays
        // inside row i of `sorted` (asserted above); the store covers
        // o[x..x + LANES] with x + LANES ≤ w.
        unsafe {
            let mut v: [__m256; 25] = [std::mem::zeroed(); 25];
            for i in 0..5 {
                let row = sorted.as_ptr().add(i * pw + x);
                for j in 0..5 {
                    v[i * 5 + j] = _mm256_loadu_ps(row.add(j));
                }
            }
            median25_sorted_cols!(v, vmn, vmx);
            _mm256_storeu_ps(o.as_mut_ptr().add(x), v[12]);
        }
        if x + LANES >= w {
            break;
        }
        x0 += LANES;
    }
}

/// Any odd size: gather the window and select its middle element.
fn median_generic_row(padded: &[f32], pw: usize, size: usize, scratch: &mut [f32], o: &mut [f32]) {
    let mid = size * size / 2;
    for (x, o) in o.iter_mut().enumerate() {
        for dy in 0..size {
            scratch[dy * size..(dy + 1) * size].copy_from_slice(&padded[dy * pw + x..dy * pw + x + size]);
        }
        let (_, m, _) = scratch.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
        *o = *m;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn network_selects_the_median_of_sorted_columns() {
        // LCG data with many ties; columns sorted as `median5_row` does,
        // then compared with sorting the 25 values.
        let mut s = 12345u64;
        for _ in 0..20000 {
            let mut rows = [0.0f32; 25];
            for r in rows.iter_mut() {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                *r = ((s >> 40) % 17) as f32;
            }
            let mut want = rows.to_vec();
            want.sort_by(|a, b| a.total_cmp(b));
            // rows[i * 5 + j]: row i, column j; one window (w = 1, pw = 5,
            // sorted column at offset 2 replicated on both sides).
            let mut v = [0.0f32; 25];
            for j in 0..5 {
                let col: [&[f32]; 5] = std::array::from_fn(|i| &rows[i * 5 + j..i * 5 + j + 1]);
                let mut sorted = [0.0f32; 25];
                sort5_cols(&col, &mut sorted, 5);
                for i in 0..5 {
                    v[i * 5 + j] = sorted[i * 5 + 2];
                }
            }
            median25_sorted_cols!(v, mn, mx);
            assert_eq!(v[12], want[12]);
        }
    }
}
