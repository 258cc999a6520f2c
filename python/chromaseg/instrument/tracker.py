"""Video: :class:`InstrumentTracker`, the pipeline with the previous
frame's thresholds and region reused and the insertion point estimated."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal

import numpy as np

from .._instrument_pose import InsertionPointEstimator, Intrinsics, cylinder_axis
from .._validate import float_param, instance_param, int_param
from ..errors import InvalidInputError
from .params import DEFAULT, InstrumentParams
from .pipeline import segment
from .result import InstrumentResult, Line


class InstrumentTracker:
    """Segment a video, reusing the last frame's thresholds and region.

    The grey-regions paper's future work: after a successful frame, the next
    frame is searched only inside the previous instrument's bounding box
    grown by ``margin`` of the frame size on each side (clipped to the
    frame; the box keeps the border the instrument enters from), with the
    previous thresholds instead of a new recursive Otsu. Inside the box its
    edges count as image border for ρ. The track is lost, and the full pipeline runs again,
    when the roi result is empty, when its area changes by more than
    ``max_area_change`` relative to the previous frame, or every
    ``refresh`` frames.

    Beyond the paper, the tracker estimates the instrument's insertion point
    online (static endoscope): each frame's axis line (the pair's bisector,
    or with ``camera`` the perspective image of the 3-D axis,
    :func:`cylinder_axis`) updates an :class:`InsertionPointEstimator`,
    which rejects outlier frames. With ``axis_tolerance``, once the point is
    known the next frame's line search prefers line pairs whose axis passes
    within ``axis_tolerance`` px of it (``axis_hint`` of :func:`segment`).

    Parameters
    ----------
    params : InstrumentParams, optional
    margin : float
        Fraction of the frame size added around the previous box.
    max_area_change : float
        Relative area change that counts as a lost track.
    refresh : int
        Run the full pipeline at least every ``refresh`` frames (0: never).
    insertion : InsertionPointEstimator, optional
        The online insertion-point estimator (default: a new one with its
        default settings); None turns the estimate off.
    axis_tolerance : float, optional
        Constrain the line search to the insertion point (px, > 0, see
        :func:`segment_distance`); None: no constraint.
    max_sigma : float
        The constraint acts only while the estimate's 1-σ
        (:attr:`InsertionPointEstimator.sigma`, px) is at most this: axes
        that barely rotate leave the point undetermined along them.
    camera : Intrinsics, optional
        Intrinsics for the perspective axis image; None uses the bisector.

    Attributes
    ----------
    n_full, n_tracked : int
        How many frames ran the full pipeline / the tracked one.
    insertion_point : (float, float) or None
        The current insertion-point estimate, (row, col) in pixels.
    """

    def __init__(self, params: InstrumentParams | None = None, *, margin: float = 0.15,
                 max_area_change: float = 0.5, refresh: int = 30,
                 insertion: InsertionPointEstimator | None | Literal["default"] = "default",
                 axis_tolerance: float | None = None, max_sigma: float = 50.0, camera: Intrinsics | None = None,
                 **overrides: Any) -> None:
        instance_param("params", params, InstrumentParams)
        p = DEFAULT if params is None else params
        self.params = p.replace(**overrides) if overrides else p
        self.params.validate()
        self.margin = float_param("margin", margin, 0.0, 1.0)
        self.max_area_change = float_param("max_area_change", max_area_change, 0.0, 1e6, low_open=True)
        self.refresh = int_param("refresh", refresh, 0)
        if isinstance(insertion, str) and insertion == "default":
            insertion = InsertionPointEstimator()
        instance_param("insertion", insertion, InsertionPointEstimator)
        if axis_tolerance is not None:
            axis_tolerance = float_param("axis_tolerance", axis_tolerance, 0.0, None, low_open=True)
            if insertion is None:
                raise InvalidInputError("axis_tolerance: needs the insertion-point estimator (insertion is None)")
        self.max_sigma = float_param("max_sigma", max_sigma, 0.0, None, low_open=True)
        instance_param("camera", camera, Intrinsics)
        self.insertion = insertion
        self.axis_tolerance = axis_tolerance
        self.camera = camera
        self.reset()

    def reset(self) -> None:
        """Forget the track."""
        self._last: InstrumentResult | None = None
        self._since_full = 0
        self.n_full = 0
        self.n_tracked = 0
        if self.insertion is not None:
            self.insertion.reset()

    @property
    def insertion_point(self) -> tuple[float, float] | None:
        """The insertion-point estimate (row, col), or None."""
        return None if self.insertion is None else self.insertion.row_col

    def _observe(self, res: InstrumentResult) -> InstrumentResult:
        """Feed the frame's axis to the insertion-point estimator."""
        if self.insertion is not None and res.lines is not None:
            axis: Any = res.lines.axis
            if self.camera is not None:
                ax = cylinder_axis(res.lines, self.camera)
                rt = ax.image_axis_rho_theta if ax.estimable else None
                if rt is not None:
                    # the perspective axis, spanning the bisector's extent (its segment weighs it)
                    rho, th = rt
                    ends = []
                    for r_, c_ in (axis.p0, axis.p1):
                        off = c_ * math.cos(th) + r_ * math.sin(th) - rho
                        ends.append((r_ - off * math.sin(th), c_ - off * math.cos(th)))
                    axis = Line(rho, th, ends[0], ends[1], axis.n_inliers, axis.rms)
            self.insertion.update(axis)
        return res

    def _hint(self) -> tuple[float, float, float] | None:
        rc = self.insertion_point
        if self.axis_tolerance is None or rc is None or self.insertion is None:
            return None
        # only a well-determined point constrains (nearly parallel axes leave it free along them)
        sigma = self.insertion.sigma
        if not sigma <= self.max_sigma:
            return None
        return rc[0], rc[1], self.axis_tolerance

    def _roi(self, res: InstrumentResult) -> tuple[int, int, int, int]:
        h, w = res.mask.shape
        rows = np.flatnonzero(res.mask.any(axis=1))
        cols = np.flatnonzero(res.mask.any(axis=0))
        mr, mc = int(self.margin * h), int(self.margin * w)
        r0, r1 = max(int(rows[0]) - mr, 0), min(int(rows[-1]) + 1 + mr, h)
        c0, c1 = max(int(cols[0]) - mc, 0), min(int(cols[-1]) + 1 + mc, w)
        return r0, c0, r1, c1

    def update(self, frame: Any, *, channel_axis: int = -1) -> InstrumentResult:
        """Segment the next frame."""
        last = self._last
        use_track = (last is not None and last.found and bool(last.thresholds)
                     and (self.refresh == 0 or self._since_full < self.refresh))
        if use_track and last is not None:
            res = segment(frame, self.params, channel_axis=channel_axis, roi=self._roi(last),
                          thresholds=last.thresholds, axis_hint=self._hint())
            prev = float(last.mask.sum())
            ok = res.found and abs(float(res.mask.sum()) - prev) <= self.max_area_change * max(prev, 1.0)
            if ok:
                res = dataclasses.replace(res, etas=last.etas)
                self.n_tracked += 1
                self._since_full += 1
                self._last = res
                return self._observe(res)
        res = segment(frame, self.params, channel_axis=channel_axis, axis_hint=self._hint())
        self.n_full += 1
        self._since_full = 0
        self._last = res
        return self._observe(res)
