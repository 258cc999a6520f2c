"""The line stage of the instrument pipeline: the shaft's two straight
limbs (Hough transform, peaks, gap splitting, robust refits, the pair
tests and the colour-edge refinement)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import edges
from . import _kernels as K
from .._instrument_pose import segment_distance
from .._validate import bool_param, float_param, int_param, mask_array, real_array
from ..errors import InvalidInputError
from .params import _RULES, InstrumentParams
from .result import Line, LinePair, _Clock


def _line_from_refined(ref: Any) -> Line:
    fit = ref.fit
    return Line(
        rho=float(fit.rho),
        theta=float(fit.theta),
        p0=(float(ref.start[0]), float(ref.start[1])),
        p1=(float(ref.end[0]), float(ref.end[1])),
        n_inliers=int(ref.n_inliers),
        rms=float(fit.rms),
    )


def _angle_diff(t1: float, t2: float) -> float:
    """Angle between two line normals modulo π, in [0, π/2]."""
    d = abs(t1 - t2) % math.pi
    return min(d, math.pi - d)


def _distance_at(line: Line, row: float, col: float) -> float:
    return col * math.cos(line.theta) + row * math.sin(line.theta) - line.rho


def _bisector(a: Line, b: Line) -> Line:
    """Axis between two lines: the mean direction through the midpoint of
    the segment midpoints, spanning the union of their projections."""
    da = np.array(a.direction)
    db = np.array(b.direction)
    if float(np.dot(da, db)) < 0:
        db = -db
    d = da + db
    d /= np.linalg.norm(d)
    mid = 0.25 * (np.array(a.p0) + np.array(a.p1) + np.array(b.p0) + np.array(b.p1))
    pts = np.array([a.p0, a.p1, b.p0, b.p1])
    s = (pts - mid) @ d
    p0 = mid + d * s.min()
    p1 = mid + d * s.max()
    # normal (cos θ, sin θ) in (x, y) = (col, row) is perpendicular to d = (drow, dcol)
    theta = math.atan2(-d[1], d[0])  # d = (cos θ, -sin θ)
    if theta >= math.pi / 2:
        theta -= math.pi
    elif theta < -math.pi / 2:
        theta += math.pi
    rho = mid[1] * math.cos(theta) + mid[0] * math.sin(theta)
    return Line(rho, theta, (float(p0[0]), float(p0[1])), (float(p1[0]), float(p1[1])),
                a.n_inliers + b.n_inliers, 0.5 * (a.rms + b.rms))


def fit_line_pair(
    points: Any,
    shape: tuple[int, int],
    *,
    n_theta: int = 180,
    num_peaks: int = 8,
    epsilon: float = 1.5,
    max_pair_angle: float = 15.0,
    min_pair_width: float = 6.0,
    orientation: Any = None,
    peak_threshold: float = 0.25,
    max_gap: float = 10.0,
    min_inliers: int = 20,
    region: Any = None,
    min_fill: float = 0.7,
    max_outside_fill: float = 0.5,
    exact_peaks: bool = False,
    axis_point: tuple[float, float] | None = None,
    axis_tolerance: float = 20.0,
) -> LinePair | None:
    """The pair of straight lines bounding a cylinder's image (sheet J.3).

    Hough transform of the edge points (θ over [-π/2, π/2), 1 px in ρ),
    ``num_peaks`` peaks (scikit-image's peak rules), each refined by a robust
    (Huber) total-least-squares fit of the points within ``epsilon`` px. A
    pair is two refined lines whose angle differs by at most
    ``max_pair_angle`` degrees, whose distance at their common middle is at
    least ``min_pair_width`` px, and whose extents overlap along the common
    direction; the pair of largest total inlier count wins (ties: the first
    peaks).

    Parameters
    ----------
    points : (K, 2) array_like
        Edge pixels as (row, col).
    shape : (int, int)
        Image shape (sets the Hough distance range).
    orientation : (K,) array_like, optional
        Gradient direction of each point (radians, Di Zenzo's θ) for oriented
        voting; None votes for every angle.
    peak_threshold : float
        Hough peaks must reach this fraction of the highest accumulator
        cell (scikit-image's default is 0.5; a lower value keeps the weaker
        second limb).
    max_gap : float
        Gap splitting: a refined line keeps the longest run of its inliers
        whose consecutive projections are at most this far apart (px), and
        is refitted (Huber) on that run alone.
    min_inliers : int
        Lines with fewer inliers in their run are dropped.
    region : (M, N) array_like of bool, optional
        The region the pair must bound: at least ``min_fill`` of the points
        sampled along the pair's axis must lie in it, and at most
        ``max_outside_fill`` of the points 5 px outside each line.
    max_outside_fill : float
        See ``region``: rejects pairs of lines inside the region.
    exact_peaks : bool
        Pick peaks with :func:`chromaseg.edges.hough_line_peaks` (exactly
        scikit-image's rules, a few ms) instead of the greedy picker (the
        highest cells first, each suppressing a 9-distance × 10-angle
        window around it, with the angle wrap; about 0.1 ms).
    axis_point : (float, float), optional
        (row, col), possibly outside the image: pairs whose axis (the
        bisector) passes within ``axis_tolerance`` px of it
        (:func:`segment_distance`: the offset at the axis segment's middle
        that would explain the miss, an angular criterion far away) are
        preferred, when they have at least half the support of the best
        pair,
        to the others whatever their support (the tracker's insertion-point
        constraint, :class:`InstrumentTracker`); when none does, the
        unconstrained choice is kept.
    axis_tolerance : float
        See ``axis_point``.

    Returns
    -------
    LinePair or None
        None when fewer than two lines or no valid pair exist.

    Notes
    -----
    :func:`segment` runs the same rules (greedy peaks, ``max_outside_fill``
    0.5) natively, one call per candidate
    (``chromaseg::instrument::line_candidates``); this function keeps the
    numpy implementation, which also serves ``exact_peaks``. The two agree
    to 1e-7 px (``tests/test_instrument_native.py``).
    """
    pts = real_array(points, "points")
    if pts.size % 2 or (pts.ndim == 2 and pts.shape[1] != 2) or pts.ndim > 2:
        raise InvalidInputError(f"points: expected (P, 2) (row, col) coordinates, got shape {pts.shape}")
    pts = pts.reshape(-1, 2)
    if not isinstance(shape, (tuple, list)) or len(shape) != 2:
        raise InvalidInputError(f"shape: expected (rows, cols), got {shape!r}")
    shape = (int_param("shape[0]", shape[0], 1, 2**31 - 1), int_param("shape[1]", shape[1], 1, 2**31 - 1))
    for name, value in (("n_theta", n_theta), ("num_peaks", num_peaks), ("epsilon", epsilon),
                        ("max_pair_angle", max_pair_angle), ("min_pair_width", min_pair_width),
                        ("peak_threshold", peak_threshold), ("max_gap", max_gap), ("min_inliers", min_inliers),
                        ("min_fill", min_fill)):
        rule = _RULES[name]
        (int_param if rule[0] == "int" else float_param)(name, value, rule[1], rule[2])
    float_param("max_outside_fill", max_outside_fill, 0.0, 1.0)
    bool_param("exact_peaks", exact_peaks)
    axis_tolerance = float_param("axis_tolerance", axis_tolerance, 0.0, None)
    if axis_point is not None:
        if not isinstance(axis_point, (tuple, list, np.ndarray)) or len(axis_point) != 2:
            raise InvalidInputError(f"axis_point: expected (row, col), got {axis_point!r}")
        axis_point = (float_param("axis_point", axis_point[0]), float_param("axis_point", axis_point[1]))
    if np.abs(pts).max(initial=0.0) > 2**31:
        raise InvalidInputError("points: coordinates must be pixel positions (|x| <= 2**31)")
    if region is not None:
        region = mask_array(region, shape, "region")
    if pts.shape[0] < 4:
        return None
    ipts = np.round(pts).astype(np.intp)
    hs = edges.hough_line_points(ipts[:, 0], ipts[:, 1], shape, np.linspace(-np.pi / 2, np.pi / 2, n_theta, endpoint=False),
                                 orientation=orientation)
    return _pair_from_hough(np.ascontiguousarray(pts, dtype=np.float64), hs, num_peaks=num_peaks, epsilon=epsilon,
                            max_pair_angle=max_pair_angle, min_pair_width=min_pair_width,
                            peak_threshold=peak_threshold, max_gap=max_gap, min_inliers=min_inliers, region=region,
                            min_fill=min_fill, max_outside_fill=max_outside_fill, exact_peaks=exact_peaks,
                            axis_point=axis_point, axis_tolerance=axis_tolerance)


def _fit_line_pair(pts: np.ndarray, shape: tuple[int, int], orientation: np.ndarray | None, region: np.ndarray,
                   p: InstrumentParams, axis_point: tuple[float, float] | None,
                   axis_tolerance: float) -> LinePair | None:
    """:func:`fit_line_pair` of the pipeline: (K, 2) float64 edge pixels
    inside ``shape`` from ``np.argwhere``, the parameters already checked."""
    if pts.shape[0] < 4:
        return None
    raw, pairs = K.line_pairs(pts, shape, p, orientation, region)
    lines = [Line(rho, theta, p0, p1, n, rms) for rho, theta, p0, p1, n, rms in raw]
    return _choose_pair(lines, pairs, math.radians(p.max_pair_angle), axis_point, axis_tolerance)


def _choose_pair(lines: list[Line], pairs: list[tuple[int, int]], max_angle: float,
                 axis_point: tuple[float, float] | None, axis_tolerance: float) -> LinePair | None:
    """The pair of largest support among the passing ``pairs`` (in loop
    order; ties: the first), or the best one whose axis passes near
    ``axis_point`` when it has at least half that support."""
    best: tuple[float, int, int] | None = None
    best_near: tuple[float, int, int] | None = None
    for i, j in pairs:
        a, b = lines[i], lines[j]
        score = a.n_inliers + b.n_inliers
        if best is None or score > best[0]:
            best = (score, i, j)
        if axis_point is not None and (best_near is None or score > best_near[0]) \
                and segment_distance(_bisector(a, b), *axis_point) <= axis_tolerance:
            best_near = (score, i, j)
    if best is None:
        return None
    if best_near is not None and best_near[0] >= 0.5 * best[0]:
        best = best_near
    a, b = lines[best[1]], lines[best[2]]
    density = (a.n_inliers + b.n_inliers) / max(a.length + b.length, 1.0)
    agreement = 1.0 - _angle_diff(a.theta, b.theta) / max(max_angle, 1e-9)
    conf = float(np.clip(density, 0.0, 1.0) * np.clip(agreement, 0.0, 1.0))
    return LinePair((a, b), _bisector(a, b), conf)


def _pair_from_hough(pts: np.ndarray, hs: tuple[np.ndarray, np.ndarray, np.ndarray], *, num_peaks: int,
                     epsilon: float, max_pair_angle: float, min_pair_width: float, peak_threshold: float,
                     max_gap: float, min_inliers: int, region: np.ndarray | None, min_fill: float,
                     max_outside_fill: float, exact_peaks: bool, axis_point: tuple[float, float] | None,
                     axis_tolerance: float) -> LinePair | None:
    """Peaks, refined lines and the best pair from a Hough accumulator
    (checked arguments)."""
    hspace = hs[0]
    top = float(hspace.max()) if hspace.size else 0.0
    if exact_peaks:
        _, ang, dist = edges.hough_line_peaks(*hs, num_peaks=num_peaks, threshold=max(peak_threshold * top, 2.0))
    else:
        ang, dist = _greedy_peaks(hspace, hs[1], hs[2], num_peaks, max(peak_threshold * top, 2.0))
    lines: list[Line] = []
    for th, rh in zip(ang, dist):
        ref = K.refine_line(pts, float(rh), float(th), epsilon)
        if ref is None or int(ref["segment_inliers"]) < 2:
            continue
        ln = _longest_run(pts[ref["inliers"]], max_gap, epsilon)
        if ln is not None and ln.n_inliers >= min_inliers:
            lines.append(ln)
    max_angle = math.radians(max_pair_angle)
    reg = None if region is None else np.asarray(region, dtype=bool)
    pairs: list[tuple[int, int]] = []
    for i in range(len(lines)):
        for j in range(i + 1, len(lines)):
            a, b = lines[i], lines[j]
            dth = _angle_diff(a.theta, b.theta)
            if dth > max_angle:
                continue
            mid = 0.25 * (np.array(a.p0) + np.array(a.p1) + np.array(b.p0) + np.array(b.p1))
            width = abs(_distance_at(a, mid[0], mid[1]) - _distance_at(b, mid[0], mid[1]) * _same_side(a, b))
            if width < min_pair_width:
                continue
            if not _overlap(a, b):
                continue
            if reg is not None and _fill(a, b, reg) < min_fill:
                continue
            if reg is not None and _outside_fill(a, b, reg) > max_outside_fill:
                continue
            pairs.append((i, j))
    return _choose_pair(lines, pairs, max_angle, axis_point, axis_tolerance)


def _greedy_peaks(hspace: np.ndarray, angles: np.ndarray, dists: np.ndarray, num_peaks: int,
                  threshold: float, min_distance: int = 9, min_angle: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Highest accumulator cells first, each suppressing its neighbourhood;
    ties in raster order of (distance, angle). Suppression wraps in angle,
    mirroring the distance (θ and θ ± π are the same line with -ρ)."""
    h = np.asarray(hspace)
    n_d, n_a = h.shape
    flat = h.ravel()
    cand = np.flatnonzero(flat >= threshold)
    if cand.size == 0:
        return np.zeros(0), np.zeros(0)
    if cand.size > 4096:
        part = np.argpartition(-flat[cand], 4096)[:4096]
        cand = cand[part]
    order = cand[np.lexsort((cand, -flat[cand]))]
    chosen_d: list[int] = []
    chosen_a: list[int] = []
    rd, ra = min_distance // 2, min_angle // 2
    for idx in order:
        d, a = divmod(int(idx), n_a)
        ok = True
        for cd, ca in zip(chosen_d, chosen_a):
            da = abs(a - ca)
            if da <= ra and abs(d - cd) <= rd:
                ok = False
                break
            if n_a - da <= ra and abs((n_d - 1 - d) - cd) <= rd:  # across the wrap
                ok = False
                break
        if ok:
            chosen_d.append(d)
            chosen_a.append(a)
            if len(chosen_d) >= num_peaks:
                break
    return np.asarray(angles)[chosen_a], np.asarray(dists)[chosen_d]


def _longest_run(pts: np.ndarray, max_gap: float, epsilon: float) -> Line | None:
    """Refit the longest gap-free run of collinear points."""
    if pts.shape[0] < 2:
        return None
    fit = K.fit_line(np.ascontiguousarray(pts, dtype=np.float64))
    d = np.asarray(fit["direction"], dtype=np.float64)
    t = (pts - np.asarray(fit["point"], dtype=np.float64)) @ d
    order = np.argsort(t, kind="stable")
    ts = t[order]
    cuts = np.flatnonzero(np.diff(ts) > max_gap)
    starts = np.concatenate(([0], cuts + 1))
    ends = np.concatenate((cuts + 1, [ts.size]))
    k = int(np.argmax(ends - starts))
    run = pts[order[starts[k]:ends[k]]]
    if run.shape[0] < 2:
        return None
    fit = K.fit_line(np.ascontiguousarray(run, dtype=np.float64))
    d = np.asarray(fit["direction"], dtype=np.float64)
    c = np.asarray(fit["point"], dtype=np.float64)
    tt = (run - c) @ d
    p0 = c + d * tt.min()
    p1 = c + d * tt.max()
    return Line(float(fit["rho"]), float(fit["theta"]), (float(p0[0]), float(p0[1])), (float(p1[0]), float(p1[1])),
                int(run.shape[0]), float(fit["rms"]))


def _native_run(pts: np.ndarray, max_gap: float) -> Line | None:
    """:func:`_longest_run` natively (``_core.instrument_longest_run``)."""
    r = K.longest_run(pts, max_gap)
    return None if r is None else Line(*r)


def _fill(a: Line, b: Line, region: np.ndarray, n: int = 24) -> float:
    """Share of points between the two lines (on segments joining their
    matched samples) that lie in the region."""
    da = np.array(a.direction)
    pa0, pa1 = np.array(a.p0), np.array(a.p1)
    pb0, pb1 = np.array(b.p0), np.array(b.p1)
    if float(np.dot(pb1 - pb0, da)) < 0:
        pb0, pb1 = pb1, pb0
    s = np.linspace(0.1, 0.9, n)[:, None]
    qa = pa0 + (pa1 - pa0) * s
    qb = pb0 + (pb1 - pb0) * s
    pts = np.concatenate([qa + (qb - qa) * f for f in (0.3, 0.5, 0.7)])
    r = np.clip(np.round(pts[:, 0]).astype(int), 0, region.shape[0] - 1)
    c = np.clip(np.round(pts[:, 1]).astype(int), 0, region.shape[1] - 1)
    return float(region[r, c].mean())


def _fill_all_holes(mask: np.ndarray) -> np.ndarray:
    """The mask with every hole filled: background components (4-connected)
    that do not touch the image border."""
    lab, n = K.label(~mask, 4)
    edge = np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]])
    outer = np.zeros(n + 1, bool)
    outer[edge] = True
    outer[0] = True  # label 0 is the mask itself
    return mask | ~outer[lab]


