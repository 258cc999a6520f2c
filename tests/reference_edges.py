"""Slow, independent oracles for chromaseg.edges (algorithm sheet J).

Plain numpy transcriptions of the rules as the sheet and the module docs state
them; nothing here imports chromaseg.

* ``di_zenzo_ref(img3)``: Sobel per channel on ``np.pad(mode='edge')``, the
  tensor, ``sqrt(lambda+)`` and ``0.5 * arctan2(2 gxy, gxx - gyy)`` (float64);
  the additions are written in the order the sheet gives them, so for any
  input the magnitude is the same float64 value as chromaseg's before its one
  rounding to float32.
* ``canny_ref(img3, low, high, mask=None)``: scikit-image's bilinear octant
  non-maximum suppression with the Di Zenzo eigenvector, plus a breadth-first
  hysteresis, in Python loops.
* ``hough_oriented_ref(rows, cols, shape, theta, phi, tol)``: the vote loop.
* ``irls_ref(points, loss, scale, max_iter)``: TLS + IRLS as documented.
"""

from __future__ import annotations

from collections import deque

import numpy as np


def tensor_ref(img3: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a = np.asarray(img3, dtype=np.float64)
    h, w, c = a.shape
    gxx = np.zeros((h, w))
    gyy = np.zeros((h, w))
    gxy = np.zeros((h, w))
    for ch in range(c):
        p = np.pad(a[:, :, ch], 1, mode="edge")
        top, mid, bot = p[:-2, :], p[1:-1, :], p[2:, :]
        s = top + 2.0 * mid + bot  # (h, w + 2)
        d = bot - top
        gx = s[:, 2:] - s[:, :-2]
        gy = d[:, :-2] + 2.0 * d[:, 1:-1] + d[:, 2:]
        gxx += gx * gx
        gyy += gy * gy
        gxy += gx * gy
    return gxx, gyy, gxy


def di_zenzo_ref(img3: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """float64 magnitude and direction."""
    gxx, gyy, gxy = tensor_ref(img3)
    a = gxx - gyy
    b = 2.0 * gxy
    r = np.sqrt(a * a + b * b)
    lam = 0.5 * ((gxx + gyy) + r)
    return np.sqrt(lam), 0.5 * np.arctan2(b, a)


def canny_ref(img3: np.ndarray, low: float, high: float, mask: np.ndarray | None = None) -> np.ndarray:
    gxx, gyy, gxy = tensor_ref(img3)
    h, w = gxx.shape
    a = gxx - gyy
    b = 2.0 * gxy
    r = np.sqrt(a * a + b * b)
    m = np.sqrt(0.5 * ((gxx + gyy) + r))
    if mask is not None:
        m = np.where(mask, m, 0.0)
    vx = np.where(a >= 0, r + a, b)
    vy = np.where(a >= 0, b, r - a)
    state = np.zeros((h, w), np.int8)
    for y in range(1, h - 1):
        for x in range(1, w - 1):
            mm = m[y, x]
            if not (mm >= low and mm > 0):
                continue
            if mask is not None and not mask[y - 1 : y + 2, x - 1 : x + 2].all():
                continue
            isob, jsob = vy[y, x], vx[y, x]
            is_down = isob <= 0
            is_left = jsob <= 0
            cond1 = (not is_down and not is_left) or (is_down and is_left)
            ai, aj = abs(isob), abs(jsob)
            if cond1:
                if ai > aj:
                    wt = aj / ai
                    n11, n12, n21, n22 = m[y + 1, x], m[y + 1, x + 1], m[y - 1, x], m[y - 1, x - 1]
                else:
                    wt = ai / aj
                    n11, n12, n21, n22 = m[y, x + 1], m[y + 1, x + 1], m[y, x - 1], m[y - 1, x - 1]
            elif ai < aj:
                wt = ai / aj
                n11, n12, n21, n22 = m[y, x + 1], m[y - 1, x + 1], m[y, x - 1], m[y + 1, x - 1]
            else:
                wt = aj / ai
                n11, n12, n21, n22 = m[y - 1, x], m[y - 1, x + 1], m[y + 1, x], m[y + 1, x - 1]
            if (n12 * wt + n11 * (1.0 - wt)) <= mm and (n22 * wt + n21 * (1.0 - wt)) <= mm:
                state[y, x] = 2 if mm >= high else 1
    out = np.zeros((h, w), bool)
    q: deque[tuple[int, int]] = deque()
    for y, x in zip(*np.nonzero(state == 2)):
        out[y, x] = True
        q.append((int(y), int(x)))
    while q:
        y, x = q.popleft()
        for yy in range(max(0, y - 1), min(h, y + 2)):
            for xx in range(max(0, x - 1), min(w, x + 2)):
                if state[yy, xx] and not out[yy, xx]:
                    out[yy, xx] = True
                    q.append((yy, xx))
    return out


def hough_oriented_ref(rows, cols, shape, theta, phi, tol) -> np.ndarray:
    d = int(np.ceil(np.sqrt(float(shape[0]) ** 2 + float(shape[1]) ** 2)))
    acc = np.zeros((2 * d + 1, len(theta)), np.uint64)
    ct, st = np.cos(theta), np.sin(theta)
    for r, c, p in zip(rows, cols, phi):
        for j, t in enumerate(theta):
            diff = (t - float(p)) % np.pi
            if min(diff, np.pi - diff) > tol:
                continue
            v = ct[j] * c + st[j] * r
            k = int(v + 0.5) if v > 0 else int(v - 0.5)
            acc[k + d, j] += 1
    return acc


def _tls(x, y, w):
    sw = w.sum()
    cx, cy = (w * x).sum() / sw, (w * y).sum() / sw
    dx, dy = x - cx, y - cy
    sxx, syy, sxy = (w * dx * dx).sum(), (w * dy * dy).sum(), (w * dx * dy).sum()
    phi = 0.5 * np.arctan2(2 * sxy, sxx - syy)
    nx, ny = -np.sin(phi), np.cos(phi)
    if nx < 0 or (nx == 0 and ny > 0):
        nx, ny = -nx, -ny
    return cx, cy, nx, ny


def irls_ref(points, loss="huber", scale=None, max_iter=5):
    """(theta, rho, robust weights) of the documented IRLS."""
    p = np.asarray(points, float)
    y, x = p[:, 0], p[:, 1]
    w = np.ones(len(p))
    cx, cy, nx, ny = _tls(x, y, w)
    rob = np.ones(len(p))
    if loss != "l2":
        for _ in range(max_iter):
            r = (x - cx) * nx + (y - cy) * ny
            s = scale if scale is not None else max(1.482602218505602 * np.median(np.abs(r)), 1e-6)
            a = np.abs(r)
            if loss == "huber":
                c = 1.345 * s
                nw = np.where(a <= c, 1.0, c / np.maximum(a, 1e-300))
            else:
                c = 4.685 * s
                u = a / c
                nw = np.where(a < c, (1 - u * u) ** 2, 0.0)
            if nw.sum() <= 0:
                break
            ncx, ncy, nnx, nny = _tls(x, y, nw)
            rob = nw
            moved = abs(nnx - nx) + abs(nny - ny)
            shift = abs((ncx - cx) * nx + (ncy - cy) * ny) + abs((cx - ncx) * nnx + (cy - ncy) * nny)
            cx, cy, nx, ny = ncx, ncy, nnx, nny
            if moved < 1e-12 and shift < 1e-12:
                break
    return np.arctan2(ny, nx), cx * nx + cy * ny, rob
