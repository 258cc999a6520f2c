"""The worker plugin of :mod:`chromaseg.parallel` (imports ``distributed``,
so it is imported only when a cluster is used)."""

from __future__ import annotations

from typing import Any

from distributed import WorkerPlugin


class ThreadsPlugin(WorkerPlugin):
    """Worker plugin: size chromaseg's thread pool to the worker's threads.

    Registered by :func:`chromaseg.parallel.map_frames` under the name
    ``"chromaseg-threads"`` (registering again replaces it). ``setup`` runs
    on every worker, also on workers that join later.

    Parameters
    ----------
    threads : int or None
        Threads per worker; None: the worker's ``nthreads``.
    """

    name = "chromaseg-threads"
    idempotent = False

    def __init__(self, threads: int | None = None) -> None:
        self.threads = threads

    def setup(self, worker: Any) -> None:
        """Called on the worker: set the pool size."""
        from . import set_num_threads

        n = self.threads or int(getattr(worker, "nthreads", 0) or 1)
        set_num_threads(max(1, n))