def _outside_fill(a: Line, b: Line, region: np.ndarray, offset: float = 5.0, n: int = 24) -> float:
    """Share of points just outside the pair (``offset`` px beyond each line,
    away from the other one) that lie in the region: low for the two limbs
    of a region, high for two lines inside it (highlights, logos)."""
    h, w = region.shape
    vals = []
    for ln, other in ((a, b), (b, a)):
        nrm = np.array([math.sin(ln.theta), math.cos(ln.theta)])  # (row, col) of the normal
        mid_o = 0.5 * (np.array(other.p0) + np.array(other.p1))
        if float(np.dot(mid_o - np.array(ln.p0), nrm)) > 0:
            nrm = -nrm  # point away from the other line
        s = np.linspace(0.1, 0.9, n)[:, None]
        q = np.array(ln.p0) + (np.array(ln.p1) - np.array(ln.p0)) * s + offset * nrm
        r = np.round(q[:, 0]).astype(int)
        c = np.round(q[:, 1]).astype(int)
        inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        if inside.any():
            vals.append(region[r[inside], c[inside]])
    return float(np.concatenate(vals).mean()) if vals else 0.0


def _same_side(a: Line, b: Line) -> float:
    """+1 when the normals of a and b point the same way, else -1."""
    na = (math.cos(a.theta), math.sin(a.theta))
    nb = (math.cos(b.theta), math.sin(b.theta))
    return 1.0 if na[0] * nb[0] + na[1] * nb[1] >= 0 else -1.0


