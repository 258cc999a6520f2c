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
//! `d` (`|q − p| ≥ 128 > Δ`) stays out of range. The kernel accumulates
//! `u = min(t, C)`, `C = 2Δ + 1`, and the number of lanes with `u = C`
//! (out of range). For Δ ≤ 63 (the usual case) the addition is saved: with
//! `lo = max(p − Δ, 0)` and `hi = min(p + Δ, 255)` per lane,
//! `t = sat(q − lo)` and `C = hi − lo + 1 ≤ 127`, so that again
//! `lo ≤ q ≤ hi ⇔ t < C` (negative `t` reads as `≥ 128`, and a saturated
//! 127 is `≥ C`): five operations per offset and register (saturating
//! subtraction, min, add, compare, subtract). Bytes are widened to u16
//! every `⌊255 / (2Δ+1)⌋` offsets. Then `n = offsets − out` and
//! `Σ_S t = Σ u − C·out`, so `Σ_S q = n·b + Σ_S t` with `b = lo` (or
//! `p − Δ`), exactly. The window is truncated at the top and bottom by the
//! row range, and at the left and right by padding columns that force
//! `u = C` (`min(max(t, 0xFF), C)`; the planes carry `w` of them each
//! side); only blocks that touch a side pay for that (one max).
//!
//! The mean rounded half up, `b + ⌊Σ_S t / n + ½⌋`, is computed in
//! `f32`, vectorised, which is exact here: `Σ_S t + n/2` and `n` are exact
//! (below 2²⁴), the exact quotient `x < 256` is either an integer (returned
//! exactly) or at least `1/2n ≥ 2⁻¹⁶` below the next integer (n < 2¹⁵), more
//! than the rounding error `256·2⁻²⁴`, and correctly rounded division is
//! monotone.
//!
//! Applicability: `Δ ≤ 126`, `(2w+1)² ≤ 32767` and `(2Δ+1)·(2w+1)² ≤ 65535`
//! (u16 sums and counts, signed u16 compares).

use std::ops::Range;

/// Lanes of the widest kernel (the plane stride is rounded to it).
const MAX_LANES: usize = 32;

/// Whether the direct kernel can run for half window `hw` and integer
/// range `dl` on this machine.
pub(super) fn available(hw: usize, dl: usize) -> bool {
    let win = (2 * hw + 1) * (2 * hw + 1);
    cfg!(target_arch = "x86_64") && dl <= 126 && win <= 32767 && win * (2 * dl + 1) <= 65535
}

/// Whether the direct kernel is expected to be faster than the sliding
/// histograms, by a cost model per pixel and channel measured at 640×480
/// (the `sigma_calibrate` ignored test of `sigma.rs`, 2-core x86-64):
/// direct ≈ 0.015 ns × (2w+1)² with AVX2 (0.03 ns with SSE2), histograms
/// ≈ 15 ns + 0.1 ns × (2Δ+1) whatever `w`. At Δ = 16 the direct kernel is
/// chosen up to w = 16 (AVX2) / w = 11 (SSE2); larger windows keep the
/// w-independent histograms.
pub(super) fn faster(hw: usize, dl: usize) -> bool {
    let win = ((2 * hw + 1) * (2 * hw + 1)) as f64;
    let hist = 15.0 + 0.1 * (2 * dl + 1) as f64;
    let per = if avx2() { 0.015 } else { 0.03 };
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
    /// Per padded column: 0 for image columns, 0xFF for the padding (the
    /// kernel's `max` then forces "out of range").
    pub pad: Vec<u8>,
    /// Bytes per padded row.
    pub stride: usize,
}

impl Planes {
    /// Deinterleave `src` (`h × w × c` 8-bit samples) into biased planes.
    pub fn new<T: crate::sample::Sample>(src: &[T], h: usize, w: usize, c: usize, hw: usize) -> Planes {
        let stride = w.div_ceil(MAX_LANES) * MAX_LANES + 2 * hw;
        let mut data = vec![0u8; c * h * stride];
        let rows = crate::parallel::rows_per_task(w).max(1);
        crate::parallel::for_each_chunk_mut(&mut data, rows * stride, |i, chunk| {
            for (k, row) in chunk.chunks_mut(stride).enumerate() {
                let g = i * rows + k;
                let (ch, r) = (g / h, g % h);
                let srow = &src[r * w * c..(r + 1) * w * c];
                let drow = &mut row[hw..hw + w];
                match c {
                    1 => gather::<T, 1>(srow, ch, drow),
                    2 => gather::<T, 2>(srow, ch, drow),
                    3 => gather::<T, 3>(srow, ch, drow),
                    4 => gather::<T, 4>(srow, ch, drow),
                    _ => {
                        for (d, px) in drow.iter_mut().zip(srow.chunks_exact(c)) {
                            *d = px[ch].index() as u8 ^ 0x80;
                        }
                    }
                }
            }
        });
        let mut pad = vec![0xFFu8; stride];
        pad[hw..hw + w].fill(0);
        Planes { data, pad, stride }
    }
}

