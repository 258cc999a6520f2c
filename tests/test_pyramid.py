"""Pyramids and Laplacian blending against OpenCV's pyrDown / pyrUp and a
numpy transcription of Burt & Adelson's blend (two Laplacian pyramids and
LS_l = G^M_l L^A_l + (1 − G^M_l) L^B_l)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from chromaseg import _core
from chromaseg.errors import InvalidDtypeError, InvalidInputError
from chromaseg.pyramid import (
    collapse_pyramid,
    gaussian_pyramid,
    laplacian_blend,
    laplacian_pyramid,
    pyr_down,
    pyr_up,
)

RNG = np.random.default_rng(1983)
SIZES = [(1, 1), (1, 2), (2, 1), (1, 9), (9, 1), (2, 2), (3, 5), (5, 3), (7, 7), (8, 12), (31, 17), (64, 65), (121, 160)]


def _rand(shape: tuple[int, ...]) -> np.ndarray:
    return RNG.random(shape).astype(np.float32)


def _close(got: np.ndarray, want: np.ndarray) -> None:
    np.testing.assert_allclose(got, want.reshape(got.shape), rtol=1e-5, atol=1e-6)


# ------------------------------------------------------------- REDUCE / EXPAND


@pytest.mark.parametrize("shape", SIZES)
@pytest.mark.parametrize("channels", [0, 1, 3])
def test_pyr_down_matches_cv2(shape: tuple[int, int], channels: int) -> None:
    x = _rand(shape + ((channels,) if channels else ()))
    got = pyr_down(x, channel_axis=-1 if channels else None)
    assert got.dtype == np.float32
    assert got.shape[:2] == ((shape[0] + 1) // 2, (shape[1] + 1) // 2)
    _close(got, cv2.pyrDown(x))


def _up_sizes(n: int) -> list[int]:
    return sorted({2 * n} | ({2 * n - 1} if n > 1 else set()) | {2 * n + 1})


@pytest.mark.parametrize("shape", SIZES)
@pytest.mark.parametrize("channels", [0, 3])
def test_pyr_up_matches_cv2(shape: tuple[int, int], channels: int) -> None:
    x = _rand(shape + ((channels,) if channels else ()))
    ca = -1 if channels else None
    for dh in _up_sizes(shape[0]):
        for dw in _up_sizes(shape[1]):
            got = pyr_up(x, (dh, dw), channel_axis=ca)
            assert got.shape[:2] == (dh, dw) and got.dtype == np.float32
            want = cv2.pyrUp(x, dstsize=(dw, dh))
            if shape[1] == 1 and dw == 3:
                # OpenCV 5.1 leaves the third column undefined for a
                # one-column source; ours repeats column 1 (its rule for
                # every other width).
                want = want.copy()
                want[:, 2] = want[:, 1]
            _close(got, want)


def test_pyr_up_one_pixel_is_constant() -> None:
    out = pyr_up(np.array([[3.5]], np.float32), (3, 3))
    np.testing.assert_allclose(out, 3.5, rtol=1e-6)


def test_pyr_up_bad_sizes() -> None:
    x = _rand((4, 5))
    for shape in [(6, 10), (8, 12), (10, 10), (8, 8), (0, 10), (9, 12)]:
        with pytest.raises(InvalidInputError):
            pyr_up(x, shape)
    with pytest.raises(InvalidInputError, match="dst size"):
        _core.pyr_up_f32(x, 10, 10)
    with pytest.raises(InvalidInputError, match="shape"):
        pyr_up(x, (8,))


def test_channel_axis_first() -> None:
    x = _rand((3, 20, 30))
    got = pyr_down(x, channel_axis=0)
    assert got.shape == (3, 10, 15)
    _close(np.moveaxis(got, 0, -1), cv2.pyrDown(np.moveaxis(x, 0, -1).copy()))


# ------------------------------------------------------------- pyramids


def _gp(x: np.ndarray, n: int) -> list[np.ndarray]:
    p = [x]
    for _ in range(n - 1):
        p.append(cv2.pyrDown(p[-1]))
    return p


def _lp(x: np.ndarray, n: int) -> list[np.ndarray]:
    g = _gp(x, n)
    return [g[i] - cv2.pyrUp(g[i + 1], dstsize=(g[i].shape[1], g[i].shape[0])) for i in range(n - 1)] + [g[-1]]


@pytest.mark.parametrize("shape", [(1, 1), (5, 7), (33, 20), (48, 64, 3)])
@pytest.mark.parametrize("levels", [1, 2, 4, 8])
def test_pyramids_and_perfect_reconstruction(shape: tuple[int, ...], levels: int) -> None:
    x = _rand(shape)
    ca = -1 if len(shape) == 3 else None
    g = gaussian_pyramid(x, levels, channel_axis=ca)
    lap = laplacian_pyramid(x, levels, channel_axis=ca)
    assert len(g) == len(lap) == levels
    for got, want in zip(g, _gp(x, levels)):
        _close(got, want)
    for got, want in zip(lap, _lp(x, levels)):
        np.testing.assert_allclose(got, want.reshape(got.shape), atol=2e-6)
    np.testing.assert_allclose(collapse_pyramid(lap), x, atol=2e-6)


def test_collapse_bad_input() -> None:
    with pytest.raises(InvalidInputError):
        collapse_pyramid([])
    with pytest.raises(InvalidInputError):
        collapse_pyramid([np.zeros((4, 4)), np.zeros((5, 5))])
    with pytest.raises(InvalidInputError):
        collapse_pyramid([np.zeros((4, 4, 3)), np.zeros((2, 2))])
    with pytest.raises(InvalidInputError):
        gaussian_pyramid(np.zeros((4, 4)), 0)


# ------------------------------------------------------------- blending


def _blend_ref(a: np.ndarray, b: np.ndarray, m: np.ndarray, levels: int) -> np.ndarray:
    """Textbook Burt-Adelson with OpenCV's pyramids (levels capped as documented)."""
    cap, h, w = 1, m.shape[0], m.shape[1]
    while h > 1 or w > 1:
        h, w, cap = (h + 1) // 2, (w + 1) // 2, cap + 1
    n = min(levels, cap)
    la, lb, gm = _lp(a, n), _lp(b, n), _gp(m, n)
    ls = []
    for i in range(n):
        mi = gm[i][..., None] if a.ndim == 3 else gm[i]
        ls.append(mi * la[i] + (1 - mi) * lb[i])
    s = ls[-1]
    for i in range(n - 2, -1, -1):
        s = ls[i] + cv2.pyrUp(s, dstsize=(ls[i].shape[1], ls[i].shape[0]))
    return s


