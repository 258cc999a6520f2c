"""The colour kernels on the real evaluation frames (research data in
../shared/data, never copied here; skipped when absent)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from chromaseg import color
from chromaseg.io import imread

pytestmark = pytest.mark.realdata


def _first(folder: Path, n: int) -> list[Path]:
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in {".png", ".jpg", ".jpeg"})
    return files[:n]


def test_fisheye_invariants_inside_the_lens(shared_data: Path) -> None:
    root = shared_data / "sky" / "fisheye_gnss"
    roi = imread(root / "roi_mask.png", mode="gray") > 127
    for path in _first(root / "images", 3):
        img = imread(path)
        assert img.shape[:2] == roi.shape
        for name in color.INVARIANTS:
            out = color.invariant(img, name, roi)
            assert np.isfinite(out).all(), name
        # Per-image statistics come from the lens only: greyworld has mean 1
        # and the affine normalisation mean 0 / deviation 1 inside it.
        grey = color.invariant(img.astype(np.float64) / 255, "greyworld", roi)
        np.testing.assert_allclose(grey[roi].mean(axis=0), 1.0, rtol=1e-9)
        aff = color.invariant(img.astype(np.float64) / 255, "affine", roi)
        np.testing.assert_allclose(aff[roi].mean(axis=0), 0.0, atol=1e-9)
        np.testing.assert_allclose(aff[roi].std(axis=0), 1.0, rtol=1e-9)
        simplified = color.exponential_transform(aff, mask=roi)
        assert simplified[roi].min() == 0.0 and simplified[roi].max() == pytest.approx(255.0)


def test_instrument_frames_purity(shared_data: Path) -> None:
    root = shared_data / "instrument" / "endovis15_rigid"
    for path in _first(root / "images", 3):
        img = imread(path)
        p = color.purity(img)
        # Independent numpy form of S' on the real frame.
        mx = img.max(axis=2).astype(np.float64)
        mn = img.min(axis=2).astype(np.float64)
        ref = np.where(mx > 0, (mx - mn) / np.maximum(mx, 1), 0.0)
        np.testing.assert_allclose(p, ref, atol=1e-6)
        high = color.high_intensity_mask(img)
        np.testing.assert_array_equal(high, img.astype(np.int64).sum(axis=2) > 3 * 0.9 * 255)


def test_srm_grey_matches_dpm_srm_on_real_frames(shared_data: Path) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from test_regions import assert_matches_dpm

    frames = _first(shared_data / "instrument" / "endovis15_rigid" / "images", 2)
    frames += _first(shared_data / "sky" / "fisheye_gnss" / "images", 1)
    for path in frames:
        grey = imread(path, mode="gray")
        for q in (25.0, 100.0):
            seg = assert_matches_dpm(grey, q)
            assert 1 < seg.n_regions < grey.size


def test_srm_rgb_real_crop_matches_slow_transcription(shared_data: Path) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import reference_regions as ref

    from chromaseg import regions

    img = imread(_first(shared_data / "sky" / "fisheye_gnss" / "images", 1)[0])
    crop = np.ascontiguousarray(img[400:456, 430:490])
    nielsen = {**regions.NIELSEN, "min_size": crop.shape[0] * crop.shape[1] // 1000}
    for kw, ref_kw in (({}, {}), (regions.NIELSEN, nielsen)):
        ref_kw = {("small_pass" if k == "small_regions" else k): v for k, v in ref_kw.items()}
        got = regions.srm(crop, 32, **kw)
        np.testing.assert_array_equal(got.labels, ref.srm_slow(crop, 32, **ref_kw))


def _shaft_found(pair: object, shaft: np.ndarray, min_px: int = 500, near: float = 8.0,
                 max_angle: float = 5.0, max_distance: float = 5.0) -> tuple[bool, float] | None:
    """The evaluation's line rule (benches/evaluate_instrument.py), in numpy /
    scipy / scikit-image: None when ``masks_shaft`` has no shaft component of
    ``min_px`` pixels; else whether both lines lie within ``max_angle``
    degrees and ``max_distance`` px of the nearest component's boundary
    (image border excluded), and the worse line's mean distance.

    For each line, only the part of its segment beside the component counts;
    the angle is against the principal axis of the boundary pixels within
    ``near`` px of that part (fewer than 10 of them: 90 degrees); the
    distance is the mean distance from the pixels sampled every pixel along
    it to the nearest boundary pixel (a k-d tree query: the evaluation's
    distance transform at those pixels). The component of smallest mean
    distance is the match."""
    import math

    from scipy.ndimage import binary_erosion
    from scipy.spatial import cKDTree
    from skimage.measure import label

    lab = label(shaft, connectivity=2)
    areas = np.bincount(lab.ravel())
    comps = [lab == i for i in np.flatnonzero(areas[1:] >= min_px) + 1]
    if not comps:
        return None
    if pair is None:
        return False, math.inf
    best: tuple[float, list[float], list[float]] | None = None
    for comp in comps:
        rows, cols = np.flatnonzero(comp.any(axis=1)), np.flatnonzero(comp.any(axis=0))
        box = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
        bnd = np.zeros_like(comp)
        bnd[box] = comp[box] & ~binary_erosion(np.pad(comp[box], 1), border_value=0)[1:-1, 1:-1]
        bnd[0] = bnd[-1] = False
        bnd[:, 0] = bnd[:, -1] = False
        if not bnd.any():
            continue
        by = np.argwhere(bnd).astype(np.float64)
        tree = cKDTree(by)
        cpts = np.argwhere(comp).astype(np.float64)
        errs, dists = [], []
        for ln in pair.lines:  # type: ignore[attr-defined]
            p0 = np.array(ln.p0)
            d = np.array(ln.direction)
            tc = (cpts - p0) @ d
            lo, hi = max(0.0, float(tc.min())), min(ln.length, float(tc.max()))
            if hi - lo < 2:
                errs.append(90.0)
                dists.append(math.inf)
                continue
            ts = np.linspace(lo, hi, max(int(hi - lo), 2))
            r = np.clip(np.round(p0[0] + ts * d[0]).astype(int), 0, comp.shape[0] - 1)
            c = np.clip(np.round(p0[1] + ts * d[1]).astype(int), 0, comp.shape[1] - 1)
            dists.append(float(tree.query(np.stack([r, c], axis=1))[0].mean()))
            t = (by - p0) @ d
            perp = np.abs((by - p0) @ np.array([-d[1], d[0]]))
            q = by[(t >= lo) & (t <= hi) & (perp <= near)]
            if q.shape[0] < 10:
                errs.append(90.0)
                continue
            _, v = np.linalg.eigh(np.cov((q - q.mean(0)).T))
            errs.append(math.degrees(math.acos(min(1.0, abs(float(v[:, -1] @ d))))))
        key = float(np.mean(dists))
        if best is None or key < best[0]:
            best = (key, errs, dists)
    if best is None:
        return False, math.inf
    return max(best[1]) <= max_angle and max(best[2]) <= max_distance, max(best[2])


def _instrument_scores(shared_data: Path, name: str, step: int, **params: object
                       ) -> tuple[np.ndarray, list[bool], list[float]]:
    """Per-frame IoU of every ``step``-th frame, and on the frames with a
    visible shaft whether the shaft lines were found and the worse line's
    distance (frames with a pair only)."""
    from chromaseg import instrument

    folder = shared_data / "instrument" / name
    ious, found, dists = [], [], []
    for path in _first(folder / "images", 200)[::step]:
        img = imread(path)
        gt = imread(folder / "masks" / path.name, mode="gray") > 127
        r = instrument.segment(img, **params)  # type: ignore[arg-type]
        assert r.mask.shape == gt.shape and r.mask.dtype == np.bool_
        assert all(np.isfinite(v) and v >= 0 for v in r.timings.values())
        union = (r.mask | gt).sum()
        ious.append((r.mask & gt).sum() / union if union else 1.0)
        score = _shaft_found(r.lines, imread(folder / "masks_shaft" / path.name, mode="gray") > 127)
        if score is not None:
            found.append(score[0])
            if r.lines is not None:
                dists.append(score[1])
    return np.asarray(ious), found, dists


#: Floors of the instrument guard, measured at dcbf2f1 (before the native
#: rewrite of issue 16) on every frame of each set: floors about 0.03 below
#: the measured values (IoU 0.028 / 0.024, the robotic one also catching a
#: pipeline without growing there; shaft found 0.027 / 0.033, one frame of
#: slack on the robotic set), line-distance ceilings 0.5 px above.
#: (set, mean IoU floor, shaft-found floor, median worse-line distance ceiling)
_INSTRUMENT_FLOORS = (
    # rigid, 120 frames: IoU 0.5675; shaft found 51 of 114 = 0.447; median 3.10 px
    # (issue 16, sub-pixel colour-edge refinement: the same IoU and found
    # share, median 3.53 px)
    ("endovis15_rigid", 0.54, 0.42, 3.6),
    # robotic, 30 frames: IoU 0.8241; shaft found 13 of 30 = 0.433; median 5.41 px
    # (issue 16: the same, median 5.47 px)
    ("endovis15_robotic", 0.80, 0.40, 5.9),
)
# Ablations on the same frames (IoU rigid / robotic; shaft found rigid /
# robotic), each failing at least one floor: no growing 0.500 / 0.796,
#: 0.32 / 0.17; no sigma filter 0.519 / 0.832; no dark rule 0.515 / 0.705,
#: 0.38 / 0.33; no field of view 0.523 / 0.689; no view margin 0.553 /
#: 0.786; the single lowest candidate 0.554 / 0.685. (Without the colour-edge
#: refinement the shaft is found more often: 0.482 / 0.467.)
_PAPER_FLOORS = {
    "endovis15_rigid": 0.29,  # the paper's configuration, every 4th frame (30): measured 0.316
    "endovis15_robotic": 0.15,  # every 4th frame (8): measured 0.175
}


def test_instrument_default_beats_the_paper_configuration(shared_data: Path) -> None:
    """Regression guard: mask IoU and shaft lines (the 5 degrees / 5 px rule
    of docs/evaluation.md, benches/evaluate_instrument.py) on every frame,
    the paper's configuration on every 4th frame."""
    from chromaseg import instrument

    for name, floor, found_floor, dist_ceiling in _INSTRUMENT_FLOORS:
        ious, found, dists = _instrument_scores(shared_data, name, 1)
        assert ious.mean() >= floor, (name, ious.mean())
        assert found and np.mean(found) >= found_floor, (name, np.mean(found), len(found))
        assert np.median(dists) <= dist_ceiling, (name, np.median(dists))
        paper, _, _ = _instrument_scores(shared_data, name, 4, params=instrument.PAPER)
        assert paper.mean() >= _PAPER_FLOORS[name], (name, paper.mean())
        assert ious[::4].mean() > paper.mean(), (name, ious[::4].mean(), paper.mean())


