"""Otsu, separability and recursive Otsu against scikit-image."""

from __future__ import annotations

import numpy as np
import pytest
from skimage.filters import threshold_multiotsu, threshold_otsu

from chromaseg import InvalidDtypeError, InvalidInputError
from chromaseg.threshold import (
    histogram,
    otsu_threshold,
    recursive_otsu,
    separability,
    smooth_histogram,
)


def _modes(rng: np.random.Generator, centres: list[int], n: int = 4000) -> np.ndarray:
    parts = [rng.normal(c, 9, n) for c in centres]
    return np.clip(np.concatenate(parts), 0, 255).astype(np.uint8).reshape(len(centres) * 40, -1)


@pytest.mark.parametrize("seed", range(12))
def test_otsu_matches_skimage(seed: int) -> None:
    rng = np.random.default_rng(seed)
    img = _modes(rng, sorted(rng.integers(10, 245, rng.integers(2, 5)).tolist()))
    assert otsu_threshold(histogram(img)) == threshold_otsu(img)


def test_otsu_on_random_uniform_images_matches_skimage(rng: np.random.Generator) -> None:
    for _ in range(20):
        img = rng.integers(0, rng.integers(3, 256), size=(31, 17)).astype(np.uint8)
        if img.min() == img.max():
            continue
        assert otsu_threshold(histogram(img)) == threshold_otsu(img)


@pytest.mark.parametrize("seed", range(10))
def test_recursive_otsu_is_repeated_threshold_otsu(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    img = _modes(rng, [30, 80, 140, 210])
    res = recursive_otsu(histogram(img), 3)
    kept = img.ravel()
    expected = []
    for _ in range(3):
        if np.unique(kept).size < 2:
            break
        t = threshold_otsu(kept)
        expected.append(int(t))
        kept = kept[kept <= t]
    assert list(res.thresholds) == expected
    assert res.thresholds == tuple(sorted(res.thresholds, reverse=True))
    assert len(res.etas) == len(res.thresholds)
    assert all(0.0 < e <= 1.0 for e in res.etas)


def test_recursive_differs_from_multiotsu_as_the_sheet_says() -> None:
    h = np.zeros(256)
    rng = np.random.default_rng(5)
    vals = np.concatenate([rng.normal(m, 8, 3000) for m in (50, 120, 200)])
    img = np.clip(vals, 0, 255).astype(np.uint8).reshape(90, 100)
    h = histogram(img)
    first = recursive_otsu(h, 1).thresholds[0]
    assert first == threshold_multiotsu(img, classes=2)[0]
    assert recursive_otsu(h, 2).thresholds != tuple(threshold_multiotsu(img, classes=3)[::-1])


def test_bright_recursion_mirrors_dark() -> None:
    # every level occupied, so sigma_B has no flat stretches and ties cannot flip sides
    rng = np.random.default_rng(9)
    levels = np.arange(256)
    h = sum(w * np.exp(-0.5 * ((levels - c) / 12.0) ** 2) for c, w in [(40, 50), (120, 40), (200, 30)]) + 0.01
    h = h + rng.random(256) * 1e-3
    dark = recursive_otsu(h, 3, keep="dark")
    bright = recursive_otsu(h[::-1], 3, keep="bright")
    assert [255 - t - 1 for t in bright.thresholds] == list(dark.thresholds)
    np.testing.assert_allclose(bright.etas, dark.etas)


def test_eta_matches_definition(rng: np.random.Generator) -> None:
    h = rng.integers(0, 50, 64).astype(float)
    eta = separability(h)
    p = h / h.sum()
    i = np.arange(64)
    mt = (i * p).sum()
    vt = ((i - mt) ** 2 * p).sum()
    for t in (3, 20, 40, 60):
        w0 = p[: t + 1].sum()
        m0 = (i[: t + 1] * p[: t + 1]).sum()
        sb = (mt * w0 - m0) ** 2 / (w0 * (1 - w0))
        assert eta[t] == pytest.approx(sb / vt)
    assert np.argmax(eta) == otsu_threshold(h)


def test_stopping_rules() -> None:
    h = np.zeros(256)
    h[[10, 12, 200]] = [100, 100, 1000]
    assert recursive_otsu(h, 5).stop == "levels"
    assert recursive_otsu(h, 5).thresholds[0] == 12
    # the second split (10 | 12) is perfectly separable: eta = 1
    r = recursive_otsu(h, 5, eta_min=0.999)
    assert r.thresholds == (12, 10) and r.stop == "levels"
    h2 = h.copy()
    h2[11] = 5
    r2 = recursive_otsu(h2, 5, eta_min=0.99)
    assert r2.stop == "eta" and r2.thresholds == (12,)
    r3 = recursive_otsu(h, 5, min_pixels=0.5)
    assert r3.thresholds == (12,) and r3.stop == "min_pixels"
    assert recursive_otsu(h, 1).stop == "iterations"
    assert recursive_otsu(np.zeros(8), 3).stop == "empty"
    single = np.zeros(8)
    single[3] = 7
    assert recursive_otsu(single, 3).thresholds == ()
    assert otsu_threshold(single) == 3


def test_histogram_and_mask(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (20, 30)).astype(np.uint8)
    mask = rng.random((20, 30)) < 0.3
    np.testing.assert_array_equal(histogram(img, mask), np.bincount(img[mask], minlength=256))
    with pytest.raises(InvalidDtypeError):
        histogram(img.astype(np.float32))
    with pytest.raises(InvalidInputError, match="mask"):
        histogram(img, mask[:5])
    with pytest.raises(InvalidInputError, match="n_bins"):
        histogram(img, n_bins=16)


def test_smoothing_matches_scipy(rng: np.random.Generator) -> None:
    from scipy.ndimage import gaussian_filter1d

    h = rng.integers(0, 100, 256).astype(float)
    np.testing.assert_allclose(smooth_histogram(h, 2.0), gaussian_filter1d(h, 2.0, mode="constant"), atol=1e-9)
    assert smooth_histogram([1.0, 2.0], 0).tolist() == [1.0, 2.0]


@pytest.mark.parametrize("bad", [[], [[1, 2]], [1, -1], [np.nan, 1]])
def test_bad_histograms(bad: object) -> None:
    with pytest.raises(InvalidInputError):
        otsu_threshold(bad)
    with pytest.raises(InvalidInputError):
        recursive_otsu(bad)
