"""Sky / not-sky classification of fisheye images (El Merabet et al. 2017).

The pipeline of the paper's Algorithm 1, for an upward fisheye camera whose
users decide which GNSS satellites are in line of sight:

1. **Simplification** (:func:`simplify`): a colorimetric invariant of
   :func:`chromaseg.color.invariant` followed by the exponential transform
   (ET), both computed over the lens circle only. The paper's couple,
   affine normalisation + ET, is the default.
2. **Segmentation** (:func:`segment`): Statistical Region Merging of the
   simplified image (:func:`chromaseg.regions.srm`).
3. **Region descriptors** (:func:`region_descriptors`): one of the paper's
   63 histograms, :data:`DESCRIPTORS` -- 22 local colour histograms (RGB and
   the 21 invariants), 10 colour local texture histograms (a texture code
   image per RGB channel, :mod:`chromaseg.texture`) and 31 hybrids (RGB
   joined with each of the others) -- square-rooted and normalised so that
   the Bhattacharyya coefficient of two regions is their dot product.
4. **Classification** against learning databases (:class:`LearningDatabase`):
   the MSRC rule (:func:`msrc`, the mean of the K best similarities per
   class, eq. 7) or a K-nearest-neighbour vote with the same similarity
   (:func:`knn`), with K chosen by cross-validation.

:class:`SkyClassifier` bundles the pipeline: ``fit`` builds the database
from labelled images, ``predict`` returns a boolean sky mask, ``save`` /
``load`` keep it in a versioned ``.npz`` file that loads without pickle.

Beyond the paper (documented, each a parameter): SRM can run on a
half-resolution pyramid level of the simplified image (``scale``), regions
too small to carry a histogram are merged into their most similar
neighbour before classification (``min_size``), and a learned **pixel
refinement** (``refine``) re-labels each pixel from its colour given its
region's class, which recovers the sky seen through foliage that no region
boundary follows. :meth:`SkyClassifier.paper` is the paper's method;
``SkyClassifier()`` is chromaseg's default, chosen by cross-validation
(``docs/evaluation.md``).

Metrics (recall, precision, F1, accuracy, MCC, oracle scores) are in
:mod:`chromaseg.metrics`.

References
----------
Y. El Merabet, Y. Ruichek, S. Ghaffarian, Z. Samir, T. Boujiha, R. Touahni,
R. Messoussi, A. Sbihi, "Maximal similarity based region classification
method through local image region descriptors and Bhattacharyya coefficient
-based distance: application to horizon line detection using wide-angle
camera", Neurocomputing 265 (2017) 28-41.
"""

from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from . import __version__, _core, color, metrics, pyramid, regions
from ._validate import _describe, as_array, bool_param, choice_param, color_image, float_param, int_param, label_image, mask_array, real_array, unit_range
from .errors import DatabaseError, InvalidDtypeError, InvalidInputError

__all__ = [
    "COLOR_DESCRIPTORS",
    "TEXTURE_DESCRIPTORS",
    "HYBRID_DESCRIPTORS",
    "DESCRIPTORS",
    "INVARIANT_RANGES",
    "DescriptorInfo",
    "descriptor_info",
    "lens_roi",
    "simplify",
    "segment",
    "RegionDescriptors",
    "region_descriptors",
    "bhattacharyya",
    "msrc",
    "knn",
    "region_targets",
    "LearningDatabase",
    "RegionPrediction",
    "SkyClassifier",
    "block_folds",
    "FORMAT",
    "FORMAT_VERSION",
]

# ------------------------------------------------------------- descriptors

#: Value range of every invariant's channels used to quantise its histogram
#: (chromaseg's choice: the paper quantises "the same way as RGB" without
#: giving ranges). Bounded invariants use their exact bounds; unbounded ones
#: (z-scores, log derivatives, greyworld ratios) a fixed range that holds
#: 99 % of the values of real outdoor frames; values beyond are counted in
#: the end bins. Fixed ranges keep histograms comparable across images.
INVARIANT_RANGES: dict[str, tuple[tuple[float, float], ...]] = {
    "rgb": ((0.0, 255.0),) * 3,
    "affine": ((-3.0, 3.0),) * 3,
    "greyworld": ((0.0, 3.0),) * 3,
    "rgb_rank": ((0.0, 1.0),) * 3,
    "ccci": ((-3.0, 3.0),) * 3,
    "maxrgb": ((0.0, 1.0),) * 3,
    "chromaticity": ((0.0, 1.0),) * 3,
    "comprehensive": ((0.0, 1.0),) * 3,
    "c1c2c3": ((0.0, np.pi / 2),) * 3,
    "m1m2m3": ((0.0, 1.5),) * 3,
    "l1l2l3": ((0.0, 1.0),) * 3,
    "l4l5l6": ((0.0, 0.5),) * 3,
    "c4c5c6": ((0.0, np.pi / 2),) * 3,
    "crcgcb": ((-178.755, 178.755), (-149.685, 149.685), (-225.93, 225.93)),
    "m4m5m6": ((-1.0, 1.0),) * 3,
    "a1a2a3": ((-np.pi, np.pi),) * 3,
    "l2": ((0.0, 1.0),) * 3,
    "mintensity": ((0.0, 1.0),) * 3,
    "hsl": ((0.0, 1.0),) * 3,
    "crcb": ((0.0, 255.0),) * 2,
    "o1o2": ((-180.3122, 180.3122), (-208.2066, 208.2066)),
    "redcoord": ((-3.0, 3.0),) * 3,
}

#: The 22 local colour histograms: RGB and the 21 invariants.
COLOR_DESCRIPTORS: tuple[str, ...] = ("rgb",) + tuple(color.INVARIANTS)

#: The 10 colour local texture histograms (one code image per RGB channel).
TEXTURE_DESCRIPTORS: tuple[str, ...] = (
    "lbp",
    "cs_lbp",
    "ltp",
    "iltp",
    "lqp",
    "lbp3d",
    "ldp",
    "oc_lbp",
    "lpq",
    "sdh",
)

#: The 31 hybrids: ``"rgb+<name>"`` for every invariant and texture.
HYBRID_DESCRIPTORS: tuple[str, ...] = tuple(f"rgb+{n}" for n in COLOR_DESCRIPTORS[1:] + TEXTURE_DESCRIPTORS)

#: All 63 descriptor names, in the paper's order (colour, texture, hybrid).
DESCRIPTORS: tuple[str, ...] = COLOR_DESCRIPTORS + TEXTURE_DESCRIPTORS + HYBRID_DESCRIPTORS

#: Default parameters of each texture descriptor (sheet D); override them
#: with ``texture_params``.
TEXTURE_DEFAULTS: dict[str, dict[str, Any]] = {
    "lbp": {"P": 8, "R": 1.0, "method": "default"},
    "cs_lbp": {"P": 8, "R": 1.0, "threshold": 0.0},
    "ltp": {"threshold": 5},
    "iltp": {"threshold": 5},
    "lqp": {"thresholds": (3, 10)},
    "lbp3d": {"step": 1},
    "ldp": {},
    "oc_lbp": {"P": 8, "R": 1.0},
    "lpq": {"window": 3},
    "sdh": {"levels": 32},
}

for _n in TEXTURE_DESCRIPTORS:
    assert _n in TEXTURE_DEFAULTS


@dataclass(frozen=True)
class DescriptorInfo:
    """What a descriptor name means.

    ``parts`` lists its constituents (one for colour and texture
    descriptors, ``("rgb", x)`` for a hybrid); ``kinds`` their kinds
    (``"color"`` or ``"texture"``).
    """

    name: str
    parts: tuple[str, ...]
    kinds: tuple[str, ...]

    @property
    def kind(self) -> str:
        """``"color"``, ``"texture"`` or ``"hybrid"``."""
        return "hybrid" if len(self.parts) > 1 else self.kinds[0]


