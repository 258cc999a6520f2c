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


def sigma_oracle_u8(img, w, delta, min_count=None, min_fraction=0.09, fallback="keep"):
    """Vectorised brute force for one uint8 (M, N) channel, integer Δ: the
    window sums over all (2w+1)² offsets of a NaN-padded copy."""
    h, wd = img.shape
    pad = np.full((h + 2 * w, wd + 2 * w), np.nan)
    pad[w : w + h, w : w + wd] = img
    v = img.astype(np.float64)
    n = np.zeros((h, wd))
    s = np.zeros((h, wd))
    win = np.zeros((h, wd))
    for dy in range(2 * w + 1):
        for dx in range(2 * w + 1):
            q = pad[dy : dy + h, dx : dx + wd]
            inside = ~np.isnan(q)
            ok = inside & (np.abs(np.where(inside, q, 0) - v) <= delta)
            n += ok
            s += np.where(ok, q, 0)
            win += inside
    enough = (n - 1 >= min_count) if min_count is not None else (n >= min_fraction * win)
    mean = np.floor((2 * s + n) / (2 * n))  # round half up, exact in f64 here
    if fallback == "keep":
        fb = v
    else:
        p1 = np.full((h + 2, wd + 2), np.nan)
        p1[1:-1, 1:-1] = v
        nb = [p1[1 + a : 1 + a + h, 1 + b : 1 + b + wd] for a in (-1, 0, 1) for b in (-1, 0, 1) if (a, b) != (0, 0)]
        st = np.stack(nb)
        cnt = (~np.isnan(st)).sum(0)
        tot = np.nansum(st, 0)
        fb = np.where(cnt > 0, np.floor(tot / np.maximum(cnt, 1) + 0.5), v)
    return np.where(enough, mean, fb).astype(np.uint8)


def _u8_image(rng, shape):
    kind = int(rng.integers(0, 4))
    if kind == 0:
        return rng.integers(0, 256, shape).astype(np.uint8)
    if kind == 1:
        return np.clip(rng.normal(rng.integers(0, 256), 12, shape), 0, 255).astype(np.uint8)
    if kind == 2:  # i8 saturation of the vector kernel: 0 next to 255
        return rng.choice(np.array([0, 255, 1, 254, 127, 128], np.uint8), shape)
    return np.full(shape, int(rng.integers(0, 256)), np.uint8)


def test_sigma_filter_u8_random_windows_ranges_and_channels(rng: np.random.Generator) -> None:
    # Both u8 kernels (direct vectorised for small windows, histograms for
    # large ones), widths around the 16 / 32-lane registers, windows larger
    # than the image, 1-4 channels.
    for trial in range(60):
        h = int(rng.integers(1, 30))
        wd = int(rng.choice([1, 2, 15, 16, 17, 31, 32, 33, 47, 64, 65, int(rng.integers(1, 80))]))
        c = int(rng.integers(1, 5))
        hw = int(rng.choice([0, 1, 2, 3, 6, 7, 8, 11, 16, 17, 25, 40]))
        delta = int(rng.choice([0, 1, 7, 16, 33, 100, 126, 127, 200, 255]))
        min_count = [None, 0, 3, 50][trial % 4]
        mf = float(rng.choice([0.0, 0.09, 0.5, 1.0]))
        fb = ["keep", "neighbour_mean"][trial % 2]
        img = _u8_image(rng, (h, wd, c))
        got = sigma_filter(img, hw, float(delta) + 0.25, range_factor=1.0, min_count=min_count, min_fraction=mf, fallback=fb)
        for k in range(c):
            want = sigma_oracle_u8(img[..., k], hw, delta, min_count=min_count, min_fraction=mf, fallback=fb)
            np.testing.assert_array_equal(
                got[..., k], want, err_msg=f"trial {trial} {h}x{wd}x{c} w={hw} delta={delta} K={min_count} mf={mf} {fb}"
            )


def test_sigma_filter_u8_oracles_agree(rng: np.random.Generator) -> None:
    # The vectorised oracle is itself checked against the plain loops.
    for _ in range(5):
        img = _u8_image(rng, (9, 13))
        for fb in ("keep", "neighbour_mean"):
            np.testing.assert_array_equal(
                sigma_oracle_u8(img, 2, 16, min_count=3, fallback=fb), sigma_slow(img, 2, 8.0, min_count=3, fallback=fb)
            )


