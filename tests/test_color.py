"""Tests of chromaseg.color: purity, saturation, luminance, high_intensity_mask,
purity_display (contract: /work/notes/api.md).  References live in tests/reference.py."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import chromaseg
import chromaseg.color as C
import sys
from pathlib import Path

# the project runs pytest with --import-mode=importlib: make tests/reference.py importable
sys.path.insert(0, str(Path(__file__).resolve().parent))
import reference as R  # noqa: E402

# derandomized (reproducible) and without an example database (no files written)
SETTINGS = settings(max_examples=50, deadline=None, derandomize=True, database=None)

SCALAR_KERNELS = {  # name -> (implementation, reference); (M, N) float outputs
    "purity": (lambda im, **kw: C.purity(im, **kw), R.purity),
    "saturation": (lambda im, **kw: C.saturation(im, **kw), R.saturation),
    "luminance": (lambda im, **kw: C.luminance(im, **kw), R.luminance),
}

ALL_KERNELS = {
    "purity": lambda im, **kw: C.purity(im, **kw),
    "saturation": lambda im, **kw: C.saturation(im, **kw),
    "luminance": lambda im, **kw: C.luminance(im, **kw),
    "high_intensity_mask": lambda im, **kw: C.high_intensity_mask(im, **kw),
    "purity_display": lambda im, **kw: C.purity_display(im, **kw),
}

DEGENERATE = R.degenerate_images_unit()
MEASURES = ("intensity", "max", "luminance")


def assert_float_close(got, ref, out_dtype, scale=1.0):
    rtol, atol = R.float_tolerance(out_dtype, scale)
    np.testing.assert_allclose(np.asarray(got, dtype=np.float64), ref, rtol=rtol, atol=atol)


def check_purity_display(got, image):
    """Compare purity_display output with the literal HSI round trip."""
    image = np.asarray(image)
    # (the output dtype is asserted separately, in test_output_dtype)
    if image.dtype != np.float16:
        assert got.dtype == image.dtype
    assert got.shape == image.shape
    ref_unit = R.purity_display_unit(image)
    if image.dtype.kind == "u":
        ref = np.floor(ref_unit * R.full_scale(image.dtype) + 0.5)
        diff = np.abs(got.astype(np.float64) - ref)
        # rounding half up may flip on values within rounding error of k + 1/2
        assert diff.max() <= 1, f"max diff {diff.max()} LSB"
        assert (diff == 0).mean() >= 0.98, f"only {(diff == 0).mean():.3f} exact"
    elif image.dtype == np.float16:
        np.testing.assert_allclose(got.astype(np.float64), ref_unit, rtol=0, atol=2e-3)
    else:
        assert_float_close(got, ref_unit, image.dtype)


# --------------------------------------------------------------------------------------
# Module constants that the other kernels rely on
# --------------------------------------------------------------------------------------

def test_error_hierarchy():
    assert issubclass(chromaseg.InvalidDtypeError, TypeError)
    assert issubclass(chromaseg.InvalidInputError, ValueError)
    assert issubclass(chromaseg.InvalidDtypeError, chromaseg.ChromasegError)
    assert issubclass(chromaseg.InvalidInputError, chromaseg.ChromasegError)
    assert not issubclass(chromaseg.InvalidInputError, TypeError)


# --------------------------------------------------------------------------------------
# purity / saturation / luminance vs reference
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("kernel", list(SCALAR_KERNELS))
@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
@pytest.mark.parametrize("seed,shape", [(0, (13, 11, 3)), (1, (32, 47, 3)), (2, (64, 3, 3))])
def test_scalar_kernels_random(kernel, dtype, seed, shape):
    impl, ref = SCALAR_KERNELS[kernel]
    img = R.random_image(shape, dtype, seed)
    got = impl(img)
    assert got.shape == shape[:2]
    assert got.dtype == R.expected_float_dtype(dtype)
    assert_float_close(got, ref(img), got.dtype)


@pytest.mark.parametrize("kernel", list(SCALAR_KERNELS))
@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
@pytest.mark.parametrize("name", list(DEGENERATE))
def test_scalar_kernels_degenerate(kernel, dtype, name):
    impl, ref = SCALAR_KERNELS[kernel]
    img = R.from_unit(DEGENERATE[name], dtype)
    got = impl(img)
    assert got.shape == img.shape[:2]
    assert np.isfinite(got).all()
    assert_float_close(got, ref(img), got.dtype)


def test_purity_matches_numpy_uint8_min_max_form():
    img = R.random_image((40, 30, 3), np.uint8, 7)
    img[0, :5] = 0
    mn = img.min(axis=-1).astype(np.float64)
    mx = img.max(axis=-1).astype(np.float64)
    expected = np.where(mx == 0, 0.0, 1.0 - mn / np.where(mx == 0, 1, mx))
    np.testing.assert_allclose(C.purity(img), expected, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
def test_paper_examples(dtype):
    # grey-regions paper: (3, 6, 3) -> S = 1/4, S' = 1/2;  (3, 4, 5) -> S' = 2/5
    raw = np.array([[[3, 6, 3], [3, 4, 5]]], dtype=np.float64)
    if np.dtype(dtype).kind == "u":
        img = raw.astype(dtype)
    else:
        img = (raw / 255.0).astype(dtype)
    tol = 1e-6 if dtype != np.float64 else 1e-12
    np.testing.assert_allclose(C.purity(img), [[0.5, 0.4]], atol=tol)
    np.testing.assert_allclose(C.saturation(img)[0, 0], 0.25, atol=tol)
    np.testing.assert_allclose(C.saturation(img)[0, 1], 0.25, atol=tol)


@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
def test_zero_division_fallbacks(dtype):
    img = np.zeros((2, 2, 3), dtype=dtype)
    assert np.array_equal(C.purity(img), np.zeros((2, 2)))
    assert np.array_equal(C.saturation(img), np.zeros((2, 2)))
    assert np.array_equal(C.luminance(img), np.zeros((2, 2)))


@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
def test_luminance_range_and_white(dtype):
    img = R.from_unit(np.ones((3, 3, 3)), dtype)
    np.testing.assert_allclose(C.luminance(img), 1.0, atol=1e-6)
    lum = C.luminance(R.random_image((20, 20, 3), dtype, 3))
    assert lum.min() >= 0.0 and lum.max() <= 1.0 + 1e-6


@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
def test_primaries_known_values(dtype):
    img = R.from_unit(DEGENERATE["primaries_2x3"], dtype)  # R, G, B / C, M, Y
    np.testing.assert_allclose(C.purity(img), np.ones((2, 3)), atol=1e-6)
    np.testing.assert_allclose(C.saturation(img), np.ones((2, 3)), atol=1e-6)
    expected_lum = [[0.299, 0.587, 0.114], [0.701, 0.413, 0.886]]
    np.testing.assert_allclose(C.luminance(img), expected_lum, atol=1e-6)


# --------------------------------------------------------------------------------------
# high_intensity_mask
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
@pytest.mark.parametrize("measure", MEASURES)
@pytest.mark.parametrize("threshold", [0.0, 0.3, 0.5, 0.9, 1.0])
def test_high_intensity_mask_random(dtype, measure, threshold):
    img = R.random_image((31, 17, 3), dtype, 11)
    img[0, 0] = 0
    got = C.high_intensity_mask(img, threshold, measure=measure)
    assert got.dtype == np.bool_
    assert got.shape == img.shape[:2]
    ref, ambiguous = R.high_intensity_mask(img, threshold, measure)
    assert np.array_equal(got[~ambiguous], ref[~ambiguous])
    if threshold == 1.0:
        assert not got.any()
    if threshold == 0.0:
        assert not got[0, 0]


def test_high_intensity_mask_default_is_intensity_09():
    img = R.random_image((30, 30, 3), np.uint8, 5)
    ref, amb = R.high_intensity_mask(img, 0.9, "intensity")
    got = C.high_intensity_mask(img)
    assert np.array_equal(got[~amb], ref[~amb])
    assert got.any()  # the image has bright pixels: the test can fail


@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
@pytest.mark.parametrize("measure", MEASURES)
@pytest.mark.parametrize("name", list(DEGENERATE))
def test_high_intensity_mask_degenerate(dtype, measure, name):
    img = R.from_unit(DEGENERATE[name], dtype)
    got = C.high_intensity_mask(img, 0.9, measure=measure)
    ref, amb = R.high_intensity_mask(img, 0.9, measure)
    assert np.array_equal(got[~amb], ref[~amb])


@pytest.mark.parametrize("measure", ["intensity", "max"])
def test_high_intensity_mask_is_strict(measure):
    # grey pixels whose measure equals the threshold exactly are NOT high-intensity
    img = np.full((1, 3, 3), 0.5)
    img[0, 1] = np.nextafter(0.5, 1.0)
    img[0, 2] = np.nextafter(0.5, 0.0)
    got = C.high_intensity_mask(img, 0.5, measure=measure)
    assert got.tolist() == [[False, True, False]]
    u8 = np.array([[[153, 153, 153], [154, 154, 154], [152, 152, 152]]], dtype=np.uint8)
    got = C.high_intensity_mask(u8, 153 / 255, measure=measure)
    assert got.tolist() == [[False, True, False]]


def test_high_intensity_mask_measures_differ():
    # pure blue: intensity 1/3, max 1, luminance 0.114
    img = np.zeros((1, 1, 3), dtype=np.uint8)
    img[..., 2] = 255
    assert C.high_intensity_mask(img, 0.2, measure="intensity")[0, 0]
    assert C.high_intensity_mask(img, 0.9, measure="max")[0, 0]
    assert not C.high_intensity_mask(img, 0.9, measure="intensity")[0, 0]
    assert not C.high_intensity_mask(img, 0.2, measure="luminance")[0, 0]
    assert C.high_intensity_mask(img, 0.1, measure="luminance")[0, 0]


@pytest.mark.parametrize("threshold", [-0.01, 1.01, 2.0, float("nan")])
def test_high_intensity_mask_bad_threshold(threshold):
    img = R.random_image((4, 4, 3), np.uint8, 0)
    with pytest.raises(chromaseg.InvalidInputError):
        C.high_intensity_mask(img, threshold)


def test_high_intensity_mask_unknown_measure():
    img = R.random_image((4, 4, 3), np.uint8, 0)
    with pytest.raises(chromaseg.InvalidInputError):
        C.high_intensity_mask(img, 0.9, measure="brightness")


# --------------------------------------------------------------------------------------
# purity_display
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("dtype", R.ACCEPTED_DTYPES)
@pytest.mark.parametrize("seed,shape", [(0, (13, 11, 3)), (1, (40, 33, 3))])
def test_purity_display_random(dtype, seed, shape):
    img = R.random_image(shape, dtype, seed)
    check_purity_display(C.purity_display(img), img)


@pytest.mark.parametrize("dtype", R.ACCEPTED_DTYPES)
@pytest.mark.parametrize("name", list(DEGENERATE))
def test_purity_display_degenerate(dtype, name):
    img = R.from_unit(DEGENERATE[name], dtype)
    got = C.purity_display(img)
    if got.dtype.kind == "f":
        assert np.isfinite(got).all()
    check_purity_display(got, img)


@pytest.mark.parametrize("dtype", R.ACCEPTED_DTYPES)
def test_purity_display_grey_and_black_unchanged(dtype):
    img = R.random_image((9, 8, 3), dtype, 4)
    img[..., 1] = img[..., 0]
    img[..., 2] = img[..., 0]            # every pixel grey
    img[0, 0] = 0
    got = C.purity_display(img)
    assert np.array_equal(got, img)
    # grey pixels inside a colourful image are unchanged too
    col = R.random_image((9, 8, 3), dtype, 5)
    col[2:4, 3:6] = img[2:4, 3:6]
    got = C.purity_display(col)
    assert np.array_equal(got[2:4, 3:6], img[2:4, 3:6])


def test_purity_display_paper_examples_uint8():
    # (3,6,3): I = 4, S = 1/4 -> S' = 1/2, C' = I + 2 (C - I) = (2, 8, 2)
    # (3,4,5): I = 4, S = 1/4 -> S' = 2/5, C' = I + 1.6 (C - I) = (2.4, 4, 5.6) -> (2, 4, 6)
    img = np.array([[[3, 6, 3], [3, 4, 5]]], dtype=np.uint8)
    assert C.purity_display(img).tolist() == [[[2, 8, 2], [2, 4, 6]]]
    f = img / 255.0
    np.testing.assert_allclose(C.purity_display(f) * 255.0,
                               [[[2, 8, 2], [2.4, 4, 5.6]]], atol=1e-9)


def test_purity_display_rounds_to_nearest():
    # exact values (x 1/255): (1,2,3) -> (0.667, 2, 3.333); (2,4,6) -> (1.333, 4, 6.667);
    # (1,3,3) -> (0.778, 3.111, 3.111).  Truncation would give (0,2,3), (1,4,6), (0,3,3).
    img = np.array([[[1, 2, 3], [2, 4, 6], [1, 3, 3]]], dtype=np.uint8)
    assert C.purity_display(img).tolist() == [[[1, 2, 3], [1, 4, 7], [1, 3, 3]]]
    img16 = img.astype(np.uint16) * 257
    ref = np.floor(R.purity_display_unit(img16) * 65535 + 0.5)
    assert np.array_equal(C.purity_display(img16).astype(np.float64), ref)


def test_purity_display_exact_ties_round_half_up():
    # pixels whose exact result has a channel at k + 1/2 (e.g. (127, 99, 132): I = 358/3,
    # S' = 1 - 99/132 -> G' = I * 99/132 = 89.5): "round half up" must give k + 1
    ties = np.array([[[127, 99, 132], [56, 41, 194], [160, 5, 75], [97, 194, 180]],
                     [[252, 138, 177], [180, 150, 156], [112, 23, 33], [16, 168, 14]]],
                    dtype=np.uint8)
    expected = R.purity_display_exact_integer(ties)
    assert expected[0, 0].tolist() == [131, 90, 138]
    got = C.purity_display(ties)
    assert np.array_equal(got, expected), (got.tolist(), expected.tolist())


def test_purity_display_uint8_exact():
    img = R.random_image((40, 40, 3), np.uint8, 77)
    expected = R.purity_display_exact_integer(img)
    got = C.purity_display(img)
    bad = np.argwhere((got != expected).any(axis=-1))
    assert bad.size == 0, [(img[tuple(b)].tolist(), got[tuple(b)].tolist(),
                            expected[tuple(b)].tolist()) for b in bad[:5]]


def test_purity_display_clips():
    # (200, 250, 200): I = 216.7, S = 0.0769, S' = 0.2 -> G' = 303 before clipping
    img = np.array([[[200, 250, 200]]], dtype=np.uint8)
    out = C.purity_display(img)
    assert out[0, 0, 1] == 255
    f = C.purity_display(img / 255.0)
    assert f.max() <= 1.0 and f.min() >= 0.0
    np.testing.assert_allclose(f[0, 0, 1], 1.0)


@SETTINGS
@given(arrays(np.int64, st.tuples(st.integers(1, 6), st.integers(1, 6), st.just(3)),
              elements=st.integers(0, 1000), fill=st.nothing()))
def test_purity_display_replaces_saturation_by_purity(raw):
    """Property: where no clipping happens, the output keeps H and I and its HSI
    saturation equals the input's purity S'."""
    img = raw / 1000.0
    out = C.purity_display(img)
    assert out.dtype == np.float64 and out.shape == img.shape
    h0, s0, i0 = R.rgb_to_hsi_gw(img)
    h1, s1, i1 = R.rgb_to_hsi_gw(out)
    sp = R.purity(img)
    mn = img.min(axis=-1)
    # unclipped: the predicted max channel I + (S'/S)(max - I) stays <= 1
    with np.errstate(divide="ignore", invalid="ignore"):
        pred_max = i0 + np.where(s0 > 0, sp / np.where(s0 > 0, s0, 1), 0) * (img.max(-1) - i0)
    ok = (s0 > 1e-3) & (pred_max < 1 - 1e-9) & (mn >= 0)
    np.testing.assert_allclose(s1[ok], sp[ok], atol=1e-9)
    np.testing.assert_allclose(i1[ok], i0[ok], atol=1e-9)
    assert (R.circular_distance(h1[ok], h0[ok], 360.0) < 1e-6).all()
    grey = s0 == 0
    assert np.array_equal(out[grey], img[grey])


# --------------------------------------------------------------------------------------
# Dtype policy, shapes, channel_axis and strides (all five kernels)
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("kernel", list(ALL_KERNELS))
@pytest.mark.parametrize("dtype", R.ACCEPTED_DTYPES)
def test_output_dtype(kernel, dtype):
    img = R.random_image((6, 5, 3), dtype, 0)
    out = ALL_KERNELS[kernel](img)
    if kernel == "high_intensity_mask":
        assert out.dtype == np.bool_ and out.shape == (6, 5)
    elif kernel == "purity_display":
        assert out.dtype == np.dtype(dtype) and out.shape == (6, 5, 3)
    else:
        assert out.dtype == R.expected_float_dtype(dtype) and out.shape == (6, 5)


@pytest.mark.parametrize("kernel", list(SCALAR_KERNELS))
def test_float16_input_values(kernel):
    impl, ref = SCALAR_KERNELS[kernel]
    img = R.random_image((12, 9, 3), np.float16, 2)
    got = impl(img)
    assert got.dtype == np.float32
    assert_float_close(got, ref(img), np.float32)


@pytest.mark.parametrize("kernel", list(ALL_KERNELS))
@pytest.mark.parametrize("dtype", R.REJECTED_DTYPES)
def test_rejected_dtypes(kernel, dtype):
    img = np.ones((4, 4, 3), dtype=dtype)
    with pytest.raises(chromaseg.InvalidDtypeError) as info:
        ALL_KERNELS[kernel](img)
    assert isinstance(info.value, TypeError)


@pytest.mark.parametrize("kernel", list(ALL_KERNELS))
@pytest.mark.parametrize("dtype", [np.float16, np.float32, np.float64])
@pytest.mark.parametrize("bad", [-0.01, 1.01, 7.0, np.nan, np.inf, -np.inf])
def test_float_out_of_range(kernel, dtype, bad):
    img = R.random_image((4, 4, 3), dtype, 0)
    img[2, 1, 1] = bad
    with pytest.raises(chromaseg.InvalidInputError) as info:
        ALL_KERNELS[kernel](img)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("kernel", list(ALL_KERNELS))
def test_float_endpoints_accepted(kernel):
    img = np.zeros((2, 2, 3))
    img[0, 0] = 1.0
    img[1, 1] = (1.0, 0.0, 0.5)
    ALL_KERNELS[kernel](img)  # 0 and 1 are inside [0, 1]


@pytest.mark.parametrize("kernel", list(ALL_KERNELS))
@pytest.mark.parametrize("shape", [(5, 4), (5, 4, 2), (5, 4, 4), (5, 4, 1), (0, 4, 3), (4, 0, 3)])
def test_bad_shapes(kernel, shape):
    img = np.zeros(shape, dtype=np.uint8)
    with pytest.raises(chromaseg.InvalidInputError):
        ALL_KERNELS[kernel](img)


@pytest.mark.parametrize("kernel", list(ALL_KERNELS))
def test_channel_axis_must_hold_three(kernel):
    img = R.random_image((5, 4, 3), np.uint8, 0)
    with pytest.raises(chromaseg.InvalidInputError):
        ALL_KERNELS[kernel](img, channel_axis=0)   # axis 0 has 5 entries


def _same(kernel, a, b):
    if kernel in ("high_intensity_mask",) or a.dtype.kind == "u":
        assert np.array_equal(a, b)
    else:
        rtol = 1e-12 if a.dtype == np.float64 else 1e-6
        np.testing.assert_allclose(a, b, rtol=rtol, atol=rtol)


@pytest.mark.parametrize("kernel", list(ALL_KERNELS))
@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
def test_uint8_and_unit_float_agree(kernel, dtype):
    u8 = R.random_image((17, 13, 3), np.uint8, 9)
    u8[0, 0] = 0
    u8[0, 1] = 255
    u8[0, 2] = (10, 10, 10)
    f = (u8 / 255.0).astype(dtype) if np.dtype(dtype).kind == "f" else u8.astype(dtype)
    if dtype == np.uint16:
        f = u8.astype(np.uint16) * 257          # 255 * 257 = 65535: the same unit values
    a = ALL_KERNELS[kernel](u8)
    b = ALL_KERNELS[kernel](f)
    if kernel == "high_intensity_mask":
        _, amb = R.high_intensity_mask(u8, 0.9, "intensity")
        assert np.array_equal(a[~amb], b[~amb])
    elif kernel == "purity_display":
        scale = R.full_scale(b.dtype)
        diff = np.abs(a / 255.0 - b.astype(np.float64) / scale)
        assert diff.max() <= 0.5 / 255 + 0.5 / scale + 1e-6
    else:
        np.testing.assert_allclose(a, b.astype(np.float64), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("kernel", list(ALL_KERNELS))
@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
def test_channels_first(kernel, dtype):
    img = R.random_image((9, 7, 3), dtype, 21)
    last = ALL_KERNELS[kernel](img)
    first_in = np.ascontiguousarray(np.moveaxis(img, -1, 0))
    first = ALL_KERNELS[kernel](first_in, channel_axis=0)
    if kernel == "purity_display":
        assert first.shape == (3, 9, 7)
        first = np.moveaxis(first, 0, -1)
    else:
        assert first.shape == (9, 7)
    _same(kernel, first, last)
    # explicit positive index of the last axis
    _same(kernel, ALL_KERNELS[kernel](img, channel_axis=2), last)


def _views(dtype):
    base = R.random_image((30, 26, 4), dtype, 17)
    yield "step_slice", base[1::2, ::3, :3]
    yield "negative_strides", base[::-1, ::-2, 2::-1]
    yield "channel_stride", base[..., :3]
    yield "transposed", base[:, :, :3].transpose(1, 0, 2)
    yield "fortran", np.asfortranarray(base[:, :, 1:])
    chan_first = np.ascontiguousarray(np.moveaxis(base[..., :3], -1, 0))
    yield "transposed_channels_first_view", np.moveaxis(chan_first, 0, -1)


@pytest.mark.parametrize("kernel", list(ALL_KERNELS))
@pytest.mark.parametrize("dtype", R.COLOUR_DTYPES)
def test_non_contiguous(kernel, dtype):
    for label, view in _views(dtype):
        assert view.ndim == 3 and view.shape[-1] == 3
        a = ALL_KERNELS[kernel](view)
        b = ALL_KERNELS[kernel](np.ascontiguousarray(view))
        assert a.shape == b.shape, label
        _same(kernel, a, b)
        if kernel == "purity":   # and against the reference, to catch stride mix-ups
            assert_float_close(a, R.purity(view), a.dtype)


@pytest.mark.parametrize("kernel", list(ALL_KERNELS))
def test_non_contiguous_channels_first(kernel):
    base = R.random_image((3, 20, 30), np.uint8, 3)
    view = base[:, ::2, 1::3]
    a = ALL_KERNELS[kernel](view, channel_axis=0)
    b = ALL_KERNELS[kernel](np.ascontiguousarray(np.moveaxis(view, 0, -1)))
    if kernel == "purity_display":
        a = np.moveaxis(a, 0, -1)
    _same(kernel, a, b)


@pytest.mark.parametrize("kernel", list(ALL_KERNELS))
@pytest.mark.parametrize("shape", [(1, 1, 3), (1, 8, 3), (8, 1, 3), (7, 5, 3)])
def test_small_shapes_accepted(kernel, shape):
    img = R.random_image(shape, np.uint8, 1)
    out = ALL_KERNELS[kernel](img)
    assert out.shape[:2] == shape[:2]


# --------------------------------------------------------------------------------------
# Properties
# --------------------------------------------------------------------------------------

_images01 = arrays(np.int64, st.tuples(st.integers(1, 6), st.integers(1, 6), st.just(3)),
                   elements=st.integers(0, 1000), fill=st.nothing()).map(lambda a: a / 1000.0)


@SETTINGS
@given(_images01, st.floats(0.1, 1.0))
def test_purity_saturation_intensity_scaling(img, k):
    for f in (C.purity, C.saturation):
        a = f(img)
        b = f(img * k)
        np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(C.purity(img), R.purity(img), rtol=1e-10, atol=1e-12)


@SETTINGS
@given(_images01)
def test_purity_is_at_least_saturation_and_in_unit_interval(img):
    p = C.purity(img)
    s = C.saturation(img)
    assert (p >= 0).all() and (p <= 1).all()
    assert (s >= -1e-12).all() and (s <= 1 + 1e-12).all()
    # S' >= S (max >= mean); equality on grey and on pixels with min 0
    assert (p >= s - 1e-12).all()
    np.testing.assert_allclose(s, R.saturation(img), atol=1e-12)