@pytest.mark.parametrize("shape", [(1, 1), (1, 10), (10, 1), (6, 9), (37, 53), (64, 48, 3), (45, 61, 3)])
@pytest.mark.parametrize("levels", [1, 2, 3, 5, 20])
def test_blend_matches_textbook(shape: tuple[int, ...], levels: int) -> None:
    a8 = RNG.integers(0, 256, shape, dtype=np.uint8)
    b8 = RNG.integers(0, 256, shape, dtype=np.uint8)
    m = RNG.random(shape[:2]).astype(np.float32)
    want = _blend_ref(a8.astype(np.float32), b8.astype(np.float32), m, levels)
    got = laplacian_blend(a8, b8, m, levels=levels)
    assert got.dtype == np.float32 and got.shape == shape
    np.testing.assert_allclose(got, want.reshape(got.shape), atol=2e-4)
    af, bf = a8 / 255.0, b8 / 255.0
    got_f = laplacian_blend(af.astype(np.float32), bf.astype(np.float32), m, levels=levels)
    np.testing.assert_allclose(got_f, want.reshape(got.shape) / 255, atol=1e-6)
    # float64 input is computed in float32.
    np.testing.assert_allclose(laplacian_blend(af, bf, m, levels=levels), got_f, atol=1e-6)


def test_blend_identities() -> None:
    a = RNG.integers(0, 256, (50, 70, 3), dtype=np.uint8)
    b = RNG.integers(0, 256, (50, 70, 3), dtype=np.uint8)
    ones, zeros = np.ones((50, 70), np.float32), np.zeros((50, 70), np.float32)
    np.testing.assert_allclose(laplacian_blend(a, b, ones), a, atol=2e-4)
    np.testing.assert_allclose(laplacian_blend(a, b, zeros), b, atol=2e-4)
    np.testing.assert_allclose(laplacian_blend(a, a, RNG.random((50, 70))), a, atol=2e-4)
    np.testing.assert_allclose(laplacian_blend(a, b, np.ones((50, 70), bool), levels=4), a, atol=2e-4)
    # Constant images and a constant mask: the per-pixel mix.
    c1, c2 = np.full((9, 11), 200, np.uint8), np.full((9, 11), 100, np.uint8)
    np.testing.assert_allclose(laplacian_blend(c1, c2, np.full((9, 11), 0.25), levels=6), 125.0, atol=1e-3)


