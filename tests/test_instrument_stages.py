"""Stage tests for :func:`chromaseg.instrument.segment` (issue 16, item 0).

Each synthetic scene is built so that one stage is needed; each stage test
runs the pipeline with its defaults and with that stage turned off through
the public parameters, and asserts that the result gets measurably worse (the
margin is stated in the test). The stage outputs that the result exposes
(the filtered feature, the recursive-Otsu thresholds, the shaft lines) are
compared with independent numpy / scipy / scikit-image transcriptions and with
the analytic geometry of the scene, never with chromaseg on both sides.

The measured values quoted in the comments were obtained with the pipeline of
main at dcbf2f1 (the code before the native rewrite of issue 16).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage as ndi

from chromaseg import threshold
from chromaseg.instrument import DEFAULT, PAPER, InstrumentResult, LinePair, fit_line_pair, grey_maps, segment

# ------------------------------------------------------------------ helpers

H, W = 240, 320
TISSUE = (175.0, 70.0, 60.0)
STEEL = (115.0, 115.0, 118.0)


def _tissue(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.random.Generator]:
    """Red tissue with a smooth shading, as float RGB, and the pixel grid."""
    rng = np.random.default_rng(seed)
    img = np.empty((H, W, 3), np.float64)
    img[:] = TISSUE
    yy, xx = np.mgrid[0:H, 0:W]
    img += 25 * np.sin(xx / 23.0)[..., None] * np.array([1, 0.4, 0.3])
    return img, yy, xx, rng


def _bar(yy: np.ndarray, xx: np.ndarray, r0: float, r1: float, length: float, slope: float = 0.15) -> np.ndarray:
    """A straight shaft entering from the left border: rows r0..r1 at column
    0, rising by ``slope`` rows per column, ``length`` columns long."""
    centre = 0.5 * (r0 + r1) + slope * xx
    return (np.abs(yy - centre) <= 0.5 * (r1 - r0)) & (xx < length)


def _finish(img: np.ndarray, rng: np.random.Generator, noise: float = 3.0) -> np.ndarray:
    return np.clip(img + rng.normal(0, noise, img.shape), 0, 255).astype(np.uint8)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


def _shaft_scene(seed: int = 0, noise: float = 3.0, steel: tuple[float, float, float] = STEEL
                 ) -> tuple[np.ndarray, np.ndarray]:
    img, yy, xx, rng = _tissue(seed)
    truth = _bar(yy, xx, 100, 140, 200)
    img[truth] = steel
    return _finish(img, rng, noise), truth


def _stage_off(img: np.ndarray, truth: np.ndarray, **off: object) -> tuple[float, float]:
    """IoU with the defaults and with the stage turned off."""
    on = segment(img)
    worse = segment(img, **off)  # type: ignore[arg-type]
    return _iou(on.mask, truth), _iou(worse.mask, truth)


# ----------------------------------------------- independent transcriptions


def _count_peaks_ref(h: np.ndarray) -> int:
    """Loop form of the rule: h[i] > h[i-1] (or i = 0), h[i] >= h[i+1] (or
    i = L-1), h[i] > 0."""
    n = 0
    for i, v in enumerate(h):
        left = i == 0 or v > h[i - 1]
        right = i == len(h) - 1 or v >= h[i + 1]
        n += bool(left and right and v > 0)
    return n


def _otsu_ref(h: np.ndarray) -> tuple[int, float]:
    """Otsu on a histogram by brute force: classes [0, k] and [k+1, L-1],
    first maximum of the between-class variance, and its η."""
    levels = np.arange(h.size, dtype=np.float64)
    total = h.sum()
    mu = (h * levels).sum() / total
    var_t = (h * (levels - mu) ** 2).sum() / total
    best_k, best_sb = -1, -1.0
    for k in range(h.size - 1):
        w0 = h[: k + 1].sum() / total
        w1 = 1.0 - w0
        if w0 <= 0 or w1 <= 0 or h[: k + 1].sum() <= 0 or h[k + 1:].sum() <= 0:
            continue
        m0 = (h[: k + 1] * levels[: k + 1]).sum() / h[: k + 1].sum()
        m1 = (h[k + 1:] * levels[k + 1:]).sum() / h[k + 1:].sum()
        sb = w0 * w1 * (m0 - m1) ** 2
        if sb > best_sb * (1 + 1e-12) + 1e-300:
            best_k, best_sb = k, sb
    return best_k, (best_sb / var_t if var_t > 0 else 0.0)


def _recursive_otsu_ref(h: np.ndarray, max_iterations: int, min_peaks: int, eta_min: float = 0.0,
                        min_pixels: float = 0.0) -> tuple[tuple[int, ...], tuple[float, ...]]:
    """Otsu again and again on the dark class, stopping before a class with
    fewer than ``min_peaks`` local maxima (the paper's "until no new peak is
    found"), with less mass than ``min_pixels`` (a fraction of the total when
    < 1), with fewer than two occupied levels, or whose split has η below
    ``eta_min``. Thresholds and their η."""
    lo, hi = 0, h.size - 1
    floor = min_pixels * h.sum() if min_pixels < 1 else min_pixels
    out: list[int] = []
    etas: list[float] = []
    while len(out) < max_iterations:
        sub = h[lo: hi + 1]
        if sub.sum() <= 0 or np.count_nonzero(sub) < 2 or sub.sum() < floor:
            break
        if min_peaks and _count_peaks_ref(sub) < min_peaks:
            break
        k, eta = _otsu_ref(sub)
        if k < 0 or eta <= 0 or eta < eta_min:
            break
        out.append(lo + k)
        etas.append(eta)
        hi = lo + k
    return tuple(out), tuple(etas)


def _lee_ref(feat: np.ndarray, w: int, sigma: float, min_fraction: float) -> np.ndarray:
    """Lee's sigma filter on an 8-bit image by shifted copies: the mean of
    the window pixels within floor(2σ) of the centre (window truncated at the
    border), when they are at least ``min_fraction`` of the window; else the
    pixel is kept. Rounded half up."""
    f = feat.astype(np.float64)
    h, wd = f.shape
    delta = math.floor(2.0 * sigma)
    pad = np.pad(f, w, constant_values=np.nan)
    total = np.zeros_like(f)
    count = np.zeros_like(f)
    window = np.zeros_like(f)
    for dy in range(-w, w + 1):
        for dx in range(-w, w + 1):
            q = pad[w + dy: w + dy + h, w + dx: w + dx + wd]
            inside = ~np.isnan(q)
            window += inside
            sel = inside & (np.abs(np.where(inside, q, 0.0) - f) <= delta)
            total += np.where(sel, q, 0.0)
            count += sel
    out = np.where(count >= min_fraction * window, total / np.maximum(count, 1), f)
    return np.floor(out + 0.5).astype(np.uint8)


def _edge_errors(pair: LinePair, edges: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """For each fitted line: (angle error in degrees, largest distance in px
    from its segment to the nearest true edge row = a + s·col)."""
    out = []
    for ln in pair.lines:
        ts = np.linspace(0.0, 1.0, 50)[:, None]
        pts = np.array(ln.p0) + (np.array(ln.p1) - np.array(ln.p0)) * ts
        best = None
        for a, s in edges:
            dist = np.abs(pts[:, 0] - a - s * pts[:, 1]) / math.hypot(1.0, s)
            d = ln.direction
            ang = abs(math.degrees(math.atan2(d[0], d[1]) - math.atan(s))) % 180.0
            ang = min(ang, 180.0 - ang)
            cand = (ang, float(dist.max()))
            if best is None or cand[1] < best[1]:
                best = cand
        assert best is not None
        out.append(best)
    return out


# ------------------------------------------- recursive Otsu and count_peaks


def test_count_peaks_matches_a_loop(rng: np.random.Generator) -> None:
    cases = [rng.integers(0, 4, rng.integers(1, 40)).astype(float) for _ in range(300)]
    cases += [np.array([0, 3, 3, 1, 2, 0.0]), np.array([5.0]), np.zeros(7), np.array([2, 2, 2.0]),
              np.array([1, 2, 2, 3, 3, 1.0]), np.array([3, 1, 1, 3.0])]
    for h in cases:
        assert threshold.count_peaks(h) == _count_peaks_ref(h), h
    # plateaus count once, ends count, zeros never do: hand-counted
    assert threshold.count_peaks([0, 3, 3, 1, 2, 0]) == 2
    assert threshold.count_peaks([3, 1, 1, 3]) == 2
    assert threshold.count_peaks([0, 0, 0]) == 0


def _two_mode_hist(rng: np.random.Generator) -> np.ndarray:
    """Smoothed histogram of two well separated Gaussian modes (grey and
    tissue): after the first split the dark class has a single peak."""
    vals = np.concatenate([rng.normal(40, 6, 4000), rng.normal(190, 12, 12000)])
    h = np.bincount(np.clip(np.round(vals), 0, 255).astype(int), minlength=256).astype(float)
    return ndi.gaussian_filter1d(h, 2.0, mode="constant", truncate=4.0)


def test_until_no_new_peak_stops_the_recursion(rng: np.random.Generator) -> None:
    h = _two_mode_hist(rng)
    rec = threshold.recursive_otsu(h, 3, min_peaks=2)
    assert rec.stop == "peaks"
    assert rec.thresholds == _recursive_otsu_ref(h, 3, 2)[0]
    assert len(rec.thresholds) == 1 and 60 < rec.thresholds[0] < 150
    # without the rule the recursion goes on splitting the grey mode itself
    free = threshold.recursive_otsu(h, 3, min_peaks=0)
    assert free.thresholds == _recursive_otsu_ref(h, 3, 0)[0]
    assert len(free.thresholds) == 3 and free.thresholds[-1] < 45
    # the brute-force Otsu agrees with scikit-image's on the first split
    from skimage.filters import threshold_otsu

    ski = threshold_otsu(hist=(h, np.arange(256)))
    assert abs(int(ski) - rec.thresholds[0]) <= 1


def test_recursive_otsu_with_peaks_matches_the_reference_on_random_histograms(rng: np.random.Generator) -> None:
    for _ in range(40):
        k = int(rng.integers(2, 5))
        vals = np.concatenate([rng.normal(rng.uniform(10, 245), rng.uniform(2, 15), int(rng.integers(500, 5000)))
                               for _ in range(k)])
        h = np.bincount(np.clip(np.round(vals), 0, 255).astype(int), minlength=256).astype(float)
        h = ndi.gaussian_filter1d(h, 2.0, mode="constant", truncate=4.0)
        for peaks in (0, 2):
            got = threshold.recursive_otsu(h, 3, min_peaks=peaks).thresholds
            want = _recursive_otsu_ref(h, 3, peaks)[0]
            # ties of the between-class variance can move a threshold by one level
            assert len(got) == len(want)
            assert all(abs(a - b) <= 1 for a, b in zip(got, want)), (got, want)


def _counted(img: np.ndarray, margin: int = 3) -> np.ndarray:
    """Meaningful pixels of a frame without dark pixels: inside the view
    (the frame minus a 3 px margin), not above 90 % HSI intensity."""
    f = img.astype(np.int64)
    ok = f.sum(axis=2) <= math.floor(3 * 0.9 * 255)
    ok &= f.max(axis=2) >= 0.05 * 255
    ok[:margin] = ok[-margin:] = False
    ok[:, :margin] = ok[:, -margin:] = False
    return ok


@pytest.mark.parametrize("rules", [
    {"min_peaks": 2}, {"min_peaks": 0}, {"min_peaks": 0, "max_iterations": 2},
    {"min_peaks": 0, "eta_min": 0.65}, {"min_peaks": 0, "min_pixels": 0.2}, {"min_peaks": 0, "min_pixels": 2e4},
], ids=["peaks", "no_peaks", "two_levels", "eta_min", "min_pixels_fraction", "min_pixels_count"])
def test_pipeline_thresholds_match_the_reference_recursion(rules: dict[str, float]) -> None:
    """The histogram of the filtered feature over the meaningful pixels,
    smoothed by scipy (σ = 2 bins, zero padding), split by the reference
    recursion with the same stopping rules, gives the pipeline's thresholds
    and η. On this tinted shaft the rules stop at different depths
    (measured: (48,), (48, 32, 30), (48, 32), (48,), (48,), (48,))."""
    img, _ = _shaft_scene(steel=(125.0, 110.0, 108.0))
    r = segment(img, **rules)  # type: ignore[arg-type]
    h = np.bincount(r.feature[_counted(img)], minlength=256).astype(float)
    h = ndi.gaussian_filter1d(h, 2.0, mode="constant", truncate=4.0)
    want, etas = _recursive_otsu_ref(h, int(rules.get("max_iterations", 3)), int(rules["min_peaks"]),
                                     rules.get("eta_min", 0.0), rules.get("min_pixels", 0.0))
    assert r.thresholds == want
    np.testing.assert_allclose(r.etas, etas, rtol=1e-9)
    assert len(want) == (3 if rules == {"min_peaks": 0} else 2 if "max_iterations" in rules else 1)


def test_core_level_selects_the_threshold() -> None:
    """With the recursion run to three levels on the tinted shaft, the core
    level decides: the first (48) holds the shaft, the last (30) misses it.
    Measured: IoU 0.976 against 0.000."""
    img, truth = _shaft_scene(steel=(125.0, 110.0, 108.0))
    first = segment(img, min_peaks=0, core_level=0)
    last = segment(img, min_peaks=0, core_level=-1)
    assert first.thresholds == last.thresholds and len(first.thresholds) == 3
    assert _iou(first.mask, truth) >= 0.95
    assert _iou(last.mask, truth) <= 0.1


@pytest.mark.parametrize("off", [{"min_peaks": 0}, {"histogram_sigma": 0.0}], ids=["peak_rule", "smoothing"])
def test_stage_until_no_new_peak(off: dict[str, object]) -> None:
    """A tinted shaft (chroma feature ~32) on red tissue: in the smoothed
    histogram the dark class of the first split holds one mode, so the
    paper's rule stops there. Without the rule (``min_peaks=0``), or without
    the smoothing that makes the rule meaningful (``histogram_sigma=0``: the
    raw histogram's noise peaks keep the recursion going), Otsu splits the
    shaft's own mode twice more and the deepest level misses the shaft.
    Measured: IoU 0.975 with both, thresholds (48,); 0.000 without the rule,
    (48, 32, 30), and 0.000 without the smoothing, (40, 32, 31)."""
    img, truth = _shaft_scene(steel=(125.0, 110.0, 108.0))
    on, worse = _stage_off(img, truth, **off)
    assert on >= 0.93
    assert on - worse >= 0.5
    assert len(segment(img).thresholds) == 1
    assert len(segment(img, **off).thresholds) == 3  # type: ignore[arg-type]


# ------------------------------------------------------------- the filter


def test_sigma_filter_stage_matches_lee_transcription() -> None:
    """The feature the pipeline thresholds is Lee's sigma filter (w = 4,
    σ = 12, 9 %) of the grey feature, by an independent transcription; with
    ``half_window=0`` it is the unfiltered feature."""
    img, _ = _shaft_scene(noise=14.0)
    maps = grey_maps(img, "scene_chroma", dark_level=0.05)
    r = segment(img)
    want = _lee_ref(maps.feature, DEFAULT.half_window, DEFAULT.sigma, DEFAULT.min_fraction)
    np.testing.assert_array_equal(r.feature, want)
    assert (want != maps.feature).mean() > 0.5  # the filter really changed the noisy frame
    np.testing.assert_array_equal(segment(img, half_window=0).feature, maps.feature)
    paper = segment(img, PAPER)
    np.testing.assert_array_equal(paper.feature, _lee_ref(grey_maps(img).feature, 6, 8.0, 0.09))


def test_stage_sigma_filter() -> None:
    """Noise (σ = 12 per channel) on a slightly tinted shaft whose feature
    straddles the deepest threshold: filtered, the shaft's pixels below it
    form one coherent core from the border (largest component 3633 px on
    draw 0); unfiltered they are salt and pepper (largest 651 px, 171
    pieces), too small for a candidate. Mean IoU over four noise draws,
    measured: 0.88 with the filter, 0.27 without (per draw 0.96/0.00,
    0.96/0.62, 0.64/0.48, 0.96/0.00)."""
    on: list[float] = []
    off: list[float] = []
    for seed in range(4):
        img, truth = _shaft_scene(seed=seed, noise=12.0, steel=(120.0, 108.0, 106.0))
        a, b = _stage_off(img, truth, half_window=0)
        on.append(a)
        off.append(b)
    assert np.mean(on) >= 0.8
    assert np.mean(on) - np.mean(off) >= 0.4


# ------------------------------------------------------------- the growing


def test_stage_region_growing() -> None:
    """A shaft with a leaking, blurred boundary (its colour mixed into the
    tissue by a Gaussian of σ = 4 px): the grey cores stop well inside it and
    growing in the opponent space carries the region out to the middle of
    the ramp without leaking into the tissue. Measured: IoU 0.855 grown,
    0.735 with ``grow=False``; 0.773 when it grows against the complement of
    the cores instead of background seeds above the second threshold
    (``background_level=None``: no room left to grow into)."""
    img, yy, xx, rng = _tissue()
    truth = _bar(yy, xx, 100, 140, 200)
    a = ndi.gaussian_filter(truth.astype(float), 4.0)[..., None]
    img = img * (1 - a) + a * np.array(STEEL)
    img8 = _finish(img, rng)
    on, off = _stage_off(img8, truth, grow=False)
    assert on >= 0.82
    assert on - off >= 0.08
    _, complement = _stage_off(img8, truth, background_level=None)
    assert on - complement >= 0.05
    # the grown region does not leak: it stays inside the blurred shaft's
    # half-mixture contour grown by 3 px
    grown = segment(img8).mask
    assert not (grown & ~ndi.binary_dilation(a[..., 0] >= 0.5, iterations=3)).any()


def test_stage_fill_holes() -> None:
    """A blood spot (24 x 24 px of tissue colour) on the shaft, larger than
    the minor-region size and smaller than ``fill_holes``: filled, the shaft
    is whole. Measured: IoU 0.975 filled, 0.909 with ``fill_holes=0``."""
    img, yy, xx, rng = _tissue()
    truth = _bar(yy, xx, 100, 140, 200)
    img[truth] = STEEL
    spot = (np.abs(yy - (120 + 0.15 * xx)) < 12) & (np.abs(xx - 110) < 12)
    img[spot] = (160, 60, 55)
    on, off = _stage_off(_finish(img, rng), truth, fill_holes=0.0)
    assert on >= 0.95
    assert on - off >= 0.05


# ---------------------------------------------------------- region choice


def test_stage_border_ratio_choice() -> None:
    """A grey drape along the top border (14 rows, ρ ≈ 0.5, 5 % of the view,
    a sharp contour): the ρ rule keeps it out. Measured: IoU 0.976 with the
    rule, 0.683 with ``max_border_ratio=1``."""
    img, yy, xx, rng = _tissue()
    truth = _bar(yy, xx, 100, 140, 200)
    img[truth] = STEEL
    img[yy < 14] = (120, 118, 118)
    img8 = _finish(img, rng)
    on, off = _stage_off(img8, truth, max_border_ratio=1.0)
    assert on >= 0.95
    assert on - off >= 0.2
    r = segment(img8)
    assert len(r.candidates) == 1 and r.candidates[0].border_ratio < 0.35


def test_stage_several_instruments() -> None:
    """Two shafts: ``select="all"`` keeps both, the paper's single lowest-ρ
    candidate (``select="lowest"``) or ``max_candidates=1`` only one.
    Measured: IoU 0.972 against 0.589."""
    img, yy, xx, rng = _tissue()
    t1 = _bar(yy, xx, 40, 70, 180, 0.05)
    t2 = _bar(yy, xx, 160, 195, 230, 0.05)
    img[t1 | t2] = STEEL
    img8 = _finish(img, rng)
    truth = t1 | t2
    on, off = _stage_off(img8, truth, select="lowest")
    assert on >= 0.95
    assert on - off >= 0.3
    _, one = _stage_off(img8, truth, max_candidates=1)
    assert on - one >= 0.3
    r = segment(img8)
    # each shaft is its own candidate, and each has its own line pair
    assert len(r.candidates) == 2
    for cand, t in zip(sorted(r.candidates, key=lambda c: c.centroid[0]), (t1, t2)):
        assert _iou(r.labels == cand.label, t) > 0.9
        assert cand.lines is not None


def test_stage_high_intensity_rule() -> None:
    """A pinkish specular highlight (255, 222, 215: above 90 % intensity,
    chroma feature ~73) across the shaft splits its grey core in two; the
    high-intensity rule counts it as grey-compatible and keeps the shaft
    whole. Measured: IoU 0.974 with the rule, 0.561 with
    ``high_intensity=1`` (the tip beyond the highlight is lost)."""
    img, yy, xx, rng = _tissue()
    truth = _bar(yy, xx, 100, 140, 200)
    img[truth] = STEEL
    img[truth & (np.abs(xx - 120) < 6)] = (255, 222, 215)
    img8 = _finish(img, rng)
    on, off = _stage_off(img8, truth, high_intensity=1.0)
    assert on >= 0.95
    assert on - off >= 0.3
    # the highlight does not break the shaft lines either
    r = segment(img8)
    assert r.lines is not None
    errs = _edge_errors(r.lines, [(100.0, 0.15), (140.0, 0.15)])
    assert all(ang < 1.5 and dist < 2.5 for ang, dist in errs), errs


def test_stage_contour_contrast() -> None:
    """A neutral grey shadow (96, 95, 94) with a soft edge (Gaussian σ = 8
    px) entering from the bottom border: grey, elongated and of low ρ like a
    shaft, but its contour has no sharp edge, so the contrast rule drops it.
    Measured: IoU 0.975 with the rule, 0.611 with ``min_contrast=0``."""
    img, yy, xx, rng = _tissue()
    truth = _bar(yy, xx, 100, 140, 200)
    img[truth] = STEEL
    shadow = (((yy - 240) / 120.0) ** 2 + ((xx - 250) / 35.0) ** 2) < 1
    a = ndi.gaussian_filter(shadow.astype(float), 8.0)[..., None]
    img = img * (1 - a) + a * np.array([96.0, 95.0, 94.0])
    img8 = _finish(img, rng)
    on, off = _stage_off(img8, truth, min_contrast=0.0)
    assert on >= 0.95
    assert on - off >= 0.25
    # the shadow is a candidate by every other rule
    loose = segment(img8, min_contrast=0.0)
    assert len(loose.candidates) == 2 and all(c.border_ratio < 0.35 for c in loose.candidates)


def test_stage_view_margin() -> None:
    """A 3 px dim grey rim around the frame (a letterbox's transition rows)
    joins every grey region along the border; the 3 px view margin cuts it
    off. Measured: IoU 0.975 with the margin, 0.688 with ``view_margin=0``."""
    img, yy, xx, rng = _tissue()
    truth = _bar(yy, xx, 100, 140, 200)
    img[truth] = STEEL
    rim = np.zeros((H, W), bool)
    rim[:3] = rim[-3:] = True
    rim[:, :3] = rim[:, -3:] = True
    img[rim] = (110, 108, 108)
    on, off = _stage_off(_finish(img, rng), truth, view_margin=0)
    assert on >= 0.95
    assert on - off >= 0.2


def _optic_scene(steel: tuple[float, float, float] = STEEL) -> tuple[np.ndarray, np.ndarray]:
    """A circular optic (radius 150 px) with a black surround, the shaft
    entering through its rim."""
    img, yy, xx, rng = _tissue()
    bar = _bar(yy, xx, 100, 140, 200)
    img[bar] = steel
    surround = (yy - 120) ** 2 + (xx - 160) ** 2 > 150 ** 2
    img[surround] = (4, 3, 3)
    return _finish(img, rng, 1.5), bar & ~surround


@pytest.mark.parametrize("off", [{"dark_level": None}, {"use_field_of_view": False}],
                         ids=["dark_rule", "field_of_view"])
def test_stage_dark_rule_and_field_of_view(off: dict[str, object]) -> None:
    """The optic's black surround has no chroma: without the dark rule (or
    without the field of view) it is one grey region with the shaft.
    Measured: IoU 0.973 with both, 0.566 without either."""
    img, truth = _optic_scene()
    on, worse = _stage_off(img, truth, **off)
    assert on >= 0.95
    assert on - worse >= 0.3


def test_black_shaft_inside_an_optic() -> None:
    """A black shaft (30, 30, 32) is dark but not part of the surround: the
    field of view keeps it in the view. Measured IoU 0.973."""
    img, truth = _optic_scene(steel=(30.0, 30.0, 32.0))
    assert _iou(segment(img).mask, truth) >= 0.95


# ------------------------------------------------------------------ lines


@pytest.mark.parametrize("kw", [{}, {"refine_distance": 0.0}, {"edge_source": "color"}, {"params": PAPER}],
                         ids=["default", "mask_only", "colour_edges", "paper"])
def test_shaft_lines_against_the_true_edges(kw: dict[str, object]) -> None:
    """The two lines lie on the shaft's analytic edges (rows 100 + 0.15 col
    and 140 + 0.15 col), by the default mask contour moved onto the colour
    edges, the mask contour alone, the Di Zenzo colour edges (the paper's
    Hough input) and the paper's configuration."""
    img, _ = _shaft_scene()
    r = segment(img, **kw)  # type: ignore[arg-type]
    assert r.lines is not None and r.reason is None
    errs = _edge_errors(r.lines, [(100.0, 0.15), (140.0, 0.15)])
    assert all(ang < 1.0 and dist < 2.0 for ang, dist in errs), errs
    # one line on each edge
    mids = sorted(0.5 * (ln.p0[0] + ln.p1[0]) - 0.15 * 0.5 * (ln.p0[1] + ln.p1[1]) for ln in r.lines.lines)
    assert mids == pytest.approx([100.0, 140.0], abs=2.0)
    assert all(ln.length > 150 for ln in r.lines.lines)


