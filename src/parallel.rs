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
//! virtual machine, as long as a whole 640×480 per-pixel kernel), and never
//! waits for a helper that arrives after the work is done. The pool is the
//! one installed by [`with_pool`] on this thread, else rayon's current pool
//! (the global one outside any pool).

use rayon::ThreadPool;
use std::cell::RefCell;
use std::ops::Range;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};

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

/// Number of threads the kernels of this thread spread over (the pool set
/// by [`with_pool`], else rayon's global pool).
pub fn current_threads() -> usize {
    POOL.with(|p| p.borrow().as_ref().map(|p| p.current_num_threads()))
        .unwrap_or_else(rayon::current_num_threads)
}

/// Call `f(i)` for every `i in 0..n`, in parallel: the calling thread and
/// `threads − 1` helpers on the pool claim indices from a shared counter, so
/// a pool of `n` threads runs `n`-wide. Each index is claimed exactly once;
/// the order of the calls is unspecified.
///
/// The caller never waits for a helper that has not started: once every
/// index is claimed it waits only for helpers still inside `f`, and a helper
/// that wakes up later finds the work closed and leaves without touching it.
/// A waking worker can take tens of microseconds on a virtual machine, as
/// long as a whole 640×480 per-pixel kernel; with a scoped spawn the caller
/// would pay that latency on every call.
pub fn for_each_index(n: usize, f: impl Fn(usize) + Sync) {
    let pool = POOL.with(|p| p.borrow().clone());
    let threads = pool
        .as_ref()
        .map_or_else(rayon::current_num_threads, |p| p.current_num_threads());
    let helpers = threads.saturating_sub(1).min(n.saturating_sub(1));
    if helpers == 0 {
        (0..n).for_each(f);
        return;
    }
    // Time the first chunk: when the rest would take less than waking a
    // helper is worth, finish alone (results do not depend on this choice).
    let t0 = std::time::Instant::now();
    f(0);
    let rest = t0.elapsed().saturating_mul((n - 1) as u32);
    if rest < SPAWN_WORTH {
        (1..n).for_each(f);
        return;
    }
    let f_ref: &(dyn Fn(usize) + Sync) = &f;
    // SAFETY: the lifetime of `f` is erased so that helpers spawned on the
    // pool (which requires 'static jobs) can call it. A helper calls it only
    // between registering as active and deregistering, both under the lock,
    // and only while the work is not closed; `Work::close_and_wait` below
    // closes the work and waits until no helper is active before this
    // function returns (also when `f` panics), so `f` outlives every call.
    let f_static: &'static (dyn Fn(usize) + Sync) = unsafe { std::mem::transmute(f_ref) };
    let work = Arc::new(Work {
        next: AtomicUsize::new(1),
        n,
        f: f_static,
        state: Mutex::new(WorkState::default()),
        idle: Condvar::new(),
    });
    for _ in 0..helpers {
        let w = Arc::clone(&work);
        match &pool {
            Some(p) => p.spawn(move || w.help()),
            None => rayon::spawn(move || w.help()),
        }
    }
    let mine = catch_unwind(AssertUnwindSafe(|| work.claim_all()));
    let theirs = work.close_and_wait();
    if let Err(payload) = mine {
        resume_unwind(payload);
    }
    if let Some(payload) = theirs {
        resume_unwind(payload);
    }
}

/// Remaining work below which [`for_each_index`] does not wake helpers.
/// Spawning costs the caller 5–15 µs, and a worker idle for a millisecond
/// takes a median 100 µs to wake on the virtual machines measured (up to
/// 2 ms after 10 ms idle), so shorter work is done faster alone.
const SPAWN_WORTH: std::time::Duration = std::time::Duration::from_micros(150);

#[derive(Default)]
struct WorkState {
    closed: bool,
    active: usize,
    panic: Option<Box<dyn std::any::Any + Send>>,
}

/// Shared by the caller of [`for_each_index`] and its helpers.
struct Work {
    next: AtomicUsize,
    n: usize,
    f: &'static (dyn Fn(usize) + Sync),
    state: Mutex<WorkState>,
    idle: Condvar,
}

impl Work {
    fn lock(&self) -> std::sync::MutexGuard<'_, WorkState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn claim_all(&self) {
        loop {
            let i = self.next.fetch_add(1, Ordering::Relaxed);
            if i >= self.n {
                break;
            }
            (self.f)(i);
        }
    }

    /// A helper's job: join unless the caller has already closed the work.
    fn help(&self) {
        {
            let mut st = self.lock();
            if st.closed {
                return;
            }
            st.active += 1;
        }
        let outcome = catch_unwind(AssertUnwindSafe(|| self.claim_all()));
        let mut st = self.lock();
        if let Err(payload) = outcome {
            st.panic.get_or_insert(payload);
        }
        st.active -= 1;
        if st.active == 0 {
            self.idle.notify_all();
        }
    }

    /// Close the work to late helpers and wait for the active ones; returns
    /// a helper's panic, if any.
    fn close_and_wait(&self) -> Option<Box<dyn std::any::Any + Send>> {
        let mut st = self.lock();
        st.closed = true;
        while st.active > 0 {
            st = self.idle.wait(st).unwrap_or_else(|e| e.into_inner());
        }
        st.panic.take()
    }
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
    fn a_panic_in_any_chunk_reaches_the_caller() {
        let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap());
        for target in [0usize, 5, 63] {
            let p = pool.clone();
            let r = std::panic::catch_unwind(AssertUnwindSafe(|| {
                with_pool(p, || {
                    for_each_index(64, |i| {
                        std::thread::sleep(std::time::Duration::from_micros(50));
                        if i == target {
                            panic!("chunk {i}");
                        }
                    })
                })
            }));
            assert!(r.is_err());
        }
        // The pool still works afterwards, and many short calls in a row
        // (late helpers arriving after the work is closed) are fine.
        with_pool(pool, || {
            for _ in 0..2000 {
                let hits = AtomicUsize::new(0);
                for_each_index(4, |_| {
                    hits.fetch_add(1, Ordering::Relaxed);
                });
                assert_eq!(hits.load(Ordering::Relaxed), 4);
            }
        });
    }

    #[test]
    fn chunks_cover_rows() {
        let src: Vec<u32> = (0..(37 * 1000)).collect();
        let mut dst = vec![0u32; src.len()];
        for_each_row_chunk(&src, 1000, &mut dst, 1000, 1000, |_, s, d| d.copy_from_slice(s));
        assert_eq!(src, dst);
    }
}
