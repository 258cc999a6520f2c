"""Fusion kernels: Gaussian blur, spatial activity and median filter,
against scipy.ndimage, an FFT transcription of the activity (algorithm
sheet H.1) and cv2.medianBlur."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import scipy.ndimage as ndi

from chromaseg import _core
from chromaseg.errors import InvalidDtypeError, InvalidInputError
from chromaseg.filters import gaussian_blur, median_filter

RNG = np.random.default_rng(20261213)
SIZES = [(1, 1), (1, 9), (9, 1), (2, 3), (7, 5), (16, 16), (31, 47), (120, 161)]


def _rand(shape: tuple[int, ...]) -> np.ndarray:
    return RNG.random(shape).astype(np.float32)


# ------------------------------------------------------------------ blur


@pytest.mark.parametrize("shape", SIZES)
@pytest.mark.parametrize("sigma", [0.5, 1.0, 1.7, 3.1623, 6.0])
def test_blur_matches_scipy_reflect(shape: tuple[int, int], sigma: float) -> None:
    x = _rand(shape)
    want = ndi.gaussian_filter(x.astype(np.float64), sigma, mode="reflect", truncate=4.0)
    got = gaussian_blur(x, sigma)
    assert got.dtype == np.float32 and got.shape == shape
    np.testing.assert_allclose(got, want, rtol=0, atol=2e-6)


@pytest.mark.parametrize("truncate", [1.0, 2.3, 4.0])
def test_blur_truncate_and_large_sigma(truncate: float) -> None:
    # Radius far beyond the image: scipy's reflection repeats.
    x = _rand((5, 4))
    for sigma in (2.0, 9.0):
        want = ndi.gaussian_filter(x.astype(np.float64), sigma, mode="reflect", truncate=truncate)
        np.testing.assert_allclose(gaussian_blur(x, sigma, truncate=truncate), want, atol=2e-6)


def test_blur_colour_and_channel_axis() -> None:
    x = _rand((23, 19, 3))
    want = ndi.gaussian_filter(x.astype(np.float64), (2.0, 2.0, 0), mode="reflect")
    np.testing.assert_allclose(gaussian_blur(x, 2.0, channel_axis=-1), want, atol=2e-6)
    first = np.moveaxis(x, -1, 0).copy()
    got = gaussian_blur(first, 2.0, channel_axis=0)
    np.testing.assert_allclose(np.moveaxis(got, 0, -1), want, atol=2e-6)
    # uint8 input is blurred as raw values, float32 out.
    u = (x * 255).astype(np.uint8)
    want_u = ndi.gaussian_filter(u.astype(np.float64), (1.0, 1.0, 0), mode="reflect")
    got_u = gaussian_blur(u, 1.0, channel_axis=-1)
    assert got_u.dtype == np.float32
    np.testing.assert_allclose(got_u, want_u, atol=5e-4)


def test_blur_sigma_zero_copies_and_constant_stays() -> None:
    x = _rand((6, 7))
    np.testing.assert_array_equal(gaussian_blur(x, 0.0), x)
    c = np.full((9, 4), 0.3, np.float32)
    np.testing.assert_allclose(gaussian_blur(c, 2.5), c, atol=1e-6)


def test_blur_bad_input() -> None:
    x = _rand((4, 4))
    with pytest.raises(InvalidInputError, match="sigma"):
        gaussian_blur(x, -1.0)
    with pytest.raises(InvalidInputError, match="sigma"):
        gaussian_blur(x, float("nan"))
    with pytest.raises(InvalidInputError, match="truncate"):
        gaussian_blur(x, 1.0, truncate=0.0)
    with pytest.raises(InvalidInputError, match="channel_axis"):
        gaussian_blur(_rand((4, 4, 3)), 1.0)
    y = x.copy()
    y[1, 1] = np.inf
    with pytest.raises(InvalidInputError, match="finite"):
        gaussian_blur(y, 1.0)
    with pytest.raises(InvalidInputError, match="empty"):
        gaussian_blur(np.zeros((0, 3), np.float32), 1.0)
    with pytest.raises(InvalidDtypeError):
        gaussian_blur(np.zeros((3, 3), bool), 1.0)


# -------------------------------------------------------------- activity


def _activity_blur_ref(f: np.ndarray, n: float) -> np.ndarray:
    """(G_σ * f − f) / 2π with scipy's reflect blur, σ = √(2N), in float64."""
    return (ndi.gaussian_filter(f, np.sqrt(2 * n), mode="reflect", truncate=4.0) - f) / (2 * np.pi)


