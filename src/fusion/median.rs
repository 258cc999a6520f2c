//! Median filter on `f32` with replicated borders.

use super::{clamp_index, geom, samples, wide};
use crate::parallel::for_each_dst_chunk;
use crate::{Error, Result};
use ndarray::{Array2, ArrayView2};
use std::sync::OnceLock;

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
/// the minima of the maxima; 5: Batcher's odd–even merge sort of 32 wires
/// restricted to 25 and pruned to the comparators that reach the median);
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
    let r = size / 2;
    let mut dst = vec![0.0f32; h * w];
    for_each_dst_chunk(&mut dst, w, w, |rows, out| {
        wide(
            #[inline(always)]
            || {
                // The `size` source rows of an output row, padded by replication.
                let pw = w + 2 * r;
                let mut padded = vec![0.0f32; size * pw];
                let mut scratch = vec![0.0f32; size * size];
                let mut cols = vec![0.0f32; 3 * pw];
                for (j, y) in rows.enumerate() {
                    for dy in 0..size {
                        let sy = clamp_index(y as isize + dy as isize - r as isize, h);
                        let s = &src[sy * w..(sy + 1) * w];
                        let p = &mut padded[dy * pw..(dy + 1) * pw];
                        p[r..r + w].copy_from_slice(s);
                        p[..r].fill(s[0]);
                        p[r + w..].fill(s[w - 1]);
                    }
                    let o = &mut out[j * w..(j + 1) * w];
                    match size {
                        3 => median3_row(&padded, pw, &mut cols, o),
                        5 if w >= LANES => median5_row(&padded, pw, o),
                        _ => median_generic_row(&padded, pw, size, &mut scratch, o),
                    }
                }
            },
        )
    });
    Array2::from_shape_vec((h, w), dst).map_err(|e| Error::Unsupported(e.to_string()))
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

/// Columns processed together by the 5 × 5 network.
const LANES: usize = 8;

/// A comparator of the pruned 25-wire median network: wires `i < j`, and
/// which outputs are still needed (min to `i`, max to `j`).
#[derive(Clone, Copy)]
struct Cmp {
    i: u8,
    j: u8,
    need_min: bool,
    need_max: bool,
}

/// Batcher's odd–even merge sort on 32 wires, comparators touching wires
/// ≥ 25 dropped (those wires hold +∞), then pruned backwards to what
/// reaches wire 12 (the median of 25).
fn network25() -> &'static [Cmp] {
    static NET: OnceLock<Vec<Cmp>> = OnceLock::new();
    NET.get_or_init(|| {
        let n = 32usize;
        let mut pairs = Vec::new();
        let mut p = 1;
        while p < n {
            let mut k = p;
            while k >= 1 {
                let mut j = k % p;
                while j + k < n {
                    for i in 0..k.min(n - j - k) {
                        if (i + j) / (2 * p) == (i + j + k) / (2 * p) {
                            pairs.push((i + j, i + j + k));
                        }
                    }
                    j += 2 * k;
                }
                k /= 2;
            }
            p *= 2;
        }
        pairs.retain(|&(_, b)| b < 25);
        let mut needed = [false; 25];
        needed[12] = true;
        let mut out = Vec::new();
        for &(a, b) in pairs.iter().rev() {
            let (need_min, need_max) = (needed[a], needed[b]);
            if need_min || need_max {
                needed[a] = true;
                needed[b] = true;
                out.push(Cmp {
                    i: a as u8,
                    j: b as u8,
                    need_min,
                    need_max,
                });
            }
        }
        out.reverse();
        out
    })
}

/// 5 × 5 on blocks of [`LANES`] columns; the last block overlaps the
/// previous one (requires `w >= LANES`).
#[inline(always)]
fn median5_row(padded: &[f32], pw: usize, o: &mut [f32]) {
    let w = o.len();
    let net = network25();
    let mut v = [[0.0f32; LANES]; 25];
    let mut x0 = 0;
    loop {
        let x = x0.min(w - LANES);
        for dy in 0..5 {
            let row = &padded[dy * pw + x..];
            for dx in 0..5 {
                v[dy * 5 + dx].copy_from_slice(&row[dx..dx + LANES]);
            }
        }
        for c in net {
            let (a, b) = (v[c.i as usize], v[c.j as usize]);
            if c.need_min {
                let t = &mut v[c.i as usize];
                for l in 0..LANES {
                    t[l] = mn(a[l], b[l]);
                }
            }
            if c.need_max {
                let t = &mut v[c.j as usize];
                for l in 0..LANES {
                    t[l] = mx(a[l], b[l]);
                }
            }
        }
        o[x..x + LANES].copy_from_slice(&v[12]);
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
    fn network25_selects_the_median() {
        // LCG data with many ties; compare with sorting.
        let mut s = 12345u64;
        for _ in 0..2000 {
            let mut v = [[0.0f32; LANES]; 25];
            for wire in v.iter_mut() {
                for l in wire.iter_mut() {
                    s = s
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    *l = ((s >> 40) % 17) as f32;
                }
            }
            let mut want = [0.0f32; LANES];
            for l in 0..LANES {
                let mut col: Vec<f32> = v.iter().map(|w| w[l]).collect();
                col.sort_by(|a, b| a.total_cmp(b));
                want[l] = col[12];
            }
            for c in network25() {
                let (a, b) = (v[c.i as usize], v[c.j as usize]);
                for l in 0..LANES {
                    if c.need_min {
                        v[c.i as usize][l] = mn(a[l], b[l]);
                    }
                    if c.need_max {
                        v[c.j as usize][l] = mx(a[l], b[l]);
                    }
                }
            }
            assert_eq!(v[12], want);
        }
    }
}
