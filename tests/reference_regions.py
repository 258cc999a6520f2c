"""Slow, obviously-correct oracles for chromaseg's region code (SRM, region graph, histograms).

These functions are transcribed straight from the algorithm sheet
(../shared/specs/algorithms.md, section A: Statistical Region Merging, A.1-A.6) and from the
test brief.  They are test oracles, **not** production code:

* every algorithm is written as plain Python loops over pixels, with Python ints for counts and
  sums and Python floats for means, so that each line can be checked against the spec by eye;
* numpy is used only to read the input arrays and to allocate the output arrays;
* nothing here imports chromaseg, and nothing is vectorised or clever (no bucket sort: the SRM
  pair order is produced by Python's stable ``sorted``);
* a 64 x 64 image takes well under a few seconds; do not use these on real photographs.

Conventions: images are row-major, ``(row, col)``; a 2-D image is treated as one channel
(``C = 1``); a pixel's flat index is ``row * W + col``.

Functions
---------
``srm_slow(image, q=32.0, *, levels=256, log_delta="paper", factor=1.0, strict=False,
           tie_order="fiji", min_size=0, small_pass="nielsen")``  -> int64 (H, W) labels
``srm_slow_means(image, labels)``                                   -> float64 (R, C)
``region_graph_slow(labels, image=None)``                           -> dict
``color_histograms_slow(labels, image, levels=16, mask=None, n_regions=None,
                        normalize=True, sqrt=False)``               -> float64 (R, levels**C)
``code_histograms_slow(labels, codes, n_bins, mask=None, n_regions=None,
                       normalize=True, sqrt=False)``                -> float64 (R, K*n_bins)

Parity settings (spec A.3 / A.6):

* ``factor=0.1, log_delta="reference", strict=True, tie_order="fiji"`` reproduces Fiji's SRM_
  and dpm-srm on 8-bit grey images.  Checked against dpm_srm 0.1.9 on 470 image/Q combinations
  (piecewise-constant + noise, pure noise, coarse 6-level images with many ties): it agreed on
  all of them (90 by comparing partitions directly, the rest by comparing mean images).
  dpm-srm's ``get_result()`` returns region means truncated to the input dtype, not labels,
  and a region whose exact mean is an integer m can come back as m - 1 (dpm-srm keeps running
  double averages that drift just below m): allow that, or compare partitions.
* ``q=32, log_delta="reference", strict=True, tie_order="nielsen", min_size=n // 1000,
  small_pass="nielsen"`` is Nielsen's ``srg.cpp`` as described in spec A.4.

Hand-worked 3 x 3 example (used by the self-checks)
----------------------------------------------------
::

    labels = [[0, 0, 1],         image = [[1, 2, 3],         codes = [[0, 1, 0],
              [0, 2, 1],                  [4, 5, 6],                  [1, 0, 1],
              [2, 2, 1]]                  [7, 8, 9]]                  [0, 1, 0]]

``region_graph_slow(labels, image)``:

* area      = [3, 3, 3]
* bbox      = [[0, 0, 2, 2], [0, 2, 3, 3], [1, 0, 3, 2]]     (min_row, min_col, max_row+1, max_col+1)
* centroid  = [[1/3, 1/3], [1, 2], [5/3, 2/3]]
* edges     = {(0, 1): 1, (0, 2): 3, (1, 2): 2}
  (0|1: (0,1)-(0,2); 0|2: (1,0)-(1,1), (1,0)-(2,0), (0,1)-(1,1); 1|2: (1,1)-(1,2), (2,1)-(2,2))
* border_length = [4, 5, 3]      (sums to 4 * 3 = 12, the image's outline)
* perimeter     = border_length + incident edge lengths = [4+1+3, 5+1+2, 3+3+2] = [8, 8, 8]
* mean = [[7/3], [6], [20/3]],  var = [[14/9], [6], [14/9]]
  (region 0 = {1, 2, 4}: deviations -4/3, -1/3, 5/3 -> (16 + 1 + 25) / 27 = 14/9)

``code_histograms_slow(labels, codes, n_bins=2)`` (normalised rows):
region 0 sees codes {0, 1, 1} -> [1/3, 2/3]; region 1 {0, 1, 0} -> [2/3, 1/3];
region 2 {0, 0, 1} -> [2/3, 1/3].  With ``normalize=False``: [[1, 2], [2, 1], [2, 1]].

``color_histograms_slow(labels, rgb, levels=2)`` with a uint8 two-channel image whose pixel is
``(200, 0)`` where ``image > 5`` and ``(0, 200)`` elsewhere: per-channel bin = v * 2 // 256, so
(0, 200) -> (0, 1) -> joint bin 0*2 + 1 = 1, and (200, 0) -> (1, 0) -> joint bin 2.
Region 0 (values 1, 2, 4) -> counts [0, 3, 0, 0]; region 1 (3, 6, 9) -> [0, 1, 2, 0];
region 2 (5, 7, 8) -> [0, 1, 2, 0]; normalised: divide by 3.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "srm_slow",
    "srm_slow_means",
    "region_graph_slow",
    "color_histograms_slow",
    "code_histograms_slow",
]


# --------------------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------------------

def _as_hwc(image):
    """Return (H, W, C, pixel) where pixel(r, c, ch) gives the value as a Python scalar."""
    arr = np.asarray(image)
    if arr.ndim == 2:
        h, w = arr.shape
        c = 1
        arr3 = arr.reshape(h, w, 1)
    elif arr.ndim == 3:
        h, w, c = arr.shape
        arr3 = arr
    else:
        raise ValueError(f"image must be (H, W) or (H, W, C), got shape {arr.shape}")
    # .tolist() converts every element to a Python int / float exactly.
    nested = arr3.tolist()
    return h, w, c, nested


def _labels_2d(labels):
    lab = np.asarray(labels)
    if lab.ndim != 2:
        raise ValueError(f"labels must be 2-D, got shape {lab.shape}")
    if lab.size and not np.issubdtype(lab.dtype, np.integer):
        raise TypeError(f"labels must be integers, got {lab.dtype}")
    nested = lab.tolist()
    h, w = lab.shape
    for r in range(h):
        for c in range(w):
            if nested[r][c] < 0:
                raise ValueError("labels must be >= 0")
    return h, w, nested


def _n_regions(h, w, lab, n_regions):
    largest = -1
    for r in range(h):
        for c in range(w):
            if lab[r][c] > largest:
                largest = lab[r][c]
    if n_regions is None:
        return largest + 1
    if n_regions < largest + 1:
        raise ValueError(f"n_regions={n_regions} but labels go up to {largest}")
    return int(n_regions)


# --------------------------------------------------------------------------------------
# 1. Statistical Region Merging
# --------------------------------------------------------------------------------------

class _Pair:
    """One 4-connected pixel pair (p, p2) with its sort key."""

    __slots__ = ("p", "p2", "key")

    def __init__(self, p, p2, key):
        self.p = p
        self.p2 = p2
        self.key = key

    def __repr__(self):  # pragma: no cover - debugging aid
        return f"_Pair({self.p}, {self.p2}, key={self.key})"


def _pair_key(pixels, p, p2):
    """max over channels of |I_c(p) - I_c(p2)|."""
    best = 0
    for a, b in zip(pixels[p], pixels[p2]):
        d = abs(a - b)
        if d > best:
            best = d
    return best


def _generate_pairs(h, w, pixels, tie_order):
    """All 4-connected right/down pairs, in the generation order of the chosen implementation."""
    pairs = []
    if tie_order == "fiji":
        # every pixel in raster order: right pair, then down pair
        for r in range(h):
            for c in range(w):
                p = r * w + c
                if c < w - 1:
                    pairs.append(_Pair(p, p + 1, _pair_key(pixels, p, p + 1)))
                if r < h - 1:
                    pairs.append(_Pair(p, p + w, _pair_key(pixels, p, p + w)))
    elif tie_order == "nielsen":
        # interior pixels (r < H-1, c < W-1) in raster order, right then down
        for r in range(h - 1):
            for c in range(w - 1):
                p = r * w + c
                pairs.append(_Pair(p, p + 1, _pair_key(pixels, p, p + 1)))
                pairs.append(_Pair(p, p + w, _pair_key(pixels, p, p + w)))
        # down pairs of the last column, increasing row
        if w >= 1:
            c = w - 1
            for r in range(h - 1):
                p = r * w + c
                pairs.append(_Pair(p, p + w, _pair_key(pixels, p, p + w)))
        # right pairs of the last row, increasing col
        if h >= 1:
            r = h - 1
            for c in range(w - 1):
                p = r * w + c
                pairs.append(_Pair(p, p + 1, _pair_key(pixels, p, p + 1)))
    else:
        raise ValueError(f"tie_order must be 'fiji' or 'nielsen', got {tie_order!r}")
    expected = 2 * w * h - w - h if h * w > 0 else 0
    assert len(pairs) == expected, (len(pairs), expected)
    return pairs


class _UnionFind:
    """Plain union-find over pixel indices with region size and exact per-channel sums."""

    def __init__(self, pixels):
        n = len(pixels)
        self.parent = list(range(n))
        self.size = [1] * n
        self.sums = [list(v) for v in pixels]  # Python ints: exact

    def find(self, x):
        root = x
        while self.parent[root] != root:
            root = self.parent[root]
        # path compression (does not change the partition)
        while self.parent[x] != root:
            nxt = self.parent[x]
            self.parent[x] = root
            x = nxt
        return root

    def union(self, a, b):
        """Unite two distinct roots a and b; return the new root."""
        assert a != b
        assert self.parent[a] == a and self.parent[b] == b
        # keep the smaller pixel index as root (like Fiji); the partition does not depend on it
        if b < a:
            a, b = b, a
        self.parent[b] = a
        self.size[a] += self.size[b]
        self.sums[a] = [sa + sb for sa, sb in zip(self.sums[a], self.sums[b])]
        return a


def srm_slow(image, q=32.0, *, levels=256, log_delta="paper", factor=1.0, strict=False,
             tie_order="fiji", min_size=0, small_pass="nielsen"):
    """Statistical Region Merging, transcribed from spec A.1-A.3.  Returns int64 (H, W) labels.

    Parameters
    ----------
    image : integer array (H, W) or (H, W, C), values in [0, levels - 1].
    q : float > 0, the paper's Q.
    levels : g, the number of grey levels per channel.
    log_delta : "paper" -> ln(6 n^2); "reference" -> 2 ln(6 n) (Fiji, dpm-srm, Nielsen).
    factor : multiplies b^2 (0.1 for Fiji / dpm-srm parity).
    strict : use "<" instead of the paper's "<=".
    tie_order : "fiji" or "nielsen" pair generation order (ties of the stable sort).
    min_size : > 0 enables the small-region pass after the main scan.
    small_pass : "nielsen" (horizontal neighbours, row by row) or "sorted" (sorted pair list).

    Labels are numbered 0, 1, 2, ... in raster order of each region's first pixel.
    """
    arr = np.asarray(image)
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise TypeError(f"srm_slow needs an integer image, got {arr.dtype}")
    q = float(q)
    if not q > 0:
        raise ValueError(f"q must be > 0, got {q}")
    if log_delta not in ("paper", "reference"):
        raise ValueError(f"log_delta must be 'paper' or 'reference', got {log_delta!r}")
    if small_pass not in ("nielsen", "sorted"):
        raise ValueError(f"small_pass must be 'nielsen' or 'sorted', got {small_pass!r}")
    if tie_order not in ("fiji", "nielsen"):
        raise ValueError(f"tie_order must be 'fiji' or 'nielsen', got {tie_order!r}")

    h, w, nch, nested = _as_hwc(arr)
    g = int(levels)
    n = h * w
    if n == 0:
        return np.zeros((h, w), dtype=np.int64)

    # flat list of pixels, each a list of C Python ints
    pixels = []
    for r in range(h):
        for c in range(w):
            value = [int(v) for v in nested[r][c]]
            for v in value:
                if v < 0 or v > g - 1:
                    raise ValueError(f"pixel value {v} outside [0, {g - 1}]")
            pixels.append(value)

    if log_delta == "paper":
        logdelta = math.log(6 * n * n)
    else:
        logdelta = 2 * math.log(6 * n)

    def b2(size):
        return factor * g * g / (2 * q * size) * (min(size, g) * math.log(size + 1) + logdelta)

    uf = _UnionFind(pixels)

    def predicate(r1, r2):
        n1 = uf.size[r1]
        n2 = uf.size[r2]
        bound = b2(n1) + b2(n2)
        for ch in range(nch):
            m1 = uf.sums[r1][ch] / n1
            m2 = uf.sums[r2][ch] / n2
            d2 = (m1 - m2) ** 2
            if strict:
                if not d2 < bound:
                    return False
            else:
                if not d2 <= bound:
                    return False
        return True

    pairs = _generate_pairs(h, w, pixels, tie_order)
    ordered = sorted(pairs, key=lambda pair: pair.key)  # stable: ties keep generation order

    # main scan
    for pair in ordered:
        r1 = uf.find(pair.p)
        r2 = uf.find(pair.p2)
        if r1 != r2 and predicate(r1, r2):
            uf.union(r1, r2)

    # optional small-region pass (no predicate)
    if min_size > 0:
        if small_pass == "nielsen":
            for r in range(h):
                for c in range(1, w):
                    a = uf.find(r * w + c)
                    b = uf.find(r * w + c - 1)
                    if a != b and (uf.size[a] < min_size or uf.size[b] < min_size):
                        uf.union(a, b)
        else:  # "sorted"
            for pair in ordered:
                a = uf.find(pair.p)
                b = uf.find(pair.p2)
                if a != b and (uf.size[a] < min_size or uf.size[b] < min_size):
                    uf.union(a, b)

    # labels in raster order of each region's first pixel
    labels = np.zeros((h, w), dtype=np.int64)
    root_to_label = {}
    for r in range(h):
        for c in range(w):
            root = uf.find(r * w + c)
            if root not in root_to_label:
                root_to_label[root] = len(root_to_label)
            labels[r, c] = root_to_label[root]
    return labels


def srm_slow_means(image, labels):
    """Per-region channel means, float64 (R, C), R = labels.max() + 1 (absent labels -> 0)."""
    h, w, nch, nested = _as_hwc(image)
    lh, lw, lab = _labels_2d(labels)
    if (lh, lw) != (h, w):
        raise ValueError("labels and image shapes differ")
    n_reg = _n_regions(h, w, lab, None)
    sums = [[0] * nch for _ in range(n_reg)]
    counts = [0] * n_reg
    for r in range(h):
        for c in range(w):
            k = lab[r][c]
            counts[k] += 1
            for ch in range(nch):
                sums[k][ch] += nested[r][c][ch]  # exact for integer images
    out = np.zeros((n_reg, nch), dtype=np.float64)
    for k in range(n_reg):
        if counts[k]:
            for ch in range(nch):
                out[k, ch] = sums[k][ch] / counts[k]
    return out


# --------------------------------------------------------------------------------------
# 2. Region graph
# --------------------------------------------------------------------------------------

def region_graph_slow(labels, image=None):
    """Region properties and the 4-neighbour adjacency graph of a 2-D label map.

    Returns a dict with "area", "bbox", "centroid", "perimeter", "border_length", "edges" and,
    if ``image`` is given, "mean" and "var" (population variance, two-pass).  See the module
    docstring for a hand-worked 3 x 3 example.
    """
    h, w, lab = _labels_2d(labels)
    n_reg = _n_regions(h, w, lab, None)

    area = [0] * n_reg
    min_r = [None] * n_reg
    min_c = [None] * n_reg
    max_r = [None] * n_reg
    max_c = [None] * n_reg
    sum_r = [0] * n_reg
    sum_c = [0] * n_reg
    perimeter = [0] * n_reg
    border = [0] * n_reg
    edges = {}

    for r in range(h):
        for c in range(w):
            k = lab[r][c]
            area[k] += 1
            sum_r[k] += r
            sum_c[k] += c
            if min_r[k] is None or r < min_r[k]:
                min_r[k] = r
            if max_r[k] is None or r > max_r[k]:
                max_r[k] = r
            if min_c[k] is None or c < min_c[k]:
                min_c[k] = c
            if max_c[k] is None or c > max_c[k]:
                max_c[k] = c
            # the four sides of this pixel
            for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                rr, cc = r + dr, c + dc
                if rr < 0 or rr >= h or cc < 0 or cc >= w:
                    border[k] += 1
                    perimeter[k] += 1
                elif lab[rr][cc] != k:
                    perimeter[k] += 1

    # shared boundary: each 4-neighbour pair counted once (right and down pairs)
    for r in range(h):
        for c in range(w):
            a = lab[r][c]
            for rr, cc in ((r, c + 1), (r + 1, c)):
                if rr < h and cc < w:
                    b = lab[rr][cc]
                    if a != b:
                        key = (min(a, b), max(a, b))
                        edges[key] = edges.get(key, 0) + 1

    out = {
        "area": np.zeros(n_reg, dtype=np.int64),
        "bbox": np.zeros((n_reg, 4), dtype=np.int64),
        "centroid": np.zeros((n_reg, 2), dtype=np.float64),
        "perimeter": np.zeros(n_reg, dtype=np.int64),
        "border_length": np.zeros(n_reg, dtype=np.int64),
        "edges": edges,
    }
    for k in range(n_reg):
        out["area"][k] = area[k]
        out["perimeter"][k] = perimeter[k]
        out["border_length"][k] = border[k]
        if area[k]:
            out["bbox"][k] = (min_r[k], min_c[k], max_r[k] + 1, max_c[k] + 1)
            out["centroid"][k] = (sum_r[k] / area[k], sum_c[k] / area[k])

    if image is not None:
        ih, iw, nch, nested = _as_hwc(image)
        if (ih, iw) != (h, w):
            raise ValueError("labels and image shapes differ")
        # pass 1: means (Python float sums)
        sums = [[0.0] * nch for _ in range(n_reg)]
        for r in range(h):
            for c in range(w):
                k = lab[r][c]
                for ch in range(nch):
                    sums[k][ch] += float(nested[r][c][ch])
        means = [[0.0] * nch for _ in range(n_reg)]
        for k in range(n_reg):
            if area[k]:
                for ch in range(nch):
                    means[k][ch] = sums[k][ch] / area[k]
        # pass 2: squared deviations from the mean
        sq = [[0.0] * nch for _ in range(n_reg)]
        for r in range(h):
            for c in range(w):
                k = lab[r][c]
                for ch in range(nch):
                    d = float(nested[r][c][ch]) - means[k][ch]
                    sq[k][ch] += d * d
        mean_arr = np.zeros((n_reg, nch), dtype=np.float64)
        var_arr = np.zeros((n_reg, nch), dtype=np.float64)
        for k in range(n_reg):
            if area[k]:
                for ch in range(nch):
                    mean_arr[k, ch] = means[k][ch]
                    var_arr[k, ch] = sq[k][ch] / area[k]
        out["mean"] = mean_arr
        out["var"] = var_arr
    return out


# --------------------------------------------------------------------------------------
# 3. / 4. Per-region histograms
# --------------------------------------------------------------------------------------

def _mask_2d(mask, h, w):
    if mask is None:
        return [[True] * w for _ in range(h)]
    m = np.asarray(mask)
    if m.shape != (h, w):
        raise ValueError(f"mask shape {m.shape} != {(h, w)}")
    if m.dtype != np.bool_:
        raise TypeError(f"mask must be boolean, got {m.dtype}")
    return m.tolist()


def _finish_rows(counts, n_cols, normalize, sqrt):
    """counts: list of lists of Python ints -> float64 array, normalised / sqrt'd per row."""
    n_reg = len(counts)
    out = np.zeros((n_reg, n_cols), dtype=np.float64)
    for k in range(n_reg):
        total = sum(counts[k])
        for j in range(n_cols):
            v = float(counts[k][j])
            if normalize:
                v = v / total if total > 0 else 0.0
            if sqrt:
                v = math.sqrt(v)
            out[k, j] = v
    return out


