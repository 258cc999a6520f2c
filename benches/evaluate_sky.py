"""Evaluate sky / not-sky classification on real images (tables shaped like
the paper's Tables 3-7).

Data (``../shared/data/sky/``, read in place; only aggregate figures are
written):

* ``fisheye_gnss``: 45 upward fisheye frames of one walk, scored inside
  ``roi_mask.png``. Cross-validation over 5 **contiguous blocks** of frames
  (consecutive frames are near-copies, so random splits would leak).
* ``ade20k_nky``: ordinary photos, learned on ``train`` (100 images, 63
  without sky) and scored on ``val`` (100), whole image.

Every score is pixel-level with sky positive, the mean over test images of
recall, precision, F1, accuracy and MCC (``chromaseg.metrics``); "oracle" is
the score of the segmentation's regions labelled by their majority, the
ceiling of any region classifier on that segmentation.

Tables:

* ``couples``: simplification couples (invariant with / without the ET):
  regions per frame, oracle, and MSRC with the RGB histogram (Table 3).
* ``descriptors``: every one of the 63 descriptors with MSRC (Tables 4-6).
* ``classifiers``: MSRC and KNN over K = 1..10, the pixel refinement, and
  the baselines computed here: a pixel KNN on RGB (scikit-learn), Otsu on a
  blueness channel (scikit-image), MSRC on dpm-srm grey regions (Table 7).
* ``context``: the context stages and finer segmentations tried for issue 17
  (region-graph mean field, radial and out-of-sample refinements).
* ``ade``: the default configuration and the baselines on ADE20K.

Usage::

    python benches/evaluate_sky.py [--data ../shared/data/sky]
        [--tables couples,descriptors,classifiers,context,ade] [--descriptors a,b,...]
        [--markdown docs/evaluation.md]
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import chromaseg
from chromaseg import io, metrics, regions, sky

HERE = Path(__file__).resolve().parent
DEFAULT_DATA = HERE.parent.parent / "shared" / "data" / "sky"
sys.path.insert(0, str(HERE))
from docsection import write_section  # noqa: E402

FOLDS = 5
KS = list(range(1, 11))


def load_fisheye(root: Path) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray]:
    rows = list(csv.DictReader(open(root / "manifest.csv")))
    roi = io.imread(root / "roi_mask.png", mode="gray") > 127
    imgs = [io.imread(root / r["image"]) for r in rows]
    masks = [io.imread(root / r["mask"], mode="gray") > 127 for r in rows]
    return imgs, masks, roi


def load_ade(root: Path) -> dict[str, tuple[list[np.ndarray], list[np.ndarray]]]:
    out: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] = {"train": ([], []), "val": ([], [])}
    for r in csv.DictReader(open(root / "manifest.csv")):
        out[r["split"]][0].append(io.imread(root / r["image"]))
        out[r["split"]][1].append(io.imread(root / r["mask"], mode="gray") > 127)
    return out


def row(name: str, s: metrics.SegmentationScores, *extra: Any) -> list[Any]:
    return [name, *extra, 100 * s.recall, 100 * s.precision, 100 * s.f1, 100 * s.accuracy, s.mcc]


def table(header: list[str], rows: list[list[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        cells = []
        for h, v in zip(header, r):
            if isinstance(v, float):
                cells.append(f"{v:.3f}" if h.endswith("MCC") else f"{v:.2f}")
            else:
                cells.append(str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


SCORE_COLS = ["recall %", "precision %", "F1 %", "accuracy %", "MCC"]


def seg_stats(imgs: list[np.ndarray], masks: list[np.ndarray], roi: Any, **kw: Any) -> tuple[float, Any, float]:
    labs, t = [], []
    for img in imgs:
        t0 = time.perf_counter()
        labs.append(sky.segment(img, roi=roi, **kw).labels)
        t.append(time.perf_counter() - t0)
    n = float(np.mean([lab.max() + 1 for lab in labs]))
    return n, metrics.oracle_scores(labs, masks, roi), 1000 * float(np.median(t))


# ------------------------------------------------------------------ baselines


def pixel_knn(train: list[tuple[np.ndarray, np.ndarray, Any]], test: list[tuple[np.ndarray, Any]],
              k: int = 5, n_train: int = 60000, seed: int = 0) -> list[np.ndarray]:
    """scikit-learn KNN on RGB pixels (a random sample of training pixels);
    test pixels are classified once per distinct colour."""
    from sklearn.neighbors import KNeighborsClassifier

    rng = np.random.default_rng(seed)
    xs, ys = [], []
    for img, m, r in train:
        sel = np.ones(m.shape, bool) if r is None else r
        x, y = img[sel], m[sel]
        idx = rng.choice(x.shape[0], size=min(x.shape[0], n_train // len(train) + 1), replace=False)
        xs.append(x[idx])
        ys.append(y[idx])
    clf = KNeighborsClassifier(n_neighbors=k).fit(np.concatenate(xs), np.concatenate(ys))
    out = []
    for img, r in test:
        code = (img[..., 0].astype(np.int64) << 16) | (img[..., 1].astype(np.int64) << 8) | img[..., 2]
        uniq, inv = np.unique(code.ravel(), return_inverse=True)
        rgb = np.stack([(uniq >> 16) & 255, (uniq >> 8) & 255, uniq & 255], 1)
        pred = clf.predict(rgb)[inv].reshape(code.shape).astype(bool)
        out.append(pred if r is None else pred & r)
    return out


def otsu_blueness(img: np.ndarray, roi: Any) -> np.ndarray:
    """Otsu (scikit-image) on the blue chromaticity B / (R + G + B) plus
    brightness: b = (B + 1) / (R + G + B + 3) * (R + G + B) / 765, inside the ROI."""
    from skimage.filters import threshold_otsu

    f = img.astype(np.float64)
    s = f.sum(axis=2)
    b = (f[..., 2] + 1) / (s + 3) * (s / 765.0)
    sel = np.ones(s.shape, bool) if roi is None else roi
    t = threshold_otsu(b[sel])
    return (b > t) & sel


def dpm_labels(img: np.ndarray, q: float = 25.0) -> np.ndarray:
    """dpm-srm (Fiji semantics) on the grey image; its result is the region
    means, so regions are the connected components of equal means."""
    import dpm_srm
    from skimage.measure import label

    grey = np.rint(img.astype(np.float64) @ np.array([0.299, 0.587, 0.114])).astype(np.uint8)
    s = dpm_srm.SRM2D_u8(np.ascontiguousarray(grey), float(q))
    s.segment()
    means = np.asarray(s.get_result()).astype(np.int64)
    lab: np.ndarray = label(means, connectivity=1, background=-1) - 1
    return lab.astype(np.uint32)


def msrc_on_labels(frames: list[tuple[np.ndarray, np.ndarray, Any, np.ndarray]], folds: list[np.ndarray],
                   k: int = 5, descriptor: str = "rgb") -> list[np.ndarray]:
    """MSRC over given segmentations (block cross-validation)."""
    descs = [sky.region_descriptors(img, lab, descriptor, roi=r) for img, _, r, lab in frames]
    targets = [sky.region_targets(lab, m, r) for _, m, r, lab in frames]
    preds: list[np.ndarray] = [np.zeros(0)] * len(frames)
    for test in folds:
        held = set(test.tolist())
        H = np.concatenate([d.hist[t[1]] for i, (d, t) in enumerate(zip(descs, targets)) if i not in held])
        y = np.concatenate([t[0][t[1]] for i, t in enumerate(targets) if i not in held])
        for i in test:
            d = descs[i]
            s, _ = sky.msrc(sky.bhattacharyya(d.hist, H[y]), sky.bhattacharyya(d.hist, H[~y]), k)
            s &= d.counts > 0
            m = s[frames[i][3]]
            if frames[i][2] is not None:
                m &= frames[i][2]
            preds[i] = m
    return preds


# --------------------------------------------------------------------- tables


def couples_table(imgs: list[np.ndarray], masks: list[np.ndarray], roi: np.ndarray) -> str:
    rows = []
    configs: list[tuple[str, dict[str, Any]]] = []
    for inv in ["rgb", "affine", "greyworld", "maxrgb", "o1o2", "chromaticity", "rgb_rank", "redcoord"]:
        for et in (None, "exponential"):
            configs.append((inv + (" + ET" if et else ""), {"invariant": None if inv == "rgb" else inv, "transform": et}))
    for win in (31, 101):  # the local affine normalisation of El Merabet's group (sheet finding 6)
        configs.append((f"affine, {win}×{win} window, + ET", {"invariant": "affine", "transform": "exponential",
                                                               "window": win}))
    for name, kw in configs:
        n, orc, ms = seg_stats(imgs, masks, roi, **kw)
        clf = sky.SkyClassifier.paper("rgb", **kw)
        head = [name, f"{n:.0f}", f"{100 * orc.accuracy:.2f} / {orc.mcc:.3f}", f"{ms:.0f}"]
        try:
            s = clf.cross_validate(imgs, masks, roi, k_values=[5], folds=FOLDS)[5]
        except chromaseg.DatabaseError as e:  # e.g. no pure sky region left to learn from
            why = "no region pure enough to learn from" if "empty" in str(e) else str(e).split("(")[0].strip()
            rows.append(head + ["–"] * 4 + [f"fails: {why}"])
            print(rows[-1], flush=True)
            continue
        rows.append(row(name, s, *head[1:]))
        print(rows[-1], flush=True)
    note = ("\n\nThe ET maps each channel's [min, max] onto its output range, so an invariant that is a "
            "per-channel affine map of RGB over the whole image (affine normalisation with `window=None`, "
            "greyworld, MaxRGB) gives exactly the RGB + ET partition: those rows are equal by construction. "
            "With a local window, the z-scores flatten every neighbourhood alike and SRM at Q = 32 merges sky "
            "with buildings.")
    return table(["couple", "regions / frame", "oracle acc % / MCC", "segment ms", *SCORE_COLS], rows) + note


DEFAULT_SEG = {"q": 128.0, "scale": 2, "min_size": 20}


def cv_both(clf: sky.SkyClassifier, imgs: list[np.ndarray], masks: list[np.ndarray], roi: np.ndarray,
            k: int = 5) -> tuple[metrics.SegmentationScores, metrics.SegmentationScores]:
    """Block cross-validation scoring the region classes (MSRC alone) and the
    refined masks in one pass (each image segmented and described once)."""
    frames = [clf._frame(img, m, roi) for img, m in zip(imgs, masks)]
    plain: list[np.ndarray] = [np.zeros(0)] * len(imgs)
    refined: list[np.ndarray] = [np.zeros(0)] * len(imgs)
    for test in sky.block_folds(len(imgs), FOLDS):
        held = set(test.tolist())
        clf._learn(f for i, f in enumerate(frames) if i not in held)
        for i in test:
            f = frames[i]
            valid = f.desc.counts > 0
            cls = np.zeros(f.desc.n_regions, bool)
            cls[valid] = clf._classify(f.desc.hist[valid], k)[0]
            rp = sky.RegionPrediction(f.labels, cls, np.zeros((cls.size, 2)), f.desc.counts, roi)
            plain[i] = rp.mask
            refined[i] = clf._finish(f.rgb, rp)
    return metrics.segmentation_scores(plain, masks, roi), metrics.segmentation_scores(refined, masks, roi)


_DATA: dict[str, Any] = {}


def _descriptor_job(name: str) -> tuple[str, Any, Any, float, int]:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    if "imgs" not in _DATA:
        chromaseg.set_num_threads(1)
        _DATA["imgs"], _DATA["masks"], _DATA["roi"] = load_fisheye(Path(_DATA_ROOT[0]) / "fisheye_gnss")
    t0 = time.perf_counter()
    clf = sky.SkyClassifier(name)
    plain, refined = cv_both(clf, _DATA["imgs"], _DATA["masks"], _DATA["roi"])
    return name, plain, refined, time.perf_counter() - t0, clf.database.n_bins


_DATA_ROOT: list[str] = []


def descriptors_table(root: Path, names: list[str], jobs: int) -> str:
    from concurrent.futures import ProcessPoolExecutor

    _DATA_ROOT[:] = [str(root)]
    rows = []
    with ProcessPoolExecutor(max_workers=jobs) as ex:
        for name, plain, refined, dt, bins in ex.map(_descriptor_job, names):
            r = [name, sky.descriptor_info(name).kind, bins, 100 * plain.accuracy, plain.mcc,
                 100 * refined.recall, 100 * refined.precision, 100 * refined.f1, 100 * refined.accuracy, refined.mcc]
            rows.append(r)
            print(r, f"{dt:.0f} s", flush=True)
    rows.sort(key=lambda r: -r[-1])
    by_plain = max(rows, key=lambda r: r[4])
    best = (f"Best descriptor: **{rows[0][0]}** (refined accuracy {rows[0][8]:.2f} %, MCC {rows[0][9]:.3f}); "
            f"by the region classes alone: **{by_plain[0]}** (accuracy {by_plain[3]:.2f} %, MCC {by_plain[4]:.3f}).\n\n")
    return best + table(["descriptor", "kind", "bins", "MSRC accuracy %", "MSRC MCC", "refined recall %",
                  "refined precision %", "refined F1 %", "refined accuracy %", "refined MCC"], rows)


def classifiers_table(imgs: list[np.ndarray], masks: list[np.ndarray], roi: np.ndarray) -> str:
    rows = []
    folds = sky.block_folds(len(imgs), FOLDS)
    configs = [
        ("paper configuration (Q = 32, full scale, MSRC)", sky.SkyClassifier.paper()),
        ("default segmentation, MSRC", sky.SkyClassifier(refine=False)),
        ("default segmentation, KNN", sky.SkyClassifier(classifier="knn", refine=False)),
        ("default segmentation, KNN + refine", sky.SkyClassifier(classifier="knn")),
        ("chromaseg default (MSRC + refine)", sky.SkyClassifier()),
    ]
    for label, clf in configs:
        res = clf.cross_validate(imgs, masks, roi, k_values=KS, folds=FOLDS)
        best = max(res, key=lambda k: (res[k].mcc, -k))
        for k in sorted({1, 5, best}):
            rows.append(row(f"{label}, K = {k}" + (" (best)" if k == best else ""), res[k]))
        print(rows[-1], flush=True)
        print(f"{label} MCC by K: " + ", ".join(f"{k}: {res[k].mcc:.3f}" for k in KS), flush=True)
    # Baselines.
    preds: list[np.ndarray] = [np.zeros(0)] * len(imgs)
    for test in folds:
        held = set(test.tolist())
        train = [(imgs[i], masks[i], roi) for i in range(len(imgs)) if i not in held]
        for i, p in zip(test, pixel_knn(train, [(imgs[i], roi) for i in test])):
            preds[i] = p
    rows.append(row("baseline: pixel KNN on RGB (K = 5, scikit-learn)", metrics.segmentation_scores(preds, masks, roi)))
    otsu = [otsu_blueness(img, roi) for img in imgs]
    rows.append(row("baseline: Otsu on blueness (scikit-image)", metrics.segmentation_scores(otsu, masks, roi)))
    frames = [(img, m, roi, dpm_labels(img)) for img, m in zip(imgs, masks)]
    p = msrc_on_labels(frames, folds)
    rows.append(row("baseline: MSRC (K = 5, RGB) on dpm-srm grey regions", metrics.segmentation_scores(p, masks, roi)))
    orc = metrics.oracle_scores([f[3] for f in frames], masks, roi)
    rows.append(row("oracle of the dpm-srm grey regions", orc))
    n, orc2, _ = seg_stats(imgs, masks, roi)
    rows.append(row(f"oracle of the paper's segmentation (affine + ET, Q = 32; {n:.0f} regions)", orc2))
    n, orc3, _ = seg_stats(imgs, masks, roi, **DEFAULT_SEG)
    rows.append(row(f"oracle of the default segmentation (Q = 128 at half scale, merged < 20; {n:.0f} regions)", orc3))
    return table(["method", *SCORE_COLS], rows)


# ------------------------------------------------------- context experiments


def _oos_margins(clf: sky.SkyClassifier, frames: list[Any], train: list[int], test: list[int]) -> dict[int, np.ndarray]:
    """MSRC margins (score_sky - score_other) of the ``test`` frames' regions
    against a database learned from the ``train`` frames (invalid regions -1)."""
    clf._learn(frames[i] for i in train)
    out = {}
    for i in test:
        f = frames[i]
        valid = f.desc.counts > 0
        m = np.full(f.desc.n_regions, -1.0)
        if valid.any():
            _, sc = clf._classify(f.desc.hist[valid])
            m[valid] = sc[:, 0] - sc[:, 1]
        out[i] = m
    return out


def _smooth(f: Any, graph: Any, margin: np.ndarray, lam: float, tau: float, sim_power: float,
            iters: int = 5) -> np.ndarray:
    """Region-graph context: each region's margin plus lam·tau times the
    border-weighted mean of its neighbours' tanh(margin / tau), the border
    lengths weighted by the Bhattacharyya coefficient of the two regions'
    histograms to the power ``sim_power`` (a mean-field pass of a
    similarity-weighted Potts model); ``iters`` synchronous updates."""
    e = graph.edges.astype(np.int64)
    w = graph.edge_length.astype(np.float64)
    n = margin.size
    if sim_power:
        h = f.desc.hist
        w = w * np.einsum("ij,ij->i", h[e[:, 0]], h[e[:, 1]]) ** sim_power
    per = np.maximum(np.bincount(e[:, 0], w, n) + np.bincount(e[:, 1], w, n), 1e-12)
    valid = f.desc.counts > 0
    cur = margin.copy()
    for _ in range(iters):
        v = np.tanh(cur / tau) * valid
        cur = margin + lam * tau * (np.bincount(e[:, 0], w * v[e[:, 1]], n) + np.bincount(e[:, 1], w * v[e[:, 0]], n)) / per
    out: np.ndarray = (cur >= 0) & valid
    return out


def _colour_index(rgb: np.ndarray, levels: int = 64) -> np.ndarray:
    q = (rgb >> (8 - int(np.log2(levels)))).astype(np.int64)
    out: np.ndarray = (q[..., 0] * levels + q[..., 1]) * levels + q[..., 2]
    return out


def _cell_table(frames: list[Any], train: list[int], cells: dict[int, np.ndarray], n_cells: int, sky_cells: np.ndarray,
                roi: np.ndarray, levels: int = 64) -> np.ndarray:
    """A refinement table P(sky | colour, cell) > 0.5 learned from the training
    pixels (cells: one per pixel), with the default's prior of weight 2 on
    the cell's region class (``sky_cells``)."""
    b = levels**3
    cnt = np.zeros((n_cells, 2, b))
    for i in train:
        f = frames[i]
        idx = cells[i][roi] * b + _colour_index(f.rgb, levels)[roi]
        cnt[:, 1] += np.bincount(idx, weights=f.truth[roi], minlength=n_cells * b).reshape(n_cells, b)
        cnt[:, 0] += np.bincount(idx, minlength=n_cells * b).reshape(n_cells, b)
    prior = np.where(sky_cells, 2.0, 0.0)[:, None]
    out: np.ndarray = (cnt[:, 1] + prior) / (cnt[:, 0] + 2.0) > 0.5
    return out