def _activity_fft_ref(f: np.ndarray, n: float) -> np.ndarray:
    """Algorithm sheet H.1: mirror-pad to 2H × 2W, multiply the spectrum by
    exp(−N(u² + v²)) − 1 with angular frequencies 2π·fftfreq, crop, / 2π."""
    h, w = f.shape
    p = np.pad(f, ((0, h), (0, w)), mode="symmetric")
    u = 2 * np.pi * np.fft.fftfreq(2 * w)
    v = 2 * np.pi * np.fft.fftfreq(2 * h)
    mult = np.exp(-n * (v[:, None] ** 2 + u[None, :] ** 2)) - 1
    return np.real(np.fft.ifft2(np.fft.fft2(p) * mult))[:h, :w] / (2 * np.pi)


@pytest.mark.parametrize("shape", [(1, 1), (1, 12), (12, 1), (17, 23), (64, 80)])
@pytest.mark.parametrize("n", [0.5, 1.0, 5.0, 10.0])
def test_activity_matches_blur_transcription(shape: tuple[int, int], n: float) -> None:
    img = RNG.integers(0, 256, shape, dtype=np.uint8)
    f = img.astype(np.float64) / 255
    want = _activity_blur_ref(f, n)
    got_u8 = _core.activity_spatial(img, n, 1 / 255, 4.0)
    assert got_u8.dtype == np.float32 and got_u8.shape == shape
    np.testing.assert_allclose(got_u8, want, atol=1e-6)
    got_f32 = _core.activity_spatial(f.astype(np.float32), n, 1.0, 4.0)
    np.testing.assert_allclose(got_f32, want, atol=1e-6)


@pytest.mark.parametrize("n", [1.0, 5.0, 10.0])
def test_activity_agrees_with_the_fft_definition(n: float) -> None:
    # A smooth scene with edges and noise, 0-255.
    y, x = np.mgrid[0:96, 0:128]
    img = 60 + 80 * np.sin(x / 9.0) * np.cos(y / 13.0) + 90 * ((x - 70) ** 2 + (y - 40) ** 2 < 400)
    img = np.clip(img + RNG.normal(0, 6, img.shape), 0, 255).astype(np.uint8)
    f = img.astype(np.float64) / 255
    got = _core.activity_spatial(img, n, 1 / 255, 4.0).astype(np.float64)
    want = _activity_fft_ref(f, n)
    # The sampled, truncated Gaussian vs the exact heat kernel exp(−Nω²):
    # the worst pixel differs by < 5e-4 of max|a| (measured 7e-6, 4e-5 and
    # 9e-5 for N = 1, 5, 10), and the maps correlate > 0.99999.
    scale = np.abs(want).max()
    assert np.abs(got - want).max() < 5e-4 * scale
    assert np.corrcoef(got.ravel(), want.ravel())[0, 1] > 0.99999


def test_activity_sign_and_zero_time() -> None:
    img = np.zeros((15, 15), np.uint8)
    img[7, 7] = 255
    a = _core.activity_spatial(img, 5.0, 1 / 255, 4.0)
    assert a[7, 7] < 0 and a[0, 0] >= 0 and a[7, 9] > 0  # bright detail loses mass
    np.testing.assert_array_equal(_core.activity_spatial(img, 0.0, 1 / 255, 4.0), 0)
    const = np.full((8, 9), 77, np.uint8)
    np.testing.assert_allclose(_core.activity_spatial(const, 5.0, 1 / 255, 4.0), 0, atol=1e-7)


