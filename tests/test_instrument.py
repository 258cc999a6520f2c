"""The grey-region instrument pipeline: stages against numpy references,
the assembled pipeline on synthetic frames, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

import chromaseg
from chromaseg import InvalidDtypeError, InvalidInputError, instrument
from chromaseg.color import high_intensity_mask
from chromaseg.instrument import (
    DEFAULT,
    PAPER,
    border_ratios,
    deinterlace,
    field_of_view,
    grey_maps,
    segment,
)


def _purity_u8_reference(img: np.ndarray) -> np.ndarray:
    """255 (max - min) / max rounded half up, exactly (integers)."""
    f = img.astype(np.int64)
    mx = f.max(axis=2)
    mn = f.min(axis=2)
    out = np.zeros(mx.shape, np.int64)
    nz = mx > 0
    out[nz] = (510 * (mx[nz] - mn[nz]) + mx[nz]) // (2 * mx[nz])
    return out.astype(np.uint8)


def _scene_chroma_reference(img: np.ndarray, valid: np.ndarray, scale: float) -> tuple[np.ndarray, tuple[float, float]]:
    f = img.astype(np.float64) * (255.0 / scale)
    c1 = f[..., 0] - 0.5 * (f[..., 1] + f[..., 2])
    c2 = math.sqrt(3) / 2 * (f[..., 1] - f[..., 2])
    m = np.array([c1[valid].mean(), c2[valid].mean()]) if valid.any() else np.zeros(2)
    n = np.hypot(*m)
    u = m / n if n >= 1 else np.array([1.0, 0.0])
    v = np.clip((c1 * u[0] + c2 * u[1]) * 255 / 128, 0, 255)
    return np.floor(v + 0.5).astype(np.uint8), (float(u[0]), float(u[1]))


def test_purity_feature_is_exact(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (37, 53, 3)).astype(np.uint8)
    img[0, :5] = 0
    np.testing.assert_array_equal(grey_maps(img).feature, _purity_u8_reference(img))


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32, np.float64])
def test_scene_chroma_matches_reference(rng: np.random.Generator, dtype: type) -> None:
    base = rng.integers(0, 256, (29, 41, 3))
    base[..., 0] = np.maximum(base[..., 0], 120)  # a reddish scene
    if dtype == np.uint8:
        img, scale = base.astype(np.uint8), 255.0
    elif dtype == np.uint16:
        img, scale = (base * 257).astype(np.uint16), 65535.0
    else:
        img, scale = (base / 255.0).astype(dtype), 1.0
    m = grey_maps(img, "scene_chroma", dark_level=0.05)
    f = base.astype(np.float64)
    valid = ~((f.sum(axis=2) > np.floor(3 * 0.9 * 255)) | (f.max(axis=2) < 0.05 * 255))
    want, u = _scene_chroma_reference(img, valid, scale)
    assert m.direction == pytest.approx(u, abs=1e-9)
    diff = np.abs(m.feature.astype(int) - want.astype(int))
    assert diff.max() <= 1
    assert (diff > 0).mean() < 0.01


def test_masks_match_the_colour_kernels(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (40, 40, 3)).astype(np.uint8)
    img[:5] = 250
    img[-5:] = 3
    m = grey_maps(img, dark_level=0.05)
    np.testing.assert_array_equal(m.high, high_intensity_mask(img, 0.9))
    np.testing.assert_array_equal(m.dark, img.max(axis=2) < 0.05 * 255)
    assert not grey_maps(img).dark.any()


def test_fixed_direction_and_bad_parameters() -> None:
    img = np.array([[[100, 150, 100], [100, 100, 150]]], dtype=np.uint8)
    g = grey_maps(img, "scene_chroma", direction=(0, 10))
    assert g.direction == pytest.approx((0.0, 1.0))
    assert g.feature[0, 0] > 0 and g.feature[0, 1] == 0
    with pytest.raises(InvalidInputError, match="direction"):
        grey_maps(img, "scene_chroma", direction=(0, 0))
    with pytest.raises(InvalidInputError, match="high_intensity"):
        grey_maps(img, high_intensity=2.0)
    with pytest.raises(InvalidInputError, match="feature"):
        grey_maps(img, "hue")  # type: ignore[arg-type]
    with pytest.raises(InvalidDtypeError):
        grey_maps(img.astype(np.int8))


def test_deinterlace_reference(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (9, 6, 3)).astype(np.uint8)
    for field, start in (("even", 0), ("odd", 1)):
        out = deinterlace(img, field)
        np.testing.assert_array_equal(out[start::2], img[start::2])
        f = img.astype(float)
        for r in range(1 - start, 9, 2):
            above = r - 1 if r - 1 >= 0 else r + 1
            below = r + 1 if r + 1 < 9 else r - 1
            np.testing.assert_array_equal(out[r], np.floor(0.5 * (f[above] + f[below]) + 0.5).astype(np.uint8))
    with pytest.raises(InvalidInputError):
        deinterlace(img, "both")  # type: ignore[arg-type]


def _rho_reference(labels: np.ndarray, outside: np.ndarray) -> np.ndarray:
    n = int(labels.max())
    per = np.zeros(n + 1)
    bor = np.zeros(n + 1)
    h, w = labels.shape
    for y in range(h):
        for x in range(w):
            lab = labels[y, x]
            if lab == 0:
                continue
            for dy, dx in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                yy, xx = y + dy, x + dx
                if not (0 <= yy < h and 0 <= xx < w):
                    per[lab] += 1
                    bor[lab] += 1
                elif labels[yy, xx] != lab:
                    per[lab] += 1
                    bor[lab] += bool(outside[yy, xx])
    rho = np.zeros(n + 1)
    rho[1:] = bor[1:] / np.maximum(per[1:], 1)
    return rho


def test_border_ratios_against_a_loop(rng: np.random.Generator) -> None:
    labels = rng.integers(0, 5, (23, 31)).astype(np.uint32)
    outside = rng.random((23, 31)) < 0.1
    labels[outside] = 0
    rho, border, per = border_ratios(labels, outside)
    np.testing.assert_allclose(rho, _rho_reference(labels, outside))
    rho0, _, _ = border_ratios(labels)
    np.testing.assert_allclose(rho0, _rho_reference(labels, np.zeros_like(outside)))
