"""Streams of frame pairs: :class:`ExposureFuser`."""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np

from .. import _core
from .._validate import float_param, instance_param
from . import _engine
from ._frames import _frame, _luma
from .fusion import FusionResult, _check_pair, _fuse_composed, _fuse_engine, _homography, _kept
from .params import DEFAULT, FusionParams
from .saturation import SaturationMask




class ExposureFuser:
    """Fuse a stream of (primary, secondary) frame pairs, skipping the work
    on frames that need no restoration, as the paper does.

    A cheap pre-check counts the primary's clipped pixels (luma ≥
    ``clip_high`` or ≤ ``clip_low``); when they are fewer than
    ``skip_below`` of the frame, the primary is returned as it is, without
    the activity. Otherwise :func:`fuse` runs (its own detection may still
    find nothing to restore). Each frame is fused on its own: no state but
    the counters and the engine's scratch workspace (reused for every frame
    of one shape, rebuilt when the shape changes) is carried between frames.

    Parameters
    ----------
    params : FusionParams
    skip_below : float
        Pre-check threshold on the clipped fraction (0 disables the
        pre-check: every frame runs the full detection).
    **overrides
        Parameters to change, by name.

    Attributes
    ----------
    frames, restored, skipped : int
        Counters.
    last : FusionResult or None

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.exposure import ExposureFuser
    >>> rng = np.random.default_rng(0)
    >>> fuser = ExposureFuser()
    >>> ok = rng.integers(30, 220, (48, 64, 3)).astype(np.uint8)
    >>> burnt = ok.copy(); burnt[:, 32:] = 255
    >>> [fuser.process(f, ok).restored for f in (ok, burnt)]
    [False, True]
    >>> fuser.frames, fuser.skipped
    (2, 1)
    """

    def __init__(self, params: FusionParams = DEFAULT, *, skip_below: float = 0.001, **overrides: Any) -> None:
        instance_param("params", params, FusionParams, allow_none=False)
        self.params = params.replace(**overrides) if overrides else params
        self.skip_below = float_param("skip_below", skip_below, 0.0, 1.0)
        self.frames = 0
        self.restored = 0
        self.skipped = 0
        self.last: FusionResult | None = None
        self._engine: Any = None
        self._engine_shape: tuple[int, ...] | None = None
        self._lock = threading.Lock()

    def clipped_fraction(self, frame: Any) -> float:
        """Share of the frame's pixels whose luma is clipped."""
        return self._clipped(_frame(frame, "primary"))

    def _clipped(self, a: np.ndarray) -> float:
        hi = float(min(self.params.clip_high, 1.0))
        lo = float(max(self.params.clip_low, 0.0))
        if a.dtype == np.uint8:
            # one native pass, no luma plane (the same f32 luma as _luma)
            n = _core.clipped_count(a if a.ndim == 3 else a[:, :, None], hi, lo)
            return float(n) / (a.shape[0] * a.shape[1])
        y = _luma(a)
        m = int(np.count_nonzero(y >= hi)) + int(np.count_nonzero(y <= lo))
        return float(m) / y.size

    def _workspace(self, shape: tuple[int, ...]) -> Any:
        """This fuser's engine workspace, rebuilt when the frame shape changes
        (a workspace is never used for another shape)."""
        if self._engine is None or self._engine_shape != shape:
            self._engine = _engine.new_engine(shape, self.params)
            self._engine_shape = shape
        return self._engine

    def process(self, primary: Any, secondary: Any, *, homography: Any = None) -> FusionResult:
        """Fuse one pair (see :func:`fuse`); skipped frames return the
        primary with ``restored=False`` and empty masks.

        The pair is validated once; uint8 pairs run on this fuser's own
        engine workspace (see :mod:`chromaseg.exposure`), which is reused
        for every frame of the same shape, so a stream allocates no scratch
        after its first frame. Calls from several threads take turns on it
        (use one fuser per thread to fuse in parallel)."""
        t0 = time.perf_counter()
        self.frames += 1
        prim, sec = _check_pair(primary, secondary)
        mat = _homography(homography)
        if self.skip_below > 0 and self._clipped(prim) < self.skip_below:
            self.skipped += 1
            empty = np.zeros(prim.shape[:2], bool)
            sat = SaturationMask(empty, empty, empty, np.zeros(prim.shape[:2], np.float32), 0.0, 0.0, 0.0, False)
            res = _kept(prim, sat, time.perf_counter() - t0, self.params)
            self.last = res
            return res
        if prim.dtype == np.uint8:
            # one workspace: calls from several threads take turns
            with self._lock:
                res = _fuse_engine(prim, sec, self.params, mat, t0, self._workspace(prim.shape))
        else:
            res = _fuse_composed(prim, sec, self.params, mat, t0)
        if res.restored:
            self.restored += 1
        else:
            self.skipped += 1
        self.last = res
        return res
