"""The insertion point of a laparoscopic instrument: robust intersections of
lines and planes, and their online form.

Part of the instrument-pose API (re-exported by :mod:`chromaseg.instrument`
through ``chromaseg._instrument_pose``, whose docstring says what is
observable with a static or a moving endoscope).

* :func:`intersect_lines_2d` — the image point all axis images pass through
  (static endoscope), with segment-weighted distances.
* :func:`intersect_lines_3d` — the 3-D point nearest to all 3-D axes.
* :func:`intersect_planes` — the 3-D point on all planes (moving endoscope
  with known poses, no radius).
* :class:`InsertionPointEstimator` — incremental normal equations with
  forgetting and outlier rejection, used by
  :class:`chromaseg.instrument.InstrumentTracker`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ._validate import float_param
from .errors import InvalidInputError

__all__ = [
    "InsertionPoint",
    "intersect_lines_2d",
    "intersect_lines_3d",
    "intersect_planes",
    "InsertionPointEstimator",
    "segment_distance",
]

Loss = Literal["huber", "cauchy", "l2"]


def _finite_float(name: str, value: Any, *, positive: bool = False, minimum: float | None = None,
                  maximum: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidInputError(f"{name}: expected a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise InvalidInputError(f"{name}: expected a finite number, got {value!r}")
    if positive and not v > 0:
        raise InvalidInputError(f"{name}: expected a number > 0, got {value!r}")
    if minimum is not None and v < minimum:
        raise InvalidInputError(f"{name}: expected a number >= {minimum}, got {value!r}")
    if maximum is not None and v > maximum:
        raise InvalidInputError(f"{name}: expected a number <= {maximum}, got {value!r}")
    return v


def _int_param(name: str, value: Any, minimum: int, maximum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidInputError(f"{name}: expected an int, got {value!r}")
    v = int(value)
    if not minimum <= v <= maximum:
        raise InvalidInputError(f"{name}: expected an int in [{minimum}, {maximum}], got {v}")
    return v


def _ro(a: Any) -> np.ndarray:
    arr = np.array(a, dtype=np.float64)
    arr.setflags(write=False)
    return arr


# ----------------------------------------------------------- intersections


@dataclass(frozen=True)
class InsertionPoint:
    """The robust point of concurrence of a set of lines or planes.

    Attributes
    ----------
    estimable : bool
        False when too few observations are usable or they do not fix a
        point (all parallel, or all through one line); the arrays are None.
    reason : str or None
    point : (D,) ndarray or None
        (u, v) = (column, row) pixels for image lines; (X, Y, Z) for 3-D
        lines and planes.
    covariance : (D, D) ndarray or None
        s² (Σ wᵢ Pᵢ)⁻¹ from the normal equations, with s² the weighted
        residual variance Σ wᵢ rᵢ² / (Σ wᵢ − D); the point's 1-σ ellipsoid
        when the residuals are independent and Gaussian.
    weights : (N,) ndarray or None
        Final IRLS weights in [0, 1] (0: outlier, for the Huber and Cauchy
        losses weights below 1e-3 count as outliers).
    inliers : (N,) ndarray of bool or None
        Observations whose residual is within ``threshold`` of the point
        (all of them when ``threshold`` is 0).
    residuals : (N,) ndarray or None
        Distances (pixels, or length units) from each observation to the
        point.
    scale : float or None
        The robust scale s used for the weights (1.4826 · MAD, at least
        ``min_scale``); None when not estimable.
    conditioning : float
        Ratio of the smallest to the largest eigenvalue of the normal
        matrix (0: the point is unconstrained along some direction).
    n_used : int
        Observations with weight > 0.
    """

    estimable: bool
    reason: str | None
    point: np.ndarray | None
    covariance: np.ndarray | None
    weights: np.ndarray | None
    inliers: np.ndarray | None
    residuals: np.ndarray | None
    scale: float | None
    conditioning: float
    n_used: int

    @property
    def row_col(self) -> tuple[float, float] | None:
        """For an image point: (row, col), the order of :class:`Line`'s end points."""
        if self.point is None or self.point.size != 2:
            return None
        return float(self.point[1]), float(self.point[0])


def _weights(res: np.ndarray, scale: float, loss: Loss, threshold: float) -> np.ndarray:
    """IRLS weights; for the robust losses, 0 beyond 3 · max(threshold, s) when threshold > 0."""
    if loss == "l2":
        return np.ones_like(res)
    u = np.abs(res) / scale
    if loss == "huber":
        k = 1.345
        w = np.where(u <= k, 1.0, k / np.maximum(u, 1e-300))
    else:
        k = 2.3849
        w = 1.0 / (1.0 + (u / k) ** 2)
    if threshold > 0:
        w = np.where(np.abs(res) <= 3.0 * max(threshold, scale), w, 0.0)
    return w


