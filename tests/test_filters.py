"""chromaseg.filters.sigma_filter against a brute-force transcription of
sheet E (Lee 1983)."""

from __future__ import annotations

import numpy as np
import pytest

import chromaseg
from chromaseg.errors import InvalidDtypeError, InvalidInputError
from chromaseg.filters import sigma_filter


def sigma_slow(img, w, sigma, range_factor=2.0, min_fraction=0.09, min_count=None, fallback="keep", iterations=1):
    """Plain loops over one (M, N) channel; sigma on the 8-bit scale."""
    img = np.asarray(img)
    integer = img.dtype.kind == "u"
    full = float(np.iinfo(img.dtype).max) if integer else 1.0
    delta = range_factor * sigma * full / 255.0
    if integer:
        delta = np.floor(delta)
    cur = img.astype(np.float64)
    h, wd = cur.shape
    for _ in range(iterations):
        out = np.empty_like(cur)
        for r in range(h):
            for c in range(wd):
                v = cur[r, c]
                win = cur[max(0, r - w) : r + w + 1, max(0, c - w) : c + w + 1]
                sel = win[np.abs(win - v) <= delta]
                n = sel.size
                ok = (n - 1 >= min_count) if min_count is not None else (n >= min_fraction * win.size)
                if ok:
                    o = sel.sum() / n
                elif fallback == "keep":
                    o = v
                else:
                    nb = cur[max(0, r - 1) : r + 2, max(0, c - 1) : c + 2]
                    k = nb.size - 1
                    o = (nb.sum() - v) / k if k > 0 else v
                out[r, c] = o
        cur = np.floor(out + 0.5) if integer else out
    return cur.astype(img.dtype)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32, np.float64])
def test_sigma_filter_matches_brute_force(rng: np.random.Generator, dtype) -> None:
    for trial in range(10):
        h, w = (int(v) for v in rng.integers(1, 18, 2))
        if dtype == np.uint8:
            img = np.clip(rng.normal(120, 20, (h, w)), 0, 255).astype(np.uint8)
        elif dtype == np.uint16:
            img = np.clip(rng.normal(30000, 5000, (h, w)), 0, 65535).astype(np.uint16)
        else:
            img = np.clip(rng.normal(0.5, 0.08, (h, w)), 0, 1).astype(dtype)
        hw = int(rng.integers(0, 9))
        sigma = float(rng.choice([0.0, 3.0, 8.0, 20.0]))
        kw = dict(
            range_factor=float(rng.choice([1.0, 2.0])),
            min_fraction=float(rng.choice([0.0, 0.09, 0.5, 0.9])),
            min_count=[None, 0, 3][trial % 3],
            fallback=["keep", "neighbour_mean"][trial % 2],
            iterations=1 + trial % 2,
        )
        got = sigma_filter(img, hw, sigma, **kw)
        want = sigma_slow(img, hw, sigma, **kw)
        assert got.dtype == img.dtype and got.shape == img.shape
        if dtype in (np.uint8, np.uint16):
            np.testing.assert_array_equal(got, want, err_msg=f"trial {trial} w={hw} sigma={sigma} {kw}")
        else:
            np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-6)


def test_sigma_filter_large_windows_use_column_histograms(rng: np.random.Generator) -> None:
    # 2·(2w+1) > 128 switches the u8 path to whole-column updates; windows
    # larger than the image are truncated.
    img = np.clip(rng.normal(128, 30, (40, 70)), 0, 255).astype(np.uint8)
    for hw in (31, 32, 45, 200):
        np.testing.assert_array_equal(sigma_filter(img, hw, 10.0), sigma_slow(img, hw, 10.0))


def test_sigma_filter_colour_channels_and_axis(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (12, 15, 3)).astype(np.uint8)
    got = sigma_filter(img, 2, 12.0)
    for k in range(3):
        np.testing.assert_array_equal(got[..., k], sigma_slow(img[..., k], 2, 12.0))
    np.testing.assert_array_equal(sigma_filter(np.moveaxis(img, -1, 0), 2, 12.0, channel_axis=0), np.moveaxis(got, -1, 0))


def test_sigma_filter_properties(rng: np.random.Generator) -> None:
    flat = np.full((9, 11), 77, np.uint8)
    np.testing.assert_array_equal(sigma_filter(flat), flat)
    # An edge of contrast > 2σ survives exactly.
    step = np.zeros((10, 10), np.uint8)
    step[:, 5:] = 200
    np.testing.assert_array_equal(sigma_filter(step, 3, 8.0), step)
    # sigma = 0 keeps every pixel (only equal values are averaged).
    noisy = rng.integers(0, 256, (8, 8)).astype(np.uint8)
    np.testing.assert_array_equal(sigma_filter(noisy, 2, 0.0), noisy)
    # 1x1 image.
    assert sigma_filter(np.array([[9]], np.uint8)).tolist() == [[9]]


def test_sigma_filter_threads(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (200, 150, 3)).astype(np.uint8)
    outs = []
    for n in (1, 2, 3):
        chromaseg.set_num_threads(n)
        outs.append(sigma_filter(img))
    chromaseg.set_num_threads(None)
    for o in outs[1:]:
        np.testing.assert_array_equal(o, outs[0])


def test_sigma_filter_bad_input() -> None:
    img = np.zeros((4, 4), np.uint8)
    with pytest.raises(InvalidInputError, match="sigma"):
        sigma_filter(img, 2, -1.0)
    with pytest.raises(InvalidInputError, match="min_fraction"):
        sigma_filter(img, min_fraction=1.5)
    with pytest.raises(InvalidInputError, match="iterations"):
        sigma_filter(img, iterations=0)
    with pytest.raises(InvalidInputError, match="fallback"):
        sigma_filter(img, fallback="median")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="half_window"):
        sigma_filter(img, -1)
    with pytest.raises(InvalidDtypeError):
        sigma_filter(img.astype(np.int32))
    with pytest.raises(InvalidInputError, match=r"\[0, 1\]"):
        sigma_filter(np.full((3, 3), 2.0))
    with pytest.raises(InvalidInputError, match="empty"):
        sigma_filter(np.zeros((0, 3), np.uint8))
