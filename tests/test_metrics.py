"""chromaseg.metrics.mef_ssim / mef_ms_ssim against a literal, patch-by-patch
transcription of the authors' MATLAB mef_ssim.m / mef_ms_ssim.m (sheet O.1)."""

from __future__ import annotations

import numpy as np
import pytest

from chromaseg.errors import InvalidDtypeError, InvalidInputError
from chromaseg.metrics import mef_ms_ssim, mef_ssim

EPS = np.finfo(np.float64).eps
MATLAB_GREY = np.array([0.298936021293775, 0.587043074451121, 0.114020904255103])


def fspecial_gaussian(n=11, sigma=1.5):
    r = np.arange(n) - (n - 1) / 2
    xx, yy = np.meshgrid(r, r)
    h = np.exp(-(xx**2 + yy**2) / (2 * sigma**2))
    return h / h.sum()


def filter2_valid(win, img):
    n = win.shape[0]
    out = np.zeros((img.shape[0] - n + 1, img.shape[1] - n + 1))
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            out[i, j] = np.sum(win * img[i : i + n, j : j + n])
    return out


def mef_ssim_slow(seq, fi, K=0.03):
    """MATLAB mef_ssim.m, loop for loop. seq: (M, N, K) grey 0-255, fi: (M, N)."""
    seq = np.asarray(seq, dtype=np.float64)
    fi = np.asarray(fi, dtype=np.float64)
    window = fspecial_gaussian()
    s1, s2, s3 = seq.shape
    wsize = 11
    swindow = np.ones((wsize, wsize)) / wsize**2
    bd = wsize // 2
    mu = np.zeros((s1 - 2 * bd, s2 - 2 * bd, s3))
    ed = np.zeros_like(mu)
    for i in range(s3):
        img = seq[:, :, i]
        mu[:, :, i] = filter2_valid(swindow, img)
        musq = mu[:, :, i] * mu[:, :, i]
        sigmasq = filter2_valid(swindow, img * img) - musq
        ed[:, :, i] = np.sqrt(np.maximum(wsize**2 * sigmasq, 0)) + 0.001
    R = np.zeros((s1 - 2 * bd, s2 - 2 * bd))
    for i in range(bd, s1 - bd):
        for j in range(bd, s2 - bd):
            vecs = seq[i - bd : i + bd + 1, j - bd : j + bd + 1, :].reshape(-1, s3)
            den = 0.0
            for k in range(s3):
                den += np.linalg.norm(vecs[:, k] - mu[i - bd, j - bd, k])
            tot = vecs.sum(axis=1)
            num = np.linalg.norm(tot - tot.mean())
            R[i - bd, j - bd] = (num + EPS) / (den + EPS)
    R[R > 1] = 1 - EPS
    R[R < 0] = 0 + EPS
    p = np.tan(np.pi / 2 * R)
    p[p > 10] = 10
    p = np.repeat(p[:, :, None], s3, axis=2)
    wmap = (ed / wsize) ** p + EPS
    wmap = wmap / wmap.sum(axis=2, keepdims=True)
    maxed = ed.max(axis=2)
    C = (K * 255) ** 2
    qmap = np.zeros((s1 - 2 * bd, s2 - 2 * bd))
    for i in range(bd, s1 - bd):
        for j in range(bd, s2 - bd):
            blocks = seq[i - bd : i + bd + 1, j - bd : j + bd + 1, :]
            rblock = np.zeros((wsize, wsize))
            for k in range(s3):
                rblock = rblock + wmap[i - bd, j - bd, k] * (blocks[:, :, k] - mu[i - bd, j - bd, k]) / ed[i - bd, j - bd, k]
            if np.linalg.norm(rblock) > 0:
                rblock = rblock / np.linalg.norm(rblock) * maxed[i - bd, j - bd]
            fblock = fi[i - bd : i + bd + 1, j - bd : j + bd + 1]
            rvec, fvec, wv = rblock.ravel(), fblock.ravel(), window.ravel()
            mu1 = np.sum(wv * rvec)
            mu2 = np.sum(wv * fvec)
            s1sq = np.sum(wv * (rvec - mu1) ** 2)
            s2sq = np.sum(wv * (fvec - mu2) ** 2)
            s12 = np.sum(wv * (rvec - mu1) * (fvec - mu2))
            qmap[i - bd, j - bd] = (2 * s12 + C) / (s1sq + s2sq + C)
    return qmap.mean(), qmap