def _bracket_ends(shared_data: Path, source: str, scene: str) -> tuple[np.ndarray, np.ndarray]:
    import csv

    root = shared_data / "exposure"
    with open(root / "manifest.csv", newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["source"] == source and r["scene"] == scene]
    rows.sort(key=lambda r: int(r["exposure_rank"]))
    dark = imread(root / source / scene / rows[0]["file"])
    bright = imread(root / source / scene / rows[-1]["file"])
    return bright, dark


def _saturated(img: np.ndarray) -> float:
    y = (0.299 * img[..., 0] + 0.587 * img[..., 1] + 0.114 * img[..., 2]) / 255.0
    return float(((y >= 0.98) | (y <= 0.02)).mean())


#: Per scene, measured with the current main (2026-12-18) by this test's own
#: computations: MEF-SSIM of the default fusion, its saturated share, the mean
#: change of the primary's well-exposed pixels (levels), and the MEF-SSIM of the
#: dark frame restored from the bright one. The floors below are these values
#: within 0.01 (MEF-SSIM), +0.002 (share) and +1 level (change).
_MEASURED = {
    ("pmef-dataset4-mefdb", "Office"): dict(q=0.9718, sat=0.0000, change=8.13, q_dark=0.9197),
    ("pmef-dataset4-mefdb", "House"): dict(q=0.9714, sat=0.0016, change=3.60, q_dark=0.9869),
    ("mefb", "Lake1"): dict(q=0.9599, sat=0.0000, change=26.27, q_dark=0.9911),
    ("merianos-ist2016", "SeaRock"): dict(q=0.9843, sat=0.0000, change=6.95, q_dark=0.9725),
}