def _refinement_errors(blur: float) -> tuple[list[float], list[float]]:
    """Worse-line distance to the true edges with and without the
    colour-edge refinement, over three slopes and three noise draws; the
    shaft's edges are blurred by a Gaussian of σ = ``blur`` px (0: sharp).
    The true edges are the shaft's half-mixture rows, 20.5 px either side of
    its centre line (rows 99.5 and 140.5 at column 0) when blurred, the
    outermost shaft rows (100 and 140) when sharp."""
    on: list[float] = []
    off: list[float] = []
    for slope in (0.15, 0.4, -0.3):
        for seed in range(3):
            img, yy, xx, rng = _tissue(seed)
            bar = _bar(yy, xx, 100, 140, 200, slope)
            if blur > 0:
                a = ndi.gaussian_filter(bar.astype(float), blur)[..., None]
                img = img * (1 - a) + a * np.array(STEEL)
                edges = [(99.5, slope), (140.5, slope)]
            else:
                img[bar] = STEEL
                edges = [(100.0, slope), (140.0, slope)]
            img8 = _finish(img, rng)
            for kw, out in (({}, on), ({"refine_distance": 0.0}, off)):
                r = segment(img8, **kw)  # type: ignore[arg-type]
                assert r.lines is not None
                out.append(max(dist for _, dist in _edge_errors(r.lines, edges)))
    return on, off


