"""chromaseg.edges against independent references: numpy transcriptions
(tests/reference_edges.py), OpenCV (Sobel, fitLine) and scikit-image 0.26
(canny, hough_line, hough_line_peaks, LineModelND)."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from reference_edges import canny_ref, di_zenzo_ref, hough_oriented_ref, irls_ref
from skimage.feature import canny as sk_canny
from skimage.measure import LineModelND
from skimage.transform import hough_line as sk_hough_line
from skimage.transform import hough_line_peaks as sk_hough_line_peaks

import chromaseg
from chromaseg.edges import (
    color_canny,
    di_zenzo,
    edge_points,
    fit_line,
    hough_line,
    hough_line_peaks,
    hough_line_points,
    refine_line,
)
from chromaseg.errors import InvalidDtypeError, InvalidInputError


def _angle_close(a, b, tol):
    """Equal modulo pi within tol (directions are axial)."""
    d = np.abs(np.asarray(a, float) - np.asarray(b, float)) % np.pi
    return np.minimum(d, np.pi - d) <= tol


def _random_image(rng, h, w, c, dtype):
    if dtype == np.uint8:
        return rng.integers(0, 256, (h, w, c)).astype(np.uint8)
    if dtype == np.uint16:
        return rng.integers(0, 65536, (h, w, c)).astype(np.uint16)
    return rng.random((h, w, c)).astype(dtype)


# ------------------------------------------------------------------ di_zenzo


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32, np.float64])
def test_di_zenzo_matches_transcription(rng, dtype) -> None:
    shapes = [(1, 1), (1, 7), (6, 1), (2, 2), (9, 13), (31, 17)]
    for h, w in shapes:
        for c in (1, 2, 3, 5):
            img = _random_image(rng, h, w, c, dtype)
            mag, th = di_zenzo(img)
            assert mag.dtype == np.float32 and th.dtype == np.float32
            rm, rt = di_zenzo_ref(img)
            np.testing.assert_array_equal(mag, rm.astype(np.float32))
            assert _angle_close(th, rt, 1e-6).all()
            assert (th > -np.pi / 2 - 1e-7).all() and (th <= np.pi / 2 + 1e-7).all()


def test_di_zenzo_grey_is_sobel_norm_of_opencv(rng) -> None:
    img = rng.integers(0, 256, (48, 64)).astype(np.uint8)
    mag, th = di_zenzo(img)
    gx = cv2.Sobel(img, cv2.CV_64F, 1, 0, ksize=3, borderType=cv2.BORDER_REPLICATE)
    gy = cv2.Sobel(img, cv2.CV_64F, 0, 1, ksize=3, borderType=cv2.BORDER_REPLICATE)
    np.testing.assert_allclose(mag, np.hypot(gx, gy), rtol=1e-6, atol=1e-4)
    nz = np.hypot(gx, gy) > 0
    assert _angle_close(th[nz], np.arctan2(gy, gx)[nz], 1e-5).all()
    # Colour: gxx is the sum over channels of the OpenCV squares.
    rgb = rng.integers(0, 256, (20, 30, 3)).astype(np.uint8)
    gxs = [cv2.Sobel(rgb[:, :, k], cv2.CV_64F, 1, 0, ksize=3, borderType=cv2.BORDER_REPLICATE) for k in range(3)]
    gys = [cv2.Sobel(rgb[:, :, k], cv2.CV_64F, 0, 1, ksize=3, borderType=cv2.BORDER_REPLICATE) for k in range(3)]
    gxx = sum(g * g for g in gxs)
    gyy = sum(g * g for g in gys)
    gxy = sum(a * b for a, b in zip(gxs, gys))
    lam = 0.5 * (gxx + gyy + np.sqrt((gxx - gyy) ** 2 + 4 * gxy**2))
    np.testing.assert_allclose(di_zenzo(rgb)[0], np.sqrt(lam), rtol=1e-6, atol=1e-3)


def test_di_zenzo_flat_step_and_channel_axis(rng) -> None:
    flat = np.full((5, 7, 3), 123, np.uint8)
    m, t = di_zenzo(flat)
    assert not m.any() and not t.any()
    img = np.zeros((5, 6, 3), np.uint8)
    img[3:, :, 2] = 50  # horizontal step: normal along +y (theta = pi/2)
    m, t = di_zenzo(img)
    assert m[2, 3] == 200 and m[3, 3] == 200 and m[0, 3] == 0
    assert abs(t[2, 3] - np.pi / 2) < 1e-6
    chw = rng.integers(0, 256, (3, 9, 11)).astype(np.uint8)
    a = di_zenzo(chw, channel_axis=0)
    b = di_zenzo(np.moveaxis(chw, 0, -1))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_di_zenzo_mask(rng) -> None:
    img = rng.integers(0, 256, (40, 50, 3)).astype(np.uint8)
    fm, ft = di_zenzo(img)
    for _ in range(5):
        mask = rng.random((40, 50)) < rng.random()
        m, t = di_zenzo(img, mask=mask)
        np.testing.assert_array_equal(m, np.where(mask, fm, 0))
        np.testing.assert_array_equal(t, np.where(mask, ft, 0))
    m, t = di_zenzo(img, mask=np.zeros((40, 50), bool))
    assert not m.any() and not t.any()
    with pytest.raises(InvalidInputError, match="mask"):
        di_zenzo(img, mask=np.ones((4, 5), bool))


def test_di_zenzo_bad_input() -> None:
    with pytest.raises(InvalidInputError):
        di_zenzo(np.zeros((0, 3)))
    with pytest.raises(InvalidInputError):
        di_zenzo(np.zeros((2, 2, 2, 2)))
    with pytest.raises(InvalidDtypeError):
        di_zenzo(np.zeros((3, 3), bool))
    with pytest.raises(InvalidInputError, match="finite"):
        di_zenzo(np.array([[0.0, np.nan], [0.0, 0.0]]))


# ------------------------------------------------------------------- canny


def test_color_canny_matches_transcription(rng) -> None:
    for trial in range(12):
        h, w = (int(v) for v in rng.integers(1, 30, 2))
        c = int(rng.choice([1, 3]))
        base = rng.integers(0, 4, (h, w, c)) * 60 + rng.integers(0, 9, (h, w, c))
        img = base.astype(np.uint8)
        low, high = sorted(float(v) for v in rng.uniform(10, 400, 2))
        mask = rng.random((h, w)) < 0.85 if trial % 3 == 0 else None
        got = color_canny(img, low, high, mask=mask)
        np.testing.assert_array_equal(got, canny_ref(img, low, high, mask))


def test_color_canny_equals_skimage_canny_on_grey(rng) -> None:
    for _ in range(6):
        h, w = (int(v) for v in rng.integers(3, 60, 2))
        img = (rng.integers(0, 5, (h, w)) * 50 + rng.integers(0, 6, (h, w))).astype(np.uint8)
        low, high = 60.3, 180.7
        ours = color_canny(img, low, high)
        theirs = sk_canny(img.astype(np.float64), sigma=0, low_threshold=low, high_threshold=high, mode="nearest")
        np.testing.assert_array_equal(ours, theirs)


def test_color_canny_thin_edges_at_the_right_place() -> None:
    # Antialiased vertical step at x = 12.3: one edge column, 12.
    h, w = 20, 30
    x = np.arange(w)
    prof = np.clip(x - 12.3 + 0.5, 0, 1) * 120
    img = np.repeat(np.repeat(prof[None, :, None], h, 0), 3, 2).astype(np.float64)
    img[:, :, 1] *= 0.5
    e = color_canny(img, 20, 60)
    cols = np.nonzero(e.any(axis=0))[0]
    assert cols.tolist() == [12]
    assert e[1:-1, 12].all()
    # Antialiased disc (supersampled): every edge pixel within 1 px of the circle,
    # and the ring is 1 px thin along the radius (no pixel with both radial neighbours).
    n, r0, cy, cx = 64, 20.0, 31.7, 32.2
    ss = 8
    yy, xx = (np.mgrid[0 : n * ss, 0 : n * ss] + 0.5) / ss - 0.5
    disc = ((yy - cy) ** 2 + (xx - cx) ** 2 < r0**2).reshape(n, ss, n, ss).mean(axis=(1, 3))
    img = np.stack([disc * 200, disc * 50, 255 - disc * 100], -1)
    e = color_canny(img, 30, 80)
    er, ec = np.nonzero(e)
    dist = np.hypot(er - cy, ec - cx)
    assert np.all(np.abs(dist - r0) <= 1.0)
    ang = np.arctan2(er - cy, ec - cx)
    hist = np.histogram(ang, bins=72, range=(-np.pi, np.pi))[0]
    assert hist.min() >= 1  # closed contour
    assert len(er) < 2 * np.pi * r0 * 1.5


def test_color_canny_bad_input() -> None:
    img = np.zeros((5, 5, 3), np.uint8)
    with pytest.raises(InvalidInputError, match="low"):
        color_canny(img, 5, 1)
    with pytest.raises(InvalidInputError, match="high"):
        color_canny(img, 0, np.inf)
    with pytest.raises(InvalidInputError):
        color_canny(img, -1, 3)
    assert not color_canny(np.zeros((1, 1)), 0, 0).any()
    assert not color_canny(np.full((4, 9), 7, np.uint16), 0, 0).any()


# ------------------------------------------------------------------- hough


def test_hough_line_equals_skimage(rng) -> None:
    for trial in range(10):
        h, w = (int(v) for v in rng.integers(1, 90, 2))
        img = rng.random((h, w)) < rng.uniform(0.0, 0.2)
        theta = None if trial % 2 == 0 else rng.uniform(-np.pi, np.pi, int(rng.integers(1, 60)))
        ours = hough_line(img, theta)
        theirs = sk_hough_line(img, theta)
        assert ours[0].dtype == theirs[0].dtype == np.uint64
        for a, b in zip(ours, theirs):
            np.testing.assert_array_equal(a, b)


def test_hough_line_points_equals_image_version(rng) -> None:
    img = rng.random((50, 70)) < 0.05
    r, c = np.nonzero(img)
    perm = rng.permutation(len(r))
    a = hough_line(img)
    b = hough_line_points(r[perm], c[perm], img.shape)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(edge_points(img), np.argwhere(img).astype(float))


def test_oriented_voting_matches_transcription(rng) -> None:
    h, w = 40, 55
    n = 300
    rows = rng.integers(0, h, n)
    cols = rng.integers(0, w, n)
    phi = rng.uniform(-3, 3, n).astype(np.float32)
    theta = np.linspace(-np.pi / 2, np.pi / 2, 180, endpoint=False)
    for tol in (0.0, 0.05, np.pi / 18, 2.0):
        got, _, _ = hough_line_points(rows, cols, (h, w), orientation=phi, angle_tolerance=tol)
        want = hough_oriented_ref(rows, cols, (h, w), theta, phi.astype(np.float64), tol)
        np.testing.assert_array_equal(got, want)
    # With an image and the Di Zenzo direction: a bright square's sides vote
    # only near their normals, and the full tolerance gives the plain transform.
    img = np.zeros((60, 60), np.uint8)
    img[15:45, 20:40] = 200
    mag, th = di_zenzo(img)
    e = color_canny(img, 100, 300)
    full = hough_line(e)[0]
    allv = hough_line(e, orientation=th, angle_tolerance=np.pi / 2)[0]
    np.testing.assert_array_equal(full, allv)
    ori = hough_line(e, orientation=th, angle_tolerance=np.pi / 36)[0]
    assert ori.sum() < full.sum() / 5
    assert ori.max() >= full.max() - 2  # the corner pixels have diagonal normals


def _line_image(rng, h, w, k):
    img = np.zeros((h, w), bool)
    for _ in range(k):
        t = rng.uniform(-np.pi / 2, np.pi / 2)
        rho = rng.uniform(-0.2, 0.8) * np.hypot(h, w)
        yy, xx = np.mgrid[0:h, 0:w]
        img |= np.abs(xx * np.cos(t) + yy * np.sin(t) - rho) < 0.5
    img |= rng.random((h, w)) < 0.01
    return img


def test_hough_line_peaks_equals_skimage(rng) -> None:
    for trial in range(16):
        h, w = (int(v) for v in rng.integers(20, 120, 2))
        img = _line_image(rng, h, w, int(rng.integers(0, 6)))
        hs, ang, dst = sk_hough_line(img)
        kw: dict = {}
        if trial % 4 == 1:
            kw["min_distance"] = int(rng.integers(0, 15))
            kw["min_angle"] = int(rng.integers(0, 30))
        if trial % 4 == 2:
            kw["threshold"] = float(rng.uniform(0, hs.max() + 1))
        if trial % 4 == 3:
            kw["num_peaks"] = int(rng.integers(0, 5))
        ours = hough_line_peaks(hs, ang, dst, **kw)
        theirs = sk_hough_line_peaks(hs, ang, dst, **kw)
        for a, b in zip(ours, theirs):
            assert a.dtype == b.dtype
            np.testing.assert_array_equal(a, b)


def test_hough_line_peaks_quirks_on_random_accumulators(rng) -> None:
    # Small random accumulators with many ties, plateaus and edge peaks: the
    # centroid rounding, the visit order of equal maxima, the row-0 and
    # angle-wrap suppression rules all show up.
    for trial in range(60):
        rows, cols = (int(v) for v in rng.integers(1, 25, 2))
        hs = rng.integers(0, 4, (rows, cols)).astype(np.uint64)
        ang = np.linspace(-np.pi / 2, np.pi / 2, cols, endpoint=False)
        dst = np.arange(rows, dtype=float) - rows // 2
        kw = dict(min_distance=int(rng.integers(0, 4)), min_angle=int(rng.integers(0, 4)))
        if trial % 3 == 0:
            kw["threshold"] = float(rng.choice([0.0, 0.5, 1.0, 2.0]))
        if trial % 5 == 0:
            kw["num_peaks"] = int(rng.integers(0, 17))
        ours = hough_line_peaks(hs, ang, dst, **kw)
        theirs = sk_hough_line_peaks(hs, ang, dst, **kw)
        for a, b in zip(ours, theirs):
            assert a.dtype == b.dtype
            np.testing.assert_array_equal(a, b)


def test_hough_bad_input() -> None:
    with pytest.raises(InvalidInputError):
        hough_line(np.zeros((3, 3, 3)))
    with pytest.raises(InvalidInputError):
        hough_line(np.zeros((0, 4)))
    with pytest.raises(InvalidInputError, match="theta"):
        hough_line(np.ones((3, 3)), theta=[0.0, np.nan])
    with pytest.raises(InvalidInputError, match="orientation"):
        hough_line(np.ones((3, 3)), orientation=np.zeros((2, 2)))
    with pytest.raises(InvalidInputError, match="outside"):
        hough_line_points([0, 5], [0, 0], (5, 5))
    with pytest.raises(InvalidInputError, match=">= 0"):
        hough_line_points([0, -1], [0, 0], (5, 5))
    with pytest.raises(InvalidInputError, match="shape"):
        hough_line_points([0], [0], (0, 5))
    with pytest.raises(InvalidDtypeError):
        hough_line_peaks(np.zeros((3, 3)), np.zeros(3), np.zeros(3))
    with pytest.raises(InvalidInputError):
        hough_line_peaks(np.zeros((3, 3), np.uint64), np.zeros(2), np.zeros(3))
    h, a, d = hough_line(np.zeros((1, 1)))
    assert h.shape == (5, 180) and not h.any() and d.tolist() == [-2.0, -1.0, 0.0, 1.0, 2.0]
    acc, aa, dd = hough_line_peaks(h, a, d)
    assert acc.size == aa.size == dd.size == 0


def test_results_do_not_depend_on_threads(rng) -> None:
    img = rng.integers(0, 256, (120, 90, 3)).astype(np.uint8)
    edges = rng.random((300, 200)) < 0.05
    try:
        chromaseg.set_num_threads(1)
        one = (di_zenzo(img), color_canny(img, 200, 600), hough_line(edges)[0])
        chromaseg.set_num_threads(3)
        three = (di_zenzo(img), color_canny(img, 200, 600), hough_line(edges)[0])
    finally:
        chromaseg.set_num_threads(None)
    np.testing.assert_array_equal(one[0][0], three[0][0])
    np.testing.assert_array_equal(one[0][1], three[0][1])
    np.testing.assert_array_equal(one[1], three[1])
    np.testing.assert_array_equal(one[2], three[2])


# ---------------------------------------------------------------- line fits


def _noisy_line(rng, n, theta, rho, sigma, outliers, extent=200.0):
    nx, ny = np.cos(theta), np.sin(theta)
    t = rng.uniform(-extent / 2, extent / 2, n)
    x0, y0 = rho * nx + 250, rho * ny + 250  # keep points positive-ish
    rho_true = x0 * nx + y0 * ny
    x = x0 - ny * t + nx * rng.normal(0, sigma, n)
    y = y0 + nx * t + ny * rng.normal(0, sigma, n)
    k = int(outliers * n)
    x[:k] += rng.uniform(-40, 40, k)
    y[:k] += rng.uniform(-40, 40, k)
    return np.column_stack([y, x]), rho_true


def _line_params(pt, d):
    """(theta, rho) in skimage's convention from a point (row, col) and a direction (drow, dcol)."""
    nx, ny = d[0], -d[1]  # normal (x, y) = (drow, -dcol)
    if nx < 0 or (nx == 0 and ny > 0):
        nx, ny = -nx, -ny
    return np.arctan2(ny, nx), pt[1] * nx + pt[0] * ny