def context_table(imgs: list[np.ndarray], masks: list[np.ndarray], roi: np.ndarray) -> str:
    """Context stages tried for issue 17 (block CV, the default pipeline otherwise)."""
    rows = []
    n_img = len(imgs)
    folds = [t.tolist() for t in sky.block_folds(n_img, FOLDS)]
    yy, xx = np.nonzero(roi)
    cy, cx = yy.mean(), xx.mean()
    rr = np.hypot(*np.mgrid[: roi.shape[0], : roi.shape[1]] - np.array([cy, cx])[:, None, None])
    rad = rr / rr[roi].max()
    for q in (128.0, 512.0, 2048.0):
        clf = sky.SkyClassifier(q=q)
        frames = [clf._frame(img, m, roi) for img, m in zip(imgs, masks)]
        graphs = [regions.region_graph(f.labels, n_regions=f.desc.n_regions) for f in frames]
        n_reg = float(np.mean([f.desc.n_regions for f in frames]))
        oracle = metrics.oracle_scores([f.labels for f in frames], masks, roi)
        rows.append(row(f"oracle of the segmentation, Q = {q:g} ({n_reg:.0f} regions / frame)", oracle))
        preds: dict[str, list[np.ndarray]] = {}
        for test in folds:
            train = [i for i in range(n_img) if i not in set(test)]
            marg = _oos_margins(clf, frames, train, test)
            for i in test:
                f = frames[i]
                valid = f.desc.counts > 0
                variants = {"MSRC + refine (the default rule)": (marg[i] >= 0) & valid,
                            "MSRC, region-graph context (lambda 1, tau 0.01, BC^2 edges) + refine":
                            _smooth(f, graphs[i], marg[i], 1.0, 0.01, 2.0),
                            "MSRC, region-graph context (lambda 2, tau 0.03, BC^2 edges) + refine":
                            _smooth(f, graphs[i], marg[i], 2.0, 0.03, 2.0)}
                for name, cls in variants.items():
                    rp = sky.RegionPrediction(f.labels, cls, np.zeros((cls.size, 2)), f.desc.counts, roi)
                    preds.setdefault(name, []).append(clf._finish(f.rgb, rp))
            if q == 128.0:
                # Refinement conditioned on 3 radial rings of the lens as well as the region class.
                rings = np.minimum((rad * 3).astype(np.int64), 2)
                cells = {i: frames[i].sky[frames[i].labels].astype(np.int64) * 3 + rings for i in train}
                tab = _cell_table(frames, train, cells, 6, np.array([False] * 3 + [True] * 3), roi)
                for i in test:
                    f = frames[i]
                    cell = ((marg[i] >= 0) & (f.desc.counts > 0))[f.labels].astype(np.int64) * 3 + rings
                    preds.setdefault("MSRC + refinement by colour, region class and 3 radial rings", []).append(
                        tab[cell, _colour_index(f.rgb)] & roi)
                # Refinement learned with out-of-sample region classes (inner 4-block CV) instead of the
                # training majority labels.
                oos: dict[int, np.ndarray] = {}
                for inner in sky.block_folds(len(train), 4):
                    ids = [train[j] for j in inner]
                    oos.update(_oos_margins(clf, frames, [i for i in train if i not in set(ids)], ids))
                cells = {i: (oos[i] >= 0)[frames[i].labels].astype(np.int64) for i in train}
                tab = _cell_table(frames, train, cells, 2, np.array([False, True]), roi)
                clf._learn(frames[i] for i in train)
                for i in test:
                    f = frames[i]
                    cell = ((marg[i] >= 0) & (f.desc.counts > 0))[f.labels].astype(np.int64)
                    preds.setdefault("MSRC + refinement learned on out-of-sample region classes", []).append(
                        tab[cell, _colour_index(f.rgb)] & roi)
        for name, p in preds.items():
            rows.append(row(f"Q = {q:g}: {name}", metrics.segmentation_scores(p, masks, roi)))
            print(rows[-1], flush=True)
    return table(["configuration", *SCORE_COLS], rows)


