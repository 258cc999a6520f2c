"""chromaseg.texture (LBP family) against scikit-image and slow numpy
transcriptions of the algorithm sheet (section D), written here from the
formulas and independent of the Rust code."""

from __future__ import annotations

import doctest
import math

import numpy as np
import pytest
from skimage.feature import local_binary_pattern

import chromaseg.regions
import chromaseg.texture as tex
from chromaseg.errors import ChromasegError, InvalidDtypeError, InvalidInputError

MODES = ["nearest", "constant"]
NP_PAD = {"nearest": "edge", "constant": "constant"}

# ------------------------------------------------------------ references


def noisy_image(rng: np.random.Generator, h: int, w: int, lo: int = 0, hi: int = 256) -> np.ndarray:
    """Random uint8 texture: a smooth ramp plus uniform noise."""
    ramp = np.add.outer(np.linspace(0, 60, h), np.linspace(0, 40, w))
    noise = rng.integers(lo, hi, (h, w))
    return np.clip(noise + ramp - 50, 0, 255).astype(np.uint8)


def offsets5(P: int, R: float) -> list[tuple[int, int]]:
    """Neighbour offsets (row, col) in units of 1e-5, as scikit-image rounds
    them: row -R sin(2 pi p / P), column R cos(2 pi p / P)."""
    out = []
    for p in range(P):
        a = 2 * np.pi * p / P
        out.append((int(np.rint(-R * np.sin(a) * 1e5)), int(np.rint(R * np.cos(a) * 1e5))))
    return out


def exact_samples(img: np.ndarray, P: int, R: float, mode: str) -> np.ndarray:
    """(H, W, P) int64 bilinear samples scaled by 1e10 (exact integers)."""
    img = img.astype(np.int64)
    h, w = img.shape
    m = int(math.ceil(R)) + 2
    pad = np.pad(img, m, mode=NP_PAD[mode])
    out = np.zeros((h, w, P), np.int64)
    for p, (nr, nc) in enumerate(offsets5(P, R)):
        r0, fr = divmod(nr, 100000)
        c0, fc = divmod(nc, 100000)
        for dy, wy in ((r0, 100000 - fr), (r0 + 1, fr)):
            for dx, wx in ((c0, 100000 - fc), (c0 + 1, fc)):
                out[:, :, p] += wy * wx * pad[m + dy : m + dy + h, m + dx : m + dx + w]
    return out


