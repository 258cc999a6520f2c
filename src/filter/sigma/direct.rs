//! The direct, vectorised sigma filter for 8-bit samples (x86-64).
//!
//! One register holds `L` consecutive centre pixels of a row (32 with AVX2,
//! 16 with SSE2); the kernel scans the `(2w+1)²` window offsets, loading
//! the `L` pixels shifted by each offset. The planes hold the samples
//! biased by `xor 0x80` (as `i8`), so that the signed saturating
//! subtraction gives `d = clamp(q − p, −128, 127)` for centre `p` and
//! neighbour `q`; then
//!
//! ```text
//! t = d + Δ  (wrapping u8),   |q − p| ≤ Δ  ⇔  t ≤ 2Δ  (unsigned),
//! ```
//!
//! for Δ ≤ 126: negative `d + Δ` wraps to `≥ Δ + 128 > 2Δ`, and a saturated
//! `d` (`|q − p| ≥ 128 > Δ`) stays out of range. So subtraction, addition,
//! unsigned max and compare give the in-range mask `m`; the count
//! accumulates `−m` and the sum `t & m`, in bytes, widened to u16 every
//! `⌊255 / 2Δ⌋` offsets. Then `n = Σ m` and `Σ q = n·p + Σ t − n·Δ`,
//! exactly. The window is truncated at the top and bottom by the row range,
//! and at the left and right by a per-column validity mask (the planes carry
//! `w` padding columns each side); only blocks that touch a side pay for
//! that mask.
//!
//! The mean `⌊(2Σq + n) / 2n⌋` (round half up) is computed in `f32`, which
//! is exact here: numerator and denominator are integers below 2²⁴, the
//! exact quotient `x < 256` is either an integer (returned exactly) or at
//! least `1/2n ≥ 2⁻¹²` below the next integer, far more than the rounding
//! error `256·2⁻²⁴`, and correctly rounded division is monotone.
//!
//! Applicability: `Δ ≤ 126` and `2Δ·(2w+1)² ≤ 65535` (u16 sums and counts).

use std::ops::Range;

/// Lanes of the widest kernel (the plane stride is rounded to it).
const MAX_LANES: usize = 32;

/// Whether the direct kernel can run for half window `hw` and integer
/// range `dl` on this machine.
pub(super) fn available(hw: usize, dl: usize) -> bool {
    let win = (2 * hw + 1) * (2 * hw + 1);
    cfg!(target_arch = "x86_64") && dl <= 126 && win <= 65535 && win * 2 * dl <= 65535
}

/// Per-pixel cost of the direct kernel relative to the histogram kernel:
/// whether the direct kernel is expected to be faster.
///
/// Cost model, measured on 640×480 u8 (2-core x86-64 with AVX2, see
/// `benches/filters.rs`): the direct kernel costs about
/// `0.1 ns × (2w+1)²` per pixel and channel with AVX2 (twice that with
/// SSE2), the histogram kernel about `25 ns + 0.1 ns × (2Δ+1)` whatever
/// `w`. The crossover at Δ = 16 is near w = 16 (AVX2) / w = 10 (SSE2).
pub(super) fn faster(hw: usize, dl: usize) -> bool {
    let win = ((2 * hw + 1) * (2 * hw + 1)) as f64;
    let hist = 25.0 + 0.1 * (2 * dl + 1) as f64;
    let per = if avx2() { 0.1 } else { 0.2 };
    per * win <= hist
}

/// Tests set this to run the SSE2 kernel on AVX2 machines (both kernels
/// are exact, so other tests running meanwhile are unaffected).
#[cfg(test)]
pub(super) static FORCE_SSE2: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[inline]
fn avx2() -> bool {
    #[cfg(test)]
    if FORCE_SSE2.load(std::sync::atomic::Ordering::Relaxed) {
        return false;
    }
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// One channel of an image as padded 8-bit planes: `hw` columns of
/// padding each side, the width rounded up to [`MAX_LANES`].
pub(super) struct Planes {
    /// `c` planes of `h` rows of `stride` bytes: the samples `xor 0x80`.
    pub data: Vec<u8>,
    /// 0xFF for the image columns of a padded row, 0 for the padding.
    pub valid: Vec<u8>,
    /// Bytes per padded row.
    pub stride: usize,
}

impl Planes {
    /// Deinterleave `src` (`h × w × c`, values `0..=255`) into planes.
    pub fn new(
        get: impl Fn(usize) -> u8 + Sync,
        h: usize,
        w: usize,
        c: usize,
        hw: usize,
    ) -> Planes {
        let stride = w.div_ceil(MAX_LANES) * MAX_LANES + 2 * hw;
        let mut data = vec![0u8; c * h * stride];
        let rows = crate::parallel::rows_per_task(w).max(1);
        crate::parallel::for_each_chunk_mut(&mut data, rows * stride, |i, chunk| {
            for (k, row) in chunk.chunks_mut(stride).enumerate() {
                let g = i * rows + k;
                let (ch, r) = (g / h, g % h);
                for (x, v) in row[hw..hw + w].iter_mut().enumerate() {
                    *v = get((r * w + x) * c + ch) ^ 0x80;
                }
            }
        });
        let mut valid = vec![0u8; stride];
        valid[hw..hw + w].fill(0xFF);
        Planes {
            data,
            valid,
            stride,
        }
    }
}

/// Everything one row of one channel needs.
pub(super) struct Row<'a> {
    /// The channel's plane (`h` rows of `stride` bytes).
    pub plane: &'a [u8],
    /// See [`Planes::valid`].
    pub valid: &'a [u8],
    /// Bytes per padded row.
    pub stride: usize,
    /// Image width.
    pub w: usize,
    /// Half window.
    pub hw: usize,
    /// Integer range Δ (≤ 126).
    pub dl: usize,
    /// The row.
    pub r: usize,
    /// Rows of the (truncated) window.
    pub rows: Range<usize>,
    /// `thr[win]`: the smallest in-range count accepted for a window of
    /// `win` pixels (`u32::MAX`: never).
    pub thr: &'a [u32],
}

