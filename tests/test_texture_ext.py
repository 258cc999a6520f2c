"""LDP, LPQ and SDH code images (chromaseg._texture_ext) against independent
references: a loop transcription of the LDP definition (sheet D.7), a numpy /
scipy transcription of the authors' lpq.m (sheet D.9), and the marginals of
skimage.feature.graycomatrix (sheet D.10)."""

from __future__ import annotations

import doctest

import numpy as np
import pytest
from scipy.signal import convolve2d
from skimage.feature import graycomatrix

import chromaseg
import chromaseg._texture_ext as tx
from chromaseg._texture_ext import ldp, ldp_bins, lpq, lpq_bins, sdh, sdh_bins, sdh_features
from chromaseg.errors import InvalidDtypeError, InvalidInputError


def _images(rng: np.random.Generator) -> list[np.ndarray]:
    """Random noise, few-level noise (many ties), flat blocks with edges, a
    constant image and a ramp."""
    blocks = np.kron(rng.integers(0, 4, (4, 5)) * 60, np.ones((6, 6), np.int64)).astype(np.uint8)
    return [
        rng.integers(0, 256, (19, 23), dtype=np.uint8),
        (rng.integers(0, 3, (17, 21)) * 100).astype(np.uint8),
        blocks,
        np.full((9, 8), 77, np.uint8),
        np.add.outer(np.arange(11), 3 * np.arange(13)).astype(np.uint8),
    ]


# ------------------------------------------------------------------ LDP

_LDP_DIR = [(0, 1), (-1, 1), (-1, 0), (-1, -1)]
_LDP_NB = [(-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1)]


def ldp_ref(img: np.ndarray, strict: bool, mode: str) -> np.ndarray:
    """Plain loops over the image padded by 2 (np.pad 'edge' or zeros)."""
    p = np.pad(img.astype(np.int64), 2, mode="edge" if mode == "nearest" else "constant")
    h, w = img.shape
    out = np.zeros((h, w, 4), np.uint8)
    for k, (dy, dx) in enumerate(_LDP_DIR):

        def der(y: int, x: int) -> int:
            return int(p[y, x] - p[y + dy, x + dx])

        for r in range(h):
            for c in range(w):
                y, x = r + 2, c + 2
                a = der(y, x)
                code = 0
                for i, (ny, nx) in enumerate(_LDP_NB):
                    prod = a * der(y + ny, x + nx)
                    bit = prod < 0 if strict else prod <= 0
                    code |= int(bit) << (7 - i)
                out[r, c, k] = code
    return out


@pytest.mark.parametrize("strict", [False, True])
@pytest.mark.parametrize("mode", ["nearest", "constant"])
def test_ldp_matches_the_definition(rng: np.random.Generator, strict: bool, mode: str) -> None:
    for img in _images(rng):
        np.testing.assert_array_equal(ldp(img, strict=strict, mode=mode), ldp_ref(img, strict, mode))


def test_ldp_flat_image_codes() -> None:
    flat = np.full((6, 7), 200, np.uint8)
    assert (ldp(flat) == 255).all() and (ldp(flat, strict=True) == 0).all()
    assert ldp_bins() == (4, 256)


# ------------------------------------------------------------------ LPQ