def test_blend_lut() -> None:
    a = RNG.integers(0, 256, (30, 40, 3), dtype=np.uint8)
    b = RNG.integers(0, 256, (30, 40, 3), dtype=np.uint8)
    m = RNG.random((30, 40)).astype(np.float32)
    lut3 = (np.arange(256)[None, :] * np.array([[1.1], [0.9], [1.3]]) + 5).astype(np.float32)
    la = np.stack([lut3[c][a[..., c]] for c in range(3)], axis=-1)
    want = _blend_ref(la, b.astype(np.float32), m, 4)
    np.testing.assert_allclose(laplacian_blend(a, b, m, levels=4, lut_a=lut3), want, atol=3e-4)
    lut1 = (np.arange(256) * 1.2).astype(np.float32)
    want1 = _blend_ref(lut1[a], b.astype(np.float32), m, 4)
    np.testing.assert_allclose(laplacian_blend(a, b, m, levels=4, lut_a=lut1), want1, atol=3e-4)
    g = a[..., 0].copy()
    want_g = _blend_ref(lut1[g], b[..., 0].astype(np.float32), m, 3)
    np.testing.assert_allclose(laplacian_blend(g, b[..., 0].copy(), m, levels=3, lut_a=lut1), want_g, atol=3e-4)


def test_to_u8_rounds_half_away_and_clamps() -> None:
    x = np.array([[-3.0, -0.5, 0.49999997, 0.5, 1.5, 2.5], [254.49, 254.5, 300.0, np.nan, np.inf, -np.inf]], np.float32)
    np.testing.assert_array_equal(_core.to_u8(x), [[0, 0, 0, 1, 2, 3], [254, 255, 255, 0, 255, 0]])
    y = (RNG.random((40, 30, 3)) * 300 - 20).astype(np.float32)
    want = np.clip(np.floor(y.astype(np.float64) + 0.5), 0, 255).astype(np.uint8)
    got = _core.to_u8(y)
    assert got.dtype == np.uint8 and got.shape == y.shape
    np.testing.assert_array_equal(got, want)


def test_blend_bad_input() -> None:
    a = np.zeros((8, 8, 3), np.uint8)
    m = np.ones((8, 8), np.float32)
    with pytest.raises(InvalidInputError, match="b"):
        laplacian_blend(a, np.zeros((8, 9, 3), np.uint8), m)
    with pytest.raises(InvalidDtypeError, match="uint8"):
        laplacian_blend(a, a.astype(np.float32), m)
    with pytest.raises(InvalidInputError, match="mask"):
        laplacian_blend(a, a, np.ones((8, 7)))
    with pytest.raises(InvalidInputError, match="mask"):
        laplacian_blend(a, a, m * 1.5)
    with pytest.raises(InvalidInputError, match="mask"):
        laplacian_blend(a, a, m - 2)
    bad = m.copy()
    bad[3, 3] = np.nan
    with pytest.raises(InvalidInputError, match="mask"):
        laplacian_blend(a, a, bad)
    with pytest.raises(InvalidInputError, match="levels"):
        laplacian_blend(a, a, m, levels=0)
    with pytest.raises(InvalidInputError, match="lut_a"):
        laplacian_blend(a, a, m, lut_a=np.zeros(255, np.float32))
    with pytest.raises(InvalidInputError, match="lut_a"):
        laplacian_blend(a, a, m, lut_a=np.zeros((2, 256), np.float32))
    with pytest.raises(InvalidInputError, match="lut_a"):
        laplacian_blend(a.astype(np.float32), a.astype(np.float32), m, lut_a=np.zeros(256, np.float32))
    with pytest.raises(InvalidInputError, match="lut_a"):
        laplacian_blend(a, a, m, lut_a=np.full(256, np.nan, np.float32))
    f = a.astype(np.float32)
    f[0, 0, 0] = np.inf
    with pytest.raises(InvalidInputError, match="finite"):
        laplacian_blend(f, f, m)
    with pytest.raises(InvalidInputError, match="empty"):
        laplacian_blend(np.zeros((0, 4), np.uint8), np.zeros((0, 4), np.uint8), np.zeros((0, 4)))
    # The native entry point refuses mixed dtypes too.
    with pytest.raises(InvalidInputError, match="same dtype"):
        _core.laplacian_blend(a, a.astype(np.float32), m, 3)


def test_results_do_not_depend_on_thread_count() -> None:
    a = RNG.integers(0, 256, (97, 131, 3), dtype=np.uint8)
    b = RNG.integers(0, 256, (97, 131, 3), dtype=np.uint8)
    m = RNG.random((97, 131)).astype(np.float32)
    g = a[..., 0].copy()
    f = RNG.random((97, 131)).astype(np.float32)

    def run() -> list[np.ndarray]:
        return [
            _core.laplacian_blend(a, b, m, 5),
            _core.activity_spatial(g, 5.0, 1 / 255, 4.0),
            _core.median_filter_f32(f, 5),
            _core.gaussian_blur_f32(a.astype(np.float32), 2.0, 4.0),
            _core.pyr_up_f32(_core.pyr_down_f32(f), 97, 131),
        ]

    try:
        _core.set_num_threads(1)
        one = run()
        _core.set_num_threads(3)
        three = run()
    finally:
        _core.set_num_threads(0)
    for x, y in zip(one, three):
        np.testing.assert_array_equal(x, y)
