"""Tests of chromaseg.color.invariant (the 21 colour invariants) and
chromaseg.color.exponential_transform (contract: /work/notes/api.md; sheet sections B, C)."""

from __future__ import annotations

import colorsys
import math

import cv2
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from skimage.exposure import equalize_hist

import chromaseg
import chromaseg.color as C
import sys
from pathlib import Path

# the project runs pytest with --import-mode=importlib: make tests/reference.py importable
sys.path.insert(0, str(Path(__file__).resolve().parent))
import reference as R  # noqa: E402

# derandomized (reproducible) and without an example database (no files written)
SETTINGS = settings(max_examples=50, deadline=None, derandomize=True, database=None)
NAMES = R.INVARIANT_NAMES
DEGENERATE = R.degenerate_images_unit()


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------

def inv(image, name, mask=None, **kw):
    return C.invariant(image, name, mask, **kw)


def assert_inv_close(got, ref, name, out_dtype, *, loose=False, exclude=None, mask=None):
    """Compare an invariant output (channels last) with its float64 reference.
    Angles (a1a2a3) and hue (hsl channel 0) are compared circularly; `exclude` is a
    boolean (M, N) or (M, N, K) array of entries not compared."""
    got = np.asarray(got, dtype=np.float64)
    assert got.shape == ref.shape, (got.shape, ref.shape)
    loose = loose or name == "comprehensive"
    rtol, atol = R.float_tolerance(out_dtype, np.abs(ref).max() if ref.size else 1.0, loose)
    keep = np.ones(ref.shape, dtype=bool)
    if exclude is not None:
        ex = np.asarray(exclude, dtype=bool)
        if ex.ndim == 2:
            ex = np.broadcast_to(ex[..., None], ref.shape)
        keep &= ~ex
    if name == "a1a2a3":
        d = R.circular_distance(got, ref, 2 * np.pi)
        assert (d[keep] <= atol + rtol * np.pi).all(), f"max angle error {d[keep].max()}"
        return
    if name == "hsl":
        d = R.circular_distance(got[..., 0], ref[..., 0], 1.0)
        assert (d[keep[..., 0]] <= atol).all(), f"max hue error {d[keep[..., 0]].max()}"
        got, ref, keep = got[..., 1:], ref[..., 1:], keep[..., 1:]
    np.testing.assert_allclose(got[keep], ref[keep], rtol=rtol, atol=atol)


def angle_exclusion(image, out_dtype, mask=None, window=None):
    """a1a2a3 entries whose atan2 arguments are both ~0 (the angle is rounding noise)."""
    cond = R.a1a2a3_conditioning(R.eight_bit_scale(image), mask, window)
    return cond < (1e-6 if np.dtype(out_dtype) == np.float64 else 1e-3)


def check_against_reference(image, name, mask=None, **kw):
    got = inv(image, name, mask, **kw)
    out_dtype = R.expected_float_dtype(np.asarray(image).dtype)
    assert got.dtype == out_dtype
    assert got.shape == image.shape[:2] + (R.INVARIANT_CHANNELS[name],)
    ref = R.invariant(image, name, mask, **kw)
    exclude = angle_exclusion(image, out_dtype, mask, kw.get("window")) \
        if name == "a1a2a3" else None
    assert_inv_close(got, ref, name, out_dtype, loose=kw.get("window") is not None,
                     exclude=exclude)
    return got


def random_mask(shape, seed, frac=0.6):
    rng = np.random.default_rng(seed)
    m = rng.random(shape) < frac
    m[0, 0] = True
    return m


def fisheye_mask(shape):
    M, N = shape
    y, x = np.mgrid[0:M, 0:N]
    r = min(M, N) / 2.0
    return (y - (M - 1) / 2) ** 2 + (x - (N - 1) / 2) ** 2 <= r * r


# --------------------------------------------------------------------------------------
# Registry
# --------------------------------------------------------------------------------------

def test_invariant_registry():
    assert tuple(C.INVARIANTS) == NAMES
    assert dict(C.INVARIANT_CHANNELS) == R.INVARIANT_CHANNELS


# --------------------------------------------------------------------------------------
# Each invariant vs its reference
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
@pytest.mark.parametrize("seed,shape", [(0, (13, 11, 3)), (1, (6, 17, 3))])
def test_random(name, dtype, seed, shape):
    img = R.random_image(shape, dtype, seed)
    check_against_reference(img, name)


@pytest.mark.parametrize("name", NAMES)
def test_random_float16(name):
    img = R.random_image((9, 8, 3), np.float16, 3)
    check_against_reference(img, name)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("dtype", [np.uint8, np.float64])
def test_larger_image(name, dtype):
    # large enough to be split over threads
    img = R.random_image((61, 53, 3), dtype, 5)
    check_against_reference(img, name)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
@pytest.mark.parametrize("image", list(DEGENERATE))
def test_degenerate(name, dtype, image):
    img = R.from_unit(DEGENERATE[image], dtype)
    got = check_against_reference(img, name)
    assert np.isfinite(got).all()


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("dtype", [np.uint8, np.float64])
def test_degenerate_windowed_and_masked_finite(name, dtype):
    img = R.from_unit(DEGENERATE["mixed"], dtype)
    mask = random_mask(img.shape[:2], 2)
    got = inv(img, name, mask, window=3 if name in ("affine", "a1a2a3") else None)
    assert np.isfinite(got).all()


@pytest.mark.parametrize("image", ["black", "white", "grey_half", "grey_awkward",
                                   "flat_red", "flat_cyan", "one_by_one"])