@pytest.mark.parametrize("scene", list(_MEASURED), ids=lambda s: s[1])
def test_fusion_on_real_brackets(shared_data: Path, scene: tuple[str, str]) -> None:
    """Regression guard on four darkest/brightest pairs; the full figures are
    in docs/evaluation.md (benches/evaluate_exposure.py). A 50/50 average of
    the two frames has no saturated pixels either, so the guard also checks
    MEF-SSIM and the primary's photometric consistency against it."""
    from chromaseg import exposure, metrics

    m = _MEASURED[scene]
    bright, dark = _bracket_ends(shared_data, *scene)
    r = exposure.fuse(bright, dark)
    paper = exposure.fuse(bright, dark, exposure.PAPER)
    assert r.restored and r.image.shape == bright.shape and r.image.dtype == np.uint8
    q = metrics.mef_ssim([dark, bright], r.image)
    assert q >= m["q"] - 0.01, (scene, q)
    assert q > metrics.mef_ssim([dark, bright], bright)
    assert q >= metrics.mef_ssim([dark, bright], paper.image) - 0.005
    assert _saturated(r.image) <= m["sat"] + 0.002, scene
    assert _saturated(r.image) < min(_saturated(bright), _saturated(dark)), scene
    # photometric consistency: the primary's well-exposed pixels barely move
    y = (0.299 * bright[..., 0] + 0.587 * bright[..., 1] + 0.114 * bright[..., 2]) / 255.0
    good = (y >= 0.1) & (y <= 0.9)
    change = float(np.abs(r.image[good].astype(int) - bright[good]).mean())
    assert change <= m["change"] + 1.0, (scene, change)
    # the guard rejects the 50/50 average (measured: MEF-SSIM 0.917 / 0.909 /
    # 0.954 / 0.922, change 86.5 / 76.9 / 103.5 / 42.4 levels)
    avg = np.round((bright.astype(np.float64) + dark) / 2.0).astype(np.uint8)
    assert q > metrics.mef_ssim([dark, bright], avg) + 0.003, scene
    assert float(np.abs(avg[good].astype(int) - bright[good]).mean()) > m["change"] + 1.0, scene
    # the other direction: the dark frame restored from the bright one
    rd = exposure.fuse(dark, bright)
    assert rd.restored and rd.image.shape == dark.shape
    q_dark = metrics.mef_ssim([dark, bright], rd.image)
    assert q_dark >= m["q_dark"] - 0.01, (scene, q_dark)
    assert q_dark > metrics.mef_ssim([dark, bright], dark)
    assert _saturated(rd.image) < _saturated(dark), scene
    # the spatial activity is the FFT one on a real frame
    g = bright[..., 1]
    a_fft = exposure.activity(g, 5.0, method="fft")
    assert np.abs(exposure.activity(g, 5.0) - a_fft).max() <= 1e-3 * np.abs(a_fft).max()


