"""Streams of frame pairs: :class:`ExposureFuser`."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from .._validate import float_param, instance_param
from ._frames import _frame, _luma
from .fusion import FusionResult, _check_pair, _kept, fuse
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
    the counters is carried between frames.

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
        self.params.validate()
        self.skip_below = float_param("skip_below", skip_below, 0.0, 1.0)
        self.frames = 0
        self.restored = 0
        self.skipped = 0
        self.last: FusionResult | None = None

    def clipped_fraction(self, frame: Any) -> float:
        """Share of the frame's pixels whose luma is clipped."""
        return self._clipped(_frame(frame, "primary"))

    def _clipped(self, a: np.ndarray) -> float:
        y = _luma(a)
        hi = float(min(self.params.clip_high, 1.0))
        lo = float(max(self.params.clip_low, 0.0))
        n = np.count_nonzero(y >= hi) + np.count_nonzero(y <= lo)
        return float(n) / y.size

    def process(self, primary: Any, secondary: Any, *, homography: Any = None) -> FusionResult:
        """Fuse one pair (see :func:`fuse`); skipped frames return the
        primary with ``restored=False`` and empty masks."""
        t0 = time.perf_counter()
        self.frames += 1
        if self.skip_below > 0:
            prim, _ = _check_pair(primary, secondary)
            if self._clipped(prim) < self.skip_below:
                self.skipped += 1
                empty = np.zeros(prim.shape[:2], bool)
                sat = SaturationMask(empty, empty, empty, np.zeros(prim.shape[:2], np.float32), 0.0, 0.0, 0.0, False)
                res = _kept(prim, sat, time.perf_counter() - t0, self.params)
                self.last = res
                return res
        res = fuse(primary, secondary, self.params, homography=homography)
        if res.restored:
            self.restored += 1
        else:
            self.skipped += 1
        self.last = res
        return res
