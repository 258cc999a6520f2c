//! Row-chunk parallelism shared by the kernels.
//!
//! Work is split into tasks of whole rows. The split depends only on the
//! image size, never on the number of threads, and partial results of
//! reductions are combined in row order, so every result is bit-identical
//! whatever the size of the rayon pool.

use rayon::prelude::*;
use std::ops::Range;

/// Pixels per rayon task, the unit from which [`rows_per_task`] is derived.
///
/// A per-pixel colour kernel costs 1–5 ns per pixel, and a rayon task costs
/// about 1 µs to spawn and steal; 16 384 pixels (≈ 16–80 µs of work) keeps
/// the scheduling overhead under 5 % while leaving ≥ 18 tasks for a 640×480
/// image, enough to balance two to eight cores.
pub const PIXELS_PER_TASK: usize = 16_384;

/// Rows per task for an image `width` pixels wide (at least 1).
#[inline]
pub fn rows_per_task(width: usize) -> usize {
    (PIXELS_PER_TASK / width.max(1)).max(1)
}

/// Apply `f` to every row chunk of a row-major source and destination.
///
/// `src` holds rows of `src_row` samples, `dst` rows of `dst_row` samples;
/// `f(first_row, src_chunk, dst_chunk)` receives whole rows.
pub fn for_each_row_chunk<T, O, F>(
    src: &[T],
    src_row: usize,
    dst: &mut [O],
    dst_row: usize,
    width: usize,
    f: F,
) where
    T: Sync,
    O: Send,
    F: Fn(usize, &[T], &mut [O]) + Sync,
{
    let rows = rows_per_task(width);
    if src_row == 0 || dst_row == 0 {
        return;
    }
    src.par_chunks(rows * src_row)
        .zip(dst.par_chunks_mut(rows * dst_row))
        .enumerate()
        .for_each(|(i, (s, d))| f(i * rows, s, d));
}

/// Apply `f` to every row chunk of a destination alone (for kernels that
/// read neighbourhoods of a shared source).
pub fn for_each_dst_chunk<O, F>(dst: &mut [O], dst_row: usize, width: usize, f: F)
where
    O: Send,
    F: Fn(Range<usize>, &mut [O]) + Sync,
{
    if dst_row == 0 {
        return;
    }
    let rows = rows_per_task(width);
    dst.par_chunks_mut(rows * dst_row).enumerate().for_each(|(i, d)| {
        let r0 = i * rows;
        f(r0..r0 + d.len() / dst_row, d)
    });
}

/// Map every row chunk `0..height` to a partial result, then fold the
/// partials in row order with `combine`. Deterministic across thread counts.
pub fn reduce_rows<P, M, C>(height: usize, width: usize, identity: P, map: M, combine: C) -> P
where
    P: Send,
    M: Fn(Range<usize>) -> P + Sync,
    C: Fn(P, P) -> P,
{
    let rows = rows_per_task(width);
    let n_chunks = height.div_ceil(rows);
    let partials: Vec<P> = (0..n_chunks)
        .into_par_iter()
        .map(|i| map(i * rows..((i + 1) * rows).min(height)))
        .collect();
    partials.into_iter().fold(identity, combine)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_per_task_is_positive() {
        assert_eq!(rows_per_task(0), PIXELS_PER_TASK);
        assert_eq!(rows_per_task(1_000_000), 1);
        assert_eq!(rows_per_task(640), 25);
    }

    #[test]
    fn reduce_is_independent_of_pool_size() {
        let data: Vec<f64> = (0..100_000).map(|i| ((i * 7919) % 1000) as f64 * 0.1).collect();
        let sum = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                reduce_rows(
                    1000,
                    100,
                    0.0f64,
                    |r| data[r.start * 100..r.end * 100].iter().sum::<f64>(),
                    |a, b| a + b,
                )
            })
        };
        let one = sum(1);
        for t in [2, 3, 8] {
            assert_eq!(one.to_bits(), sum(t).to_bits());
        }
    }
}