def _sky_frames(root: Path, idx: range) -> tuple[list[np.ndarray], list[np.ndarray]]:
    import csv

    with open(root / "manifest.csv") as f:
        rows = list(csv.DictReader(f))
    imgs = [imread(root / rows[i]["image"]) for i in idx]
    masks = [imread(root / rows[i]["mask"], mode="gray") > 127 for i in idx]
    return imgs, masks


def test_lens_roi_matches_the_dataset_roi(shared_data: Path) -> None:
    from chromaseg import sky

    root = shared_data / "sky" / "fisheye_gnss"
    roi = imread(root / "roi_mask.png", mode="gray") > 127
    for img in _sky_frames(root, range(0, 45, 15))[0]:
        got = sky.lens_roi(img, margin=0)
        assert (got & roi).sum() / (got | roi).sum() > 0.99  # measured 0.9958 on frames 0, 15, 30


def test_sky_classifier_on_held_out_fisheye_frames(shared_data: Path) -> None:
    """Floors within 0.02 of the values measured on 2026-12-18 (main at dcbf2f1;
    train frames 0, 3, ..., 27, test frames 36, 40, 44, scored inside the lens)."""
    from chromaseg import metrics, sky

    root = shared_data / "sky" / "fisheye_gnss"
    roi = imread(root / "roi_mask.png", mode="gray") > 127
    train = _sky_frames(root, range(0, 30, 3))
    test = _sky_frames(root, range(36, 45, 4))  # a later block of the walk

    def score(clf: sky.SkyClassifier) -> metrics.SegmentationScores:
        clf.fit(*train, roi)
        preds = [clf.predict(img, roi) for img in test[0]]
        assert all(not p[~roi].any() for p in preds)
        return metrics.segmentation_scores(preds, test[1], roi)

    # Predicting "no sky" everywhere scores accuracy 0.732 here (1 - the sky
    # fraction, computed from the masks alone), MCC 0.
    none = np.mean([1 - t[roi].mean() for t in test[1]])
    assert none == pytest.approx(0.7322, abs=5e-4)
    clf = sky.SkyClassifier()  # the default refines
    s = score(clf)
    assert len(clf.database) > 300  # about 50 learning regions per frame (measured 490)
    assert s.accuracy >= 0.87  # measured 0.8903; the walk's last block is its hardest (CV mean 0.95)
    assert s.mcc >= 0.73  # measured 0.7529
    # The refinement recovers part of what the regions cannot separate.
    plain = score(sky.SkyClassifier(refine=False))
    assert plain.accuracy >= 0.855 and plain.mcc >= 0.68  # measured 0.8759 / 0.7042
    assert s.accuracy >= plain.accuracy + 0.01  # measured +0.0144
    assert s.mcc >= plain.mcc + 0.03  # measured +0.0487
    # Without the exponential transform SRM merges more of the bright detail.
    no_et = score(sky.SkyClassifier(transform=None))
    assert no_et.accuracy <= s.accuracy - 0.01  # measured 0.8716 / 0.7173: -0.0187 / -0.0356
    assert no_et.mcc <= s.mcc - 0.02
    # The paper's configuration (Q = 32 at full resolution, no merging, no
    # refinement, learning regions of 20+ pixels).
    paper = score(sky.SkyClassifier.paper())
    assert paper.accuracy >= 0.845 and paper.mcc >= 0.66  # measured 0.8649 / 0.6805
    assert s.accuracy >= paper.accuracy + 0.015  # measured +0.0254


