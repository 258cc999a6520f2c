"""Run a pipeline over many frames on a Dask cluster (``chromaseg[dask]``).

:func:`map_frames` applies a per-frame function to a collection of frames
(arrays, :class:`~chromaseg.batch.Frame` objects, image files or videos)
on the workers of a ``distributed`` cluster and yields the results in input
order as they arrive. :func:`frame_mapper` plugs the same machinery into
:func:`chromaseg.batch.run_batch`, which is what ``chromaseg ... --scheduler
ADDRESS`` uses.

How the work is shipped
-----------------------
- **Once per worker**: the function with its state (a learning database,
  pipeline parameters) is sent with ``Client.scatter(..., broadcast=True)``;
  every task refers to that copy, so a 50 MB sky model crosses the network
  once per worker, not once per frame.
- **Threads**: a worker plugin (``ThreadsPlugin``) sizes chromaseg's
  native thread pool to the worker's ``nthreads`` with
  :func:`chromaseg.set_num_threads` when the worker starts (and on workers
  that join later), so a worker with 4 threads runs one pool of 4, not 4
  pools of all cores.
- **Frames**: an image *file* is read on the worker (only its name
  travels); arrays, frames and the frames of videos are decoded here (one
  frame ahead) and sent. At most ``window`` frames are in flight, so
  memory here is bounded whatever the collection's length.

Other clusters
--------------
The code does not change with the cluster: pass a ``distributed.Client``
connected to it. With dask-jobqueue (SLURM, PBS, ...)::

    from dask_jobqueue import SLURMCluster
    cluster = SLURMCluster(cores=8, processes=1, memory="16GB", walltime="02:00:00")
    cluster.scale(jobs=10)
    client = distributed.Client(cluster)
    results = list(map_frames(step, files, client=client))

With Kubernetes (the dask-kubernetes operator),
``KubeCluster(name=..., image=..., n_workers=10)`` and ``Client(cluster)``
likewise; from the shell,
``chromaseg instrument ... --scheduler tcp://scheduler:8786``. The worker
image needs chromaseg installed (same version as here). Image files must
be readable on the workers under the same path (a shared file system);
otherwise pass arrays or videos, which are read here.

Scaling model
-------------
With per-frame compute time :math:`c` (on one worker thread), per-frame
transfer and scheduling overhead :math:`o` (about 1 ms per task on a local
cluster, plus the frame's bytes over the network when it is sent), a
one-time per-worker setup :math:`s` (scatter of the state, plugin) and
:math:`W` workers of :math:`T` threads, :math:`F` frames take about

.. math::

    t(F) \\approx s + \\frac{F\\,(c / \\eta_T + o)}{W}

where :math:`\\eta_T \\le T` is the speed-up of chromaseg's native threads
on one frame. Throughput saturates when the client cannot decode and send
frames faster than :math:`W / (c/\\eta_T + o)` per second: put the files on
a shared file system so that workers read them. ``benches/bench_throughput.py``
measures :math:`c`, :math:`o` and the two-process speed-up on this machine
(``docs/benchmarks.md``, section *throughput*).

Examples
--------
>>> import numpy as np
>>> from chromaseg.parallel import map_frames
>>> frames = [np.full((4, 4, 3), v, np.uint8) for v in (10, 20, 30)]
>>> list(map_frames(lambda f: int(f.sum()), frames, client=None))   # no cluster: serial
[480, 960, 1440]
"""

from __future__ import annotations

import collections
import os
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .batch import FRAME_ERRORS, Frame, FrameOutput, FrameRef, is_video, iter_frames, read_frame
from .errors import ChromasegError, InvalidInputError

__all__ = ["map_frames", "frame_mapper", "ThreadsPlugin", "connect", "ClusterError"]


class ClusterError(ChromasegError, RuntimeError):
    """The Dask scheduler cannot be reached or a worker failed."""


