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
  :func:`intersect_planes` — the robust least-squares point through which a
  set of lines (or planes) pass: the insertion point, from the axes' images
  (static endoscope), from the 3-D axes, or from the axes' back-projected
  planes in a world frame (moving endoscope with known poses). Least median
  of squares start, then iteratively reweighted least squares (Huber or
  Cauchy), and a covariance from the normal equations.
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
from typing import Any, Literal, Protocol, Union, runtime_checkable

import numpy as np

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

Loss = Literal["huber", "cauchy", "l2"]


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
            except (TypeError, ValueError):
                raise InvalidInputError("undistort: did not return an array of numbers") from None
            try:
                out = out.reshape(uv.shape[0], 2)
            except ValueError:
                raise InvalidInputError(
                    f"undistort: expected an ({uv.shape[0]}, 2) array of normalised points, got shape {out.shape}") from None
            if not np.isfinite(out).all():
                raise InvalidInputError("undistort: returned non-finite normalised points")
            xy1 = np.concatenate([out, np.ones((uv.shape[0], 1))], axis=1)
        return xy1 / np.sqrt(np.einsum("ni,ni->n", xy1, xy1))[:, None]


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


def _ro(a: Any) -> np.ndarray:
    arr = np.array(a, dtype=np.float64)
    arr.setflags(write=False)
    return arr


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
        e = np.array(ends)
        t = (np.arange(ns, dtype=np.float64) / (ns - 1))[:, None]
        pts = np.empty((2 * ns + 1, 2))
        pts[:ns] = e[0] + (e[1] - e[0]) * t
        pts[ns:2 * ns] = e[2] + (e[3] - e[2]) * t
        pts[-1] = (0.25 * (ends[0][0] + ends[1][0] + ends[2][0] + ends[3][0]),
                   0.25 * (ends[0][1] + ends[1][1] + ends[2][1] + ends[3][1]))
        rays_np = cam._bearings(pts)
        # each plane: the eigenvector of least eigenvalue of its rays' scatter (= last right singular vector)
        rr = rays_np[:2 * ns].reshape(2, ns, 3)
        _, vecs = np.linalg.eigh(np.einsum("kni,knj->kij", rr, rr))
        normals = [vecs[0, :, 0].tolist(), vecs[1, :, 0].tolist()]
        m = rays_np[-1].tolist()
        rays = [rays_np[i].tolist() for i in (0, ns - 1, ns, 2 * ns - 1)]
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
    scale : float
        The robust scale s used for the weights (1.4826 · MAD, at least
        ``min_scale``).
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
    scale: float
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
                              math.nan, 0.0, 0)
    w = np.ones(n)
    x, A, cond = _solve(P, Pp, w)
    if x is None:
        return InsertionPoint(False, "the observations do not fix a point (all parallel or all through one line)",
                              None, None, None, None, None, math.nan, cond, 0)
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
                 max_rejections: int = 10, window: int = 25) -> None:
        self.warmup = _int_param("warmup", warmup, 2, 1000)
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
    def rms(self) -> float:
        """Running RMS distance (px) of the accepted lines to the point."""
        return math.sqrt(self._sr2 / self._sw) if self._sw > 0 else math.nan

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
        """s² A⁻¹ with s the running RMS distance (pixels²), or None."""
        if self._x is None:
            return None
        a0, a1, a2 = self._a
        det = a0 * a2 - a1 * a1
        s2 = self._sr2 / self._sw if self._sw > 0 else 0.0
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
        if not ip.estimable or ip.point is None or ip.residuals is None:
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