def test_stage_colour_edge_refinement() -> None:
    """Edges blurred by σ = 1.5 px: the grown mask's contour (block-quantised
    by the half-resolution growing) lies off the edge, and moving each line
    onto the Di Zenzo colour edges next to it brings it back. Mean worse-line
    distance over 9 scenes, measured: 0.46 px refined (0.56 px with the
    Canny-edge refinement before issue 16), 1.62 px with
    ``refine_distance=0``."""
    on, off = _refinement_errors(1.5)
    assert np.mean(on) <= 0.9
    assert np.mean(off) - np.mean(on) >= 0.5, (np.mean(on), np.mean(off))


def test_colour_edge_refinement_keeps_a_sharp_edge() -> None:
    """On sharp edges, where the mask contour is already within a pixel of
    the edge, the refinement must not move the lines away from it (at most
    0.1 px worse on average). Before issue 16 it did (0.54 px refined
    against 0.29 px: its Canny edges in a 7 px band were mostly texture, and
    their Huber fit tilted the line); the sub-pixel localisation along the
    line's normal puts the lines on the crack between the pixels. Measured:
    0.02 px refined, 0.29 px with ``refine_distance=0``."""
    on, off = _refinement_errors(0.0)
    assert np.mean(on) <= np.mean(off) + 0.1, (np.mean(on), np.mean(off))