def test_activity_bad_input() -> None:
    img = np.zeros((4, 4), np.uint8)
    with pytest.raises(InvalidInputError, match="n"):
        _core.activity_spatial(img, -1.0, 1.0, 4.0)
    with pytest.raises(InvalidInputError, match="scale"):
        _core.activity_spatial(img, 1.0, float("inf"), 4.0)
    with pytest.raises(InvalidInputError, match="image"):
        _core.activity_spatial(np.zeros((4, 4, 3), np.uint8), 1.0, 1.0, 4.0)
    with pytest.raises(InvalidInputError, match="empty"):
        _core.activity_spatial(np.zeros((0, 4), np.uint8), 1.0, 1.0, 4.0)


# ---------------------------------------------------------------- median


@pytest.mark.parametrize("shape", SIZES + [(1, 40), (40, 1), (13, 8), (9, 200)])
@pytest.mark.parametrize("size", [1, 3, 5, 7, 9])
def test_median_matches_scipy_nearest_exactly(shape: tuple[int, int], size: int) -> None:
    x = _rand(shape)
    want = ndi.median_filter(x, size, mode="nearest")
    got = median_filter(x, size)
    assert got.dtype == np.float32
    np.testing.assert_array_equal(got, want)
    # Many ties (quantised values) and negative numbers.
    q = (np.round(x * 6) - 3).astype(np.float32)
    np.testing.assert_array_equal(median_filter(q, size), ndi.median_filter(q, size, mode="nearest"))


@pytest.mark.parametrize("width", [1, 2, 5, 7, 8, 9, 15, 16, 17, 23, 31, 32, 33, 47, 640])
def test_median5_every_vector_tail_matches_scipy(width: int) -> None:
    # 5 x 5 runs on 8-column (AVX2) or scalar blocks with an overlapping last
    # block: every width class against scipy, with heavy ties.
    x = _rand((7, width))
    np.testing.assert_array_equal(median_filter(x, 5), ndi.median_filter(x, 5, mode="nearest"))
    q = (np.round(x * 4) - 2).astype(np.float32)
    np.testing.assert_array_equal(median_filter(q, 5), ndi.median_filter(q, 5, mode="nearest"))


@pytest.mark.parametrize("size", [11, 15])
def test_median_large_windows(size: int) -> None:
    x = _rand((23, 37))
    np.testing.assert_array_equal(median_filter(x, size), ndi.median_filter(x, size, mode="nearest"))


@pytest.mark.parametrize("size", [3, 5])
@pytest.mark.parametrize("shape", [(1, 1), (3, 3), (8, 8), (37, 61), (120, 161)])
def test_median_matches_cv2_median_blur(size: int, shape: tuple[int, int]) -> None:
    # cv2.medianBlur on float32 (ksize 3 and 5 only) replicates the border.
    x = _rand(shape)
    np.testing.assert_array_equal(median_filter(x, size), cv2.medianBlur(x, size))


def test_median_dtypes() -> None:
    u = RNG.integers(0, 256, (17, 19), dtype=np.uint8)
    got = median_filter(u, 5)
    assert got.dtype == np.uint8
    np.testing.assert_array_equal(got, ndi.median_filter(u, 5, mode="nearest"))
    u16 = RNG.integers(0, 65536, (17, 19), dtype=np.uint16)
    np.testing.assert_array_equal(median_filter(u16, 3), ndi.median_filter(u16, 3, mode="nearest"))
    d = RNG.random((9, 9))
    assert median_filter(d, 3).dtype == np.float32
    c = np.full((5, 6), 2.5, np.float32)
    np.testing.assert_array_equal(median_filter(c, 5), c)


def test_median_bad_input() -> None:
    x = _rand((5, 5))
    for size in (0, 2, 4, -3):
        with pytest.raises(InvalidInputError, match="size"):
            median_filter(x, size)
    with pytest.raises(InvalidInputError, match="size"):
        _core.median_filter_f32(x, 4)
    y = x.copy()
    y[2, 2] = np.nan
    with pytest.raises(InvalidInputError, match="finite"):
        median_filter(y, 3)
    with pytest.raises(InvalidInputError):
        median_filter(_rand((5, 5, 3)), 3)
    with pytest.raises(InvalidInputError):
        median_filter(np.zeros((0, 5), np.float32), 3)
    with pytest.raises(InvalidDtypeError):
        median_filter(np.array([["a", "b"]]), 3)
