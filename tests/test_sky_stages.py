"""chromaseg.sky stage by stage, against numpy transcriptions built from pixels.

Issue 17, item 0: tests that would catch a broken classifier.

* The learning database, the refinement table and ``predict`` are recomputed
  here from the pixels of the training frames (numpy only: bincounts of the
  region labels, colour bins and truth masks; the MSRC rule written out), so
  that a change to any of them cannot pass by agreeing with itself. The only
  chromaseg input of these transcriptions is the segmentation (labels of
  :func:`chromaseg.sky.segment`), the stage *before* the ones transcribed; the
  segmentation has its own references in ``test_sky.py`` / ``test_regions.py``.
* Synthetic scenes are built so that each stage is needed, and each stage is
  turned off through the public parameters: the result must get worse by a
  stated margin.
* ``SkyClassifier.paper()`` and every simplification invariant are checked
  for accuracy, not only for running.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from chromaseg import color, sky

# ------------------------------------------------------------ synthetic scenes


def _lens(h: int, w: int) -> np.ndarray:
    yy, xx = np.mgrid[:h, :w]
    roi: np.ndarray = (yy - h / 2 + 0.5) ** 2 + (xx - w / 2 + 0.5) ** 2 <= (min(h, w) / 2 - 1) ** 2
    return roi


def foliage(seed: int, h: int = 64, w: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """Blue sky above a green canopy in which 6 % of the pixels, scattered
    one by one, are sky seen through the leaves: no region boundary follows
    them, only the pixel refinement can recover them."""
    rng = np.random.default_rng(seed)
    yy, _ = np.mgrid[:h, :w]
    cut = h // 3 + int(rng.integers(-3, 4))
    img = np.empty((h, w, 3))
    img[:] = (50, 90, 40)
    truth = yy < cut
    gaps = (yy >= cut) & (rng.random((h, w)) < 0.06)
    truth = truth | gaps
    img[truth] = (95, 150, 225)
    img += rng.normal(0, 4, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8), truth


def litter(seed: int, h: int = 64, w: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """Blue sky above dark ground strewn with 4 x 4 patches of exactly the
    sky's colour that are not sky (blue litter, puddles reflecting it). Alone,
    a patch is a tiny region with a sky histogram; merged into the ground
    around it (``min_size``), it takes the ground's class, which the
    refinement table then keeps for that colour."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:h, :w]
    cut = h // 3 + int(rng.integers(-3, 4)) // 2 * 2
    img = np.empty((h, w, 3))
    img[:] = (70, 60, 55)
    truth = yy < cut
    img[truth] = (95, 150, 225)
    patches = (yy >= cut + 4) & ((yy - cut) % 12 < 4) & (xx % 12 < 4) & (yy < h - 2)
    img[patches] = (95, 150, 225)
    img += rng.normal(0, 4, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8), truth


