"""The region stage of the instrument pipeline: grey components at a
threshold, the candidates' statistics and choice, and region growing."""

from __future__ import annotations


import numpy as np

from .. import _core
from .params import InstrumentParams
from .stages import _unit_rgb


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


def _level_candidates(filt: np.ndarray, high: np.ndarray, view: np.ndarray, t: int, view_px: int,
                      p: InstrumentParams, img: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray, list[int], list[int]]:
    """Grey components at threshold t: labels, ρ, the kept candidates
    (ranked by ρ) and every border-touching component (ranked).

    The components and their statistics come from one native call
    (``_core.instrument_level``, ``chromaseg::instrument::level_candidates``:
    grey = (feature <= t or high) and view, minor regions of fewer than
    ``min_region`` of the view removed and holes filled, components, ρ with
    the view's outside as border, area, and when their rules are on the
    elongation sqrt(λ1/λ2) of the coordinate covariance and the mean Di
    Zenzo contrast on the inner contour); the rules are applied here.
    """
    min_px = max(int(p.min_region * view_px), 0)
    want_el = p.min_elongation > 0
    want_con = p.min_contrast > 0 and img is not None
    labels, rho, border, areas, el, con = _core.instrument_level(
        filt, high, view, img if want_con else None, int(t), min_px, p.connectivity, want_el, want_con)
    order = [int(i) for i in np.argsort(rho, kind="stable") if i > 0 and border[i] > 0]
    keep = [i for i in order if rho[i] <= p.max_border_ratio and areas[i] >= p.min_area * view_px]
    if keep and want_el:
        keep = [i for i in keep if el[i] >= p.min_elongation]
    if keep and want_con:
        keep = [i for i in keep if con[i] >= p.min_contrast]
    if not keep and p.fallback_lowest:
        # nothing passes the ratio rule: the paper's choice among the
        # border regions that are large enough
        keep = [i for i in order if areas[i] >= p.min_area * view_px and rho[i] <= 0.6][:1]
    return labels, rho, keep, order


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