def _require_distributed() -> Any:
    try:
        import distributed
    except ImportError as e:
        raise InvalidInputError(
            "a Dask cluster needs the dask extra: pip install 'chromaseg[dask]'") from e
    return distributed


def __getattr__(name: str) -> Any:
    # ThreadsPlugin subclasses distributed.WorkerPlugin: imported on first use.
    if name == "ThreadsPlugin":
        _require_distributed()
        from ._dask_plugin import ThreadsPlugin

        return ThreadsPlugin
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def connect(scheduler: Any) -> Any:
    """A ``distributed.Client`` for ``scheduler``: a Client (returned as is),
    an address such as ``"tcp://10.0.0.5:8786"``, or a scheduler file path
    (``*.json``).

    Raises
    ------
    ClusterError
        The scheduler cannot be reached (within 10 s).
    InvalidInputError
        The dask extra is not installed; ``scheduler`` is of another type.
    """
    distributed = _require_distributed()
    if isinstance(scheduler, distributed.Client):
        return scheduler
    if not isinstance(scheduler, (str, os.PathLike)):
        raise InvalidInputError(f"scheduler: expected a Client, an address or a scheduler file, got {scheduler!r}")
    s = os.fspath(scheduler)
    try:
        if s.endswith(".json"):
            return distributed.Client(scheduler_file=s, timeout="10s")
        return distributed.Client(s, timeout="10s")
    except (OSError, TimeoutError, ValueError) as e:
        msg = str(e).strip().splitlines()
        raise ClusterError(f"scheduler {s}: cannot connect ({msg[0] if msg else type(e).__name__})") from e


def _call(func: Callable[[Any], Any], item: Any) -> Any:
    """The task run on a worker: read a file reference there, then apply."""
    if isinstance(item, FrameRef):
        try:
            item = Frame(item, (read_frame(item),))
        except FRAME_ERRORS as e:
            return e
    if isinstance(item, Frame) and item.error is not None:
        return None
    try:
        return func(item)
    except FRAME_ERRORS as e:
        return e


def _items(frames: Iterable[Any]) -> Iterator[Any]:
    """Arrays and Frames pass; image paths become FrameRef (read on the
    worker); video paths are decoded here into Frames."""
    for item in frames:
        if isinstance(item, (str, os.PathLike)):
            p = os.fspath(item)
            if is_video(p):
                yield from iter_frames([p])
            else:
                yield FrameRef(p, 0, Path(p).stem)
        else:
            yield item


def map_frames(
    func: Callable[[Any], Any],
    frames: Iterable[Any],
    *,
    client: Any = None,
    window: int | None = None,
    threads: int | None = None,
    return_inputs: bool = False,
) -> Iterator[Any]:
    """Apply ``func`` to every frame on a Dask cluster; yield results in order.

    Parameters
    ----------
    func : callable
        ``func(frame) -> result``, picklable (a module-level function or an
        object with ``__call__``: its attributes are the state shipped once
        per worker). It receives what ``frames`` holds, except that image
        paths arrive as :class:`~chromaseg.batch.Frame` (read on the worker)
        and videos as their frames.
    frames : iterable
        Arrays, :class:`~chromaseg.batch.Frame` objects, or paths of image
        files and videos, in order. Consumed lazily.
    client : distributed.Client, str or None
        A client, a scheduler address or scheduler file (see
        :func:`connect`); None runs ``func`` here, serially (no Dask
        needed): the reference the cluster run must equal.
    window : int, optional
        Frames in flight at most (default: 2 per worker thread, at least 4).
    threads : int, optional
        chromaseg threads per worker (default: each worker's ``nthreads``).
    return_inputs : bool, optional
        Yield ``(input, result)`` pairs (the input as sent: a Frame for a
        path).

    Yields
    ------
    object
        ``func``'s results, in the order of ``frames``. A documented error
        raised by ``func`` on a frame (a chromaseg error or OSError) is
        yielded in place of its result, not raised, so one bad frame does
        not lose the others; an unreadable Frame gives None.

    Raises
    ------
    ClusterError
        A worker died or the scheduler went away.
    InvalidInputError
        Bad ``window`` / ``threads``; the dask extra is missing.

    Notes
    -----
    Results equal the serial run's: chromaseg's kernels do not depend on the
    thread count, and each frame is processed independently. Stateful
    per-video work (``InstrumentTracker``) is not a per-frame function: run
    it serially, or one video per task.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.parallel import map_frames
    >>> [float(m) for m in map_frames(np.mean, [np.zeros(3), np.ones(3)])]
    [0.0, 1.0]
    """
    for name, v in (("window", window), ("threads", threads)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= 65536):
            raise InvalidInputError(f"{name}: expected an int in 1..65536 or None, got {v!r}")
    if client is None:
        for item in _items(frames):
            r = _call(func, item)
            yield (item, r) if return_inputs else r
        return
    distributed = _require_distributed()
    own = not isinstance(client, distributed.Client)  # an address: this call's client, closed at the end
    client = connect(client)
    try:
        yield from _map_on(client, func, frames, window, threads, return_inputs, distributed)
    finally:
        if own:
            client.close()


