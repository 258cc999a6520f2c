//! chromaseg's rayon pool, thread control, fork safety and the detached,
//! panic-catching runner every binding goes through.

use super::errors::{chromaseg_error, to_py};
use pyo3::prelude::*;
use rayon::ThreadPool;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Requested thread count; 0 means rayon's default (`RAYON_NUM_THREADS`, or
/// one thread per logical core).
static REQUESTED: AtomicUsize = AtomicUsize::new(0);

/// The pool and the process that built it. A pool inherited through
/// `fork()` has no threads in the child; it is leaked and rebuilt there.
static POOL: Mutex<Option<(u32, Arc<ThreadPool>)>> = Mutex::new(None);

fn pool() -> Result<Arc<ThreadPool>, String> {
    let mut guard = POOL.lock().unwrap_or_else(|p| p.into_inner());
    let pid = std::process::id();
    if let Some((owner, p)) = guard.as_ref() {
        if *owner == pid {
            return Ok(p.clone());
        }
    }
    if let Some(stale) = guard.take() {
        // Its worker threads do not exist in this (forked) process: dropping
        // it would wait on them, so forget it.
        std::mem::forget(stale);
    }
    let p = rayon::ThreadPoolBuilder::new()
        .num_threads(REQUESTED.load(Ordering::SeqCst))
        .thread_name(|i| format!("chromaseg-{i}"))
        .build()
        .map_err(|e| format!("cannot start the thread pool: {e}"))?;
    let p = Arc::new(p);
    *guard = Some((pid, p.clone()));
    Ok(p)
}

/// Run a kernel detached from the interpreter inside chromaseg's pool.
/// Core errors become their Python exceptions; a panic (a bug, never an
/// expected outcome) becomes `chromaseg.InternalError` instead of
/// `pyo3_runtime.PanicException`.
pub(crate) fn run<R, F>(py: Python<'_>, f: F) -> PyResult<R>
where
    F: FnOnce() -> crate::Result<R> + Send,
    R: Send,
{
    let pool = pool().map_err(|m| chromaseg_error(py, "InternalError", m))?;
    // The calling thread works too (see `crate::parallel`): no wake-up of
    // a sleeping worker stands between the call and the first result.
    let outcome = py.detach(move || catch_unwind(AssertUnwindSafe(|| crate::parallel::with_pool(pool, f))));
    match outcome {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(to_py(py, e)),
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(chromaseg_error(
                py,
                "InternalError",
                format!("internal error in chromaseg's native core (please report it): {what}"),
            ))
        }
    }
}

/// Set the number of worker threads (0 restores the default). The new pool
/// is built at once; if the system cannot start its threads, the previous
/// setting and pool are kept and the error is raised.
#[pyfunction]
fn set_num_threads(py: Python<'_>, n: usize) -> PyResult<()> {
    let mut guard = POOL.lock().unwrap_or_else(|p| p.into_inner());
    let built = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .thread_name(|i| format!("chromaseg-{i}"))
        .build();
    match built {
        Ok(p) => {
            REQUESTED.store(n, Ordering::SeqCst);
            // Dropping the old pool lets its idle threads exit; calls in
            // flight hold their own Arc and finish on it.
            *guard = Some((std::process::id(), Arc::new(p)));
            Ok(())
        }
        Err(e) => Err(chromaseg_error(
            py,
            "InvalidInputError",
            format!("n: cannot start a pool of {n} threads ({e}); the previous setting is kept"),
        )),
    }
}

/// Number of worker threads of the current pool.
#[pyfunction]
fn get_num_threads(py: Python<'_>) -> PyResult<usize> {
    pool()
        .map(|p| p.current_num_threads())
        .map_err(|m| chromaseg_error(py, "InternalError", m))
}

/// Called by `os.register_at_fork(after_in_child=...)`: forget the parent's
/// pool (its threads were not copied by fork) so the child builds its own.
#[pyfunction]
fn _after_fork_child() {
    if let Ok(mut guard) = POOL.try_lock() {
        if let Some(stale) = guard.take() {
            std::mem::forget(stale);
        }
    }
    // If the lock was held by a thread that no longer exists, the pid check
    // in `pool()` still rebuilds the pool; nothing else can be done safely.
}

/// Test hook: panics inside the runner (`in_worker`: inside a rayon task)
/// to show that a panic surfaces as `chromaseg.InternalError`.
#[pyfunction]
#[pyo3(signature = (in_worker=false))]
fn _debug_panic(py: Python<'_>, in_worker: bool) -> PyResult<()> {
    run(py, move || {
        if in_worker {
            // Through the chunk executor, so that the panic happens on a
            // pool helper or on the caller, whichever claims index 37.
            crate::parallel::for_each_index(64, |i| {
                if i == 37 {
                    panic!("deliberate panic in a worker (test hook)");
                }
            });
        } else {
            panic!("deliberate panic (test hook)");
        }
        Ok(())
    })
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(set_num_threads, m)?)?;
    m.add_function(wrap_pyfunction!(get_num_threads, m)?)?;
    m.add_function(wrap_pyfunction!(_after_fork_child, m)?)?;
    m.add_function(wrap_pyfunction!(_debug_panic, m)?)?;
    Ok(())
}