def imfilter_down(img):
    """imfilter(I, ones(2)/4, 'symmetric', 'same') then I(1:2:end, 1:2:end), literally."""
    h, w = img.shape
    pad = np.empty((h + 1, w + 1))
    pad[:h, :w] = img
    pad[h, :w] = img[h - 1, :]  # symmetric: the mirror of row h+1 is row h
    pad[:h, w] = img[:, w - 1]
    pad[h, w] = img[h - 1, w - 1]
    out = np.zeros((h, w))
    for i in range(h):
        for j in range(w):
            out[i, j] = 0.25 * (pad[i, j] + pad[i + 1, j] + pad[i, j + 1] + pad[i + 1, j + 1])
    return out[0::2, 0::2]


def mef_ms_ssim_slow(seq, fi, level=3, weight=(0.0448, 0.2856, 0.3001)):
    weight = np.asarray(weight) / np.sum(weight)
    seq = np.asarray(seq, dtype=np.float64)
    fi = np.asarray(fi, dtype=np.float64)
    Q = []
    for lev in range(level):
        if lev:
            seq = np.stack([imfilter_down(seq[:, :, i]) for i in range(seq.shape[2])], axis=2)
            fi = imfilter_down(fi)
        Q.append(mef_ssim_slow(seq, fi)[0])
    return float(np.prod(np.asarray(Q) ** weight))


def exposures(rng, h, w, k):
    """A scene seen at k exposures, clipped to uint8, plus a plausible fusion."""
    base = rng.uniform(0, 1, (h, w))
    base = 0.6 * base + 0.4 * np.linspace(0, 1, w)[None, :]
    gains = np.linspace(0.4, 2.5, k)
    seq = [np.clip(255 * base * g + rng.normal(0, 6, (h, w)), 0, 255).round().astype(np.uint8) for g in gains]
    fused = np.clip(255 * base + rng.normal(0, 10, (h, w)), 0, 255).round().astype(np.uint8)
    return seq, fused


@pytest.mark.parametrize("k", [1, 2, 3])
@pytest.mark.parametrize("shape", [(24, 30), (11, 11), (13, 25)])
def test_mef_ssim_matches_matlab_transcription(rng, k, shape) -> None:
    for _ in range(2):
        seq, fused = exposures(rng, *shape, k)
        ref, ref_map = mef_ssim_slow(np.stack(seq, axis=2), fused)
        got, got_map = mef_ssim(seq, fused, return_map=True)
        assert got_map.shape == (shape[0] - 10, shape[1] - 10)
        np.testing.assert_allclose(got_map, ref_map, rtol=0, atol=1e-10)
        assert abs(got - ref) < 1e-10
        assert got == mef_ssim(seq, fused)


def test_mef_ssim_random_and_saturated_matches(rng) -> None:
    # Pure noise inputs, and sequences with flat saturated areas (0 and 255
    # patches, where contrasts hit the +0.001 floor and R is 1).
    for k in (2, 3, 4):
        seq = [rng.integers(0, 256, (24, 30)).astype(np.uint8) for _ in range(k)]
        fused = rng.integers(0, 256, (24, 30)).astype(np.uint8)
        seq[0][:, :14] = 255
        if k > 2:
            seq[1][:14, :] = 0
        ref, ref_map = mef_ssim_slow(np.stack(seq, axis=2), fused)
        got, got_map = mef_ssim(seq, fused, return_map=True)
        np.testing.assert_allclose(got_map, ref_map, rtol=0, atol=1e-10)