/// Channel `ch` of a row of `C`-channel pixels, biased, into `dst` (a
/// constant `C` lets the loop vectorise; with AVX2 when available).
fn gather<T: crate::sample::Sample, const C: usize>(src: &[T], ch: usize, dst: &mut [u8]) {
    #[inline(always)]
    fn body<T: crate::sample::Sample, const C: usize>(src: &[T], ch: usize, dst: &mut [u8]) {
        for (d, px) in dst.iter_mut().zip(src.chunks_exact(C)) {
            *d = px[ch].index() as u8 ^ 0x80;
        }
    }
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn with_avx2<T: crate::sample::Sample, const C: usize>(src: &[T], ch: usize, dst: &mut [u8]) {
        body::<T, C>(src, ch, dst)
    }
    #[cfg(target_arch = "x86_64")]
    if avx2() {
        // SAFETY: AVX2 is available (checked at run time); the function is
        // safe code otherwise.
        return unsafe { with_avx2::<T, C>(src, ch, dst) };
    }
    body::<T, C>(src, ch, dst)
}

/// Channel `ch` of a row of `C`-channel pixels from `src` (vectorised as
/// [`gather`]).
pub(super) fn scatter<T: crate::sample::Sample, const C: usize>(src: &[u8], ch: usize, dst: &mut [T]) {
    #[inline(always)]
    fn body<T: crate::sample::Sample, const C: usize>(src: &[u8], ch: usize, dst: &mut [T]) {
        for (px, &v) in dst.chunks_exact_mut(C).zip(src) {
            px[ch] = T::from_raw(v as u32);
        }
    }
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn with_avx2<T: crate::sample::Sample, const C: usize>(src: &[u8], ch: usize, dst: &mut [T]) {
        body::<T, C>(src, ch, dst)
    }
    #[cfg(target_arch = "x86_64")]
    if avx2() {
        // SAFETY: AVX2 is available (checked at run time).
        return unsafe { with_avx2::<T, C>(src, ch, dst) };
    }
    body::<T, C>(src, ch, dst)
}

/// Everything one row of one channel needs.
pub(super) struct Row<'a> {
    /// The channel's plane (`h` rows of `stride` bytes).
    pub plane: &'a [u8],
    /// See [`Planes::pad`].
    pub pad: &'a [u8],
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

