"""Connected components, minor-region removal and seeded region growing.

Oracles: scikit-image 0.26 (``measure.label``, ``morphology.remove_small_*``),
OpenCV (``connectedComponentsWithStats``) and the slow transcription of the
algorithm sheet's G.1 in ``tests/reference_grow.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import skimage.measure
import skimage.morphology

import chromaseg
from chromaseg.regions import (
    SRG_BOUNDARY,
    label,
    remove_small_holes,
    remove_small_objects,
    seeded_region_growing,
)
sys.path.insert(0, str(Path(__file__).resolve().parent))
from reference_grow import srg_slow  # noqa: E402

SHAPES = [(1, 1), (1, 37), (29, 1), (31, 45), (64, 70), (17, 129)]


def _masks(rng: np.random.Generator):
    for shape in SHAPES:
        for p in (0.0, 0.3, 0.55, 0.8, 1.0):
            yield rng.random(shape) < p


# ------------------------------------------------------------------ label


@pytest.mark.parametrize("conn, sk", [(4, 1), (8, 2), (1, 1), (2, 2)])
def test_label_equals_skimage(rng, conn, sk):
    for m in _masks(rng):
        got = label(m, connectivity=conn)
        want = skimage.measure.label(m, connectivity=sk)
        assert got.dtype == np.uint32
        np.testing.assert_array_equal(got, want)


def test_label_big_instrument_mask(rng):
    h, w = 480, 640
    yy, xx = np.mgrid[:h, :w]
    m = (np.abs(yy - 0.6 * xx - 50) < 40) & (xx < 450)
    m |= ((yy - 100) ** 2 + (xx - 500) ** 2) < 60**2
    m |= rng.random((h, w)) < 0.003
    for conn in (4, 8):
        np.testing.assert_array_equal(label(m, connectivity=conn), skimage.measure.label(m, connectivity=conn // 4))


def test_label_stats_equal_opencv(rng):
    for m in _masks(rng):
        c = label(m, connectivity=8, return_stats=True)
        n, cv_lab, stats, _ = cv2.connectedComponentsWithStats(m.astype(np.uint8), connectivity=8)
        assert c.n == n - 1
        assert c.labels.shape == m.shape
        # Match each of our labels with OpenCV's at its first pixel.
        for lab_ in range(1, c.n + 1):
            first = np.argmax(c.labels.ravel() == lab_)
            k = cv_lab.ravel()[first]
            x, y, bw, bh, area = stats[k]
            assert c.area[lab_] == area
            np.testing.assert_array_equal(c.bbox[lab_], [y, x, y + bh, x + bw])
        bg = ~m
        assert c.area[0] == bg.sum()
        if bg.any():
            rows, cols = np.nonzero(bg)
            np.testing.assert_array_equal(c.bbox[0], [rows.min(), cols.min(), rows.max() + 1, cols.max() + 1])
        else:
            np.testing.assert_array_equal(c.bbox[0], [0, 0, 0, 0])


def test_label_return_num_and_int_masks():
    m = np.array([[0, 3, 0, 1], [0, 0, 0, 1]], np.int64)
    lab, n = label(m, return_num=True)
    assert n == 2
    np.testing.assert_array_equal(lab, [[0, 1, 0, 2], [0, 0, 0, 2]])
    # Strided input.
    big = np.zeros((10, 10), bool)
    big[::2, ::2] = True
    np.testing.assert_array_equal(label(big[::2, ::2]), np.ones((5, 5), np.uint32))
    np.testing.assert_array_equal(label(big.T, connectivity=4), skimage.measure.label(big.T, connectivity=1))


@pytest.mark.parametrize(
    "kwargs",
    [{"connectivity": 3}, {"connectivity": 0}, {"connectivity": True}, {"connectivity": "8"}],
)
def test_label_bad_connectivity(kwargs):
    with pytest.raises(chromaseg.InvalidInputError, match="connectivity"):
        label(np.ones((3, 3), bool), **kwargs)


def test_label_bad_masks():
    with pytest.raises(chromaseg.InvalidInputError, match="mask"):
        label(np.ones((3, 3, 3), bool))
    with pytest.raises(chromaseg.InvalidInputError, match="empty"):
        label(np.ones((0, 3), bool))
    with pytest.raises(chromaseg.InvalidDtypeError, match="mask"):
        label(np.array([["a", "b"]]))


# ------------------------------------------------------------ small objects


@pytest.mark.parametrize("conn", [4, 8])
@pytest.mark.parametrize("size", [0, 1, 2, 5, 64])
def test_remove_small_objects_equals_skimage(rng, conn, size):
    for m in _masks(rng):
        want = skimage.morphology.remove_small_objects(m, max_size=size, connectivity=conn // 4)
        np.testing.assert_array_equal(remove_small_objects(m, max_size=size, connectivity=conn), want)
        # min_size is strict: min_size = k removes objects of fewer than k pixels.
        want_min = skimage.morphology.remove_small_objects(m, max_size=max(size - 1, 0), connectivity=conn // 4)
        np.testing.assert_array_equal(remove_small_objects(m, size, connectivity=conn), want_min)


@pytest.mark.parametrize("conn", [4, 8])
@pytest.mark.parametrize("size", [0, 1, 3, 10])
def test_remove_small_holes_equals_skimage(rng, conn, size):
    for m in _masks(rng):
        want = skimage.morphology.remove_small_holes(m, max_size=size, connectivity=conn // 4)
        np.testing.assert_array_equal(remove_small_holes(m, max_size=size, connectivity=conn), want)
        want_t = skimage.morphology.remove_small_holes(m, max_size=max(size - 1, 0), connectivity=conn // 4)
        np.testing.assert_array_equal(remove_small_holes(m, size, connectivity=conn), want_t)


def test_remove_small_defaults_and_errors(rng):
    m = rng.random((40, 50)) < 0.4
    np.testing.assert_array_equal(
        remove_small_objects(m), skimage.morphology.remove_small_objects(m, max_size=64, connectivity=2)
    )
    np.testing.assert_array_equal(
        remove_small_holes(m), skimage.morphology.remove_small_holes(m, max_size=64, connectivity=1)
    )
    with pytest.raises(chromaseg.InvalidInputError, match="not both"):
        remove_small_objects(m, 3, max_size=3)
    with pytest.raises(chromaseg.InvalidInputError, match="max_size"):
        remove_small_holes(m, max_size=-1)
    with pytest.raises(chromaseg.InvalidInputError, match="min_size"):
        remove_small_objects(m, 1.5)


# ------------------------------------------------------------------- SRG


def _pieces(rng, h, w, n, channels=1, dtype=np.uint8):
    """A piecewise-constant image (Voronoi cells of n sites) with one seed
    per piece; distinct piece values."""
    ys, xs = rng.integers(0, h, n), rng.integers(0, w, n)
    yy, xx = np.mgrid[:h, :w]
    d = (yy[..., None] - ys) ** 2 + (xx[..., None] - xs) ** 2
    cell = np.argmin(d, axis=-1)
    values = rng.choice(np.arange(0, 256, 7), size=(n, channels), replace=False if channels == 1 else True)
    img = values[cell].astype(dtype)
    seeds = np.zeros((h, w), np.uint32)
    seeds[ys, xs] = np.arange(1, n + 1)
    # Voronoi cells of distinct sites are 4-connected and contain their site.
    return img, seeds, (cell + 1).astype(np.uint32)


@pytest.mark.parametrize("queue", ["heap", "bucket"])
@pytest.mark.parametrize("conn", [4, 8])
def test_srg_piecewise_constant_gives_the_pieces(rng, queue, conn):
    for h, w, n in [(30, 40, 6), (50, 37, 12), (1, 60, 4), (60, 1, 3)]:
        img, seeds, want = _pieces(rng, h, w, n)
        # Where two sites tie for a pixel the cell is still one piece (argmin).
        got = seeded_region_growing(img[:, :, 0], seeds, connectivity=conn, queue=queue)
        np.testing.assert_array_equal(got, want)


def _tie_free(rng, h, w, c=1):
    base = np.repeat(np.repeat(rng.random((h // 8 + 1, w // 8 + 1, c)), 8, 0), 8, 1)[:h, :w]
    noise = rng.permutation(h * w * c).reshape(h, w, c) * (1e-3 / (h * w * c))
    return np.clip(0.8 * base + 0.1 * rng.random((h, w, c)) + noise, 0, 1)


def _random_seeds(rng, h, w, n, frac=0.03):
    s = np.zeros((h, w), np.uint32)
    pick = rng.random((h, w)) < frac
    s[pick] = rng.integers(1, n + 1, pick.sum())
    return s


@pytest.mark.parametrize("ties", ["nearest", "boundary"])
@pytest.mark.parametrize("conn", [4, 8])
def test_srg_equals_reference_on_tie_free_floats(rng, ties, conn):
    for c in (1, 3):
        img = _tie_free(rng, 23, 31, c)
        seeds = _random_seeds(rng, 23, 31, 4)
        want = srg_slow(img, seeds, connectivity=conn, ties=ties)
        got = seeded_region_growing(img if c > 1 else img[:, :, 0], seeds, connectivity=conn, ties=ties)
        np.testing.assert_array_equal(got, want)
        got32 = seeded_region_growing(img.astype(np.float32), seeds, connectivity=conn, ties=ties)
        np.testing.assert_array_equal(got32, srg_slow(img.astype(np.float32), seeds, connectivity=conn, ties=ties))


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
@pytest.mark.parametrize("ties", ["nearest", "boundary"])
def test_srg_equals_reference_on_integer_images_with_ties(rng, dtype, ties):
    # Many equal δ: the FIFO counter rule decides, identically in both.
    top = 255 if dtype == np.uint8 else 65535
    for c in (1, 3):
        img = (rng.integers(0, 6, (19, 27, c)) * (top // 5)).astype(dtype)
        seeds = _random_seeds(rng, 19, 27, 3, 0.05)
        mask = rng.random((19, 27)) < 0.85
        for m in (None, mask):
            want = srg_slow(img, seeds, mask=m, ties=ties)
            got = seeded_region_growing(img, seeds, mask=m, ties=ties)
            np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("step", [0.25, 1.0, 3.0])
def test_srg_bucket_equals_reference_bucket_order(rng, step):
    for dtype in (np.uint8, np.float64):
        img = _tie_free(rng, 21, 26, 1)
        if dtype == np.uint8:
            img = (img * 255).astype(np.uint8)
        seeds = _random_seeds(rng, 21, 26, 3)
        want = srg_slow(img, seeds, queue="bucket", bucket_step=step)
        got = seeded_region_growing(img, seeds, queue="bucket", bucket_step=step)
        np.testing.assert_array_equal(got, want)


def test_srg_bucket_equals_heap_on_integer_pieces(rng):
    # Constant pieces, seeds only inside their own piece: every region mean
    # stays the piece's integer value, δ is an integer, each bucket of width
    # 1 holds equal δ, and the two orders agree.
    for h, w, n in [(40, 50, 8), (64, 64, 20)]:
        img, seeds, cells = _pieces(rng, h, w, n)
        extra = rng.random((h, w)) < 0.2
        seeds[extra] = cells[extra]
        for conn in (4, 8):
            a = seeded_region_growing(img, seeds, connectivity=conn, queue="heap")
            b = seeded_region_growing(img, seeds, connectivity=conn, queue="bucket", bucket_step=1.0)
            np.testing.assert_array_equal(a, b)


def test_srg_bucket_close_to_heap_on_tie_free_data(rng):
    # Measured agreement on 96 x 128 tie-free floats, 1 % seeds, 5 regions:
    # 0.25-level buckets agree on >= 99 % of the grown pixels.
    img = _tie_free(rng, 96, 128, 1)
    seeds = _random_seeds(rng, 96, 128, 5, 0.01)
    a = seeded_region_growing(img, seeds, queue="heap")
    b = seeded_region_growing(img, seeds, queue="bucket", bucket_step=0.25)
    grown = seeds == 0
    assert (a == b)[grown].mean() >= 0.99


def test_srg_mask_channel_axis_and_boundary(rng):
    img = _tie_free(rng, 20, 24, 3)
    seeds = _random_seeds(rng, 20, 24, 3, 0.05)
    mask = np.ones((20, 24), bool)
    mask[:, 11] = False
    got = seeded_region_growing(np.moveaxis(img, -1, 0), seeds, mask=mask, channel_axis=0)
    np.testing.assert_array_equal(got, srg_slow(img, seeds, mask=mask))
    assert (got[:, 11] == 0).all()
    b = seeded_region_growing(img, seeds, ties="boundary")
    assert (b == SRG_BOUNDARY).any()
    assert SRG_BOUNDARY == 2**32 - 1


def test_srg_degenerate_inputs():
    one = seeded_region_growing(np.zeros((1, 1), np.uint8), np.ones((1, 1), np.uint32))
    np.testing.assert_array_equal(one, [[1]])
    # No seeds: nothing is labelled.
    np.testing.assert_array_equal(seeded_region_growing(np.zeros((3, 4)), np.zeros((3, 4), int)), np.zeros((3, 4)))
    # Constant image, two seeds: FIFO order splits the row in the middle.
    row = seeded_region_growing(np.full((1, 6), 9, np.uint8), np.array([[1, 0, 0, 0, 0, 2]]))
    np.testing.assert_array_equal(row, srg_slow(np.full((1, 6), 9, np.uint8), np.array([[1, 0, 0, 0, 0, 2]])))
    # Sparse huge labels are kept.
    s = np.zeros((2, 3), np.uint32)
    s[0, 0], s[1, 2] = 4_000_000_000, 7
    out = seeded_region_growing(np.array([[0, 0, 200], [0, 200, 200]], np.uint8), s)
    np.testing.assert_array_equal(out, [[4_000_000_000, 4_000_000_000, 7], [4_000_000_000, 7, 7]])


def test_srg_bad_inputs():
    img = np.zeros((4, 5), np.uint8)
    s = np.zeros((4, 5), np.uint32)
    with pytest.raises(chromaseg.InvalidInputError, match="seeds"):
        seeded_region_growing(img, np.zeros((4, 4), np.uint32))
    with pytest.raises(chromaseg.InvalidInputError, match="seeds"):
        seeded_region_growing(img, -np.ones((4, 5), np.int64))
    with pytest.raises(chromaseg.InvalidInputError, match="seeds"):
        seeded_region_growing(img, np.full((4, 5), 2**32 - 1, np.uint32))
    with pytest.raises(chromaseg.InvalidDtypeError, match="seeds"):
        seeded_region_growing(img, s.astype(np.float64))
    with pytest.raises(chromaseg.InvalidInputError, match="mask"):
        seeded_region_growing(img, s, mask=np.ones((3, 5), bool))
    with pytest.raises(chromaseg.InvalidInputError, match="ties"):
        seeded_region_growing(img, s, ties="middle")  # type: ignore[arg-type]
    with pytest.raises(chromaseg.InvalidInputError, match="queue"):
        seeded_region_growing(img, s, queue="fifo")  # type: ignore[arg-type]
    with pytest.raises(chromaseg.InvalidInputError, match="bucket_step"):
        seeded_region_growing(img, s, queue="bucket", bucket_step=0.0)
    with pytest.raises(chromaseg.InvalidInputError, match="bucket_step"):
        seeded_region_growing(img, s, queue="bucket", bucket_step=float("nan"))
    with pytest.raises(chromaseg.InvalidInputError, match=r"\[0, 1\]"):
        seeded_region_growing(np.full((4, 5), 2.0), s)
    with pytest.raises(chromaseg.InvalidInputError, match="finite"):
        seeded_region_growing(np.full((4, 5), np.nan), s)
    with pytest.raises(chromaseg.InvalidInputError, match="empty"):
        seeded_region_growing(np.zeros((0, 5), np.uint8), np.zeros((0, 5), np.uint32))
    with pytest.raises(chromaseg.InvalidInputError, match="connectivity"):
        seeded_region_growing(img, s, connectivity=6)


def test_concurrent_calls_from_python_threads(rng):
    # Per-thread workspaces: calls from many threads at once give the
    # results of sequential calls.
    from threads_helpers import run_concurrently

    imgs = [_tie_free(rng, 40, 50, 1)[:, :, 0] for _ in range(8)]
    seeds = [_random_seeds(rng, 40, 50, 4) for _ in range(8)]
    masks = [rng.random((40, 50)) < 0.5 for _ in range(8)]
    want = {k: (seeded_region_growing(imgs[k], seeds[k], queue="heap" if k % 2 else "bucket"),
                label(masks[k]), remove_small_holes(masks[k], max_size=3)) for k in range(8)}
    got = run_concurrently(
        lambda k: (seeded_region_growing(imgs[k], seeds[k], queue="heap" if k % 2 else "bucket"),
                   label(masks[k]), remove_small_holes(masks[k], max_size=3)),
        8,
    )
    for k in range(8):
        for a, b in zip(got[k], want[k]):  # type: ignore[call-overload]
            np.testing.assert_array_equal(a, b)