@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
def test_constant_images_known_values(image, dtype):
    img = R.from_unit(DEGENERATE[image], dtype)
    M, N = img.shape[:2]
    # a constant channel has std 0 -> affine / redcoord give 0, a1a2a3 atan2(0,0) = 0
    for name in ("affine", "redcoord", "a1a2a3"):
        out = inv(img, name)
        assert np.abs(out).max() <= 1e-6, (name, np.abs(out).max())
    # rank of a constant channel: every pixel counts all N pixels
    np.testing.assert_allclose(inv(img, "rgb_rank"), 1.0, atol=1e-7)
    # neighbourhood invariants of a constant image are 0
    for name in ("ccci", "m1m2m3", "m4m5m6"):
        assert np.abs(inv(img, name)).max() <= 1e-6, name


def test_grey_fallbacks_exact():
    img = np.zeros((2, 2, 3), dtype=np.uint8)
    img[0, 1] = 255
    img[1, 0] = 128
    img[1, 1] = 7
    third = np.full((2, 2, 3), 1 / 3)
    np.testing.assert_allclose(inv(img, "l1l2l3"), third, atol=1e-7)
    np.testing.assert_allclose(inv(img, "l4l5l6"), third, atol=1e-7)
    np.testing.assert_allclose(inv(img, "chromaticity"), third, atol=1e-7)
    l2 = inv(img, "l2")
    np.testing.assert_allclose(l2, np.full((2, 2, 3), 1 / math.sqrt(3)), atol=1e-7)
    mi = inv(img, "mintensity")
    assert np.array_equal(mi[0, 0], [0, 0, 0])
    np.testing.assert_allclose(mi.reshape(-1, 3)[1:], 1.0, atol=1e-7)
    c = inv(img, "c1c2c3")
    assert np.array_equal(c[0, 0], [0, 0, 0])
    np.testing.assert_allclose(c[1, 1], [np.pi / 4] * 3, atol=1e-6)
    hsl = inv(img, "hsl")
    np.testing.assert_allclose(hsl[..., :2], 0.0, atol=0)
    np.testing.assert_allclose(hsl[..., 2], [[0, 1], [128 / 255, 7 / 255]], atol=1e-6)


def test_primaries_known_values():
    img = (np.array(list(R.PRIMARIES.values()), dtype=np.float64) * 255).astype(np.uint8)[None]
    c = inv(img, "c1c2c3")[0]
    np.testing.assert_allclose(c[0], [np.pi / 2, 0, 0], atol=1e-6)           # red
    np.testing.assert_allclose(c[3], [0, np.pi / 4, np.pi / 4], atol=1e-6)   # cyan
    crcb = inv(img, "crcb")[0]
    np.testing.assert_allclose(crcb[0], [255.5, 128 - 0.168736 * 255], atol=1e-4)
    hsl = inv(img, "hsl")[0]
    np.testing.assert_allclose(hsl[:, 0], [0, 1 / 3, 2 / 3, 1 / 2, 5 / 6, 1 / 6], atol=1e-6)
    np.testing.assert_allclose(hsl[:, 1:], np.tile([1.0, 0.5], (6, 1)), atol=1e-6)


# --------------------------------------------------------------------------------------
# Options: window, offset, comprehensive parameters
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["affine", "a1a2a3"])
@pytest.mark.parametrize("window", [1, 3, 5, 7])
@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
def test_local_window(name, window, dtype):
    img = R.random_image((12, 10, 3), dtype, 8)
    check_against_reference(img, name, window=window)


def test_local_window_one_is_zero():
    img = R.random_image((6, 5, 3), np.float64, 8)
    assert np.array_equal(inv(img, "affine", window=1), np.zeros((6, 5, 3)))


@pytest.mark.parametrize("name", ["affine", "a1a2a3"])
def test_local_window_covering_image_equals_global(name):
    img = R.random_image((9, 7, 3), np.float64, 8)
    a = inv(img, name, window=19)
    b = inv(img, name)
    if name == "a1a2a3":
        assert (R.circular_distance(a, b, 2 * np.pi) < 1e-6).all()
    else:
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-6)
    assert np.abs(b).max() > 0.1   # not trivially zero


@pytest.mark.parametrize("dtype", [np.uint8, np.float64])
def test_local_window_flat_regions(dtype):
    u = np.full((10, 12, 3), 0.4)
    u[:, 6:] = (0.9, 0.2, 0.6)
    img = R.from_unit(u, dtype)
    got = inv(img, "affine", window=3)
    # windows that lie entirely in one flat half are flat -> 0; next to the edge they are not
    assert np.array_equal(got[:, :5], np.zeros((10, 5, 3)))
    assert np.array_equal(got[:, 7:], np.zeros((10, 5, 3)))
    assert (np.abs(got[:, 5:7]) > 0.1).all()
    check_against_reference(img, "affine", window=3)