def facade(seed: int, h: int = 64, w: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """Bright sky (190, 205, 235) above a bright facade 30 levels away in R
    and B, above dark ground. The ET stretches bright differences (and
    squeezes dark ones): with it SRM keeps sky and facade apart at the
    default half resolution; without it SRM merges them there (at full
    resolution it keeps them apart either way)."""
    rng = np.random.default_rng(seed)
    yy, _ = np.mgrid[:h, :w]
    cut = h // 2 + int(rng.integers(-4, 5))
    img = np.empty((h, w, 3))
    img[:] = (20, 20, 20)
    truth = yy < cut
    img[truth] = (190, 205, 235)
    img[(yy >= cut) & (yy < cut + 14)] = (220, 205, 205)
    img += rng.normal(0, 2, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8), truth


def lensed(gen: Any, seed: int, surround: int = 255) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A scene inside a fisheye lens circle, ``surround`` outside."""
    img, truth = gen(seed)
    roi = _lens(*truth.shape)
    img[~roi] = surround
    return img, truth & roi, roi


def dataset(gen: Any, n: int, **kw: Any) -> tuple[list[np.ndarray], list[np.ndarray]]:
    frames = [gen(s, **kw) for s in range(n)]
    return [f[0] for f in frames], [f[1] for f in frames]


# ------------------------------------------------- numpy transcriptions


def _rgb_bins(rgb: np.ndarray, levels: int) -> np.ndarray:
    """Joint RGB bin of every pixel, channel 0 most significant, from uint8."""
    q = rgb.astype(np.int64) * levels // 256
    out: np.ndarray = (q[..., 0] * levels + q[..., 1]) * levels + q[..., 2]
    return out


def _region_hists(rgb: np.ndarray, labels: np.ndarray, roi: np.ndarray | None, levels: int) -> tuple[np.ndarray, np.ndarray]:
    """Square-rooted normalised joint RGB histogram and valid-pixel count of every region."""
    sel = np.ones(labels.shape, bool) if roi is None else roi
    n = int(labels.max()) + 1
    b = levels**3
    flat = labels[sel].astype(np.int64) * b + _rgb_bins(rgb, levels)[sel]
    h = np.bincount(flat, minlength=n * b).reshape(n, b).astype(np.float64)
    cnt = h.sum(axis=1)
    hist = np.sqrt(np.divide(h, cnt[:, None], out=np.zeros_like(h), where=cnt[:, None] > 0))
    return hist, cnt.astype(np.int64)


def _majority(labels: np.ndarray, truth: np.ndarray, roi: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per region: valid pixels, sky pixels, majority class (ties to sky)."""
    sel = np.ones(labels.shape, bool) if roi is None else roi
    n = int(labels.max()) + 1
    total = np.bincount(labels[sel].astype(np.int64), minlength=n)
    pos = np.bincount(labels[sel].astype(np.int64), weights=truth[sel].astype(np.float64), minlength=n)
    return total, pos, (total > 0) & (2 * pos >= total)


def _labels(clf: sky.SkyClassifier, img: np.ndarray, roi: np.ndarray | None) -> np.ndarray:
    seg = sky.segment(img, clf.invariant, transform=clf.transform, roi=roi, q=clf.q, min_size=clf.min_size,
                      scale=clf.scale, window=clf.window)
    return seg.labels


def numpy_fit(clf: sky.SkyClassifier, imgs: list[np.ndarray], masks: list[np.ndarray],
              rois: list[np.ndarray | None]) -> dict[str, np.ndarray]:
    """The database (RGB histograms, classes, sizes, sources) and the refinement
    table of ``clf``'s settings, from the pixels of the training frames.

    Database: the regions whose majority class holds >= purity of their valid
    pixels and that have >= min_region of them. Table, for region class c and
    colour bin b: (sky pixels + 2c) / (pixels + 2) over the valid pixels of
    colour b in regions of majority class c.
    """
    L = clf.refine_levels
    counts = np.zeros((2, 2, L**3))
    rows, ys, sizes, src = [], [], [], []
    for i, (img, truth, roi) in enumerate(zip(imgs, masks, rois)):
        labels = _labels(clf, img, roi)
        hist, cnt = _region_hists(img, labels, roi, clf.levels)
        total, pos, maj = _majority(labels, truth, roi)
        frac = np.divide(pos, total, out=np.zeros(total.size), where=total > 0)
        keep = (total >= clf.min_region) & (np.maximum(frac, 1 - frac) >= clf.purity)
        rows.append(hist[keep])
        ys.append(maj[keep])
        sizes.append(cnt[keep])
        src.append(np.full(int(keep.sum()), i))
        sel = np.ones(labels.shape, bool) if roi is None else roi
        bins = _rgb_bins(img, L)
        region_class = maj[labels]
        for c in (0, 1):
            s = sel & (region_class == bool(c))
            np.add.at(counts[c, 0], bins[s], 1.0)
            np.add.at(counts[c, 1], bins[s], truth[s].astype(np.float64))
    table = (counts[:, 1] + np.array([[0.0], [2.0]])) / (counts[:, 0] + 2.0)
    return {"hist": np.concatenate(rows), "sky": np.concatenate(ys), "sizes": np.concatenate(sizes),
            "source": np.concatenate(src), "table": table}


def numpy_predict(ref: dict[str, np.ndarray], clf: sky.SkyClassifier, img: np.ndarray,
                  roi: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MSRC (mean of the K best Bhattacharyya coefficients per class, sky on
    ties) on the regions, then the refinement table at every pixel's colour
    and its region's class; False outside the ROI. Also returns the region
    scores (sky, other) and the labels."""
    labels = _labels(clf, img, roi)
    hist, cnt = _region_hists(img, labels, roi, clf.levels)
    bc = np.clip(hist @ ref["hist"].T, 0.0, 1.0)
    scores = np.zeros((hist.shape[0], 2))
    for j, cls in enumerate((True, False)):
        s = np.sort(bc[:, ref["sky"] == cls], axis=1)[:, ::-1][:, : clf.k]
        scores[:, j] = s.mean(axis=1)
    scores[cnt == 0] = 0.0
    region_sky = (cnt > 0) & (scores[:, 0] >= scores[:, 1])
    if clf.refine:
        pred = ref["table"][region_sky[labels].astype(int), _rgb_bins(img, clf.refine_levels)] > 0.5
    else:
        pred = region_sky[labels]
    if roi is not None:
        pred &= roi
    return pred, scores, labels


# --------------------------------------------- database and refinement table


@pytest.mark.parametrize("refine_levels, lens", [(64, False), (16, True), (4, True)])
def test_database_and_refinement_table_match_a_numpy_transcription(refine_levels: int, lens: bool) -> None:
    imgs, masks = dataset(foliage, 3)
    rois: list[np.ndarray | None] = [None] * 3
    if lens:
        roi = _lens(64, 64)
        for im in imgs:
            im[~roi] = 255  # a white surround, which must not count
        masks = [m & roi for m in masks]
        rois = [roi] * 3
    clf = sky.SkyClassifier(min_region=50, refine_levels=refine_levels).fit(imgs, masks, rois)
    ref = numpy_fit(clf, imgs, masks, rois)
    db = clf.database
    assert len(db) == ref["hist"].shape[0] >= 6
    np.testing.assert_array_equal(db.sky, ref["sky"])
    np.testing.assert_array_equal(db.sizes, ref["sizes"])
    np.testing.assert_array_equal(db.source, ref["source"])
    # float32 square roots of exact ratios: within one float32 ulp of 1.
    np.testing.assert_allclose(db.hist, ref["hist"], rtol=0, atol=1.2e-7)
    assert clf.refine_table is not None and clf.refine_table.dtype == np.float32
    assert clf.refine_table.shape == ref["table"].shape == (2, refine_levels**3)
    np.testing.assert_allclose(clf.refine_table, ref["table"], rtol=1.2e-7, atol=0)
    # The transcription is not vacuous: both classes learned colours that
    # flip their region's class (sky through leaves, in not-sky regions).
    assert (ref["table"][0] > 0.5).any() and (ref["table"][1] <= 0.5).any()


def test_refinement_table_hand_values() -> None:
    """A frame counted by hand: a blue sky half and a green ground half; in
    the ground, 5 red pixels of which 3 are sky (truth); in the sky, 4 white
    pixels of which 1 is sky. ``min_size`` = 20 merges every 1-pixel spot
    into the region around it, so the region classes are those of the halves."""
    img = np.zeros((40, 40, 3), np.uint8)
    truth = np.zeros((40, 40), bool)
    img[:20] = (100, 150, 230)
    truth[:20] = True
    img[20:] = (60, 90, 40)
    red = [(25, 5), (25, 15), (25, 25), (35, 5), (35, 15)]
    white = [(5, 5), (5, 15), (15, 5), (15, 15)]
    for y, x in red:
        img[y, x] = (200, 40, 40)
    for y, x in red[:3]:
        truth[y, x] = True
    for y, x in white:
        img[y, x] = (250, 250, 250)
        truth[y, x] = False
    truth[white[0]] = True
    clf = sky.SkyClassifier(scale=1, min_size=20, min_region=1, refine_levels=16, k=1).fit([img], [truth])
    labels = _labels(clf, img, None)
    assert len(np.unique(labels)) == 2  # the two halves, spots merged
    t = clf.refine_table
    assert t is not None

    def b(c: tuple[int, int, int]) -> int:
        return (c[0] // 16 * 16 + c[1] // 16) * 16 + c[2] // 16

    # (sky pixels + 2c) / (pixels + 2), c = the region's class (row).
    assert t[1, b((100, 150, 230))] == np.float32(398 / 398)  # 396 blue sky pixels
    assert t[0, b((100, 150, 230))] == 0.0  # never seen in the ground: 0 / 2
    assert t[0, b((60, 90, 40))] == 0.0  # 395 ground pixels, none sky: 0 / 397
    assert t[1, b((60, 90, 40))] == 1.0  # never seen in the sky: 2 / 2
    assert t[0, b((200, 40, 40))] == np.float32(3 / 7)  # 3 sky of 5, ground region
    assert t[1, b((200, 40, 40))] == 1.0
    assert t[1, b((250, 250, 250))] == np.float32(3 / 6)  # 1 sky of 4, sky region: (1 + 2) / (4 + 2)
    assert t[0, b((250, 250, 250))] == 0.0
    # So predict re-labels the red pixels not-sky (3/7 <= 0.5) and the white
    # ones not-sky (0.5 is not > 0.5), the rest by region.
    pred = clf.predict(img)
    want = np.zeros((40, 40), bool)
    want[:20] = True
    for y, x in white:
        want[y, x] = False
    np.testing.assert_array_equal(pred, want)
    # Each entry is learned from the pixels: one more sky red pixel moves it.
    truth2 = truth.copy()
    truth2[red[3]] = True
    t2 = sky.SkyClassifier(scale=1, min_size=20, min_region=1, refine_levels=16, k=1).fit([img], [truth2]).refine_table
    assert t2 is not None and t2[0, b((200, 40, 40))] == np.float32(4 / 7)


@pytest.mark.parametrize("refine", [True, False])
def test_predict_matches_a_numpy_transcription(refine: bool) -> None:
    imgs, masks = dataset(foliage, 5)
    roi = _lens(64, 64)
    for im in imgs:
        im[~roi] = 0
    masks = [m & roi for m in masks]
    rois: list[np.ndarray | None] = [roi] * 5
    clf = sky.SkyClassifier(min_region=50, refine=refine).fit(imgs[:3], masks[:3], rois[:3])
    ref = numpy_fit(clf, imgs[:3], masks[:3], rois[:3])
    for img in imgs[3:]:
        want, scores, labels = numpy_predict(ref, clf, img, roi)
        rp = clf.predict_regions(img, roi)
        np.testing.assert_array_equal(rp.labels, labels)
        np.testing.assert_allclose(rp.scores, scores, atol=1e-6)
        # No score difference so close to 0 that float32 could flip the class.
        valid = rp.counts > 0
        assert np.abs(scores[valid, 0] - scores[valid, 1]).min() > 1e-4
        np.testing.assert_array_equal(clf.predict(img, roi), want)


# ------------------------------------------- each stage turned off: worse


def _accuracy(clf: sky.SkyClassifier, imgs: list[np.ndarray], masks: list[np.ndarray], roi: Any = None) -> float:
    return float(np.mean([(clf.predict(i, roi) == m).mean() for i, m in zip(imgs, masks)]))


def test_stage_refinement_off_loses_the_sky_through_leaves() -> None:
    imgs, masks = dataset(foliage, 5)
    on = _accuracy(sky.SkyClassifier(min_region=50).fit(imgs[:3], masks[:3]), imgs[3:], masks[3:])
    off = _accuracy(sky.SkyClassifier(min_region=50, refine=False).fit(imgs[:3], masks[:3]), imgs[3:], masks[3:])
    # The gaps are 6 % of the canopy (about 4 % of the frame): region
    # classes cannot recover any of them, the refinement recovers most.
    assert on >= 0.98  # measured 0.9854
    assert on - off >= 0.03  # measured 0.9854 - 0.9402 = 0.045


def test_stage_small_region_merging_off_keeps_litter_as_sky() -> None:
    imgs, masks = dataset(litter, 5)
    on = _accuracy(sky.SkyClassifier(min_region=50).fit(imgs[:3], masks[:3]), imgs[3:], masks[3:])
    off = _accuracy(sky.SkyClassifier(min_region=50, min_size=0).fit(imgs[:3], masks[:3]), imgs[3:], masks[3:])
    assert on >= 0.975  # measured 0.9844
    assert on - off >= 0.03  # measured 0.9844 - 0.9338 = 0.051 (the patches: about 6 % of the frame)


def _oracle(labels: np.ndarray, truth: np.ndarray) -> float:
    """Accuracy of the regions labelled by their truth majority (numpy)."""
    _, _, maj = _majority(labels, truth, None)
    return float((maj[labels] == truth).mean())


def test_stage_exponential_transform_off_merges_bright_facade_and_sky() -> None:
    imgs, masks = dataset(facade, 5)
    with_et = sky.SkyClassifier(min_region=50)
    without = sky.SkyClassifier(min_region=50, transform=None)
    on = np.mean([_oracle(_labels(with_et, i, None), m) for i, m in zip(imgs, masks)])
    off = np.mean([_oracle(_labels(without, i, None), m) for i, m in zip(imgs, masks)])
    # The facade is 14 of 64 rows (22 % of the frame): merged with the sky,
    # the best any region classifier can do loses most of it.
    assert on >= 0.98  # measured 0.9906
    assert on - off >= 0.15  # measured 0.9906 - 0.7906 = 0.200
    assert _accuracy(with_et.fit(imgs[:3], masks[:3]), imgs[3:], masks[3:]) >= 0.98  # measured 0.999
    # Without the ET no learning region is sky (every sky region is mixed
    # with the facade beyond the purity), so MSRC cannot even be trained.
    with pytest.raises(sky.DatabaseError, match="both classes"):
        without.fit(imgs[:3], masks[:3])


def test_stage_lens_roi_off_at_prediction_calls_the_white_surround_sky() -> None:
    frames = [lensed(foliage, s, 255) for s in range(5)]
    imgs, masks, rois = [f[0] for f in frames], [f[1] for f in frames], [f[2] for f in frames]
    clf = sky.SkyClassifier(min_region=50).fit(imgs[:3], masks[:3], rois[:3])
    on = np.mean([(clf.predict(i, r) == m).mean() for i, m, r in zip(imgs[3:], masks[3:], rois[3:])])
    auto = np.mean([(clf.predict(i, "auto") == m).mean() for i, m in zip(imgs[3:], masks[3:])])
    off = np.mean([(clf.predict(i, None) == m).mean() for i, m in zip(imgs[3:], masks[3:])])
    assert 1 - rois[0].mean() == pytest.approx(0.2617, abs=1e-4)  # the surround
    # lens_roi's 2-pixel margin drops the lens rim (488 of the 64 x 64 pixels).
    assert on >= 0.975 and auto >= 0.92  # measured 0.9828 / 0.9341
    # Without the ROI, most of the white surround is classified sky.
    assert on - off >= 0.12  # measured 0.9828 - 0.8264 = 0.156


def test_stage_invariant_is_inert_with_the_default_global_window() -> None:
    """Not a stage to turn off: the ET is invariant to any per-channel
    positive affine map, so affine normalisation over the whole image
    (``window=None``, the default) followed by the ET is RGB + ET
    (documented). Turning the invariant off must change nothing; a local
    window does change the segmentation."""
    imgs, masks = dataset(foliage, 4)
    a = sky.SkyClassifier(min_region=50).fit(imgs[:3], masks[:3])
    b = sky.SkyClassifier(min_region=50, invariant=None).fit(imgs[:3], masks[:3])
    np.testing.assert_array_equal(a.predict(imgs[3]), b.predict(imgs[3]))
    np.testing.assert_array_equal(_labels(a, imgs[3], None), _labels(b, imgs[3], None))
    # Likewise every invariant that is a per-channel positive scale of RGB
    # over the image: greyworld (C / mean C), maxrgb (C / max C) and redcoord
    # (the global z-score) -- the ET undoes the scale.
    for name in ("greyworld", "maxrgb", "redcoord"):
        c = sky.SkyClassifier(min_region=50, invariant=name)
        np.testing.assert_array_equal(_labels(c, imgs[3], None), _labels(b, imgs[3], None))
    # A local window is not a global scale: it changes the segmentation.
    local = sky.SkyClassifier(min_region=50, window=15)
    assert not np.array_equal(_labels(local, imgs[3], None), _labels(a, imgs[3], None))


# ------------------------------------- the paper's configuration, every invariant

#: The invariants computed from 3 x 3 derivatives: zero on flat areas.
DERIVATIVE_INVARIANTS = ("ccci", "m1m2m3", "m4m5m6")


@pytest.mark.parametrize("name", [n for n in color.INVARIANTS if n not in DERIVATIVE_INVARIANTS])
def test_every_pixel_and_image_invariant_simplification_classifies(name: str) -> None:
    imgs, masks = dataset(facade, 4)
    clf = sky.SkyClassifier(invariant=name, min_region=50).fit(imgs[:3], masks[:3])
    assert _accuracy(clf, imgs[3:], masks[3:]) >= 0.99, name  # measured 0.9978 or 1.0 for every one


@pytest.mark.parametrize("name", DERIVATIVE_INVARIANTS)
def test_derivative_invariant_simplification_leaves_no_pure_learning_region(name: str) -> None:
    """A derivative invariant is zero on every flat area, so its ET image
    hardly separates sky from facade: the regions mix the classes beyond the
    purity, and nothing is learned (the paper ranks these couples last)."""
    imgs, masks = dataset(facade, 4)
    clf = sky.SkyClassifier(invariant=name, min_region=1)
    oracle = np.mean([_oracle(_labels(clf, i, None), m) for i, m in zip(imgs, masks)])
    assert oracle < 0.9
    with pytest.raises(sky.DatabaseError):
        clf.fit(imgs[:3], masks[:3])


def test_fit_that_learns_nothing_says_why() -> None:
    imgs, masks = dataset(facade, 3)
    with pytest.raises(sky.DatabaseError, match="purity|min_region"):
        sky.SkyClassifier(invariant="ccci", min_region=1).fit(imgs, masks)


def test_paper_configuration_is_the_papers_and_classifies() -> None:
    p = sky.SkyClassifier.paper().settings()
    d = sky.SkyClassifier().settings()
    assert {k: p[k] for k in ("q", "min_size", "scale", "min_region", "refine")} == {
        "q": 32.0, "min_size": 0, "scale": 1, "min_region": 20, "refine": False}
    assert {k: p[k] for k in ("descriptor", "invariant", "transform", "classifier", "k", "levels", "window")} == {
        "descriptor": "rgb", "invariant": "affine", "transform": "exponential", "classifier": "msrc", "k": 5,
        "levels": 16, "window": None}
    assert p != d
    for gen, floor in ((facade, 0.99), (foliage, 0.99), (litter, 0.92)):  # measured 1.0, 0.9998, 0.9355
        imgs, masks = dataset(gen, 5)
        clf = sky.SkyClassifier.paper().fit(imgs[:3], masks[:3])
        assert _accuracy(clf, imgs[3:], masks[3:]) >= floor, gen.__name__
        # The paper's predict is the region classes, nothing more.
        rp = clf.predict_regions(imgs[3])
        np.testing.assert_array_equal(clf.predict(imgs[3]), rp.sky[rp.labels])


# ------------------------------------------------------ real fisheye frames

#: Accuracy and MCC measured on 2026-12-18 (main at dcbf2f1) with
#: ``SkyClassifier(invariant=name)`` learned from fisheye_gnss frames
#: 0, 6, ..., 24 and scored on frames 36 and 44 inside the lens; the floors
#: below are these minus 0.02. c1c2c3 is left out: on this small split it
#: scores 0.703 / 0.020 (0.885 / 0.714 with the 10 training frames of
#: test_realdata), too unstable for a floor; ccci, m1m2m3, m4m5m6 and o1o2
#: learn no sky region at all with the 10 frames (fit raises DatabaseError;
#: for o1o2, one region of frame 0 holds 659 k lens pixels, 68 % of them sky:
#: the ET's global extremes squeeze most values near 0).
REAL_INVARIANTS = {
    "affine": (0.8844, 0.7490),
    "rgb_rank": (0.8786, 0.7433),
    "chromaticity": (0.8878, 0.7462),
    "l1l2l3": (0.8616, 0.7120),
    "crcgcb": (0.8813, 0.7485),
    "a1a2a3": (0.8675, 0.7292),
    "hsl": (0.8698, 0.7288),
    "crcb": (0.8804, 0.7496),
}


@pytest.mark.realdata
def test_invariant_simplifications_on_fisheye_frames(shared_data: Any) -> None:
    """Floors of the simplification couples beyond affine (the paper's Table 3
    ranks them), within 0.02 of :data:`REAL_INVARIANTS`."""
    import csv

    from chromaseg import metrics
    from chromaseg.io import imread

    root = shared_data / "sky" / "fisheye_gnss"
    with open(root / "manifest.csv") as f:
        rows = list(csv.DictReader(f))
    roi = imread(root / "roi_mask.png", mode="gray") > 127

    def load(idx: list[int]) -> tuple[list[np.ndarray], list[np.ndarray]]:
        return ([imread(root / rows[i]["image"]) for i in idx],
                [imread(root / rows[i]["mask"], mode="gray") > 127 for i in idx])

    train, test = load(list(range(0, 30, 6))), load([36, 44])
    for name, (acc, mcc) in REAL_INVARIANTS.items():
        clf = sky.SkyClassifier(invariant=name).fit(*train, roi)
        s = metrics.segmentation_scores([clf.predict(i, roi) for i in test[0]], test[1], roi)
        assert s.accuracy >= acc - 0.02 and s.mcc >= mcc - 0.02, (name, s.accuracy, s.mcc)