def _solve(P: np.ndarray, Pp: np.ndarray, w: np.ndarray) -> tuple[np.ndarray | None, np.ndarray, float]:
    A = np.einsum("n,nij->ij", w, P)
    b = np.einsum("n,ni->i", w, Pp)
    ev = np.linalg.eigvalsh(A)
    cond = float(ev[0] / ev[-1]) if ev[-1] > 0 else 0.0
    if cond < 1e-12:
        return None, A, cond
    return np.linalg.solve(A, b), A, cond


def _residuals(P: np.ndarray, Pp: np.ndarray, x: np.ndarray) -> np.ndarray:
    # Pᵢ is a projector: ‖Pᵢ (x − pᵢ)‖² = xᵀPᵢx − 2 xᵀPᵢpᵢ + pᵢᵀPᵢpᵢ; compute it directly
    v = np.einsum("nij,j->ni", P, x) - Pp
    return np.sqrt(np.maximum(np.einsum("ni,ni->n", v, v), 0.0))


Lever = tuple[np.ndarray, np.ndarray, np.ndarray]


def _lever_g(lever: Lever | None, xs: np.ndarray) -> np.ndarray | float:
    """gᵢ(x) = 1 / (1 + 12 tᵢ² / Lᵢ²), tᵢ the distance along line i from its
    segment's middle to the foot of x (1 for lines without a segment)."""
    if lever is None:
        return 1.0
    d, m, k = lever
    t = np.einsum("...ni,ni->...n", xs[..., None, :] - m, d)
    return 1.0 / (1.0 + k * t * t)