def _map_on(client: Any, func: Callable[[Any], Any], frames: Iterable[Any], window: int | None,
            threads: int | None, return_inputs: bool, distributed: Any) -> Iterator[Any]:
    try:
        from ._dask_plugin import ThreadsPlugin

        client.register_plugin(ThreadsPlugin(threads), name=ThreadsPlugin.name)
        nthreads = sum(client.nthreads().values()) or 1
        remote_func = client.scatter(func, broadcast=True, hash=False)
    except (OSError, TimeoutError, distributed.CancelledError) as e:
        raise ClusterError(f"cluster: cannot set up the workers ({e})") from e
    limit = int(window) if window is not None else max(4, 2 * nthreads)
    pending: collections.deque[tuple[Any, Any]] = collections.deque()

    def drain_one() -> tuple[Any, Any]:
        item, fut = pending.popleft()
        try:
            return item, fut.result()
        except (OSError, TimeoutError, distributed.CancelledError) as e:
            raise ClusterError(f"cluster: a task failed ({e})") from e
        except Exception as e:
            if isinstance(e, FRAME_ERRORS):
                return item, e
            # KilledWorker and friends
            raise ClusterError(f"cluster: {type(e).__name__}: {e}") from e

    try:
        for item in _items(frames):
            pending.append((item, client.submit(_call, remote_func, item, pure=False)))
            while len(pending) >= limit:
                i, r = drain_one()
                yield (i, r) if return_inputs else r
        while pending:
            i, r = drain_one()
            yield (i, r) if return_inputs else r
    finally:
        for _, fut in pending:
            fut.cancel()


def frame_mapper(client: Any, *, window: int | None = None,
                 threads: int | None = None) -> Callable[..., Iterator[tuple[Frame, Any]]]:
    """A ``mapper`` for :func:`chromaseg.batch.run_batch` that runs the
    per-frame function on a Dask cluster.

    Frames that could not be read pass through; image files not yet decoded
    (frames without images and without error, i.e. references) are read on
    the workers.

    Parameters
    ----------
    client : distributed.Client or str
        See :func:`connect`.
    window, threads : int, optional
        See :func:`map_frames`.

    Returns
    -------
    callable
        ``mapper(process, frames) -> iterator of (frame, output or error or None)``.
    """
    c = connect(client)

    def mapper(process: Callable[[Frame], FrameOutput], frames: Iterable[Frame]) -> Iterator[tuple[Frame, Any]]:
        def sendable() -> Iterator[Any]:
            for f in frames:
                # A Frame of an image file without images: read it on the worker.
                yield f.ref if (f.error is None and not f.images) else f

        for item, r in map_frames(process, sendable(), client=c, window=window, threads=threads,
                                  return_inputs=True):
            yield (Frame(item, ()) if isinstance(item, FrameRef) else item), r

    return mapper
