"""The instrument's 3-D axis from its limbs and its insertion point
(chromaseg.instrument.cylinder_axis and the intersections), against a
synthetic renderer with exact geometry written here independently: the
cylinder's contour generator (surface points whose normal is orthogonal to
the viewing ray), projected through K by hand or by OpenCV."""

from __future__ import annotations

import doctest
import math

import numpy as np
import pytest

from chromaseg import instrument
from chromaseg.errors import InvalidInputError
from chromaseg.instrument import (Intrinsics, InsertionPointEstimator, Line, LinePair, cylinder_axis,
                                  intersect_lines_2d, intersect_lines_3d, intersect_planes)

K = np.array([[800.0, 0.0, 320.0], [0.0, 790.0, 240.0], [0.0, 0.0, 1.0]])


# ------------------------------------------------------------- renderer


def _basis(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(d, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(d, e1)


def contour_generators(P: np.ndarray, d: np.ndarray, r: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """The two surface lines X(t) = P + t d + r (cos α e1 + sin α e2) along
    which the viewing ray from the origin grazes the cylinder: the surface
    normal N(α) = cos α e1 + sin α e2 satisfies N · X = 0, i.e.
    cos α (P·e1) + sin α (P·e2) = −r."""
    d = d / np.linalg.norm(d)
    e1, e2 = _basis(d)
    A, B = float(P @ e1), float(P @ e2)
    R = math.hypot(A, B)
    phi0 = math.atan2(B, A)
    da = math.acos(-r / R)
    out = []
    for alpha in (phi0 + da, phi0 - da):
        out.append((P + r * (math.cos(alpha) * e1 + math.sin(alpha) * e2), d))
    return out


def project(X: np.ndarray, k: np.ndarray = K) -> np.ndarray:
    """(N, 3) camera points to (N, 2) pixels (row, col)."""
    x = X @ k.T
    uv = x[:, :2] / x[:, 2:3]
    return uv[:, ::-1]


def fit_line(pts: np.ndarray) -> Line:
    """Total-least-squares line through (row, col) points, in Line's
    convention ρ = col cos θ + row sin θ, θ in [-π/2, π/2)."""
    c = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - c)
    drow, dcol = vt[0]
    # normal in (x, y) = (col, row)
    nx, ny = -drow, dcol
    theta = math.atan2(ny, nx)
    if theta >= math.pi / 2:
        theta -= math.pi
    elif theta < -math.pi / 2:
        theta += math.pi
    rho = c[1] * math.cos(theta) + c[0] * math.sin(theta)
    t = (pts - c) @ vt[0]
    p0, p1 = c + vt[0] * t.min(), c + vt[0] * t.max()
    return Line(rho, theta, (float(p0[0]), float(p0[1])), (float(p1[0]), float(p1[1])), len(pts), 0.0)


def render_pair(P: np.ndarray, d: np.ndarray, r: float, t0: float, t1: float, sigma: float,
                rng: np.random.Generator, step: float = 2.0, k: np.ndarray = K) -> tuple[Line, Line]:
    """The two limbs between axis parameters t0 and t1, as lines fitted to
    edge points every ``step`` px with Gaussian noise ``sigma`` px (normal
    to the limb)."""
    lines = []
    for X0, dd in contour_generators(P, d, r):
        ends = project(np.array([X0 + t0 * dd, X0 + t1 * dd]), k)
        n = max(int(np.linalg.norm(ends[1] - ends[0]) / step), 4)
        ts = np.linspace(t0, t1, n)
        pts = project(X0[None] + ts[:, None] * dd[None], k)
        tang = ends[1] - ends[0]
        tang /= np.linalg.norm(tang)
        nrm = np.array([-tang[1], tang[0]])
        pts = pts + rng.normal(0.0, sigma, n)[:, None] * nrm if sigma > 0 else pts
        lines.append(fit_line(pts))
    return lines[0], lines[1]


def nearest_axis_point(P: np.ndarray, d: np.ndarray) -> np.ndarray:
    d = d / np.linalg.norm(d)
    return P - (P @ d) * d


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = abs(float(a @ b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(min(1.0, c)))


def point_to_line(x: np.ndarray, P: np.ndarray, d: np.ndarray) -> float:
    d = d / np.linalg.norm(d)
    v = x - P
    return float(np.linalg.norm(v - (v @ d) * d))


def random_pose(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A shaft point 60-140 mm in front, a direction up to 60° out of the image plane."""
    P = np.array([rng.uniform(-20, 20), rng.uniform(-15, 15), rng.uniform(60, 140)])
    az = rng.uniform(0, 2 * math.pi)
    el = math.radians(rng.uniform(-60, 60))
    d = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    return P, d


# ------------------------------------------------------------ cylinder pose


@pytest.mark.parametrize("name", ["chromaseg._instrument_pose", "chromaseg._instrument_insertion"])
def test_doctests(name: str) -> None:
    import importlib

    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert res.attempted >= 8 and res.failed == 0


def test_renderer_limbs_are_tangent() -> None:
    # the renderer itself: points of its contour lines are at distance r from the axis and the
    # ray to them is orthogonal to the surface normal
    P, d, r = np.array([5.0, -3.0, 90.0]), np.array([0.6, 0.3, 0.74]), 4.0
    d /= np.linalg.norm(d)
    for X0, dd in contour_generators(P, d, r):
        assert point_to_line(X0, P, d) == pytest.approx(r, rel=1e-12)
        nrm = (X0 - nearest_axis_point(P, d) - ((X0 - nearest_axis_point(P, d)) @ d) * d) / r
        assert abs(float(nrm @ X0)) < 1e-9


@pytest.mark.parametrize("seed", range(20))
def test_exact_pose(seed: int) -> None:
    rng = np.random.default_rng(seed)
    P, d = random_pose(rng)
    r = 4.0
    a, b = render_pair(P, d, r, -30.0, 30.0, 0.0, rng)
    ax = cylinder_axis(LinePair((a, b), a, 1.0), K, radius=r)
    assert ax.estimable, ax.reason
    assert angle_deg(ax.direction, d) < 1e-6
    P0 = nearest_axis_point(P, d)
    np.testing.assert_allclose(ax.point, P0, rtol=1e-7, atol=1e-7)
    assert ax.distance == pytest.approx(float(np.linalg.norm(P0)), rel=1e-7)
    np.testing.assert_allclose(ax.point_per_radius * r, ax.point, rtol=1e-12)
    # the image axis goes through the projections of axis points (exact perspective)
    for t in (-40.0, 0.0, 25.0):
        rc = project((P + t * d)[None])[0]
        assert abs(ax.image_axis @ np.array([rc[1], rc[0], 1.0])) < 1e-6
    # and the vanishing point is the projection of the point at infinity along d
    vp = ax.vanishing_point
    if abs(d[2]) > 0.1:
        far = project((P + 1e9 * d)[None])[0]
        np.testing.assert_allclose(vp[:2] / vp[2], far[::-1], rtol=1e-5)


def test_without_radius_direction_and_image_axis() -> None:
    rng = np.random.default_rng(3)
    P, d = np.array([10.0, 5.0, 80.0]), np.array([0.5, 0.2, 0.84])
    d /= np.linalg.norm(d)
    a, b = render_pair(P, d, 3.0, -20.0, 20.0, 0.0, rng)
    ax = cylinder_axis((a, b), K)
    assert ax.estimable and ax.point is None and ax.distance is None
    assert angle_deg(ax.direction, d) < 1e-6
    assert ax.direction[2] > 0  # oriented away from the camera
    # the axis up to scale: q = P0 / r
    np.testing.assert_allclose(ax.point_per_radius * 3.0, nearest_axis_point(P, d), rtol=1e-7)
    rho, theta = ax.image_axis_rho_theta
    assert -math.pi / 2 <= theta < math.pi / 2
    rc = project(P[None])[0]
    assert abs(rc[1] * math.cos(theta) + rc[0] * math.sin(theta) - rho) < 1e-6


def test_perspective_axis_beats_the_bisector_for_converging_limbs() -> None:
    rng = np.random.default_rng(0)
    P, d = np.array([20.0, 10.0, 50.0]), np.array([0.7, 0.1, 0.7])
    d /= np.linalg.norm(d)
    a, b = render_pair(P, d, 5.0, -40.0, 60.0, 0.0, rng)
    pair = instrument._bisector(a, b)
    ax = cylinder_axis((a, b), K, radius=5.0)
    pts = project(np.array([P + t * d for t in (-40.0, 60.0)]))
    exact = max(abs(ax.image_axis @ np.array([c, r_, 1.0])) for r_, c in pts)
    bis = max(abs(instrument._distance_at(pair, r_, c)) for r_, c in pts)
    assert exact < 1e-6 < 2.0 < bis


def test_parallel_image_limbs_are_not_degenerate() -> None:
    # an axis parallel to the image plane gives parallel image lines: d has no Z component
    rng = np.random.default_rng(1)
    P, d = np.array([0.0, 0.0, 100.0]), np.array([0.8, 0.6, 0.0])
    a, b = render_pair(P, d, 4.0, -30.0, 30.0, 0.0, rng)
    assert instrument._angle_diff(a.theta, b.theta) < 1e-9
    ax = cylinder_axis((a, b), K, radius=4.0)
    assert ax.estimable
    assert abs(ax.direction[2]) < 1e-9 and ax.vanishing_point[2] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(ax.point, nearest_axis_point(P, d), rtol=1e-7, atol=1e-7)


def _pose_errors(sigma: float, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    ang, pos = [], []
    for _ in range(n):
        P, d = random_pose(rng)
        a, b = render_pair(P, d, 4.0, -40.0, 40.0, sigma, rng)
        ax = cylinder_axis((a, b), K, radius=4.0)
        assert ax.estimable, ax.reason
        ang.append(angle_deg(ax.direction, d))
        P0 = nearest_axis_point(P, d)
        pos.append(point_to_line(ax.point, P, d) / float(P0[2]))
    return np.array(ang), np.array(pos)


def test_pose_error_at_half_a_pixel() -> None:
    # 8 mm shaft 60-140 mm away, 80 mm of it visible, edge pixels every 2 px with 0.5 px noise
    ang, pos = _pose_errors(0.5, 200)
    assert np.percentile(ang, 95) <= 0.5, np.percentile(ang, 95)
    assert np.percentile(pos, 95) <= 0.01, np.percentile(pos, 95)
    # and the error grows with the noise (the estimator is not just returning a prior)
    ang2, pos2 = _pose_errors(2.0, 200)
    assert np.median(ang2) > 2 * np.median(ang) and np.median(pos2) > 2 * np.median(pos)


def test_undistortion_with_opencv() -> None:
    cv2 = pytest.importorskip("cv2")
    dist = np.array([-0.28, 0.09, 0.0005, -0.0003, 0.0])
    P, d, r = np.array([5.0, 4.0, 70.0]), np.array([0.9, 0.3, 0.3]), 4.0
    d /= np.linalg.norm(d)
    lines = []
    for X0, dd in contour_generators(P, d, r):
        ts = np.linspace(-12.0, 12.0, 60)
        X = X0[None] + ts[:, None] * dd[None]
        uv, _ = cv2.projectPoints(X, np.zeros(3), np.zeros(3), K, dist)
        rc = uv.reshape(-1, 2)[:, ::-1]
        lines.append(fit_line(rc))
    ignore = cylinder_axis(lines, K, radius=r)

    class OpenCVUndistorter:
        def undistort_points(self, pts: np.ndarray) -> np.ndarray:
            return cv2.undistortPoints(pts.reshape(-1, 1, 2), K, dist).reshape(-1, 2)

    assert isinstance(OpenCVUndistorter(), instrument.Undistorter)
    cam = Intrinsics(K, OpenCVUndistorter())
    fixed = cylinder_axis(lines, cam, radius=r, samples=16)
    fn = cylinder_axis(lines, K, radius=r, samples=16,
                       undistort=lambda p: cv2.undistortPoints(p.reshape(-1, 1, 2), K, dist).reshape(-1, 2))
    np.testing.assert_allclose(fixed.point, fn.point)
    P0 = nearest_axis_point(P, d)
    e_fixed = point_to_line(fixed.point, P, d) / P0[2]
    e_ignore = point_to_line(ignore.point, P, d) / P0[2]
    assert e_fixed < 0.01 and angle_deg(fixed.direction, d) < 1.0
    assert e_fixed < 0.5 * e_ignore
    # an undistorter that returns the wrong shape is reported
    with pytest.raises(InvalidInputError, match="undistort"):
        cylinder_axis(lines, K, undistort=lambda p: p[:1])


def test_pinhole_undistorter_equals_closed_form() -> None:
    rng = np.random.default_rng(5)
    P, d = random_pose(rng)
    a, b = render_pair(P, d, 4.0, -30.0, 30.0, 0.0, rng)
    kinv = np.linalg.inv(K)
    fn = cylinder_axis((a, b), K, radius=4.0,
                       undistort=lambda p: (np.c_[p, np.ones(len(p))] @ kinv.T)[:, :2] /
                       (np.c_[p, np.ones(len(p))] @ kinv.T)[:, 2:])
    ax = cylinder_axis((a, b), K, radius=4.0)
    np.testing.assert_allclose(fn.point, ax.point, rtol=1e-6)
    np.testing.assert_allclose(fn.direction, ax.direction, atol=1e-8)


# ------------------------------------------------------------ degenerate


def _hline(row: float, c0: float = 0.0, c1: float = 400.0) -> Line:
    return Line(-row, -math.pi / 2, (row, c0), (row, c1), 100, 0.0)


def test_coincident_lines_not_estimable() -> None:
    ax = cylinder_axis((_hline(200.0), _hline(200.0, 50.0, 300.0)), K, radius=4.0)
    assert not ax.estimable and "coincide" in ax.reason and ax.direction is None


def test_crossing_lines_not_estimable() -> None:
    a = Line(0.0, math.atan2(1, 1) - math.pi / 2, (0.0, 0.0), (400.0, 400.0), 100, 0.0)  # row = col
    rho = 400 * math.cos(math.pi / 4)
    b = Line(rho, math.pi / 4, (400.0, 0.0), (0.0, 400.0), 100, 0.0)                    # row = 400 - col
    ax = cylinder_axis((a, b), K, radius=4.0)
    assert not ax.estimable and "cross" in ax.reason


def test_far_cylinder_ill_conditioned() -> None:
    # limbs 0.05 px apart: the wedge is 6e-5 rad
    ax = cylinder_axis((_hline(240.0), _hline(240.05)), K, radius=4.0)
    assert not ax.estimable and "ill-conditioned" in ax.reason
    assert ax.wedge_angle == pytest.approx(0.05 / 790, rel=1e-3)
    assert cylinder_axis((_hline(240.0), _hline(240.05)), K, radius=4.0, min_wedge=1e-5).estimable


def test_camera_on_the_cylinder_not_estimable() -> None:
    # limbs at rows -1e8 and +1e8: the wedge is π - 1.6e-5, D -> r
    ax = cylinder_axis((_hline(-1e8), _hline(1e8)), K, radius=4.0)
    assert not ax.estimable and "optical centre" in ax.reason


@pytest.mark.parametrize("radius", [0.0, -1.0, math.nan, math.inf, True, "4"])
def test_bad_radius(radius: object) -> None:
    with pytest.raises(InvalidInputError, match="radius"):
        cylinder_axis((_hline(200.0), _hline(260.0)), K, radius=radius)  # type: ignore[arg-type]


@pytest.mark.parametrize("k", [np.zeros((3, 3)), np.eye(2), [[800, 0, 320], [0, 800, np.nan], [0, 0, 1]],
                               [[1, 2, 3], [2, 4, 6], [0, 0, 1]], "K"])
def test_bad_intrinsics(k: object) -> None:
    with pytest.raises(InvalidInputError, match="K"):
        cylinder_axis((_hline(200.0), _hline(260.0)), k)


def test_bad_pairs() -> None:
    with pytest.raises(InvalidInputError, match="pair"):
        cylinder_axis(None, K)
    with pytest.raises(InvalidInputError, match="pair"):
        cylinder_axis((_hline(200.0),), K)
    with pytest.raises(InvalidInputError, match="line 2"):
        cylinder_axis((_hline(200.0), Line(math.nan, 0.0, (0, 0), (1, 1), 2, 0.0)), K)
    with pytest.raises(InvalidInputError, match="samples"):
        cylinder_axis((_hline(200.0), _hline(260.0)), K, samples=1)
    with pytest.raises(InvalidInputError, match="min_wedge"):
        cylinder_axis((_hline(200.0), _hline(260.0)), K, min_wedge=0.0)
    with pytest.raises(InvalidInputError, match="undistort"):
        Intrinsics(K, undistort=3)  # type: ignore[arg-type]


# ------------------------------------------------------------ intersections


def test_intersect_2d_least_squares_matches_numpy() -> None:
    rng = np.random.default_rng(0)
    th = rng.uniform(-math.pi / 2, math.pi / 2, 25)
    c = rng.normal(0, 100, 25)
    L = np.c_[np.cos(th), np.sin(th), c]
    ip = intersect_lines_2d(L, loss="l2", threshold=0.0)
    ref, *_ = np.linalg.lstsq(L[:, :2], -L[:, 2], rcond=None)
    np.testing.assert_allclose(ip.point, ref, rtol=1e-10)
    res = L[:, :2] @ ref + L[:, 2]
    s2 = res @ res / (25 - 2)
    np.testing.assert_allclose(ip.covariance, s2 * np.linalg.inv(L[:, :2].T @ L[:, :2]), rtol=1e-9)
    np.testing.assert_allclose(ip.residuals, np.abs(res), atol=1e-9)


def test_intersect_2d_covariance_matches_monte_carlo() -> None:
    rng = np.random.default_rng(1)
    x0 = np.array([150.0, -80.0])
    th = np.linspace(-1.2, 1.2, 30)
    n = np.c_[np.cos(th), np.sin(th)]
    pts, covs = [], []
    for _ in range(400):
        c = -(n @ x0) + rng.normal(0, 1.0, 30)
        ip = intersect_lines_2d(np.c_[n, c])
        pts.append(ip.point)
        covs.append(ip.covariance)
    emp = np.cov(np.array(pts).T)
    mean_cov = np.mean(covs, axis=0)
    assert np.linalg.norm(np.mean(pts, axis=0) - x0) < 0.1
    # the Huber covariance from the normal equations is within 25 % of the spread it predicts
    np.testing.assert_allclose(np.diag(mean_cov), np.diag(emp), rtol=0.25)


@pytest.mark.parametrize("loss", ["huber", "cauchy"])
def test_intersect_2d_rejects_outliers(loss: str) -> None:
    rng = np.random.default_rng(2)
    x0 = np.array([-300.0, 120.0])
    th = rng.uniform(-1.0, 1.0, 40)
    n = np.c_[np.cos(th), np.sin(th)]
    c = -(n @ x0) + rng.normal(0, 0.5, 40)
    c[:12] += rng.uniform(30, 300, 12) * rng.choice([-1, 1], 12)  # 30 % gross outliers
    ip = intersect_lines_2d(np.c_[n, c], loss=loss)  # type: ignore[arg-type]
    assert np.linalg.norm(ip.point - x0) < 0.5
    assert not ip.inliers[:12].any() and ip.inliers[12:].all()
    l2 = intersect_lines_2d(np.c_[n, c], loss="l2")
    assert np.linalg.norm(l2.point - x0) > 5.0


def test_intersect_2d_not_estimable() -> None:
    ip = intersect_lines_2d([(1.0, 0.0, -3.0), (1.0, 0.0, -5.0), (-1.0, 0.0, 4.0)])
    assert not ip.estimable and "parallel" in ip.reason
    assert not intersect_lines_2d([(1.0, 0.0, -3.0)]).estimable
    with pytest.raises(InvalidInputError, match="lines"):
        intersect_lines_2d([(0.0, 0.0, 1.0), (1.0, 0.0, 0.0)])
    with pytest.raises(InvalidInputError, match="lines"):
        intersect_lines_2d([(math.nan, 0.0, 1.0), (1.0, 0.0, 0.0)])
    with pytest.raises(InvalidInputError, match="loss"):
        intersect_lines_2d([(1.0, 0.0, 1.0), (0.0, 1.0, 0.0)], loss="tukey")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="max_iter"):
        intersect_lines_2d([(1.0, 0.0, 1.0), (0.0, 1.0, 0.0)], max_iter=0)


def test_intersect_3d_matches_scipy() -> None:
    from scipy.optimize import least_squares

    rng = np.random.default_rng(4)
    W = np.array([30.0, -20.0, 50.0])
    d = rng.normal(size=(20, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    p = W + rng.uniform(-50, 50, (20, 1)) * d + rng.normal(0, 0.3, (20, 3))

    def fun(x: np.ndarray) -> np.ndarray:
        v = x - p
        return (v - (v * d).sum(1, keepdims=True) * d).ravel()

    ref = least_squares(fun, np.zeros(3), xtol=1e-14, ftol=1e-14).x
    ip = intersect_lines_3d(p, d, loss="l2")
    np.testing.assert_allclose(ip.point, ref, atol=1e-8)
    rob = intersect_lines_3d(p, 3.0 * d)  # directions are normalised
    assert np.linalg.norm(rob.point - W) < 0.3
    with pytest.raises(InvalidInputError, match="directions"):
        intersect_lines_3d(p, d[:3])
    with pytest.raises(InvalidInputError, match="directions"):
        intersect_lines_3d(p[:2], np.zeros((2, 3)))
    assert not intersect_lines_3d(p[:3], np.tile(d[:1], (3, 1))).estimable  # parallel lines


def test_intersect_planes_world_frame() -> None:
    # a moving endoscope with known poses: each frame's image axis gives a world plane through
    # the camera centre; the planes meet at the insertion point W (no radius needed)
    cv2 = pytest.importorskip("cv2")
    rng = np.random.default_rng(6)
    W = np.array([40.0, -30.0, 200.0])
    normals, offsets = [], []
    for _ in range(25):
        t = rng.uniform(-30, 30, 3)
        ang = rng.uniform(-0.2, 0.2, 3)
        R, _ = cv2.Rodrigues(ang)
        d_w = rng.normal(size=3)
        tip_w = W + 60.0 * d_w / np.linalg.norm(d_w)
        # the plane through camera centre t, W and the tip
        nw = np.cross(W - t, tip_w - t)
        # its image axis in this camera: n_c = R^T n_w, l = K^-T n_c, with 0.5 px noise on l's offset
        l = np.linalg.inv(K).T @ (R.T @ nw)
        l /= np.hypot(l[0], l[1])
        l[2] += rng.normal(0, 0.5)
        n_c = K.T @ l
        n_w = R @ n_c
        normals.append(n_w)
        offsets.append(float(n_w @ t))
    ip = intersect_planes(normals, offsets)
    assert np.linalg.norm(ip.point - W) / W[2] < 0.05
    exact = intersect_planes(normals[:3], offsets[:3], loss="l2")
    assert exact.estimable
    with pytest.raises(InvalidInputError, match="offsets"):
        intersect_planes(normals, offsets[:-1])


# ------------------------------------------------------------ pivoting sequence


def pivot_sequence(W: np.ndarray, n: int, sigma: float, rng: np.random.Generator,
                   r: float = 4.0) -> tuple[list[tuple[Line, Line]], list[np.ndarray]]:
    """A shaft pivoting about W: its axis passes through W, its tip wanders 60-110 mm inside."""
    pairs, dirs = [], []
    for _ in range(n):
        tip = np.array([rng.uniform(-25, 25), rng.uniform(-20, 20), rng.uniform(80, 120)])
        d = tip - W
        L = float(np.linalg.norm(d))
        d /= L
        # the visible part: the last 70 mm before the tip
        pairs.append(render_pair(W, d, r, L - 70.0, L, sigma, rng))
        dirs.append(d)
    return pairs, dirs


W_TRUE = np.array([-60.0, -40.0, 70.0])   # insertion point: outside the view, image at (u, v) ≈ (-366, -211)


def test_pivot_insertion_point_from_30_frames_1px() -> None:
    rng = np.random.default_rng(7)
    truth = project(W_TRUE[None])[0][::-1]  # (u, v)
    errs = []
    errs3 = []
    for _ in range(20):
        pairs, _ = pivot_sequence(W_TRUE, 30, 1.0, rng)
        axes = [cylinder_axis(p, K, radius=4.0) for p in pairs]
        assert all(a.estimable for a in axes)
        ip = intersect_lines_2d([a.image_axis for a in axes])
        errs.append(float(np.linalg.norm(ip.point - truth)))
        ip3 = intersect_lines_3d([a.point for a in axes], [a.direction for a in axes])
        errs3.append(float(np.linalg.norm(ip3.point - W_TRUE)) / W_TRUE[2])
    assert np.median(errs) <= 2.0 and max(errs) <= 5.0, errs
    assert np.median(errs3) <= 0.05, errs3


def test_online_estimator_on_a_pivot_with_outlier_frames() -> None:
    rng = np.random.default_rng(8)
    truth = project(W_TRUE[None])[0][::-1]
    pairs, _ = pivot_sequence(W_TRUE, 40, 1.0, rng)
    est = InsertionPointEstimator()
    accepted = []
    for i, p in enumerate(pairs):
        ax = cylinder_axis(p, K)
        line = ax.image_axis.copy()
        if i % 5 == 4:                      # every fifth frame: the other instrument / a wrong pair
            line[2] += 150.0
        accepted.append(est.update(line))
    assert np.linalg.norm(est.point - truth) <= 2.0
    assert est.n_rejected >= 7 and not any(accepted[i] for i in range(9, 40, 5))
    cov = est.covariance
    assert cov is not None and np.all(np.linalg.eigvalsh(cov) > 0)
    # the batch robust fit of all the lines agrees
    batch = intersect_lines_2d([cylinder_axis(p, K).image_axis for p in pairs])
    assert np.linalg.norm(batch.point - est.point) < 1.0


def test_online_estimator_restarts_after_a_jump() -> None:
    est = InsertionPointEstimator(warmup=3, max_rejections=4)
    for th in np.linspace(-1, 1, 6):
        est.update((math.cos(th), math.sin(th), -(math.cos(th) * 10 + math.sin(th) * 20)))
    np.testing.assert_allclose(est.point, [10, 20], atol=1e-9)
    for th in np.linspace(-1, 1, 8):  # the endoscope moved: the point is now (300, -50)
        est.update((math.cos(th), math.sin(th), -(math.cos(th) * 300 - math.sin(th) * 50)))
    np.testing.assert_allclose(est.point, [300, -50], atol=1e-6)
    assert est.distance((1.0, 0.0, -310.0)) == pytest.approx(10.0)


@pytest.mark.parametrize("kw", [{"warmup": 1}, {"warmup": True}, {"threshold": 0.0}, {"forget": 0.0},
                                {"forget": 1.5}, {"k_sigma": math.nan}, {"max_rejections": 0}, {"window": 0},
                                {"min_scale": 0.0}])
def test_online_estimator_bad_parameters(kw: dict[str, object]) -> None:
    with pytest.raises(InvalidInputError, match=next(iter(kw))):
        InsertionPointEstimator(**kw)  # type: ignore[arg-type]


# ------------------------------------------------------------ the tracker


def _frame(tip: tuple[float, float], pivot: tuple[float, float], rng: np.random.Generator,
           shape: tuple[int, int] = (240, 320), half: float = 12.0) -> np.ndarray:
    """Red tissue with a grey band of half-width ``half`` on the line from the pivot (outside the
    image) to the tip."""
    img = np.empty(shape + (3,), np.float64)
    img[:] = (170, 60, 50)
    rr, cc = np.mgrid[: shape[0], : shape[1]].astype(np.float64)
    d = np.array(tip) - np.array(pivot)
    L = float(np.linalg.norm(d))
    d /= L
    t = (rr - pivot[0]) * d[0] + (cc - pivot[1]) * d[1]
    perp = np.abs(-(rr - pivot[0]) * d[1] + (cc - pivot[1]) * d[0])
    img[(perp <= half) & (t <= L)] = (110, 110, 112)
    return np.clip(img + rng.normal(0, 3, img.shape), 0, 255).astype(np.uint8)


def test_tracker_estimates_the_insertion_point() -> None:
    rng = np.random.default_rng(9)
    pivot = (-60.0, 100.0)  # (row, col), above the image
    tr = instrument.InstrumentTracker(axis_tolerance=15.0)
    for k in range(10):
        tip = (150.0 + 20 * math.sin(k), 140.0 + 60 * math.cos(1.3 * k))
        res = tr.update(_frame(tip, pivot, rng))
        assert res.lines is not None
    rc = tr.insertion_point
    assert rc is not None and math.hypot(rc[0] - pivot[0], rc[1] - pivot[1]) < 3.0
    tr.reset()
    assert tr.insertion_point is None


def test_tracker_with_camera_uses_the_perspective_axis() -> None:
    rng = np.random.default_rng(10)
    pivot = (-60.0, 100.0)
    tr = instrument.InstrumentTracker(camera=Intrinsics(K))
    for k in range(8):
        tip = (150.0 + 20 * math.sin(k), 140.0 + 60 * math.cos(1.3 * k))
        tr.update(_frame(tip, pivot, rng))
    rc = tr.insertion_point
    # a flat band has parallel limbs: the perspective axis is the bisector, through the pivot
    assert rc is not None and math.hypot(rc[0] - pivot[0], rc[1] - pivot[1]) < 3.0


def test_tracker_parameters() -> None:
    with pytest.raises(InvalidInputError, match="axis_tolerance"):
        instrument.InstrumentTracker(axis_tolerance=0.0)
    with pytest.raises(InvalidInputError, match="axis_tolerance"):
        instrument.InstrumentTracker(axis_tolerance=5.0, insertion=None)
    with pytest.raises(InvalidInputError, match="insertion"):
        instrument.InstrumentTracker(insertion=3)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="camera"):
        instrument.InstrumentTracker(camera=K)  # type: ignore[arg-type]
    assert instrument.InstrumentTracker(insertion=None).insertion_point is None
    with pytest.raises(InvalidInputError, match="axis_hint"):
        instrument.segment(np.zeros((16, 16, 3), np.uint8), axis_hint=(1.0, 2.0, -1.0))


def test_axis_point_prefers_the_pair_through_it() -> None:
    # two bands: the wider-supported one at the top, a second one at the bottom; the axis point on
    # the bottom band's axis selects the bottom pair
    pts = []
    for row in (40.0, 60.0):
        pts += [(row, c) for c in range(10, 300)]
    for row in (160.0, 176.0):
        pts += [(row, c) for c in range(10, 200)]
    region = np.zeros((240, 320), bool)
    region[40:61, 10:300] = True
    region[160:177, 10:200] = True
    free = instrument.fit_line_pair(np.array(pts), (240, 320), region=region)
    assert free is not None and abs(free.axis.p0[0] - 50.0) < 1.0
    hinted = instrument.fit_line_pair(np.array(pts), (240, 320), region=region, axis_point=(168.0, -500.0),
                                      axis_tolerance=5.0)
    assert hinted is not None and abs(hinted.axis.p0[0] - 168.0) < 1.0
    # a point no pair passes near leaves the unconstrained choice
    other = instrument.fit_line_pair(np.array(pts), (240, 320), region=region, axis_point=(110.0, 0.0),
                                     axis_tolerance=5.0)
    assert other is not None and abs(other.axis.p0[0] - 50.0) < 1.0


# ------------------------------------------------------------ segment weighting


def _segment_line(point_uv: np.ndarray, angle: float, centre_dist: float, length: float, sigma: float,
                  rng: np.random.Generator) -> Line:
    """A line fitted to noisy edge points of a segment of ``length`` px whose middle lies
    ``centre_dist`` px from ``point_uv`` along the direction ``angle``."""
    d_uv = np.array([math.cos(angle), math.sin(angle)])
    mid = point_uv + centre_dist * d_uv
    t = np.linspace(-length / 2, length / 2, max(int(length / 2), 4))
    uv = mid + t[:, None] * d_uv + rng.normal(0, sigma, (t.size, 1)) * np.array([-d_uv[1], d_uv[0]])
    return fit_line(uv[:, ::-1])


def test_segment_weights_fixed_point_matches_numpy() -> None:
    rng = np.random.default_rng(11)
    x0 = np.array([-400.0, -200.0])
    lines = [_segment_line(x0, rng.uniform(0.3, 1.2), rng.uniform(300, 900), rng.uniform(40, 300), 1.0, rng)
             for _ in range(12)]
    ip = intersect_lines_2d(lines, loss="l2", threshold=0.0)
    x = ip.point
    # independent check of the fixed point: weighted normal equations with g at x
    A = np.zeros((2, 2))
    b = np.zeros(2)
    for ln in lines:
        n = np.array([math.cos(ln.theta), math.sin(ln.theta)])
        c = -ln.rho
        mid = 0.5 * (np.array(ln.p0) + np.array(ln.p1))[::-1]
        L = ln.length
        t = float(np.array([-n[1], n[0]]) @ (x - mid))
        g = 1.0 / (1.0 + 12.0 * t * t / (L * L))
        A += g * np.outer(n, n)
        b += -g * c * n
    np.testing.assert_allclose(x, np.linalg.solve(A, b), atol=1e-6)
    # residuals are the equivalent offsets at the segments' middles
    ln = lines[0]
    assert ip.residuals[0] == pytest.approx(instrument.segment_distance(ln, x[1], x[0]), rel=1e-9)


def test_segment_weights_help_with_short_far_segments() -> None:
    rng = np.random.default_rng(12)
    x0 = np.array([-600.0, 100.0])
    e_seg, e_plain = [], []
    for _ in range(60):
        lines = [_segment_line(x0, rng.uniform(-0.6, 0.6), rng.uniform(500, 900), rng.choice([30.0, 300.0]), 1.0, rng)
                 for _ in range(15)]
        e_seg.append(np.linalg.norm(intersect_lines_2d(lines, loss="l2").point - x0))
        e_plain.append(np.linalg.norm(intersect_lines_2d(lines, loss="l2", segments=False).point - x0))
    assert np.median(e_seg) < 0.7 * np.median(e_plain)


def test_estimator_sigma_is_the_covariance_axis() -> None:
    est = InsertionPointEstimator(warmup=3)
    rng = np.random.default_rng(13)
    for th in rng.uniform(-0.3, 0.3, 12):
        est.update((math.cos(th), math.sin(th), -(math.cos(th) * 10 + math.sin(th) * 20) + rng.normal(0, 1)))
    assert est.sigma == pytest.approx(math.sqrt(np.linalg.eigvalsh(est.covariance)[-1]), rel=1e-9)
    assert math.isinf(InsertionPointEstimator().sigma)
    # one edge seen again and again (a static distractor) gives no certain point
    same = InsertionPointEstimator(warmup=3)
    for k in range(10):
        th = 0.3 + 1e-4 * (k % 3)
        same.update((math.cos(th), math.sin(th), -100.0))
    assert same.point is None or same.sigma > 1000.0


def test_axis_point_needs_half_the_support() -> None:
    # the band through the point has less than half the support of the best pair: not preferred
    pts = []
    for row in (40.0, 60.0):
        pts += [(row, c) for c in range(10, 300)]
    for row in (160.0, 176.0):
        pts += [(row, c) for c in range(10, 110)]
    region = np.zeros((240, 320), bool)
    region[40:61, 10:300] = True
    region[160:177, 10:110] = True
    hinted = instrument.fit_line_pair(np.array(pts), (240, 320), region=region, axis_point=(168.0, -500.0),
                                      axis_tolerance=5.0)
    assert hinted is not None and abs(hinted.axis.p0[0] - 50.0) < 1.0
