"""Binary erosion / dilation and the boundary band.

Oracles: ``cv2.erode`` / ``cv2.dilate`` with OpenCV's default border (the
rule chromaseg matches: outside pixels never change the result) and
``skimage.morphology.binary_erosion`` / ``binary_dilation`` (``mode="ignore"``,
the same rule), with the footprints built independently here.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import skimage.morphology

import chromaseg
from chromaseg.filters import binary_dilation, binary_erosion, boundary_band

SHAPES = [(1, 1), (1, 70), (70, 1), (13, 64), (29, 130), (40, 63), (7, 200)]


def kernel(shape: str, r: int) -> np.ndarray:
    if shape == "square":
        return np.ones((2 * r + 1, 2 * r + 1), np.uint8)
    if shape == "cross":
        return cv2.getStructuringElement(cv2.MORPH_CROSS, (2 * r + 1, 2 * r + 1))
    return skimage.morphology.disk(r).astype(np.uint8)


def _masks(rng):
    for s in SHAPES:
        for p in (0.0, 0.5, 0.8, 0.97, 1.0):
            yield rng.random(s) < p


@pytest.mark.parametrize("shape", ["square", "cross", "disk"])
@pytest.mark.parametrize("r", [1, 2, 3, 6, 11])
@pytest.mark.parametrize("iterations", [1, 2, 3])
def test_equals_opencv(rng, shape, r, iterations):
    k = kernel(shape, r)
    for m in _masks(rng):
        u8 = m.view(np.uint8)
        e = binary_erosion(m, r, shape=shape, iterations=iterations)
        d = binary_dilation(m, r, shape=shape, iterations=iterations)
        assert e.dtype == np.bool_ and e.shape == m.shape
        np.testing.assert_array_equal(e, cv2.erode(u8, k, iterations=iterations).astype(bool))
        np.testing.assert_array_equal(d, cv2.dilate(u8, k, iterations=iterations).astype(bool))


@pytest.mark.parametrize("shape", ["square", "cross", "disk"])
@pytest.mark.parametrize("r", [1, 2, 5])
def test_equals_skimage(rng, shape, r):
    fp = kernel(shape, r).astype(bool)
    for m in _masks(rng):
        want_e = skimage.morphology.erosion(m, fp, mode="ignore")
        want_d = skimage.morphology.dilation(m, fp, mode="ignore")
        np.testing.assert_array_equal(binary_erosion(m, r, shape=shape), want_e)
        np.testing.assert_array_equal(binary_dilation(m, r, shape=shape), want_d)


def test_radius_zero_huge_radius_and_border_rule(rng):
    m = rng.random((9, 11)) < 0.6
    np.testing.assert_array_equal(binary_erosion(m, 0), m)
    np.testing.assert_array_equal(binary_dilation(m, 0, shape="disk"), m)
    full = np.ones((5, 6), bool)
    np.testing.assert_array_equal(binary_erosion(full, 4, iterations=3), full)
    assert not binary_dilation(np.zeros((5, 6), bool), 3).any()
    one = np.zeros((5, 6), bool)
    one[2, 3] = True
    assert binary_dilation(one, 1000, shape="disk").all()
    # A huge cross reaches the whole row and column of the one False pixel.
    yy, xx = np.mgrid[:5, :6]
    np.testing.assert_array_equal(binary_erosion(~one, 1000, shape="cross"), (yy != 2) & (xx != 3))


def test_square_radius_equals_iterations(rng):
    m = rng.random((60, 90)) < 0.7
    np.testing.assert_array_equal(binary_erosion(m, 2), binary_erosion(m, 1, iterations=2))
    np.testing.assert_array_equal(binary_dilation(m, 3), binary_dilation(m, 1, iterations=3))


@pytest.mark.parametrize("shape", ["square", "cross", "disk"])
def test_boundary_band(rng, shape):
    yy, xx = np.mgrid[:60, :80]
    blob = ((yy - 30) ** 2 + (xx - 10) ** 2) < 400
    for m in [blob, rng.random((31, 45)) < 0.7]:
        u8 = m.view(np.uint8)
        for inner, outer in [(2, 2), (0, 3), (1, 0), (4, 1)]:
            want = cv2.dilate(u8, kernel(shape, outer)).astype(bool) & ~cv2.erode(u8, kernel(shape, inner)).astype(bool)
            np.testing.assert_array_equal(boundary_band(m, inner, outer, shape=shape), want)
    # The image border is not a region boundary.
    assert not boundary_band(np.ones((8, 8), bool)).any()


def test_integer_and_strided_masks(rng):
    m = (rng.random((20, 30)) < 0.5).astype(np.uint8) * 255
    np.testing.assert_array_equal(binary_erosion(m), cv2.erode(m, np.ones((3, 3), np.uint8)).astype(bool))
    s = (rng.random((40, 60)) < 0.5)[::2, ::3]
    np.testing.assert_array_equal(binary_dilation(s), cv2.dilate(s.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool))


def test_bad_inputs():
    m = np.ones((4, 4), bool)
    with pytest.raises(chromaseg.InvalidInputError, match="radius"):
        binary_erosion(m, -1)
    with pytest.raises(chromaseg.InvalidInputError, match="iterations"):
        binary_dilation(m, iterations=0)
    with pytest.raises(chromaseg.InvalidInputError, match="shape"):
        binary_erosion(m, shape="diamond")  # type: ignore[arg-type]
    with pytest.raises(chromaseg.InvalidInputError, match="mask"):
        binary_erosion(np.ones((2, 2, 2), bool))
    with pytest.raises(chromaseg.InvalidInputError, match="empty"):
        binary_dilation(np.ones((0, 4), bool))
    with pytest.raises(chromaseg.InvalidDtypeError, match="mask"):
        binary_erosion(np.array([["x"]]))
    with pytest.raises(chromaseg.InvalidInputError, match="inner"):
        boundary_band(m, inner=-2)
