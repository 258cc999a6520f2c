"""The native fusion engine's workspaces (``chromaseg._core.FusionEngine``).

A workspace holds every scratch plane and pyramid of the engine for one
frame shape and one set of the per-workspace parameters; it is reused for
every later frame with the same key, so a stream of frames allocates its
scratch once. :func:`chromaseg.exposure.fuse` keeps up to
:data:`CACHE_SIZE` workspaces per thread (least recently used dropped
first); :class:`chromaseg.exposure.ExposureFuser` keeps its own. A
workspace is never used for another shape: the key holds the shape, and the
engine checks every frame against its own.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import Any

from .. import _core
from .params import FusionParams

#: Workspaces kept per thread by :func:`chromaseg.exposure.fuse`.
CACHE_SIZE = 4

_local = threading.local()


def engine_key(shape: tuple[int, ...], p: FusionParams) -> tuple[Any, ...]:
    """What a workspace is built for: the frame shape and the parameters
    the engine keeps (the others are passed per frame)."""
    return (tuple(shape), p.n, p.median_size, p.threshold, p.threshold_mode, p.over_level, p.under_level,
            p.clip_high, p.clip_low, p.opening, p.dilation, p.weights, p.exposedness_sigma, p.activity_floor,
            p.feather, p.levels, p.alignment_level)


def new_engine(shape: tuple[int, ...], p: FusionParams) -> Any:
    """A workspace for ``shape`` ((M, N) or (M, N, 3) uint8 frames)."""
    h, w = int(shape[0]), int(shape[1])
    c = int(shape[2]) if len(shape) == 3 else 1
    return _core.FusionEngine(
        h, w, c,
        n=float(p.n), truncate=4.0, median_size=int(p.median_size),
        threshold=float(p.threshold), normalised=p.threshold_mode == "normalised",
        high=float(p.over_level), low=float(p.under_level),
        clip_high=float(p.clip_high), clip_low=float(p.clip_low),
        opening=int(p.opening), dilation=int(p.dilation),
        weights=p.weights, sigma=float(p.exposedness_sigma), floor=float(p.activity_floor),
        feather=float(p.feather), levels=int(p.levels), alignment_level=int(p.alignment_level),
    )


def cached_engine(shape: tuple[int, ...], p: FusionParams) -> Any:
    """This thread's workspace for ``shape`` and ``p`` (made on first use)."""
    cache: OrderedDict[tuple[Any, ...], Any] | None = getattr(_local, "cache", None)
    if cache is None:
        cache = OrderedDict()
        _local.cache = cache
    key = engine_key(shape, p)
    eng = cache.get(key)
    if eng is None:
        eng = new_engine(shape, p)
        cache[key] = eng
        while len(cache) > CACHE_SIZE:
            cache.popitem(last=False)
    else:
        cache.move_to_end(key)
    return eng