def test_redcoord_is_always_global():
    img = R.random_image((9, 8, 3), np.float64, 2)
    np.testing.assert_allclose(inv(img, "redcoord", window=3), inv(img, "redcoord"),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(inv(img, "redcoord"), inv(img, "affine"), rtol=1e-12,
                               atol=1e-12)


@pytest.mark.parametrize("name", ["ccci", "m1m2m3", "m4m5m6"])
@pytest.mark.parametrize("offset", [1e-9, 0.5, 1.0, 10.0])
@pytest.mark.parametrize("dtype", [np.uint8, np.float64])
def test_offset(name, offset, dtype):
    img = R.random_image((8, 9, 3), dtype, 4)
    if offset < 1e-3:   # a tiny offset needs strictly positive values
        img = np.maximum(img, R.from_unit(np.full(img.shape, 0.05), dtype))
    check_against_reference(img, name, offset=offset)


def test_offset_changes_result():
    img = R.random_image((8, 9, 3), np.uint8, 4)
    a = inv(img, "ccci", offset=1.0)
    b = inv(img, "ccci", offset=10.0)
    assert np.abs(a - b).max() > 1e-3


@pytest.mark.parametrize("dtype", [np.uint8, np.float64])
@pytest.mark.parametrize("max_iter", [1, 2, 3, 10])
def test_comprehensive_max_iter(dtype, max_iter):
    img = R.random_image((7, 6, 3), dtype, 6)
    # a tolerance this small never stops the loop early: exactly max_iter iterations
    got = inv(img, "comprehensive", max_iter=max_iter, tolerance=1e-300)
    ref = R.invariant(img, "comprehensive", max_iter=max_iter, tolerance=1e-300)
    tol = 1e-10 if dtype == np.float64 else 1e-5
    np.testing.assert_allclose(got, ref, rtol=tol, atol=tol)


@pytest.mark.parametrize("tolerance", [1e-2, 1e-4, 1e-12])
def test_comprehensive_tolerance(tolerance):
    img = R.random_image((9, 6, 3), np.float64, 6)
    got = inv(img, "comprehensive", tolerance=tolerance, max_iter=500)
    ref = R.invariant(img, "comprehensive", tolerance=tolerance, max_iter=500)
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9)


def test_comprehensive_channel_sums():
    img = R.random_image((11, 9, 3), np.float64, 6)
    mask = random_mask((11, 9), 3)
    out = inv(img, "comprehensive", mask, tolerance=1e-12, max_iter=1000)
    # after step (ii) each channel sums to N/3 over the valid pixels, after step (i) each
    # pixel sums to ~1 at convergence
    np.testing.assert_allclose(out[mask].sum(axis=0), [mask.sum() / 3] * 3, rtol=1e-9)
    np.testing.assert_allclose(out[mask].sum(axis=1), 1.0, atol=1e-6)


@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
@pytest.mark.parametrize("masked", [False, True])
def test_comprehensive_log(dtype, masked):
    img = R.random_image((10, 9, 3), dtype, 12)
    img[0, 0] = 0
    mask = random_mask((10, 9), 4) if masked else None
    got = inv(img, "comprehensive", mask, method="log")
    ref = R.invariant(img, "comprehensive", mask, method="log")
    assert got.dtype == R.expected_float_dtype(dtype)
    assert_inv_close(got, ref, "comprehensive", got.dtype)
    iterative = inv(img, "comprehensive", mask)
    assert np.abs(iterative - got).max() > 1e-3   # the two methods are different


@pytest.mark.parametrize("image", list(DEGENERATE))
def test_comprehensive_log_degenerate(image):
    img = R.from_unit(DEGENERATE[image], np.uint8)
    got = inv(img, "comprehensive", method="log")
    assert np.isfinite(got).all()
    assert_inv_close(got, R.invariant(img, "comprehensive", method="log"), "comprehensive",
                     got.dtype)


# --------------------------------------------------------------------------------------
# Oracles
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("seed,shape", [(0, (13, 11)), (1, (40, 37)), (2, (1, 9)), (3, (5, 1))])
def test_rgb_rank_vs_equalize_hist(seed, shape):
    img = R.random_image(shape + (3,), np.uint8, seed)
    img[..., 2] //= 16    # many ties in one channel
    got = inv(img, "rgb_rank")
    for c in range(3):
        expected = equalize_hist(img[..., c])
        assert np.array_equal(got[..., c], expected.astype(got.dtype)), c


def test_rgb_rank_vs_equalize_hist_float64_input():
    img = R.random_image((20, 14, 3), np.uint8, 0)
    got = inv(img / 255.0, "rgb_rank")
    for c in range(3):
        np.testing.assert_allclose(got[..., c], equalize_hist(img[..., c]), atol=1e-15)


@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
def test_hsl_vs_colorsys(dtype):
    img = R.random_image((12, 10, 3), dtype, 3)
    img[0, 0] = R.from_unit([0.5, 0.5, 0.5], dtype)
    img[0, 1] = R.from_unit([1.0, 0.2, 0.2], dtype)
    got = inv(img, "hsl").astype(np.float64)
    u = R.unit_scale(img)
    tol = 1e-10 if dtype == np.float64 else 1e-5
    for idx in np.ndindex(*img.shape[:2]):
        h, l, s = colorsys.rgb_to_hls(*(float(v) for v in u[idx]))
        assert R.circular_distance(got[idx][0], h, 1.0) <= tol, idx
        assert abs(got[idx][1] - s) <= tol, idx      # our order is (H, S, L)
        assert abs(got[idx][2] - l) <= tol, idx


@pytest.mark.parametrize("seed", [0, 1])
def test_crcb_vs_opencv(seed):
    img = R.random_image((24, 19, 3), np.uint8, seed)
    img[0, :6] = (np.array(list(R.PRIMARIES.values())) * 255).astype(np.uint8)
    img[1, 0] = 0
    img[1, 1] = 255
    got = inv(img, "crcb")
    ycrcb = cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_RGB2YCrCb).astype(np.float64)
    diff = np.abs(got - ycrcb[..., 1:3])
    assert diff.max() <= 1.0, diff.max()
    # and exactly the formula
    check_against_reference(img, "crcb")