def test_sigma_filter_u8_degenerate_shapes(rng: np.random.Generator) -> None:
    for shape in [(1, 1), (1, 70), (70, 1), (1, 33), (2, 2), (33, 1)]:
        img = _u8_image(rng, shape)
        for hw in (0, 1, 6, 30):
            for fb in ("keep", "neighbour_mean"):
                np.testing.assert_array_equal(
                    sigma_filter(img, hw, 8.0, min_count=2, fallback=fb),
                    sigma_oracle_u8(img, hw, 16, min_count=2, fallback=fb),
                )
    flat = np.full((37, 45, 3), 201, np.uint8)
    for hw in (2, 6, 20):
        np.testing.assert_array_equal(sigma_filter(flat, hw), flat)


def test_sigma_filter_u8_saturating_neighbours_and_iterations() -> None:
    # 0 and 255 side by side (|q - p| = 255 saturates the i8 difference):
    # never in range of each other for any Δ ≤ 126.
    checker = (np.indices((40, 70)).sum(0) % 2 * 255).astype(np.uint8)
    for delta in (0, 16, 126, 127, 254, 255):
        got = sigma_filter(checker, 3, float(delta), range_factor=1.0, min_count=0)
        np.testing.assert_array_equal(got, sigma_oracle_u8(checker, 3, delta, min_count=0))
    rng = np.random.default_rng(5)
    img = _u8_image(rng, (25, 50))
    want = img
    for _ in range(3):
        want = sigma_oracle_u8(want, 2, 16, min_count=4, fallback="neighbour_mean")
    np.testing.assert_array_equal(sigma_filter(img, 2, 8.0, min_count=4, fallback="neighbour_mean", iterations=3), want)


def test_sigma_filter_u8_threads_identical(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (301, 257, 3)).astype(np.uint8)
    for hw in (2, 6, 25):
        outs = []
        for n in (1, 2, 4, 7):
            chromaseg.set_num_threads(n)
            outs.append(sigma_filter(img, hw, 8.0, fallback="neighbour_mean", min_count=3))
        chromaseg.set_num_threads(None)
        for o in outs[1:]:
            np.testing.assert_array_equal(o, outs[0])
    np.testing.assert_array_equal(outs[0][..., 1], sigma_oracle_u8(img[..., 1], 25, 16, min_count=3, fallback="neighbour_mean"))


def whitebox_lee_sigma(img, filter_size, sigma, m):
    """Transcription of WhiteboxTools' LeeSigmaFilter inner loop
    (jblindsay/whitebox-tools, whitebox-tools-app/src/tools/image_analysis/
    lee_filter.rs, commit 2eac014): range [z - sigma, z + sigma], the centre
    counted, accepted if n > m, else the mean of the 8 immediate neighbours
    (centre excluded); out-of-image cells read as nodata and are skipped.
    Returns the f64 output."""
    rows, columns = img.shape
    nodata = -32768.0

    def get(r, c):
        return float(img[r, c]) if 0 <= r < rows and 0 <= c < columns else nodata

    mid = filter_size // 2
    dx = [c - mid for r in range(filter_size) for c in range(filter_size)]
    dy = [r - mid for r in range(filter_size) for c in range(filter_size)]
    dx1 = [1, 1, 1, 0, -1, -1, -1, 0]
    dy1 = [-1, 0, 1, 1, 1, 0, -1, -1]
    out = np.full((rows, columns), nodata)
    for row in range(rows):
        for col in range(columns):
            z = get(row, col)
            upper, lower = z + sigma, z - sigma
            n = s = 0.0
            for a in range(len(dx)):
                zn = get(row + dy[a], col + dx[a])
                if lower <= zn <= upper and zn != nodata:
                    n += 1
                    s += zn
            if n > m:
                out[row, col] = s / n
            else:
                n = s = 0.0
                for a in range(8):
                    zn = get(row + dy1[a], col + dx1[a])
                    if zn != nodata:
                        n += 1
                        s += zn
                if n > 0:
                    out[row, col] = s / n
    return out


def test_sigma_filter_reproduces_whitebox_tools(rng: np.random.Generator) -> None:
    # Δ = sigma_wbt (range_factor=1), K = M, fallback neighbour_mean; our u8
    # output is WhiteboxTools' f64 output rounded half up.
    for trial in range(6):
        h, wd = (int(v) for v in rng.integers(2, 16, 2))
        img = _u8_image(rng, (h, wd))
        size = int(rng.choice([3, 5, 11]))
        sig_wbt = float(rng.choice([3.0, 10.0, 10.5, 30.0]))
        m = int(rng.choice([0, 2, 5, 9]))
        want = np.floor(whitebox_lee_sigma(img, size, sig_wbt, m) + 0.5).astype(np.uint8)
        got = sigma_filter(img, size // 2, sig_wbt, range_factor=1.0, min_count=m, fallback="neighbour_mean")
        np.testing.assert_array_equal(got, want, err_msg=f"trial {trial} size={size} sigma={sig_wbt} M={m}")