def _overlap(a: Line, b: Line) -> bool:
    d = np.array(a.direction)
    sa = sorted([float(np.dot(a.p0, d)), float(np.dot(a.p1, d))])
    sb = sorted([float(np.dot(b.p0, d)), float(np.dot(b.p1, d))])
    return min(sa[1], sb[1]) > max(sa[0], sb[0])


def _lines(img: np.ndarray, labels: np.ndarray, n: int, view: np.ndarray, p: InstrumentParams,
           clock: _Clock, box: tuple[int, int, int, int], frame: tuple[int, int],
           axis_hint: tuple[float, float, float] | None = None) -> tuple[list[LinePair | None], str | None]:
    """Line pairs of the largest ``p.max_line_candidates`` candidates, in
    the box ``box`` = (r0, c0, r1, c1) of a frame of shape ``frame``."""
    mask = labels > 0
    # the contour on the image border or on the optic's surround is not an
    # edge of the instrument: keep the band away from both
    margin = p.band_outer + 2
    keep_out = np.zeros(mask.shape, bool)
    r0, c0, r1, c1 = box
    if r0 == 0:
        keep_out[:margin] = True
    if r1 == frame[0]:
        keep_out[-margin:] = True
    if c0 == 0:
        keep_out[:, :margin] = True
    if c1 == frame[1]:
        keep_out[:, -margin:] = True
    if not view.all():
        keep_out |= K.dilation(~view, margin)
    band = K.boundary_band(mask, p.band_inner, p.band_outer) & ~keep_out
    clock.lap("erosion and dilation")
    if p.edge_source == "mask":
        # the outer contour only: holes (logos, highlights) have straight
        # edges inside the shaft
        solid = _fill_all_holes(mask)
        e = solid & ~K.erosion(solid, 1, "cross") & ~keep_out
        direction = None
    else:
        mag, direction = K.di_zenzo(img, band)
        vals = mag[band]
        if vals.size == 0 or float(vals.max()) <= 0:
            clock.lap("edge detection")
            return [None] * n, "no colour edge around the region"
        high = float(np.quantile(vals, p.edge_quantile))
        e = K.color_canny(img, max(high * 0.5, 1e-6), max(high, 1e-6), band)
    clock.lap("edge detection")
    pairs: list[LinePair | None] = []
    areas = np.bincount(labels.ravel(), minlength=n + 1)[1:]
    # the largest candidates get lines (a big region is a shaft, small ones
    # are tips, clips and specks)
    chosen = set((np.argsort(-areas, kind="stable")[: p.max_line_candidates] + 1).tolist())
    for r in range(1, n + 1):
        if r not in chosen:
            pairs.append(None)
            continue
        band_r = K.boundary_band(labels == r, p.band_inner, p.band_outer) if n > 1 else band
        er = e & band_r
        pts = np.argwhere(er).astype(np.float64)
        orient = None if direction is None else direction[er]
        pairs.append(_fit_line_pair(pts, (int(img.shape[0]), int(img.shape[1])), orient, labels == r, p,
                                    None if axis_hint is None else (axis_hint[0], axis_hint[1]),
                                    20.0 if axis_hint is None else axis_hint[2]))
    clock.lap("hough transform and robust line fitting")
    if p.edge_source == "mask" and p.refine_distance > 0 and any(q is not None for q in pairs):
        pairs = _refine_pairs_with_colour(img, mask, pairs, keep_out, p)
        clock.lap("colour-edge refinement")
    why = None if any(q is not None for q in pairs) else "no pair of straight lines bounds the region"
    return pairs, why


