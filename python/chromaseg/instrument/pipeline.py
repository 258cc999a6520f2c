"""The assembled instrument pipeline, :func:`segment`."""

from __future__ import annotations

import dataclasses
import math
from types import MappingProxyType
from typing import Any

import numpy as np

from .. import _core, threshold
from . import _kernels as K
from .._instrument_pose import segment_distance
from .._validate import color_image, instance_param
from ..errors import InvalidInputError
from .candidates import _grow, _level_candidates
from .lines import _lines_in_box, _shift_line
from .params import DEFAULT, InstrumentParams
from .result import Candidate, InstrumentResult, LinePair, _Clock
from .stages import _deinterlace, _grey_maps


def _empty(shape: tuple[int, int], reason: str, p: InstrumentParams, clock: _Clock,
           thresholds: tuple[int, ...] = (), etas: tuple[float, ...] = (),
           feat: np.ndarray | None = None) -> InstrumentResult:
    return InstrumentResult(
        mask=np.zeros(shape, bool),
        labels=np.zeros(shape, np.uint32),
        candidates=(),
        thresholds=thresholds,
        etas=etas,
        lines=None,
        timings=MappingProxyType(dict(clock.times)),
        reason=reason,
        params=p,
        feature=feat if feat is not None else np.zeros(shape, np.uint8),
    )


