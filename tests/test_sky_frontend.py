"""The native front end of the sky classifier (``_core.sky_front_end``: the
invariant + exponential transform through one table per channel, the pyramid
reduction and the quantisation in one call) against the stages it replaces,
and against numpy transcriptions of the affine invariant and the ET."""

from __future__ import annotations

import numpy as np
import pytest

import chromaseg
from chromaseg import InvalidInputError, color, pyramid, regions, sky
from chromaseg.sky.frontend import _segment_u8


def _frame(seed: int, h: int = 61, w: int = 74) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:h, :w]
    img = np.zeros((h, w, 3), np.uint8)
    img[...] = (70, 60, 50)
    img[yy < h // 2] = (110, 160, 235)
    img[(yy - 40) ** 2 + (xx - 30) ** 2 < 80] = (230, 230, 225)
    img = np.clip(img + rng.normal(0, 7, img.shape), 0, 255).astype(np.uint8)
    roi = (yy - h / 2) ** 2 + (xx - w / 2) ** 2 <= (0.47 * min(h, w)) ** 2
    img[~roi] = 250
    return img, roi


def _stages(img: np.ndarray, roi: np.ndarray | None, inv: str | None, et: bool, scale: int, window: int | None) -> np.ndarray:
    """The levels SRM sees, composed from the public stage functions."""
    s = sky.simplify(img, inv, transform="exponential" if et else None, roi=roi, window=window)
    for _ in range({1: 0, 2: 1, 4: 2}[scale]):
        s = pyramid.pyr_down(s, channel_axis=-1)
    lo, hi = float(s.min()), float(s.max())
    rng = (0.0, 255.0) if et else (lo, hi if hi > lo else lo + 1.0)
    out: np.ndarray = regions.quantize(s, 256, data_range=rng)
    return out


@pytest.mark.parametrize("inv", [None, "affine", "greyworld", "o1o2", "c1c2c3"])
@pytest.mark.parametrize("et", [True, False])
@pytest.mark.parametrize("scale", [1, 2, 4])
def test_front_end_equals_the_stages(inv: str | None, et: bool, scale: int) -> None:
    for seed, use_roi in ((0, True), (1, False)):
        img, roi = _frame(seed)
        r = roi if use_roi else None
        got = chromaseg._core.sky_front_end(img, r, inv, None, et, scale)
        assert np.array_equal(got, _stages(img, r, inv, et, scale, None))


def test_front_end_with_a_local_window_equals_the_stages() -> None:
    img, roi = _frame(2)
    got = chromaseg._core.sky_front_end(img, roi, "affine", 5, True, 2)
    assert np.array_equal(got, _stages(img, roi, "affine", True, 2, 5))


def test_the_table_is_the_numpy_transcription_of_affine_and_et() -> None:
    # Affine over the ROI: (v - mean_c) / std_c (population std), then the ET
    # exp((x - min) ln(256) / (max - min)) - 1 over the ROI's extremes.
    img, roi = _frame(3)
    x = img.astype(np.float64)
    v = x[roi]
    z = (x - v.mean(axis=0)) / v.std(axis=0)
    zmin, zmax = z[roi].min(axis=0), z[roi].max(axis=0)
    et = np.exp((np.clip(z, zmin, zmax) - zmin) * np.log(256.0) / (zmax - zmin)) - 1.0
    ref = np.floor(np.clip(et, 0, 255) + 0.5)
    got = chromaseg._core.sky_front_end(img, roi, "affine", None, True, 1).astype(np.float64)
    # float32 arithmetic against float64: a level may move by one at a rounding boundary.
    d = np.abs(got - ref)
    assert d.max() <= 1 and (d > 0).mean() < 0.01


@pytest.mark.parametrize("scale", [1, 2, 4])
@pytest.mark.parametrize("min_size", [0, 20, 0.01])
def test_segment_u8_equals_segment(scale: int, min_size: float) -> None:
    img, roi = _frame(4, 90, 77)
    a = sky.segment(img, "affine", roi=roi, q=128.0, min_size=min_size, scale=scale)
    b = _segment_u8(img, roi, "affine", "exponential", 128.0, min_size, scale, None)
    assert np.array_equal(a.labels, b.labels) and np.array_equal(a.means, b.means)
    assert a.n_regions > 1


def test_upsample_labels_is_numpy_repeat() -> None:
    lab = np.arange(12, dtype=np.uint32).reshape(3, 4)
    for scale, h, w in ((2, 5, 8), (2, 6, 7), (4, 9, 13), (1, 3, 4)):
        ref = np.repeat(np.repeat(lab, scale, 0), scale, 1)[:h, :w]
        sub = lab[: -(-h // scale), : -(-w // scale)]
        sub = np.ascontiguousarray(sub)
        ref = np.repeat(np.repeat(sub, scale, 0), scale, 1)[:h, :w]
        assert np.array_equal(chromaseg._core.sky_upsample_labels(sub, scale, h, w), ref)
    with pytest.raises(InvalidInputError, match="labels"):
        chromaseg._core.sky_upsample_labels(lab, 2, 3, 4)


def test_front_end_refuses_bad_input() -> None:
    img, roi = _frame(5)
    with pytest.raises(InvalidInputError, match="scale"):
        chromaseg._core.sky_front_end(img, roi, "affine", None, True, 3)
    with pytest.raises(InvalidInputError, match="roi"):
        chromaseg._core.sky_front_end(img, roi[:-1], "affine", None, True, 2)
    with pytest.raises(InvalidInputError):
        chromaseg._core.sky_front_end(img, np.zeros_like(roi), "affine", None, True, 2)
    with pytest.raises(InvalidInputError):
        chromaseg._core.sky_front_end(img, None, "nosuch", None, True, 2)
    with pytest.raises(InvalidInputError):
        chromaseg._core.sky_front_end(np.ascontiguousarray(img[:, :, :2]), None, "affine", None, True, 2)


def test_exponential_transform_of_an_image_uses_the_same_map() -> None:
    # color.exponential_transform of the affine invariant, read through the table.
    img, roi = _frame(6)
    z = color.invariant(img, "affine", roi)
    e = color.exponential_transform(z, out_range=(0.0, 255.0), mask=roi).astype(np.float32)
    got = chromaseg._core.sky_front_end(img, roi, "affine", None, True, 1)
    assert np.array_equal(got, regions.quantize(e, 256, data_range=(0.0, 255.0)))


@pytest.mark.parametrize("use_roi", [True, False])
def test_classifier_stages_equal_the_public_stages(use_roi: bool) -> None:
    # The classifier validates a frame once and then calls the native stages
    # directly; its labels and descriptors are those of segment() and
    # region_descriptors().
    img, roi = _frame(7, 96, 88)
    r = roi if use_roi else None
    clf = sky.SkyClassifier()
    rgb, rr = clf._prepare(img, r)
    lab = clf._segment(rgb, rr)
    assert np.array_equal(lab, sky.segment(img, roi=r, q=clf.q, min_size=clf.min_size, scale=clf.scale).labels)
    a, b = clf._describe(rgb, lab, rr), sky.region_descriptors(img, lab, roi=r)
    assert np.array_equal(a.hist, b.hist) and np.array_equal(a.counts, b.counts)