def ade_table(data: dict[str, tuple[list[np.ndarray], list[np.ndarray]]]) -> str:
    tr_i, tr_m = data["train"]
    va_i, va_m = data["val"]
    rows = []
    for refine in (False, True):
        clf = sky.SkyClassifier(refine=refine).fit(tr_i, tr_m)  # ordinary photos: no lens ROI
        preds = [clf.predict(img) for img in va_i]
        rows.append(row(f"chromaseg MSRC (RGB, K = 5){' + refine' if refine else ''}",
                        metrics.segmentation_scores(preds, va_m)))
        print(rows[-1], flush=True)
    p = pixel_knn([(i, m, None) for i, m in zip(tr_i, tr_m)], [(i, None) for i in va_i])
    rows.append(row("baseline: pixel KNN on RGB", metrics.segmentation_scores(p, va_m)))
    rows.append(row("baseline: Otsu on blueness", metrics.segmentation_scores([otsu_blueness(i, None) for i in va_i], va_m)))
    labs = [sky.segment(i, **DEFAULT_SEG).labels for i in va_i]
    rows.append(row("oracle of chromaseg's segmentation", metrics.oracle_scores(labs, va_m)))
    return table(["method (train 100 → val 100)", *SCORE_COLS], rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=str(DEFAULT_DATA))
    ap.add_argument("--tables", default="couples,descriptors,classifiers,context,ade")
    ap.add_argument("--descriptors", default=",".join(sky.DESCRIPTORS))
    ap.add_argument("--markdown", default=str(HERE.parent / "docs" / "evaluation.md"))
    ap.add_argument("--jobs", type=int, default=2, help="worker processes for the descriptor table")
    args = ap.parse_args()
    root = Path(args.data)
    tables = args.tables.split(",")
    imgs, masks, roi = load_fisheye(root / "fisheye_gnss")
    head = (
        "## Sky / not-sky classification (El Merabet et al.)\n\n"
        "Generated by `python benches/evaluate_sky.py` (each table: `--tables NAME`) "
        f"with chromaseg {chromaseg.__version__} on {platform.machine()}. Data: `fisheye_gnss` "
        "(huahaohuahao/high-quality-fisheye-sky-image-dataset, 45 frames 926×926, research use only) "
        "inside its lens ROI, and `ade20k_nky` (nkyadati/sky-segmentation, ADE20K images; "
        "non-commercial research use). Scores are pixel-level, sky positive, mean over test images; "
        "MCC in [-1, 1]. Oracle = every region labelled by its majority (the ceiling of a region "
        "classifier on that segmentation).\n\n"
        "Configurations: *paper* = `SkyClassifier.paper()` (affine + ET, SRM Q = 32 at full resolution, "
        "RGB 16³ histograms, MSRC K = 5, learning regions of 20+ pixels of purity 0.9); *chromaseg "
        "default* = `SkyClassifier()` (the same simplification at full resolution, SRM Q = 128 on its "
        "half-resolution pyramid level with regions under 20 pixels merged, learning regions of 300+ "
        "pixels, MSRC K = 5, then the learned pixel refinement P(sky | colour 64³, region class)).\n"
    )
    write_section(args.markdown, "sky", head)
    builders = {
        "classifiers": lambda: "### Classifiers and baselines (fisheye_gnss, 5 contiguous blocks; cf. Table 7)\n\n"
        "RGB histogram 16³; the default segmentation is affine + ET, SRM Q = 128 on the half-resolution "
        "image with regions under 20 pixels merged.\n\n" + classifiers_table(imgs, masks, roi),
        "couples": lambda: "### Simplification couples (fisheye_gnss; cf. Table 3)\n\nMSRC, RGB histogram, K = 5.\n\n"
        + couples_table(imgs, masks, roi),
        "descriptors": lambda: "### Descriptors (fisheye_gnss, 5 contiguous blocks; cf. Tables 4-6)\n\n"
        "Default segmentation, MSRC with K = 5; \"MSRC\" scores the region classes alone, \"refined\" "
        "after the pixel refinement (the default classifier). Sorted by refined MCC.\n\n"
        + descriptors_table(root, [n for n in args.descriptors.split(",") if n], args.jobs),
        "ade": lambda: "### ADE20K sky (ade20k_nky, for information: perspective photos)\n\n"
        + ade_table(load_ade(root / "ade20k_nky")),
        "context": lambda: "### Context stages and finer segmentations (fisheye_gnss, 5 contiguous blocks; issue 17)\n\n"
        "Tried for the target accuracy >= 96.5 % / MCC >= 0.92; none is the default (a gain under 0.002 of "
        "accuracy in block CV does not justify a new model format). Every row uses the default pipeline "
        "(affine + ET, SRM at half scale, regions < 20 px merged, RGB 16³, MSRC K = 5) with the Q given, and "
        "the default 64³ pixel refinement unless the row replaces it. The region-graph context is a mean-field "
        "pass over the adjacency graph (`regions.region_graph`): margin' = margin + lambda tau · "
        "(border- and similarity-weighted mean of the neighbours' tanh(margin / tau)), 5 updates.\n\n"
        + context_table(imgs, masks, roi),
    }
    for name in tables:
        if name not in builders:
            raise SystemExit(f"unknown table {name!r}; expected {', '.join(builders)}")
        t0 = time.perf_counter()
        text = builders[name]()
        text += f"\n\n(`--tables {name}`, {time.perf_counter() - t0:.0f} s)\n"
        print(text, flush=True)
        write_section(args.markdown, f"sky-{name}", text)


if __name__ == "__main__":
    main()