def test_stage_line_search_off() -> None:
    """``max_line_candidates=0`` turns the line stage off: no pair, and the
    reason says so; the mask is untouched."""
    img, truth = _shaft_scene()
    on = segment(img)
    off = segment(img, max_line_candidates=0)
    assert on.lines is not None and off.lines is None
    assert off.reason == "no pair of straight lines bounds the region"
    np.testing.assert_array_equal(on.mask, off.mask)


def test_line_gap_splitting() -> None:
    """Two collinear runs 40 px apart and a parallel line: the gap rule keeps
    the longest run of each line (``max_gap`` = 10 px); with a gap allowance
    wider than the hole the two runs are one line."""
    cols_a = np.concatenate([np.arange(20, 120), np.arange(160, 300)])
    cols_b = np.arange(20, 300)
    pts = np.concatenate([np.stack([0.1 * cols_a + 50, cols_a], 1), np.stack([0.1 * cols_b + 90, cols_b], 1)])
    pair = fit_line_pair(pts, (240, 320), max_gap=10.0)
    assert pair is not None
    counts = sorted(ln.n_inliers for ln in pair.lines)
    assert counts == [140, 280]
    wide = fit_line_pair(pts, (240, 320), max_gap=50.0)
    assert wide is not None
    assert sorted(ln.n_inliers for ln in wide.lines) == [240, 280]