def lpq_m_filters(m: int, freqestim: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """w0, w1, w2 exactly as lpq.m forms them (MATLAB -> numpy)."""
    r = (m - 1) // 2
    x = np.arange(-r, r + 1, dtype=np.float64)
    u = np.arange(1, r + 1, dtype=np.float64)
    alpha = 1.0 / m
    if freqestim in (1, 2):
        w0 = x * 0 + 1
        w1 = np.exp(1j * (-2 * np.pi * x * alpha))
        w2 = np.conj(w1)
        if freqestim == 2:
            sigma_s = (m - 1) / 4
            gs = np.exp(-0.5 * (x / sigma_s) ** 2) / (np.sqrt(2 * np.pi) * sigma_s)
            w0, w1, w2 = gs * w0, gs * w1, gs * w2
            w1 = w1 - w1.mean()
            w2 = w2 - w2.mean()
        return w0.astype(np.complex128), w1, w2
    sigma_a = 8 / (m - 1)
    g0 = np.exp(-(x**2) * (np.sqrt(2) * sigma_a) ** 2)
    g1 = np.concatenate([np.zeros(len(u)), [0.0], u * np.exp(-(u**2) * sigma_a**2)])
    g0 = g0 / np.abs(g0).max()
    g1 = g1 / np.abs(g1).max()
    w0 = np.real(np.fft.fftshift(np.fft.ifft(np.fft.ifftshift(g0))))
    w1 = np.fft.fftshift(np.fft.ifft(np.fft.ifftshift(g1)))
    w2 = np.conj(w1)

    def matlab_max(v: np.ndarray) -> complex:
        # MATLAB max of a complex vector: largest magnitude, then largest angle.
        mags = np.abs(v)
        cand = np.flatnonzero(mags == mags.max())
        return complex(v[cand[np.argmax(np.angle(v[cand]))]])

    z0 = w0.max()
    w0 = w0 / abs(z0)
    z1, z2 = matlab_max(w1), matlab_max(w2)
    w1 = w1 / max(abs(z1.real), abs(z1.imag))
    w2 = w2 / max(abs(z2.real), abs(z2.imag))
    return w0.astype(np.complex128), w1, w2


def lpq_m(img: np.ndarray, m: int, decorr: bool, freqestim: int, rho: float = 0.9):
    """lpq.m's 'im' mode: the valid code image, and the (whitened) responses
    with their filters' L1 bounds (for the tie tolerance)."""
    f = img.astype(np.float64)
    w0, w1, w2 = lpq_m_filters(m, freqestim)

    def sep(v: np.ndarray, hz: np.ndarray) -> np.ndarray:
        return convolve2d(convolve2d(f, v[:, None], "valid"), hz[None, :], "valid")

    resp = []
    for v, hz in ((w0, w1), (w1, w0), (w1, w1), (w1, w2)):
        r = sep(v, hz)
        resp += [r.real, r.imag]
    freq = np.stack(resp, axis=-1)
    q = [np.outer(w0, w1), np.outer(w1, w0), np.outer(w1, w1), np.outer(w1, w2)]
    mats = []
    for qi in q:
        mats += [qi.real, qi.imag]
    # MATLAB's u(:) is column-major; so is the meshgrid point list.
    big_m = np.stack([mm.flatten(order="F") for mm in mats])
    v_mat = np.eye(8)
    if decorr:
        xp, yp = np.meshgrid(np.arange(1, m + 1), np.arange(1, m + 1))
        pp = np.stack([xp.flatten(order="F"), yp.flatten(order="F")], axis=1).astype(np.float64)
        dd = np.sqrt(((pp[:, None, :] - pp[None, :, :]) ** 2).sum(-1))
        c = rho**dd
        d = big_m @ c @ big_m.T
        a = np.diag([1.000007, 1.000006, 1.000005, 1.000004, 1.000003, 1.000002, 1.000001, 1])
        _, _, vh = np.linalg.svd(a @ d @ a)
        v_mat = vh.T
        ii = np.argmax(np.abs(v_mat), axis=0)
        signs = 1 - 2 * (v_mat[ii, np.arange(8)] < -np.finfo(float).eps)
        v_mat = v_mat @ np.diag(signs)
        freq = (v_mat.T @ freq.reshape(-1, 8).T).T.reshape(freq.shape)
    code = np.zeros(freq.shape[:2], np.int64)
    for i in range(8):
        code += (freq[:, :, i] > 0).astype(np.int64) << i
    filt = np.stack([np.abs((v_mat[:, j, None] * big_m).sum(0)).sum() for j in range(8)])
    return code.astype(np.uint8), freq, 255.0 * filt


def _check_lpq(got: np.ndarray, img: np.ndarray, m: int, decorr: bool, fe: int) -> int:
    """Interior of ``got`` against lpq.m bit by bit.

    Components that are 0 in exact arithmetic come out of this lpq.m
    transcription as rounding noise (measured up to 6e-12 of the bound
    255·‖filter‖₁) with a random sign; chromaseg gives them bit 0 (its
    guard is 1e-11 of the bound). Genuine non-zero components measured
    here are all above 1e-9 of the bound (the whitening's A perturbation
    makes some that small). So: |v| > 1e-10·bound must match lpq.m,
    |v| < 1e-11·bound must give 0, and the count of bits in between is
    returned (it should be ~0)."""
    want, freq, bound = lpq_m(img, m, decorr, fe)
    r = (m - 1) // 2
    inner = got[r : got.shape[0] - r, r : got.shape[1] - r]
    assert inner.shape == want.shape
    ambiguous = 0
    for j in range(8):
        gb = (inner >> j) & 1
        wb = (want >> j) & 1
        v = freq[:, :, j]
        clear = np.abs(v) > 1e-10 * bound[j]
        zero = np.abs(v) < 1e-11 * bound[j]
        np.testing.assert_array_equal(gb[clear], wb[clear], err_msg=f"bit {j} m={m} decorr={decorr} freqestim={fe}")
        assert (gb[zero] == 0).all()
        ambiguous += int((~clear & ~zero).sum())
    return ambiguous


@pytest.mark.parametrize("freq_estimation,fe", [("uniform", 1), ("gaussian", 2), ("derivative", 3)])
@pytest.mark.parametrize("decorrelate", [False, True])
def test_lpq_interior_matches_lpq_m(rng: np.random.Generator, freq_estimation: str, fe: int, decorrelate: bool) -> None:
    ambiguous = total = 0
    for m in (3, 5, 7, 9):
        for img in _images(rng):
            if min(img.shape) < m:
                continue
            for mode in ("nearest", "constant"):
                got = lpq(img, m, decorrelate=decorrelate, freq_estimation=freq_estimation, mode=mode)
                assert got.shape == img.shape and got.dtype == np.uint8
                ambiguous += _check_lpq(got, img, m, decorrelate, fe)
                total += 8 * got.size
    assert ambiguous <= 1e-4 * total


def test_lpq_border_rules(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (12, 14), dtype=np.uint8)
    for m in (3, 5):
        r = (m - 1) // 2
        for mode, pad in (("nearest", "edge"), ("constant", "constant")):
            padded = np.pad(img, r, mode=pad)
            got = lpq(img, m, mode=mode)
            # The full-size output is lpq.m's valid image of the padded image.
            want = lpq(padded, m)[r:-r, r:-r]
            np.testing.assert_array_equal(got, want)
            _check_lpq(got, img, m, True, 1)


def test_lpq_flat_and_whitening_cache() -> None:
    assert (lpq(np.full((7, 9), 123, np.uint8)) == 0).all()
    for fe in ("uniform", "gaussian", "derivative"):
        assert (lpq(np.full((9, 9), 5, np.uint8), 5, freq_estimation=fe) == 0).all()
    v = tx._lpq_whitening(3, 0.9, "uniform")
    assert v is tx._lpq_whitening(3, 0.9, "uniform")
    np.testing.assert_allclose(v.T @ v, np.eye(8), atol=1e-10)
    assert lpq_bins() == (1, 256) and lpq_bins(7, decorrelate=False) == (1, 256)


# ------------------------------------------------------------------ SDH

# (drow, dcol) and the graycomatrix (distance, angle) that pairs the same pixels.
_SDH_CASES = [((0, 1), 1, 0.0), ((1, 1), 1, np.pi / 4), ((1, 0), 1, np.pi / 2), ((1, -1), 1, 3 * np.pi / 4),
              ((0, 2), 2, 0.0), ((2, 0), 2, np.pi / 2)]


def _inside(h: int, w: int, dr: int, dc: int) -> np.ndarray:
    r, c = np.mgrid[0:h, 0:w]
    return (r + dr >= 0) & (r + dr < h) & (c + dc >= 0) & (c + dc < w)


def _marginals(glcm: np.ndarray, g: int) -> tuple[np.ndarray, np.ndarray]:
    i, j = np.mgrid[0:g, 0:g]
    ps = np.bincount((i + j).ravel(), weights=glcm.ravel(), minlength=2 * g - 1)
    pd = np.bincount((i - j + g - 1).ravel(), weights=glcm.ravel(), minlength=2 * g - 1)
    return ps, pd


@pytest.mark.parametrize("levels", [2, 16, 32, 128, 129, 256])
def test_sdh_histograms_are_graycomatrix_marginals(rng: np.random.Generator, levels: int) -> None:
    img = rng.integers(0, 256, (23, 29), dtype=np.uint8)
    q = ((img.astype(np.int64) * levels) >> 8).astype(np.uint8 if levels <= 256 else np.uint16)
    disp = [d for d, _, _ in _SDH_CASES]
    for mode in ("nearest", "constant"):
        codes = sdh(img, disp, levels, mode=mode)
        assert codes.shape == (23, 29, 2 * len(disp))
        assert codes.dtype == (np.uint8 if 2 * levels - 1 <= 256 else np.uint16)
        assert sdh_bins(disp, levels) == (2 * len(disp), 2 * levels - 1)
        for k, ((dr, dc), dist, angle) in enumerate(_SDH_CASES):
            glcm = graycomatrix(q, [dist], [angle], levels=levels, symmetric=False, normed=False)[:, :, 0, 0]
            ps, pd = _marginals(glcm.astype(np.float64), levels)
            inside = _inside(*img.shape, dr, dc)
            hs = np.bincount(codes[:, :, 2 * k][inside].astype(np.int64), minlength=2 * levels - 1)
            hd = np.bincount(codes[:, :, 2 * k + 1][inside].astype(np.int64), minlength=2 * levels - 1)
            np.testing.assert_array_equal(hs, ps)
            np.testing.assert_array_equal(hd, pd)


def test_sdh_partners_outside_the_image(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (7, 9), dtype=np.uint8)
    g = 32
    q = (img.astype(np.int64) * g) >> 8
    for dr, dc in [(0, 1), (-2, 3), (1, -1), (5, 0), (0, -40)]:
        for mode in ("nearest", "constant"):
            codes = sdh(img, [(dr, dc)], g, mode=mode).astype(np.int64)
            r, c = np.mgrid[0:7, 0:9]
            pr, pc = r + dr, c + dc
            inside = (pr >= 0) & (pr < 7) & (pc >= 0) & (pc < 9)
            partner = q[np.clip(pr, 0, 6), np.clip(pc, 0, 8)]
            if mode == "constant":
                partner = np.where(inside, partner, 0)
            np.testing.assert_array_equal(codes[:, :, 0], q + partner)
            np.testing.assert_array_equal(codes[:, :, 1], q - partner + g - 1)


def features_ref(ps: np.ndarray, pd: np.ndarray, g: int) -> dict[str, float]:
    """Unser's nine features from normalised marginals (sheet D.10)."""
    out: dict[str, float] = {}
    i = np.arange(2 * g - 1)
    j = np.arange(-(g - 1), g)
    mu = 0.5 * sum(i[k] * ps[k] for k in range(len(ps)))
    out["mean"] = mu
    a = sum((i[k] - 2 * mu) ** 2 * ps[k] for k in range(len(ps)))
    b = sum(j[k] ** 2 * pd[k] for k in range(len(pd)))
    out["variance"] = 0.5 * (a + b)
    out["energy"] = float((ps**2).sum() * (pd**2).sum())
    out["correlation"] = 0.5 * (a - b)
    out["entropy"] = -sum(p * np.log(p) for p in ps if p > 0) - sum(p * np.log(p) for p in pd if p > 0)
    out["contrast"] = b
    out["homogeneity"] = sum(pd[k] / (1 + j[k] ** 2) for k in range(len(pd)))
    out["cluster_shade"] = sum((i[k] - 2 * mu) ** 3 * ps[k] for k in range(len(ps)))
    out["cluster_prominence"] = sum((i[k] - 2 * mu) ** 4 * ps[k] for k in range(len(ps)))
    return out


@pytest.mark.parametrize("levels", [8, 256])
def test_sdh_features_against_graycomatrix_marginals(rng: np.random.Generator, levels: int) -> None:
    img = np.clip(rng.normal(120, 40, (31, 27)), 0, 255).astype(np.uint8)
    q = ((img.astype(np.int64) * levels) >> 8).astype(np.uint8)
    for (dr, dc), dist, angle in _SDH_CASES:
        glcm = graycomatrix(q, [dist], [angle], levels=levels, symmetric=False, normed=True)[:, :, 0, 0]
        ps, pd = _marginals(glcm, levels)
        got = sdh_features(img, (dr, dc), levels)
        want = features_ref(ps, pd, levels)
        assert set(got) == set(want)
        for k in want:
            assert got[k] == pytest.approx(want[k], rel=1e-9, abs=1e-9), k


def test_sdh_features_mask(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (15, 17), dtype=np.uint8)
    mask = rng.random((15, 17)) > 0.3
    g = 16
    q = (img.astype(np.int64) * g) >> 8
    for dr, dc in [(0, 1), (1, -1), (-2, 0)]:
        sums, diffs = [], []
        for r in range(15):
            for c in range(17):
                pr, pc = r + dr, c + dc
                if 0 <= pr < 15 and 0 <= pc < 17 and mask[r, c] and mask[pr, pc]:
                    sums.append(q[r, c] + q[pr, pc])
                    diffs.append(q[r, c] - q[pr, pc] + g - 1)
        ps = np.bincount(sums, minlength=2 * g - 1) / len(sums)
        pd = np.bincount(diffs, minlength=2 * g - 1) / len(diffs)
        got = sdh_features(img, (dr, dc), g, mask=mask)
        want = features_ref(ps, pd, g)
        for k in want:
            assert got[k] == pytest.approx(want[k], rel=1e-9, abs=1e-9), k
    with pytest.raises(InvalidInputError):
        sdh_features(img, (0, 1), mask=np.zeros((15, 17), bool))
    with pytest.raises(InvalidInputError):
        sdh_features(np.zeros((1, 1), np.uint8), (0, 1))
    with pytest.raises(InvalidInputError):
        sdh_features(img, (0, 1), mask=np.ones((3, 3), bool))


# ------------------------------------------------- layout, dtypes, degenerate

_CALLS = {
    "ldp": (lambda im, **kw: ldp(im, **kw), 4),
    "lpq": (lambda im, **kw: lpq(im, **kw), 1),
    "lpq5g": (lambda im, **kw: lpq(im, 5, freq_estimation="gaussian", **kw), 1),
    "sdh": (lambda im, **kw: sdh(im, **kw), 8),
    "sdh1": (lambda im, **kw: sdh(im, [(2, -1)], 200, **kw), 2),
}


@pytest.mark.parametrize("name", list(_CALLS))
def test_colour_layout_is_channel_major(rng: np.random.Generator, name: str) -> None:
    call, k = _CALLS[name]
    rgb = rng.integers(0, 256, (13, 11, 3), dtype=np.uint8)
    out = call(rgb, channel_axis=-1)
    assert out.shape == (13, 11, 3 * k)
    for c in range(3):
        grey = call(np.ascontiguousarray(rgb[:, :, c]))
        grey = grey[:, :, None] if grey.ndim == 2 else grey
        np.testing.assert_array_equal(out[:, :, c * k : (c + 1) * k], grey)
    # Channels first gives the same codes.
    np.testing.assert_array_equal(call(np.moveaxis(rgb, -1, 0), channel_axis=0), out)
    # Four channels work too.
    four = rng.integers(0, 256, (5, 6, 4), dtype=np.uint8)
    assert call(four, channel_axis=2).shape == (5, 6, 4 * k)


@pytest.mark.parametrize("name", list(_CALLS))
def test_input_dtypes(rng: np.random.Generator, name: str) -> None:
    call, _ = _CALLS[name]
    img = rng.integers(0, 256, (9, 10), dtype=np.uint8)
    want = call(img)
    for dt in (np.uint16, np.int16, np.int32, np.int64, np.uint64):
        np.testing.assert_array_equal(call(img.astype(dt)), want)
    # Unit floats map to floor(255 v + 0.5).
    for dt in (np.float32, np.float64):
        np.testing.assert_array_equal(call((img / 255.0).astype(dt)), want)
    f = np.array([[0.0, 0.5, 1.0, 0.2, 0.9, 0.7]])
    np.testing.assert_array_equal(call(f), call(np.floor(f * 255 + 0.5).astype(np.uint8)))
    # Non-contiguous input.
    big = rng.integers(0, 256, (18, 20), dtype=np.uint8)
    np.testing.assert_array_equal(call(big[::2, ::2]), call(np.ascontiguousarray(big[::2, ::2])))


@pytest.mark.parametrize("name", list(_CALLS))
@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (8, 1), (2, 2)])
def test_degenerate_shapes(rng: np.random.Generator, name: str, shape: tuple[int, int]) -> None:
    call, k = _CALLS[name]
    img = rng.integers(0, 256, shape, dtype=np.uint8)
    out = call(img)
    assert out.shape == (shape if k == 1 else shape + (k,))
    for mode in ("nearest", "constant"):
        call(img, mode=mode)
    if name == "ldp":
        for strict in (False, True):
            np.testing.assert_array_equal(ldp(img, strict=strict), ldp_ref(img, strict, "nearest"))
    if name == "lpq":
        # A single pixel replicated is a flat image: code 0.
        if shape == (1, 1):
            assert int(out[0, 0]) == 0
        # The output is lpq.m's valid image of the edge-padded image.
        padded = np.pad(img, 1, mode="edge")
        want, freq, bound = lpq_m(padded, 3, True, 1)
        clear = np.abs(freq) > 1e-10 * bound
        bits = (out[..., None] >> np.arange(8)) & 1
        wbits = (want[..., None] >> np.arange(8)) & 1
        np.testing.assert_array_equal(bits[clear], wbits[clear])