def test_mef_ssim_all_flat_patches(rng) -> None:
    # Every exposure flat in the left part: MATLAB's desired patch is 0 (up
    # to rounding) and q = C / (sigma_y^2 + C) there.
    seq = [np.full((20, 30), v, np.uint8) for v in (10, 128, 250)]
    for s in seq:
        s[:, 20:] = rng.integers(0, 256, (20, 10))
    fused = rng.integers(0, 256, (20, 30)).astype(np.uint8)
    ref, ref_map = mef_ssim_slow(np.stack(seq, axis=2), fused)
    got, got_map = mef_ssim(seq, fused, return_map=True)
    np.testing.assert_allclose(got_map, ref_map, rtol=0, atol=1e-10)
    assert np.all(np.isfinite(got_map))


@pytest.mark.parametrize("k", [2, 3])
def test_mef_ms_ssim_matches_matlab_transcription(rng, k) -> None:
    for shape in [(44, 50), (45, 47)]:  # even and odd sizes (symmetric border in the 2x2 mean)
        seq, fused = exposures(rng, *shape, k)
        ref = mef_ms_ssim_slow(np.stack(seq, axis=2), fused)
        got = mef_ms_ssim(seq, fused)
        assert abs(got - ref) < 1e-10
    seq, fused = exposures(rng, 30, 26, k)
    assert abs(mef_ms_ssim(seq, fused, levels=2, weights=(1, 3)) - mef_ms_ssim_slow(np.stack(seq, 2), fused, 2, (1, 3))) < 1e-10
    assert abs(mef_ms_ssim(seq, fused, levels=1, weights=(2.0,)) - mef_ssim(seq, fused)) < 1e-15


def test_identity_scores_one(rng) -> None:
    x = rng.integers(0, 256, (40, 37)).astype(np.uint8)
    assert abs(mef_ssim([x], x) - 1.0) < 1e-9
    assert abs(mef_ms_ssim([x], x, levels=2, weights=(1, 1)) - 1.0) < 1e-9
    # Colour, and float in [0, 1].
    c = rng.integers(0, 256, (40, 37, 3)).astype(np.uint8)
    assert abs(mef_ssim([c], c) - 1.0) < 1e-9
    assert abs(mef_ssim([x / 255.0], x / 255.0) - 1.0) < 1e-9


def test_luminance_is_discarded(rng) -> None:
    seq = [rng.integers(0, 200, (30, 30)).astype(np.uint8) for _ in range(3)]
    y = rng.integers(0, 200, (30, 30)).astype(np.uint8)
    base = mef_ssim(seq, y)
    for c in (1, 17, 55):
        assert abs(mef_ssim(seq, y + np.uint8(c)) - base) < 1e-12
    x = seq[0]
    assert abs(mef_ssim([x], x + np.uint8(40)) - mef_ssim([x], x)) < 1e-12


def test_order_does_not_matter(rng) -> None:
    seq, fused = exposures(rng, 45, 47, 4)
    base, bmap = mef_ssim(seq, fused, return_map=True)
    for perm in ([3, 2, 1, 0], [1, 3, 0, 2]):
        s, m = mef_ssim([seq[i] for i in perm], fused, return_map=True)
        np.testing.assert_allclose(m, bmap, rtol=0, atol=1e-12)
    assert abs(mef_ms_ssim(seq[::-1], fused) - mef_ms_ssim(seq, fused)) < 1e-12


def test_noise_fusion_scores_far_lower(rng) -> None:
    seq, fused = exposures(rng, 64, 64, 3)
    noise = rng.integers(0, 256, (64, 64)).astype(np.uint8)
    best = max(mef_ssim(seq, s) for s in seq)
    assert best > 0.7
    assert mef_ssim(seq, noise) < best - 0.5
    assert mef_ms_ssim(seq, noise) < max(mef_ms_ssim(seq, s) for s in seq) - 0.5