def _lines_in_box(img: np.ndarray, labels: np.ndarray, n: int, view: np.ndarray, p: InstrumentParams,
                  clock: _Clock, axis_hint: tuple[float, float, float] | None = None
                  ) -> tuple[list[LinePair | None], str | None]:
    """:func:`_lines` on the bounding box of the candidates (plus a margin),
    with the results moved back to frame coordinates. The image border and
    the view's edge keep their meaning: the box is cut only where the
    frame has more pixels."""
    rows = np.flatnonzero(labels.any(axis=1))
    cols = np.flatnonzero(labels.any(axis=0))
    if rows.size == 0:
        return [None] * n, "no region"
    m = max(p.band_outer, int(math.ceil(p.refine_distance))) + 4
    h, w = labels.shape
    r0, r1 = max(int(rows[0]) - m, 0), min(int(rows[-1]) + 1 + m, h)
    c0, c1 = max(int(cols[0]) - m, 0), min(int(cols[-1]) + 1 + m, w)
    if (r0, c0, r1, c1) == (0, 0, h, w):
        return _lines(img, labels, n, view, p, clock, (0, 0, h, w), (h, w), axis_hint)
    sub = np.ascontiguousarray(img[r0:r1, c0:c1])
    pairs, why = _lines(sub, np.ascontiguousarray(labels[r0:r1, c0:c1]), n,
                        np.ascontiguousarray(view[r0:r1, c0:c1]), p, clock, (r0, c0, r1, c1), (h, w),
                        None if axis_hint is None else (axis_hint[0] - r0, axis_hint[1] - c0, axis_hint[2]))
    out: list[LinePair | None] = []
    for q in pairs:
        if q is None:
            out.append(None)
            continue
        a, b = q.lines
        out.append(LinePair((_shift_line(a, r0, c0), _shift_line(b, r0, c0)), _shift_line(q.axis, r0, c0),
                            q.confidence))
    return out, why