def test_fit_line_l2_equals_line_model_nd(rng) -> None:
    for _ in range(10):
        theta = rng.uniform(-np.pi / 2, np.pi / 2)
        pts, _ = _noisy_line(rng, int(rng.integers(2, 300)), theta, rng.uniform(-50, 50), 1.0, 0.0)
        f = fit_line(pts, loss="l2")
        m = LineModelND.from_estimate(pts)
        assert m
        np.testing.assert_allclose(f.point, m.origin, atol=1e-9)
        assert abs(abs(np.dot(f.direction, m.direction)) - 1) < 1e-12
        assert np.isclose(np.hypot(*f.direction), 1)
        assert f.weights.tolist() == [1.0] * len(pts) and f.n_inliers == len(pts)
        assert -np.pi / 2 <= f.theta < np.pi / 2
        assert np.isclose(f.rho, f.point[1] * np.cos(f.theta) + f.point[0] * np.sin(f.theta))


@pytest.mark.parametrize("loss", ["huber", "tukey"])
@pytest.mark.parametrize("scale", [None, 1.0, 2.5])
def test_fit_line_matches_irls_transcription(rng, loss, scale) -> None:
    for _ in range(6):
        pts, _ = _noisy_line(rng, 400, rng.uniform(-np.pi / 2, np.pi / 2), 10.0, 0.8, 0.2)
        f = fit_line(pts, loss=loss, scale=scale, max_iter=7)
        t, r, w = irls_ref(pts, loss, scale, 7)
        assert abs(f.theta - t) < 1e-9 and abs(f.rho - r) < 1e-7
        np.testing.assert_allclose(f.weights, w, atol=1e-9)