/// Filter one row: `out[x]` gets the mean, or the centre value when the
/// count is too small, in which case `x` is also pushed to `fails`.
pub(super) fn row(job: &Row<'_>, out: &mut [u8], fails: &mut Vec<usize>) {
    let (w, stride, hw) = (job.w, job.stride, job.hw);
    // The bounds every unchecked load of the kernels relies on: windows
    // start at padded column x0 (image column x0 − hw) and read
    // k − 1 + L bytes, x0 < round_up(w, L) ≤ stride − 2hw.
    assert!(job.rows.start < job.rows.end && job.r >= job.rows.start && job.r < job.rows.end);
    assert!(job.plane.len() >= job.rows.end * stride);
    assert!(job.valid.len() == stride && stride >= w.div_ceil(MAX_LANES) * MAX_LANES + 2 * hw);
    assert!(out.len() == w && job.dl <= 126);
    #[cfg(target_arch = "x86_64")]
    {
        if avx2() {
            // SAFETY: AVX2 is available (checked at run time); the bounds
            // the kernel relies on are asserted above.
            unsafe { x86::row_avx2(job, out, fails) }
        } else {
            // SAFETY: SSE2 is part of the x86-64 baseline; bounds as above.
            unsafe { x86::row_sse2(job, out, fails) }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (out, fails);
        unreachable!("the direct kernel is only selected on x86-64 (`available`)");
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::Row;
    use std::arch::x86_64::*;

    /// One row with `L`-lane registers; `$f` are the intrinsics' names.
    macro_rules! row_kernel {
        ($name:ident, $feat:literal, $V:ty, $L:literal,
         $loadu:ident, $storeu:ident, $set1_8:ident, $set1_16:ident, $zero:ident,
         $subs8:ident, $sub8:ident, $add8:ident, $max8:ident, $eq8:ident, $and:ident,
         $add16:ident, $srli16:ident) => {
            /// # Safety
            /// The CPU must support the feature, and `job` must satisfy the
            /// bounds asserted by [`super::row`].
            #[target_feature(enable = $feat)]
            pub(super) unsafe fn $name(job: &Row<'_>, out: &mut [u8], fails: &mut Vec<usize>) {
                const L: usize = $L;
                const H: usize = L / 2;
                let (w, hw, stride, dl) = (job.w, job.hw, job.stride, job.dl);
                let k = 2 * hw + 1;
                let rows_in = job.rows.len();
                // Offsets per byte-sum flush: Σ t over them stays ≤ 255.
                let k1 = if dl == 0 { usize::MAX } else { 255 / (2 * dl) };
                let full_rows = rows_in == k;
                let thr_full = job.thr[k * k];
                let base = job.plane.as_ptr();
                let valid = job.valid.as_ptr();
                let centre_row = job.r * stride + hw;
                let vdl = $set1_8(dl as i8);
                let v2dl = $set1_8((2 * dl) as u8 as i8);
                let lo = $set1_16(0x00FF);
                let mut x0 = 0;
                while x0 < w {
                    let border = x0 < hw || x0 + L + hw > w;
                    // SAFETY (all loads below): `row` asserted that rows
                    // `job.rows` of `stride` bytes lie in the plane, and that
                    // x0 + k − 1 + L ≤ stride (x0 < round_up(w, L)), so every
                    // L-byte load at row·stride + x0 + j, j < k, is in bounds;
                    // `valid` has `stride` bytes.
                    let p = $loadu(base.add(centre_row + x0) as *const $V);
                    let (mut c16e, mut c16o, mut s16e, mut s16o) = ($zero(), $zero(), $zero(), $zero());
                    let (mut c8, mut s8) = ($zero(), $zero());
                    let (mut c8n, mut s8n) = (0usize, 0usize);
                    for yy in job.rows.clone() {
                        if c8n + k > 255 {
                            c16e = $add16(c16e, $and(c8, lo));
                            c16o = $add16(c16o, $srli16(c8, 8));
                            c8 = $zero();
                            c8n = 0;
                        }
                        let q0 = base.add(yy * stride + x0);
                        let mut dx = 0;
                        while dx < k {
                            let end = k.min(dx.saturating_add(k1 - s8n));
                            if border {
                                for j in dx..end {
                                    let q = $loadu(q0.add(j) as *const $V);
                                    let t = $add8($subs8(q, p), vdl);
                                    let m = $eq8($max8(t, v2dl), v2dl);
                                    let m = $and(m, $loadu(valid.add(x0 + j) as *const $V));
                                    s8 = $add8(s8, $and(m, t));
                                    c8 = $sub8(c8, m);
                                }
                            } else {
                                for j in dx..end {
                                    let q = $loadu(q0.add(j) as *const $V);
                                    let t = $add8($subs8(q, p), vdl);
                                    let m = $eq8($max8(t, v2dl), v2dl);
                                    s8 = $add8(s8, $and(m, t));
                                    c8 = $sub8(c8, m);
                                }
                            }
                            s8n += end - dx;
                            dx = end;
                            if s8n == k1 {
                                s16e = $add16(s16e, $and(s8, lo));
                                s16o = $add16(s16o, $srli16(s8, 8));
                                s8 = $zero();
                                s8n = 0;
                            }
                        }
                        c8n += k;
                    }
                    s16e = $add16(s16e, $and(s8, lo));
                    s16o = $add16(s16o, $srli16(s8, 8));
                    c16e = $add16(c16e, $and(c8, lo));
                    c16o = $add16(c16o, $srli16(c8, 8));
                    // Lane i < H holds pixel x0 + 2i, lane H + i pixel x0 + 2i + 1.
                    let mut cnt = [0u16; L];
                    let mut sum = [0u16; L];
                    $storeu(cnt.as_mut_ptr() as *mut $V, c16e);
                    $storeu(cnt.as_mut_ptr().add(H) as *mut $V, c16o);
                    $storeu(sum.as_mut_ptr() as *mut $V, s16e);
                    $storeu(sum.as_mut_ptr().add(H) as *mut $V, s16o);
                    let mut pv = [0u8; L];
                    let mut thr = [thr_full; L];
                    let prow = &job.plane[centre_row + x0..centre_row + x0 + L];
                    for i in 0..H {
                        pv[i] = prow[2 * i] ^ 0x80;
                        pv[H + i] = prow[2 * i + 1] ^ 0x80;
                    }
                    if border || !full_rows {
                        for i in 0..L {
                            let x = x0 + if i < H { 2 * i } else { 2 * (i - H) + 1 };
                            let cols = (x + hw + 1).min(w).saturating_sub(x.saturating_sub(hw));
                            thr[i] = job.thr[(rows_in * cols).min(job.thr.len() - 1)];
                        }
                    }
                    let mut res = [0u8; L];
                    let mut ok = [false; L];
                    for i in 0..L {
                        let n = cnt[i] as i32;
                        let total = n * pv[i] as i32 + sum[i] as i32 - n * dl as i32;
                        let mean = ((2 * total + n) as f32 / (2 * n) as f32) as i32;
                        ok[i] = cnt[i] as u32 >= thr[i];
                        res[i] = if ok[i] { mean as u8 } else { pv[i] };
                    }
                    for i in 0..L {
                        let x = x0 + if i < H { 2 * i } else { 2 * (i - H) + 1 };
                        if x < w {
                            out[x] = res[i];
                            if !ok[i] {
                                fails.push(x);
                            }
                        }
                    }
                    x0 += L;
                }
            }
        };
    }

    row_kernel!(
        row_avx2, "avx2", __m256i, 32, _mm256_loadu_si256, _mm256_storeu_si256,
        _mm256_set1_epi8, _mm256_set1_epi16, _mm256_setzero_si256, _mm256_subs_epi8, _mm256_sub_epi8,
        _mm256_add_epi8, _mm256_max_epu8, _mm256_cmpeq_epi8, _mm256_and_si256,
        _mm256_add_epi16, _mm256_srli_epi16
    );
    row_kernel!(
        row_sse2, "sse2", __m128i, 16, _mm_loadu_si128, _mm_storeu_si128, _mm_set1_epi8,
        _mm_set1_epi16, _mm_setzero_si128, _mm_subs_epi8, _mm_sub_epi8, _mm_add_epi8, _mm_max_epu8,
        _mm_cmpeq_epi8, _mm_and_si128, _mm_add_epi16, _mm_srli_epi16
    );
}
