"""The region stage of the instrument pipeline: grey components at a
threshold, the candidates' statistics and choice, and region growing."""

from __future__ import annotations


import numpy as np

from .. import _core
from . import _kernels as K
from .params import InstrumentParams
from .stages import _border_stats, _unit_rgb


def _grow_space(img: np.ndarray, feat: np.ndarray, space: str) -> np.ndarray:
    """The full-resolution growing image for the "feature" and "rgb" spaces
    (the opponent space is built reduced, by ``_core.opponent_blocks``)."""
    if space == "feature":
        return feat
    return _unit_rgb(img)[0] * np.float32(1.0 / 255.0)


def _reduce(a: np.ndarray, k: int) -> np.ndarray:
    """Mean over k×k blocks (the image cropped to a multiple of k)."""
    if k == 1:
        return a
    h, w = a.shape[0] // k, a.shape[1] // k
    c = a[: h * k, : w * k].astype(np.float32)
    c = c.reshape(h, k, w, k, *a.shape[2:]).mean(axis=(1, 3))
    return c


def _boundary_contrast(img: np.ndarray, labels: np.ndarray, n: int, view: np.ndarray) -> np.ndarray:
    """Mean Di Zenzo edge strength (on the 8-bit scale) on each region's
    inner contour (pixels with a 4-neighbour outside the region), the image
    border and the view's edge excluded."""
    inner = (labels > 0) & ~K.erosion(labels > 0, 1, "cross")
    inner[0] = inner[-1] = False
    inner[:, 0] = inner[:, -1] = False
    if not view.all():
        inner &= ~K.dilation(~view, 2)
    mag, _ = K.di_zenzo(img, inner)
    full = 255.0 if img.dtype == np.uint8 else 65535.0 if img.dtype == np.uint16 else 1.0
    lab = labels[inner]
    tot = np.bincount(lab, weights=mag[inner].astype(np.float64) * (255.0 / full), minlength=n)
    cnt = np.bincount(lab, minlength=n)
    out = np.zeros(n)
    nz = cnt > 0
    out[nz] = tot[nz] / cnt[nz]
    return out


def _level_candidates(filt: np.ndarray, high: np.ndarray, view: np.ndarray, t: int, view_px: int,
                      p: InstrumentParams, img: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray, list[int], list[int]]:
    """Grey components at threshold t: labels, ρ, the kept candidates
    (ranked by ρ) and every border-touching component (ranked)."""
    grey = ((filt <= t) | high) & view
    min_px = int(p.min_region * view_px)
    if min_px > 0:
        grey = K.remove_small_objects(grey, min_px, p.connectivity)
        grey = K.remove_small_holes(grey, min_px) & view
    labels, n_lab = K.label(grey, p.connectivity)
    rho, border, _, areas = _border_stats(labels, ~view, int(n_lab))
    order = [int(i) for i in np.argsort(rho, kind="stable") if i > 0 and border[i] > 0]
    keep = [i for i in order if rho[i] <= p.max_border_ratio and areas[i] >= p.min_area * view_px]
    if keep and p.min_elongation > 0:
        el = _elongation(labels, rho.size)
        keep = [i for i in keep if el[i] >= p.min_elongation]
    if keep and p.min_contrast > 0 and img is not None:
        con = _boundary_contrast(img, labels, rho.size, view)
        keep = [i for i in keep if con[i] >= p.min_contrast]
    if not keep and p.fallback_lowest:
        # nothing passes the ratio rule: the paper's choice among the
        # border regions that are large enough
        keep = [i for i in order if areas[i] >= p.min_area * view_px and rho[i] <= 0.6][:1]
    return labels, rho, keep, order


_COORDS: dict[tuple[int, int], np.ndarray] = {}


def _elongation(labels: np.ndarray, n: int) -> np.ndarray:
    """sqrt(λ1 / λ2) of each region's pixel-coordinate covariance (1 for a
    disc or a square, large for a shaft); regions of < 2 px give 1."""
    key = labels.shape
    coords = _COORDS.get(key)
    if coords is None:
        rr, cc = np.mgrid[0: key[0], 0: key[1]].astype(np.float32)
        coords = np.stack([rr, cc, rr + cc], axis=-1)
        _COORDS.clear()
        _COORDS[key] = coords
    g = K.region_graph(np.ascontiguousarray(labels, dtype=np.uint32), n, coords)
    var = np.asarray(g["var"], dtype=np.float64)
    vr, vc, vs = var[:, 0], var[:, 1], var[:, 2]
    cov = 0.5 * (vs - vr - vc)
    tr = vr + vc
    det = vr * vc - cov * cov
    disc = np.sqrt(np.maximum(tr * tr / 4 - det, 0.0))
    l1 = tr / 2 + disc
    l2 = np.maximum(tr / 2 - disc, 1e-9)
    out = np.sqrt(np.maximum(l1, 1e-9) / l2)
    out[np.asarray(g["area"]) < 2] = 1.0
    return out


def _shrink_view(view: np.ndarray, margin: int) -> np.ndarray:
    """The view eroded by ``margin`` px, the image border included (the dim
    transition rows of a letterbox or an optic's rim are grey, and would
    join every region along the border)."""
    v = view.copy()
    m = min(margin, (min(v.shape) - 1) // 2)
    if m <= 0:
        return v
    v[:m] = False
    v[-m:] = False
    v[:, :m] = False
    v[:, -m:] = False
    if not view.all():
        v &= ~K.dilation(~view, m)
    return v


def _grow(img: np.ndarray, filt: np.ndarray, cores: np.ndarray, view: np.ndarray,
          ts: tuple[int, ...], p: InstrumentParams, view_px: int) -> np.ndarray:
    """Seeded region growing of the ranked cores against background seeds,
    then hole filling, in one native call (``_core.instrument_grow``, see
    ``chromaseg::instrument::grow_candidates`` for the steps).

    The growing image is reduced by ``grow_scale``: the opponent space
    block means natively, the feature / RGB spaces by block means here. The
    background seeds are the blocks above the ``background_level``
    threshold (or outside the cores), each connected component its own
    region; holes of fewer than ``fill_holes`` of the view are filled.
    """
    k = p.grow_scale
    small: np.ndarray | None = None
    if p.grow:
        if p.grow_space == "opponent":
            small = _core.opponent_blocks(img, k)
        else:
            space = _grow_space(img, filt, p.grow_space)
            small = _reduce(space, k)
            if small.dtype != np.uint8 and space.dtype == np.uint8:
                small = small * np.float32(1.0 / 255.0)  # block means of the 8-bit feature
            small = np.ascontiguousarray(small if small.ndim == 3 else small[:, :, np.newaxis])
    bg_t = None
    if p.background_level is not None and -len(ts) <= p.background_level < len(ts):
        bg_t = int(ts[p.background_level])
    fill_max = max(int(p.fill_holes * view_px) - 1, 0) if p.fill_holes > 0 else None
    return _core.instrument_grow(small, filt, np.ascontiguousarray(cores, dtype=np.uint32), view, k,  # type: ignore[no-any-return]
                                 p.connectivity, p.grow_queue, bg_t, fill_max)