def test_results_do_not_depend_on_threads(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (300, 230, 3), dtype=np.uint8)
    before = chromaseg.get_num_threads()
    try:
        outs = []
        for n in (1, 3):
            chromaseg.set_num_threads(n)
            outs.append([ldp(img, channel_axis=-1), lpq(img, channel_axis=-1), sdh(img, channel_axis=-1)])
        for a, b in zip(*outs):
            np.testing.assert_array_equal(a, b)
    finally:
        chromaseg.set_num_threads(before)


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize("name", list(_CALLS))
def test_bad_images_raise(name: str) -> None:
    call, _ = _CALLS[name]
    with pytest.raises(InvalidDtypeError):
        call(np.zeros((4, 4), bool))
    with pytest.raises(InvalidDtypeError):
        call(np.zeros((4, 4), complex))
    with pytest.raises(InvalidInputError, match="0..255"):
        call(np.full((4, 4), 256, np.int32))
    with pytest.raises(InvalidInputError, match="-1..3"):
        call(np.array([[-1, 3]], np.int64))
    with pytest.raises(InvalidInputError, match="finite"):
        call(np.array([[0.5, np.nan]]))
    with pytest.raises(InvalidInputError, match=r"\[0, 1\]"):
        call(np.array([[0.5, 1.5]]))
    with pytest.raises(InvalidInputError, match="empty"):
        call(np.zeros((0, 4), np.uint8))
    with pytest.raises(InvalidInputError, match="channel_axis"):
        call(np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(InvalidInputError, match="channel_axis"):
        call(np.zeros((4, 4), np.uint8), channel_axis=-1)
    with pytest.raises(InvalidInputError, match="channel_axis"):
        call(np.zeros((4, 4, 3), np.uint8), channel_axis=3)
    with pytest.raises(InvalidInputError):
        call(np.zeros((4,), np.uint8))
    with pytest.raises(InvalidInputError, match="mode"):
        call(np.zeros((4, 4), np.uint8), mode="reflect")


def test_bad_parameters_raise() -> None:
    img = np.zeros((6, 6), np.uint8)
    with pytest.raises(InvalidInputError, match="strict"):
        ldp(img, strict="yes")
    for window in (1, 2, 4, 0, -3, 103, 3.0, True):
        with pytest.raises(InvalidInputError, match="window"):
            lpq(img, window)
        with pytest.raises(InvalidInputError, match="window"):
            lpq_bins(window)
    for rho in (0.0, 1.0, -0.5, float("nan"), "0.9"):
        with pytest.raises(InvalidInputError, match="rho"):
            lpq(img, rho=rho)
    with pytest.raises(InvalidInputError, match="freq_estimation"):
        lpq(img, freq_estimation="fft")
    with pytest.raises(InvalidInputError, match="decorrelate"):
        lpq(img, decorrelate=1)
    for levels in (1, 0, 257, 2.5, True):
        with pytest.raises(InvalidInputError, match="levels"):
            sdh(img, levels=levels)
        with pytest.raises(InvalidInputError, match="levels"):
            sdh_features(img, levels=levels)
    for disp in ([], [(0, 0)], [(1,)], [(1, 2, 3)], [(0.5, 1)], "ab", 5, [(True, 1)], [(2**40, 0)]):
        with pytest.raises(InvalidInputError, match="displacement"):
            sdh(img, disp)
        with pytest.raises(InvalidInputError, match="displacement"):
            sdh_bins(disp)
    with pytest.raises(InvalidInputError, match="displacement"):
        sdh_features(img, (0, 0))
    with pytest.raises(InvalidInputError, match="displacement"):
        sdh_features(img, (0, 6))  # no pair inside a 6-wide image
    with pytest.raises(InvalidInputError):
        sdh_features(np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(chromaseg.ChromasegError):
        ldp_bins(mode="wrap")


def test_docstring_examples() -> None:
    result = doctest.testmod(tx, optionflags=doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.attempted > 0 and result.failed == 0