def test_fit_line_against_opencv_huber_and_truth(rng) -> None:
    for _ in range(10):
        theta = rng.uniform(-np.pi / 2, np.pi / 2)
        pts, rho_true = _noisy_line(rng, 2000, theta, rng.uniform(-80, 80), 1.0, 0.15)
        ours = fit_line(pts, loss="huber", scale=1.0, max_iter=30)
        xy = np.ascontiguousarray(pts[:, ::-1], dtype=np.float32)
        vx, vy, x0, y0 = cv2.fitLine(xy, cv2.DIST_HUBER, 0, 0.01, 0.01).ravel()
        t_cv, r_cv = _line_params((y0, x0), (vy, vx))
        assert _angle_close(ours.theta, t_cv, np.deg2rad(0.2))
        # distance of OpenCV's point to our line
        assert abs(x0 * np.cos(ours.theta) + y0 * np.sin(ours.theta) - ours.rho) < 0.1
        # both near the truth; the robust fits beat plain least squares
        assert _angle_close(ours.theta, theta, np.deg2rad(0.3))
        t_true = theta
        for loss in ("huber", "tukey"):
            f = fit_line(pts, loss=loss)
            assert _angle_close(f.theta, t_true, np.deg2rad(0.3))
            sgn = 1.0 if abs(f.theta - t_true) < np.pi / 2 else -1.0
            assert abs(f.rho - sgn * rho_true) < 0.3