def exact_lbp_bits(img: np.ndarray, P: int, R: float, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """(bits (H, W, P), tie mask (H, W)): bit p = [g_p >= g_c], exactly."""
    s = exact_samples(img, P, R, mode)
    c = img.astype(np.int64)[:, :, None] * 10**10
    return (s >= c).astype(np.int64), (s == c).any(axis=2)


def pack(bits: np.ndarray) -> np.ndarray:
    return (bits << np.arange(bits.shape[-1])).sum(axis=-1)


def oulu_u2_table(P: int) -> np.ndarray:
    """Oulu getmapping(P, 'u2'), transcribed from its definition: uniform
    codes (<= 2 circular transitions, counted as the ones of x XOR rotl(x))
    get 0, 1, 2, ... in increasing code order, the rest P(P-1)+2."""
    table = np.zeros(2**P, np.int64)
    index = 0
    for i in range(2**P):
        j = ((i << 1) & (2**P - 1)) | (i >> (P - 1))
        if bin(i ^ j).count("1") <= 2:
            table[i] = index
            index += 1
        else:
            table[i] = P * (P - 1) + 2
    assert index == P * (P - 1) + 2
    return table


SQUARE = [(0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0), (1, 1)]


def square_diffs(img: np.ndarray, mode: str, r: int = 1) -> np.ndarray:
    """(H, W, 8) int64: g_p - g_c over the square neighbours at distance r."""
    img = img.astype(np.int64)
    h, w = img.shape
    pad = np.pad(img, r, mode=NP_PAD[mode])
    return np.stack([pad[r + dy * r : r + dy * r + h, r + dx * r : r + dx * r + w] - img for dy, dx in SQUARE], axis=2)


def ref_ltp(img, t, mode):
    d = square_diffs(img, mode)
    return np.stack([pack(d >= t), pack(d <= -t)], axis=2)


def ref_iltp(img, t, mode):
    """q >= mu + t and q <= mu - t, multiplied by 9 (mu = S / 9) to stay exact."""
    img64 = img.astype(np.int64)
    h, w = img.shape
    pad = np.pad(img64, 1, mode=NP_PAD[mode])
    vals = np.stack([pad[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] for dy, dx in SQUARE] + [img64], axis=2)
    dev = 9 * vals - vals.sum(axis=2, keepdims=True)
    return np.stack([pack(dev >= 9 * t), pack(dev <= -9 * t)], axis=2)


def ref_lqp(img, t1, t2, mode):
    d = square_diffs(img, mode)
    q = np.zeros_like(d)
    q[d >= t2] = 2
    q[(d >= t1) & (d < t2)] = 1
    q[(d <= -t1) & (d > -t2)] = -1
    q[d <= -t2] = -2
    return np.stack([pack(q == k) for k in (2, 1, -1, -2)], axis=2)


def ref_lbp3d(img, step, mode):
    d = square_diffs(img, mode)
    m = np.minimum(np.abs(d) // step, 7)
    return np.stack([pack(d >= 0), pack((m >> 2) & 1), pack((m >> 1) & 1), pack(m & 1)], axis=2)


def ref_cs_lbp(img, P, R, T, mode):
    s = exact_samples(img, P, R, mode)
    half = P // 2
    diff = s[:, :, :half] - s[:, :, half:]
    return pack(diff > round(T * 10**10))


def ref_oc_lbp(img, P, R, mode):
    bits, _ = exact_lbp_bits(img, P, R, mode)
    g = P // 4
    return np.stack([pack(bits[:, :, [i + j * g for j in range(4)]]) for i in range(g)], axis=2)


# ------------------------------------------------------------------- LBP


@pytest.mark.parametrize("P,R", [(8, 1), (8, 1.5), (8, 2), (4, 1), (12, 1.5), (16, 2)])
@pytest.mark.parametrize("method", ["default", "ror", "uniform", "nri_uniform"])
def test_lbp_matches_skimage(rng, P, R, method) -> None:
    for h, w in [(37, 45), (9, 64)]:
        img = noisy_image(rng, h, w)
        ref = local_binary_pattern(img, P, R, method)
        out = tex.lbp(img, P, R, method, mode="constant")
        assert out.shape == img.shape and out.dtype == (np.uint8 if tex.lbp_bins(P, R, method)[1] <= 256 else np.uint16)
        bits, tie = exact_lbp_bits(img, P, R, "constant")
        differ = out != ref
        # scikit-image's float rounding decides exact ties either way; nowhere else may we differ.
        assert not (differ & ~tie).any()
        assert differ.sum() <= 0.01 * img.size
        if method == "default":
            np.testing.assert_array_equal(out, pack(bits))


def test_lbp_exact_ties_set_the_bit(rng) -> None:
    """Low-contrast noise (many exact ties with symmetric weights, R = 1.5):
    the exact reference everywhere, scikit-image away from the ties."""
    img = rng.integers(100, 104, (60, 70)).astype(np.uint8)
    for P, R in [(8, 1.5), (8, 1), (8, 2)]:
        bits, tie = exact_lbp_bits(img, P, R, "constant")
        assert tie.any()
        out = tex.lbp(img, P, R, mode="constant")
        np.testing.assert_array_equal(out, pack(bits))
        ref = local_binary_pattern(img, P, R, "default")
        assert not ((out != ref) & ~tie).any()


@pytest.mark.parametrize("P,R", [(8, 1), (8, 1.5), (8, 2)])
def test_lbp_nearest_is_skimage_on_an_edge_padded_image(rng, P, R) -> None:
    img = noisy_image(rng, 23, 31)
    m = int(math.ceil(R)) + 1
    for method in ["default", "uniform", "nri_uniform"]:
        ref = local_binary_pattern(np.pad(img, m, mode="edge"), P, R, method)[m:-m, m:-m]
        out = tex.lbp(img, P, R, method, mode="nearest")
        _, tie = exact_lbp_bits(img, P, R, "nearest")
        assert not ((out != ref) & ~tie).any()
    bits, _ = exact_lbp_bits(img, P, R, "nearest")
    np.testing.assert_array_equal(tex.lbp(img, P, R), pack(bits))


@pytest.mark.parametrize("P", [8, 4, 12])
def test_lbp_u2_is_the_oulu_table_and_a_permutation_of_nri(rng, P) -> None:
    img = noisy_image(rng, 40, 40)
    table = oulu_u2_table(P)
    raw = tex.lbp(img, P, 1.5, mode="constant").astype(np.int64)
    u2 = tex.lbp(img, P, 1.5, "u2", mode="constant")
    np.testing.assert_array_equal(u2, table[raw])
    nri = tex.lbp(img, P, 1.5, "nri_uniform", mode="constant")
    pairs = set(zip(u2.ravel().tolist(), nri.ravel().tolist()))
    assert len({a for a, _ in pairs}) == len(pairs) == len({b for _, b in pairs})  # a bijection
    # The sheet's spot checks for P = 8: code 2 -> Oulu 2 / skimage 8, code 8 -> 7 / 6.
    if P == 8:
        assert (table[2], table[8]) == (2, 7)
        assert tex.lbp_bins(8, method="u2") == (1, 59)


def test_lbp_u2_labels_on_every_code() -> None:
    """Every 8-bit pattern, realised as a 3x3 square neighbourhood: u2 and
    nri labels against the Oulu table and scikit-image's square-free ones."""
    table = oulu_u2_table(8)
    codes = np.arange(256)
    img = np.zeros((3 * 256, 3), np.uint8)
    for k in codes:
        blk = np.full((3, 3), 100, np.uint8)
        for p, (dy, dx) in enumerate(SQUARE):
            blk[1 + dy, 1 + dx] = 120 if (k >> p) & 1 else 80
        img[3 * k : 3 * k + 3] = blk
    centre = slice(1, None, 3)
    raw = tex.lbp(img, sampling="square")[centre, 1]
    np.testing.assert_array_equal(raw, codes)
    np.testing.assert_array_equal(tex.lbp(img, method="u2", sampling="square")[centre, 1], table[codes])
    assert len(set(tex.lbp(img, method="ror", sampling="square")[centre, 1].tolist())) == 36
    assert sorted(set(tex.lbp(img, method="uniform", sampling="square")[centre, 1].tolist())) == list(range(10))


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("R", [1, 2])
def test_lbp_square_matches_numpy(rng, mode, R) -> None:
    img = noisy_image(rng, 19, 26)
    ref = pack(square_diffs(img, mode, R) >= 0)
    np.testing.assert_array_equal(tex.lbp(img, 8, R, sampling="square", mode=mode), ref)
    # The square operator is not the interpolated one.
    assert (tex.lbp(img, sampling="square") != tex.lbp(img)).mean() > 0.2


# ------------------------------------------------------ other descriptors


@pytest.mark.parametrize("mode", MODES)
def test_square_family_matches_numpy(rng, mode) -> None:
    for h, w, lo, hi in [(21, 17, 0, 256), (15, 30, 120, 131), (1, 1, 0, 256), (1, 9, 0, 256), (9, 1, 0, 256)]:
        img = noisy_image(rng, h, w, lo, hi)
        for t in [0, 1, 5, 2.5, 300]:
            np.testing.assert_array_equal(tex.ltp(img, t, mode=mode), ref_ltp(img, math.ceil(t), mode))
            np.testing.assert_array_equal(tex.iltp(img, t, mode=mode), ref_iltp(img, t, mode))
        u2 = oulu_u2_table(8)
        np.testing.assert_array_equal(tex.ltp(img, 5, mapping="u2", mode=mode), u2[ref_ltp(img, 5, mode)])
        for t1, t2 in [(3, 10), (1, 2), (2.5, 7.2), (5, 300)]:
            np.testing.assert_array_equal(tex.lqp(img, (t1, t2), mode=mode), ref_lqp(img, math.ceil(t1), math.ceil(t2), mode))
        for step in [1, 2, 5, 40]:
            np.testing.assert_array_equal(tex.lbp3d(img, step, mode=mode), ref_lbp3d(img, step, mode))


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("P,R", [(8, 1), (8, 1.5), (4, 2), (12, 2), (16, 1)])
def test_circular_family_matches_numpy(rng, mode, P, R) -> None:
    for h, w, lo, hi in [(23, 19, 0, 256), (17, 21, 100, 104), (1, 1, 0, 256), (1, 7, 0, 256), (7, 1, 0, 256)]:
        img = noisy_image(rng, h, w, lo, hi)
        for T in [0, 2.5, 7]:
            np.testing.assert_array_equal(tex.cs_lbp(img, P, R, T, mode=mode), ref_cs_lbp(img, P, R, T, mode))
        bits, _ = exact_lbp_bits(img, P, R, mode)
        np.testing.assert_array_equal(tex.lbp(img, P, R, mode=mode), pack(bits))
        if P % 4 == 0:
            ref = ref_oc_lbp(img, P, R, mode)
            out = tex.oc_lbp(img, P, R, mode=mode)
            np.testing.assert_array_equal(out, ref[:, :, 0] if P == 4 else ref)


def test_oc_lbp_regroups_skimage_bits(rng) -> None:
    img = noisy_image(rng, 30, 30)
    code = local_binary_pattern(img, 8, 1, "default").astype(np.int64)
    bits = (code[:, :, None] >> np.arange(8)) & 1
    ref = np.stack([pack(bits[:, :, [0, 2, 4, 6]]), pack(bits[:, :, [1, 3, 5, 7]])], axis=2)
    _, tie = exact_lbp_bits(img, 8, 1, "constant")
    out = tex.oc_lbp(img, mode="constant")
    assert not ((out != ref).any(axis=2) & ~tie).any()


# ----------------------------------------------- flat images and tie rules

ALL = {
    "lbp": (lambda a, **k: tex.lbp(a, **k), lambda v: 255),
    "lbp_uniform": (lambda a, **k: tex.lbp(a, method="uniform", **k), lambda v: 8),
    "cs_lbp": (lambda a, **k: tex.cs_lbp(a, **k), lambda v: 0),
    "oc_lbp": (lambda a, **k: tex.oc_lbp(a, **k), lambda v: [15, 15]),
    "ltp": (lambda a, **k: tex.ltp(a, **k), lambda v: [0, 0]),
    "ltp0": (lambda a, **k: tex.ltp(a, 0, **k), lambda v: [255, 255]),
    "iltp": (lambda a, **k: tex.iltp(a, **k), lambda v: [0, 0]),
    "iltp0": (lambda a, **k: tex.iltp(a, 0, **k), lambda v: [511, 511]),
    "lqp": (lambda a, **k: tex.lqp(a, **k), lambda v: [0, 0, 0, 0]),
    "lbp3d": (lambda a, **k: tex.lbp3d(a, **k), lambda v: [255, 0, 0, 0]),
}


@pytest.mark.parametrize("name", list(ALL))
@pytest.mark.parametrize("shape", [(1, 1), (1, 6), (6, 1), (5, 7)])
def test_flat_images(name, shape) -> None:
    f, expected = ALL[name]
    for v in [0, 77, 255]:
        img = np.full(shape, v, np.uint8)
        out = f(img)  # nearest: every neighbour equals the centre
        exp = np.asarray(expected(v))
        assert out.shape[:2] == shape
        assert (out.reshape(*shape, -1) == exp.reshape(-1)).all(), (name, v)
        c = f(img, mode="constant")
        assert c.shape == out.shape and c.dtype == out.dtype
        if v == 0:  # zero padding of a black image is still flat
            np.testing.assert_array_equal(c, out)


def test_constant_border_against_references() -> None:
    img = np.full((4, 5), 77, np.uint8)
    bits, _ = exact_lbp_bits(img, 8, 1, "constant")
    np.testing.assert_array_equal(tex.lbp(img, mode="constant"), pack(bits))
    np.testing.assert_array_equal(tex.lbp(img, mode="constant"), local_binary_pattern(img, 8, 1, "default"))
    np.testing.assert_array_equal(tex.ltp(img, mode="constant"), ref_ltp(img, 5, "constant"))
    np.testing.assert_array_equal(tex.lbp3d(img, mode="constant"), ref_lbp3d(img, 1, "constant"))


# ------------------------------------------------ colour layout and dtypes

DESCRIPTORS = {
    "lbp": lambda a, **k: tex.lbp(a, 8, 1.5, "u2", **k),
    "lbp16": lambda a, **k: tex.lbp(a, 16, 2, **k),
    "cs_lbp": lambda a, **k: tex.cs_lbp(a, 8, 1, 2, **k),
    "oc_lbp": lambda a, **k: tex.oc_lbp(a, **k),
    "ltp": lambda a, **k: tex.ltp(a, 5, mapping="u2", **k),
    "iltp": lambda a, **k: tex.iltp(a, 3, **k),
    "lqp": lambda a, **k: tex.lqp(a, (2, 6), **k),
    "lbp3d": lambda a, **k: tex.lbp3d(a, 2, **k),
}
BINS = {
    "lbp": tex.lbp_bins(8, 1.5, "u2"),
    "lbp16": tex.lbp_bins(16, 2),
    "cs_lbp": tex.cs_lbp_bins(8, 1, 2),
    "oc_lbp": tex.oc_lbp_bins(),
    "ltp": tex.ltp_bins(5, mapping="u2"),
    "iltp": tex.iltp_bins(3),
    "lqp": tex.lqp_bins((2, 6)),
    "lbp3d": tex.lbp3d_bins(2),
}


@pytest.mark.parametrize("name", list(DESCRIPTORS))
def test_colour_layout_is_channel_major(rng, name) -> None:
    f = DESCRIPTORS[name]
    rgb = np.stack([noisy_image(rng, 16, 21) for _ in range(3)], axis=2)
    out = f(rgb, channel_axis=-1)
    k, bins = BINS[name]
    assert out.shape == (16, 21, 3 * k)
    assert out.dtype == (np.uint8 if bins <= 256 else np.uint16)
    assert int(out.max()) < bins
    for c in range(3):
        grey = f(rgb[:, :, c]).reshape(16, 21, k)
        np.testing.assert_array_equal(out[:, :, c * k : (c + 1) * k], grey)
    np.testing.assert_array_equal(f(np.moveaxis(rgb, 2, 0), channel_axis=0), out)
    # Two channels, and the codes feed code_histograms with n_bins from *_bins.
    two = f(rgb[:, :, :2], channel_axis=2)
    assert two.shape == (16, 21, 2 * k)
    labels = (np.arange(16 * 21).reshape(16, 21) % 3).astype(np.int32)
    h = chromaseg.regions.code_histograms(labels, out.reshape(16, 21, -1), bins, normalize=False)
    assert h.shape == (3, 3 * k * bins) and h.sum() == out.size


@pytest.mark.parametrize("name", list(DESCRIPTORS))
def test_dtypes(rng, name) -> None:
    f = DESCRIPTORS[name]
    img = noisy_image(rng, 12, 14)
    ref = f(img)
    for dt in [np.uint16, np.int32, np.int64, np.int8 if img.max() < 128 else np.int16]:
        np.testing.assert_array_equal(f(img.astype(dt)), ref)
    for dt in [np.float32, np.float64]:
        np.testing.assert_array_equal(f(img.astype(dt) / 255), ref)
    # Floats are rounded half up to 8 bits.
    x = (np.arange(12 * 14).reshape(12, 14) % 256) / 255.0 + 0.4 / 255
    np.testing.assert_array_equal(f(x), f(np.floor(x * 255 + 0.5).astype(np.uint8)))
    np.testing.assert_array_equal(f(img.astype(np.float16) / 255), f(np.floor(img.astype(np.float16) / 255 * 255.0 + 0.5).astype(np.uint8)))
    # Non-contiguous views.
    big = noisy_image(rng, 24, 28)
    np.testing.assert_array_equal(f(big[::2, ::2]), f(np.ascontiguousarray(big[::2, ::2])))


@pytest.mark.parametrize("name", list(DESCRIPTORS))
def test_degenerate_shapes(rng, name) -> None:
    f = DESCRIPTORS[name]
    k = BINS[name][0]
    for shape in [(1, 1), (1, 8), (8, 1)]:
        img = noisy_image(rng, *shape)
        out = f(img)
        assert out.shape == (shape if k == 1 else (*shape, k))
        assert f(img[:, :, None], channel_axis=-1).shape == (*shape, k)


@pytest.mark.parametrize("name", list(DESCRIPTORS))
def test_bad_images(name) -> None:
    f = DESCRIPTORS[name]
    good = np.zeros((4, 4), np.uint8)
    with pytest.raises(InvalidDtypeError):
        f(good.astype(bool))
    with pytest.raises(InvalidDtypeError):
        f(good.astype(np.complex64))
    with pytest.raises(InvalidInputError, match="0..255"):
        f(np.full((4, 4), 300, np.uint16))
    with pytest.raises(InvalidInputError, match=r"\[-1, 0\]"):
        f(np.array([[-1, 0], [0, 0]], np.int16))
    with pytest.raises(InvalidInputError, match="finite"):
        f(np.array([[np.nan, 0.5]]))
    with pytest.raises(InvalidInputError, match=r"\[0, 1\]"):
        f(np.array([[1.5, 0.5]]))
    with pytest.raises(InvalidInputError):
        f(np.zeros((0, 4), np.uint8))
    with pytest.raises(InvalidInputError):
        f(np.zeros((4,), np.uint8))
    with pytest.raises(InvalidInputError, match="channel_axis"):
        f(np.zeros((4, 4, 3), np.uint8))  # 3-D without channel_axis
    with pytest.raises(InvalidInputError):
        f(good, channel_axis=-1)  # 2-D with channel_axis
    with pytest.raises(InvalidInputError):
        f(np.zeros((2, 2, 2, 2), np.uint8), channel_axis=-1)
    with pytest.raises(InvalidInputError):
        f(np.zeros((4, 4, 3), np.uint8), channel_axis=3)
    with pytest.raises(InvalidInputError):
        f(good, mode="reflect")
    with pytest.raises(InvalidInputError):
        f([[1, 2], [3]])


def test_bad_parameters() -> None:
    img = np.zeros((5, 5), np.uint8)
    bad_calls = [
        lambda: tex.lbp(img, 3),
        lambda: tex.lbp(img, 17),
        lambda: tex.lbp(img, 8.0),
        lambda: tex.lbp(img, True),
        lambda: tex.lbp(img, 8, 0),
        lambda: tex.lbp(img, 8, -1),
        lambda: tex.lbp(img, 8, float("nan")),
        lambda: tex.lbp(img, 8, 65),
        lambda: tex.lbp(img, 8, "1"),
        lambda: tex.lbp(img, 8, 1, "var"),
        lambda: tex.lbp(img, 8, 1, None),  # type: ignore[arg-type]
        lambda: tex.lbp(img, 12, 1, sampling="square"),
        lambda: tex.lbp(img, 8, 1.5, sampling="square"),
        lambda: tex.lbp(img, sampling="hexagonal"),
        lambda: tex.cs_lbp(img, 7),
        lambda: tex.cs_lbp(img, 8, 1, -1),
        lambda: tex.cs_lbp(img, 8, 1, float("inf")),
        lambda: tex.oc_lbp(img, 6),
        lambda: tex.ltp(img, -1),
        lambda: tex.ltp(img, float("nan")),
        lambda: tex.ltp(img, mapping="riu2"),
        lambda: tex.iltp(img, -0.5),
        lambda: tex.lqp(img, (0, 3)),
        lambda: tex.lqp(img, (5, 5)),
        lambda: tex.lqp(img, (6, 2)),
        lambda: tex.lqp(img, 3),
        lambda: tex.lqp(img, (1, 2, 3)),
        lambda: tex.lbp3d(img, 0),
        lambda: tex.lbp3d(img, 1.5),
        lambda: tex.lbp_bins(8, 1, "var"),
        lambda: tex.oc_lbp_bins(10),
        lambda: tex.ltp_bins(mapping="x"),
        lambda: tex.lqp_bins((2, 1)),
    ]
    for call in bad_calls:
        with pytest.raises(InvalidInputError):
            call()
    with pytest.raises(ChromasegError):
        tex.lbp(img, 8, 1, "Default")


def test_bins() -> None:
    assert tex.lbp_bins() == (1, 256)
    assert tex.lbp_bins(8, 1, "ror") == (1, 256)
    assert tex.lbp_bins(8, 1, "uniform") == (1, 10)
    assert tex.lbp_bins(8, 1, "nri_uniform") == tex.lbp_bins(8, 1, "u2") == (1, 59)
    assert tex.lbp_bins(16, 2) == (1, 65536)
    assert tex.cs_lbp_bins() == (1, 16) and tex.cs_lbp_bins(12) == (1, 64)
    assert tex.oc_lbp_bins() == (2, 16) and tex.oc_lbp_bins(16) == (4, 16)
    assert tex.ltp_bins(threshold=5) == (2, 256) and tex.ltp_bins(mapping="u2") == (2, 59)
    assert tex.iltp_bins() == (2, 512)
    assert tex.lqp_bins() == (4, 256)
    assert tex.lbp3d_bins() == (4, 256)
    # The same keyword arguments work for a descriptor and its *_bins.
    kw = dict(P=8, R=1.5, method="uniform", sampling="circular", mode="constant", channel_axis=None)
    assert tex.lbp_bins(**kw) == (1, 10)
    assert tex.lbp(np.zeros((3, 3), np.uint8), **kw).max() < 10


def test_many_threads_give_the_same_codes(rng) -> None:
    img = np.stack([noisy_image(rng, 300, 257) for _ in range(3)], axis=2)
    before = chromaseg.get_num_threads()
    try:
        outs = []
        for n in (1, 3, 8):
            chromaseg.set_num_threads(n)
            outs.append([f(img, channel_axis=-1) for f in DESCRIPTORS.values()])
    finally:
        chromaseg.set_num_threads(before if before else 0)
    for other in outs[1:]:
        for a, b in zip(outs[0], other):
            np.testing.assert_array_equal(a, b)


def test_docstring_examples() -> None:
    result = doctest.testmod(tex, optionflags=doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.attempted > 10 and result.failed == 0


def test_lbp_on_a_real_photo_matches_skimage() -> None:
    """scikit-image's camera photo (flat sky, textured ground)."""
    import skimage.data

    img = skimage.data.camera()[::2, ::2]
    for P, R, method in [(8, 1, "default"), (8, 1, "uniform"), (16, 2, "nri_uniform")]:
        out = tex.lbp(img, P, R, method, mode="constant")
        ref = local_binary_pattern(img, P, R, method)
        _, tie = exact_lbp_bits(img, P, R, "constant")
        assert not ((out != ref) & ~tie).any()
        assert (out != ref).mean() < 0.01