def _refine_pairs_with_colour(img: np.ndarray, mask: np.ndarray, pairs: list[LinePair | None],
                              keep_out: np.ndarray, p: InstrumentParams) -> list[LinePair | None]:
    """Move each line of a mask-based pair onto the colour edge next to it,
    by sub-pixel edge localisation along the line's normal.

    The Di Zenzo magnitude ``m`` is computed in a band of
    ``refine_distance + 1`` px around the region. Every pixel along the
    line's segment, ``m`` is sampled (bilinearly) across the line at the
    offsets s = −D, ..., D px (D = ``refine_distance``); the largest sample
    at an inner offset s₀, if it reaches the ``edge_quantile`` of ``m`` in
    the band, is the profile's edge, placed at the vertex of the parabola
    through its three samples,

        s* = s₀ + (m(s₀ − 1) − m(s₀ + 1)) / (2 (m(s₀ − 1) − 2 m(s₀) + m(s₀ + 1))),

    which lies on the crack between the two pixels of a sharp step (the
    Sobel responses on either side of it are equal) and on the half-mixture
    line of a blurred one, to a fraction of a pixel, where the grown mask's
    contour is quantised to whole (half-resolution) pixels. Samples off the
    image or outside the band are 0. The longest gap-free run of these edge points is
    fitted robustly; the refined line replaces the mask line when it keeps
    at least half of its support, its middle stays within D px of it and it
    turns by at most 5°.
    """
    d = p.refine_distance
    r = int(math.ceil(d)) + 1
    band = K.boundary_band(mask, r, r) & ~keep_out
    mag, _ = K.di_zenzo(img, band)
    vals = mag[band]
    if vals.size == 0 or float(vals.max()) <= 0:
        return pairs
    high = float(np.quantile(vals, p.edge_quantile))
    m = mag.astype(np.float64)
    out: list[LinePair | None] = []
    for pair in pairs:
        if pair is None:
            out.append(None)
            continue
        new_lines = []
        for k, ln in enumerate(pair.lines):
            best = ln
            pts = _edge_profile_points(m, ln, pair.lines[1 - k], d, high)
            if pts.shape[0] >= max(p.min_inliers, 2):
                ref = _native_run(pts, p.max_gap)
                if ref is not None and ref.n_inliers >= 0.5 * ln.n_inliers:
                    mid = 0.5 * (np.array(ref.p0) + np.array(ref.p1))
                    off = abs(_distance_at(ln, mid[0], mid[1]))
                    if off <= d and _angle_diff(ref.theta, ln.theta) <= math.radians(5.0):
                        best = ref
            new_lines.append(best)
        a, b = new_lines
        out.append(LinePair((a, b), _bisector(a, b), pair.confidence))
    return out