def test_fit_line_degenerate_and_bad_input() -> None:
    f = fit_line([[2.0, 3.0], [2.0, 3.0]])
    assert np.isfinite([f.rho, f.theta, f.rms]).all() and f.point == (2.0, 3.0)
    h = fit_line([[4.0, 0.0], [4.0, 9.0]], loss="l2")  # horizontal line, row 4
    assert h.theta == -np.pi / 2 and abs(h.rho + 4) < 1e-12 and h.direction == (0.0, 1.0)
    v = fit_line([[0.0, 7.0], [5.0, 7.0]], loss="l2")  # vertical line, col 7
    assert v.theta == 0.0 and v.rho == 7.0 and v.direction == (1.0, 0.0)
    w = fit_line([[0, 0], [1, 1], [2, 2], [0, 9]], weights=[1, 1, 1, 0], loss="l2")
    assert abs(w.theta + np.pi / 4) < 1e-12
    with pytest.raises(InvalidInputError, match="2 points"):
        fit_line([[0.0, 0.0]])
    with pytest.raises(InvalidInputError, match="points"):
        fit_line(np.zeros((3, 3)))
    with pytest.raises(InvalidInputError, match="finite"):
        fit_line([[0, 0], [1, np.inf]])
    with pytest.raises(InvalidInputError, match="weights"):
        fit_line([[0, 0], [1, 1]], weights=[0, 0])
    with pytest.raises(InvalidInputError, match="weights"):
        fit_line([[0, 0], [1, 1]], weights=[1, -1])
    with pytest.raises(InvalidInputError, match="loss"):
        fit_line([[0, 0], [1, 1]], loss="cauchy")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="scale"):
        fit_line([[0, 0], [1, 1]], scale=0)
    with pytest.raises(InvalidDtypeError):
        fit_line(np.array([["a", "b"], ["c", "d"]]))


