"""Evaluate saturation detection and two-exposure fusion on real brackets.

For every scene of ``../shared/data/exposure/`` (``manifest.csv`` gives each
file's exposure rank), two "cameras" are formed: the darkest and brightest
exposures, and, where the scene has at least 4 exposures, a pair 2–3 ranks
apart around the middle. Each method fuses the pair; the primary camera is
the brighter one (the paper's main camera, "cam-high") unless
``--primary dark``. Reported per method:

* MEF-SSIM, single and multi-scale (``chromaseg.metrics``, the authors'
  MATLAB definition), of the result against the two inputs;
* ORB keypoint matches against an exposure between the two (``cv2.ORB_create
  (2000)``, ratio test 0.75) that are inliers of a RANSAC homography
  (3 px), a proxy for whether a tracker keeps its lock (scenes with such a
  middle exposure only);
* *cross-pair tracking* (scenes with at least 4 exposures): ORB matches that
  are RANSAC-homography inliers between the results of two *different*
  exposure pairs of the same scene (the near pair and the same pair one rank
  brighter or darker; the extreme pair and the near pair): a light-invariant
  front end should give the same image whichever pair its cameras see;
* the share of pixels still saturated (Rec. 601 luma ≥ 0.98 or ≤ 0.02);
* whether that share is lower than both inputs' (or both are 0);
* the median time per pair.

Methods: each input alone, OpenCV ``MergeMertens`` (defaults, and exposure
weight 1), naive replacement (the paper's mask, pixels copied without
blending), chromaseg's paper configuration and chromaseg's default.

Usage::

    python benches/evaluate_exposure.py [--data ../shared/data/exposure]
        [--markdown docs/evaluation.md] [--primary bright|dark]
        [--set NAME=VALUE ...]   (overrides of chromaseg's default, for tuning)

The data is licensed for research evaluation only: this script reads it in
place and writes only aggregate figures.
"""

from __future__ import annotations

import argparse
import os
import ast
import csv
import platform
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any, Callable

import cv2
import numpy as np

import chromaseg
from chromaseg import exposure, metrics

HERE = Path(__file__).resolve().parent
DEFAULT_DATA = HERE.parent.parent / "shared" / "data" / "exposure"


def load(path: Path) -> np.ndarray:
    im = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if im is None:
        raise SystemExit(f"cannot read {path}")
    return np.ascontiguousarray(im[:, :, ::-1])


