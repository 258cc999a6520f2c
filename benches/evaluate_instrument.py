#!/usr/bin/env python3
"""Evaluate the grey-region instrument pipeline on the EndoVis 2015 frames.

For each set in ``../shared/data/instrument/`` (``endovis15_rigid``,
``endovis15_robotic``): every image in ``images/`` is segmented and compared
with ``masks/`` (instrument = shaft + manipulator); frames whose
``masks_shaft/`` holds a visible shaft are also scored on the line pair.

Mask metrics: per-image IoU, Dice, precision and recall (means over images;
an empty prediction has precision 0), and the pooled IoU (all pixels of the
set together).

Line metrics, on frames with a visible shaft (a shaft component of at least
``--min-shaft`` pixels): the shaft component matched to a line pair is the
one nearest to the pair's axis. Its axis direction is the principal
eigenvector of its pixel coordinates; each fitted line's *angle error* is
the angle between the line and that axis (degrees, modulo 180), and its
*distance* is the mean distance from points sampled every pixel along the
fitted segment to the nearest boundary pixel of the shaft (pixels). The
shaft counts as *found* when a pair is returned and both lines are within
``--found-angle`` degrees and ``--found-distance`` pixels.

Methods: chromaseg's default configuration, the paper's configuration, and
three baselines computed here without chromaseg (numpy, scikit-image and
OpenCV only): Otsu on S' (``S' <= t``); recursive Otsu on S' (3 levels,
repeated ``threshold_otsu``) keeping the largest connected component that
touches the border; k-means (k = 3, OpenCV) in CIE Lab keeping the cluster of
lowest mean chroma.

Usage:
    python benches/evaluate_instrument.py [--data ../shared/data/instrument]
        [--markdown docs/evaluation.md]   (rewrites only its own section)

The data is licensed for research evaluation only: this script reads it in
place and writes only aggregate figures.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

import chromaseg
from chromaseg import instrument, io

SETS = ("endovis15_rigid", "endovis15_robotic")


# ------------------------------------------------------------ baselines


def _purity(img: np.ndarray) -> np.ndarray:
    f = img.astype(np.float32)
    mx = f.max(axis=2)
    mn = f.min(axis=2)
    return np.where(mx > 0, 1.0 - mn / np.maximum(mx, 1.0), 0.0)


def baseline_otsu(img: np.ndarray) -> np.ndarray:
    from skimage.filters import threshold_otsu

    p = _purity(img)
    return p <= threshold_otsu(p)


def baseline_recursive(img: np.ndarray) -> np.ndarray:
    from skimage.filters import threshold_otsu
    from skimage.measure import label

    p = np.round(_purity(img) * 255).astype(np.uint8)
    kept = p.ravel()
    t = 255
    for _ in range(3):
        if np.unique(kept).size < 2:
            break
        t = threshold_otsu(kept)
        kept = kept[kept <= t]
    lab = label(p <= t, connectivity=2)
    edge = np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]])
    ids = np.unique(edge[edge > 0])
    if ids.size == 0:
        return np.zeros(p.shape, bool)
    areas = np.bincount(lab.ravel())
    best = ids[np.argmax(areas[ids])]
    return lab == best


def baseline_kmeans(img: np.ndarray) -> np.ndarray:
    import cv2

    lab = cv2.cvtColor(img, cv2.COLOR_RGB2LAB).reshape(-1, 3).astype(np.float32)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 20, 0.5)
    cv2.setRNGSeed(0)
    _, lbl, centres = cv2.kmeans(lab, 3, None, crit, 3, cv2.KMEANS_PP_CENTERS)
    chroma = np.hypot(centres[:, 1] - 128, centres[:, 2] - 128)
    return (lbl.ravel() == int(np.argmin(chroma))).reshape(img.shape[:2])


# -------------------------------------------------------------- metrics


def mask_scores(pred: np.ndarray, gt: np.ndarray) -> tuple[float, float, float, float, int, int]:
    tp = int((pred & gt).sum())
    fp = int((pred & ~gt).sum())
    fn = int((~pred & gt).sum())
    union = tp + fp + fn
    iou = tp / union if union else 1.0
    dice = 2 * tp / (2 * tp + fp + fn) if union else 1.0
    prec = tp / (tp + fp) if tp + fp else 0.0
    rec = tp / (tp + fn) if tp + fn else 1.0
    return iou, dice, prec, rec, tp, union


def _boundary(m: np.ndarray) -> np.ndarray:
    pad = np.pad(m, 1)
    inner = pad[1:-1, 1:-1] & pad[:-2, 1:-1] & pad[2:, 1:-1] & pad[1:-1, :-2] & pad[1:-1, 2:]
    return m & ~inner


def shaft_components(shaft: np.ndarray, min_px: int) -> list[np.ndarray]:
    from skimage.measure import label

    lab = label(shaft, connectivity=2)
    areas = np.bincount(lab.ravel())
    return [lab == i for i in range(1, areas.size) if areas[i] >= min_px]


def line_scores(pair: instrument.LinePair, comps: list[np.ndarray], near: float = 8.0) -> tuple[float, float, list[float], list[float]]:
    """Worst angle error and distance of the pair's two lines against the
    boundary of the best-matching shaft component.

    For each fitted segment, the reference is the part of the component's
    boundary (image-border pixels excluded) within ``near`` px of the
    segment; its direction is the principal axis of those pixels. Only the
    part of the segment alongside the component counts (its projection onto
    the line): a limb fitted along the whole instrument runs on beside the
    jaws, which the shaft mask excludes. Angle error: between the segment
    and that direction (degrees). Distance: mean distance from points
    sampled every pixel along that part to the nearest boundary pixel. A segment with fewer than 10 boundary pixels
    near it scores 90 degrees. The component chosen is the one with the
    smallest mean distance.
    """
    from scipy.ndimage import distance_transform_edt

    best = None
    for comp in comps:
        bnd = _boundary(comp)
        bnd[0] = bnd[-1] = False
        bnd[:, 0] = bnd[:, -1] = False
        if not bnd.any():
            continue
        dist_map = distance_transform_edt(~bnd)
        by = np.argwhere(bnd).astype(np.float64)
        errs, dists = [], []
        cpts = np.argwhere(comp).astype(np.float64)
        for ln in pair.lines:
            p0 = np.array(ln.p0)
            d = np.array(ln.direction)
            # only the part of the segment alongside the shaft counts (the
            # fitted limb may run on along the jaws, which are not shaft)
            tc = (cpts - p0) @ d
            lo, hi = max(0.0, float(tc.min())), min(ln.length, float(tc.max()))
            if hi - lo < 2:
                dists.append(math.inf)
                errs.append(90.0)
                continue
            n = max(int(hi - lo), 2)
            ts = np.linspace(lo, hi, n)
            r = np.clip(np.round(p0[0] + ts * d[0]).astype(int), 0, comp.shape[0] - 1)
            c = np.clip(np.round(p0[1] + ts * d[1]).astype(int), 0, comp.shape[1] - 1)
            dists.append(float(dist_map[r, c].mean()))
            t = (by - p0) @ d
            perp = np.abs((by - p0) @ np.array([-d[1], d[0]]))
            sel = (t >= lo) & (t <= hi) & (perp <= near)
            if sel.sum() < 10:
                errs.append(90.0)
                continue
            q = by[sel]
            w, v = np.linalg.eigh(np.cov((q - q.mean(0)).T))
            cosang = abs(float(np.dot(v[:, -1], d)))
            errs.append(math.degrees(math.acos(min(1.0, cosang))))
        key = float(np.mean(dists))
        if best is None or key < best[0]:
            best = (key, errs, dists)
    if best is None:
        return 90.0, math.inf, [90.0, 90.0], [math.inf, math.inf]
    return max(best[1]), max(best[2]), best[1], best[2]


# ----------------------------------------------------------------- main


def evaluate(data: Path, args: argparse.Namespace) -> dict[str, dict[str, dict[str, float]]]:
    methods = {
        "chromaseg default": lambda im: instrument.segment(im),
        "paper configuration": lambda im: instrument.segment(im, instrument.PAPER),
        "baseline: Otsu on S'": baseline_otsu,
        "baseline: recursive Otsu on S' + largest border component": baseline_recursive,
        "baseline: k-means (k=3) in Lab": baseline_kmeans,
    }
    out: dict[str, dict[str, dict[str, float]]] = {}
    for s in SETS:
        folder = data / s
        if not folder.is_dir():
            print(f"skip {s}: {folder} missing", file=sys.stderr)
            continue
        files = sorted((folder / "images").glob("*.png"))
        if args.limit:
            files = files[: args.limit]
        acc: dict[str, dict[str, list[float]]] = {m: {} for m in methods}
        for f in files:
            img = io.imread(f)
            gt = io.imread(folder / "masks" / f.name, mode="gray") > 127
            shaft = io.imread(folder / "masks_shaft" / f.name, mode="gray") > 127
            comps = shaft_components(shaft, args.min_shaft)
            for name, fn in methods.items():
                t0 = time.perf_counter()
                res = fn(img)
                dt = time.perf_counter() - t0
                pred = res.mask if isinstance(res, instrument.InstrumentResult) else res
                iou, dice, prec, rec, tp, union = mask_scores(pred, gt)
                a = acc[name]
                for k, v in (("iou", iou), ("dice", dice), ("precision", prec), ("recall", rec),
                             ("tp", tp), ("union", union), ("time", dt)):
                    a.setdefault(k, []).append(v)
                if isinstance(res, instrument.InstrumentResult):
                    for stage, v in res.timings.items():
                        a.setdefault("stage:" + stage, []).append(v)
                    if comps:
                        a.setdefault("shaft_frames", []).append(1)
                        if res.lines is not None:
                            ang, dist, _, _ = line_scores(res.lines, comps)
                            ok = ang <= args.found_angle and dist <= args.found_distance
                            a.setdefault("found", []).append(float(ok))
                            a.setdefault("angle", []).append(ang)
                            a.setdefault("distance", []).append(dist)
                        else:
                            a.setdefault("found", []).append(0.0)
        out[s] = {}
        for name, a in acc.items():
            row = {k: float(np.mean(a[k])) for k in ("iou", "dice", "precision", "recall")}
            row["pooled_iou"] = float(np.sum(a["tp"]) / max(np.sum(a["union"]), 1))
            row["time_ms"] = 1000 * float(np.median(a["time"]))
            row["n"] = len(a["iou"])
            if "shaft_frames" in a:
                row["shaft_frames"] = len(a["shaft_frames"])
                row["found"] = float(np.mean(a["found"]))
                row["angle_median"] = float(np.median(a["angle"])) if a.get("angle") else math.nan
                row["distance_median"] = float(np.median(a["distance"])) if a.get("distance") else math.nan
            for k, v in a.items():
                if k.startswith("stage:"):
                    row[k] = 1000 * float(np.median(v))
            out[s][name] = row
            print(s, name, {k: round(v, 3) for k, v in row.items() if not k.startswith("stage:")}, flush=True)
    return out


def evaluate_tracker(data: Path) -> dict[str, float]:
    """The tracker over each robotic video's frames in order (frames 25
    apart, about 1 s), against the full pipeline on the same frames."""
    folder = data / "endovis15_robotic"
    if not folder.is_dir():
        return {}
    files = sorted((folder / "images").glob("*.png"))
    videos: dict[str, list[Path]] = {}
    for f in files:
        videos.setdefault(f.name.split("_")[0], []).append(f)
    t_full, t_track, iou_full, iou_track = [], [], [], []
    n_full = n_tracked = 0
    for frames in videos.values():
        frames.sort(key=lambda f: int(f.stem.split("_f")[-1]))
        imgs = [io.imread(f) for f in frames]
        gts = [io.imread(folder / "masks" / f.name, mode="gray") > 127 for f in frames]
        tracker = instrument.InstrumentTracker()
        for img, gt in zip(imgs, gts):
            t0 = time.perf_counter()
            full = instrument.segment(img)
            t1 = time.perf_counter()
            tr = tracker.update(img)
            t2 = time.perf_counter()
            t_full.append(t1 - t0)
            t_track.append(t2 - t1)
            iou_full.append(mask_scores(full.mask, gt)[0])
            iou_track.append(mask_scores(tr.mask, gt)[0])
        n_full += tracker.n_full
        n_tracked += tracker.n_tracked
    out = {
        "frames": float(len(t_full)),
        "full_ms": 1000 * float(np.median(t_full)),
        "track_ms": 1000 * float(np.median(t_track)),
        "full_mean_ms": 1000 * float(np.mean(t_full)),
        "track_mean_ms": 1000 * float(np.mean(t_track)),
        "iou_full": float(np.mean(iou_full)),
        "iou_track": float(np.mean(iou_track)),
        "n_full": float(n_full),
        "n_tracked": float(n_tracked),
        "videos": float(len(videos)),
    }
    print("tracker", {k: round(v, 3) for k, v in out.items()}, flush=True)
    return out


def markdown(res: dict[str, dict[str, dict[str, float]]], args: argparse.Namespace,
             tracker: dict[str, float] | None = None) -> str:
    lines = [
        "<!-- generated by benches/evaluate_instrument.py; do not edit by hand -->",
        "## Grey-region instrument detection on EndoVis 2015 frames",
        "",
        "`chromaseg.instrument.segment` with chromaseg's default configuration and with the paper's",
        "(`instrument.PAPER`: purity S', no dark rule, the single lowest-ρ region, growing on the",
        "purity, colour edges), against three baselines computed by the script without chromaseg.",
        "",
        "**Data** (read in place from `../shared/data/instrument/`, research evaluation only, never",
        "copied here): MICCAI 2015 Endoscopic Vision challenge, instrument segmentation sub-challenge",
        "(Bodenstedt et al., *Comparative evaluation of instrument segmentation and tracking methods",
        "in minimally invasive surgery*, arXiv:1805.02475), via the snapshot",
        "`MahBadran93/Laparoscopic-Tools-Processing@5cc19bf`. `endovis15_rigid`: in-vivo colorectal",
        "laparoscopy, 640×480, hand-drawn masks. `endovis15_robotic`: ex-vivo da Vinci frames,",
        "720×576, masks generated from the robot's kinematics (the organisers note offsets of a few",
        "pixels from the true edges, which bounds the line-distance figures).",
        "",
        "**Metrics.** Mask: per-image IoU, Dice, precision, recall (means over frames; an empty",
        "prediction has precision 0) and the pooled IoU over all pixels of the set; the instrument",
        "is shaft + manipulator (`masks/`). Lines, on frames with a shaft component of at least",
        f"{args.min_shaft} px in `masks_shaft/`: the best-supported line pair is compared with the",
        "boundary of the nearest shaft component, only along the part of each segment beside the",
        "shaft (the limbs continue along the jaws). Angle error: between a segment and the",
        "principal direction of the shaft boundary within 8 px of it; distance: mean distance from",
        "the segment to the boundary. A pair scores its worse line; *found* means a pair was returned",
        f"with both lines within {args.found_angle:g}° and {args.found_distance:g} px. Medians of angle",
        "and distance are over the frames where a pair was returned. Times are single-frame",
        "wall-clock medians of the whole call, on the 2-core evaluation machine.",
        "",
        f"Command: `python benches/evaluate_instrument.py --markdown {args.markdown}`  ",
        f"chromaseg {chromaseg.__version__}, Python {platform.python_version()}, "
        f"{chromaseg.get_num_threads()} threads, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; "
        f"load average {args.load_before:.1f} before the run and {os.getloadavg()[0]:.1f} after it "
        "(the machine is shared: above 1, other processes took CPU time and the times are inflated).",
        "",
    ]
    for s, rows in res.items():
        n = next(iter(rows.values()))["n"]
        lines += [f"### {s} ({int(n)} frames)", "",
                  "| method | mean IoU | pooled IoU | Dice | precision | recall | shaft found | median angle error (°) | median distance (px) | time (ms) |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for name, r in rows.items():
            if "found" in r:
                sh = f"{100 * r['found']:.0f} % of {int(r['shaft_frames'])}"
                ang = "—" if math.isnan(r["angle_median"]) else f"{r['angle_median']:.2f}"
                dist = "—" if math.isnan(r["distance_median"]) else f"{r['distance_median']:.2f}"
            else:
                sh = ang = dist = "—"
            lines.append(f"| {name} | {r['iou']:.3f} | {r['pooled_iou']:.3f} | {r['dice']:.3f} | {r['precision']:.3f} | "
                         f"{r['recall']:.3f} | {sh} | {ang} | {dist} | {r['time_ms']:.1f} |")
        lines.append("")
        stages = [k for k in rows["chromaseg default"] if k.startswith("stage:")]
        if stages:
            lines += ["Per-stage medians (ms), chromaseg default / paper configuration:", "",
                      "| stage | default | paper |", "|---|---|---|"]
            for k in stages:
                pv = rows["paper configuration"].get(k, math.nan)
                pcell = "—" if math.isnan(pv) else f"{pv:.2f}"
                lines.append(f"| {k[6:]} | {rows['chromaseg default'][k]:.2f} | {pcell} |")
            lines.append("")
    if tracker:
        lines += ["### InstrumentTracker on the robotic videos", "",
                  f"The {int(tracker['frames'])} robotic frames in video order ({int(tracker['videos'])} videos, frames 25 apart,",
                  "about 1 s); each frame is segmented by the full pipeline and by the tracker (previous",
                  "thresholds, region of interest around the previous mask, full pipeline when the track",
                  f"is lost or every 30 frames). The tracker ran the full pipeline on {int(tracker['n_full'])}",
                  f"frames and the tracked one on {int(tracker['n_tracked'])}.", "",
                  "| | median ms | mean ms | mean IoU |", "|---|---|---|---|",
                  f"| full pipeline | {tracker['full_ms']:.1f} | {tracker['full_mean_ms']:.1f} | {tracker['iou_full']:.3f} |",
                  f"| tracker | {tracker['track_ms']:.1f} | {tracker['track_mean_ms']:.1f} | {tracker['iou_track']:.3f} |",
                  ""]
    return "\n".join(lines)


def main() -> None:
    here = Path(__file__).resolve().parent.parent
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=here.parent / "shared" / "data" / "instrument")
    ap.add_argument("--markdown", type=str, default=None, help="write the tables to this file")
    ap.add_argument("--limit", type=int, default=0, help="first N frames of each set (0: all)")
    ap.add_argument("--min-shaft", type=int, default=500)
    ap.add_argument("--found-angle", type=float, default=5.0)
    ap.add_argument("--found-distance", type=float, default=5.0)
    args = ap.parse_args()
    args.load_before = os.getloadavg()[0]
    res = evaluate(args.data, args)
    tracker = evaluate_tracker(args.data) if not args.limit else {}
    if args.markdown:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from docsection import write_section

        write_section(args.markdown, "instrument", markdown(res, args, tracker))


if __name__ == "__main__":
    main()