/// Filter one row: `out[x]` (for `x < w`; `out` has `round_up(w, 32)`
/// bytes) gets the mean, or the centre value when the count is too small;
/// with `want_fails`, such `x` are also pushed to `fails`.
pub(super) fn row(job: &Row<'_>, out: &mut [u8], want_fails: bool, fails: &mut Vec<usize>) {
    let (w, stride, hw) = (job.w, job.stride, job.hw);
    // The bounds every unchecked load and store of the kernels relies on:
    // windows start at padded column x0 (image column x0 − hw) and read
    // k − 1 + L bytes, with x0 < round_up(w, L) ≤ stride − 2hw.
    assert!(job.rows.start < job.rows.end && job.r >= job.rows.start && job.r < job.rows.end);
    assert!(job.plane.len() >= job.rows.end * stride);
    assert!(job.pad.len() == stride && stride >= w.div_ceil(MAX_LANES) * MAX_LANES + 2 * hw);
    assert!(out.len() >= w.div_ceil(MAX_LANES) * MAX_LANES);
    assert!(available(hw, job.dl) && !job.thr.is_empty());
    #[cfg(target_arch = "x86_64")]
    {
        if avx2() {
            // SAFETY: AVX2 is available (checked at run time); the bounds
            // the kernel relies on are asserted above.
            unsafe { x86::row_avx2(job, out, want_fails, fails) }
        } else {
            // SAFETY: SSE2 is part of the x86-64 baseline; bounds as above.
            unsafe { x86::row_sse2(job, out, want_fails, fails) }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (out, want_fails, fails);
        unreachable!("the direct kernel is only selected on x86-64 (`available`)");
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::Row;
    use std::arch::x86_64::*;

    /// The operations of the kernel on one register of bytes / u16 lanes.
    /// Every method is `unsafe`: the caller must have the instruction set
    /// (they are only inlined into the `target_feature` functions below) and
    /// pointers must be valid for a register's bytes.
    trait Vector: Copy {
        const LANES: usize;
        unsafe fn load(p: *const u8) -> Self;
        unsafe fn store(self, p: *mut u8);
        unsafe fn splat8(v: u8) -> Self;
        unsafe fn splat16(v: u16) -> Self;
        unsafe fn zero() -> Self;
        unsafe fn subs_i8(self, o: Self) -> Self;
        unsafe fn subs_u8(self, o: Self) -> Self;
        unsafe fn adds_u8(self, o: Self) -> Self;
        unsafe fn add8(self, o: Self) -> Self;
        unsafe fn sub8(self, o: Self) -> Self;
        unsafe fn min_u8(self, o: Self) -> Self;
        unsafe fn max_u8(self, o: Self) -> Self;
        unsafe fn eq8(self, o: Self) -> Self;
        unsafe fn and(self, o: Self) -> Self;
        unsafe fn or(self, o: Self) -> Self;
        /// `!self & o`.
        unsafe fn andnot(self, o: Self) -> Self;
        unsafe fn add16(self, o: Self) -> Self;
        unsafe fn sub16(self, o: Self) -> Self;
        unsafe fn mullo16(self, o: Self) -> Self;
        unsafe fn gt_i16(self, o: Self) -> Self;
        unsafe fn shr16_8(self) -> Self;
        unsafe fn shl16_8(self) -> Self;
        unsafe fn movemask8(self) -> u32;
        /// `⌊st / n + ½⌋` per u16 lane (`st`, `n` < 2¹⁵), exact via f32.
        unsafe fn round_div16(st: Self, n: Self) -> Self;
    }

    /// `LANES`-byte registers (AVX2).
    #[derive(Clone, Copy)]
    pub(super) struct Avx2(__m256i);

    impl Vector for Avx2 {
        const LANES: usize = 32;
        #[inline(always)]
        unsafe fn load(p: *const u8) -> Self {
            Avx2(_mm256_loadu_si256(p as *const __m256i))
        }
        #[inline(always)]
        unsafe fn store(self, p: *mut u8) {
            _mm256_storeu_si256(p as *mut __m256i, self.0)
        }
        #[inline(always)]
        unsafe fn splat8(v: u8) -> Self {
            Avx2(_mm256_set1_epi8(v as i8))
        }
        #[inline(always)]
        unsafe fn splat16(v: u16) -> Self {
            Avx2(_mm256_set1_epi16(v as i16))
        }
        #[inline(always)]
        unsafe fn zero() -> Self {
            Avx2(_mm256_setzero_si256())
        }
        #[inline(always)]
        unsafe fn subs_i8(self, o: Self) -> Self {
            Avx2(_mm256_subs_epi8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn subs_u8(self, o: Self) -> Self {
            Avx2(_mm256_subs_epu8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn adds_u8(self, o: Self) -> Self {
            Avx2(_mm256_adds_epu8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn add8(self, o: Self) -> Self {
            Avx2(_mm256_add_epi8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn sub8(self, o: Self) -> Self {
            Avx2(_mm256_sub_epi8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn min_u8(self, o: Self) -> Self {
            Avx2(_mm256_min_epu8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn max_u8(self, o: Self) -> Self {
            Avx2(_mm256_max_epu8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn eq8(self, o: Self) -> Self {
            Avx2(_mm256_cmpeq_epi8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn and(self, o: Self) -> Self {
            Avx2(_mm256_and_si256(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn or(self, o: Self) -> Self {
            Avx2(_mm256_or_si256(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn andnot(self, o: Self) -> Self {
            Avx2(_mm256_andnot_si256(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn add16(self, o: Self) -> Self {
            Avx2(_mm256_add_epi16(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn sub16(self, o: Self) -> Self {
            Avx2(_mm256_sub_epi16(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn mullo16(self, o: Self) -> Self {
            Avx2(_mm256_mullo_epi16(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn gt_i16(self, o: Self) -> Self {
            Avx2(_mm256_cmpgt_epi16(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn shr16_8(self) -> Self {
            Avx2(_mm256_srli_epi16::<8>(self.0))
        }
        #[inline(always)]
        unsafe fn shl16_8(self) -> Self {
            Avx2(_mm256_slli_epi16::<8>(self.0))
        }
        #[inline(always)]
        unsafe fn movemask8(self) -> u32 {
            _mm256_movemask_epi8(self.0) as u32
        }
        #[inline(always)]
        unsafe fn round_div16(st: Self, n: Self) -> Self {
            let z = _mm256_setzero_si256();
            let half = _mm256_set1_ps(0.5);
            let q = |s: __m256i, n: __m256i| {
                let nf = _mm256_cvtepi32_ps(n);
                let num = _mm256_add_ps(_mm256_cvtepi32_ps(s), _mm256_mul_ps(nf, half));
                _mm256_cvttps_epi32(_mm256_div_ps(num, nf))
            };
            let lo = q(_mm256_unpacklo_epi16(st.0, z), _mm256_unpacklo_epi16(n.0, z));
            let hi = q(_mm256_unpackhi_epi16(st.0, z), _mm256_unpackhi_epi16(n.0, z));
            // In-lane unpacks then an in-lane pack: the lane order is kept.
            Avx2(_mm256_packs_epi32(lo, hi))
        }
    }

    /// `LANES`-byte registers (SSE2).
    #[derive(Clone, Copy)]
    pub(super) struct Sse2(__m128i);

    impl Vector for Sse2 {
        const LANES: usize = 16;
        #[inline(always)]
        unsafe fn load(p: *const u8) -> Self {
            Sse2(_mm_loadu_si128(p as *const __m128i))
        }
        #[inline(always)]
        unsafe fn store(self, p: *mut u8) {
            _mm_storeu_si128(p as *mut __m128i, self.0)
        }
        #[inline(always)]
        unsafe fn splat8(v: u8) -> Self {
            Sse2(_mm_set1_epi8(v as i8))
        }
        #[inline(always)]
        unsafe fn splat16(v: u16) -> Self {
            Sse2(_mm_set1_epi16(v as i16))
        }
        #[inline(always)]
        unsafe fn zero() -> Self {
            Sse2(_mm_setzero_si128())
        }
        #[inline(always)]
        unsafe fn subs_i8(self, o: Self) -> Self {
            Sse2(_mm_subs_epi8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn subs_u8(self, o: Self) -> Self {
            Sse2(_mm_subs_epu8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn adds_u8(self, o: Self) -> Self {
            Sse2(_mm_adds_epu8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn add8(self, o: Self) -> Self {
            Sse2(_mm_add_epi8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn sub8(self, o: Self) -> Self {
            Sse2(_mm_sub_epi8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn min_u8(self, o: Self) -> Self {
            Sse2(_mm_min_epu8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn max_u8(self, o: Self) -> Self {
            Sse2(_mm_max_epu8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn eq8(self, o: Self) -> Self {
            Sse2(_mm_cmpeq_epi8(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn and(self, o: Self) -> Self {
            Sse2(_mm_and_si128(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn or(self, o: Self) -> Self {
            Sse2(_mm_or_si128(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn andnot(self, o: Self) -> Self {
            Sse2(_mm_andnot_si128(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn add16(self, o: Self) -> Self {
            Sse2(_mm_add_epi16(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn sub16(self, o: Self) -> Self {
            Sse2(_mm_sub_epi16(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn mullo16(self, o: Self) -> Self {
            Sse2(_mm_mullo_epi16(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn gt_i16(self, o: Self) -> Self {
            Sse2(_mm_cmpgt_epi16(self.0, o.0))
        }
        #[inline(always)]
        unsafe fn shr16_8(self) -> Self {
            Sse2(_mm_srli_epi16::<8>(self.0))
        }
        #[inline(always)]
        unsafe fn shl16_8(self) -> Self {
            Sse2(_mm_slli_epi16::<8>(self.0))
        }
        #[inline(always)]
        unsafe fn movemask8(self) -> u32 {
            _mm_movemask_epi8(self.0) as u32
        }
        #[inline(always)]
        unsafe fn round_div16(st: Self, n: Self) -> Self {
            let z = _mm_setzero_si128();
            let half = _mm_set1_ps(0.5);
            let q = |s: __m128i, n: __m128i| {
                let nf = _mm_cvtepi32_ps(n);
                let num = _mm_add_ps(_mm_cvtepi32_ps(s), _mm_mul_ps(nf, half));
                _mm_cvttps_epi32(_mm_div_ps(num, nf))
            };
            let lo = q(_mm_unpacklo_epi16(st.0, z), _mm_unpacklo_epi16(n.0, z));
            let hi = q(_mm_unpackhi_epi16(st.0, z), _mm_unpackhi_epi16(n.0, z));
            // In-lane unpacks then an in-lane pack: the lane order is kept.
            Sse2(_mm_packs_epi32(lo, hi))
        }
    }

    /// # Safety
    /// The CPU must support AVX2 and `job` must satisfy the bounds asserted
    /// by [`super::row`].
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn row_avx2(job: &Row<'_>, out: &mut [u8], want_fails: bool, fails: &mut Vec<usize>) {
        // SAFETY: forwarded from the caller.
        unsafe {
            if job.dl <= 63 {
                kernel::<Avx2, true>(job, out, want_fails, fails)
            } else {
                kernel::<Avx2, false>(job, out, want_fails, fails)
            }
        }
    }

    /// # Safety
    /// `job` must satisfy the bounds asserted by [`super::row`].
    #[target_feature(enable = "sse2")]
    pub(super) unsafe fn row_sse2(job: &Row<'_>, out: &mut [u8], want_fails: bool, fails: &mut Vec<usize>) {
        // SAFETY: forwarded from the caller (SSE2 is baseline on x86-64).
        unsafe {
            if job.dl <= 63 {
                kernel::<Sse2, true>(job, out, want_fails, fails)
            } else {
                kernel::<Sse2, false>(job, out, want_fails, fails)
            }
        }
    }

    /// One row with `V::LANES`-lane registers; lane `i < L/2` of a u16
    /// register holds pixel `x0 + 2i` ("even"), the other register pixel
    /// `x0 + 2i + 1` ("odd").
    ///
    /// # Safety
    /// As [`row_avx2`] for `V`'s instruction set.
    #[inline(always)]
    unsafe fn kernel<V: Vector, const NARROW: bool>(
        job: &Row<'_>,
        out: &mut [u8],
        want_fails: bool,
        fails: &mut Vec<usize>,
    ) {
        let l = V::LANES;
        let (w, hw, stride, dl) = (job.w, job.hw, job.stride, job.dl);
        let k = 2 * hw + 1;
        let rows_in = job.rows.len();
        let c = 2 * dl + 1; // the largest C: u = C marks "out of range"
                            // Offsets per byte-sum flush: Σ u ≤ k1·C ≤ 255.
        let k1 = 255 / c;
        let full_rows = rows_in == k;
        let clamp_thr = |t: u32| t.min(i16::MAX as u32) as u16;
        // SAFETY (whole body): `row` asserted that rows `job.rows` of
        // `stride` bytes lie in the plane, that x0 + k − 1 + L ≤ stride for
        // every block start x0 < round_up(w, L), that `pad` has `stride`
        // bytes and `out` round_up(w, 32) ≥ x0 + L; all loads and stores
        // below stay within those.
        unsafe {
            let base = job.plane.as_ptr();
            let pad = job.pad.as_ptr();
            let centre_row = job.r * stride + hw;
            let vdl = V::splat8(dl as u8);

            let lo = V::splat16(0x00FF);
            let vdl16 = V::splat16(dl as u16);
            let bias = V::splat8(0x80);
            let one = V::splat8(1);
            let offsets = V::splat16((rows_in * k) as u16);
            let thr_full = V::splat16(clamp_thr(job.thr[(k * k).min(job.thr.len() - 1)]));
            let mut x0 = 0;
            while x0 < w {
                let border = x0 < hw || x0 + l + hw > w;
                let pb = V::load(base.add(centre_row + x0));
                let p = pb.add8(bias); // unbiased
                                       // NARROW (Δ ≤ 63): t = q − lo with lo = max(p − Δ, 0), in
                                       // range ⇔ t < C = min(p + Δ, 255) − lo + 1 ≤ 127, per lane;
                                       // otherwise t = d + Δ and C = 2Δ + 1 (module doc).
                let (lob, vc) = if NARROW {
                    let lo8 = p.subs_u8(vdl);
                    (lo8.add8(bias), p.adds_u8(vdl).sub8(lo8).add8(one))
                } else {
                    (pb, V::splat8(c as u8))
                };
                let (mut o16e, mut o16o, mut s16e, mut s16o) = (V::zero(), V::zero(), V::zero(), V::zero());
                let (mut o8, mut s8) = (V::zero(), V::zero());
                let (mut o8n, mut s8n) = (0usize, 0usize);
                for yy in job.rows.clone() {
                    if o8n + k > 255 {
                        o16e = o16e.add16(o8.and(lo));
                        o16o = o16o.add16(o8.shr16_8());
                        o8 = V::zero();
                        o8n = 0;
                    }
                    let q0 = base.add(yy * stride + x0);
                    let mut dx = 0;
                    while dx < k {
                        let end = k.min(dx + (k1 - s8n));
                        // u = min(d + Δ, C): t = d + Δ ∈ [0, 2Δ] in range,
                        // C (or more, clamped) out of range.
                        if border {
                            for j in dx..end {
                                let mut t = V::load(q0.add(j)).subs_i8(lob);
                                if !NARROW {
                                    t = t.add8(vdl);
                                }
                                let u = t.max_u8(V::load(pad.add(x0 + j))).min_u8(vc);
                                s8 = s8.add8(u);
                                o8 = o8.sub8(u.eq8(vc));
                            }
                        } else {
                            for j in dx..end {
                                let mut t = V::load(q0.add(j)).subs_i8(lob);
                                if !NARROW {
                                    t = t.add8(vdl);
                                }
                                let u = t.min_u8(vc);
                                s8 = s8.add8(u);
                                o8 = o8.sub8(u.eq8(vc));
                            }
                        }
                        s8n += end - dx;
                        dx = end;
                        if s8n == k1 {
                            s16e = s16e.add16(s8.and(lo));
                            s16o = s16o.add16(s8.shr16_8());
                            s8 = V::zero();
                            s8n = 0;
                        }
                    }
                    o8n += k;
                }
                s16e = s16e.add16(s8.and(lo));
                s16o = s16o.add16(s8.shr16_8());
                o16e = o16e.add16(o8.and(lo));
                o16o = o16o.add16(o8.shr16_8());
                // n = offsets − out; Σ t over S = Σ u − C·out.
                let thr = if border || !full_rows {
                    let mut t = [0u16; 32];
                    for (i, ti) in t[..l].iter_mut().enumerate() {
                        let x = x0 + if i < l / 2 { 2 * i } else { 2 * (i - l / 2) + 1 };
                        let cols = (x + hw + 1).min(w).saturating_sub(x.saturating_sub(hw));
                        *ti = clamp_thr(job.thr[(rows_in * cols).min(job.thr.len() - 1)]);
                    }
                    [
                        V::load(t.as_ptr() as *const u8),
                        V::load(t.as_ptr().add(l / 2) as *const u8),
                    ]
                } else {
                    [thr_full, thr_full]
                };
                let pe = p.and(lo);
                let po = p.shr16_8();
                let (ce, co) = (vc.and(lo), vc.shr16_8());
                // The value that t = 0 stands for: lo, or p − Δ (wrapping).
                let (be, bo) = if NARROW {
                    let l8 = lob.add8(bias);
                    (l8.and(lo), l8.shr16_8())
                } else {
                    (pe.sub16(vdl16), po.sub16(vdl16))
                };
                let ne = offsets.sub16(o16e);
                let no = offsets.sub16(o16o);
                let se = s16e.sub16(o16e.mullo16(ce));
                let so = s16o.sub16(o16o.mullo16(co));
                // mean = base + ⌊Σt / n + ½⌋ (wrapping u16 in dead lanes).
                let me = be.add16(V::round_div16(se, ne));
                let mo = bo.add16(V::round_div16(so, no));
                let fe = thr[0].gt_i16(ne);
                let fo = thr[1].gt_i16(no);
                let re = fe.andnot(me).or(fe.and(pe));
                let ro = fo.andnot(mo).or(fo.and(po));
                re.or(ro.shl16_8()).store(out.as_mut_ptr().add(x0));
                if want_fails {
                    let f = fe.and(lo).or(fo.shl16_8()).movemask8();
                    let mut bits = f;
                    while bits != 0 {
                        let x = x0 + bits.trailing_zeros() as usize;
                        if x < w {
                            fails.push(x);
                        }
                        bits &= bits - 1;
                    }
                }
                x0 += l;
            }
        }
    }
}