def _channel_bin(value, dtype, levels):
    if dtype == np.uint8:
        return int(value) * levels // 256
    if dtype == np.uint16:
        return int(value) * levels // 65536
    if np.issubdtype(dtype, np.floating):
        v = float(value)
        if not math.isfinite(v):
            raise ValueError("non-finite value in a float image")
        v = min(max(v, 0.0), 1.0)
        return min(math.floor(v * levels), levels - 1)
    raise TypeError(f"unsupported image dtype {dtype}")


def color_histograms_slow(labels, image, levels=16, mask=None, n_regions=None,
                          normalize=True, sqrt=False):
    """Joint colour histogram per region, float64 (R, levels**C).

    Per-channel bin: uint8 v*levels//256, uint16 v*levels//65536, float
    min(floor(clip(v, 0, 1)*levels), levels-1).  Joint bin: channel 0 most significant
    (numpy ravel_multi_index, C order).  Only pixels with mask True are counted.
    """
    arr = np.asarray(image)
    h, w, lab = _labels_2d(labels)
    ih, iw, nch, nested = _as_hwc(arr)
    if (ih, iw) != (h, w):
        raise ValueError("labels and image shapes differ")
    levels = int(levels)
    if levels < 1:
        raise ValueError("levels must be >= 1")
    n_reg = _n_regions(h, w, lab, n_regions)
    m = _mask_2d(mask, h, w)
    n_bins = levels ** nch
    counts = [[0] * n_bins for _ in range(n_reg)]
    for r in range(h):
        for c in range(w):
            if not m[r][c]:
                continue
            joint = 0
            for ch in range(nch):
                b = _channel_bin(nested[r][c][ch], arr.dtype, levels)
                assert 0 <= b < levels
                joint = joint * levels + b
            counts[lab[r][c]][joint] += 1
    return _finish_rows(counts, n_bins, normalize, sqrt)