def descriptor_info(name: str) -> DescriptorInfo:
    """Parse a descriptor name (case-insensitive); see :data:`DESCRIPTORS`.

    Raises
    ------
    InvalidInputError
        Unknown name; the message lists the valid ones.

    Examples
    --------
    >>> from chromaseg.sky import descriptor_info
    >>> descriptor_info("rgb+lbp").kind
    'hybrid'
    """
    if not isinstance(name, str):
        raise InvalidInputError(f"descriptor: expected a name (str), got {type(name).__name__}")
    key = name.strip().lower().replace("-", "_")
    if key not in DESCRIPTORS:
        raise InvalidInputError(f"descriptor: unknown name {name!r}; expected one of {', '.join(DESCRIPTORS)}")
    parts = tuple(key.split("+"))
    kinds = tuple("texture" if p in TEXTURE_DESCRIPTORS else "color" for p in parts)
    return DescriptorInfo(name=key, parts=parts, kinds=kinds)


# ----------------------------------------------------------------- lens ROI


def lens_roi(image: Any, *, tolerance: float = 24.0, margin: int = 2, channel_axis: int = -1) -> np.ndarray:
    """Detect the lens circle of a fisheye frame: the valid-pixel ROI.

    The background outside the circle is taken from the four corners (their
    median colour: black on most cameras, white on some datasets). Pixels
    whose colour differs from it by more than ``tolerance`` (8-bit scale,
    largest channel difference) are foreground; the circle is centred on the
    foreground's extent (the longest runs of consecutive rows and columns
    holding foreground, so that isolated specks do not count) with half its
    larger side as radius, shrunk by
    ``margin`` pixels to drop the lens rim. The extent, unlike the area, is
    not fooled by sky as bright as the surround touching part of the rim. When the corners
    are not a uniform background (an ordinary, non-fisheye image), the whole
    image is the ROI.

    Parameters
    ----------
    image : (M, N, 3) array_like
        RGB image (uint8, uint16 or float in [0, 1]).
    tolerance : float
        Colour distance from the background, on the 8-bit scale.
    margin : int
        Pixels removed inside the fitted circle's edge (>= 0).
    channel_axis : int

    Returns
    -------
    (M, N) ndarray of bool

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import lens_roi
    >>> yy, xx = np.mgrid[:41, :41]
    >>> img = np.zeros((41, 41, 3), np.uint8)
    >>> img[(yy - 20) ** 2 + (xx - 20) ** 2 <= 18 ** 2] = 120
    >>> roi = lens_roi(img, margin=0)
    >>> bool(roi[20, 20]), bool(roi[0, 0]), abs(int(roi.sum()) - int(np.pi * 18 ** 2)) < 40
    (True, False, True)
    """
    a = _unit_rgb(image, channel_axis).astype(np.float32)
    margin = int_param("margin", margin, 0, 2**31)
    tolerance = float_param("tolerance", tolerance, 0.0)
    h, w = a.shape[:2]
    full = np.ones((h, w), dtype=bool)
    c = max(1, min(h, w) // 32)
    if h < 4 or w < 4:
        return full
    corners = np.concatenate(
        [a[:c, :c].reshape(-1, 3), a[:c, -c:].reshape(-1, 3), a[-c:, :c].reshape(-1, 3), a[-c:, -c:].reshape(-1, 3)]
    )
    bg = np.median(corners, axis=0)
    if np.max(np.abs(corners - bg)) > tolerance:  # corners are not one background
        return full
    fg = np.max(np.abs(a - bg), axis=2) > tolerance
    # The circle's extent: the longest run of consecutive rows (and columns)
    # holding foreground; isolated specks elsewhere form shorter runs and are
    # ignored. Extremes rather than the area: sky as bright as a white
    # surround can touch part of the rim, but the rim of an upward lens (the
    # horizon) is mostly foreground.
    r0, r1 = _longest_run(fg.any(axis=1))
    c0, c1 = _longest_run(fg.any(axis=0))
    if r1 < r0 or c1 < c0:
        return full
    cy, cx = 0.5 * (r0 + r1), 0.5 * (c0 + c1)
    r = 0.5 * max(r1 - r0, c1 - c0) - margin
    if r <= 0:
        return full
    y, x = np.ogrid[:h, :w]
    out: np.ndarray = (y - cy) ** 2 + (x - cx) ** 2 <= r * r
    return out


def _longest_run(v: np.ndarray) -> tuple[int, int]:
    """First and last index of the longest run of True in ``v`` ((0, -1) if none)."""
    d = np.diff(np.concatenate([[0], v.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    if starts.size == 0:
        return 0, -1
    i = int(np.argmax(ends - starts))
    return int(starts[i]), int(ends[i])


def _roi(roi: Any, image: np.ndarray) -> np.ndarray | None:
    """A validated ROI for a channels-last image: a mask, None or ``"auto"``."""
    if isinstance(roi, str):
        if roi != "auto":
            raise InvalidInputError(f"roi: expected a mask, None or 'auto', got {roi!r}")
        return lens_roi(image)
    m = mask_array(roi, image.shape[:2], "roi")
    if m is not None and not m.any():
        raise InvalidInputError("roi: covers no pixel")
    return m


# ---------------------------------------------------- simplification and SRM


def simplify(
    image: Any,
    invariant: str | None = "affine",
    *,
    transform: Literal["exponential"] | None = "exponential",
    roi: Any = None,
    out_range: tuple[float, float] = (0.0, 255.0),
    window: int | None = None,
    channel_axis: int = -1,
) -> np.ndarray:
    """The paper's image simplification: a colour invariant, then the ET.

    Parameters
    ----------
    image : (M, N, 3) array_like
        RGB image (uint8, uint16 or float in [0, 1]).
    invariant : str or None
        One of :data:`chromaseg.color.INVARIANTS`, or None / ``"rgb"`` for
        the image itself. Default ``"affine"`` (the paper's choice, Table 3).
    transform : {"exponential", None}
        The exponential transform (:func:`chromaseg.color.exponential_transform`)
        or none.
    roi : (M, N) array_like of bool, ``"auto"`` or None
        Valid pixels (the lens circle; ``"auto"`` detects it with
        :func:`lens_roi`). Every per-image statistic (the invariant's means,
        deviations, ranks; the ET's extremes) uses only these pixels.
    out_range : (float, float)
        The ET's output range (I'_min, I'_max).
    window : int, optional
        Local window of ``affine`` / ``a1a2a3`` (see
        :func:`chromaseg.color.invariant`).
    channel_axis : int

    Returns
    -------
    (M, N, K) ndarray of float32
        K = 3, or 2 for the 2-channel invariants. With the ET the values
        lie in ``out_range``; without it, the invariant's own values (or
        the image as float32 for ``"rgb"``).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import simplify
    >>> img = np.random.default_rng(0).integers(0, 256, (8, 8, 3), dtype=np.uint8)
    >>> s = simplify(img)
    >>> s.shape, s.dtype, float(s.min()) >= 0, float(s.max()) <= 255
    ((8, 8, 3), dtype('float32'), True, True)
    """
    a = color_image(image, channel_axis)
    m = _roi(roi, a)
    if invariant is None or (isinstance(invariant, str) and invariant.lower() == "rgb"):
        src = as_array(image, "image")
        x = np.moveaxis(src, channel_axis, -1).astype(np.float32)
        if src.dtype.kind == "f":
            x = x * 255.0
        elif src.dtype == np.uint16:
            x = x / 257.0
    else:
        x = color.invariant(a, invariant, m, window=window).astype(np.float32, copy=False)
    if transform is None:
        return x
    if transform != "exponential":
        raise InvalidInputError(f"transform: expected 'exponential' or None, got {transform!r}")
    out = color.exponential_transform(x, out_range=out_range, mask=m)
    return out.astype(np.float32, copy=False)


def segment(
    image: Any,
    invariant: str | None = "affine",
    *,
    transform: Literal["exponential"] | None = "exponential",
    roi: Any = None,
    q: float = 32.0,
    min_size: int | float = 0,
    scale: int = 1,
    window: int | None = None,
    channel_axis: int = -1,
) -> regions.SRMResult:
    """Simplify (:func:`simplify`) and segment with SRM (Q = ``q``).

    The simplified image is quantised to 256 levels over ``(0, 255)`` (the
    ET's output range) -- or over its own range without the ET -- and
    segmented by :func:`chromaseg.regions.srm` with the paper's ln(6n²).
    ``min_size`` > 0 merges smaller regions into their most similar
    neighbour (SRM's ``small_regions="sorted"`` pass).

    ``scale`` = 2 or 4 (chromaseg's option) segments the simplified image
    reduced by a Gaussian pyramid (:func:`chromaseg.pyramid.pyr_down`, once
    or twice) and returns its labels repeated back to full size: SRM, the
    costliest stage, then runs on a quarter (a sixteenth) of the pixels.
    The simplification stays at full resolution: reducing the RGB frame
    first and simplifying the reduced frame is faster but scored 0.4 points
    of accuracy lower on the fisheye frames (the ET is not linear).
    ``min_size`` counts reduced pixels; the returned ``means`` are those of
    the reduced image.

    Returns
    -------
    chromaseg.regions.SRMResult

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import segment
    >>> img = np.zeros((6, 8, 3), np.uint8); img[:, 4:] = (90, 160, 230)
    >>> segment(img, invariant=None).n_regions
    2
    """
    if isinstance(scale, bool) or scale not in (1, 2, 4):
        raise InvalidInputError(f"scale: expected 1, 2 or 4, got {scale!r}")
    s = simplify(image, invariant, transform=transform, roi=roi, window=window, channel_axis=channel_axis)
    h, w = s.shape[:2]
    for _ in range({1: 0, 2: 1, 4: 2}[scale]):
        s = pyramid.pyr_down(s, channel_axis=-1)
    if transform is None:
        lo, hi = float(s.min()), float(s.max())
        if hi <= lo:
            hi = lo + 1.0
        rng = (lo, hi)
    else:
        rng = (0.0, 255.0)
    kw: dict[str, Any] = {}
    if min_size:
        kw = {"min_size": min_size, "small_regions": "sorted"}
    seg = regions.srm(s, q, data_range=rng, **kw)
    if scale == 1:
        return seg
    lab = np.repeat(np.repeat(seg.labels, scale, axis=0), scale, axis=1)[:h, :w]
    return regions.SRMResult(labels=np.ascontiguousarray(lab), means=seg.means)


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


def _unit_rgb(image: Any, channel_axis: int) -> np.ndarray:
    """The image as uint8 RGB, channels last."""
    src = as_array(image, "image")
    a = color_image(src, channel_axis)
    if a.dtype == np.uint8:
        return np.ascontiguousarray(a)
    if src.dtype == np.uint16:
        return np.ascontiguousarray((a.astype(np.uint32) * 255 + 32767) // 65535).astype(np.uint8)
    x = np.moveaxis(src, channel_axis, -1).astype(np.float64)
    unit_range(x, "image")
    return np.ascontiguousarray(np.clip(np.rint(x * 255.0), 0, 255).astype(np.uint8))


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


# -------------------------------------------------------------- classifiers


def bhattacharyya(a: Any, b: Any) -> np.ndarray:
    """Bhattacharyya coefficients of every pair of rows, as one product.

    ``a`` and ``b`` hold square-rooted normalised histograms (rows of
    :attr:`RegionDescriptors.hist`), so BC = ``a @ b.T``, clipped to
    [0, 1] against rounding. Bins that are zero in every row of ``a`` are
    skipped (region histograms are sparse), which gives the same result.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import bhattacharyya
    >>> p = np.sqrt(np.array([[0.5, 0.5, 0.0], [0.0, 0.0, 1.0]], np.float32))
    >>> bhattacharyya(p, p).round(3)
    array([[1., 0.],
           [0., 1.]], dtype=float32)
    """
    x = real_array(a, "a", ndim=2, dtype=np.float32)
    y = real_array(b, "b", ndim=2, dtype=np.float32)
    if x.shape[1] != y.shape[1]:
        raise InvalidInputError(f"a, b: expected 2-D arrays with the same number of bins, got {x.shape} and {y.shape}")
    return _bc_t(x, y.T)


def _bc_t(x: np.ndarray, yt: np.ndarray) -> np.ndarray:
    """``x @ yt`` clipped to [0, 1], over the bins that are nonzero in ``x``
    only (``yt`` is (bins, N), ideally C-contiguous so rows gather fast)."""
    cols = np.flatnonzero(x.any(axis=0))
    if cols.size < x.shape[1] // 2:
        s = x[:, cols] @ yt[cols]
    else:
        s = x @ yt
    np.clip(s, 0.0, 1.0, out=s)
    out: np.ndarray = s
    return out


def _topk_mean(s: np.ndarray, k: int) -> np.ndarray:
    if s.shape[1] == 0:
        return np.zeros(s.shape[0], np.float64)
    k = min(k, s.shape[1])
    part = np.partition(s, s.shape[1] - k, axis=1)[:, s.shape[1] - k :]
    out: np.ndarray = part.astype(np.float64).mean(axis=1)
    return out


def _k(k: Any) -> int:
    return int_param("k", k, 1, MAX_K)


#: Largest K of MSRC / KNN.
MAX_K = 10_000


def msrc(similarity_sky: Any, similarity_other: Any, k: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """The MSRC rule (paper Algorithm 1, eq. 7).

    For every test region, the score of each class is the mean of its K
    largest similarities to that class's learning regions (all of them when
    a class has fewer than K); the region is sky when
    ``score_sky >= score_other`` (ties go to sky, as the paper's ``≥``).
    With K = 1 this is the 1-nearest-neighbour rule.

    Parameters
    ----------
    similarity_sky, similarity_other : (R, Ns) and (R, No) array_like
        Similarities of the R test regions to the sky and non-sky regions.
    k : int

    Returns
    -------
    sky : (R,) ndarray of bool
    scores : (R, 2) ndarray of float64
        (score_sky, score_other).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import msrc
    >>> sky, sc = msrc([[0.9, 0.2, 0.1]], [[0.8, 0.7, 0.6]], k=2)
    >>> bool(sky[0]), sc.round(3).tolist()
    (False, [[0.55, 0.75]])
    """
    k = _k(k)
    s1 = real_array(similarity_sky, "similarity_sky", ndim=2, dtype=np.float32)
    s0 = real_array(similarity_other, "similarity_other", ndim=2, dtype=np.float32)
    if s1.shape[0] != s0.shape[0]:
        raise InvalidInputError("similarity_sky, similarity_other: expected 2-D arrays with the same rows")
    if s1.shape[1] == 0 or s0.shape[1] == 0:
        raise DatabaseError("database: MSRC needs learning regions of both classes")
    scores = np.stack([_topk_mean(s1, k), _topk_mean(s0, k)], axis=1)
    return scores[:, 0] >= scores[:, 1], scores


def knn(similarity: Any, sky: Any, k: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """K-nearest-neighbour vote with the same similarity (the paper's baseline).

    The K most similar learning regions, pooled over both classes, vote; a
    tied vote (even K) goes to the class with the larger summed similarity
    among the K, then to sky.

    Parameters
    ----------
    similarity : (R, N) array_like
        Similarities of the test regions to all learning regions.
    sky : (N,) array_like of bool
        Class of each learning region.
    k : int

    Returns
    -------
    sky : (R,) ndarray of bool
    scores : (R, 2) ndarray of float64
        Fraction of the K votes for sky and for not-sky.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import knn
    >>> out, sc = knn([[0.9, 0.8, 0.1]], [True, False, False], k=3)
    >>> bool(out[0]), sc.round(3).tolist()
    (False, [[0.333, 0.667]])
    """
    k = _k(k)
    s = real_array(similarity, "similarity", ndim=2, dtype=np.float32)
    y = as_array(sky, "sky")
    if y.dtype != np.bool_:
        raise InvalidDtypeError(f"sky: expected a boolean array, got dtype {y.dtype}")
    if s.ndim != 2 or y.ndim != 1 or s.shape[1] != y.size:
        raise InvalidInputError("similarity, sky: expected (R, N) similarities and N labels")
    if y.size == 0:
        raise DatabaseError("database: KNN needs at least one learning region")
    k = min(k, y.size)
    idx = np.argpartition(s, y.size - k, axis=1)[:, y.size - k :]
    top = np.take_along_axis(s, idx, axis=1).astype(np.float64)
    vote = y[idx]
    n_sky = vote.sum(axis=1)
    w_sky = np.where(vote, top, 0.0).sum(axis=1)
    w_oth = np.where(vote, 0.0, top).sum(axis=1)
    out = (2 * n_sky > k) | ((2 * n_sky == k) & (w_sky >= w_oth))
    scores = np.stack([n_sky / k, 1.0 - n_sky / k], axis=1)
    return out, scores


# -------------------------------------------------------- learning database

#: Format name recorded in every database / model file.
FORMAT = "chromaseg-sky"
#: Version of the file format written by this release (files of a newer
#: version are refused). Version 2 adds the model's ROI policy (header
#: ``roi_policy`` and the optional ``roi_mask`` member); version-1 models
#: load with the policy ``"none"``.
FORMAT_VERSION = 2

#: ROI policies a model can remember (:attr:`SkyClassifier.roi_policy`).
ROI_POLICIES = ("none", "auto", "mask")


def region_targets(
    labels: Any, mask: Any, roi: Any = None, *, purity: float = 0.9, min_pixels: int = 20
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The learning label of every region of a labelled image.

    A region is sky when most of its pixels inside ``roi`` are sky in
    ``mask``. It is kept for learning when its majority class holds at
    least ``purity`` of those pixels (mixed regions are left out) and it has
    at least ``min_pixels`` of them.

    Returns
    -------
    sky : (R,) ndarray of bool
    keep : (R,) ndarray of bool
    fraction : (R,) ndarray of float64
        Sky fraction of each region's valid pixels (0 for empty regions).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import region_targets
    >>> lab = np.array([[0, 0, 1, 1, 1, 1]]); sky = np.array([[1, 1, 1, 0, 0, 0]], bool)
    >>> region_targets(lab, sky, purity=0.7, min_pixels=1)[:2]
    (array([ True, False]), array([ True,  True]))
    """
    lab, n = label_image(labels)
    t = mask_array(mask, (lab.shape[0], lab.shape[1]), "mask")
    if t is None:
        raise InvalidInputError("mask: expected an (M, N) boolean array, got None")
    r = mask_array(roi, (lab.shape[0], lab.shape[1]), "roi")
    purity = float_param("purity", purity, 0.5, 1.0)
    min_pixels = int_param("min_pixels", min_pixels, 0, 2**62)
    total, pos = metrics._region_counts(lab, t, r, n)
    frac = np.divide(pos, total, out=np.zeros(total.size), where=total > 0)
    sky = (total > 0) & (2 * pos >= total)
    keep = (total >= max(1, min_pixels)) & (np.maximum(frac, 1.0 - frac) >= purity)
    return sky, keep, frac


def _header_bytes(header: dict[str, Any]) -> np.ndarray:
    return np.frombuffer(json.dumps(header, sort_keys=True).encode("utf-8"), dtype=np.uint8)


@dataclass
class LearningDatabase:
    """The learning regions of both classes for one descriptor.

    ``hist`` holds the square-rooted normalised histograms (one row per
    region), ``sky`` their class, ``sizes`` their pixel counts and
    ``source`` the index of the image each came from. The descriptor's name
    and parameters (``params``) are recorded; a database can only be used
    with the same descriptor and parameters.

    File format (:meth:`save`): an uncompressed ``.npz`` (a zip of ``.npy``
    arrays, read with ``allow_pickle=False``, so loading never executes
    code) holding ``header`` (UTF-8 JSON as uint8: ``format``
    = :data:`FORMAT`, ``version`` = :data:`FORMAT_VERSION`, ``kind``,
    ``descriptor``, ``params``, ``n_bins``, ``n_regions``, the writing
    ``chromaseg`` version), ``hist`` (float32), ``sky`` (bool), ``sizes``
    (int64) and ``source`` (int64). A model file (:meth:`SkyClassifier.save`)
    adds the classifier settings to the header and ``refine_table``.
    """

    descriptor: str
    params: dict[str, Any]
    hist: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), np.float32))
    sky: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    sizes: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    source: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    def __post_init__(self) -> None:
        self.descriptor = descriptor_info(self.descriptor).name
        self.hist = np.ascontiguousarray(self.hist, dtype=np.float32)
        self.sky = np.asarray(self.sky, dtype=bool)
        self.sizes = np.asarray(self.sizes, dtype=np.int64)
        self.source = np.asarray(self.source, dtype=np.int64)
        n = self.hist.shape[0]
        if self.hist.ndim != 2 or not (self.sky.shape == self.sizes.shape == self.source.shape == (n,)):
            raise DatabaseError("database: hist, sky, sizes and source do not describe the same regions")
        if n and not np.isfinite(self.hist).all():
            raise DatabaseError("database: histograms contain NaN or infinite values")

    def __len__(self) -> int:
        return int(self.hist.shape[0])

    @property
    def n_bins(self) -> int:
        """Bins per region histogram."""
        return int(self.hist.shape[1])

    @property
    def n_sky(self) -> int:
        """Number of sky regions."""
        return int(self.sky.sum())

    @property
    def n_other(self) -> int:
        """Number of non-sky regions."""
        return len(self) - self.n_sky

    def check_compatible(self, descriptor: str, params: dict[str, Any], n_bins: int | None = None) -> None:
        """Raise :class:`DatabaseError` unless built with this descriptor."""
        name = descriptor_info(descriptor).name
        if name != self.descriptor or _canon(params) != _canon(self.params):
            raise DatabaseError(
                f"database: built with descriptor {self.descriptor!r} {self.params}, "
                f"used with {name!r} {params}"
            )
        if n_bins is not None and len(self) and n_bins != self.n_bins:
            raise DatabaseError(f"database: has {self.n_bins} bins per region, the descriptor gives {n_bins}")

    def add(self, hist: Any, sky: Any, sizes: Any = None, source: int | Any = 0) -> None:
        """Append learning regions (rows of square-rooted histograms)."""
        h = real_array(hist, "hist", ndim=2, dtype=np.float32)
        if h.size and (h.min() < 0 or h.max() > 1):
            raise InvalidInputError("hist: square-rooted normalised histograms lie in [0, 1]")
        if len(self) and h.shape[1] != self.n_bins:
            raise DatabaseError(f"database: has {self.n_bins} bins per region, got {h.shape[1]}")
        y = as_array(sky, "sky")
        if y.dtype != np.bool_ or y.ndim != 1 or y.size != h.shape[0]:
            raise InvalidInputError(f"sky: expected {h.shape[0]} booleans, got {_describe(y)}")
        n = h.shape[0]
        s = np.zeros(n, np.int64) if sizes is None else real_array(sizes, "sizes", ndim=1, dtype=np.int64)
        src = real_array(np.broadcast_to(as_array(source, "source"), (n,)) if np.ndim(source) == 0 else source,
                         "source", ndim=1, dtype=np.int64)
        if s.size != n or src.size != n:
            raise InvalidInputError(f"sizes, source: expected {n} values each, got {s.size} and {src.size}")
        self.hist = h if not len(self) else np.concatenate([self.hist, h])
        self.sky = np.concatenate([self.sky, y])
        self.sizes = np.concatenate([self.sizes, s])
        self.source = np.concatenate([self.source, src])

    def extend(self, other: LearningDatabase) -> None:
        """Append another database built with the same descriptor."""
        self.check_compatible(other.descriptor, other.params, other.n_bins)
        self.add(other.hist, other.sky, other.sizes, other.source)

    def subset(self, keep: Any) -> LearningDatabase:
        """A new database with the rows selected by ``keep``."""
        k = as_array(keep, "keep")
        if k.dtype == np.bool_:
            if k.shape != (len(self),):
                raise InvalidInputError(f"keep: a boolean selection needs shape ({len(self)},), got {k.shape}")
        elif k.dtype.kind in "ui" and k.ndim == 1:
            if k.size and (int(k.min()) < 0 or int(k.max()) >= len(self)):
                raise InvalidInputError(f"keep: indices must lie in [0, {len(self)}), got [{k.min()}, {k.max()}]")
        else:
            raise InvalidInputError(f"keep: expected a boolean mask or 1-D integer indices, got {_describe(k)}")
        return LearningDatabase(
            self.descriptor, dict(self.params), self.hist[k], self.sky[k], self.sizes[k], self.source[k]
        )

    def header(self) -> dict[str, Any]:
        """The JSON header written by :meth:`save`."""
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "kind": "database",
            "descriptor": self.descriptor,
            "params": _canon(self.params),
            "n_bins": self.n_bins,
            "n_regions": len(self),
            "chromaseg": __version__,
        }

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"hist": self.hist, "sky": self.sky, "sizes": self.sizes, "source": self.source}

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the database (format in the class docstring)."""
        _write(path, self.header(), self._arrays())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> LearningDatabase:
        """Read a database written by :meth:`save` (or a model's database).

        Raises
        ------
        DatabaseError
            Not a chromaseg file, a newer format version, missing or
            inconsistent arrays, a corrupt file.
        """
        header, arrays = _read(path)
        return cls._from(header, arrays)

    @classmethod
    def _from(cls, header: dict[str, Any], arrays: dict[str, np.ndarray]) -> LearningDatabase:
        try:
            db = cls(
                str(header["descriptor"]),
                dict(header["params"]),
                arrays["hist"],
                arrays["sky"],
                arrays["sizes"],
                arrays["source"],
            )
        except KeyError as e:
            raise DatabaseError(f"database: the file lacks {e.args[0]!r}") from None
        except (InvalidInputError, InvalidDtypeError, TypeError, ValueError) as e:
            if isinstance(e, DatabaseError):
                raise
            raise DatabaseError(f"database: {e}") from None
        if len(db) != int(header.get("n_regions", -1)) or (len(db) and db.n_bins != int(header.get("n_bins", -1))):
            raise DatabaseError("database: the header does not match the arrays (truncated or edited file)")
        if arrays["hist"].dtype != np.float32:
            raise DatabaseError(f"database: hist must be float32, got {arrays['hist'].dtype}")
        return db


def _canon(params: dict[str, Any]) -> dict[str, Any]:
    """Parameters as JSON would round-trip them (tuples become lists)."""
    out: dict[str, Any] = json.loads(json.dumps(params, sort_keys=True))
    return out


def _write(path: str | os.PathLike[str], header: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    p = os.fspath(path)
    with open(p, "wb") as f:
        np.savez(f, header=_header_bytes(header), **arrays)  # type: ignore[arg-type]


#: Most bytes of array data a database or model file may declare (1 GiB).
MAX_FILE_BYTES = 1 << 30
#: The arrays a database / model file may hold, and their dtypes.
_MEMBERS = {"header": "u1", "hist": "f4", "sky": "b1", "sizes": "i8", "source": "i8", "refine_table": "f4",
            "roi_mask": "b1"}


def _check_members(p: str, f: Any) -> None:
    """Check every member of the archive before numpy allocates anything:
    known names, ``.npy`` headers of the expected dtype, declared sizes that
    match the stored bytes and stay under :data:`MAX_FILE_BYTES` in total."""
    total = 0
    with zipfile.ZipFile(f) as zf:
        for info in zf.infolist():
            name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
            if name not in _MEMBERS:
                raise DatabaseError(f"{p}: unexpected member {info.filename!r}")
            with zf.open(info) as m:
                version = np.lib.format.read_magic(m)
                if version == (1, 0):
                    shape, fortran, dtype = np.lib.format.read_array_header_1_0(m)
                elif version in ((2, 0), (3, 0)):
                    shape, fortran, dtype = np.lib.format.read_array_header_2_0(m)
                else:
                    raise DatabaseError(f"{p}: member {name!r} has .npy version {version}")
                offset = m.tell()
            if dtype.str.lstrip("<>|=") != _MEMBERS[name] or dtype.fields is not None or dtype.hasobject:
                raise DatabaseError(f"{p}: member {name!r} has dtype {dtype}, expected {np.dtype(_MEMBERS[name])}")
            n = 1
            for d in shape:
                n *= int(d)
            nbytes = n * dtype.itemsize
            total += nbytes
            if nbytes != info.file_size - offset or total > MAX_FILE_BYTES:
                raise DatabaseError(
                    f"{p}: member {name!r} declares shape {shape} ({nbytes} bytes) but stores "
                    f"{info.file_size - offset} bytes (limit {MAX_FILE_BYTES} in all)"
                )


def _read(path: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    p = os.fspath(path)
    with open(p, "rb") as f:
        if f.read(4) != b"PK\x03\x04":
            raise DatabaseError(f"{p}: not a chromaseg database (not an .npz archive)")
        f.seek(0)
        try:
            _check_members(p, f)
            f.seek(0)
            with np.load(f, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except DatabaseError:
            raise
        except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError, TypeError, RuntimeError) as e:
            raise DatabaseError(f"{p}: not a readable chromaseg database ({type(e).__name__}: {e})") from None
    if "header" not in arrays:
        raise DatabaseError(f"{p}: not a chromaseg database (no header)")
    try:
        header = json.loads(arrays.pop("header").tobytes().decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as e:
        raise DatabaseError(f"{p}: corrupt header ({e})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        fmt = header.get("format") if isinstance(header, dict) else type(header).__name__
        raise DatabaseError(f"{p}: not a chromaseg sky database (format {fmt!r})")
    v = header.get("version")
    if not isinstance(v, int) or isinstance(v, bool) or v < 1 or v > FORMAT_VERSION:
        raise DatabaseError(f"{p}: format version {v!r}; this chromaseg reads versions 1..{FORMAT_VERSION}")
    for key, kind in (("descriptor", str), ("params", dict), ("n_bins", int), ("n_regions", int)):
        val = header.get(key)
        if not isinstance(val, kind) or isinstance(val, bool):
            raise DatabaseError(f"{p}: header field {key!r} must be a {kind.__name__}, got {val!r}")
    return header, arrays


# ------------------------------------------------------------- classifier


@dataclass(frozen=True)
class RegionPrediction:
    """Output of :meth:`SkyClassifier.predict_regions`.

    ``labels`` is the segmentation, ``sky[r]`` the class of region r,
    ``scores[r]`` its (sky, other) scores (MSRC: mean similarities; KNN:
    vote fractions), ``counts[r]`` its number of valid pixels and ``roi``
    the valid pixels used (None = all).
    """

    labels: np.ndarray
    sky: np.ndarray
    scores: np.ndarray
    counts: np.ndarray
    roi: np.ndarray | None

    @property
    def mask(self) -> np.ndarray:
        """The region classes as a pixel mask (False outside the ROI)."""
        return _pixel_classes(self.labels, self.sky, self.roi)


def _pixel_classes(
    labels: np.ndarray, sky: np.ndarray, roi: np.ndarray | None, rgb: np.ndarray | None = None,
    table: np.ndarray | None = None, shift: int = 0,
) -> np.ndarray:
    """Native ``sky[labels]`` (through the refinement table when given), False outside ``roi``."""
    lab = np.ascontiguousarray(labels, dtype=np.uint32)
    out: np.ndarray = _core.pixel_classes(lab, np.ascontiguousarray(sky, dtype=bool), roi, rgb, table, shift)
    return out


def block_folds(n: int, folds: int = 5) -> list[np.ndarray]:
    """Split ``range(n)`` into ``folds`` contiguous blocks (test indices).

    Consecutive frames of one walk are nearly identical; random splits would
    put near-copies of a test frame in the training set. Contiguous blocks
    do not (except at block edges).

    Examples
    --------
    >>> from chromaseg.sky import block_folds
    >>> [b.tolist() for b in block_folds(7, 3)]
    [[0, 1], [2, 3], [4, 5, 6]]
    """
    n = int_param("n", n, 2, 2**40)
    folds = int_param("folds", folds, 2, n)
    edges = [i * n // folds for i in range(folds + 1)]
    return [np.arange(edges[i], edges[i + 1]) for i in range(folds)]


_CLASSIFIERS = ("msrc", "knn")


@dataclass(frozen=True)
class _Frame:
    """A labelled image segmented and described once."""

    rgb: np.ndarray
    roi: np.ndarray | None
    truth: np.ndarray
    labels: np.ndarray
    desc: RegionDescriptors
    sky: np.ndarray
    keep: np.ndarray


class SkyClassifier:
    """Sky / not-sky segmentation by region classification (Algorithm 1).

    Parameters
    ----------
    descriptor : str
        Region descriptor, one of :data:`DESCRIPTORS` (default ``"rgb"``,
        the joint 16³ RGB histogram).
    invariant : str or None
        Simplification invariant (default ``"affine"``, the paper's); None
        segments the RGB image.
    transform : {"exponential", None}
        Whether the ET follows the invariant (default yes, the paper's).
    q : float
        SRM coarseness (default 128; the paper's segmentation is Q = 32 at
        full scale).
    min_size : int or float
        Regions smaller than this many (segmented) pixels, or this fraction
        of the image, are merged into their most similar neighbour before
        classification (default 20; 0 is the paper's method).
    scale : {1, 2, 4}
        Segment a Gaussian-pyramid reduction of the simplified image (see
        :func:`segment`; default 2, a quarter of the pixels; 1 is the
        paper's full resolution).
    window : odd int, optional
        Local window of the ``affine`` / ``a1a2a3`` simplification (see
        :func:`chromaseg.color.invariant`); None (default) normalises over
        the whole image, which the ET then makes equivalent to RGB + ET.
    classifier : {"msrc", "knn"}
        The MSRC rule (default) or a KNN vote with the same similarity.
    k : int
        K of the rule (default 5). :meth:`cross_validate` chooses it.
    purity : float
        Learning regions whose majority class holds less than this fraction
        of their pixels are left out of the database (default 0.9).
    min_region : int
        Learning regions need at least this many valid pixels (default 300:
        on the 45 fisheye frames, 100, 200, 300 and 400 score within 0.05
        points of accuracy, and larger regions make a smaller, faster
        database).
    levels : int
        Quantisation levels per colour channel (default 16, the paper's).
    refine : bool
        Learn and apply the pixel refinement (default True): a table
        P(sky | colour, region class) over ``refine_levels``³ RGB bins,
        estimated in :meth:`fit` from the training pixels with the region
        classes of the learning segmentation (majority labels), and applied
        in :meth:`predict` to every pixel with its region's predicted class.
        It corrects pixels that no region boundary separates (sky through
        foliage). Each entry is (sky pixels + 2c) / (pixels + 2) for region
        class c: colours never seen keep their region's class.
    refine_levels : int
        Levels per RGB channel of the refinement table (power of two, 4-64;
        default 64, a 2 x 64³ table of float32, 2 MiB).
    texture_params : dict, optional
        Overrides of :data:`TEXTURE_DEFAULTS`.

    Notes
    -----
    The defaults are chromaseg's, chosen by 5-block cross-validation on the
    45 ``fisheye_gnss`` frames (``docs/evaluation.md``): the refinement,
    a finer SRM (Q = 128) on a half-resolution image, the merging of tiny
    regions and larger learning regions score higher than the paper's
    configuration (accuracy 95.1 % against 93.4 %) and run about 5x faster.
    :meth:`paper` returns the paper's configuration (Q = 32 at full
    resolution, no merging, no refinement, learning regions of 20+ pixels).

    Threads: the native stages use chromaseg's pool; the similarity product
    is numpy's (BLAS). On a machine shared with other busy processes,
    ``OPENBLAS_NUM_THREADS=1`` avoids BLAS threads spinning against each
    other, which made the product 50x slower in our measurements.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import SkyClassifier
    >>> rng = np.random.default_rng(0)
    >>> def frame():
    ...     img = np.empty((32, 32, 3), np.uint8)
    ...     img[:16] = (110, 160, 230); img[16:] = (60, 90, 40)
    ...     img = np.clip(img + rng.normal(0, 6, img.shape), 0, 255).astype(np.uint8)
    ...     sky = np.zeros((32, 32), bool); sky[:16] = True
    ...     return img, sky
    >>> train = [frame() for _ in range(3)]
    >>> clf = SkyClassifier(k=1).fit([i for i, _ in train], [m for _, m in train])
    >>> img, truth = frame()
    >>> float((clf.predict(img) == truth).mean())
    1.0
    """

    def __init__(
        self,
        descriptor: str = "rgb",
        *,
        invariant: str | None = "affine",
        transform: Literal["exponential"] | None = "exponential",
        q: float = 128.0,
        min_size: int | float = 20,
        scale: int = 2,
        window: int | None = None,
        classifier: Literal["msrc", "knn"] = "msrc",
        k: int = 5,
        purity: float = 0.9,
        min_region: int = 300,
        levels: int = 16,
        refine: bool = True,
        refine_levels: int = 64,
        texture_params: dict[str, dict[str, Any]] | None = None,
    ) -> None:
        info = descriptor_info(descriptor)
        if invariant is not None and (not isinstance(invariant, str) or invariant.lower() not in COLOR_DESCRIPTORS):
            raise InvalidInputError(f"invariant: expected None or one of {', '.join(COLOR_DESCRIPTORS)}, got {invariant!r}")
        choice_param("transform", transform, ("exponential", None))
        choice_param("classifier", classifier, _CLASSIFIERS)
        q = float_param("q", q, 0.0, 1e12, low_open=True)
        refine_levels = choice_param("refine_levels", refine_levels, (4, 8, 16, 32, 64))
        levels = int_param("levels", levels, 2, 64)
        purity = float_param("purity", purity, 0.5, 1.0)
        min_region = int_param("min_region", min_region, 1, 2**40)
        ms = float_param("min_size", min_size, 0.0, 2.0**40)
        if not (ms.is_integer() or 0 < ms < 1):
            raise InvalidInputError(f"min_size: expected an int >= 0 or a fraction in (0, 1), got {min_size!r}")
        refine = bool_param("refine", refine)
        if texture_params is not None and (
            not isinstance(texture_params, dict) or any(k not in TEXTURE_DESCRIPTORS for k in texture_params)
            or any(not isinstance(v, dict) for v in texture_params.values())
        ):
            raise InvalidInputError(f"texture_params: expected {{texture name: {{parameter: value}}}}, got {texture_params!r}")
        self.descriptor = info.name
        self.invariant = None if invariant is None or invariant.lower() == "rgb" else invariant.lower()
        self.transform = transform
        self.q = float(q)
        self.min_size = min_size
        self.scale = int(choice_param("scale", scale, (1, 2, 4)))
        if window is not None and (int_param("window", window, 1, 1001) % 2 == 0):
            raise InvalidInputError(f"window: expected None or an odd int >= 1, got {window!r}")
        self.window = None if window is None else int(window)
        self.classifier = classifier
        self.k = _k(k)
        self.purity = float(purity)
        self.min_region = int(min_region)
        self.levels = int(levels)
        self.refine = bool(refine)
        self.refine_levels = int(refine_levels)
        self.texture_params = texture_params
        self.database = LearningDatabase(self.descriptor, self.descriptor_params())
        self.refine_table: np.ndarray | None = None
        #: How :meth:`fit` was told to find the valid pixels, used by default
        #: in :meth:`predict` / :meth:`predict_regions`: ``"none"`` (the whole
        #: image), ``"auto"`` (:func:`lens_roi` on each frame) or ``"mask"``
        #: (:attr:`roi_mask`, one fixed lens mask).
        self.roi_policy: str = "none"
        self.roi_mask: np.ndarray | None = None
        self._refine_counts = np.zeros((2, 2, 0), np.float64)

    @classmethod
    def paper(cls, descriptor: str = "rgb", **overrides: Any) -> SkyClassifier:
        """The paper's configuration: affine + ET, SRM Q = 32 at full
        resolution, no small-region merging, MSRC with K = 5 against
        learning regions of 20+ pixels, no pixel refinement."""
        kw: dict[str, Any] = {"q": 32.0, "min_size": 0, "scale": 1, "min_region": 20, "refine": False}
        kw.update(overrides)
        return cls(descriptor, **kw)

    # -- parameters -------------------------------------------------------

    def descriptor_params(self) -> dict[str, Any]:
        """The descriptor's parameters as the database records them."""
        info = descriptor_info(self.descriptor)
        p: dict[str, Any] = {}
        if "color" in info.kinds:
            p["levels"] = self.levels
        for part in info.parts:
            if part in TEXTURE_DESCRIPTORS:
                tp = dict(TEXTURE_DEFAULTS[part])
                if self.texture_params:
                    tp.update(self.texture_params.get(part, {}))
                p[part] = tp
        return _canon(p)

    def settings(self) -> dict[str, Any]:
        """Every constructor argument, as saved in a model file."""
        return _canon(
            {
                "descriptor": self.descriptor,
                "invariant": self.invariant,
                "transform": self.transform,
                "q": self.q,
                "min_size": self.min_size,
                "scale": self.scale,
                "window": self.window,
                "classifier": self.classifier,
                "k": self.k,
                "purity": self.purity,
                "min_region": self.min_region,
                "levels": self.levels,
                "refine": self.refine,
                "refine_levels": self.refine_levels,
                "texture_params": self.texture_params,
            }
        )

    def __repr__(self) -> str:
        s = ", ".join(f"{k}={v!r}" for k, v in self.settings().items())
        return f"SkyClassifier({s}; {len(self.database)} learning regions)"

    # -- stages -----------------------------------------------------------

    def _prepare(self, image: Any, roi: Any) -> tuple[np.ndarray, np.ndarray | None]:
        rgb = _unit_rgb(image, -1)
        if rgb.shape[0] * rgb.shape[1] == 0:
            raise InvalidInputError("image: is empty")
        if isinstance(roi, str) and roi == "model":
            if self.roi_policy == "auto":
                roi = "auto"
            elif self.roi_policy == "mask":
                assert self.roi_mask is not None
                if self.roi_mask.shape != rgb.shape[:2]:
                    raise InvalidInputError(
                        f"image: the model's stored ROI mask is {self.roi_mask.shape}, the image "
                        f"{rgb.shape[:2]}; pass roi= explicitly for images of another size"
                    )
                roi = self.roi_mask
            else:
                roi = None
        return rgb, _roi(roi, rgb)

    def _remember_rois(self, rois: Any) -> None:
        """Record the ROI policy of :meth:`fit`: none, ``"auto"`` or one mask
        (a list of identical masks counts as one; differing per-image masks
        leave the policy at ``"none"``: pass ``roi=`` to :meth:`predict`)."""
        policy, mask = "none", None
        if isinstance(rois, str):
            policy = "auto"
        elif rois is not None:
            items = [rois] if isinstance(rois, np.ndarray) and rois.ndim == 2 else list(rois)
            if items and all(isinstance(r, str) for r in items):
                policy = "auto"
            elif items and all(r is not None and not isinstance(r, str) for r in items):
                first = np.asarray(items[0]) != 0
                if all(np.array_equal(np.asarray(r) != 0, first) for r in items[1:]):
                    policy, mask = "mask", np.ascontiguousarray(first)
        self.roi_policy, self.roi_mask = policy, mask

    def _segment(self, rgb: np.ndarray, roi: np.ndarray | None) -> np.ndarray:
        seg = segment(
            rgb,
            self.invariant,
            transform=self.transform,
            roi=roi,
            q=self.q,
            min_size=self.min_size,
            scale=self.scale,
            window=self.window,
        )
        return seg.labels

    def _describe(self, rgb: np.ndarray, labels: np.ndarray, roi: np.ndarray | None) -> RegionDescriptors:
        return region_descriptors(
            rgb, labels, self.descriptor, roi=roi, levels=self.levels, texture_params=self.texture_params
        )

    def _bins(self, rgb: np.ndarray) -> np.ndarray:
        shift = 8 - int(np.log2(self.refine_levels))
        q = (rgb >> np.uint8(shift)).astype(np.uint32)
        s = np.uint32(8 - shift)
        out: np.ndarray = (q[..., 0] << (2 * s)) | (q[..., 1] << s) | q[..., 2]
        return out

    # -- learning ---------------------------------------------------------

    def fit(
        self, images: Iterable[Any], masks: Iterable[Any], rois: Any = None, *, append: bool = False
    ) -> SkyClassifier:
        """Build the learning database (and refinement table) from labelled images.

        Each image is segmented as in :meth:`predict`; its regions take the
        class of their mask majority inside the ROI, and regions that are
        mixed beyond ``purity`` or smaller than ``min_region`` are left out.

        Parameters
        ----------
        images : iterable of (M, N, 3) array_like
        masks : iterable of (M, N) array_like of bool
            True (or nonzero) = sky.
        rois : None, one mask, ``"auto"`` or one per image
            Also remembered as the model's :attr:`roi_policy` (saved with
            it): :meth:`predict` then uses the same rule by default.
        append : bool
            Add to the current database instead of replacing it (the ROI
            policy is kept).

        Returns
        -------
        self

        Raises
        ------
        InvalidInputError
            No image, unequal numbers of images and masks, shape mismatches.
        DatabaseError
            After learning, one class has no region (e.g. only all-sky
            images); MSRC needs both.
        """
        imgs = list(images)
        msks = list(masks)
        if not imgs:
            raise InvalidInputError("images: no image to learn from")
        if len(imgs) != len(msks):
            raise InvalidInputError(f"masks: expected {len(imgs)} masks, got {len(msks)}")
        roi_list = _roi_list(rois, len(imgs))
        self._learn((self._frame(img, m, r) for img, m, r in zip(imgs, msks, roi_list)), append=append)
        if not append:
            self._remember_rois(rois)
        return self

    def _frame(self, image: Any, mask: Any, roi: Any) -> _Frame:
        rgb, r = self._prepare(image, roi)
        truth = mask_array(mask, rgb.shape[:2], "masks")
        assert truth is not None
        labels = self._segment(rgb, r)
        d = self._describe(rgb, labels, r)
        sky, keep, _ = region_targets(labels, truth, r, purity=self.purity, min_pixels=self.min_region)
        return _Frame(rgb, r, truth, labels, d, sky, keep)

    def _learn(self, frames: Iterable[_Frame], *, append: bool = False) -> None:
        db = LearningDatabase(self.descriptor, self.descriptor_params()) if not append else self.database
        start = int(db.source.max()) + 1 if len(db) else 0
        b = self.refine_levels**3
        counts = np.zeros((2, 2, b)) if not append or self._refine_counts.shape[2] != b else self._refine_counts
        for i, f in enumerate(frames):
            db.add(f.desc.hist[f.keep], f.sky[f.keep], f.desc.counts[f.keep], start + i)
            if self.refine:
                region_sky = f.sky[f.labels]
                bins = self._bins(f.rgb)
                sel = np.ones(f.truth.shape, bool) if f.roi is None else f.roi
                for c in (0, 1):
                    s = sel & (region_sky == bool(c))
                    counts[c, 1] += np.bincount(bins[s], weights=f.truth[s], minlength=b)
                    counts[c, 0] += np.bincount(bins[s], minlength=b)
        self.database = db
        self._refine_counts = counts
        if self.refine:
            # A prior of weight 2 on the region's class: an unseen colour keeps
            # the region's class, a single contrary pixel does not flip it.
            prior = np.array([[0.0], [2.0]])
            self.refine_table = ((counts[:, 1] + prior) / (counts[:, 0] + 2.0)).astype(np.float32)
        if len(db) == 0:
            raise DatabaseError(
                f"fit: no learning region passed the filters (purity >= {self.purity} of one class inside the ROI, "
                f"at least min_region = {self.min_region} pixels); lower them, or check the masks and the "
                "segmentation (a coarse one leaves only mixed regions)"
            )
        self._check_database()

    def _check_database(self) -> None:
        db = self.database
        if len(db) == 0:
            raise DatabaseError("database: empty; fit the classifier (or load a model) first")
        if self.classifier == "msrc" and (db.n_sky == 0 or db.n_other == 0):
            raise DatabaseError(
                f"database: MSRC needs both classes, got {db.n_sky} sky and {db.n_other} non-sky regions "
                "(learn from images with and without sky)"
            )

    # -- prediction -------------------------------------------------------

    def _split(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The database's histograms transposed (bins, N) -- all, sky, other --
        cached until the database changes."""
        db = self.database
        c = getattr(self, "_split_cache", None)
        if c is None or c[0] is not db.hist or c[1] is not db.sky:
            t = np.ascontiguousarray(db.hist.T)
            c = (db.hist, db.sky, t, np.ascontiguousarray(t[:, db.sky]), np.ascontiguousarray(t[:, ~db.sky]))
            self._split_cache = c
        return c[2], c[3], c[4]

    def _classify(self, hist: np.ndarray, k: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        kk = self.k if k is None else k
        every, sky_t, other_t = self._split()
        x = np.ascontiguousarray(hist, dtype=np.float32)
        if self.classifier == "msrc":
            return msrc(_bc_t(x, sky_t), _bc_t(x, other_t), kk)
        return knn(_bc_t(x, every), self.database.sky, kk)

    def predict_regions(self, image: Any, roi: Any = "model") -> RegionPrediction:
        """Segment the image and classify every region.

        Parameters
        ----------
        image : (M, N, 3) array_like
            RGB image (uint8, uint16 or float in [0, 1]).
        roi : (M, N) array_like of bool, ``"auto"``, None or ``"model"``
            Valid pixels (None: the whole image; ``"auto"``: :func:`lens_roi`).
            The default ``"model"`` applies the ROI rule the model was
            trained with (:attr:`roi_policy`); an explicit value overrides it.

        Returns
        -------
        RegionPrediction
            Regions without valid pixels are not-sky with scores (0, 0).

        Raises
        ------
        DatabaseError
            The classifier has not learned anything.
        InvalidInputError
            Bad image or ROI (including a ROI that covers no pixel, and an
            image of another size than the model's stored ROI mask).
        """
        self._check_database()
        rgb, r = self._prepare(image, roi)
        return self._predict_regions(rgb, r)

    def _predict_regions(self, rgb: np.ndarray, r: np.ndarray | None) -> RegionPrediction:
        labels = self._segment(rgb, r)
        d = self._describe(rgb, labels, r)
        self.database.check_compatible(self.descriptor, self.descriptor_params(), d.hist.shape[1])
        valid = d.counts > 0
        sky = np.zeros(d.n_regions, bool)
        scores = np.zeros((d.n_regions, 2))
        if valid.any():
            s, sc = self._classify(d.hist[valid])
            sky[valid] = s
            scores[valid] = sc
        return RegionPrediction(labels=labels, sky=sky, scores=scores, counts=d.counts, roi=r)

    def predict(self, image: Any, roi: Any = "model") -> np.ndarray:
        """The sky mask of an image: True = sky, False elsewhere and outside the ROI.

        See :meth:`predict_regions` for the arguments. With ``refine``, each
        pixel's class is then read from the refinement table at its colour
        and its region's class.
        """
        self._check_database()
        rgb, r = self._prepare(image, roi)
        pred = self._predict_regions(rgb, r)
        return self._finish(rgb, pred)

    def _finish(self, rgb: np.ndarray, pred: RegionPrediction) -> np.ndarray:
        if not self.refine or self.refine_table is None:
            return pred.mask
        t = self.refine_table
        c = getattr(self, "_refine_cache", None)
        if c is None or c[0] is not t:
            c = (t, np.ascontiguousarray((t > 0.5).ravel()))
            self._refine_cache = c
        shift = 8 - int(np.log2(self.refine_levels))
        return _pixel_classes(pred.labels, pred.sky, pred.roi, rgb, c[1], shift)

    # -- model selection --------------------------------------------------

    def cross_validate(
        self,
        images: Sequence[Any],
        masks: Sequence[Any],
        rois: Any = None,
        *,
        k_values: Iterable[int] = range(1, 11),
        folds: int = 5,
    ) -> dict[int, Any]:
        """Scores of every K by cross-validation over contiguous blocks.

        The images are split into ``folds`` contiguous blocks
        (:func:`block_folds`); for each block, a database is learned from
        the others and the block's images are classified with every K.
        Segmentations and descriptors are computed once per image.

        Returns
        -------
        dict
            K -> :class:`chromaseg.metrics.SegmentationScores` over all
            test images (mean per image, and pooled).
        """
        imgs = list(images)
        msks = list(masks)
        if len(imgs) != len(msks):
            raise InvalidInputError(f"masks: expected {len(imgs)} masks, got {len(msks)}")
        ks = [_k(k) for k in k_values]
        if not ks:
            raise InvalidInputError("k_values: no K to try")
        roi_list = _roi_list(rois, len(imgs))
        frames = [self._frame(img, m, r) for img, m, r in zip(imgs, msks, roi_list)]
        preds: dict[int, list[np.ndarray]] = {k: [] for k in ks}
        saved = (self.database, self.refine_table, self._refine_counts)
        try:
            for test in block_folds(len(imgs), folds):
                held = set(test.tolist())
                self._learn(f for i, f in enumerate(frames) if i not in held)
                self._check_database()
                for i in test:
                    f = frames[i]
                    valid = f.desc.counts > 0
                    for k in ks:
                        sky = np.zeros(f.desc.n_regions, bool)
                        if valid.any():
                            sky[valid] = self._classify(f.desc.hist[valid], k)[0]
                        rp = RegionPrediction(f.labels, sky, np.zeros((f.desc.n_regions, 2)), f.desc.counts, f.roi)
                        preds[k].append(self._finish(f.rgb, rp))
        finally:
            self.database, self.refine_table, self._refine_counts = saved
        truths = [f.truth for f in frames]
        rs = [f.roi for f in frames]
        return {k: metrics.segmentation_scores(preds[k], truths, rs) for k in ks}

    def choose_k(
        self,
        images: Sequence[Any],
        masks: Sequence[Any],
        rois: Any = None,
        *,
        k_values: Iterable[int] = range(1, 11),
        folds: int = 5,
        score: str = "mcc",
    ) -> int:
        """Set ``k`` to the best K of :meth:`cross_validate` (by mean ``score``;
        ties go to the smaller K) and return it."""
        res = self.cross_validate(images, masks, rois, k_values=k_values, folds=folds)
        if score not in ("recall", "precision", "f1", "accuracy", "mcc"):
            raise InvalidInputError(f"score: expected recall, precision, f1, accuracy or mcc, got {score!r}")
        best = max(res, key=lambda k: (getattr(res[k], score), -k))
        self.k = best
        return best

    # -- persistence ------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the model: settings, database and refinement table.

        The file is a :class:`LearningDatabase` file whose header also holds
        ``kind = "model"`` and ``settings``; it loads without pickle.
        """
        self._check_database()
        header = self.database.header()
        header["kind"] = "model"
        header["settings"] = self.settings()
        header["roi_policy"] = self.roi_policy
        arrays = self.database._arrays()
        if self.refine_table is not None:
            arrays["refine_table"] = self.refine_table
        if self.roi_mask is not None:
            arrays["roi_mask"] = self.roi_mask
        _write(path, header, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SkyClassifier:
        """Read a model written by :meth:`save`.

        Raises
        ------
        DatabaseError
            Not a chromaseg model (a bare database, another format or a
            newer version), corrupt or inconsistent contents.
        """
        header, arrays = _read(path)
        if header.get("kind") != "model" or not isinstance(header.get("settings"), dict):
            raise DatabaseError(f"{os.fspath(path)}: a learning database, not a model; use LearningDatabase.load")
        try:
            clf = cls(**header["settings"])
        except (TypeError, ValueError) as e:  # InvalidInputError / InvalidDtypeError included
            raise DatabaseError(f"{os.fspath(path)}: invalid model settings ({e})") from None
        db = LearningDatabase._from(header, arrays)
        try:
            db.check_compatible(clf.descriptor, clf.descriptor_params())
        except (TypeError, ValueError) as e:
            if isinstance(e, DatabaseError):
                raise
            raise DatabaseError(f"{os.fspath(path)}: invalid model ({e})") from None
        clf.database = db
        t = arrays.get("refine_table")
        if clf.refine:
            if t is None or t.shape != (2, clf.refine_levels**3) or t.dtype != np.float32 or not np.isfinite(t).all():
                raise DatabaseError(f"{os.fspath(path)}: missing or malformed refine_table")
            clf.refine_table = t
        policy = header.get("roi_policy", "none")
        if not isinstance(policy, str) or policy not in ROI_POLICIES:
            raise DatabaseError(f"{os.fspath(path)}: roi_policy must be one of {ROI_POLICIES}, got {policy!r}")
        m = arrays.get("roi_mask")
        if (policy == "mask") != (m is not None) or (m is not None and (m.ndim != 2 or not m.any())):
            raise DatabaseError(f"{os.fspath(path)}: roi_policy {policy!r} and the roi_mask member do not agree")
        clf.roi_policy, clf.roi_mask = policy, None if m is None else np.ascontiguousarray(m, dtype=bool)
        return clf


def _roi_list(rois: Any, n: int) -> list[Any]:
    if rois is None or isinstance(rois, str) or (isinstance(rois, np.ndarray) and rois.ndim == 2):
        return [rois] * n
    out = list(rois)
    if len(out) != n:
        raise InvalidInputError(f"rois: expected None, one mask or {n} masks, got {len(out)}")
    return out