# --------------------------------------------- every parameter is exercised

#: A value other than the default for each parameter, and whether the
#: simple shaft scene shows it (its mask, thresholds, filtered feature or
#: lines differ from the defaults'; measured). Every variant must keep the
#: shaft (IoU >= 0.9, measured 0.962-0.989) and its lines: a value that
#: breaks the pipeline fails here, and a parameter that stops reaching the
#: pipeline fails where it is visible. The others are checked where they
#: matter: the recursion rules and core level by the threshold tests, the
#: region rules by the stage tests and test_parameters_that_change_the_result_do.
_VARIANTS: list[tuple[dict[str, object], bool]] = [
    ({"deinterlace": "even"}, True),
    ({"feature": "purity"}, True),
    ({"view_margin": 0}, True),
    ({"sigma": 6.0, "min_fraction": 0.2}, True),
    ({"max_iterations": 1}, False),
    ({"eta_min": 0.5}, False),
    ({"min_pixels": 0.01}, False),
    ({"core_level": "auto"}, False),
    ({"core_level": 0}, False),
    ({"background_level": None}, False),
    ({"min_region": 0.0}, False),
    ({"connectivity": 4}, False),
    ({"min_area": 0.0}, False),
    ({"fallback_lowest": False}, False),
    ({"min_elongation": 2.0}, False),
    ({"min_contrast": 0.0}, False),
    ({"relative_ratio": 1.0}, False),
    ({"grow_space": "rgb"}, True),
    ({"grow_space": "feature"}, True),
    ({"grow_scale": 1}, True),
    ({"grow_queue": "heap"}, False),
    ({"band_inner": 3, "band_outer": 3}, True),
    ({"edge_quantile": 0.99}, True),  # the profile peaks of the refinement fall below it
    ({"n_theta": 360}, True),
    ({"num_peaks": 4}, False),
    ({"epsilon": 2.5}, True),
    ({"max_pair_angle": 5.0}, False),
    ({"min_pair_width": 20.0}, False),
    ({"peak_threshold": 0.5}, False),
    ({"min_inliers": 50}, False),
    ({"min_fill": 0.9}, False),
    ({"max_line_candidates": 1}, False),
]