def _bilinear(m: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``m`` at (rows, cols); 0 outside the image."""
    h, w = m.shape
    r0 = np.floor(rows).astype(np.intp)
    c0 = np.floor(cols).astype(np.intp)
    fr = rows - r0
    fc = cols - c0
    ok = (r0 >= 0) & (c0 >= 0) & (r0 < h - 1) & (c0 < w - 1)
    r0 = np.where(ok, r0, 0)
    c0 = np.where(ok, c0, 0)
    v = (m[r0, c0] * (1 - fr) * (1 - fc) + m[r0 + 1, c0] * fr * (1 - fc)
         + m[r0, c0 + 1] * (1 - fr) * fc + m[r0 + 1, c0 + 1] * fr * fc)
    return np.where(ok, v, 0.0)


def _edge_profile_points(m: np.ndarray, ln: Line, other: Line, d: float, high: float) -> np.ndarray:
    """Sub-pixel colour-edge points across ``ln`` (see
    :func:`_refine_pairs_with_colour`), as (K, 2) (row, col)."""
    length = ln.length
    n_t = int(length) + 1
    if n_t < 2:
        return np.zeros((0, 2))
    direction = np.array(ln.direction)
    nrm = np.array([math.sin(ln.theta), math.cos(ln.theta)])  # (row, col) of the normal
    inward = 0.5 * (np.array(other.p0) + np.array(other.p1)) - np.array(ln.p0)
    if float(np.dot(inward, nrm)) < 0:
        nrm = -nrm  # point toward the other line: the region's inside
    ts = np.linspace(0.0, length, n_t)
    n_s = int(math.floor(d))
    ss = np.arange(-n_s, n_s + 1, dtype=np.float64)
    base = np.array(ln.p0) + ts[:, None] * direction
    rows = base[:, None, 0] + ss[None, :] * nrm[0]
    cols = base[:, None, 1] + ss[None, :] * nrm[1]
    prof = _bilinear(m, rows, cols)
    if prof.shape[1] < 3:
        return np.zeros((0, 2))
    inner = prof[:, 1:-1]
    peak = (inner >= prof[:, :-2]) & (inner >= prof[:, 2:]) & (inner >= high) & (inner > 0)
    # the significant local maximum nearest to the line (the mask contour
    # is within a few pixels of the boundary; farther edges are highlights
    # on the shaft or shadows beside it)
    k = np.argmin(np.where(peak, np.abs(ss[1:-1])[None, :], np.inf), axis=1) + 1
    idx = np.arange(n_t)
    m0 = prof[idx, k]
    lo = prof[idx, k - 1]
    hi = prof[idx, k + 1]
    ok = peak[idx, k - 1]
    den = lo - 2.0 * m0 + hi
    delta = np.where(den < 0, 0.5 * (lo - hi) / np.where(den < 0, den, -1.0), 0.0)
    s_star = ss[k] + np.clip(delta, -0.5, 0.5)
    pts = base + s_star[:, None] * nrm
    return np.ascontiguousarray(pts[ok])


def _shift_line(line: Line, r0: int, c0: int) -> Line:
    rho = line.rho + c0 * math.cos(line.theta) + r0 * math.sin(line.theta)
    return Line(rho, line.theta, (line.p0[0] + r0, line.p0[1] + c0), (line.p1[0] + r0, line.p1[1] + c0),
                line.n_inliers, line.rms)
