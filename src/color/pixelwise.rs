//! The per-pixel engine shared by the colour kernels: row chunks in
//! parallel, 16-pixel blocks de-interleaved into channel arrays so that the
//! per-pixel function vectorises, and a runtime switch to an AVX2 build of
//! the same loop on CPUs that have it.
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
    rows(sc, dc, f)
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
