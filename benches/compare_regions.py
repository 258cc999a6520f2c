#!/usr/bin/env python3
"""Time chromaseg's region kernels against dpm-srm, scikit-image and numpy.

Same protocol as benches/compare_peers.py (whose timing code this reuses):
one process, the same images, interleaved rounds, medians, outputs
allocated, the garbage collector off while timing.

Rows (each peer is the nearest equivalent, not always the same result):

* SRM. chromaseg ``srm`` on RGB (Q = 32, the paper's predicate) and on grey
  with Fiji's semantics (Q = 25, ``**FIJI``), against ``dpm_srm.SRM2D_u8``
  (grey only: construct, ``segment()``, ``get_result()``), and scikit-image's
  ``felzenszwalb`` (defaults) and ``slic`` (defaults: 100 segments), two
  other graph / clustering superpixel methods users reach for.
* Region adjacency graph. chromaseg ``region_graph`` (labels only, and with
  RGB means and variances) against ``skimage.measure.regionprops`` asked for
  area, bbox, centroid and mean intensity of every region, against a numpy
  adjacency (``np.unique`` of the label pairs across every horizontal and
  vertical pixel side, with counts), and ``skimage.measure.label`` (one
  connected-component pass over the same label image) for scale.
* Histograms of all regions. chromaseg ``color_histograms`` (16 levels per
  channel: 4096 bins, normalised and square-rooted) against numpy
  ``bincount`` of ``label * 4096 + bin`` with the same normalisation; and
  ``code_histograms`` of a 3-channel 8-bit code image (256 bins per
  channel) against three ``bincount`` calls.

The label image is chromaseg's SRM of the image (RGB, Q = 32).

Usage:
    . .venv/bin/activate
    python benches/compare_regions.py                      # 640x480 and 1920x1080
    python benches/compare_regions.py --repeats 5 --sizes 640x480
    python benches/compare_regions.py --markdown /tmp/regions.md
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import compare_peers as cp  # noqa: E402

import chromaseg  # noqa: E402
from chromaseg import regions as cr  # noqa: E402


def np_adjacency(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lab = labels.astype(np.int64)
    a = np.concatenate([lab[:, :-1].ravel(), lab[:-1].ravel()])
    b = np.concatenate([lab[:, 1:].ravel(), lab[1:].ravel()])
    m = a != b
    lo, hi = np.minimum(a[m], b[m]), np.maximum(a[m], b[m])
    keys, counts = np.unique(lo * (lab.max() + 1) + hi, return_counts=True)
    return keys, counts


def np_color_hist(labels: np.ndarray, img: np.ndarray) -> np.ndarray:
    q = img >> 4
    joint = (q[..., 0].astype(np.int64) << 8) | (q[..., 1].astype(np.int64) << 4) | q[..., 2]
    r = int(labels.max()) + 1
    h = np.bincount((labels.astype(np.int64) << 12 | joint).ravel(), minlength=r << 12).reshape(r, 4096)
    h = h / np.maximum(h.sum(axis=1, keepdims=True), 1)
    return np.sqrt(h).astype(np.float32)


def np_code_hist(labels: np.ndarray, codes: np.ndarray) -> np.ndarray:
    r = int(labels.max()) + 1
    lab = labels.astype(np.int64).ravel() << 8
    blocks = [np.bincount(lab | codes[..., k].ravel(), minlength=r << 8).reshape(r, 256) for k in range(3)]
    h = np.concatenate(blocks, axis=1).astype(np.float64)
    return (h / np.maximum(h.sum(axis=1, keepdims=True), 1)).astype(np.float32)


def rows_for(img: np.ndarray, args: argparse.Namespace) -> tuple[list[tuple[str, str, float, float | None, str]], int]:
    import cv2
    from skimage.measure import label as sk_label
    from skimage.measure import regionprops
    from skimage.segmentation import felzenszwalb, slic

    grey = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    labels = cr.srm(img, 32).labels
    n_regions = int(labels.max()) + 1
    codes = np.ascontiguousarray(img)
    fns = {
        "cs_srm_rgb": lambda: cr.srm(img, 32),
        "cs_srm_grey": lambda: cr.srm(grey, 25, **cr.FIJI),
        "cs_graph": lambda: cr.region_graph(labels),
        "cs_graph_rgb": lambda: cr.region_graph(labels, img),
        "cs_hist": lambda: cr.color_histograms(labels, img, 16, sqrt=True),
        "cs_codes": lambda: cr.code_histograms(labels, codes, 256),
        "np_adjacency": lambda: np_adjacency(labels),
        "np_hist": lambda: np_color_hist(labels, img),
        "np_codes": lambda: np_code_hist(labels, codes),
        "sk_label": lambda: sk_label(labels, connectivity=1, background=-1),
        "sk_regionprops": lambda: [
            (p.area, p.bbox, p.centroid, p.intensity_mean) for p in regionprops(labels.astype(np.int64) + 1, img)
        ],
    }
    try:
        import dpm_srm

        def dpm() -> np.ndarray:
            s = dpm_srm.SRM2D_u8(grey, 25.0)
            s.segment()
            return s.get_result()

        fns["dpm_srm_grey"] = dpm
    except ImportError:
        pass
    if not args.no_superpixels:
        fns["sk_felzenszwalb"] = lambda: felzenszwalb(img)
        fns["sk_slic"] = lambda: slic(img)
    t = cp.measure(fns, args.repeats, args.warmup, args.min_round_ms / 1e3)
    g = t.get
    rows = [
        ("SRM, RGB, Q = 32 (paper)", "cs_srm_rgb", t["cs_srm_rgb"], g("dpm_srm_grey"), "dpm-srm grey Q = 25"),
        ("SRM, grey, Q = 25 (Fiji semantics)", "cs_srm_grey", t["cs_srm_grey"], g("dpm_srm_grey"), "dpm-srm grey Q = 25"),
        ("SRM, RGB, Q = 32 (paper)", "cs_srm_rgb", t["cs_srm_rgb"], g("sk_felzenszwalb"), "skimage felzenszwalb"),
        ("SRM, RGB, Q = 32 (paper)", "cs_srm_rgb", t["cs_srm_rgb"], g("sk_slic"), "skimage slic"),
        ("region graph, labels only", "cs_graph", t["cs_graph"], t["np_adjacency"], "numpy adjacency (np.unique)"),
        ("region graph, labels only", "cs_graph", t["cs_graph"], t["sk_label"], "skimage label (one CC pass)"),
        ("region graph + RGB mean/var", "cs_graph_rgb", t["cs_graph_rgb"], t["sk_regionprops"], "skimage regionprops"),
        ("colour histograms, 4096 bins, sqrt", "cs_hist", t["cs_hist"], t["np_hist"], "numpy bincount"),
        ("code histograms, 3 × 256 bins", "cs_codes", t["cs_codes"], t["np_codes"], "numpy bincount ×3"),
    ]
    return [r for r in rows if r[3] is not None or "dpm" not in r[4]], n_regions


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=cp.parse_sizes, default=cp.parse_sizes("640x480,1920x1080"))
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--min-round-ms", type=float, default=2.0)
    ap.add_argument("--threads", type=int, default=None, help="chromaseg threads (default: all cores)")
    ap.add_argument("--data", type=Path, default=cp.DEFAULT_DATA)
    ap.add_argument("--photo", default=None, help="use this image instead of the EndoVis frame")
    ap.add_argument("--no-superpixels", action="store_true", help="skip felzenszwalb and slic (slow)")
    ap.add_argument("--markdown", type=Path, default=None)
    args = ap.parse_args(argv)
    if args.threads is not None:
        chromaseg.set_num_threads(args.threads)
    images, notes = cp.load_images(args.sizes, args.data, args.photo)
    lines = ["## chromaseg region kernels vs dpm-srm, scikit-image and numpy", ""]
    lines += cp.machine_lines(args) + [f"- images: {'; '.join(notes)}", ""]
    lines += ["| operation | size | regions | chromaseg ms | peer | peer ms | peer / chromaseg |", "|---|---|---|---|---|---|---|"]
    for (w, h), img in images.items():
        rows, n_regions = rows_for(img, args)
        for name, _, ours, theirs, peer in rows:
            lines.append(
                f"| {name} | {w}x{h} | {n_regions} | {cp.fmt_ms(ours)} | {peer} | {cp.fmt_ms(theirs)} | "
                f"{cp.fmt_ratio(theirs, ours)} |"
            )
    text = "\n".join(lines) + "\n"
    print(text)
    if args.markdown is not None:
        args.markdown.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