def test_sky_native_stages_equal_numpy_transcriptions_on_a_real_frame(shared_data: Path) -> None:
    """The native front end and similarity search on a real fisheye frame: the
    front end's levels equal the public stages composed (invariant, ET,
    pyr_down, quantize), and every region's MSRC scores equal a float64 numpy
    transcription (one dense product of the histograms, the mean of the K best
    per class), with the same decisions."""
    from chromaseg import _core, pyramid, regions, sky

    root = shared_data / "sky" / "fisheye_gnss"
    roi = imread(root / "roi_mask.png", mode="gray") > 127
    train = _sky_frames(root, range(0, 30, 5))
    img = np.ascontiguousarray(_sky_frames(root, range(40, 41))[0][0])
    s = pyramid.pyr_down(sky.simplify(img, roi=roi), channel_axis=-1)
    ref_levels = regions.quantize(s, 256, data_range=(0.0, 255.0))
    assert np.array_equal(_core.sky_front_end(img, roi, "affine", None, True, 2), ref_levels)
    clf = sky.SkyClassifier().fit(*train, roi)
    pred = clf.predict_regions(img)
    rgb, r = clf._prepare(img, "model")
    d = clf._describe(rgb, pred.labels, r)
    valid = d.counts > 0
    sim = np.clip(d.hist[valid].astype(np.float64) @ clf.database.hist.astype(np.float64).T, 0, 1)
    sc = np.stack([-np.sort(-sim[:, cls], axis=1)[:, : clf.k].mean(axis=1)
                   for cls in (clf.database.sky, ~clf.database.sky)], axis=1)
    np.testing.assert_allclose(pred.scores[valid], sc, rtol=0, atol=1e-12)
    assert np.array_equal(pred.sky[valid], sc[:, 0] >= sc[:, 1])
    assert 0 < pred.sky.sum() < pred.sky.size
