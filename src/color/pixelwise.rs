//! The per-pixel engine shared by the colour kernels: row chunks in
//! parallel, and in each chunk one of two loops chosen at run time.
//!
//! * On CPUs with AVX2 a plain pixel loop compiled for AVX2: LLVM recognises
//!   the stride-3 interleaved loads and de-interleaves them with byte
//!   shuffles, then runs the per-pixel function 8 lanes wide (measured:
//!   purity 56 µs at 640×480 on 2 cores, against 98 µs for the block loop).
//! * Elsewhere (baseline x86-64 has no byte shuffle), 16-pixel blocks are
//!   de-interleaved into channel arrays first so that the arithmetic still
//!   vectorises (measured 2–5× faster than the plain loop without AVX2).
//!
//! The AVX2 build runs the same IEEE operations in the same order (Rust
//! never contracts `a * b + c` into an FMA on its own), so results are
//! bit-identical to the baseline build: only the vector width changes.

use crate::parallel::for_each_row_chunk;
use crate::sample::Sample;

/// Pixels per block: 16 × u8 fills one SSE register, 16 × f32 two AVX ones.
pub(crate) const BLOCK: usize = 16;

/// Map every pixel of a row-major `(M, N, 3)` sample slice to `K` outputs.
///
/// `f` receives the raw samples of a pixel: working on them in their own
/// type first (an 8-bit min / max) and converting after is what vectorises
/// best.
pub(crate) fn map_rgb<T, O, F, const K: usize>(s: &[T], w: usize, d: &mut [O], f: F)
where
    T: Sample,
    O: Copy + Default + Send + Sync,
    F: Fn(T, T, T) -> [O; K] + Sync,
{
    for_each_row_chunk(s, 3 * w, d, K * w, w, |_, sc, dc| {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                unsafe { rows_avx2(sc, dc, &f) };
                return;
            }
        }
        rows(sc, dc, &f);
    });
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn rows_avx2<T, O, F, const K: usize>(sc: &[T], dc: &mut [O], f: &F)
where
    T: Sample,
    O: Copy + Default,
    F: Fn(T, T, T) -> [O; K],
{
    // A plain loop on purpose: see the module documentation.
    for (p, o) in sc.chunks_exact(3).zip(dc.chunks_exact_mut(K)) {
        o.copy_from_slice(&f(p[0], p[1], p[2]));
    }
}

#[inline(always)]
fn rows<T, O, F, const K: usize>(sc: &[T], dc: &mut [O], f: &F)
where
    T: Sample,
    O: Copy + Default,
    F: Fn(T, T, T) -> [O; K],
{
    let mut src_blocks = sc.chunks_exact(3 * BLOCK);
    let mut dst_blocks = dc.chunks_exact_mut(K * BLOCK);
    for (p, o) in src_blocks.by_ref().zip(dst_blocks.by_ref()) {
        let (mut r, mut g, mut b) = (
            [T::default(); BLOCK],
            [T::default(); BLOCK],
            [T::default(); BLOCK],
        );
        for k in 0..BLOCK {
            r[k] = p[3 * k];
            g[k] = p[3 * k + 1];
            b[k] = p[3 * k + 2];
        }
        let mut out = [[O::default(); BLOCK]; K];
        for k in 0..BLOCK {
            let v = f(r[k], g[k], b[k]);
            for c in 0..K {
                out[c][k] = v[c];
            }
        }
        for k in 0..BLOCK {
            for c in 0..K {
                o[K * k + c] = out[c][k];
            }
        }
    }
    for (p, o) in src_blocks
        .remainder()
        .chunks_exact(3)
        .zip(dst_blocks.into_remainder().chunks_exact_mut(K))
    {
        o.copy_from_slice(&f(p[0], p[1], p[2]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sample::Real;

    /// The AVX2 loop and the baseline loop give bit-identical results.
    #[test]
    fn avx2_and_baseline_agree_bit_for_bit() {
        let mut state = 12345u64;
        let src: Vec<u8> = (0..3 * 1031)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (state >> 56) as u8
            })
            .collect();
        let f = |r: u8, g: u8, b: u8| {
            let (r, g, b) = (r as f32, g as f32, b as f32);
            let s = r + g + b;
            [
                (s - 3.0 * r.min(g).min(b)) / s.max(f32::MIN_POSITIVE),
                (r * r + g * g + b * b).sqrt(),
                Real::atan2(r - g, b - 0.5 * (r + g)),
            ]
        };
        let mut base = vec![0f32; 3 * 1031];
        rows(&src, &mut base, &f);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let mut fast = vec![0f32; 3 * 1031];
            // SAFETY: AVX2 is available (checked just above).
            unsafe { rows_avx2(&src, &mut fast, &f) };
            assert!(base.iter().zip(&fast).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }
}
