//! Row-chunk parallelism shared by the kernels.
//!
//! Work is split into chunks of whole rows. The split depends only on the
//! image size, never on the number of threads, and partial results of
//! reductions are combined in chunk order, so every result is bit-identical
//! whatever the size of the thread pool.
//!
//! Chunks are claimed from a shared counter by the calling thread *and* by
//! helpers spawned on the pool, so the caller starts working at once instead
//! of blocking until a sleeping worker wakes up (tens of microseconds on a
//! virtual machine, as long as a whole 640×480 per-pixel kernel). The pool is
//! the one installed by [`with_pool`] on this thread, else rayon's current
//! pool (the global one outside any pool).

use rayon::ThreadPool;
use std::cell::RefCell;
use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Pixels per chunk, the unit from which [`rows_per_task`] is derived.
///
/// A per-pixel colour kernel costs 0.2–5 ns per pixel, and claiming a chunk
/// costs well under a microsecond; 16 384 pixels (≈ 3–80 µs of work) keeps
/// the overhead under 5 % while leaving ≥ 18 chunks for a 640×480 image,
/// enough to balance two to eight cores.
pub const PIXELS_PER_TASK: usize = 16_384;

/// Rows per chunk for an image `width` pixels wide (at least 1).
#[inline]
pub fn rows_per_task(width: usize) -> usize {
    (PIXELS_PER_TASK / width.max(1)).max(1)
}

thread_local! {
    static POOL: RefCell<Option<Arc<ThreadPool>>> = const { RefCell::new(None) };
}

/// Run `f` with `pool` as the pool that this thread's kernels spread their
/// chunks over (the calling thread works too).
pub fn with_pool<R>(pool: Arc<ThreadPool>, f: impl FnOnce() -> R) -> R {
    struct Reset(Option<Arc<ThreadPool>>);
    impl Drop for Reset {
        fn drop(&mut self) {
            let prev = self.0.take();
            POOL.with(|p| *p.borrow_mut() = prev);
        }
    }
    let prev = POOL.with(|p| p.borrow_mut().replace(pool));
    let _reset = Reset(prev);
    f()
}

/// Call `f(i)` for every `i in 0..n`, in parallel: the calling thread and
/// `threads − 1` helpers on the pool claim indices from a shared counter, so
/// a pool of `n` threads runs `n`-wide. Each index is claimed exactly once;
/// the order of the calls is unspecified.
pub fn for_each_index(n: usize, f: impl Fn(usize) + Sync) {
    if n <= 1 {
        (0..n).for_each(f);
        return;
    }
    let next = AtomicUsize::new(0);
    let work = || loop {
        let i = next.fetch_add(1, Ordering::Relaxed);
        if i >= n {
            break;
        }
        f(i);
    };
    let work: &(dyn Fn() + Sync) = &work;
    let pool = POOL.with(|p| p.borrow().clone());
    match pool {
        Some(p) => {
            let helpers = p.current_num_threads().saturating_sub(1).min(n - 1);
            p.in_place_scope(|s| spawn_and_work(s, helpers, work))
        }
        None => {
            let helpers = rayon::current_num_threads().saturating_sub(1).min(n - 1);
            rayon::in_place_scope(|s| spawn_and_work(s, helpers, work))
        }
    }
}

fn spawn_and_work<'s>(s: &rayon::Scope<'s>, helpers: usize, work: &'s (dyn Fn() + Sync)) {
    for _ in 0..helpers {
        s.spawn(move |_| work());
    }
    work();
}

/// Map every index `0..n` to a value, in parallel, returning them in index
/// order.
pub fn map_indices<P: Send>(n: usize, f: impl Fn(usize) -> P + Sync) -> Vec<P> {
    let slots: Vec<Mutex<Option<P>>> = (0..n).map(|_| Mutex::new(None)).collect();
    for_each_index(n, |i| {
        let v = f(i);
        *slots[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(v);
    });
    slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .expect("every index is processed")
        })
        .collect()
}

/// Apply `f` to chunks of `len` items of a mutable slice, in parallel:
/// `f(chunk_index, chunk)`.
pub fn for_each_chunk_mut<O: Send>(dst: &mut [O], len: usize, f: impl Fn(usize, &mut [O]) + Sync) {
    let chunks: Vec<Mutex<&mut [O]>> = dst.chunks_mut(len.max(1)).map(Mutex::new).collect();
    for_each_index(chunks.len(), |i| {
        let mut c = chunks[i].lock().unwrap_or_else(|e| e.into_inner());
        f(i, &mut c)
    });
}

/// Like [`for_each_chunk_mut`], returning `f`'s results in chunk order.
pub fn map_chunks_mut<O: Send, P: Send>(
    dst: &mut [O],
    len: usize,
    f: impl Fn(usize, &mut [O]) -> P + Sync,
) -> Vec<P> {
    let chunks: Vec<Mutex<&mut [O]>> = dst.chunks_mut(len.max(1)).map(Mutex::new).collect();
    map_indices(chunks.len(), |i| {
        let mut c = chunks[i].lock().unwrap_or_else(|e| e.into_inner());
        f(i, &mut c)
    })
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
    if src_row == 0 || dst_row == 0 {
        return;
    }
    let rows = rows_per_task(width);
    for_each_chunk_mut(dst, rows * dst_row, |i, d| {
        let r0 = i * rows;
        let n_rows = d.len() / dst_row;
        f(r0, &src[r0 * src_row..(r0 + n_rows) * src_row], d)
    });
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
    for_each_chunk_mut(dst, rows * dst_row, |i, d| {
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
    map_indices(n_chunks, |i| map(i * rows..((i + 1) * rows).min(height)))
        .into_iter()
        .fold(identity, combine)
}

/// Index of the first element of `data` for which `pred` holds, searched in
/// parallel chunks (the lowest index wins, as in a sequential scan).
pub fn position_first<T: Sync>(data: &[T], pred: impl Fn(&T) -> bool + Sync) -> Option<usize> {
    let len = 3 * PIXELS_PER_TASK;
    let n = data.len().div_ceil(len);
    map_indices(n, |i| {
        let start = i * len;
        data[start..(start + len).min(data.len())]
            .iter()
            .position(&pred)
            .map(|p| start + p)
    })
    .into_iter()
    .flatten()
    .next()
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
            let pool = Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap(),
            );
            with_pool(pool, || {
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

    #[test]
    fn every_index_once_and_first_position() {
        let hits: Vec<AtomicUsize> = (0..1000).map(|_| AtomicUsize::new(0)).collect();
        for_each_index(1000, |i| {
            hits[i].fetch_add(1, Ordering::Relaxed);
        });
        assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1));
        let v: Vec<u32> = (0..200_000)
            .map(|i| if i == 150_001 || i == 170_000 { 7 } else { 0 })
            .collect();
        assert_eq!(position_first(&v, |&x| x == 7), Some(150_001));
        assert_eq!(position_first(&v, |&x| x == 9), None);
        assert_eq!(map_indices(5, |i| i * i), vec![0, 1, 4, 9, 16]);
    }

    #[test]
    fn chunks_cover_rows() {
        let src: Vec<u32> = (0..(37 * 1000)).collect();
        let mut dst = vec![0u32; src.len()];
        for_each_row_chunk(&src, 1000, &mut dst, 1000, 1000, |_, s, d| d.copy_from_slice(s));
        assert_eq!(src, dst);
    }
}
