#!/usr/bin/env python3
"""Per-stage timings of the instrument pipeline (the paper's Table I) next to
the nearest OpenCV / scikit-image equivalent of each stage.

Same protocol as benches/compare_peers.py (whose timing code this reuses):
one process, the same frame, interleaved rounds, medians, outputs
allocated. Each stage's chromaseg kernel runs on the same intermediate
images the pipeline gives it (computed once from the frame); each peer is
the call a user would reach for, not always the same result:

* high-intensity + purity: ``grey_maps`` vs numpy (``1 - min/max`` and the
  intensity test, as compare_peers' numpy transcriptions);
* sigma filter (w = 6, σ = 8, on the 8-bit purity image and on RGB):
  ``cv2.bilateralFilter(d=13, sigmaColor=16, sigmaSpace=1e3)`` (the box
  spatial kernel's nearest form) and ``skimage.filters.rank.mean_bilateral``
  (13 × 13 footprint, s0 = s1 = 16);
* histogram + smoothing: ``threshold.histogram`` + ``smooth_histogram`` vs
  ``cv2.calcHist`` + ``cv2.GaussianBlur`` on the 256 × 1 histogram;
* iterative thresholding (3 levels): ``recursive_otsu`` on the histogram vs
  three ``skimage.filters.threshold_otsu`` calls on the kept pixels, and
  three ``cv2.threshold(THRESH_OTSU)``;
* minor region removal + components: ``remove_small_objects`` +
  ``remove_small_holes`` + ``label`` vs ``cv2.connectedComponentsWithStats``
  (twice: objects and holes) and skimage's ``remove_small_objects`` /
  ``remove_small_holes`` / ``label``;
* region growing: ``seeded_region_growing`` (bucket queue), and the
  pipeline's native growing stage on its own intermediates (seeds, growing
  at half resolution, expansion, hole filling: ``_core.instrument_grow``) vs
  ``cv2.floodFill`` from one seed (fixed range) and
  ``skimage.segmentation.watershed`` (markers on the gradient);
* erosion and dilation (radius 2 square): ``boundary_band`` vs
  ``cv2.erode`` + ``cv2.dilate``;
* edge detection (band): ``di_zenzo`` + ``color_canny`` vs ``cv2.Canny`` on
  the grey frame;
* Hough transform: ``hough_line_points`` + ``hough_line_peaks``, and the
  pipeline's native line stage of one candidate (Hough, greedy peaks, robust
  refits cut to their longest run, pair tests: ``_core.instrument_line_pairs``)
  vs ``cv2.HoughLines`` and skimage ``hough_line`` + ``hough_line_peaks``;
* robust line fitting: ``edges.fit_line`` (Huber) vs ``cv2.fitLine``
  (DIST_HUBER) on the same points;
* whole frame: ``instrument.segment`` (default and paper configurations)
  vs an OpenCV-composed pipeline (bilateral filter, Otsu thresholds,
  connected components, flood fill, erode / dilate, Canny, HoughLines,
  fitLine).

Then the pipeline's own per-stage split (``InstrumentResult.timings``,
medians over the same rounds), the paper's Table I for this implementation.

Usage:
    python benches/compare_instrument.py [--sizes 640x480,720x576] [--repeats 15] [--markdown FILE]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import Any, Callable

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from compare_peers import DEFAULT_DATA, fmt_ms, fmt_ratio, machine_lines, measure, read_rgb  # noqa: E402

import chromaseg  # noqa: E402
from chromaseg import edges, filters, instrument, regions, threshold  # noqa: E402
from chromaseg.instrument import candidates as _cand  # noqa: E402
from chromaseg.instrument import lines as _lines  # noqa: E402
from chromaseg.instrument import pipeline as _pipe  # noqa: E402

ROBOTIC = Path("instrument") / "endovis15_robotic" / "images"
RIGID = Path("instrument") / "endovis15_rigid" / "images"


def frame(data: Path, w: int, h: int) -> tuple[np.ndarray, str]:
    for sub in (RIGID, ROBOTIC):
        files = sorted((data / sub).glob("*.png")) if (data / sub).is_dir() else []
        for f in files:
            img = read_rgb(f)
            if img.shape[:2] == (h, w):
                return img, f"{f.name} ({sub.parts[1]})"
    if files:
        img = read_rgb(files[0])
        return np.ascontiguousarray(cv2.resize(img, (w, h), interpolation=cv2.INTER_LINEAR)), f"{files[0].name} resized"
    import skimage.data

    img = skimage.data.astronaut()
    return np.ascontiguousarray(cv2.resize(img, (w, h), interpolation=cv2.INTER_LINEAR)), "skimage astronaut resized"


def opencv_pipeline(img: np.ndarray) -> Any:
    """The pipeline composed of OpenCV calls (the nearest equivalents)."""
    mx = img.max(axis=2)
    mn = img.min(axis=2)
    p = ((mx - mn).astype(np.float32) * 255 / np.maximum(mx, 1)).astype(np.uint8)
    f = cv2.bilateralFilter(p, 13, 16, 1000)
    t, _ = cv2.threshold(f, 0, 255, cv2.THRESH_BINARY_INV + cv2.THRESH_OTSU)
    for _ in range(2):
        sub = f[f <= t]
        if sub.size < 2:
            break
        t, _ = cv2.threshold(sub.reshape(1, -1), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    grey = (f <= t).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(grey, connectivity=8)
    h, w = grey.shape
    best = None
    for i in range(1, n):
        x, y, ww, hh, area = stats[i]
        if (x == 0 or y == 0 or x + ww == w or y + hh == h) and area > 0.002 * h * w:
            if best is None or area > stats[best][4]:
                best = i
    if best is None:
        return None
    seed_r, seed_c = np.argwhere(lab == best)[0]
    ff = np.zeros((h + 2, w + 2), np.uint8)
    cv2.floodFill(f.copy(), ff, (int(seed_c), int(seed_r)), 0, 8, 8, cv2.FLOODFILL_MASK_ONLY | 8)
    region = ff[1:-1, 1:-1]
    k = np.ones((5, 5), np.uint8)
    band = cv2.dilate(region, k) - cv2.erode(region, k)
    grey_img = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    e = cv2.Canny(grey_img, 50, 150)
    e[band == 0] = 0
    lines = cv2.HoughLines(e, 1, np.pi / 180, 30)
    pts = np.argwhere(e > 0).astype(np.float32)
    if lines is None or len(pts) < 2:
        return None
    return cv2.fitLine(pts[:, ::-1], cv2.DIST_HUBER, 0, 0.01, 0.01)


def stage_table(img: np.ndarray, repeats: int, warmup: int, min_round_s: float) -> list[tuple[str, dict[str, float]]]:
    from skimage.filters import threshold_otsu
    from skimage.filters.rank import mean_bilateral
    from skimage.measure import label as sk_label
    from skimage.morphology import remove_small_holes as sk_holes
    from skimage.morphology import remove_small_objects as sk_objects
    from skimage.segmentation import watershed
    from skimage.transform import hough_line, hough_line_peaks

    p = instrument.DEFAULT
    res = instrument.segment(img)
    maps = instrument.grey_maps(img, p.feature, high_intensity=p.high_intensity, dark_level=p.dark_level)
    feat = maps.feature
    filt = filters.sigma_filter(feat, p.half_window, p.sigma)
    counted = ~maps.meaningless
    hist = threshold.smooth_histogram(threshold.histogram(filt, counted), 2.0)
    ts = threshold.recursive_otsu(hist, 3).thresholds or (128,)
    grey = filt <= ts[-1]
    min_px = int(p.min_region * grey.size)
    mask = res.mask if res.found else grey
    labels = regions.label(grey)
    seeds = np.zeros(grey.shape, np.uint32)
    seeds[grey] = 1
    seeds[filt > ts[0]] = 2
    band = filters.boundary_band(mask, 2, 2)
    mag, _ = edges.di_zenzo(img, mask=band)
    hi = float(np.quantile(mag[band], 0.8)) if band.any() else 1.0
    e = edges.color_canny(img, hi / 2, hi, mask=band)
    pts = np.argwhere(e)
    theta = np.linspace(-np.pi / 2, np.pi / 2, 180, endpoint=False)
    grey_img = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    e8 = e.astype(np.uint8) * 255
    fpts = pts.astype(np.float32)[:, ::-1].copy()
    fpts64 = pts.astype(np.float64)
    fp = filt.astype(np.uint8)
    foot = np.ones((13, 13), bool)
    k5 = np.ones((5, 5), np.uint8)
    grad = cv2.morphologyEx(grey_img, cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8))
    markers = seeds.astype(np.int32)
    r0, c0 = (np.argwhere(grey)[0] if grey.any() else (0, 0))
    # the growing stage's own inputs, captured from one run of the pipeline
    grow_args: list[Any] = []
    real_grow = _cand._grow

    def capture(*a: Any) -> Any:
        grow_args.append(a)
        return real_grow(*a)

    _pipe._grow = capture  # type: ignore[assignment]
    try:
        instrument.segment(img)
    finally:
        _pipe._grow = real_grow  # type: ignore[assignment]
    region = np.ascontiguousarray(mask)

    def np_maps() -> Any:
        mx = img.max(axis=2)
        mn = img.min(axis=2)
        pur = ((mx - mn) * np.float32(255) / np.maximum(mx, 1)).astype(np.uint8)
        return pur, img.sum(axis=2) > 688

    def otsu3_sk() -> Any:
        kept = filt.ravel()
        for _ in range(3):
            t = threshold_otsu(kept)
            kept = kept[kept <= t]
        return t

    def otsu3_cv() -> Any:
        kept = filt.reshape(1, -1)
        for _ in range(3):
            t, _ = cv2.threshold(kept, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
            kept = kept[kept <= t].reshape(1, -1)
        return t

    def cs_minor() -> Any:
        g = regions.remove_small_objects(grey, min_px)
        g = regions.remove_small_holes(g, min_px)
        return regions.label(g)

    def cv_minor() -> Any:
        g8 = grey.astype(np.uint8)
        n, lab, st, _ = cv2.connectedComponentsWithStats(g8, connectivity=8)
        keep = st[:, 4] >= min_px
        keep[0] = False
        g = keep[lab]
        n, lab, st, _ = cv2.connectedComponentsWithStats((~g).astype(np.uint8), connectivity=4)
        return cv2.connectedComponentsWithStats(g.astype(np.uint8), connectivity=8)

    def sk_minor() -> Any:
        g = sk_objects(grey, max_size=min_px - 1, connectivity=2)
        g = sk_holes(g, max_size=min_px - 1)
        return sk_label(g, connectivity=2)

    def cv_flood() -> Any:
        ff = np.zeros((fp.shape[0] + 2, fp.shape[1] + 2), np.uint8)
        cv2.floodFill(fp.copy(), ff, (int(c0), int(r0)), 0, 8, 8, cv2.FLOODFILL_MASK_ONLY | 8)
        return ff

    def cv_band() -> Any:
        m8 = mask.astype(np.uint8)
        return cv2.dilate(m8, k5) - cv2.erode(m8, k5)

    def cs_edges() -> Any:
        m, _ = edges.di_zenzo(img, mask=band)
        return edges.color_canny(img, hi / 2, hi, mask=band)

    def cs_hough() -> Any:
        hs = edges.hough_line_points(pts[:, 0], pts[:, 1], img.shape[:2], theta)
        return edges.hough_line_peaks(*hs, num_peaks=8)

    def sk_hough() -> Any:
        hs = hough_line(e, theta)
        return hough_line_peaks(*hs, num_peaks=8)

    rows: list[tuple[str, dict[str, Callable[[], Any]]]] = [
        ("high-intensity classification + purity", {"chromaseg grey_maps": lambda: instrument.grey_maps(img),
                                                     "numpy": np_maps}),
        ("sigma filter, 8-bit purity (w = 6)", {
            "chromaseg sigma_filter": lambda: filters.sigma_filter(feat, 6, 8.0),
            "cv2.bilateralFilter d=13": lambda: cv2.bilateralFilter(feat, 13, 16, 1000),
            "skimage mean_bilateral 13x13": lambda: mean_bilateral(feat, foot, s0=16, s1=16)}),
        ("sigma filter, RGB (w = 6)", {
            "chromaseg sigma_filter": lambda: filters.sigma_filter(img, 6, 8.0),
            "cv2.bilateralFilter d=13": lambda: cv2.bilateralFilter(img, 13, 16, 1000)}),
        ("histogram computation and smoothing", {
            "chromaseg": lambda: threshold.smooth_histogram(threshold.histogram(filt, counted), 2.0),
            "cv2.calcHist + GaussianBlur": lambda: cv2.GaussianBlur(
                cv2.calcHist([filt], [0], counted.astype(np.uint8), [256], [0, 256]), (1, 17), 2.0)}),
        ("iterative thresholding (3 levels)", {
            "chromaseg recursive_otsu": lambda: threshold.recursive_otsu(hist, 3),
            "skimage threshold_otsu x3": otsu3_sk, "cv2.threshold OTSU x3": otsu3_cv}),
        ("minor region removal + components", {"chromaseg": cs_minor,
                                                "cv2.connectedComponentsWithStats": cv_minor,
                                                "skimage": sk_minor}),
        ("region growing", {
            "chromaseg SRG (bucket)": lambda: regions.seeded_region_growing(filt, seeds, queue="bucket"),
            "chromaseg SRG (heap)": lambda: regions.seeded_region_growing(filt, seeds, queue="heap"),
            **({"chromaseg growing stage (pipeline)": lambda: real_grow(*grow_args[0])} if grow_args else {}),
            "cv2.floodFill": cv_flood,
            "skimage watershed": lambda: watershed(grad, markers)}),
        ("erosion and dilation (band)", {"chromaseg boundary_band": lambda: filters.boundary_band(mask, 2, 2),
                                         "cv2.erode + cv2.dilate": cv_band}),
        ("edge detection (band)", {"chromaseg di_zenzo + color_canny": cs_edges,
                                   "cv2.Canny (grey, full frame)": lambda: cv2.Canny(grey_img, 50, 150)}),
        ("Hough transform + peaks", {"chromaseg": cs_hough,
                                     "chromaseg line stage (native, one candidate)": lambda: _lines._fit_line_pair(
                                         fpts64, (int(img.shape[0]), int(img.shape[1])), None, region, p, None, 20.0),
                                     "cv2.HoughLines": lambda: cv2.HoughLines(e8, 1, np.pi / 180, 30),
                                     "skimage": sk_hough}),
        ("robust line fitting", {"chromaseg fit_line (Huber)": lambda: edges.fit_line(fpts64, loss="huber"),
                                 "cv2.fitLine DIST_HUBER": lambda: cv2.fitLine(fpts, cv2.DIST_HUBER, 0, 0.01, 0.01)}),
        ("whole frame", {"chromaseg segment (default)": lambda: instrument.segment(img),
                         "chromaseg segment (paper)": lambda: instrument.segment(img, instrument.PAPER),
                         "OpenCV-composed pipeline": lambda: opencv_pipeline(img)}),
    ]
    out = []
    for name, fns in rows:
        out.append((name, measure(fns, repeats, warmup, min_round_s)))
    return out


def pipeline_stages(img: np.ndarray, repeats: int) -> tuple[dict[str, float], dict[str, float]]:
    """Median per-stage times (ms) of ``segment`` (default, paper), from
    ``InstrumentResult.timings``, over ``repeats`` interleaved calls."""
    acc: tuple[dict[str, list[float]], dict[str, list[float]]] = ({}, {})
    for _ in range(2):
        instrument.segment(img)
    for _ in range(repeats):
        for k, params in enumerate((instrument.DEFAULT, instrument.PAPER)):
            res = instrument.segment(img, params)
            for stage, t in res.timings.items():
                acc[k].setdefault(stage, []).append(1000 * t)
            acc[k].setdefault("total", []).append(1000 * res.total_time)
    d, pa = ({k: float(np.median(v)) for k, v in a.items()} for a in acc)
    return d, pa


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="640x480,720x576")
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--min-round-ms", type=float, default=20.0)
    ap.add_argument("--markdown", type=str, default=None)
    args = ap.parse_args()
    lines = ["## Instrument pipeline, per stage (the paper's Table I) against OpenCV / scikit-image", ""]
    lines += machine_lines(args)
    load0 = os.getloadavg()[0]
    for size in args.sizes.split(","):
        w, h = (int(v) for v in size.lower().split("x"))
        img, src = frame(args.data, w, h)
        table = stage_table(img, args.repeats, args.warmup, args.min_round_ms / 1000)
        lines += ["", f"### {w}x{h}: {src}", "", "| stage | implementation | ms | ratio to chromaseg |", "|---|---|---|---|"]
        for stage, times in table:
            base = next(iter(times.values()))
            for k, (impl, t) in enumerate(times.items()):
                lines.append(f"| {stage if k == 0 else ''} | {impl} | {fmt_ms(t)} | {fmt_ratio(t, base)} |")
        print("\n".join(lines[-(sum(len(t) for _, t in table) + 4):]), flush=True)
        d, pa = pipeline_stages(img, args.repeats)
        lines += ["", f"Per-stage split of `segment` at {w}x{h} (`InstrumentResult.timings`, medians of "
                  f"{args.repeats} calls, ms):", "", "| stage | default | paper |", "|---|---|---|"]
        for stage in list(d) + [s_ for s_ in pa if s_ not in d]:
            dv = "—" if stage not in d else f"{d[stage]:.2f}"
            pv = "—" if stage not in pa else f"{pa[stage]:.2f}"
            lines.append(f"| {stage} | {dv} | {pv} |")
        print("\n".join(lines[-(len(d) + 3):]), flush=True)
    k = next(i for i, ln in enumerate(lines) if ln.startswith("### "))
    lines.insert(k - 1, f"- load average: {load0:.1f} before, {os.getloadavg()[0]:.1f} after (a shared machine: above 1, "
                 "other processes took CPU time and the absolute times are inflated; the ratios, measured "
                 "interleaved, much less)")
    if args.markdown:
        Path(args.markdown).write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
