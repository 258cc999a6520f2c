"""Unchecked entry points into the native kernels, for the pipeline.

:func:`chromaseg.instrument.segment` and :class:`InstrumentTracker` check and
normalise the frame and the parameters once (``color_image`` and
:meth:`InstrumentParams.validate`); every array the pipeline then builds is
its own (C-contiguous, of the dtype the kernel takes), so the stages call the
native core through these thin functions instead of the public wrappers
(``chromaseg.regions.label`` and the like), which would re-validate their
arguments a dozen times per frame. Each function states what it assumes;
nothing here is public.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _core

def label(mask: np.ndarray, connectivity: int) -> tuple[np.ndarray, int]:
    """Connected components of a C-contiguous bool mask: (uint32 labels, count)."""
    labels, area, _ = _core.label_components(mask, int(connectivity))
    return labels, int(area.shape[0]) - 1


def region_graph(labels: np.ndarray, n_regions: int, image: np.ndarray | None = None) -> dict[str, Any]:
    """The native region graph of C-contiguous uint32 labels (a dict of arrays)."""
    return _core.region_graph(labels, image, int(n_regions))  # type: ignore[no-any-return]


def _span(m: np.ndarray) -> int:
    return int(m.shape[0] + m.shape[1])


def erosion(mask: np.ndarray, radius: int, shape: str = "square") -> np.ndarray:
    """One binary erosion of a C-contiguous bool mask (the image border is no
    boundary, as :func:`chromaseg.filters.binary_erosion`)."""
    return _core.binary_morphology(mask, min(int(radius), _span(mask)), shape, 1, False)  # type: ignore[no-any-return]


def dilation(mask: np.ndarray, radius: int, shape: str = "square") -> np.ndarray:
    """One binary dilation of a C-contiguous bool mask."""
    return _core.binary_morphology(mask, min(int(radius), _span(mask)), shape, 1, True)  # type: ignore[no-any-return]


def boundary_band(mask: np.ndarray, inner: int, outer: int) -> np.ndarray:
    """:func:`chromaseg.filters.boundary_band` (square footprint)."""
    s = _span(mask)
    return _core.boundary_band(mask, min(int(inner), s), min(int(outer), s), "square")  # type: ignore[no-any-return]


def sigma_filter(feature: np.ndarray, half_window: int, sigma: float, min_fraction: float) -> np.ndarray:
    """:func:`chromaseg.filters.sigma_filter` of a C-contiguous (M, N) uint8
    image with the default range factor, fallback and one iteration."""
    hw = min(int(half_window), _span(feature))
    out = _core.sigma_filter(feature[:, :, np.newaxis], hw, float(sigma), 2.0, float(min_fraction), None, "keep", 1)
    return out[:, :, 0]  # type: ignore[no-any-return]


def histogram(image: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """256-bin int64 histogram of a C-contiguous uint8 image over a bool mask."""
    return _core.masked_histogram(image, mask).astype(np.int64)  # type: ignore[no-any-return]


def di_zenzo(image: np.ndarray, mask: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Di Zenzo magnitude and direction of a validated (M, N, 3) frame."""
    return _core.di_zenzo(image, mask)  # type: ignore[no-any-return]


def color_canny(image: np.ndarray, low: float, high: float, mask: np.ndarray | None) -> np.ndarray:
    """Colour Canny edges of a validated (M, N, 3) frame (low <= high)."""
    return _core.color_canny(image, float(low), float(high), mask)  # type: ignore[no-any-return]


_THETA: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _theta_tables(n_theta: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Hough angles over [-π/2, π/2) (``np.linspace``, as the public
    :func:`chromaseg.edges.hough_line_points` takes them) with numpy's cosine
    and sine tables, cached per ``n_theta``."""
    tab = _THETA.get(n_theta)
    if tab is None:
        t = np.linspace(-np.pi / 2, np.pi / 2, n_theta, endpoint=False)
        tab = (t, np.cos(t), np.sin(t))
        if len(_THETA) > 8:
            _THETA.clear()
        _THETA[n_theta] = tab
    return tab


def fit_line(points: np.ndarray) -> dict[str, Any]:
    """Huber total-least-squares fit (5 iterations, the default scale) of
    finite C-contiguous float64 (K, 2) points: the native result dict."""
    return _core.fit_line(points, None, "huber", None, 5)  # type: ignore[no-any-return]


def refine_line(points: np.ndarray, rho: float, theta: float, epsilon: float) -> dict[str, Any] | None:
    """:func:`chromaseg.edges.refine_line` (Huber, 5 iterations) of finite
    C-contiguous float64 points: the native result dict or None."""
    return _core.refine_line(points, float(rho), float(theta), float(epsilon), "huber", None, 5)  # type: ignore[no-any-return]


def line_pairs(points: np.ndarray, shape: tuple[int, int], p: Any, orientation: np.ndarray | None,
               region: np.ndarray | None) -> tuple[list[tuple[Any, ...]], list[tuple[int, int]]]:
    """The native line stage of one candidate (``_core.instrument_line_pairs``):
    the refined, gap-split lines of the greedy Hough peaks of ``points``
    ((K, 2) float64 pixels inside ``shape``) and the pairs passing the tests,
    with the parameters of the checked :class:`InstrumentParams` ``p``."""
    t, c, s = _theta_tables(p.n_theta)
    o = None if orientation is None else np.ascontiguousarray(orientation, dtype=np.float32)
    return _core.instrument_line_pairs(  # type: ignore[no-any-return]
        points, shape, t, c, s, o, float(np.pi / 18), region, p.num_peaks, float(p.epsilon),
        float(p.max_pair_angle), float(p.min_pair_width), float(p.peak_threshold), float(p.max_gap),
        p.min_inliers, float(p.min_fill), 0.5)


def longest_run(points: np.ndarray, max_gap: float) -> tuple[Any, ...] | None:
    """``_core.instrument_longest_run`` of finite (K, 2) float64 points."""
    return _core.instrument_longest_run(np.ascontiguousarray(points, dtype=np.float64), float(max_gap))  # type: ignore[no-any-return]
