"""Slow, obviously-correct oracle for seeded region growing (sheet G.1).

A test oracle, **not** production code: plain Python loops and Python floats,
``heapq`` on ``(key, counter, pixel)``, every unlabelled neighbour pushed (no
de-duplication of queue entries; lazy deletion when popping). Nothing here
imports chromaseg.

Rules, in the sheet's order (G.1 steps 1-4 with the sheet's defaults):

1. Seeds ``1..`` are the regions; seed pixels outside ``mask`` are dropped.
   Sums start over the seed pixels in raster order; ``mean = sum / count``.
2. Every unlabelled growable pixel with a labelled neighbour is pushed, in
   raster order, with ``δ = min`` over its adjacent regions of
   ``|g - mean|`` (grey: ``abs``; colour: ``sqrt`` of the sum of squared
   channel differences, summed in channel order).
3. Pop the smallest key; skip pixels already decided. One adjacent region:
   join it. Several: ``ties="nearest"`` joins the one of smallest δ (current
   means), then smallest label; ``ties="boundary"`` marks the pixel
   ``BOUNDARY`` (it joins nothing and does not grow).
4. After a join, update the region's sum / count / mean and push every
   unlabelled growable neighbour (neighbour order: row above left to right,
   left, right, row below left to right) with δ from the current means.

Keys: ``"heap"`` uses δ itself; ``"bucket"`` uses
``min(int(δ * (255 / full / step)), n_buckets - 1)`` with
``n_buckets = int(255 * sqrt(C) / step) + 2`` (the bucket queue's order);
both break ties by the insertion counter (first in, first out).
"""

from __future__ import annotations

import heapq
import math

import numpy as np

BOUNDARY = 2**32 - 1


def _neighbours(connectivity: int) -> list[tuple[int, int]]:
    if connectivity == 4:
        return [(-1, 0), (0, -1), (0, 1), (1, 0)]
    return [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


def srg_slow(image, seeds, mask=None, connectivity=8, ties="nearest", queue="heap", bucket_step=0.25):
    img = np.asarray(image)
    if img.ndim == 2:
        img = img[:, :, None]
    h, w, c = img.shape
    full = 255.0 if img.dtype == np.uint8 else 65535.0 if img.dtype == np.uint16 else 1.0
    vals = [[[float(img[y, x, k]) for k in range(c)] for x in range(w)] for y in range(h)]
    seeds = np.asarray(seeds)
    grow = [[mask is None or bool(mask[y][x]) for x in range(w)] for y in range(h)]
    lab = [[int(seeds[y, x]) if grow[y][x] else 0 for x in range(w)] for y in range(h)]
    nb = _neighbours(connectivity)
    sums: dict[int, list[float]] = {}
    counts: dict[int, int] = {}
    means: dict[int, list[float]] = {}
    for y in range(h):
        for x in range(w):
            l = lab[y][x]
            if l:
                s = sums.setdefault(l, [0.0] * c)
                for k in range(c):
                    s[k] += vals[y][x][k]
                counts[l] = counts.get(l, 0) + 1
    for l in sums:
        means[l] = [sums[l][k] / counts[l] for k in range(c)]

    def dist(y, x, l):
        if c == 1:
            return abs(vals[y][x][0] - means[l][0])
        s = 0.0
        for k in range(c):
            d = vals[y][x][k] - means[l][k]
            s += d * d
        return math.sqrt(s)

    def region_neighbours(y, x):
        out = []
        for dy, dx in nb:
            yy, xx = y + dy, x + dx
            if 0 <= yy < h and 0 <= xx < w and lab[yy][xx] not in (0, BOUNDARY) and grow[yy][xx]:
                out.append(lab[yy][xx])
        return out

    def delta(y, x):
        return min(dist(y, x, l) for l in region_neighbours(y, x))

    if queue == "heap":
        def key(d):
            return d
    else:
        scale = 255.0 / full / bucket_step
        n_buckets = int(255.0 * math.sqrt(c) / bucket_step) + 2

        def key(d):
            return min(int(d * scale), n_buckets - 1)

    ssl: list[tuple[float, int, int, int]] = []
    counter = 0

    def push(y, x):
        nonlocal counter
        heapq.heappush(ssl, (key(delta(y, x)), counter, y, x))
        counter += 1

    for y in range(h):
        for x in range(w):
            if grow[y][x] and lab[y][x] == 0 and region_neighbours(y, x):
                push(y, x)
    while ssl:
        _, _, y, x = heapq.heappop(ssl)
        if lab[y][x] != 0:
            continue
        regions = region_neighbours(y, x)
        if len(set(regions)) == 1:
            l = regions[0]
        elif ties == "boundary":
            lab[y][x] = BOUNDARY
            continue
        else:
            l = min(regions, key=lambda r: (dist(y, x, r), r))
        lab[y][x] = l
        counts[l] += 1
        for k in range(c):
            sums[l][k] += vals[y][x][k]
            means[l][k] = sums[l][k] / counts[l]
        for dy, dx in nb:
            yy, xx = y + dy, x + dx
            if 0 <= yy < h and 0 <= xx < w and grow[yy][xx] and lab[yy][xx] == 0:
                push(yy, xx)
    return np.array(lab, dtype=np.uint32).reshape(h, w)