def test_refine_line_segment_and_inliers(rng) -> None:
    # A segment of the line through (row 40, col 30) and (row 160, col 110),
    # noise 0.3 px, 30 % scattered points, refined from a rough Hough line.
    p0, p1 = np.array([40.0, 30.0]), np.array([160.0, 110.0])
    t = rng.uniform(0, 1, 500)
    seg = p0 + t[:, None] * (p1 - p0)
    d = (p1 - p0) / np.linalg.norm(p1 - p0)
    nrm = np.array([-d[1], d[0]])
    seg += rng.normal(0, 0.3, 500)[:, None] * nrm
    seg = np.vstack([seg, p0, p1])
    clutter = rng.uniform(0, 200, (200, 2))
    pts = np.vstack([seg, clutter])
    theta_true, rho_true = _line_params(p0, d)
    ln = refine_line(pts, rho_true + 0.6, theta_true + 0.004, epsilon=1.5)
    assert ln is not None
    assert abs(ln.theta - theta_true) < 2e-3 and abs(ln.rho - rho_true) < 0.2
    ends = sorted([ln.start, ln.end])
    assert np.allclose(ends[0], p0, atol=1.0) and np.allclose(ends[1], p1, atol=1.0)
    assert abs(ln.length - np.linalg.norm(p1 - p0)) < 2.0
    assert ln.n_inliers == int(ln.inliers.sum()) and ln.n_inliers >= 495
    # direction convention: start first along direction
    assert np.dot(np.subtract(ln.end, ln.start), ln.fit.direction) >= 0
    assert refine_line(pts, 1e4, 0.3) is None
    with pytest.raises(InvalidInputError, match="epsilon"):
        refine_line(pts, 1.0, 0.3, epsilon=0)


def test_docstring_examples() -> None:
    import doctest

    import chromaseg.edges

    result = doctest.testmod(chromaseg.edges, optionflags=doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.attempted >= 9 and result.failed == 0