def test_crcgcb_and_o1o2_formulas_known_values():
    img = np.array([[[200, 100, 50]]], dtype=np.uint8)
    Y = 0.299 * 200 + 0.587 * 100 + 0.114 * 50
    np.testing.assert_allclose(inv(img, "crcgcb")[0, 0], [200 - Y, 100 - Y, 50 - Y], atol=1e-4)
    np.testing.assert_allclose(inv(img, "o1o2")[0, 0],
                               [100 / math.sqrt(2), 200 / math.sqrt(6)], atol=1e-4)


# --------------------------------------------------------------------------------------
# Masks
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("dtype", [np.uint8, np.float64])
@pytest.mark.parametrize("kind", ["random", "fisheye"])
def test_mask_vs_reference(name, dtype, kind):
    img = R.random_image((14, 12, 3), dtype, 13)
    mask = random_mask((14, 12), 5) if kind == "random" else fisheye_mask((14, 12))
    if kind == "fisheye":
        img[~mask] = 0   # the black area outside the lens
    check_against_reference(img, name, mask)


@pytest.mark.parametrize("name", ["affine", "a1a2a3"])
@pytest.mark.parametrize("dtype", [np.uint8, np.float64])
def test_mask_local_window_vs_reference(name, dtype):
    img = R.random_image((14, 12, 3), dtype, 13)
    mask = fisheye_mask((14, 12))
    img[~mask] = 0
    got = inv(img, name, mask, window=3)
    assert np.isfinite(got).all()
    ref = R.invariant(img, name, mask, window=3)
    _, empty = R.inv_affine_local(R.eight_bit_scale(img), 3, mask)
    exclude = empty[..., None] | np.zeros(got.shape, bool)
    if name == "a1a2a3":
        exclude = exclude | angle_exclusion(img, got.dtype, mask, 3)
    assert_inv_close(got, ref, name, got.dtype, loose=True, exclude=exclude)


@pytest.mark.parametrize("name,window", [(n, None) for n in R.PER_IMAGE_INVARIANTS]
                         + [("affine", 3), ("a1a2a3", 3), ("affine", 5)])
def test_pixels_outside_mask_do_not_matter(name, window):
    img = R.random_image((15, 13, 3), np.float64, 31)
    mask = random_mask((15, 13), 6)
    other = img.copy()
    other[~mask] = R.random_image((15, 13, 3), np.float64, 99)[~mask]
    kw = {} if window is None else {"window": window}
    a = inv(img, name, mask, **kw)
    b = inv(other, name, mask, **kw)
    tol = 1e-6 if name == "comprehensive" else 1e-10
    if name == "a1a2a3":
        assert (R.circular_distance(a[mask], b[mask], 2 * np.pi) <= tol).all()
    else:
        np.testing.assert_allclose(a[mask], b[mask], rtol=tol, atol=tol)
    # ... while without the mask the outside pixels do change the inside values
    a0 = inv(img, name, **kw)
    b0 = inv(other, name, **kw)
    assert np.abs(a0[mask] - b0[mask]).max() > 1e-6


