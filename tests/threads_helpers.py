"""Helpers for the tests that run chromaseg from several Python threads."""

from __future__ import annotations

import threading
from collections.abc import Callable


def ticks_during(call: Callable[[], object]) -> int:
    """How many times another Python thread loops while ``call`` runs (a
    kernel that releases the interpreter lets it run freely)."""
    ticks = 0
    done = threading.Event()

    def ticker() -> None:
        nonlocal ticks
        while not done.is_set():
            ticks += 1

    t = threading.Thread(target=ticker)
    t.start()
    try:
        before = ticks
        call()
        return ticks - before
    finally:
        done.set()
        t.join()


def run_concurrently(work: Callable[[int], object], n_threads: int, timeout: float = 120) -> dict[int, object]:
    """Run ``work(k)`` for k in range(n_threads) on as many threads at once;
    return the results by k, re-raising the first error."""
    results: dict[int, object] = {}
    errors: list[BaseException] = []

    def run(k: int) -> None:
        try:
            results[k] = work(k)
        except BaseException as e:  # pragma: no cover - re-raised below
            errors.append(e)

    threads = [threading.Thread(target=run, args=(k,)) for k in range(n_threads)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=timeout)
    assert not any(t.is_alive() for t in threads), "a thread did not finish"
    if errors:
        raise errors[0]
    return results
