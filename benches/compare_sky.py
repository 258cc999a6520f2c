"""Time sky classification of one fisheye frame end to end, against the same
pipeline composed from peers, in one process.

chromaseg: ``SkyClassifier.predict`` (affine invariant + ET, SRM, the region
histograms, MSRC) and each of its stages. Peers: dpm-srm (grey SRM, Fiji
semantics) with scikit-image's ``label`` to turn its mean image into
regions, numpy ``bincount`` joint RGB histograms, and the numpy matrix
product + ``partition`` for MSRC. Both classify against the same learning
database (at least 2 000 regions, learned from the other frames).

Frames: ``../shared/data/sky/fisheye_gnss`` (926×926, read in place) when
present, else synthetic frames of the same size. Writes the "sky" section
of ``docs/benchmarks.md`` (``ONLY=sky bash benches/make_benchmarks_doc.sh``).

Usage::

    python benches/compare_sky.py [--repeats 15] [--markdown docs/benchmarks.md]
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

import chromaseg
from chromaseg import io, pyramid, regions, sky

HERE = Path(__file__).resolve().parent
DATA = HERE.parent.parent / "shared" / "data" / "sky" / "fisheye_gnss"
sys.path.insert(0, str(HERE))
from docsection import write_section  # noqa: E402


def median_ms(f: Callable[[], Any], repeats: int) -> float:
    f()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return 1000 * float(np.median(ts))


def frames() -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray | None, str]:
    if DATA.is_dir():
        rows = list(csv.DictReader(open(DATA / "manifest.csv")))
        roi = io.imread(DATA / "roi_mask.png", mode="gray") > 127
        imgs = [io.imread(DATA / r["image"]) for r in rows]
        masks = [io.imread(DATA / r["mask"], mode="gray") > 127 for r in rows]
        return imgs, masks, roi, "fisheye_gnss frames (926×926)"
    rng = np.random.default_rng(0)
    imgs, masks = [], []
    yy, xx = np.mgrid[:926, :926]
    roi = (yy - 462.5) ** 2 + (xx - 462.5) ** 2 <= 460**2
    for _ in range(12):
        img = np.empty((926, 926, 3), np.float64)
        cut = 463 + int(rng.integers(-80, 80))
        img[:cut] = (95, 150, 225)
        img[cut:] = (70, 60, 55)
        img += rng.normal(0, 6, img.shape)
        img[~roi] = 255
        imgs.append(np.clip(img, 0, 255).astype(np.uint8))
        masks.append((yy < cut) & roi)
    return imgs, masks, roi, "synthetic frames (926×926)"


# -------------------------------------------------------------- peer pipeline


def peer_labels(img: np.ndarray) -> np.ndarray:
    import dpm_srm
    from skimage.measure import label

    grey = np.rint(img.astype(np.float64) @ np.array([0.299, 0.587, 0.114])).astype(np.uint8)
    s = dpm_srm.SRM2D_u8(np.ascontiguousarray(grey), 25.0)
    s.segment()
    lab: np.ndarray = label(np.asarray(s.get_result()).astype(np.int64), connectivity=1, background=-1) - 1
    return lab


def peer_hist(img: np.ndarray, labels: np.ndarray, roi: np.ndarray | None, levels: int = 16) -> np.ndarray:
    q = (img.astype(np.int64) * levels) // 256
    b = (q[..., 0] * levels + q[..., 1]) * levels + q[..., 2]
    sel = np.ones(labels.shape, bool) if roi is None else roi
    n = int(labels.max()) + 1
    h = np.bincount(labels[sel].astype(np.int64) * levels**3 + b[sel], minlength=n * levels**3).reshape(n, -1)
    tot = h.sum(axis=1, keepdims=True)
    out: np.ndarray = np.sqrt(h / np.maximum(tot, 1)).astype(np.float32)
    return out


def peer_msrc(h: np.ndarray, db_sky: np.ndarray, db_other: np.ndarray, k: int = 5) -> np.ndarray:
    s1 = h @ db_sky.T
    s0 = h @ db_other.T
    a = np.partition(s1, s1.shape[1] - k, axis=1)[:, -k:].mean(1)
    b = np.partition(s0, s0.shape[1] - k, axis=1)[:, -k:].mean(1)
    out: np.ndarray = a >= b
    return out


def peer_pipeline(img: np.ndarray, roi: np.ndarray | None, db_sky: np.ndarray, db_other: np.ndarray) -> np.ndarray:
    lab = peer_labels(img)
    mask: np.ndarray = peer_msrc(peer_hist(img, lab, roi), db_sky, db_other)[lab]
    return mask if roi is None else mask & roi


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--markdown", default=str(HERE.parent / "docs" / "benchmarks.md"))
    args = ap.parse_args()
    imgs, masks, roi, what = frames()
    test, train = imgs[-3:], (imgs[:-3], masks[:-3])
    t0 = time.perf_counter()
    clf = sky.SkyClassifier().fit(*train, roi)
    fit_s = time.perf_counter() - t0
    db = clf.database
    # The peer classifies against the same database size, built from its own regions.
    pdb_h, pdb_y = [], []
    for img, m in zip(*train):
        lab = peer_labels(img)
        h = peer_hist(img, lab, roi)
        skyl, keep, _ = sky.region_targets(lab.astype(np.uint32), m, roi, min_pixels=clf.min_region)
        pdb_h.append(h[keep])
        pdb_y.append(skyl[keep])
    ph, py = np.concatenate(pdb_h), np.concatenate(pdb_y)
    p_sky, p_other = ph[py], ph[~py]
    rows: list[tuple[str, float, float | None]] = []
    per: dict[str, list[float]] = {}
    paper = sky.SkyClassifier.paper().fit(*train, roi)
    from chromaseg import _core

    r8 = np.ascontiguousarray(roi) if roi is not None else None
    for img in test:
        h, w = img.shape[:2]
        levels = _core.sky_front_end(img, r8, "affine", None, True, 2)
        small, _ = _core.srm(levels, clf.q, 256, "paper", 1.0, False, "fiji", int(clf.min_size), "sorted")
        lab = _core.sky_upsample_labels(small, 2, h, w)
        d = sky.region_descriptors(img, lab, roi=roi)
        valid = d.counts > 0
        hist = d.hist[valid]
        cls = np.zeros(d.n_regions, bool)
        cls[valid] = clf._classify(hist)[0]
        rp = sky.RegionPrediction(lab, cls, np.zeros((d.n_regions, 2)), d.counts, roi)
        plab = peer_labels(img)
        phist = peer_hist(img, plab, roi)
        stages = {
            "predict, chromaseg default (whole pipeline)": lambda: clf.predict(img, roi),
            "  front end: affine + ET (one table per channel), pyr_down, quantise": lambda: _core.sky_front_end(
                img, r8, "affine", None, True, 2
            ),
            "  SRM (Q = 128, 463×463, merge < 20 px)": lambda: _core.srm(
                levels, clf.q, 256, "paper", 1.0, False, "fiji", int(clf.min_size), "sorted"
            ),
            "  labels back to full size": lambda: _core.sky_upsample_labels(small, 2, h, w),
            "  region histograms (16³, sqrt)": lambda: sky.region_descriptors(img, lab, roi=roi),
            "  MSRC (native similarity search + top K)": lambda: clf._classify(hist),
            "  pixel refinement (table lookup)": lambda: clf._finish(img, rp),
            "  (for reference) public simplify: invariant + ET as two float images": lambda: sky.simplify(
                img, roi=roi
            ),
            "  (for reference) MSRC as a float32 BLAS product (sky.msrc of sky.bhattacharyya)": lambda: sky.msrc(
                sky.bhattacharyya(hist, db.hist[db.sky]), sky.bhattacharyya(hist, db.hist[~db.sky]), clf.k
            ),
            "predict, the paper's configuration (Q = 32, full size)": lambda: paper.predict(img, roi),
            "peer: whole pipeline": lambda: peer_pipeline(img, roi, p_sky, p_other),
            "peer:  dpm-srm grey + label": lambda: peer_labels(img),
            "peer:  numpy histograms": lambda: peer_hist(img, plab, roi),
            "peer:  numpy MSRC": lambda: peer_msrc(phist, p_sky, p_other),
        }
        for name, f in stages.items():
            per.setdefault(name, []).append(median_ms(f, args.repeats))
    for name, v in per.items():
        rows.append((name, float(np.median(v)), None))
    ours = dict((n, t) for n, t, _ in rows)
    lines = [
        "## Sky classification of a fisheye frame (Python, one process)",
        "",
        f"`python benches/compare_sky.py --repeats {args.repeats}` on {what}, chromaseg "
        f"{chromaseg.__version__}, {platform.machine()}, {chromaseg.get_num_threads()} threads, "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}. Learning database: "
        f"{len(db)} regions ({db.n_sky} sky) learned from {len(train[0])} frames in {fit_s:.1f} s; "
        f"the peer's (same rule, its own regions): {len(ph)} regions. Median over 3 test frames of the median of {args.repeats} runs. "
        "Peer pipeline: dpm-srm grey SRM (Q = 25) + `skimage.measure.label`, numpy `bincount` "
        "histograms, numpy matrix product and `partition`. Target: ≤ 25 ms per frame and ≥ 30× the peer; "
        f"load average while measuring: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (other processes busy).",
        "",
        "| stage | median (ms) |",
        "|---|---|",
    ]
    for name, t, _ in rows:
        lines.append(f"| {name.strip() if not name.startswith('  ') else '… ' + name.strip()} | {t:.1f} |")
    ratio = ours["peer: whole pipeline"] / ours["predict, chromaseg default (whole pipeline)"]
    lines += ["", f"chromaseg's pipeline is {ratio:.2f}× the peer pipeline's speed on the same frames."]

    # The ten texture code images of one RGB frame and their region histograms.
    from chromaseg import texture

    img = test[-1]
    s = sky.simplify(img, roi=roi)
    small = regions.srm(pyramid.pyr_down(s, channel_axis=-1), clf.q, data_range=(0, 255), min_size=clf.min_size,
                        small_regions="sorted").labels
    lab = np.ascontiguousarray(np.repeat(np.repeat(small, 2, axis=0), 2, axis=1)[: img.shape[0], : img.shape[1]])
    lines += ["", "Texture code images of the frame's three RGB channels (`chromaseg.texture`, default "
              "parameters of `sky.TEXTURE_DEFAULTS`) and the descriptor built from them "
              "(`sky.region_descriptors`, codes included), 926×926×3:", "",
              "| texture | code image (ms) | descriptor of all regions (ms) | bins |", "|---|---|---|---|"]
    for name in sky.TEXTURE_DESCRIPTORS:
        params = sky.TEXTURE_DEFAULTS[name]
        fn = getattr(texture, name)
        t_code = median_ms(lambda: fn(img, **params, channel_axis=-1), args.repeats)
        t_desc = median_ms(lambda: sky.region_descriptors(img, lab, name, roi=roi), args.repeats)
        bins = sky.region_descriptors(img, lab, name, roi=roi).hist.shape[1]
        lines.append(f"| {name} | {t_code:.1f} | {t_desc:.1f} | {bins} |")
    text = "\n".join(lines) + "\n"
    print(text)
    write_section(args.markdown, "sky", text)


if __name__ == "__main__":
    main()