def segment(image: Any, params: InstrumentParams | None = None, *, channel_axis: int = -1,
            roi: tuple[int, int, int, int] | None = None, thresholds: tuple[int, ...] | None = None,
            axis_hint: tuple[float, float, float] | None = None, **overrides: Any) -> InstrumentResult:
    """Detect grey instruments in a colour laparoscopy frame.

    Runs the stages listed in the module docstring with ``params``
    (default :data:`DEFAULT`; :data:`PAPER` for the paper's configuration),
    any of whose fields can be overridden by keyword.

    Parameters
    ----------
    image : (M, N, 3) array_like
        RGB frame, uint8, uint16 or float in [0, 1].
    params : InstrumentParams, optional
    channel_axis : int, optional
    roi : (row0, col0, row1, col1), optional
        Only this rectangle is searched (the tracker's region of interest);
        results are in full-frame coordinates.
    thresholds : tuple of int, optional
        Skip recursive Otsu and use these thresholds (levels 0-255 of the
        8-bit feature; the tracker's reuse). Their η are reported as 0.
    axis_hint : (row, col, tolerance), optional
        Full-frame point (possibly outside the image) the shaft's axis
        should pass within ``tolerance`` px of (the tracker's insertion
        point): line pairs and candidates whose axis does are preferred
        when they have at least half the support of the best one
        (``axis_point`` of :func:`fit_line_pair`).
    **overrides
        Fields of :class:`InstrumentParams`.

    Returns
    -------
    InstrumentResult
        Empty (``found`` False) with a ``reason`` for frames with no grey
        region touching the border, all-grey, black or saturated frames.

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        Bad image or parameter.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> img = np.empty((120, 160, 3), np.uint8)
    >>> img[:] = (170, 60, 50)                      # red tissue
    >>> img[50:70, :90] = (110, 110, 112)           # a grey shaft from the left
    >>> img = np.clip(img + rng.normal(0, 3, img.shape), 0, 255).astype(np.uint8)
    >>> r = segment(img)
    >>> r.found, bool(r.mask[50:70, :90].mean() > 0.9), int(r.mask.sum()) < 2100
    (True, True, True)
    """
    instance_param("params", params, InstrumentParams)
    p = DEFAULT if params is None else params
    if overrides:
        p = p.replace(**overrides)
    p.validate()
    clock = _Clock()
    img = color_image(image, channel_axis)
    full_shape = img.shape[:2]
    if min(full_shape) < 8:
        raise InvalidInputError(f"image: expected at least 8x8 pixels, got {full_shape}")
    r0 = c0 = 0
    if roi is not None:
        if not isinstance(roi, (tuple, list, np.ndarray)) or len(roi) != 4 or not all(
            isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in roi
        ):
            raise InvalidInputError(f"roi: expected four ints (row0, col0, row1, col1), got {roi!r}")
        r0, c0, r1, c1 = (int(v) for v in roi)
        if not (0 <= r0 < r1 <= full_shape[0] and 0 <= c0 < c1 <= full_shape[1]) or min(r1 - r0, c1 - c0) < 8:
            raise InvalidInputError(f"roi: expected (row0, col0, row1, col1) inside {full_shape}, at least 8x8, got {roi}")
        img = np.ascontiguousarray(img[r0:r1, c0:c1])
    hint = _axis_hint(axis_hint, r0, c0)
    if p.deinterlace is not None:
        img = _deinterlace(img, p.deinterlace)
        clock.lap("deinterlace")
    shape = img.shape[:2]

    maps = _grey_maps(img, p.feature, float(p.high_intensity), None if p.dark_level is None else float(p.dark_level))
    meaningless, high = maps.meaningless, maps.high
    clock.lap("high-intensity classification and purity computation")
    # the optic's dark surround is outside the view, and the view is eroded
    # by the margin (one native call, ``chromaseg::instrument::field_of_view``)
    dark = maps.dark if p.use_field_of_view and p.dark_level is not None else None
    view = _core.instrument_view(dark, (int(shape[0]), int(shape[1])), int(p.view_margin))
    clock.lap("field of view")
    feat = maps.feature
    filt = K.sigma_filter(feat, p.half_window, p.sigma, p.min_fraction)
    clock.lap("sigma filtering")
    counted = view & ~meaningless
    n_counted = int(counted.sum())
    if n_counted == 0:
        reason = "no meaningful pixel (black, saturated or empty view)"
        return _wrap(_empty(shape, reason, p, clock, feat=filt), full_shape, r0, c0)
    if thresholds is None:
        hist = threshold.smooth_histogram(K.histogram(filt, counted), p.histogram_sigma)
        clock.lap("histogram computation and smoothing")
        rec = threshold.recursive_otsu(hist, p.max_iterations, eta_min=p.eta_min, min_pixels=p.min_pixels,
                                       min_peaks=p.min_peaks)
        ts, etas = rec.thresholds, rec.etas
        clock.lap("iterative thresholding")
    else:
        try:
            ts = tuple(int(t) for t in thresholds)
        except (TypeError, ValueError):
            raise InvalidInputError(f"thresholds: expected a sequence of ints, got {thresholds!r}") from None
        if any(not 0 <= t <= 255 for t in ts):
            raise InvalidInputError(f"thresholds: levels must lie in [0, 255], got {ts}")
        etas = tuple(0.0 for _ in ts)  # not recomputed
    if not ts:
        reason = "feature histogram has a single mode (all-grey or uniform frame)"
        return _wrap(_empty(shape, reason, p, clock, feat=filt), full_shape, r0, c0)
    view_px = max(int(view.sum()), 1)
    if p.core_level == "auto":
        levels = list(range(len(ts)))
    else:
        lv = int(p.core_level)
        levels = [lv % len(ts) if -len(ts) <= lv < len(ts) else len(ts) - 1]
    best_level: tuple[float, int, Any] | None = None
    for lv in levels:
        level = _level_candidates(filt, high, view, ts[lv], view_px, p, img)
        labels, rho, keep, order = level
        score = float(rho[keep[0]]) if keep else math.inf
        # the level whose best candidate lies least on the border; ties: deeper
        if best_level is None or score <= best_level[0]:
            best_level = (score, lv, level)
    assert best_level is not None
    labels, rho, keep, order = best_level[2]
    if keep and p.relative_ratio is not None:
        limit = p.relative_ratio * float(rho[keep[0]]) + 0.05
        keep = [i for i in keep if rho[i] <= limit]
    keep = keep[: p.max_candidates]
    if p.select == "lowest":
        keep = keep[:1] if keep else order[:1]
    clock.lap("minor region removal and region choice")
    if not keep:
        reason = "no grey region touches the image border"
        return _wrap(_empty(shape, reason, p, clock, ts, etas, filt), full_shape, r0, c0)
    # rank: 1..k for the kept cores
    rank = np.zeros(rho.size, np.uint32)
    for r, i in enumerate(keep, start=1):
        rank[i] = r
    cores = rank[labels]
    if p.grow or p.fill_holes > 0:
        # holes in a grown region are logos, screws and highlights on the shaft
        cores = _grow(img, filt, cores, view, ts, p, view_px)
    clock.lap("region growing")
    cand_labels = cores.astype(np.uint32, copy=False)
    mask = cand_labels > 0
    g = K.region_graph(np.ascontiguousarray(cand_labels), len(keep) + 1)
    cands = []
    g_bbox, g_cen, g_area = np.asarray(g["bbox"]), np.asarray(g["centroid"]), np.asarray(g["area"])
    for r, i in enumerate(keep, start=1):
        bb = tuple(int(v) for v in g_bbox[r])
        cen = tuple(float(v) for v in g_cen[r])
        cands.append(Candidate(r, int(g_area[r]), float(rho[i]), bb, cen, True))  # type: ignore[arg-type]
    pairs, why = _lines_in_box(img, cand_labels, len(keep), view, p, clock, hint)
    cands = [dataclasses.replace(c, lines=q) for c, q in zip(cands, pairs)]
    with_lines = [q for q in pairs if q is not None]
    # the best supported pair is the shaft the result reports (near the axis hint first)
    lines = max(with_lines, key=lambda q: q.lines[0].n_inliers + q.lines[1].n_inliers) if with_lines else None
    if hint is not None and lines is not None:
        top = lines.lines[0].n_inliers + lines.lines[1].n_inliers
        close = [q for q in with_lines if segment_distance(q.axis, hint[0], hint[1]) <= hint[2]
                 and q.lines[0].n_inliers + q.lines[1].n_inliers >= 0.5 * top]
        if close:
            lines = max(close, key=lambda q: q.lines[0].n_inliers + q.lines[1].n_inliers)
    return _wrap(InstrumentResult(
        mask=mask,
        labels=cand_labels,
        candidates=tuple(cands),
        thresholds=tuple(ts),
        etas=tuple(etas),
        lines=lines,
        timings=MappingProxyType(dict(clock.times)),
        reason=why,
        params=p,
        feature=filt,
    ), full_shape, r0, c0)



