"""The instrument's 3-D axis from its two limbs, and its insertion point.

The grey-region paper (Doignon, Nageotte and de Mathelin, IROS 2004) stops at
the pair of straight lines bounding the shaft's image and names the next step:
"the 3-D localization of the insertion point". This module takes it, with
exact projective geometry and small linear solves (no iteration per frame):

* :func:`cylinder_axis` — the shaft's axis (a point and a direction in camera
  coordinates) from its two image limbs, the camera intrinsics ``K`` (and an
  optional undistortion, :class:`Undistorter`) and the shaft radius; without
  the radius, the axis direction, the image of the axis and the axis point up
  to scale. Degenerate configurations give a result with ``estimable``
  False and a ``reason``, not an exception.
* :func:`intersect_lines_2d`, :func:`intersect_lines_3d`,
  :func:`intersect_planes` (``chromaseg._instrument_insertion``) — the
  robust least-squares point through which a set of lines (or planes)
  pass: the insertion point, from the axes' images (static endoscope), from
  the 3-D axes, or from the axes' back-projected planes in a world frame
  (moving endoscope with known poses). Least median of squares start, then
  iteratively reweighted least squares (Huber or Cauchy), and a covariance
  from the normal equations.
* :class:`InsertionPointEstimator` — the online form: incremental normal
  equations with exponential forgetting and per-frame outlier rejection
  (used by :class:`chromaseg.instrument.InstrumentTracker`).

Coordinates: pixels are (u, v) = (column, row) with the origin at the top-left
pixel, as in :class:`chromaseg.instrument.Line` (ρ = u cos θ + v sin θ); the
camera frame is X right, Y down, Z forward, ``K = [[fx, s, cx], [0, fy, cy],
[0, 0, 1]]`` maps (X/Z, Y/Z, 1) to (u, v, 1). An image line is the homogeneous
3-vector l = (cos θ, sin θ, −ρ) with l · (u, v, 1) = 0.

What is observable where (the insertion point, also called the fulcrum or
remote centre of motion, is a fixed 3-D point W of the abdominal wall):

* Static endoscope, no radius: the image of W, as the intersection of the
  axes' images (:func:`intersect_lines_2d`), and the viewing ray through it;
  not its depth.
* Static endoscope, known radius: W itself in the camera frame, as the
  intersection of the 3-D axes (:func:`intersect_lines_3d`).
* Moving endoscope with known camera poses (X_w = R X_c + t per frame, from
  the robot's kinematics or a SLAM system): W in the world frame, from the
  3-D axes mapped to the world (radius known) or, without the radius, from
  the planes through each camera centre and the axis' image
  (:func:`intersect_planes`, normal R n and offset (R n) · t with
  n = K^T l_axis), which meet in W when the camera centres do not all lie
  on one line through W. The image of W moves and is not a fixed point of
  the image.
* Moving endoscope with unknown motion: W is not observable in either frame
  from the instrument alone (camera motion and instrument motion cannot be
  separated); only the per-frame axis is. The 2-D intersection must then not
  be used (the tracker's estimator rejects the drifting frames as outliers
  at best, or follows the drift with its forgetting factor).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, Union, runtime_checkable

import numpy as np

from ._instrument_insertion import (InsertionPoint, InsertionPointEstimator, _finite_float, _int_param, _ro,
                                    intersect_lines_2d, intersect_lines_3d, intersect_planes, segment_distance)
from .errors import InvalidInputError

__all__ = [
    "Undistorter",
    "Intrinsics",
    "CylinderAxis",
    "cylinder_axis",
    "InsertionPoint",
    "intersect_lines_2d",
    "intersect_lines_3d",
    "intersect_planes",
    "InsertionPointEstimator",
    "segment_distance",
]


@runtime_checkable
class Undistorter(Protocol):
    """Anything that maps distorted pixel points to normalised coordinates.

    ``undistort_points(pts)`` takes an (N, 2) float64 array of pixel points
    (u, v) = (column, row) and returns an (N, 2) array of normalised image
    coordinates (X/Z, Y/Z) of the same rays, i.e. the undistorted points
    with ``K`` already removed. OpenCV's ``cv2.undistortPoints`` (pinhole
    with radial-tangential distortion) and ``cv2.fisheye.undistortPoints``
    (rays within 90° of the optical axis) return exactly this, up to the
    (N, 1, 2) shape::

        class OpenCVUndistorter:
            def __init__(self, K, dist):
                self.K, self.dist = K, dist

            def undistort_points(self, pts):
                out = cv2.undistortPoints(pts.reshape(-1, 1, 2), self.K, self.dist)
                return out.reshape(-1, 2)

    A plain callable with the same signature is accepted too.
    """

    def undistort_points(self, pts: np.ndarray) -> np.ndarray:  # pragma: no cover - protocol
        ...


UndistortLike = Union[Undistorter, Callable[[np.ndarray], np.ndarray]]


class Intrinsics:
    """Validated camera intrinsics: a pinhole ``K`` and an optional undistortion.

    Build it once per camera and pass it to :func:`cylinder_axis` (a bare
    3 × 3 array is validated on every call).

    Parameters
    ----------
    K : (3, 3) array_like
        Camera matrix, finite and invertible (condition number below 1e12).
    undistort : Undistorter or callable, optional
        Maps (N, 2) pixel points (u, v) to (N, 2) normalised coordinates
        (see :class:`Undistorter`). When given it replaces ``K^-1`` for the
        limbs; ``K`` still defines the undistorted pinhole image in which
        :attr:`CylinderAxis.image_axis` and the vanishing point are given.

    Raises
    ------
    InvalidInputError
        ``K`` not 3 × 3, not finite or not invertible; ``undistort`` neither
        callable nor an :class:`Undistorter`.

    Examples
    --------
    >>> cam = Intrinsics([[800, 0, 320], [0, 800, 240], [0, 0, 1]])
    >>> cam.fx, cam.cx
    (800.0, 320.0)
    """

    __slots__ = ("K", "K_inv", "fx", "fy", "cx", "cy", "skew", "_kt", "_ki", "_kit", "_undistort")

    def __init__(self, K: Any, undistort: UndistortLike | None = None) -> None:
        try:
            k = np.array(K, dtype=np.float64)
        except (TypeError, ValueError):
            raise InvalidInputError(f"K: expected a 3x3 array of numbers, got {K!r}") from None
        if k.shape != (3, 3):
            raise InvalidInputError(f"K: expected shape (3, 3), got {k.shape}")
        if not np.isfinite(k).all():
            raise InvalidInputError("K: expected finite values, got NaN or inf")
        # 1-norm condition number ‖K‖₁ ‖K⁻¹‖₁ (cheaper than the SVD's 2-norm one, within a factor 3)
        with np.errstate(all="ignore"):
            try:
                kinv = np.linalg.inv(k)
                cond = float(np.abs(k).sum(axis=0).max() * np.abs(kinv).sum(axis=0).max())
            except np.linalg.LinAlgError:
                cond = math.inf
        if not math.isfinite(cond) or cond > 1e12:
            raise InvalidInputError(f"K: expected an invertible camera matrix, got condition number {cond:.3g}")
        if undistort is not None:
            if isinstance(undistort, Undistorter):
                fn: Callable[[np.ndarray], np.ndarray] | None = undistort.undistort_points
            elif callable(undistort):
                fn = undistort
            else:
                raise InvalidInputError(
                    f"undistort: expected a callable or an object with undistort_points(), got {type(undistort).__name__}")
        else:
            fn = None
        k.setflags(write=False)
        kinv.setflags(write=False)
        self.K = k
        self.K_inv = kinv
        self.fx, self.fy = float(k[0, 0]), float(k[1, 1])
        self.cx, self.cy, self.skew = float(k[0, 2]), float(k[1, 2]), float(k[0, 1])
        self._kt = [[float(v) for v in row] for row in k.T]        # K^T, python floats
        self._kit = [[float(v) for v in row] for row in kinv.T]    # K^-T
        self._ki = [[float(v) for v in row] for row in kinv]       # K^-1
        self._undistort = fn

    @property
    def undistort(self) -> Callable[[np.ndarray], np.ndarray] | None:
        """The undistortion callable, or None for a distortion-free pinhole."""
        return self._undistort

    def __repr__(self) -> str:
        return f"Intrinsics(K={self.K.tolist()!r}, undistort={self._undistort!r})"

    def bearings(self, points: Any) -> np.ndarray:
        """Unit rays (N, 3) of pixel points (N, 2) given as (row, col).

        Raises
        ------
        InvalidInputError
            Points not (N, 2) finite, or the undistortion returns something
            that is not (N, 2) finite.
        """
        try:
            pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        except (TypeError, ValueError):
            raise InvalidInputError("points: expected an (N, 2) array of (row, col) values") from None
        if not np.isfinite(pts).all():
            raise InvalidInputError("points: expected finite (row, col) values")
        return self._bearings(pts)

    def _bearings(self, pts: np.ndarray) -> np.ndarray:
        uv = pts[:, ::-1]
        if self._undistort is None:
            xy1 = np.concatenate([uv, np.ones((uv.shape[0], 1))], axis=1) @ self.K_inv.T
        else:
            try:
                out = np.asarray(self._undistort(np.ascontiguousarray(uv)), dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise InvalidInputError(f"undistort: calling it on an (N, 2) array of pixel points failed or did not "
                                        f"return numbers ({exc})") from None
            try:
                out = out.reshape(uv.shape[0], 2)
            except ValueError:
                raise InvalidInputError(
                    f"undistort: expected an ({uv.shape[0]}, 2) array of normalised points, got shape {out.shape}") from None
            if not np.isfinite(out).all():
                raise InvalidInputError("undistort: returned non-finite normalised points")
            xy1 = np.empty((uv.shape[0], 3))
            xy1[:, :2] = out
            xy1[:, 2] = 1.0
        xy1 /= np.sqrt((xy1 * xy1).sum(axis=1))[:, None]
        return xy1


def _as_intrinsics(K: Any, undistort: UndistortLike | None) -> Intrinsics:
    if isinstance(K, Intrinsics):
        if undistort is not None:
            raise InvalidInputError("undistort: give it to Intrinsics, not with an Intrinsics object")
        return K
    return Intrinsics(K, undistort)


@dataclass(frozen=True)
class CylinderAxis:
    """The 3-D axis of a cylinder seen through its two limbs.

    Attributes
    ----------
    estimable : bool
        False when the configuration is degenerate (see ``reason``); the
        arrays are then None.
    reason : str or None
        Why the axis is not estimable (None when it is).
    direction : (3,) ndarray or None
        Unit axis direction d in camera coordinates, oriented so that its
        first non-zero component among (Z, X, Y) is positive (away from the
        camera for an axis not parallel to the image plane).
    point : (3,) ndarray or None
        The axis point nearest to the optical centre, P0 = r q (camera
        coordinates, units of the radius); None without the radius.
    point_per_radius : (3,) ndarray or None
        q = P0 / r, known without the radius (the axis up to scale).
    distance : float or None
        |P0|, the distance from the optical centre to the axis (units of the
        radius); None without the radius.
    wedge_angle : float
        ψ, the angle (radians) between the two tangent planes measured
        across the cylinder; NaN when the lines are invalid.
    normals : (2, 3) ndarray or None
        The unit normals of the two tangent planes, oriented toward the
        cylinder.
    image_axis : (3,) ndarray or None
        The image of the axis as a homogeneous line (a, b, c) with
        a u + b v + c = 0 and a² + b² = 1 (pinhole image of ``K``).
    vanishing_point : (3,) ndarray or None
        K d, the axis' vanishing point (homogeneous; third component 0 for
        an axis parallel to the image plane).
    """

    estimable: bool
    reason: str | None
    direction: np.ndarray | None
    point: np.ndarray | None
    point_per_radius: np.ndarray | None
    distance: float | None
    wedge_angle: float
    normals: np.ndarray | None
    image_axis: np.ndarray | None
    vanishing_point: np.ndarray | None

    @property
    def image_axis_rho_theta(self) -> tuple[float, float] | None:
        """The image axis as (ρ, θ) in :class:`~chromaseg.instrument.Line`'s
        convention (θ in [-π/2, π/2)), or None."""
        if self.image_axis is None:
            return None
        return _rho_theta(self.image_axis)


def _rho_theta(l: np.ndarray) -> tuple[float, float]:
    a, b, c = float(l[0]), float(l[1]), float(l[2])
    theta = math.atan2(b, a)
    rho = -c
    if theta >= math.pi / 2:
        theta -= math.pi
        rho = -rho
    elif theta < -math.pi / 2:
        theta += math.pi
        rho = -rho
    return rho, theta


def _not_estimable(reason: str, wedge: float = math.nan) -> CylinderAxis:
    return CylinderAxis(False, reason, None, None, None, None, wedge, None, None, None)


def _line_parts(pair: Any) -> tuple[Any, Any]:
    lines = getattr(pair, "lines", pair)
    try:
        a, b = lines
    except (TypeError, ValueError):
        raise InvalidInputError(f"pair: expected a LinePair or two Line objects, got {type(pair).__name__}") from None
    for i, ln in enumerate((a, b), start=1):
        try:
            vals = (float(ln.rho), float(ln.theta), float(ln.p0[0]), float(ln.p0[1]), float(ln.p1[0]), float(ln.p1[1]))
        except (AttributeError, TypeError, ValueError, IndexError):
            raise InvalidInputError(f"pair: line {i} is not a Line (rho, theta, p0, p1), got {type(ln).__name__}") from None
        if not all(math.isfinite(v) for v in vals):
            raise InvalidInputError(f"pair: line {i} has non-finite values {vals}")
    return a, b


def _cross(a: Sequence[float], b: Sequence[float]) -> list[float]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _dot(a: Sequence[float], b: Sequence[float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _mat3(m: list[list[float]], v: Sequence[float]) -> list[float]:
    return [m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2]]


def _unit(v: Sequence[float]) -> list[float]:
    n = math.sqrt(_dot(v, v))
    return [v[0] / n, v[1] / n, v[2] / n]


def cylinder_axis(pair: Any, K: Any, *, radius: float | None = None, undistort: UndistortLike | None = None,
                  min_wedge: float = 1e-4, samples: int = 8) -> CylinderAxis:
    r"""The 3-D axis of a straight cylinder from the two lines of its limbs.

    Parameters
    ----------
    pair : LinePair or (Line, Line)
        The limbs (:attr:`chromaseg.instrument.InstrumentResult.lines`);
        their segments (``p0``, ``p1``) tell which side of each line the
        cylinder lies on.
    K : (3, 3) array_like or Intrinsics
        Camera matrix (pixels), or a prebuilt :class:`Intrinsics`.
    radius : float, optional
        Shaft radius r > 0 (any length unit; the point comes out in it).
        Without it the axis is known up to scale: ``direction``,
        ``point_per_radius``, ``image_axis`` and ``vanishing_point``.
    undistort : Undistorter or callable, optional
        Lens undistortion (pixels to normalised coordinates); with it each
        limb's plane is fitted (least squares, SVD) to the rays of
        ``samples`` points spread along its segment.
    min_wedge : float
        Wedge angles ψ below this (radians), or above π − ``min_wedge``, are
        not estimable.
    samples : int
        Points per segment for the undistorted fit, in [2, 256].

    Returns
    -------
    CylinderAxis
        ``estimable`` False with a ``reason`` for degenerate configurations
        of valid inputs.

    Raises
    ------
    InvalidInputError
        ``pair`` not two lines or with non-finite values; ``radius`` not a
        finite number > 0; ``K`` not 3 × 3, non-finite or not invertible;
        ``min_wedge`` outside (0, π/4]; ``samples`` not an int in [2, 256].

    Notes
    -----
    Each image line l (homogeneous, l · (u, v, 1) = 0) back-projects to the
    plane through the optical centre with normal :math:`n = K^T l /
    \lVert K^T l \rVert` (with an undistortion, the unit normal of the
    plane best fitting the rays of the segment's points, the last right
    singular vector of their stack). Both planes are tangent to the
    cylinder {X : dist(X, axis) = r}. A plane can only be tangent to an
    infinite cylinder if it is parallel to its axis, so n₁ · d = n₂ · d = 0
    and

    .. math:: d = \frac{n_1 \times n_2}{\lVert n_1 \times n_2 \rVert}.

    The normals are oriented toward the cylinder: :math:`n_i \cdot m > 0`
    for the ray m of the mean of the four segment end points, which lies
    between the limbs. Let P0 be the axis point nearest to the optical
    centre (P0 ⊥ d, so P0 ∈ span(n₁, n₂)). Tangency at distance r, on the
    cylinder's side of each plane, is :math:`n_1 \cdot P_0 = n_2 \cdot P_0
    = r`; writing P0 = α n₁ + β n₂ and c = n₁ · n₂ gives α + β c = β + α c
    = r, so α = β = r / (1 + c) and

    .. math:: P_0 = r \frac{n_1 + n_2}{1 + c}, \qquad
              D = \lVert P_0 \rVert = r \sqrt{\frac{2}{1 + c}}
                = \frac{r}{\sin(\psi / 2)},

    where ψ = π − arccos c is the opening of the wedge between the planes
    that holds the cylinder (D = r / sin(ψ/2) is the distance to the apex of
    a wedge of half-angle ψ/2 of the circle it circumscribes). The axis lies
    in the bisecting plane n₁ · X = n₂ · X, so its image is the line

    .. math:: l_{axis} \propto K^{-T} (n_1 - n_2),

    exact under perspective (the 2-D bisector of the limbs is not, for
    converging limbs), and its vanishing point is K d. None of these needs
    r, so without the radius d, P0 / r, the image axis and the vanishing
    point are still known.

    Degenerate cases (``estimable`` False): the two lines coincide
    (n₁ × n₂ = 0); the limbs cross between their end points (not the two
    sides of one cylinder); ψ < ``min_wedge`` (the planes are nearly parallel
    with the cylinder between them: a cylinder so far away or so thin that
    D ∝ 1 / sin(ψ/2) is ill-conditioned, dD / D ≈ −dψ / ψ); ψ > π −
    ``min_wedge`` (D → r: the optical centre lies on the cylinder, the axis
    passes within one radius of it; an axis through the optical centre has
    no limbs at all); the viewing ray between the limbs meets the axis
    behind the camera. Two *parallel image lines* are not degenerate: their
    planes meet in a line parallel to the image plane, so d has no Z
    component and the vanishing point is at infinity.

    With pixel noise σ on the lines, the depth's relative error is about
    σ √2 / (f ψ) (the wedge is measured to σ√2 / f rad): a shaft 80 px
    wide seen with f = 800 px (ψ = 0.1 rad) at 0.5 px gives 0.9 %.

    References
    ----------
    .. [1] C. Doignon, F. Nageotte and M. de Mathelin, "Detection of grey
       regions in color images: application to the segmentation of a
       surgical instrument in robotized laparoscopy", IROS 2004.
    .. [2] C. Doignon, F. Nageotte, B. Maurin and A. Krupa, "Pose estimation
       and feature tracking for robot assisted surgery with medical imaging",
       in Unifying Perspectives in Computational and Robot Vision, Springer,
       2008 (the cylinder from its two limbs).
    .. [3] R. Hartley and A. Zisserman, *Multiple View Geometry in Computer
       Vision*, 2nd ed., 2004, section 8.1 (back-projection of lines).

    Examples
    --------
    A shaft of radius 4 mm, parallel to the image rows, 100 mm in front of
    the camera: its limbs are the rows 240 ± 32, i.e. rays at tan α = 32 / 800
    from the optical axis, so D = r / sin α = 4 √(1 + 0.04²) / 0.04 = 100.08.

    >>> from chromaseg.instrument import Line
    >>> K = [[800, 0, 320], [0, 800, 240], [0, 0, 1]]
    >>> top = Line(-208.0, -math.pi / 2, (208.0, 0.0), (208.0, 400.0), 400, 0.0)
    >>> bottom = Line(-272.0, -math.pi / 2, (272.0, 0.0), (272.0, 400.0), 400, 0.0)
    >>> ax = cylinder_axis((top, bottom), K, radius=4.0)
    >>> ax.estimable, np.round(ax.direction, 6).tolist()
    (True, [1.0, 0.0, 0.0])
    >>> round(float(ax.point[2]), 2), round(float(ax.point[1]), 6)
    (100.08, 0.0)
    >>> (np.round(ax.image_axis, 6) + 0.0).tolist()        # the row v = 240
    [0.0, 1.0, -240.0]
    """
    cam = _as_intrinsics(K, undistort)
    a, b = _line_parts(pair)
    r = None if radius is None else _finite_float("radius", radius, positive=True)
    mw = _finite_float("min_wedge", min_wedge, positive=True, maximum=math.pi / 4)
    ns = _int_param("samples", samples, 2, 256)
    ends = [(float(a.p0[0]), float(a.p0[1])), (float(a.p1[0]), float(a.p1[1])),
            (float(b.p0[0]), float(b.p0[1])), (float(b.p1[0]), float(b.p1[1]))]
    if cam.undistort is None:
        kt = cam._kt
        ki = cam._ki
        normals = []
        for ln in (a, b):
            c0, s0 = math.cos(ln.theta), math.sin(ln.theta)
            normals.append(_unit(_mat3(kt, (c0, s0, -float(ln.rho)))))
        mr = (ends[0][0] + ends[1][0] + ends[2][0] + ends[3][0]) / 4.0
        mc = (ends[0][1] + ends[1][1] + ends[2][1] + ends[3][1]) / 4.0
        m = _mat3(ki, (mc, mr, 1.0))
        rays = [_mat3(ki, (e[1], e[0], 1.0)) for e in ends]
    else:
        for i, ln in enumerate((a, b), start=1):
            if math.hypot(ln.p1[0] - ln.p0[0], ln.p1[1] - ln.p0[1]) < 1e-9:
                return _not_estimable(f"line {i} has a zero-length segment: its plane is undefined")
        # (row, col) samples along both segments (pixel points, not rays, go through the undistortion)
        ts = [k / (ns - 1) for k in range(ns)]
        plist = [(e0[0] + (e1[0] - e0[0]) * t, e0[1] + (e1[1] - e0[1]) * t)
                 for e0, e1 in ((ends[0], ends[1]), (ends[2], ends[3])) for t in ts]
        plist.append((0.25 * (ends[0][0] + ends[1][0] + ends[2][0] + ends[3][0]),
                      0.25 * (ends[0][1] + ends[1][1] + ends[2][1] + ends[3][1])))
        rays_np = cam._bearings(np.array(plist))
        # each plane: the eigenvector of least eigenvalue of its rays' scatter (= last right singular vector)
        rr = rays_np[:2 * ns].reshape(2, ns, 3)
        _, vecs = np.linalg.eigh(rr.transpose(0, 2, 1) @ rr)
        vl = vecs[:, :, 0].tolist()
        normals = [vl[0], vl[1]]
        rl = rays_np.tolist()
        m = rl[-1]
        rays = [rl[0], rl[ns - 1], rl[ns], rl[2 * ns - 1]]
    n1, n2 = normals
    if _dot(n1, m) < 0:
        n1 = [-v for v in n1]
    if _dot(n2, m) < 0:
        n2 = [-v for v in n2]
    cr = _cross(n1, n2)
    s = math.sqrt(_dot(cr, cr))
    c = _dot(n1, n2)
    if s < 1e-12:
        return _not_estimable("the two lines coincide (their planes are parallel)")
    # each segment's ends on the cylinder's side of the other line
    tol = 1e-9
    if min(_dot(n1, rays[2]), _dot(n1, rays[3]), _dot(n2, rays[0]), _dot(n2, rays[1])) < -tol:
        return _not_estimable("the two lines cross between their end points: not the two limbs of one cylinder")
    wedge = math.pi - math.atan2(s, c)
    if wedge < mw:
        return _not_estimable(f"ill-conditioned: the limbs' planes are nearly parallel (wedge {wedge:.3g} rad "
                              f"< min_wedge {mw:.3g}); the depth is not estimable", wedge)
    if wedge > math.pi - mw:
        return _not_estimable("the optical centre lies on or near the cylinder (the axis passes within about one "
                              "radius of it)", wedge)
    d = [cr[0] / s, cr[1] / s, cr[2] / s]
    for comp in (d[2], d[0], d[1]):
        if comp != 0.0:
            if comp < 0:
                d = [-d[0], -d[1], -d[2]]
            break
    q = [(n1[0] + n2[0]) / (1.0 + c), (n1[1] + n2[1]) / (1.0 + c), (n1[2] + n2[2]) / (1.0 + c)]
    # the axis point nearest to the ray m: q + t d = s m + e, e ⊥ (d, m)
    dm = _dot(d, m)
    den = 1.0 - dm * dm
    if den > 1e-12:
        s_ray = (_dot(q, m) - dm * _dot(q, d)) / den
    else:
        s_ray = _dot(q, m)
    if s_ray <= 0:
        return _not_estimable("the axis lies behind the camera along the rays between the limbs", wedge)
    nax = [n1[0] - n2[0], n1[1] - n2[1], n1[2] - n2[2]]
    lax = _mat3(cam._kit, nax)
    h = math.hypot(lax[0], lax[1])
    if h < 1e-15:
        return _not_estimable("the axis projects to a point (it points at the optical centre)", wedge)
    lax = [lax[0] / h, lax[1] / h, lax[2] / h]
    kd = _mat3([list(row) for row in zip(*cam._kt)], d)
    point = None if r is None else _ro([r * v for v in q])
    dist = None if r is None else r * math.sqrt(_dot(q, q))
    return CylinderAxis(True, None, _ro(d), point, _ro(q), dist, wedge, _ro([n1, n2]), _ro(lax), _ro(kd))