def code_histograms_slow(labels, codes, n_bins, mask=None, n_regions=None,
                         normalize=True, sqrt=False):
    """Concatenated per-channel code histograms per region, float64 (R, K * n_bins).

    Block k (columns [k*n_bins, (k+1)*n_bins)) counts code values of channel k.  normalize
    divides the whole row by its total, so each block sums to 1/K.
    """
    h, w, lab = _labels_2d(labels)
    ch_, cw_, nk, nested = _as_hwc(codes)
    if (ch_, cw_) != (h, w):
        raise ValueError("labels and codes shapes differ")
    cod = np.asarray(codes)
    if cod.size and not np.issubdtype(cod.dtype, np.integer):
        raise TypeError(f"codes must be integers, got {cod.dtype}")
    n_bins = int(n_bins)
    n_reg = _n_regions(h, w, lab, n_regions)
    m = _mask_2d(mask, h, w)
    counts = [[0] * (nk * n_bins) for _ in range(n_reg)]
    for r in range(h):
        for c in range(w):
            if not m[r][c]:
                continue
            for k in range(nk):
                v = int(nested[r][c][k])
                if v < 0 or v >= n_bins:
                    raise ValueError(f"code {v} outside [0, {n_bins})")
                counts[lab[r][c]][k * n_bins + v] += 1
    return _finish_rows(counts, nk * n_bins, normalize, sqrt)