def _axis_hint(hint: Any, r0: int, c0: int) -> tuple[float, float, float] | None:
    """Validate a (row, col, tolerance) hint and move it into roi coordinates."""
    if hint is None:
        return None
    try:
        row, col, tol = (float(v) for v in hint)
    except (TypeError, ValueError):
        raise InvalidInputError(f"axis_hint: expected (row, col, tolerance), got {hint!r}") from None
    if not (math.isfinite(row) and math.isfinite(col) and math.isfinite(tol) and tol > 0):
        raise InvalidInputError(f"axis_hint: expected finite row, col and a tolerance > 0, got {hint!r}")
    return row - r0, col - c0, tol



def _wrap(res: InstrumentResult, full: tuple[int, int], r0: int, c0: int) -> InstrumentResult:
    """Place a result computed on a roi back into the full frame."""
    if res.mask.shape == full:
        return res
    h, w = res.mask.shape
    mask = np.zeros(full, bool)
    mask[r0:r0 + h, c0:c0 + w] = res.mask
    labels = np.zeros(full, np.uint32)
    labels[r0:r0 + h, c0:c0 + w] = res.labels
    feat = np.zeros(full, np.uint8)
    feat[r0:r0 + h, c0:c0 + w] = res.feature
    cands = tuple(dataclasses.replace(
        c, bbox=(c.bbox[0] + r0, c.bbox[1] + c0, c.bbox[2] + r0, c.bbox[3] + c0),
        centroid=(c.centroid[0] + r0, c.centroid[1] + c0)) for c in res.candidates)
    lines = None
    if res.lines is not None:
        a, b = res.lines.lines
        lines = LinePair((_shift_line(a, r0, c0), _shift_line(b, r0, c0)), _shift_line(res.lines.axis, r0, c0),
                         res.lines.confidence)
    return dataclasses.replace(res, mask=mask, labels=labels, candidates=cands, lines=lines, feature=feat)
