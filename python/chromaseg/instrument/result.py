"""The result objects of the instrument pipeline (candidates, lines, line
pairs, the frame result) and the per-stage clock."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .params import InstrumentParams


class _Clock:
    def __init__(self) -> None:
        self.t = time.perf_counter()
        self.times: dict[str, float] = {}

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.times[name] = self.times.get(name, 0.0) + now - self.t
        self.t = now



@dataclass(frozen=True)
class Candidate:
    """A grey region touching the border, a possible instrument.

    Attributes
    ----------
    label : int
        Its value in :attr:`InstrumentResult.labels`.
    area : int
        Pixels (after growing when it ran).
    border_ratio : float
        ρ of the core region (the ranking key; lower is better).
    bbox : tuple of int
        (min_row, min_col, max_row, max_col), max exclusive.
    centroid : tuple of float
        (row, col).
    selected : bool
        Part of the instrument mask.
    lines : LinePair or None
        The shaft lines of this region (computed for the first
        ``max_line_candidates`` candidates).
    """

    label: int
    area: int
    border_ratio: float
    bbox: tuple[int, int, int, int]
    centroid: tuple[float, float]
    selected: bool
    lines: LinePair | None = None


@dataclass(frozen=True)
class Line:
    """A fitted straight line: ρ = x cos θ + y sin θ (x = column, y = row,
    origin at the top-left pixel, θ in [-π/2, π/2)), its segment end points
    as (row, col) and its support."""

    rho: float
    theta: float
    p0: tuple[float, float]
    p1: tuple[float, float]
    n_inliers: int
    rms: float

    @property
    def direction(self) -> tuple[float, float]:
        """Unit direction (d_row, d_col) of the line."""
        return (math.cos(self.theta), -math.sin(self.theta))

    @property
    def length(self) -> float:
        """Length of the segment in pixels."""
        return math.hypot(self.p1[0] - self.p0[0], self.p1[1] - self.p0[1])


@dataclass(frozen=True)
class LinePair:
    """The two straight limbs of the instrument's shaft and its axis.

    Attributes
    ----------
    lines : (Line, Line)
    axis : Line
        The bisector of the two lines (exact for parallel limbs), through
        the middle of the pair, spanning their common extent.
    confidence : float
        In [0, 1]: the inlier density of the pair, (n1 + n2) / (len1 + len2)
        with lengths in pixels, times the angular agreement
        1 − Δθ / max_pair_angle.
    """

    lines: tuple[Line, Line]
    axis: Line
    confidence: float


@dataclass(frozen=True)
class InstrumentResult:
    """What :func:`segment` found.

    Attributes
    ----------
    mask : (M, N) ndarray of bool
        The instrument.
    labels : (M, N) ndarray of uint32
        Candidate regions (0 elsewhere), numbered by rank (1 = best).
    candidates : tuple of Candidate
        Ranked, best first.
    thresholds : tuple of int
        Recursive-Otsu thresholds on the 8-bit feature.
    etas : tuple of float
        Their separabilities η.
    lines : LinePair or None
        The shaft's two lines, when found: the pair of largest inlier count
        among the candidates' pairs (each candidate has its own,
        :attr:`Candidate.lines`).
    timings : mapping of str to float
        Seconds per stage, in pipeline order.
    reason : str or None
        Why the result is empty or has no lines (None when both were found).
    params : InstrumentParams
    """

    mask: np.ndarray
    labels: np.ndarray
    candidates: tuple[Candidate, ...]
    thresholds: tuple[int, ...]
    etas: tuple[float, ...]
    lines: LinePair | None
    timings: Mapping[str, float]
    reason: str | None
    params: InstrumentParams = field(repr=False)
    feature: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 0), np.uint8))

    @property
    def found(self) -> bool:
        """True when the instrument mask is not empty."""
        return bool(self.mask.any())

    @property
    def total_time(self) -> float:
        """Sum of the stage timings, seconds."""
        return float(sum(self.timings.values()))