def test_colour_conversion_rule(rng) -> None:
    seq = [rng.integers(0, 256, (24, 26, 3)).astype(np.uint8) for _ in range(2)]
    fused = rng.integers(0, 256, (24, 26, 3)).astype(np.uint8)

    def grey(c):  # MATLAB rgb2gray on uint8: exact coefficients, round half away
        return np.floor(c.astype(np.float64) @ MATLAB_GREY + 0.5).astype(np.uint8)

    g_seq = [grey(c) for c in seq]
    assert mef_ssim(seq, fused) == mef_ssim(g_seq, grey(fused))
    assert mef_ms_ssim(seq, fused, levels=1, weights=(1,)) == mef_ms_ssim(g_seq, grey(fused), levels=1, weights=(1,))
    # Float colour is scaled by 255 then converted the same way.
    assert mef_ssim([c / 255.0 for c in seq], fused / 255.0) == mef_ssim(g_seq, grey(fused))
    # Grey floats are used as they are (times 255, not rounded).
    g = rng.uniform(0, 1, (24, 26))
    ref, _ = mef_ssim_slow((255 * g)[:, :, None], 255 * g[::-1])
    assert abs(mef_ssim([g], g[::-1]) - ref) < 1e-10
    # uint16 is scaled by 255 / 65535.
    x16 = rng.integers(0, 65536, (24, 26)).astype(np.uint16)
    ref, _ = mef_ssim_slow((x16 * (255 / 65535))[:, :, None], x16[::-1] * (255 / 65535))
    assert abs(mef_ssim([x16], x16[::-1]) - ref) < 1e-10


def test_constant_images_are_finite() -> None:
    flat = np.full((16, 16), 100, np.uint8)
    assert mef_ssim([flat, flat], flat) == 1.0  # x^ = 0, sigma_y = 0: q = C / C
    black, white = np.zeros((16, 16), np.uint8), np.full((16, 16), 255, np.uint8)
    rng = np.random.default_rng(1)
    y = rng.integers(0, 256, (16, 16)).astype(np.uint8)
    s = mef_ssim([black, white], y)
    assert np.isfinite(s) and 0 < s < 1


def test_ms_undefined_size_raises(rng) -> None:
    x = rng.integers(0, 256, (43, 80)).astype(np.uint8)  # 43 / 4 < 11
    with pytest.raises(InvalidInputError, match="undefined"):
        mef_ms_ssim([x], x)
    assert np.isfinite(mef_ms_ssim([x], x, levels=2, weights=(1, 1)))
    y = rng.integers(0, 256, (44, 80)).astype(np.uint8)  # 44 / 4 = 11: defined
    assert np.isfinite(mef_ms_ssim([y], y))
    with pytest.raises(InvalidInputError, match="undefined"):
        mef_ssim([x[:10]], x[:10])


def test_bad_input(rng) -> None:
    x = rng.integers(0, 256, (20, 20)).astype(np.uint8)
    with pytest.raises(InvalidInputError, match="images"):
        mef_ssim([], x)
    with pytest.raises(InvalidInputError, match=r"images\[1\]"):
        mef_ssim([x, x[:, :19]], x)
    with pytest.raises(InvalidInputError, match="images"):
        mef_ssim([x], x[:19])
    with pytest.raises(InvalidInputError, match="images"):
        mef_ssim([np.stack([x, x, x], 2)], x)
    with pytest.raises(InvalidInputError, match="fused"):
        mef_ssim([x], x[None])
    with pytest.raises(InvalidInputError, match="fused"):
        mef_ssim([x], np.stack([x] * 4, 2))
    with pytest.raises(InvalidInputError, match="images"):
        mef_ssim(x[0, 0], x)
    f = x / 255.0
    f[3, 3] = np.nan
    with pytest.raises(InvalidInputError, match="finite"):
        mef_ssim([f], x)
    with pytest.raises(InvalidInputError, match=r"\[0, 1\]"):
        mef_ssim([x * 1.0], x)
    with pytest.raises(InvalidDtypeError):
        mef_ssim([x.astype(np.int32)], x)
    with pytest.raises(InvalidDtypeError):
        mef_ssim([x], x > 3)
    with pytest.raises(InvalidInputError, match="levels"):
        mef_ms_ssim([x], x, levels=0)
    with pytest.raises(InvalidInputError, match="weights"):
        mef_ms_ssim([x], x, levels=1)
    with pytest.raises(InvalidInputError, match="weights"):
        mef_ms_ssim([x], x, levels=1, weights=(-1,))
    with pytest.raises(InvalidInputError, match="return_map"):
        mef_ssim([x], x, return_map="yes")


def test_docstring_examples() -> None:
    import doctest

    import chromaseg.metrics

    result = doctest.testmod(chromaseg.metrics, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
