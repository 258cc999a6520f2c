"""Region descriptors of :mod:`chromaseg.sky`: square-rooted normalised histograms."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import color, regions
from .._validate import as_array
from ..errors import InvalidDtypeError, InvalidInputError
from .frontend import _roi, _unit_rgb
from .params import INVARIANT_RANGES, TEXTURE_DEFAULTS, TEXTURE_DESCRIPTORS, descriptor_info

# --------------------------------------------------------- region histograms


@dataclass(frozen=True)
class RegionDescriptors:
    """Square-rooted, normalised histograms of the regions of a label image.

    ``hist[r]`` has unit L2 norm for every region with valid pixels (zero
    otherwise), so ``hist @ other.T`` is the Bhattacharyya coefficient of
    every pair. ``counts`` is the number of valid pixels per region.
    """

    descriptor: str
    hist: np.ndarray
    counts: np.ndarray

    @property
    def n_regions(self) -> int:
        """Number of rows."""
        return int(self.hist.shape[0])



def _quantised_invariant(rgb: np.ndarray, name: str, roi: np.ndarray | None) -> np.ndarray:
    """The invariant scaled to [0, 1] over its :data:`INVARIANT_RANGES`."""
    if name == "rgb":
        return rgb
    v = color.invariant(rgb, name, roi).astype(np.float32, copy=False)
    rng = INVARIANT_RANGES[name]
    lo = np.array([r[0] for r in rng], np.float32)
    span = np.array([r[1] - r[0] for r in rng], np.float32)
    out = (v - lo) / span
    np.clip(out, 0.0, 1.0, out=out)
    return out


def _texture_fn(name: str) -> tuple[Any, Any]:
    import importlib

    texture = importlib.import_module("chromaseg.texture")
    return getattr(texture, name), getattr(texture, name + "_bins")


def _part_hist(
    part: str,
    kind: str,
    rgb: np.ndarray,
    labels: np.ndarray,
    roi: np.ndarray | None,
    n: int,
    levels: int,
    texture_params: dict[str, Any] | None,
) -> tuple[np.ndarray, np.ndarray]:
    if kind == "color":
        x = _quantised_invariant(rgb, part, roi)
        h, c = regions.color_histograms(labels, x, levels, mask=roi, n_regions=n, sqrt=True, return_counts=True)
        return h, c
    params = dict(TEXTURE_DEFAULTS[part])
    if texture_params:
        params.update(texture_params.get(part, {}))
    fn, bins = _texture_fn(part)
    codes = fn(rgb, **params, channel_axis=-1)
    _, n_bins = bins(**params)
    if codes.ndim == 2:
        codes = codes[:, :, None]
    h, c = regions.code_histograms(labels, codes, n_bins, mask=roi, n_regions=n, sqrt=True, return_counts=True)
    return h, c


def region_descriptors(
    image: Any,
    labels: Any,
    descriptor: str = "rgb",
    *,
    roi: Any = None,
    levels: int = 16,
    n_regions: int | None = None,
    texture_params: dict[str, dict[str, Any]] | None = None,
    channel_axis: int = -1,
) -> RegionDescriptors:
    """One of the 63 descriptors of every region, in one pass per part.

    Colour histograms (eqs. 2-4): each channel of RGB or of the invariant is
    quantised uniformly into ``levels`` levels over
    :data:`INVARIANT_RANGES` and the joint histogram of each region is taken
    (``levels**3`` bins, 4096 at the paper's 16; ``levels**2`` for the
    2-channel invariants). Texture histograms: the texture code image of
    each RGB channel (:mod:`chromaseg.texture`, parameters
    :data:`TEXTURE_DEFAULTS` overridden by ``texture_params[name]``),
    histogrammed per region, one block per channel and code plane. Every
    block sums to one and blocks weigh equally; hybrids (eq. 5) weigh their
    two parts equally, so that a dot product of two rows is the mean of the
    parts' Bhattacharyya coefficients (sheet I.1).

    Parameters
    ----------
    image : (M, N, 3) array_like
        The **original** RGB image (uint8, uint16 or float in [0, 1]); the
        simplified image is for segmentation only.
    labels : (M, N) array_like of int
        Region labels (e.g. :func:`segment`'s).
    descriptor : str
        A name from :data:`DESCRIPTORS`.
    roi : (M, N) array_like of bool, optional
        Valid pixels; pixels outside are not counted and the invariants'
        image statistics use only the ROI.
    levels : int
        Quantisation levels per colour channel.
    n_regions : int, optional
        Rows of the output (default the largest label + 1).
    texture_params : dict, optional
        Per-texture parameter overrides, e.g. ``{"ltp": {"threshold": 3}}``.
    channel_axis : int

    Returns
    -------
    RegionDescriptors

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import region_descriptors
    >>> img = np.zeros((2, 4, 3), np.uint8); img[:, 2:] = 255
    >>> d = region_descriptors(img, np.array([[0, 0, 1, 1]] * 2), "rgb", levels=2)
    >>> d.hist @ d.hist.T
    array([[1., 0.],
           [0., 1.]], dtype=float32)
    """
    info = descriptor_info(descriptor)
    rgb = _unit_rgb(image, channel_axis)
    lab = as_array(labels, "labels")
    if lab.shape != rgb.shape[:2]:
        raise InvalidInputError(f"labels: expected shape {rgb.shape[:2]} to match the image, got {lab.shape}")
    m = _roi(roi, rgb)
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or not 2 <= levels <= 64:
        raise InvalidInputError(f"levels: expected an int in [2, 64], got {levels!r}")
    if texture_params is not None:
        if not isinstance(texture_params, dict):
            raise InvalidInputError("texture_params: expected a dict {texture name: {parameter: value}}")
        for k in texture_params:
            if k not in TEXTURE_DESCRIPTORS:
                raise InvalidInputError(f"texture_params: unknown texture {k!r}")
    n = n_regions
    if n is None:
        if lab.dtype.kind not in "ui":
            raise InvalidDtypeError(f"labels: expected an integer dtype, got {lab.dtype}")
        n = int(lab.max()) + 1 if lab.size else 0
    blocks = []
    counts = None
    for part, kind in zip(info.parts, info.kinds):
        h, c = _part_hist(part, kind, rgb, lab, m, n, int(levels), texture_params)
        blocks.append(h)
        counts = c
    if len(blocks) == 1:
        hist = blocks[0]
    else:
        hist = np.concatenate(blocks, axis=1)
        hist *= np.float32(1.0 / np.sqrt(len(blocks)))
    assert counts is not None
    return RegionDescriptors(descriptor=info.name, hist=hist, counts=counts)