@pytest.mark.parametrize("name", R.PER_PIXEL_INVARIANTS + R.NEIGHBOURHOOD_INVARIANTS)
def test_mask_does_not_affect_per_pixel_invariants(name):
    img = R.random_image((9, 8, 3), np.float64, 2)
    mask = random_mask((9, 8), 1)
    np.testing.assert_allclose(inv(img, name, mask), inv(img, name), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", ["greyworld", "rgb_rank", "maxrgb", "affine"])
def test_mask_with_channels_first(name):
    img = R.random_image((10, 9, 3), np.uint8, 2)
    mask = random_mask((10, 9), 1)
    a = inv(img, name, mask)
    b = inv(np.ascontiguousarray(np.moveaxis(img, -1, 0)), name, mask, channel_axis=0)
    np.testing.assert_allclose(np.moveaxis(b, 0, -1), a, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("name", NAMES)
def test_all_false_mask_rejected(name):
    img = R.random_image((6, 5, 3), np.uint8, 0)
    with pytest.raises(chromaseg.InvalidInputError):
        inv(img, name, np.zeros((6, 5), dtype=bool))


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("shape", [(5, 6), (6, 4), (7, 5), (30,), (6, 5, 3), (1, 6, 5)])
def test_wrong_shaped_mask_rejected(name, shape):
    img = R.random_image((6, 5, 3), np.uint8, 0)
    with pytest.raises(chromaseg.InvalidInputError):
        inv(img, name, np.ones(shape, dtype=bool))


# --------------------------------------------------------------------------------------
# Dtype policy, shapes, channel_axis, strides
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("dtype", R.ACCEPTED_DTYPES)
def test_output_dtype_and_shape(name, dtype):
    img = R.random_image((6, 5, 3), dtype, 0)
    out = inv(img, name)
    assert out.dtype == R.expected_float_dtype(dtype)
    assert out.shape == (6, 5, R.INVARIANT_CHANNELS[name])


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("dtype", R.REJECTED_DTYPES)
def test_rejected_dtypes(name, dtype):
    img = np.ones((4, 4, 3), dtype=dtype)
    with pytest.raises(chromaseg.InvalidDtypeError) as info:
        inv(img, name)
    assert isinstance(info.value, TypeError)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("bad", [-0.5, 1.5, np.nan, np.inf])
def test_float_out_of_range(name, bad):
    img = R.random_image((4, 4, 3), np.float32, 0)
    img[1, 2, 0] = bad
    with pytest.raises(chromaseg.InvalidInputError) as info:
        inv(img, name)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("other", [np.float32, np.float64, np.uint16])
def test_uint8_and_other_scales_agree(name, other):
    u8 = R.random_image((11, 9, 3), np.uint8, 19)
    u8[0, 0] = 0
    u8[0, 1] = 255
    u8[0, 2] = 77
    if other == np.uint16:
        img = u8.astype(np.uint16) * 257
    else:
        img = (u8 / 255.0).astype(other)
    a = inv(u8, name).astype(np.float64)
    b = inv(img, name).astype(np.float64)
    scale = max(1.0, np.abs(a).max())
    if name == "a1a2a3":
        ok = ~angle_exclusion(u8, np.float32)
        assert (R.circular_distance(a, b, 2 * np.pi)[ok] <= 1e-4).all()
        return
    if name == "hsl":
        assert (R.circular_distance(a[..., 0], b[..., 0], 1.0) <= 1e-5).all()
        a, b = a[..., 1:], b[..., 1:]
    np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-5 * scale)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("dtype", [np.uint8, np.float64])
def test_channels_first(name, dtype):
    img = R.random_image((9, 7, 3), dtype, 21)
    last = inv(img, name)
    first = inv(np.ascontiguousarray(np.moveaxis(img, -1, 0)), name, channel_axis=0)
    assert first.shape == (R.INVARIANT_CHANNELS[name], 9, 7)
    np.testing.assert_allclose(np.moveaxis(first, 0, -1), last, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(inv(img, name, channel_axis=2), last, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("dtype", [np.uint8, np.float64])
def test_thread_count_does_not_change_results(dtype):
    img = R.random_image((150, 120, 3), dtype, 41)
    mask = fisheye_mask((150, 120))
    before = chromaseg.get_num_threads()
    try:
        chromaseg.set_num_threads(1)
        assert chromaseg.get_num_threads() == 1
        one = {n: inv(img, n, mask) for n in NAMES}
        one["window"] = inv(img, "affine", mask, window=5)
        chromaseg.set_num_threads(4)
        four = {n: inv(img, n, mask) for n in NAMES}
        four["window"] = inv(img, "affine", mask, window=5)
    finally:
        chromaseg.set_num_threads(None)
    assert chromaseg.get_num_threads() == before
    for n in one:
        tol = 1e-12 if dtype == np.float64 else 1e-6
        if n == "comprehensive":
            tol = 1e-9 if dtype == np.float64 else 1e-6
        np.testing.assert_allclose(four[n], one[n], rtol=tol, atol=tol, err_msg=n)


def _views(dtype):
    base = R.random_image((24, 22, 4), dtype, 17)
    yield "step_slice", base[1::2, ::3, :3]
    yield "negative_strides", base[::-1, ::-2, 2::-1]
    yield "channel_stride", base[..., :3]
    yield "transposed", base[:, :, :3].transpose(1, 0, 2)
    yield "fortran", np.asfortranarray(base[:, :, 1:])


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("dtype", [np.uint8, np.float64])
def test_non_contiguous(name, dtype):
    for label, view in _views(dtype):
        a = inv(view, name)
        b = inv(np.ascontiguousarray(view), name)
        tol = 1e-12 if dtype == np.float64 else 1e-6
        if name == "comprehensive":
            tol = 1e-9 if dtype == np.float64 else 1e-6
        np.testing.assert_allclose(a, b, rtol=tol, atol=tol, err_msg=label)
        if name in ("greyworld", "ccci", "m4m5m6"):   # catch stride / orientation mix-ups
            ref = R.invariant(view, name)
            rtol, atol = R.float_tolerance(a.dtype, np.abs(ref).max())
            np.testing.assert_allclose(a, ref, rtol=rtol, atol=atol, err_msg=label)


def test_non_contiguous_mask():
    img = R.random_image((10, 9, 3), np.uint8, 2)
    big = random_mask((9, 20), 1).T   # a transposed, non-contiguous (20, 9) view
    mask = big[::2]
    assert not mask.flags.c_contiguous
    a = inv(img, "greyworld", mask)
    b = inv(img, "greyworld", np.ascontiguousarray(mask))
    np.testing.assert_allclose(a, b, rtol=1e-6)


# --------------------------------------------------------------------------------------
# Bad inputs
# --------------------------------------------------------------------------------------

def test_unknown_name():
    img = R.random_image((4, 4, 3), np.uint8, 0)
    with pytest.raises(chromaseg.InvalidInputError) as info:
        inv(img, "nope")
    msg = str(info.value)
    assert any(name in msg for name in NAMES), msg


@pytest.mark.parametrize("name", ["affine", "chromaticity", "ccci", "crcb"])
@pytest.mark.parametrize("shape", [(5, 4, 2), (5, 4, 4), (5, 4), (5, 4, 1), (0, 4, 3), (4, 0, 3)])
def test_bad_image_shapes(name, shape):
    img = np.zeros(shape, dtype=np.uint8)
    with pytest.raises(chromaseg.InvalidInputError):
        inv(img, name)


@pytest.mark.parametrize("name", ["affine", "a1a2a3"])
@pytest.mark.parametrize("window", [0, 2, 4, 10])
def test_bad_window(name, window):
    img = R.random_image((6, 5, 3), np.uint8, 0)
    with pytest.raises(chromaseg.InvalidInputError):
        inv(img, name, window=window)


@pytest.mark.parametrize("name", ["ccci", "m1m2m3", "m4m5m6"])
@pytest.mark.parametrize("offset", [0.0, -1.0, -1e-12])
def test_bad_offset(name, offset):
    img = R.random_image((6, 5, 3), np.uint8, 0)
    with pytest.raises(chromaseg.InvalidInputError):
        inv(img, name, offset=offset)


# --------------------------------------------------------------------------------------
# Invariance properties (hypothesis)
# --------------------------------------------------------------------------------------

_shape = st.tuples(st.integers(1, 6), st.integers(1, 6), st.just(3))


def _grid_images(lo=0, hi=1000):
    """float64 images on a 1/1000 grid in [lo/1000, hi/1000] (no subnormal surprises)."""
    return arrays(np.int64, _shape, elements=st.integers(lo, hi),
                  fill=st.nothing()).map(lambda a: a / 1000.0)


_gains = st.tuples(*[st.floats(0.1, 1.0)] * 3).map(np.array)


@SETTINGS
@given(_grid_images(), st.floats(0.1, 1.0))
@pytest.mark.parametrize("name", ["chromaticity", "l2", "mintensity", "c1c2c3", "l1l2l3",
                                  "l4l5l6"])
def test_intensity_scaling_invariance(name, img, k):
    a = inv(img, name)
    b = inv(img * k, name)
    np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9)


@SETTINGS
@given(_grid_images(), _gains)
@pytest.mark.parametrize("name", ["greyworld", "maxrgb", "c4c5c6"])
def test_illuminant_gain_invariance(name, img, gains):
    a = inv(img, name)
    b = inv(img * gains, name)
    np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9)


@SETTINGS
@given(_grid_images(), st.tuples(*[st.floats(0.2, 1.0)] * 3), st.tuples(*[st.floats(0, 1)] * 3))
@pytest.mark.parametrize("name,window", [("affine", None), ("redcoord", None),
                                         ("a1a2a3", None), ("affine", 3)])
def test_affine_map_invariance(name, window, img, a, t):
    a = np.array(a)
    b = (1.0 - a) * np.array(t)
    assume(all(img[..., c].std() >= 0.02 for c in range(3)))   # no near-flat channels
    mapped = np.clip(img * a + b, 0.0, 1.0)
    kw = {} if window is None else {"window": window}
    x = inv(img, name, **kw)
    y = inv(mapped, name, **kw)
    tol = 1e-7 if window is None else 1e-6
    if name == "a1a2a3":
        ok = ~angle_exclusion(img, np.float64)
        assert (R.circular_distance(x, y, 2 * np.pi)[ok] <= tol).all()
    else:
        np.testing.assert_allclose(y, x, rtol=tol, atol=tol)


@SETTINGS
@given(_grid_images(), st.tuples(*[st.floats(0.3, 3.0)] * 3))
def test_rgb_rank_monotone_map_invariance(img, powers):
    mapped = img ** np.array(powers)
    np.testing.assert_allclose(inv(mapped, "rgb_rank"), inv(img, "rgb_rank"), rtol=0, atol=1e-15)


@SETTINGS
@given(arrays(np.uint8, _shape, fill=st.nothing()), st.integers(0, 2**32 - 1))
def test_rgb_rank_lut_invariance_uint8_to_uint16(img, seed):
    rng = np.random.default_rng(seed)
    lut = np.cumsum(rng.integers(1, 200, size=(3, 256)), axis=1).astype(np.uint16)
    mapped = np.stack([lut[c][img[..., c]] for c in range(3)], axis=-1)
    a = inv(img, "rgb_rank")
    assert np.array_equal(inv(mapped, "rgb_rank"), a)
    np.testing.assert_allclose(a, R.invariant(img, "rgb_rank"), rtol=1e-7)


@SETTINGS
@given(_grid_images(10, 1000), _gains)
@pytest.mark.parametrize("name", ["m1m2m3", "m4m5m6"])
def test_m_invariants_gain_invariance(name, img, gains):
    a = inv(img, name, offset=1e-9)
    b = inv(img * gains, name, offset=1e-9)
    np.testing.assert_allclose(b, a, rtol=1e-6, atol=1e-6)


@SETTINGS
@given(_grid_images(10, 1000), st.floats(0.1, 1.0))
def test_ccci_intensity_scaling_invariance(img, k):
    a = inv(img, "ccci", offset=1e-9)
    b = inv(img * k, "ccci", offset=1e-9)
    np.testing.assert_allclose(b, a, rtol=1e-6, atol=1e-6)


@settings(max_examples=30, deadline=None, derandomize=True, database=None)
@given(_grid_images(50, 1000), _gains.map(lambda g: 0.2 + 0.8 * (g - 0.1) / 0.9),
       st.integers(0, 2**32 - 1))
def test_comprehensive_gain_and_shading_invariance(img, gains, seed):
    shading = np.random.default_rng(seed).uniform(0.2, 1.0, size=img.shape[:2] + (1,))
    changed = img * gains * shading
    a = inv(img, "comprehensive", tolerance=1e-13, max_iter=5000)
    b = inv(changed, "comprehensive", tolerance=1e-13, max_iter=5000)
    np.testing.assert_allclose(b, a, rtol=1e-6, atol=1e-6)


@SETTINGS
@given(_grid_images(), arrays(np.bool_, st.just((6, 6)), fill=st.nothing()),
       st.sampled_from([np.float64, np.uint8]))
@pytest.mark.parametrize("name", ["o1o2", "crcgcb"])
def test_zero_on_grey_pixels(name, img, grey_sel, dtype):
    grey = grey_sel[:img.shape[0], :img.shape[1]]
    img = img.copy()
    img[grey] = img[grey][:, :1]     # R = G = B on the selected pixels
    img = R.from_unit(img, dtype)
    out = inv(img, name)
    tol = 1e-9 if dtype == np.float64 else 1e-4
    assert np.abs(out[grey]).max(initial=0.0) <= tol
    rtol, atol = R.float_tolerance(out.dtype, 255.0)
    np.testing.assert_allclose(out, R.invariant(img, name), rtol=rtol, atol=atol)


# --------------------------------------------------------------------------------------
# Exponential transform
# --------------------------------------------------------------------------------------

ET = C.exponential_transform


def et_close(got, ref):
    rtol, atol = R.float_tolerance(got.dtype, np.abs(ref).max())
    np.testing.assert_allclose(got, ref, rtol=rtol, atol=atol)


@pytest.mark.parametrize("dtype,out_dtype", [
    (np.uint8, np.float32), (np.int8, np.float32), (np.uint16, np.float32),
    (np.int16, np.float32), (np.float16, np.float32), (np.float32, np.float32),
    (np.int32, np.float64), (np.uint32, np.float64), (np.int64, np.float64),
    (np.uint64, np.float64), (np.float64, np.float64)])
def test_et_dtypes(dtype, out_dtype):
    rng = np.random.default_rng(0)
    info = np.iinfo(dtype) if np.dtype(dtype).kind in "iu" else None
    if info is not None:
        lo, hi = max(info.min, -1000), min(info.max, 1000)
        img = rng.integers(lo, hi, size=(9, 8, 3)).astype(dtype)
    else:
        img = (rng.standard_normal((9, 8, 3)) * 3).astype(dtype)
    out = ET(img)
    assert out.dtype == out_dtype
    assert out.shape == img.shape
    et_close(out, R.exponential_transform(img))


@pytest.mark.parametrize("shape", [(9, 7), (9, 7, 1), (9, 7, 2), (9, 7, 3), (5, 6, 5),
                                   (1, 1), (1, 8, 3), (8, 1)])
@pytest.mark.parametrize("out_range", [(0.0, 255.0), (10.0, 20.0), (-5.0, 5.0), (0.0, 1.0)])
def test_et_vs_reference(shape, out_range):
    img = np.random.default_rng(3).standard_normal(shape) * 50 + 7
    got = ET(img, out_range=out_range)
    assert got.shape == shape and got.dtype == np.float64
    et_close(got, R.exponential_transform(img, out_range))
    assert np.isfinite(got).all()


@pytest.mark.parametrize("out_range", [(0.0, 255.0), (10.0, 20.0), (0.0, 1.0)])
def test_et_endpoints(out_range):
    rng = np.random.default_rng(4)
    img = rng.uniform(-3, 8, size=(10, 11, 3))
    out = ET(img, out_range=out_range)
    for c in range(3):
        ch, oc = img[..., c], out[..., c]
        np.testing.assert_allclose(oc[ch == ch.min()], out_range[0], atol=1e-9)
        np.testing.assert_allclose(oc[ch == ch.max()], out_range[1], atol=1e-9)
        assert oc.min() >= out_range[0] and oc.max() <= out_range[1]


@pytest.mark.parametrize("dtype", [np.float64, np.float32, np.uint8, np.int32])
@pytest.mark.parametrize("out_range", [(0.0, 255.0), (3.0, 100.0)])
def test_et_linear_ramp_closed_form(dtype, out_range):
    n = 64
    ramp = (np.arange(n) * 3 + 2).astype(dtype).reshape(8, 8)   # linear, 2 .. 191
    omin, omax = out_range
    k = np.arange(n).reshape(8, 8) / (n - 1)
    expected = (omax - omin + 1.0) ** k - 1.0 + omin
    got = ET(ramp, out_range=out_range)
    rtol, atol = R.float_tolerance(got.dtype, omax)
    np.testing.assert_allclose(got, expected, rtol=rtol, atol=atol)


@pytest.mark.parametrize("value", [0.0, -4.5, 1e6])
@pytest.mark.parametrize("out_range", [(0.0, 255.0), (7.0, 9.0)])
def test_et_flat_input_gives_constant(value, out_range):
    img = np.full((6, 7), value)
    assert np.array_equal(ET(img, out_range=out_range), np.full((6, 7), out_range[0]))
    # one flat channel among varying ones
    img3 = np.random.default_rng(0).random((6, 7, 3))
    img3[..., 1] = value
    out = ET(img3, out_range=out_range)
    assert np.array_equal(out[..., 1], np.full((6, 7), out_range[0]))
    assert out[..., 0].max() == pytest.approx(out_range[1])


@SETTINGS
@given(arrays(np.int64, st.tuples(st.integers(1, 8), st.integers(1, 8)),
              elements=st.integers(-10**8, 10**8), fill=st.nothing()).map(lambda a: a / 64.0))
def test_et_monotone(img):
    out = ET(img)
    assert out.shape == img.shape and np.isfinite(out).all()
    assert out.min() >= 0.0 and out.max() <= 255.0
    order = np.argsort(img, axis=None, kind="stable")
    assert (np.diff(out.ravel()[order]) >= -1e-9).all()
    et_close(out, R.exponential_transform(img))


def test_et_tiny_range_is_finite():
    img = np.array([[0.0, 1e-300, 5e-301]])
    out = ET(img)
    assert np.isfinite(out).all()
    np.testing.assert_allclose(out, [[0.0, 255.0, 15.0]], rtol=1e-9, atol=1e-9)


def test_et_is_convex_stretch_of_bright_end():
    ramp = np.linspace(0, 1, 101).reshape(1, 101)
    out = ET(ramp)[0]
    d = np.diff(out)
    assert (np.diff(d) > 0).all()          # strictly convex on a linear ramp
    assert d[-1] / d[0] > 100              # slope ratio ~ 256 for the 0..255 range


@pytest.mark.parametrize("dtype", [np.float64, np.float32, np.int16])
def test_et_mask_excludes_outliers(dtype):
    M, N = 8, 9
    ramp = np.arange(M * N, dtype=np.float64).reshape(M, N)
    img = ramp.copy()
    mask = np.ones((M, N), dtype=bool)
    mask[0, 0] = mask[3, 4] = mask[7, 8] = False
    img[0, 0] = 30000.0
    img[3, 4] = -30000.0
    img[7, 8] = 20000.0
    img = img.astype(dtype)
    got = ET(img, mask=mask)
    ref = R.exponential_transform(img, mask=mask)
    et_close(got, ref)
    assert got[0, 0] == pytest.approx(255.0) and got[7, 8] == pytest.approx(255.0)
    assert got[3, 4] == pytest.approx(0.0)
    # the in-mask range defines the endpoints
    inside = ramp[mask]
    assert got[ramp == inside.min()][0] == pytest.approx(0.0, abs=1e-6)
    assert got[ramp == inside.max()][0] == pytest.approx(255.0)
    # and the outliers do not matter: change them, inside values stay the same
    img2 = img.copy()
    img2[~mask] = 0
    np.testing.assert_array_equal(ET(img2, mask=mask)[mask], got[mask])
    # without the mask the outliers stretch the range: the result differs a lot
    assert np.abs(ET(img)[mask] - got[mask]).max() > 10


def test_et_mask_per_channel_3d():
    img = np.random.default_rng(1).standard_normal((10, 12, 3))
    mask = fisheye_mask((10, 12))
    img[~mask] = 100.0
    got = ET(img, mask=mask, out_range=(0.0, 10.0))
    et_close(got, R.exponential_transform(img, (0.0, 10.0), mask))


@pytest.mark.parametrize("percentiles", [(0.5, 99.5), (5, 95), (25, 75), (0, 100), (0, 50)])
@pytest.mark.parametrize("masked", [False, True])
def test_et_percentiles(percentiles, masked):
    img = np.random.default_rng(2).standard_normal((15, 14, 3)) * 10
    mask = random_mask((15, 14), 3) if masked else None
    got = ET(img, percentiles=percentiles, mask=mask)
    et_close(got, R.exponential_transform(img, mask=mask, percentiles=percentiles))
    valid = np.ones((15, 14), bool) if mask is None else mask
    for c in range(3):
        lo, hi = np.percentile(img[valid, c], percentiles)
        ch = img[..., c]
        assert (got[..., c][ch <= lo] == 0.0).all()           # clipped at the bottom
        np.testing.assert_allclose(got[..., c][ch >= hi], 255.0, rtol=1e-12)
    if tuple(percentiles) == (0, 100):
        np.testing.assert_allclose(got, ET(img, mask=mask), rtol=1e-12, atol=1e-12)


def test_et_channels_first_and_strides():
    img = np.random.default_rng(5).standard_normal((3, 9, 11))
    a = ET(img, channel_axis=0)
    assert a.shape == (3, 9, 11)
    b = ET(np.ascontiguousarray(np.moveaxis(img, 0, -1)))
    np.testing.assert_allclose(np.moveaxis(a, 0, -1), b, rtol=1e-12, atol=1e-12)
    view = np.moveaxis(img, 0, -1)[::-1, ::2]
    np.testing.assert_allclose(ET(view), ET(np.ascontiguousarray(view)), rtol=1e-12,
                               atol=1e-12)
    f = np.asfortranarray(img[0])
    np.testing.assert_allclose(ET(f), ET(np.ascontiguousarray(f)), rtol=1e-12, atol=1e-12)


def test_et_of_an_invariant():
    # the El Merabet pipeline: invariant (float32) -> ET onto [0, 255]
    img = R.random_image((12, 10, 3), np.uint8, 0)
    x = inv(img, "o1o2")
    out = ET(x)
    assert out.dtype == np.float32 and out.shape == (12, 10, 2)
    et_close(out, R.exponential_transform(x))


@pytest.mark.parametrize("out_range", [(5.0, 5.0), (10.0, 0.0), (0.0, -1.0)])
def test_et_bad_out_range(out_range):
    with pytest.raises(chromaseg.InvalidInputError):
        ET(np.random.default_rng(0).random((4, 4)), out_range=out_range)


@pytest.mark.parametrize("percentiles", [(50, 50), (60, 40), (-1, 50), (0, 101), (-5, -1)])
def test_et_bad_percentiles(percentiles):
    with pytest.raises(chromaseg.InvalidInputError):
        ET(np.random.default_rng(0).random((4, 4)), percentiles=percentiles)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("outside_mask", [False, True])
def test_et_non_finite(bad, outside_mask):
    img = np.random.default_rng(0).random((4, 5, 3))
    img[1, 1, 2] = bad
    mask = np.ones((4, 5), bool)
    if outside_mask:
        mask[1, 1] = False
    with pytest.raises(chromaseg.InvalidInputError):
        ET(img, mask=mask)


@pytest.mark.parametrize("dtype", [np.bool_, np.complex128, np.object_])
def test_et_rejected_dtypes(dtype):
    with pytest.raises(chromaseg.InvalidDtypeError):
        ET(np.ones((4, 4), dtype=dtype))
