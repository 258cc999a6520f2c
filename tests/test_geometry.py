"""chromaseg.geometry.warp_homography against cv2.warpPerspective (OpenCV 5,
INTER_LINEAR) and an independent numpy computation of the source points."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from chromaseg.errors import InvalidDtypeError, InvalidInputError
from chromaseg.geometry import warp_homography

CV_BORDER = {"constant": cv2.BORDER_CONSTANT, "replicate": cv2.BORDER_REPLICATE}


def cv_warp(img, m, shape, border):
    return cv2.warpPerspective(
        img, np.asarray(m, np.float64), (shape[1], shape[0]), flags=cv2.INTER_LINEAR,
        borderMode=CV_BORDER[border], borderValue=0,
    )


def source_points(m, shape):
    """(u, v) = H^-1 (x, y, 1), dehomogenised, for every destination pixel."""
    mi = np.linalg.inv(np.asarray(m, np.float64))
    ys, xs = np.mgrid[0 : shape[0], 0 : shape[1]].astype(np.float64)
    p = np.einsum("ij,jhw->ihw", mi, np.stack([xs, ys, np.ones_like(xs)]))
    return p[0] / p[2], p[1] / p[2]


def homographies(rng, h, w):
    c = np.array([[1, 0, -w / 2], [0, 1, -h / 2], [0, 0, 1]])
    ci = np.linalg.inv(c)
    th = rng.uniform(-0.6, 0.6)
    rot = np.array([[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1]])
    persp = np.array(
        [[rng.uniform(0.8, 1.2), rng.uniform(-0.2, 0.2), rng.uniform(-5, 5)],
         [rng.uniform(-0.2, 0.2), rng.uniform(0.8, 1.2), rng.uniform(-5, 5)],
         [rng.uniform(-2e-3, 2e-3), rng.uniform(-2e-3, 2e-3), 1.0]]
    )
    return {
        "translation": np.array([[1, 0, rng.uniform(-8, 8)], [0, 1, rng.uniform(-8, 8)], [0, 0, 1]]),
        "rotation": ci @ rot @ c,
        "zoom": ci @ np.diag([1.7, 1.7, 1.0]) @ c,
        "shrink": ci @ np.diag([0.45, 0.6, 1.0]) @ c,
        "perspective": ci @ persp @ c,
    }


@pytest.mark.parametrize("border", ["constant", "replicate"])
@pytest.mark.parametrize("channels", [0, 1, 3, 4])
def test_u8_matches_cv2(rng, border, channels) -> None:
    total = same = 0
    for _ in range(3):
        h, w = (int(v) for v in rng.integers(20, 90, 2))
        shape = (h, w) if channels == 0 else (h, w, channels)
        img = rng.integers(0, 256, shape).astype(np.uint8)
        for name, m in homographies(rng, h, w).items():
            out_shape = (int(rng.integers(10, 100)), int(rng.integers(10, 100)))
            got = warp_homography(img, m, output_shape=out_shape, border=border)
            ref = cv_warp(img, m, out_shape, border)
            if channels == 1:
                ref = ref[:, :, None]
            assert got.shape == ref.shape and got.dtype == np.uint8
            d = np.abs(got.astype(int) - ref.astype(int))
            assert d.max() <= 1, name
            total += d.size
            same += int(np.sum(d == 0))
    assert same / total > 0.995  # near-ties round differently (f64 coordinates here)


@pytest.mark.parametrize("border", ["constant", "replicate"])
def test_u8_vga_rgb_matches_cv2(rng, border) -> None:
    img = rng.integers(0, 256, (480, 640, 3)).astype(np.uint8)
    for name, m in homographies(rng, 480, 640).items():
        got = warp_homography(img, m, border=border)
        ref = cv_warp(img, m, (480, 640), border)
        d = np.abs(got.astype(int) - ref.astype(int))
        assert d.max() <= 1, name
        assert np.mean(d == 0) > 0.999, name


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("border", ["constant", "replicate"])
def test_float_matches_cv2(rng, dtype, border) -> None:
    img = rng.uniform(0, 1, (45, 61, 3)).astype(dtype)
    for name, m in homographies(rng, 45, 61).items():
        got = warp_homography(img, m, output_shape=(50, 40), border=border)
        assert got.dtype == dtype
        ref = cv_warp(img.astype(np.float32), m, (50, 40), border)
        np.testing.assert_allclose(got, ref, rtol=0, atol=2e-5, err_msg=name)


def test_float64_matches_numpy_bilinear(rng) -> None:
    # An independent float64 transcription (constant border, value 0).
    img = rng.uniform(0, 1, (23, 31))
    m = homographies(rng, 23, 31)["perspective"]
    u, v = source_points(m, (27, 29))
    x0, y0 = np.floor(u).astype(int), np.floor(v).astype(int)
    fx, fy = u - x0, v - y0

    def tap(yy, xx):
        ok = (yy >= 0) & (yy < 23) & (xx >= 0) & (xx < 31)
        return np.where(ok, img[np.clip(yy, 0, 22), np.clip(xx, 0, 30)], 0.0)

    ref = (1 - fy) * ((1 - fx) * tap(y0, x0) + fx * tap(y0, x0 + 1)) + fy * (
        (1 - fx) * tap(y0 + 1, x0) + fx * tap(y0 + 1, x0 + 1)
    )
    got = warp_homography(img, m, output_shape=(27, 29))
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32, np.float64])
def test_identity_is_exact(rng, dtype) -> None:
    img = (rng.uniform(0, 1, (17, 23, 3)) * (255 if dtype == np.uint8 else 65535 if dtype == np.uint16 else 1)).astype(dtype)
    for border in ("constant", "replicate"):
        out, valid = warp_homography(img, np.eye(3) * 2.5, border=border, return_valid=True)
        assert out.dtype == dtype
        np.testing.assert_array_equal(out, img)
        assert valid.all()
    # A larger canvas: the image in the top-left corner, zeros elsewhere.
    out, valid = warp_homography(img, np.eye(3), output_shape=(20, 30), return_valid=True)
    np.testing.assert_array_equal(out[:17, :23], img)
    assert not out[17:].any() and not out[:, 23:].any()
    assert valid[:17, :23].all() and not valid[17:].any() and not valid[:, 23:].any()


def test_integer_translation_is_a_shift(rng) -> None:
    img = rng.integers(0, 256, (30, 40, 3)).astype(np.uint8)
    out = warp_homography(img, [[1, 0, 5], [0, 1, -3], [0, 0, 1]])
    np.testing.assert_array_equal(out[:27, 5:], img[3:, :35])
    assert not out[27:].any() and not out[:, :5].any()
    rep = warp_homography(img, [[1, 0, 5], [0, 1, -3], [0, 0, 1]], border="replicate")
    np.testing.assert_array_equal(rep[:27, :5], np.repeat(img[3:, :1], 5, axis=1))


def test_valid_mask(rng) -> None:
    img = rng.integers(0, 256, (40, 50, 3)).astype(np.uint8)
    for m in homographies(rng, 40, 50).values():
        out_c, valid = warp_homography(img, m, output_shape=(45, 55), return_valid=True)
        out_r, valid_r = warp_homography(img, m, output_shape=(45, 55), border="replicate", return_valid=True)
        u, v = source_points(m, (45, 55))
        ref = (u >= 0) & (u <= 49) & (v >= 0) & (v <= 39)
        near = (np.abs(u) < 1e-9) | (np.abs(u - 49) < 1e-9) | (np.abs(v) < 1e-9) | (np.abs(v - 39) < 1e-9)
        np.testing.assert_array_equal(valid[~near], ref[~near])
        np.testing.assert_array_equal(valid, valid_r)
        # Where valid, the border rule does not matter.
        np.testing.assert_array_equal(out_c[valid], out_r[valid])
        np.testing.assert_array_equal(out_c, warp_homography(img, m, output_shape=(45, 55)))


def test_degenerate_images(rng) -> None:
    one = np.array([[7]], np.uint8)
    np.testing.assert_array_equal(warp_homography(one, np.eye(3)), one)
    np.testing.assert_array_equal(warp_homography(one, [[1, 0, 0.5], [0, 1, 0], [0, 0, 1]], border="replicate"), one)
    half = [[1, 0, 0.5], [0, 1, 0], [0, 0, 1]]  # samples x = -0.5: half border, half pixel
    assert warp_homography(one, half)[0, 0] == cv_warp(one, half, (1, 1), "constant")[0, 0] == 4  # 3.5, to even
    row = rng.integers(0, 256, (1, 20)).astype(np.uint8)
    m = [[1, 0, 0.25], [0, 1, 0], [0, 0, 1]]
    for border in ("constant", "replicate"):
        got = warp_homography(row, m, border=border)
        np.testing.assert_array_equal(got, cv_warp(row, m, (1, 20), border))
    const = np.full((20, 20, 3), 0.3, np.float32)
    rot = homographies(rng, 20, 20)["rotation"]
    out, valid = warp_homography(const, rot, return_valid=True, border="replicate")
    np.testing.assert_allclose(out, 0.3, atol=1e-6)
    assert np.isfinite(warp_homography(const, rot)).all()
    # A homography sending part of the plane to infinity: finite output.
    far = [[1, 0, 0], [0, 1, 0], [0.05, 0, 1]]
    out = warp_homography(const, far, output_shape=(30, 60))
    assert np.isfinite(out).all()


def test_layouts(rng) -> None:
    img = rng.integers(0, 256, (30, 20, 3)).astype(np.uint8)
    m = homographies(rng, 30, 20)["perspective"]
    ref = warp_homography(img, m)
    np.testing.assert_array_equal(warp_homography(np.asfortranarray(img), m), ref)
    np.testing.assert_array_equal(warp_homography(img[:, :, 0], m), ref[:, :, 0])
    np.testing.assert_array_equal(warp_homography(img.astype(float).tolist(), m), warp_homography(img.astype(float), m))
    np.testing.assert_array_equal(warp_homography(img.astype(np.float16), m).dtype, np.float32)
    wide = rng.uniform(0, 1, (10, 12, 7))  # any channel count
    out = warp_homography(wide, m, output_shape=(9, 8))
    for k in range(7):
        np.testing.assert_array_equal(out[:, :, k], warp_homography(wide[:, :, k], m, output_shape=(9, 8)))


def test_threads_identical(rng) -> None:
    import chromaseg

    img = rng.integers(0, 256, (301, 257, 3)).astype(np.uint8)
    m = homographies(rng, 301, 257)["perspective"]
    outs = []
    try:
        for n in (1, 2, 3, 7):
            chromaseg.set_num_threads(n)
            outs.append(warp_homography(img, m, output_shape=(290, 270), border="replicate", return_valid=True))
    finally:
        chromaseg.set_num_threads(None)
    for o, v in outs[1:]:
        np.testing.assert_array_equal(o, outs[0][0])
        np.testing.assert_array_equal(v, outs[0][1])


def test_bad_input(rng) -> None:
    img = rng.integers(0, 256, (10, 10)).astype(np.uint8)
    with pytest.raises(InvalidInputError, match="singular"):
        warp_homography(img, np.zeros((3, 3)))
    with pytest.raises(InvalidInputError, match="singular"):
        warp_homography(img, [[1, 2, 0], [2, 4, 0], [0, 0, 1]])
    with pytest.raises(InvalidInputError, match="matrix"):
        warp_homography(img, np.eye(2))
    with pytest.raises(InvalidInputError, match="matrix"):
        warp_homography(img, [[1, 0, np.nan], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(InvalidInputError, match="matrix"):
        warp_homography(img, [["a", 0, 0], [0, 1, 0], [0, 0, 1]])
    f = img / 255.0
    f[2, 2] = np.inf
    with pytest.raises(InvalidInputError, match="finite"):
        warp_homography(f, np.eye(3))
    with pytest.raises(InvalidDtypeError):
        warp_homography(img > 3, np.eye(3))
    with pytest.raises(InvalidDtypeError):
        warp_homography(img.astype(np.int32), np.eye(3))
    with pytest.raises(InvalidInputError, match="image"):
        warp_homography(np.zeros((0, 5), np.uint8), np.eye(3))
    with pytest.raises(InvalidInputError, match="image"):
        warp_homography(np.zeros((3, 3, 3, 3), np.uint8), np.eye(3))
    for bad in [(0, 5), (5,), (5, -1), (2.5, 3), "ab", (True, 3)]:
        with pytest.raises(InvalidInputError, match="output_shape"):
            warp_homography(img, np.eye(3), output_shape=bad)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="border"):
        warp_homography(img, np.eye(3), border="reflect")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="return_valid"):
        warp_homography(img, np.eye(3), return_valid=1)


def test_docstring_examples() -> None:
    import doctest

    import chromaseg.geometry

    result = doctest.testmod(chromaseg.geometry, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