def scenes(root: Path) -> list[tuple[str, str, list[Path]]]:
    with open(root / "manifest.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    by: dict[tuple[str, str], list[dict[str, str]]] = defaultdict(list)
    for r in rows:
        by[(r["source"], r["scene"])].append(r)
    out = []
    for (src, scene), rs in sorted(by.items()):
        rs.sort(key=lambda r: int(r["exposure_rank"]))
        out.append((src, scene, [root / src / scene / r["file"] for r in rs]))
    return out


def saturated(img: np.ndarray) -> float:
    y = (0.299 * img[..., 0] + 0.587 * img[..., 1] + 0.114 * img[..., 2]) / 255.0
    return float(((y >= 0.98) | (y <= 0.02)).mean())


def consistency(out: np.ndarray, prim: np.ndarray) -> float:
    """Mean |out − primary| (8-bit levels) over the primary's well-exposed
    pixels (luma in [0.1, 0.9]): how far the restoration moved what the
    primary camera saw correctly — what a direct method tracks."""
    y = (0.299 * prim[..., 0] + 0.587 * prim[..., 1] + 0.114 * prim[..., 2]) / 255.0
    good = (y >= 0.1) & (y <= 0.9)
    if not good.any():
        return float("nan")
    return float(np.abs(out[good].astype(np.float64) - prim[good]).mean())


_ORB = cv2.ORB_create(2000)
_BF = cv2.BFMatcher(cv2.NORM_HAMMING)


def orb_inliers(img: np.ndarray, ref: np.ndarray) -> int:
    g1 = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    g2 = cv2.cvtColor(ref, cv2.COLOR_RGB2GRAY)
    k1, d1 = _ORB.detectAndCompute(g1, None)
    k2, d2 = _ORB.detectAndCompute(g2, None)
    if d1 is None or d2 is None or len(k1) < 4 or len(k2) < 4:
        return 0
    good = [m[0] for m in _BF.knnMatch(d1, d2, k=2) if len(m) == 2 and m[0].distance < 0.75 * m[1].distance]
    if len(good) < 4:
        return 0
    p1 = np.float32([k1[m.queryIdx].pt for m in good])
    p2 = np.float32([k2[m.trainIdx].pt for m in good])
    _, inl = cv2.findHomography(p1, p2, cv2.RANSAC, 3.0)
    return 0 if inl is None else int(inl.sum())


def mertens(exposure_weight: float) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    m = cv2.createMergeMertens(1.0, 1.0, exposure_weight)

    def run(p: np.ndarray, s: np.ndarray) -> np.ndarray:
        out = m.process([p[:, :, ::-1].copy(), s[:, :, ::-1].copy()])
        return np.clip(out * 255 + 0.5, 0, 255).astype(np.uint8)[:, :, ::-1]

    return run


def naive(p: np.ndarray, s: np.ndarray) -> np.ndarray:
    mask = exposure.saturation_mask(p, exposure.PAPER).mask
    return np.where(mask[:, :, None], s, p)


def chroma(params: exposure.FusionParams) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    return lambda p, s: exposure.fuse(p, s, params).image


def pairs(files: list[Path]) -> list[tuple[str, int, int, list[int]]]:
    """(kind, low rank, high rank, the ranks between them used as ORB
    references): the extreme pair against the middle exposure, a near pair
    against every exposure between its two."""
    n = len(files)
    out: list[tuple[str, int, int, list[int]]] = [("extreme", 0, n - 1, [n // 2] if n >= 3 else [])]
    if n >= 4:
        gap = 3 if n >= 5 else 2
        lo = max(0, (n - 1) // 2 - gap // 2)
        hi = min(n - 1, lo + gap)
        out.append(("near", lo, hi, list(range(lo + 1, hi))))
    return out


def parse_set(items: list[str]) -> dict[str, Any]:
    out = {}
    for it in items:
        k, _, v = it.partition("=")
        try:
            out[k] = ast.literal_eval(v)
        except (ValueError, SyntaxError):
            out[k] = v
    return out


def evaluate(args: argparse.Namespace) -> dict[str, dict[str, list[tuple[float, ...]]]]:
    default = exposure.DEFAULT.replace(**parse_set(args.set)) if args.set else exposure.DEFAULT
    methods: dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
        "primary alone": lambda p, s: p,
        "secondary alone": lambda p, s: s,
        "MergeMertens (defaults)": mertens(0.0),
        "MergeMertens (exposure weight 1)": mertens(1.0),
        "naive replacement (paper mask)": naive,
        "chromaseg PAPER": chroma(exposure.PAPER),
        "chromaseg DEFAULT": chroma(default),
    }
    if args.only:
        methods = {k: v for k, v in methods.items() if any(o in k for o in args.only)}
    res: dict[str, dict[str, list[tuple[float, ...]]]] = defaultdict(lambda: defaultdict(list))
    for src, scene, files in scenes(Path(args.data)):
        if len(files) >= 4 and not args.only:
            cross_pairs(files, methods, args.primary, res)
        for kind, lo, hi, mids in pairs(files):
            dark, bright = load(files[lo]), load(files[hi])
            refs = [load(files[m]) for m in mids]
            prim, sec = (bright, dark) if args.primary == "bright" else (dark, bright)
            for name, fn in methods.items():
                t0 = time.perf_counter()
                out = fn(prim, sec)
                dt = time.perf_counter() - t0
                q = metrics.mef_ssim([dark, bright], out)
                qm = metrics.mef_ms_ssim([dark, bright], out)
                sat = saturated(out)
                fewer = float(sat < min(saturated(dark), saturated(bright)) or sat == 0.0)
                orb = float(np.mean([orb_inliers(out, r) for r in refs])) if refs else float("nan")
                res[kind][name].append((q, qm, orb, sat, fewer, dt, consistency(out, prim)))
            if args.verbose:
                d = res[kind]["chromaseg DEFAULT"][-1] if "chromaseg DEFAULT" in res[kind] else None
                print(kind, scene, d and tuple(round(x, 4) for x in d), flush=True)
    return res


#: Methods of the cross-pair tracking measure.
CROSS = ("primary alone", "MergeMertens (defaults)", "chromaseg PAPER", "chromaseg DEFAULT")


def cross_pairs(files: list[Path], methods: dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]],
                primary: str, res: dict[str, dict[str, list[tuple[float, ...]]]]) -> None:
    """ORB RANSAC inliers between the results of two different exposure
    pairs of one scene: the near pair against the same gap one rank up (or
    down), and the extreme pair against the near pair."""
    n = len(files)
    near = [p for p in pairs(files) if p[0] == "near"][0]
    lo, hi = near[1], near[2]
    shifted = (lo + 1, hi + 1) if hi + 1 < n else (lo - 1, hi - 1)
    cache: dict[int, np.ndarray] = {}

    def img(k: int) -> np.ndarray:
        if k not in cache:
            cache[k] = load(files[k])
        return cache[k]

    def fused(fn: Callable[[np.ndarray, np.ndarray], np.ndarray], a: int, b: int) -> np.ndarray:
        dark, bright = img(a), img(b)
        return fn(bright, dark) if primary == "bright" else fn(dark, bright)

    for kind, p1, p2 in (("cross: near vs shifted near", (lo, hi), shifted), ("cross: extreme vs near", (0, n - 1), (lo, hi))):
        for name in CROSS:
            if name not in methods:
                continue
            fn = methods[name]
            res[kind][name].append((float(orb_inliers(fused(fn, *p1), fused(fn, *p2))),))


def cross_table(rows: dict[str, list[tuple[float, ...]]]) -> list[str]:
    out = ["| method | ORB inliers between the two results (mean) | median |", "|---|---|---|"]
    for name, v in rows.items():
        a = np.array(v, dtype=float)[:, 0]
        out.append(f"| {name} | {a.mean():.0f} | {np.median(a):.0f} |")
    return out


def table(rows: dict[str, list[tuple[float, ...]]]) -> list[str]:
    out = [
        "| method | MEF-SSIM | MEF-MS-SSIM | ORB inliers (mean) | saturated % (mean) | saturated % (max) | fewer saturated than both inputs | Δ primary (levels) | median time (ms) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, v in rows.items():
        a = np.array(v, dtype=float)
        orb = a[:, 2][~np.isnan(a[:, 2])]
        orb_s = f"{orb.mean():.0f} ({orb.size} scenes)" if orb.size else "–"
        out.append(
            f"| {name} | {a[:, 0].mean():.4f} | {a[:, 1].mean():.4f} | {orb_s} | {100 * a[:, 3].mean():.2f} | "
            f"{100 * a[:, 3].max():.1f} | {int(a[:, 4].sum())} / {len(a)} | {np.nanmean(a[:, 6]):.1f} | "
            f"{1000 * np.median(a[:, 5]):.1f} |"
        )
    return out


def markdown(res: dict[str, dict[str, list[tuple[float, ...]]]], args: argparse.Namespace) -> str:
    cmd = "python benches/evaluate_exposure.py --markdown docs/evaluation.md"
    if args.primary != "bright":
        cmd += f" --primary {args.primary}"
    lines = [
        "<!-- generated by benches/evaluate_exposure.py; do not edit by hand -->",
        "## Saturation detection and two-exposure fusion on real brackets",
        "",
        "`chromaseg.exposure.fuse` (Kim & Kim) with chromaseg's default configuration and with the",
        "paper's (`exposure.PAPER`: FFT activity, binary near-zero-activity mask, pixels replaced",
        "without radiometric alignment, Laplacian blending), against OpenCV's `MergeMertens` and",
        "the inputs themselves. The primary camera is the "
        + ("brighter" if args.primary == "bright" else "darker")
        + " exposure of each pair (the paper's main camera).",
        "",
        "**Data** (read in place from `../shared/data/exposure/`, research evaluation only, never",
        "copied here): 61 static multi-exposure scenes. `pmef-dataset4-mefdb`: the source sequences",
        "of the Waterloo MEF database (K. Ma, K. Zeng, Z. Wang, *Perceptual quality assessment for",
        "multi-exposure image fusion*, IEEE TIP 24(11), 2015), 24 scenes of 3–30 exposures, via",
        "`hangxiaotian/Perceptual-Multi-exposure-Image-Fusion@47ac9b9`; `mefb`: the MEFB benchmark",
        "(X. Zhang, *Benchmarking and comparing multi-exposure image fusion algorithms*, Information",
        "Fusion 74, 2021), 32 under/over pairs, via `xingchenzhang/MEFB@9e185bf`; `merianos-ist2016`:",
        "registered 3-exposure brackets (Merianos & Mitianoudis, IST 2016), 5 scenes, via",
        "`murilo-goncalves/IMA201@31824c6`.",
        "",
        "**Pairs.** *extreme*: the darkest and brightest exposures of every scene; *near*: two",
        "exposures 2–3 ranks apart around the middle of the scenes with at least 4 exposures.",
        "**Metrics.** MEF-SSIM and its 3-scale form against the two inputs, as the authors' MATLAB",
        "computes them (`chromaseg.metrics`); ORB (2000 features, ratio test 0.75) matches that are",
        "inliers of a RANSAC homography (3 px), with the middle exposure (extreme pairs of scenes with",
        "3 or more exposures) or averaged over every exposure between the two (near pairs);",
        "saturated pixels: Rec. 601 luma ≥ 0.98 or ≤ 0.02; *fewer*: the",
        "result has fewer saturated pixels than both inputs (or none); Δ primary: mean absolute change",
        "(8-bit levels) of the primary's well-exposed pixels (luma 0.1–0.9), the photometric",
        "consistency a direct method needs (0 for the primary itself). Times: single-pair wall clock,",
        "medians, whole call including Python, on the 2-core evaluation machine, at the scenes' own",
        "sizes (484×324 up to 1080×720 and 669×1024).",
        "",
        f"Command: `{cmd}`  ",
        f"chromaseg {chromaseg.__version__}, OpenCV {cv2.__version__}, Python {platform.python_version()}, "
        f"{chromaseg.get_num_threads() if hasattr(chromaseg, 'get_num_threads') else '?'} threads, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. "
        f"Load average (1 / 5 / 15 min) when written: {' / '.join(f'{x:.1f}' for x in os.getloadavg())} on {os.cpu_count()} cores.",
        "",
    ]
    for kind in ("extreme", "near"):
        if kind not in res:
            continue
        n = len(next(iter(res[kind].values())))
        title = "darkest + brightest" if kind == "extreme" else "2–3 ranks apart"
        lines += [f"### {title} ({n} scenes)", ""] + table(res[kind]) + [""]
    cross = [k for k in res if k.startswith("cross")]
    if cross:
        n = len(next(iter(res[cross[0]].values())))
        lines += [
            f"### Cross-pair tracking ({n} scenes with at least 4 exposures)",
            "",
            "ORB (2000 features, ratio test 0.75) matches that are inliers of a RANSAC homography (3 px)",
            "between the results of two *different* exposure pairs of the same static scene: a",
            "light-invariant front end should give the same image whichever pair it is given, so more",
            "is better. *near vs shifted near*: the near pair against the pair of the same gap one rank",
            "brighter (or darker at the top); *extreme vs near*: the darkest + brightest pair against the",
            "near pair. *primary alone* compares the two primaries (two different exposures).",
            "",
        ]
        for kind in cross:
            lines += [f"#### {kind[len('cross: '):]}", ""] + cross_table(res[kind]) + [""]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=str(DEFAULT_DATA))
    ap.add_argument("--markdown", default=None, help="write the section into this file (docs/evaluation.md)")
    ap.add_argument("--primary", choices=("bright", "dark"), default="bright")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--only", action="append", default=[], help="run only methods whose name contains this")
    ap.add_argument("--pairs", choices=("all", "extreme", "near"), default="all")
    ap.add_argument("-v", "--verbose", action="store_true")
    args = ap.parse_args()
    if not (Path(args.data) / "manifest.csv").exists():
        raise SystemExit(f"no manifest.csv under {args.data}")
    res = evaluate(args)
    if args.pairs != "all":
        res = {k: v for k, v in res.items() if k == args.pairs or k.startswith("cross")}
    for kind, rows in res.items():
        print(f"## {kind}")
        print("\n".join(cross_table(rows) if kind.startswith("cross") else table(rows)))
    if args.markdown:
        sys.path.insert(0, str(HERE))
        from docsection import write_section

        write_section(args.markdown, "exposure", markdown(res, args))


if __name__ == "__main__":
    main()