def _intersect(P: np.ndarray, Pp: np.ndarray, *, loss: Loss, threshold: float, min_scale: float,
               max_iter: int, max_pairs: int, rank: int, seed: int, lever: Lever | None = None) -> InsertionPoint:
    """IRLS on projector observations: residual rᵢ = ‖Pᵢ x − Pᵢ pᵢ‖ (times √gᵢ(x) with lever arms)."""
    n, dim = Pp.shape
    need = -(-dim // rank)  # observations needed to fix a point
    if n < need:
        return InsertionPoint(False, f"need at least {need} observations, got {n}", None, None, None, None, None,
                              None, 0.0, 0)
    w = np.ones(n)
    x, A, cond = _solve(P, Pp, w)
    if x is None:
        return InsertionPoint(False, "the observations do not fix a point (all parallel or all through one line)",
                              None, None, None, None, None, None, cond, 0)
    if loss != "l2" and n > need:
        # least median of squares over minimal subsets (a deterministic sample when there are many)
        if need == 1:
            subsets = np.arange(n)[:, None]
        else:
            ii, jj = np.triu_indices(n, 1)
            if need > 2:  # 3-D planes need triples: pair ii, jj with a third index
                kk = (jj + 1) % n
                ok = (kk != ii) & (kk != jj)
                ii, jj, kk = ii[ok], jj[ok], kk[ok]
                subsets = np.stack([ii, jj, kk], axis=1)
            else:
                subsets = np.stack([ii, jj], axis=1)
        if subsets.shape[0] > max_pairs:
            rng = np.random.default_rng(seed)
            subsets = subsets[rng.choice(subsets.shape[0], max_pairs, replace=False)]
        Asub = P[subsets].sum(axis=1)
        bsub = Pp[subsets].sum(axis=1)
        det = np.linalg.det(Asub)
        good = np.abs(det) > 1e-12 * np.maximum(np.abs(np.einsum("nii->n", Asub)) ** dim, 1e-300)
        best_med = math.inf
        if good.any():
            xs = np.linalg.solve(Asub[good], bsub[good][..., None])[..., 0]
            chunk = max(1, 2_000_000 // (n * dim))  # bounded scratch memory: chunk × n × dim floats
            for s0 in range(0, xs.shape[0], chunk):
                v = np.einsum("nij,kj->kni", P, xs[s0:s0 + chunk]) - Pp[None]
                med = np.median(np.einsum("kni,kni->kn", v, v) * _lever_g(lever, xs[s0:s0 + chunk]), axis=1)
                k = int(np.argmin(med))
                if med[k] < best_med:
                    best_med = float(med[k])
                    x = xs[s0 + k]
    scale = min_scale
    for _ in range(max_iter):
        g = _lever_g(lever, x)
        res = _residuals(P, Pp, x) * np.sqrt(g)
        scale = max(1.4826 * float(np.median(res)), min_scale)
        w = _weights(res, scale, loss, threshold)
        x_new, A, cond = _solve(P, Pp, w * g)
        if x_new is None:
            break
        step = float(np.linalg.norm(x_new - x))
        x = x_new
        if step <= 1e-9 * max(1.0, float(np.linalg.norm(x))):
            break
    g = _lever_g(lever, x)
    res = _residuals(P, Pp, x) * np.sqrt(g)
    if loss != "l2":
        scale = max(1.4826 * float(np.median(res)), min_scale)
        w = _weights(res, scale, loss, threshold)
    A = np.einsum("n,nij->ij", w * g, P)
    ev = np.linalg.eigvalsh(A)
    cond = float(ev[0] / ev[-1]) if ev[-1] > 0 else 0.0
    if cond < 1e-12:
        return InsertionPoint(False, "the inliers do not fix a point (all parallel or all through one line)",
                              None, None, None, None, _ro(res), scale, cond, int((w > 0).sum()))
    dof = float(w.sum()) * rank - dim
    s2 = float(np.sum(w * res ** 2) / dof) if dof > 0 else math.inf
    if not math.isfinite(s2):
        cov = None
    else:
        cov = _ro(s2 * np.linalg.inv(A))
    wts = np.where(w >= 1e-3, w, 0.0)
    inl = res <= threshold if threshold > 0 else np.ones(n, bool)
    inl.setflags(write=False)
    return InsertionPoint(True, None, _ro(x), cov, _ro(wts), inl, _ro(res), scale, cond, int((wts > 0).sum()))


def _loss(loss: Any) -> Loss:
    if loss not in ("huber", "cauchy", "l2"):
        raise InvalidInputError(f"loss: expected 'huber', 'cauchy' or 'l2', got {loss!r}")
    return loss  # type: ignore[no-any-return]


def _common(loss: Any, threshold: Any, min_scale: Any, max_iter: Any, max_pairs: Any) -> tuple[Loss, float, float, int, int]:
    return (_loss(loss), _finite_float("threshold", threshold, minimum=0.0),
            _finite_float("min_scale", min_scale, positive=True), _int_param("max_iter", max_iter, 1, 1000),
            _int_param("max_pairs", max_pairs, 1, 100_000))


def _array(name: str, value: Any, cols: int) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name}: expected an (N, {cols}) array of numbers, got {type(value).__name__}") from None
    if arr.ndim != 2 or arr.shape[1] != cols:
        raise InvalidInputError(f"{name}: expected shape (N, {cols}), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise InvalidInputError(f"{name}: expected finite values, got NaN or inf")
    return arr


def _segment(ln: Any) -> tuple[float, float, float] | None:
    """(u, v) of a Line's segment middle and its length, or None."""
    p0, p1 = getattr(ln, "p0", None), getattr(ln, "p1", None)
    if p0 is None or p1 is None:
        return None
    try:
        r0, c0, r1, c1 = float(p0[0]), float(p0[1]), float(p1[0]), float(p1[1])
    except (TypeError, ValueError, IndexError):
        raise InvalidInputError(f"lines: a Line's p0 / p1 are not (row, col) numbers: {ln!r}") from None
    length = math.hypot(r1 - r0, c1 - c0)
    if not math.isfinite(length):
        raise InvalidInputError(f"lines: a Line's segment is not finite: {ln!r}")
    return 0.5 * (c0 + c1), 0.5 * (r0 + r1), length


def segment_distance(line: Any, row: float, col: float) -> float:
    """Segment-weighted distance e from a point to a line (pixels).

    e = r / √(1 + 12 t² / L²), r the distance from (row, col) to the line,
    t the distance along it from its segment's middle, L the segment's
    length (see :func:`intersect_lines_2d`): the offset at the segment's
    middle that would explain r. Lines without a segment give r.

    Parameters
    ----------
    line : Line
    row, col : float

    Returns
    -------
    float

    Examples
    --------
    >>> from chromaseg.instrument import Line
    >>> ln = Line(0.0, 0.0, (0.0, 0.0), (100.0, 0.0), 100, 0.0)      # the column u = 0, rows 0-100
    >>> round(segment_distance(ln, 50.0, 10.0), 6)                    # beside the middle: r
    10.0
    >>> round(segment_distance(ln, 1050.0, 10.0), 4)                  # 10 / √(1 + 12 · 1000² / 100²)
    0.2886
    """
    row = float_param("row", row)
    col = float_param("col", col)
    (a, b, c), = _lines_2d([line])[0]
    r = abs(a * col + b * row + c)
    sg = _segment(line)
    if sg is None or sg[2] <= 0:
        return float(r)
    t = -b * (col - sg[0]) + a * (row - sg[1])
    return float(r / math.sqrt(1.0 + 12.0 * t * t / (sg[2] * sg[2])))


def _lines_2d(lines: Any) -> tuple[np.ndarray, np.ndarray]:
    """Homogeneous (N, 3) image lines from Line objects, (ρ, θ) pairs or (a, b, c)
    rows, and (N, 3) segment data (u, v of the middle, 12 / L², 0 without a segment)."""
    if isinstance(lines, np.ndarray):
        seq: list[Any] = [lines] if lines.ndim == 1 else list(lines)
    else:
        try:
            seq = list(lines)
        except TypeError:
            raise InvalidInputError(f"lines: expected a sequence of lines, got {type(lines).__name__}") from None
    rows = []
    segs = []
    for i, ln in enumerate(seq):
        if hasattr(ln, "rho") and hasattr(ln, "theta"):
            try:
                rho, th = float(ln.rho), float(ln.theta)
            except (TypeError, ValueError):
                raise InvalidInputError(f"lines: item {i} has a non-numeric rho / theta") from None
            rows.append((math.cos(th), math.sin(th), -rho))
            sg = _segment(ln)
            segs.append((0.0, 0.0, 0.0) if sg is None or sg[2] <= 0 else (sg[0], sg[1], 12.0 / (sg[2] * sg[2])))
            continue
        try:
            v = np.asarray(ln, dtype=np.float64).ravel()
        except (TypeError, ValueError):
            raise InvalidInputError(f"lines: item {i} is neither a Line, (rho, theta) nor (a, b, c): {ln!r}") from None
        if v.size == 2:
            rows.append((math.cos(v[1]), math.sin(v[1]), -float(v[0])))
        elif v.size == 3:
            rows.append((float(v[0]), float(v[1]), float(v[2])))
        else:
            raise InvalidInputError(f"lines: item {i} is neither a Line, (rho, theta) nor (a, b, c): {ln!r}")
        segs.append((0.0, 0.0, 0.0))
    arr = np.array(rows, dtype=np.float64).reshape(-1, 3)
    if not np.isfinite(arr).all():
        raise InvalidInputError("lines: expected finite values, got NaN or inf")
    h = np.hypot(arr[:, 0], arr[:, 1])
    if (h < 1e-15).any():
        raise InvalidInputError("lines: a line (a, b, c) has a = b = 0 (the line at infinity)")
    return arr / h[:, None], np.array(segs, dtype=np.float64).reshape(-1, 3)


def intersect_lines_2d(lines: Any, *, loss: Loss = "huber", threshold: float = 5.0, min_scale: float = 0.5,
                       max_iter: int = 50, max_pairs: int = 2000, segments: bool = True) -> InsertionPoint:
    r"""The image point all lines pass through, robustly.

    Parameters
    ----------
    lines : sequence of Line, (ρ, θ) or (a, b, c)
        The axes' images (for example :attr:`CylinderAxis.image_axis` or
        ``LinePair.axis``) over frames of a static endoscope. (a, b, c) rows
        are normalised to a² + b² = 1.
    loss : {'huber', 'cauchy', 'l2'}
        IRLS weight function; 'l2' is the plain least-squares intersection.
    threshold : float
        Lines within this distance (px) of the point are ``inliers``; for
        the robust losses lines farther than 3 · max(threshold, s) get
        weight 0 at each iteration. 0 turns both off.
    min_scale : float
        Lower bound of the robust scale s (px), > 0.
    max_iter : int
        IRLS iterations, in [1, 1000].
    max_pairs : int
        Pairs of lines tried by the least-median-of-squares start (all
        pairs when there are fewer; a fixed-seed sample otherwise).
    segments : bool
        For :class:`~chromaseg.instrument.Line` items, weigh each line by
        its segment (see Notes): a line fitted to a short segment far from
        the point says little about it. (ρ, θ) and (a, b, c) items have no
        segment and keep the plain distance.

    Returns
    -------
    InsertionPoint
        ``point`` = (u, v) = (column, row) pixels; ``residuals`` are the
        segment-weighted distances eᵢ of the Notes.

    Raises
    ------
    InvalidInputError
        A line that is not finite or not a line, or bad parameters.

    Notes
    -----
    With unit normals nᵢ = (aᵢ, bᵢ) the distance from x = (u, v) to line i is
    rᵢ = nᵢ · x + cᵢ, and x minimises :math:`\sum_i w_i r_i^2`:

    .. math:: \Big(\sum_i w_i n_i n_i^T\Big) x = -\sum_i w_i c_i n_i .

    The start is the pair intersection of least median squared residual
    (Rousseeuw's LMedS); IRLS then sets :math:`w_i = \min(1, k s / |r_i|)`
    (Huber, k = 1.345) or :math:`w_i = 1 / (1 + (r_i / (k s))^2)` (Cauchy,
    k = 2.3849) with s = 1.4826 · median |rᵢ| (at least ``min_scale``), and
    stops when the point moves less than 1e-9 of its norm. The covariance is
    :math:`s^2 (\sum_i w_i n_i n_i^T)^{-1}` with
    :math:`s^2 = \sum_i w_i r_i^2 / (\sum_i w_i - 2)`. Nearly parallel
    lines (a point far outside the image) make the normal matrix
    ill-conditioned; ``conditioning`` reports it and the covariance grows
    accordingly.

    Segments (``segments`` True, Line items): a line fitted to N edge points
    with independent noise σ along a segment of length L has an offset
    error σ / √N at its middle and a direction error σ √12 / (L √N), so its
    distance error at x, a distance tᵢ along the line from the segment's
    middle mᵢ, has variance :math:`\sigma^2 / N \, (1 + 12 t_i^2 / L_i^2)`.
    Each line then enters with the factor
    :math:`g_i(x) = 1 / (1 + 12\, t_i(x)^2 / L_i^2)`,
    :math:`t_i(x) = d_i \cdot (x - m_i)`, evaluated at the current estimate
    (a fixed-point iteration): the residuals, the scale, ``threshold`` and
    the LMedS start use :math:`e_i = r_i \sqrt{g_i}` (the equivalent
    offset at the segment's middle) and the normal equations the weights
    :math:`w_i g_i`. Far outside the image, where the insertion point of a
    laparoscopic instrument usually lies, this is an angular criterion:
    :math:`e_i \approx r_i L_i / (\sqrt{12}\, t_i)`.

    Examples
    --------
    Three lines through (u, v) = (100, 50) and one outlier:

    >>> lines = [(1.0, 0.0, -100.0), (0.0, 1.0, -50.0), (0.6, 0.8, -100.0), (1.0, 0.0, -400.0)]
    >>> ip = intersect_lines_2d(lines)
    >>> np.round(ip.point, 6).tolist(), ip.inliers.tolist()
    ([100.0, 50.0], [True, True, True, False])
    """
    lo, th, ms, mi, mp = _common(loss, threshold, min_scale, max_iter, max_pairs)
    if not isinstance(segments, bool):
        raise InvalidInputError(f"segments: expected a bool, got {segments!r}")
    L, seg = _lines_2d(lines)
    nrm = L[:, :2]
    P = nrm[:, :, None] * nrm[:, None, :]
    Pp = -L[:, 2:3] * nrm  # Pᵢ pᵢ with pᵢ = −cᵢ nᵢ the line's point nearest the origin
    lever = None
    if segments and (seg[:, 2] > 0).any():
        lever = (np.stack([-nrm[:, 1], nrm[:, 0]], axis=1), seg[:, :2], seg[:, 2])
    return _intersect(P, Pp, loss=lo, threshold=th, min_scale=ms, max_iter=mi, max_pairs=mp, rank=1, seed=0,
                      lever=lever)


def intersect_lines_3d(points: Any, directions: Any, *, loss: Loss = "huber", threshold: float = 0.0,
                       min_scale: float = 1e-6, max_iter: int = 50, max_pairs: int = 2000) -> InsertionPoint:
    r"""The 3-D point nearest to all lines, robustly (the insertion point
    from the 3-D axes).

    Parameters
    ----------
    points : (N, 3) array_like
        A point on each line (for example :attr:`CylinderAxis.point`).
    directions : (N, 3) array_like
        Their directions (normalised here; non-zero).
    loss, threshold, min_scale, max_iter, max_pairs
        As in :func:`intersect_lines_2d`, distances in the points' unit
        (``threshold`` 0: no inlier cut).

    Returns
    -------
    InsertionPoint
        ``point`` = (X, Y, Z).

    Raises
    ------
    InvalidInputError
        Shapes other than (N, 3), non-finite values, a zero direction, or
        bad parameters.

    Notes
    -----
    The squared distance from x to line i (point pᵢ, unit direction dᵢ) is
    :math:`\lVert (I - d_i d_i^T)(x - p_i) \rVert^2`, so the weighted
    least-squares point solves

    .. math:: \Big(\sum_i w_i (I - d_i d_i^T)\Big) x
              = \sum_i w_i (I - d_i d_i^T) p_i ,

    with the LMedS start and IRLS weights of :func:`intersect_lines_2d`
    and covariance :math:`s^2 (\sum_i w_i (I - d_i d_i^T))^{-1}`,
    :math:`s^2 = \sum_i w_i r_i^2 / (2 \sum_i w_i - 3)` (each line
    constrains two directions, rᵢ² sums both).

    Examples
    --------
    >>> p = [[0, 0, 10], [0, 0, 10], [5, 5, 5]]
    >>> d = [[1, 0, 0], [0, 1, 0], [-1, -1, 1]]
    >>> ip = intersect_lines_3d(p, d, loss="l2")
    >>> (np.round(ip.point, 6) + 0.0).tolist()
    [0.0, 0.0, 10.0]
    """
    lo, th, ms, mi, mp = _common(loss, threshold, min_scale, max_iter, max_pairs)
    p = _array("points", points, 3)
    d = _array("directions", directions, 3)
    if p.shape != d.shape:
        raise InvalidInputError(f"directions: expected the shape of points {p.shape}, got {d.shape}")
    nd = np.linalg.norm(d, axis=1)
    if (nd < 1e-300).any():
        raise InvalidInputError("directions: expected non-zero vectors")
    d = d / nd[:, None]
    P = np.eye(3)[None] - d[:, :, None] * d[:, None, :]
    Pp = np.einsum("nij,nj->ni", P, p)
    return _intersect(P, Pp, loss=lo, threshold=th, min_scale=ms, max_iter=mi, max_pairs=mp, rank=2, seed=0)


def intersect_planes(normals: Any, offsets: Any, *, loss: Loss = "huber", threshold: float = 0.0,
                     min_scale: float = 1e-6, max_iter: int = 50, max_pairs: int = 2000) -> InsertionPoint:
    r"""The 3-D point nearest to all planes nᵢ · x = oᵢ, robustly.

    With known camera poses (X_w = R X_c + t), frame i's image axis l gives
    the world plane through the camera centre and the instrument's axis:
    normal R K^T l, offset (R K^T l) · t; the insertion point is where these
    planes meet, without the shaft radius.

    Parameters
    ----------
    normals : (N, 3) array_like
        Plane normals (normalised here, offsets scaled with them).
    offsets : (N,) array_like
    loss, threshold, min_scale, max_iter, max_pairs
        As in :func:`intersect_lines_2d` (minimal subsets are triples).

    Returns
    -------
    InsertionPoint

    Raises
    ------
    InvalidInputError

    Notes
    -----
    :math:`\Big(\sum_i w_i n_i n_i^T\Big) x = \sum_i w_i o_i n_i`, residual
    :math:`r_i = n_i \cdot x - o_i`; the point is fixed only when the
    normals span 3-D (the camera centres are not all on one line through
    the point).

    Examples
    --------
    >>> n = [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]]
    >>> o = [1, 2, 3, 3]
    >>> np.round(intersect_planes(n, o, loss="l2").point, 6).tolist()
    [1.0, 2.0, 3.0]
    """
    lo, th, ms, mi, mp = _common(loss, threshold, min_scale, max_iter, max_pairs)
    nrm = _array("normals", normals, 3)
    try:
        off = np.array(offsets, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidInputError(f"offsets: expected (N,) numbers, got {type(offsets).__name__}") from None
    if off.shape[0] != nrm.shape[0]:
        raise InvalidInputError(f"offsets: expected {nrm.shape[0]} values, got {off.shape[0]}")
    if not np.isfinite(off).all():
        raise InvalidInputError("offsets: expected finite values, got NaN or inf")
    nn = np.linalg.norm(nrm, axis=1)
    if (nn < 1e-300).any():
        raise InvalidInputError("normals: expected non-zero vectors")
    nrm = nrm / nn[:, None]
    off = off / nn
    P = nrm[:, :, None] * nrm[:, None, :]
    Pp = off[:, None] * nrm
    return _intersect(P, Pp, loss=lo, threshold=th, min_scale=ms, max_iter=mi, max_pairs=mp, rank=1, seed=0)


# ------------------------------------------------------------------ online


class InsertionPointEstimator:
    r"""Online image insertion point: incremental normal equations with
    forgetting and outlier rejection (static endoscope).

    The first ``warmup`` lines are kept and solved robustly with
    :func:`intersect_lines_2d` (Huber IRLS from an LMedS start); the
    outliers among them are dropped. From then on each new line is tested
    against the current point: a line farther than ``max(threshold,
    k_sigma · s)`` (s: 1.4826 × the median distance of the last ``window``
    accepted lines) is rejected as an outlier frame and leaves the estimate
    unchanged; an accepted line is added to the normal equations,

    .. math:: A \leftarrow \lambda A + g\, n n^T, \qquad
              b \leftarrow \lambda b - g\, c\, n, \qquad x = A^{-1} b,

    with the forgetting factor λ = ``forget`` (1: every frame counts
    equally; < 1 follows a slowly drifting point, memory about 1 / (1 − λ)
    frames) and g the segment factor of :func:`intersect_lines_2d` at the
    current point (1 for lines given without a segment; distances are the
    segment-weighted e). Memory and time per update are constant (a 2 × 2
    solve).
    After ``max_rejections`` consecutive rejections the estimate is
    considered lost and the estimator restarts its warm-up from the
    rejected lines (the camera moved or a new instrument is tracked).

    Parameters
    ----------
    warmup : int
        Lines collected before the first estimate, in [2, 1000].
    threshold : float
        Minimum rejection distance (px), > 0.
    k_sigma : float
        Rejection distance in running RMS distances, > 0.
    forget : float
        Forgetting factor λ in (0, 1].
    max_rejections : int
        Consecutive rejections that restart the estimate, in [1, 1000].
    min_scale : float
        Lower bound (px, > 0) of the distance scale in the covariance.
    window : int
        Accepted lines whose median distance sets the robust scale s, in
        [1, 1000] (a running median: the rejection distance cannot creep up
        with the lines it accepts, as a running RMS would).

    Attributes
    ----------
    n_accepted, n_rejected : int
        Lines accepted into / rejected from the estimate since the last
        reset.

    Examples
    --------
    >>> est = InsertionPointEstimator(warmup=3)
    >>> for theta in np.linspace(-1.0, 1.0, 6):
    ...     a, b = math.cos(theta), math.sin(theta)
    ...     _ = est.update((a, b, -(a * 100 + b * 50)))    # lines through (u, v) = (100, 50)
    >>> np.round(est.point, 6).tolist(), est.n_accepted
    ([100.0, 50.0], 6)
    >>> est.update((1.0, 0.0, -300.0))                      # 200 px away: an outlier frame
    False
    """

    def __init__(self, *, warmup: int = 5, threshold: float = 10.0, k_sigma: float = 4.0, forget: float = 1.0,
                 max_rejections: int = 10, window: int = 25, min_scale: float = 0.5) -> None:
        self.warmup = _int_param("warmup", warmup, 2, 1000)
        self.min_scale = _finite_float("min_scale", min_scale, positive=True)
        self.window = _int_param("window", window, 1, 1000)
        self.threshold = _finite_float("threshold", threshold, positive=True)
        self.k_sigma = _finite_float("k_sigma", k_sigma, positive=True)
        self.forget = _finite_float("forget", forget, positive=True, maximum=1.0)
        self.max_rejections = _int_param("max_rejections", max_rejections, 1, 1000)
        self.reset()

    def reset(self) -> None:
        """Forget every line."""
        self._buf: list[Any] = []
        self._rejected: list[Any] = []
        self._recent: list[float] = []
        self._a = [0.0, 0.0, 0.0]  # A = [[a0, a1], [a1, a2]]
        self._b = [0.0, 0.0]
        self._sw = 0.0     # Σ λ^k (weights)
        self._sr2 = 0.0    # Σ λ^k r² of accepted lines (prequential)
        self._x: tuple[float, float] | None = None
        self.n_accepted = 0
        self.n_rejected = 0
        self._streak = 0

    @property
    def point(self) -> np.ndarray | None:
        """Current (u, v) = (column, row) estimate, or None before the warm-up ends."""
        return None if self._x is None else _ro(list(self._x))

    @property
    def row_col(self) -> tuple[float, float] | None:
        """Current estimate as (row, col), or None."""
        return None if self._x is None else (self._x[1], self._x[0])

    @property
    def rms(self) -> float | None:
        """Running RMS distance (px) of the accepted lines to the point (None before any)."""
        return math.sqrt(self._sr2 / self._sw) if self._sw > 0 else None

    @property
    def scale(self) -> float:
        """Robust scale s: 1.4826 × the median distance of the last ``window``
        accepted lines (0 before any)."""
        if not self._recent:
            return 0.0
        v = sorted(self._recent)
        k = len(v)
        med = v[k // 2] if k % 2 else 0.5 * (v[k // 2 - 1] + v[k // 2])
        return 1.4826 * med

    @property
    def covariance(self) -> np.ndarray | None:
        """s² A⁻¹ (pixels²) with s the running RMS distance, at least
        ``min_scale`` (lines that agree too well, such as one static edge
        seen again and again, do not make a point certain), or None."""
        if self._x is None:
            return None
        a0, a1, a2 = self._a
        det = a0 * a2 - a1 * a1
        s2 = max(self._sr2 / self._sw if self._sw > 0 else 0.0, self.min_scale ** 2)
        return _ro([[s2 * a2 / det, -s2 * a1 / det], [-s2 * a1 / det, s2 * a0 / det]])

    @property
    def sigma(self) -> float:
        """Largest 1-σ of the estimate (px, the square root of the covariance's
        largest eigenvalue); inf before the warm-up ends."""
        cov = self.covariance
        if cov is None:
            return math.inf
        a, b, c = float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1])
        lam = 0.5 * (a + c) + math.sqrt(0.25 * (a - c) ** 2 + b * b)
        return math.sqrt(max(lam, 0.0))

    def distance(self, line: Any) -> float | None:
        """Distance (px) from the current point to a line, or None before warm-up.

        For a :class:`~chromaseg.instrument.Line`, the segment-weighted
        distance e of :func:`intersect_lines_2d` (the equivalent offset at
        the segment's middle)."""
        if self._x is None:
            return None
        a, b, c = self._one(line)
        return abs(a * self._x[0] + b * self._x[1] + c) * math.sqrt(self._g(line, a, b))

    def _g(self, line: Any, a: float, b: float) -> float:
        sg = _segment(line) if hasattr(line, "rho") else None
        if sg is None or sg[2] <= 0 or self._x is None:
            return 1.0
        t = -b * (self._x[0] - sg[0]) + a * (self._x[1] - sg[1])
        return 1.0 / (1.0 + 12.0 * t * t / (sg[2] * sg[2]))

    @staticmethod
    def _one(line: Any) -> tuple[float, float, float]:
        if isinstance(line, (tuple, list, np.ndarray)) and len(line) == 3:
            try:
                a, b, c = float(line[0]), float(line[1]), float(line[2])
            except (TypeError, ValueError):
                raise InvalidInputError(f"line: expected (a, b, c) numbers, got {line!r}") from None
            h = math.hypot(a, b)
            if not (math.isfinite(h) and math.isfinite(c)) or h < 1e-15:
                raise InvalidInputError(f"line: expected finite (a, b, c) with a, b not both 0, got {line!r}")
            return a / h, b / h, c / h
        arr, _ = _lines_2d([line])
        return float(arr[0, 0]), float(arr[0, 1]), float(arr[0, 2])

    def _add(self, a: float, b: float, c: float, r2: float, g: float = 1.0) -> None:
        lam = self.forget
        A = self._a
        self._a = [lam * A[0] + g * a * a, lam * A[1] + g * a * b, lam * A[2] + g * b * b]
        self._b = [lam * self._b[0] - g * c * a, lam * self._b[1] - g * c * b]
        self._sw = lam * self._sw + 1.0
        self._sr2 = lam * self._sr2 + r2
        self._recent.append(math.sqrt(r2))
        if len(self._recent) > self.window:
            del self._recent[0]

    def _solve(self) -> bool:
        a0, a1, a2 = self._a
        det = a0 * a2 - a1 * a1
        tr = a0 + a2
        if tr <= 0 or det <= 1e-12 * tr * tr:
            return False
        self._x = ((a2 * self._b[0] - a1 * self._b[1]) / det, (a0 * self._b[1] - a1 * self._b[0]) / det)
        return True

    def _start(self, lines: list[Any]) -> bool:
        ip = intersect_lines_2d(lines, threshold=self.threshold)
        if not ip.estimable or ip.point is None or ip.residuals is None or ip.scale is None:
            return False
        self._a, self._b, self._sw, self._sr2 = [0.0, 0.0, 0.0], [0.0, 0.0], 0.0, 0.0
        self._recent = []
        self._x = (float(ip.point[0]), float(ip.point[1]))
        kept = 0
        for ln, r in zip(lines, ip.residuals):
            if r <= max(self.threshold, self.k_sigma * ip.scale):
                a, b, c = self._one(ln)
                self._add(a, b, c, float(r) ** 2, self._g(ln, a, b))
                kept += 1
        self._x = None
        if kept < 2 or not self._solve():
            self._x = None
            return False
        self.n_accepted = kept
        self.n_rejected += len(lines) - kept
        return True

    def update(self, line: Any) -> bool:
        """Add one frame's axis line; True when it was accepted.

        Parameters
        ----------
        line : Line, (ρ, θ) or (a, b, c)

        Returns
        -------
        bool
            False for an outlier frame (or a line kept for the warm-up that
            the warm-up's robust fit later drops).

        Raises
        ------
        InvalidInputError
            Not a finite line.
        """
        a, b, c = self._one(line)
        if self._x is None:
            self._buf.append(line)
            if len(self._buf) >= self.warmup:
                if self._start(self._buf):
                    self._buf = []
                elif len(self._buf) > 4 * self.warmup:
                    self._buf = self._buf[-self.warmup:]
            return True
        g = self._g(line, a, b)
        r = abs(a * self._x[0] + b * self._x[1] + c) * math.sqrt(g)
        limit = max(self.threshold, self.k_sigma * self.scale)
        if r > limit:
            self.n_rejected += 1
            self._streak += 1
            self._rejected.append(line)
            if len(self._rejected) > self.warmup:  # only the last warm-up's worth restarts the estimate
                del self._rejected[0]
            if self._streak >= self.max_rejections:
                restart = self._rejected[-self.warmup:]
                self.reset()
                self._buf = restart
                if len(self._buf) >= self.warmup and self._start(self._buf):
                    self._buf = []
            return False
        self._streak = 0
        self._rejected.clear()
        self._add(a, b, c, r * r, g)
        self._solve()
        self.n_accepted += 1
        return True