def _signature(r: InstrumentResult) -> tuple[object, ...]:
    lines = r.lines
    return (r.mask.tobytes(), r.thresholds, r.feature.tobytes(),
            None if lines is None else tuple((ln.rho, ln.theta, ln.n_inliers) for ln in lines.lines))


@pytest.mark.parametrize("change, visible", _VARIANTS, ids=lambda v: ",".join(v) if isinstance(v, dict) else "")
def test_every_parameter_reaches_the_pipeline(change: dict[str, object], visible: bool) -> None:
    img, truth = _shaft_scene()
    r = segment(img, **change)  # type: ignore[arg-type]
    assert r.params == DEFAULT.replace(**change)
    assert _iou(r.mask, truth) >= 0.9, change
    assert r.lines is not None, change
    if visible:
        assert _signature(r) != _signature(segment(img)), change


def test_parameters_that_change_the_result_do() -> None:
    """Parameters whose effect on the shaft scene is visible in the result
    beyond the mask: the rules reject the shaft, the line rules reject the
    pair (each independently computed from the scene's geometry)."""
    img, _ = _shaft_scene()
    # the shaft is 40 px wide: a width rule above that rejects its pair
    assert segment(img, min_pair_width=45.0).lines is None
    assert segment(img, min_pair_width=30.0).lines is not None
    # the elongation of a 200 x 40 bar by its coordinate covariance is
    # sqrt((200² / 12) / (40² / 12)) = 5: a floor of 6 rejects it, 4 does not
    assert not segment(img, min_elongation=6.0, fallback_lowest=False).found
    assert segment(img, min_elongation=4.0, fallback_lowest=False).found
    # and its ρ (one ~40 px side on the border of a ~500 px contour, ~0.08)
    # fails a limit of 0.05, passes 0.1
    assert not segment(img, max_border_ratio=0.05, fallback_lowest=False).found
    assert segment(img, max_border_ratio=0.1, fallback_lowest=False).found
    # the highest cell of the Hough space is the only peak kept at 1.0: a
    # single line, no pair
    assert segment(img, peak_threshold=1.0, edge_source="mask", refine_distance=0.0).lines is None


#: Fields turned off by the stage tests above.
_STAGE_FIELDS = {"histogram_sigma", "min_contrast", "view_margin", "min_elongation", "min_pair_width", "min_peaks", "half_window", "grow", "fill_holes", "max_border_ratio", "select", "max_candidates",
                 "high_intensity", "dark_level", "use_field_of_view", "refine_distance", "edge_source",
                 "max_line_candidates", "max_gap"}


def test_every_field_is_set_by_a_test() -> None:
    import dataclasses

    covered = set(_STAGE_FIELDS)
    for change, _ in _VARIANTS:
        covered |= set(change)
    fields = {f.name for f in dataclasses.fields(DEFAULT)}
    assert fields - covered == set()
