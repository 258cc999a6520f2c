"""Region kernels: Statistical Region Merging, the region adjacency graph,
merging on the graph, per-region histograms, connected components,
minor-region removal and seeded region growing.

Label images are ``(M, N)`` integer arrays. For the segmentation kernels
(SRM, the graph, histograms) every value ``0..R-1`` is a region (there is
no background label: exclude pixels with ``mask`` instead). The labels of
:func:`label` and :func:`seeded_region_growing` keep scikit-image's
convention instead: 0 is background (unlabelled), 1.. the components. Labels may have gaps: a label that does not occur is a region of
area 0 with zero statistics and an all-zero histogram. Outputs are
``uint32`` labels, ``int64``/``uint64`` counts and ``float64`` statistics;
histogram matrices are ``float32``. The work runs in chromaseg's thread
pool with the interpreter released.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from . import _core
from ._validate import (
    _describe,
    as_array,
    bool_param,
    channels_last,
    choice_param,
    float_param,
    int_param,
    label_image,
    mask_array,
    sample_dtype,
)
from .errors import InvalidDtypeError, InvalidInputError

__all__ = [
    "FIJI",
    "NIELSEN",
    "SRMResult",
    "srm",
    "quantize",
    "RegionGraph",
    "region_graph",
    "merge_regions",
    "color_histograms",
    "code_histograms",
    "Components",
    "label",
    "remove_small_objects",
    "remove_small_holes",
    "SRG_BOUNDARY",
    "seeded_region_growing",
]

#: Parameters reproducing Fiji's ``SRM_`` plugin and ``dpm-srm`` (grey
#: images): the bound relaxed by 0.1, the reference codes' ln(1/delta) =
#: 2 ln(6n), strict comparison, raster tie order. ``srm(img, 25, **FIJI)``.
FIJI: dict[str, Any] = {"factor": 0.1, "log_delta": "reference", "strict": True, "tie_order": "fiji"}

#: Parameters reproducing Nielsen's ``srg.cpp`` (RGB, Q = 32): 2 ln(6n),
#: strict comparison, its pair order, and its post-pass merging regions
#: smaller than 0.1 % of the image with their left neighbour.
NIELSEN: dict[str, Any] = {
    "log_delta": "reference",
    "strict": True,
    "tie_order": "nielsen",
    "min_size": 0.001,
    "small_regions": "nielsen",
}


def _labels(labels: Any, name: str = "labels") -> np.ndarray:
    """Validate a label image and return it as C-contiguous uint32 (labels
    below :func:`chromaseg._validate.max_regions` of its pixel count)."""
    return label_image(labels, name)[0]


def _n_regions(n_regions: Any) -> int | None:
    if n_regions is None:
        return None
    return int_param("n_regions", n_regions, 1, 2**63 - 1)


# --------------------------------------------------------------------- SRM


@dataclass(frozen=True)
class SRMResult:
    """The partition computed by :func:`srm`.

    Attributes
    ----------
    labels : (M, N) ndarray of uint32
        Region labels ``0..n_regions-1``, numbered in raster order of each
        region's first pixel.
    means : (n_regions, C) ndarray of float64
        Mean of each channel over each region, on the scale of the levels
        the image was segmented in (0..levels-1).
    """

    labels: np.ndarray
    means: np.ndarray

    @property
    def n_regions(self) -> int:
        """Number of regions."""
        return int(self.means.shape[0])

    def mean_image(self) -> np.ndarray:
        """The ``(M, N, C)`` float64 image of region means (``means[labels]``)."""
        return self.means[self.labels]


def quantize(image: Any, levels: int = 256, *, data_range: tuple[float, float] | None = None,
             channel_axis: int | None = -1) -> np.ndarray:
    """Quantise an image to ``levels`` integer levels, as :func:`srm` does.

    ``q = round((v - low) / (high - low) * (levels - 1))``, clipped to
    ``0..levels-1``: ``low`` maps to 0 and ``high`` to ``levels - 1``, so an
    integer-valued image on ``[0, levels - 1]`` is kept exactly.

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        Any real dtype.
    levels : int
        Number of levels, 2 to 65536.
    data_range : (low, high), optional
        Default: (0, 1) for floats, the dtype's full range for integers.
    channel_axis : int or None, optional
        Channel axis of a 3-D image (keyword-only).

    Returns
    -------
    (M, N, C) ndarray of uint16

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.regions import quantize
    >>> quantize(np.array([[0.0, 127.6, 255.0]]), data_range=(0, 255))[..., 0]
    array([[  0, 128, 255]], dtype=uint16)
    """
    a = channels_last(image, channel_axis)
    if data_range is None:
        if a.dtype.kind == "f":
            low, high = 0.0, 1.0
        else:
            info = np.iinfo(a.dtype)
            low, high = float(info.min), float(info.max)
    else:
        try:
            low, high = (float(v) for v in data_range)
        except (TypeError, ValueError) as e:
            raise InvalidInputError(f"data_range: expected (low, high), got {data_range!r}") from e
    a = sample_dtype(a, "image", unit_floats=False)
    return _core.quantize(a, low, high, _levels(levels))


def _levels(levels: Any) -> int:
    return int_param("levels", levels, 2, 65536)


def srm(
    image: Any,
    q: float = 32.0,
    *,
    levels: int | None = None,
    data_range: tuple[float, float] | None = None,
    log_delta: Literal["paper", "reference"] = "paper",
    factor: float = 1.0,
    strict: bool = False,
    tie_order: Literal["fiji", "nielsen"] = "fiji",
    min_size: int | float = 0,
    small_regions: Literal["nielsen", "sorted"] = "nielsen",
    channel_axis: int | None = -1,
) -> SRMResult:
    """Statistical Region Merging (Nock & Nielsen 2004).

    Every 4-connected pixel pair is keyed by its largest channel difference;
    the pairs are sorted by a stable counting sort (O(n + g)) and scanned in
    that order with a union-find. Two regions R, R' merge when, for every
    channel, the squared difference of their means is at most
    ``b²(R) + b²(R')``, with
    ``b²(R) = factor · g² / (2Q|R|) · (min(|R|, g) · ln(|R| + 1) + ln(1/δ))``.

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        Any number of channels. uint8 uses g = 256 levels, uint16 g = 65536;
        float images are quantised to ``levels`` levels over ``data_range``
        (see :func:`quantize`), other integer images must already lie in
        ``0..levels-1``.
    q : float
        Coarseness Q > 0: small Q gives few large regions. Default 32
        (Nielsen's value).
    levels : int, optional
        Number of levels g per channel (default 256; 65536 for uint16).
    data_range : (low, high), optional
        For float images: the range mapped onto the levels (default (0, 1);
        use (0, 255) for an exponential transform's output).
    log_delta : {"paper", "reference"}
        ``"paper"``: δ = 1/(6n²), ln(1/δ) = ln(6n²). ``"reference"``: the
        2 ln(6n) of every reference code (Nielsen, Fiji, dpm-srm).
    factor : float
        Factor on the bound (Fiji and dpm-srm use 0.1, i.e. 10·Q).
    strict : bool
        Use ``<`` as the reference codes do, instead of the paper's ``≤``.
    tie_order : {"fiji", "nielsen"}
        Order of equal keys, which changes the partition. ``"fiji"`` (and
        dpm-srm): pixels in raster order, each pixel's right pair before its
        down pair. ``"nielsen"`` (``srg.cpp``): interior pixels in raster
        order, then the down pairs of the last column, then the right pairs
        of the last row.
    min_size : int or float
        After the scan, merge regions smaller than this many pixels (a float
        in (0, 1) is a fraction of the image: Nielsen uses 0.001). 0: off.
    small_regions : {"nielsen", "sorted"}
        How: ``"nielsen"`` merges a pixel's region with its left
        neighbour's, row by row; ``"sorted"`` walks the sorted pairs again,
        so a small region joins the neighbour most similar along their
        boundary.
    channel_axis : int or None, optional
        Channel axis of a 3-D image (keyword-only).

    Returns
    -------
    SRMResult
        ``labels`` (uint32, raster order), ``n_regions`` and ``means``.

    Raises
    ------
    InvalidInputError
        A parameter is out of range or an integer sample is not below
        ``levels``.
    InvalidDtypeError
        The image is not numeric.

    Notes
    -----
    The union-find keeps the smallest pixel index of a set as its root, as
    Fiji does; region sums are exact (integer levels), unlike Fiji's running
    float means. The merge scan is sequential; keys and the sort run in
    parallel. See ``FIJI`` and ``NIELSEN`` for the reference settings.

    Each calling thread keeps its work buffers (about 24 bytes per pixel of
    the largest image it segmented) for the next call, so that a video
    stream does not pay for fresh memory on every frame.

    References
    ----------
    R. Nock, F. Nielsen, "Statistical region merging", IEEE TPAMI 26(11),
    2004, 1452-1458.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.regions import srm
    >>> img = np.zeros((4, 6, 3), np.uint8); img[:, 3:] = 250
    >>> seg = srm(img)
    >>> seg.n_regions, seg.labels[0]
    (2, array([0, 0, 0, 1, 1, 1], dtype=uint32))
    >>> seg.means[1]
    array([250., 250., 250.])
    """
    a = channels_last(image, channel_axis)
    if levels is None:
        g = 65536 if a.dtype == np.uint16 else 256
    else:
        g = _levels(levels)
    if a.dtype.kind == "f":
        a = quantize(a, g, data_range=data_range, channel_axis=-1)
    elif data_range is not None:
        raise InvalidInputError("data_range: applies to float images only")
    elif a.dtype not in (np.uint8, np.uint16):
        lo, hi = int(a.min()), int(a.max())
        if lo < 0 or hi >= g:
            raise InvalidInputError(f"image: integer samples must lie in [0, {g - 1}], found [{lo}, {hi}]")
        a = a.astype(np.uint16)
    if isinstance(min_size, bool) or not isinstance(min_size, (int, float, np.integer, np.floating)) or not np.isfinite(
        float(min(max(min_size, -1), 2**62))
    ):
        raise InvalidInputError(f"min_size: expected an int or a fraction in (0, 1), got {min_size!r}")
    if isinstance(min_size, (float, np.floating)) and not float(min_size).is_integer():
        if not 0.0 < min_size < 1.0:
            raise InvalidInputError(f"min_size: a float must be a fraction in (0, 1), got {min_size!r}")
        min_pixels = int(np.floor(float(min_size) * a.shape[0] * a.shape[1]))
    else:
        if min_size < 0:
            raise InvalidInputError(f"min_size: must be >= 0, got {min_size!r}")
        min_pixels = int(min_size)
    q = float_param("q", q, 0.0, 1e12, low_open=True)
    factor = float_param("factor", factor, 0.0, 1e12, low_open=True)
    strict = bool_param("strict", strict)
    labels, means = _core.srm(
        a, q, g, log_delta, factor, strict, tie_order, min(min_pixels, 2**62), small_regions
    )
    return SRMResult(labels=labels, means=means)


# ----------------------------------------------------- region adjacency graph


@dataclass(frozen=True)
class RegionGraph:
    """Per-region statistics and the adjacency of a label image.

    Lengths are in pixel sides: ``perimeter`` counts the sides of a region's
    pixels that face another region or the outside of the image,
    ``border_length`` those on the image border, ``edge_length`` the sides
    two regions share. Regions without pixels have zero statistics.

    Attributes
    ----------
    labels : (M, N) ndarray of uint32
        The label image the graph was built from.
    area : (R,) ndarray of uint64
    bbox : (R, 4) ndarray of uint32
        ``(min_row, min_col, max_row + 1, max_col + 1)``, as scikit-image.
    centroid : (R, 2) ndarray of float64
        ``(row, col)``.
    perimeter, border_length : (R,) ndarray of uint64
    mean, var : (R, C) ndarray of float64
        Per-channel mean and population variance of the image (C = 0 when
        no image was given).
    edges : (E, 2) ndarray of uint32
        Adjacent pairs ``(a, b)`` with ``a < b``, sorted.
    edge_length : (E,) ndarray of uint64
    """

    labels: np.ndarray
    area: np.ndarray
    bbox: np.ndarray
    centroid: np.ndarray
    perimeter: np.ndarray
    border_length: np.ndarray
    mean: np.ndarray
    var: np.ndarray
    edges: np.ndarray
    edge_length: np.ndarray

    @property
    def n_regions(self) -> int:
        """Number of regions R (labels ``0..R-1``)."""
        return int(self.area.shape[0])

    @property
    def n_edges(self) -> int:
        """Number of adjacent pairs."""
        return int(self.edges.shape[0])

    @property
    def border_ratio(self) -> np.ndarray:
        """``border_length / perimeter`` per region (the grey-regions paper's
        ρ: how much of the contour lies on the image border); 0 for regions
        without pixels."""
        p = self.perimeter.astype(np.float64)
        return np.divide(self.border_length, p, out=np.zeros_like(p), where=p > 0)

    def neighbors(self, region: int) -> np.ndarray:
        """Labels adjacent to ``region``, sorted."""
        if not 0 <= int(region) < self.n_regions:
            raise InvalidInputError(f"region: expected a label in [0, {self.n_regions - 1}], got {region}")
        e = self.edges
        r = np.uint32(region)
        return np.sort(np.concatenate([e[e[:, 0] == r, 1], e[e[:, 1] == r, 0]]))

    def merge(self, which: Any) -> np.ndarray:
        """Merge the regions joined by the selected edges.

        Parameters
        ----------
        which : (E,) array_like of bool
            Which edges to merge, e.g. a predicate evaluated on the edge
            arrays: ``g.merge(g.edge_length > 10)``.

        Returns
        -------
        (M, N) ndarray of uint32
            New labels in raster order (see :func:`merge_regions`).
        """
        w = as_array(which, "which")
        if w.dtype != np.bool_ or w.shape != (self.n_edges,):
            raise InvalidInputError(f"which: expected a boolean array of shape ({self.n_edges},), got {_describe(w)}")
        new, _ = _core.merge_labels(self.labels, np.ascontiguousarray(self.edges[w]), self.n_regions)
        return new

    def merge_similar(
        self,
        threshold: float,
        *,
        min_area: int = 0,
        criterion: Literal["mean_distance", "max_channel_difference"] = "mean_distance",
        return_mapping: bool = False,
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Merge adjacent regions with similar means, most similar first.

        Greedy hierarchical merging: the adjacent pair with the smallest
        dissimilarity is merged while it is at most ``threshold``, and the
        means are updated (area-weighted) after each merge. Then every
        region smaller than ``min_area`` pixels joins its most similar
        neighbour, smallest region first. Ties go to the smaller labels.

        Parameters
        ----------
        threshold : float
            Largest dissimilarity merged (in the image's units; ``-inf`` or
            any negative value skips this step).
        min_area : int, optional
            Regions smaller than this are merged afterwards (0: none).
        criterion : {"mean_distance", "max_channel_difference"}
            Euclidean distance of the means, or their largest channel
            difference (SRM's key).
        return_mapping : bool
            Also return ``old label -> new label``.

        Returns
        -------
        labels : (M, N) ndarray of uint32
            New labels in raster order.
        mapping : (R,) ndarray of uint32, if ``return_mapping``.

        Raises
        ------
        InvalidInputError
            The graph was built without an image (it has no means).
        """
        if self.mean.shape[1] == 0:
            raise InvalidInputError("merge_similar: the graph has no region means; build it with an image")
        min_area = int_param("min_area", min_area, 0, 2**63 - 1)
        threshold = float_param("threshold", threshold)
        choice_param("criterion", criterion, ("mean_distance", "max_channel_difference"))
        new, mapping = _core.merge_similar(
            self.labels, self.area, self.mean, self.edges, threshold, min_area, criterion
        )
        return (new, mapping) if return_mapping else new


def region_graph(
    labels: Any, image: Any = None, *, n_regions: int | None = None, channel_axis: int | None = -1
) -> RegionGraph:
    """The region adjacency graph of a label image, in one pass.

    Parameters
    ----------
    labels : (M, N) array_like of int
        Labels ``>= 0``.
    image : (M, N) or (M, N, C) array_like, optional
        Values whose per-region mean and variance are computed, on their
        own scale (uint8 0-255, floats as given; any number of channels).
    n_regions : int, optional
        Number of regions R (default: the largest label + 1).
    channel_axis : int or None, optional
        Channel axis of a 3-D image (keyword-only).

    Returns
    -------
    RegionGraph

    Notes
    -----
    Sums are exact for integer images; for floats the variance is
    ``E[x²] - E[x]²`` in float64, clamped at 0. ``perimeter`` is the crack
    length (pixel sides), not scikit-image's ``regionprops`` perimeter,
    which follows pixel centres.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.regions import region_graph
    >>> g = region_graph(np.array([[0, 0, 1], [0, 0, 1]]))
    >>> g.area, g.perimeter, g.border_length
    (array([4, 2], dtype=uint64), array([8, 6], dtype=uint64), array([6, 4], dtype=uint64))
    >>> g.edges, g.edge_length
    (array([[0, 1]], dtype=uint32), array([2], dtype=uint64))
    >>> g.border_ratio
    array([0.75      , 0.66666667])
    """
    lab = _labels(labels)
    img = None
    if image is not None:
        img = sample_dtype(channels_last(image, channel_axis), "image", unit_floats=False)
        if img.shape[:2] != lab.shape:
            raise InvalidInputError(f"image: expected {lab.shape} pixels to match the labels, got {img.shape[:2]}")
    d = _core.region_graph(lab, img, _n_regions(n_regions))
    return RegionGraph(labels=lab, **d)


def merge_regions(
    labels: Any, pairs: Any, *, n_regions: int | None = None, return_mapping: bool = False
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Merge the regions joined by ``pairs`` and relabel.

    Parameters
    ----------
    labels : (M, N) array_like of int
    pairs : (P, 2) array_like of int
        Each row unites two labels (any order, repeats allowed).
    n_regions : int, optional
        Number of regions (default: the largest label + 1).
    return_mapping : bool
        Also return ``old label -> new label``.

    Returns
    -------
    labels : (M, N) ndarray of uint32
        New labels numbered in raster order of each merged region's first
        pixel; labels without pixels are numbered last.
    mapping : (R,) ndarray of uint32, if ``return_mapping``.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.regions import merge_regions
    >>> merge_regions(np.array([[0, 1, 2], [3, 3, 2]]), [(1, 2)])
    array([[0, 1, 1],
           [2, 2, 1]], dtype=uint32)
    """
    lab = _labels(labels)
    p = as_array(pairs, "pairs")
    if p.size == 0:
        p = np.zeros((0, 2), np.uint32)
    if p.ndim != 2 or p.shape[1] != 2 or p.dtype == np.bool_ or p.dtype.kind not in "ui":
        raise InvalidInputError(f"pairs: expected an integer array of shape (P, 2), got {_describe(p)}")
    if p.size and (int(p.min()) < 0 or int(p.max()) > np.iinfo(np.uint32).max):
        raise InvalidInputError("pairs: labels must be non-negative uint32 values")
    new, mapping = _core.merge_labels(lab, np.ascontiguousarray(p, dtype=np.uint32), _n_regions(n_regions))
    return (new, mapping) if return_mapping else new


# ---------------------------------------------------------------- histograms


def color_histograms(
    labels: Any,
    image: Any,
    levels: int = 16,
    *,
    mask: Any = None,
    n_regions: int | None = None,
    normalize: bool = True,
    sqrt: bool = False,
    return_counts: bool = False,
    channel_axis: int | None = -1,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Joint colour histogram of every region, in one pass.

    ``levels`` bins per channel, ``levels**C`` in all (4096 for RGB at the
    default 16), channel 0 most significant: bin ``(b0 * l + b1) * l + b2``
    (numpy's ``ravel_multi_index``). A sample's bin is
    ``floor(v * l / 2**bits)`` for uint8/uint16 and ``min(floor(v * l), l - 1)``
    for floats in [0, 1].

    Parameters
    ----------
    labels : (M, N) array_like of int
    image : (M, N) or (M, N, C) array_like
        uint8, uint16 or float in [0, 1].
    levels : int
        Bins per channel; ``levels**C <= 2**24``.
    mask : (M, N) array_like of bool, optional
        Valid pixels; others are not counted (e.g. outside a fisheye lens).
    n_regions : int, optional
        Rows of the output (default: the largest label + 1).
    normalize : bool
        Divide each row by its number of valid pixels (rows of regions
        without valid pixels stay zero).
    sqrt : bool
        Square-root every bin after normalising: the Bhattacharyya
        coefficient of two regions is then the dot product of their rows.
    return_counts : bool
        Also return the number of valid pixels of each region (0 flags a
        region without a histogram).
    channel_axis : int or None, optional
        Channel axis of a 3-D image (keyword-only).

    Returns
    -------
    hist : (R, levels**C) ndarray of float32
    counts : (R,) ndarray of uint64, if ``return_counts``.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.regions import color_histograms
    >>> img = np.array([[[0, 0, 0], [255, 0, 0], [255, 255, 255]]], np.uint8)
    >>> color_histograms(np.array([[0, 0, 1]]), img, levels=2)
    array([[0.5, 0. , 0. , 0. , 0.5, 0. , 0. , 0. ],
           [0. , 0. , 0. , 0. , 0. , 0. , 0. , 1. ]], dtype=float32)
    """
    lab = _labels(labels)
    img = sample_dtype(channels_last(image, channel_axis), "image", unit_floats=True)
    if img.shape[:2] != lab.shape:
        raise InvalidInputError(f"image: expected {lab.shape} pixels to match the labels, got {img.shape[:2]}")
    levels = int_param("levels", levels, 1)
    m = mask_array(mask, lab.shape)
    hist, counts = _core.color_histograms(
        lab, img, int(levels), m, _n_regions(n_regions), bool(normalize), bool(sqrt)
    )
    return (hist, counts) if return_counts else hist


def code_histograms(
    labels: Any,
    codes: Any,
    n_bins: int,
    *,
    mask: Any = None,
    n_regions: int | None = None,
    normalize: bool = True,
    sqrt: bool = False,
    return_counts: bool = False,
    channel_axis: int | None = -1,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Per-channel histograms of an integer code image, per region.

    For texture descriptors: channel k's histogram (e.g. the LBP codes of
    colour channel k) fills columns ``k * n_bins .. (k + 1) * n_bins`` of each
    region's row. With ``normalize``, the whole row sums to 1 (each of the K
    blocks to 1/K), so that with ``sqrt`` the dot product of two rows is the
    mean of the K per-block Bhattacharyya coefficients.

    Parameters
    ----------
    labels : (M, N) array_like of int
    codes : (M, N) or (M, N, K) array_like of int
        Codes in ``0..n_bins-1``.
    n_bins : int
        Bins per channel (``K * n_bins <= 2**24``).
    mask, n_regions, normalize, sqrt, return_counts, channel_axis
        As in :func:`color_histograms`.

    Returns
    -------
    hist : (R, K * n_bins) ndarray of float32
    counts : (R,) ndarray of uint64, if ``return_counts``.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.regions import code_histograms
    >>> code_histograms(np.array([[0, 0, 0, 1]]), np.array([[1, 1, 3, 0]]), 4, normalize=False)
    array([[0., 2., 0., 1.],
           [1., 0., 0., 0.]], dtype=float32)
    """
    lab = _labels(labels)
    c = channels_last(codes, channel_axis, "codes")
    if c.dtype.kind not in "ui":
        raise InvalidDtypeError(f"codes: expected an integer dtype, got {c.dtype}")
    if c.shape[:2] != lab.shape:
        raise InvalidInputError(f"codes: expected {lab.shape} pixels to match the labels, got {c.shape[:2]}")
    n_bins = int_param("n_bins", n_bins, 1)
    if c.dtype not in (np.uint8, np.uint16, np.uint32):
        lo, hi = int(c.min()), int(c.max())
        if lo < 0:
            raise InvalidInputError(f"codes: must be >= 0, found {lo}")
        if hi >= n_bins:
            raise InvalidInputError(f"n_bins: every code must be below n_bins = {n_bins}; found {hi}")
        c = np.ascontiguousarray(c, dtype=np.uint32)
    m = mask_array(mask, lab.shape)
    hist, counts = _core.code_histograms(
        lab, c, int(n_bins), m, _n_regions(n_regions), bool(normalize), bool(sqrt)
    )
    return (hist, counts) if return_counts else hist


# ------------------------------------------- connected components and SRG

#: Label of the pixels where regions meet in :func:`seeded_region_growing`
#: with ``ties="boundary"`` (``2**32 - 1``).
SRG_BOUNDARY: int = int(_core.SRG_BOUNDARY)


def _bool_mask(mask: Any, name: str = "mask") -> np.ndarray:
    """A 2-D mask as C-contiguous bool (nonzero integers are True)."""
    m = as_array(mask, name)
    if m.ndim != 2:
        raise InvalidInputError(f"{name}: expected an (M, N) mask, got {_describe(m)}")
    if m.dtype != np.bool_:
        if m.dtype.kind not in "uif":
            raise InvalidDtypeError(f"{name}: expected a boolean or numeric array, got dtype {m.dtype}")
        m = m != 0
    if m.size == 0:
        raise InvalidInputError(f"{name}: the mask is empty (shape {m.shape})")
    return np.ascontiguousarray(m)


def _connectivity(connectivity: Any) -> int:
    """4 or 8; scikit-image's 1 and 2 are accepted as aliases."""
    if isinstance(connectivity, bool) or not isinstance(connectivity, (int, np.integer)):
        raise InvalidInputError(f"connectivity: expected 4 or 8 (or 1 / 2), got {connectivity!r}")
    c = int(connectivity)
    if c in (1, 4):
        return 4
    if c in (2, 8):
        return 8
    raise InvalidInputError(f"connectivity: expected 4 or 8 (or 1 / 2), got {connectivity!r}")


@dataclass(frozen=True)
class Components:
    """Connected components with their area and bounding box.

    Attributes
    ----------
    labels : (M, N) ndarray of uint32
        0 for background, ``1..n`` in raster order of first pixels.
    area : (n + 1,) ndarray of uint64
        Pixels per label; ``area[0]`` counts the background.
    bbox : (n + 1, 4) ndarray of uint32
        ``(min_row, min_col, max_row + 1, max_col + 1)`` per label (row 0:
        the background; zeros when there is none).
    """

    labels: np.ndarray
    area: np.ndarray
    bbox: np.ndarray

    @property
    def n(self) -> int:
        """Number of components."""
        return int(self.area.shape[0]) - 1


def label(mask: Any, *, connectivity: int = 8, return_num: bool = False,
          return_stats: bool = False) -> Any:
    """Label the connected components of a boolean mask.

    Parameters
    ----------
    mask : (M, N) array_like
        Boolean (nonzero numbers count as True).
    connectivity : {8, 4, 2, 1}
        8 (corner neighbours too) or 4 (edge neighbours only);
        scikit-image's 2 and 1 are aliases of 8 and 4.
    return_num : bool
        Also return the number of components.
    return_stats : bool
        Return a :class:`Components` (labels, area, bbox) instead.

    Returns
    -------
    labels : (M, N) ndarray of uint32
        0 for background, ``1..n`` in raster order of each component's
        first pixel, exactly as ``skimage.measure.label(mask,
        connectivity=...)`` (which defaults to full connectivity too).
    n : int, if ``return_num``.

    Raises
    ------
    InvalidInputError
        Not a non-empty 2-D mask, or a bad connectivity.

    Notes
    -----
    Run based: rows are cut into runs of True pixels, runs touching in
    consecutive rows are united (union-find whose roots are the first runs
    in raster order) and the label image is written from the runs; area and
    bounding boxes come from the same pass.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.regions import label
    >>> m = np.array([[1, 0, 1], [0, 1, 0], [0, 0, 1]], bool)
    >>> label(m, connectivity=4)
    array([[1, 0, 2],
           [0, 3, 0],
           [0, 0, 4]], dtype=uint32)
    >>> label(m, return_num=True)[1]
    1
    >>> label(m, connectivity=4, return_stats=True).area
    array([5, 1, 1, 1, 1], dtype=uint64)
    """
    m = _bool_mask(mask)
    labels, area, bbox = _core.label_components(m, _connectivity(connectivity))
    if return_stats:
        return Components(labels=labels, area=area, bbox=bbox)
    if return_num:
        return labels, int(area.shape[0]) - 1
    return labels


def _size_threshold(min_size: Any, max_size: Any, min_name: str) -> int:
    """The inclusive max_size (skimage 0.26) from either convention."""
    if max_size is not None:
        if min_size is not None:
            raise InvalidInputError(f"give either {min_name} or max_size, not both")
        return int_param("max_size", max_size, 0)
    if min_size is None:
        return 64  # scikit-image 0.26's default max_size
    return max(int_param(min_name, min_size, 0) - 1, 0)


def remove_small_objects(mask: Any, min_size: int | None = None, *, max_size: int | None = None,
                         connectivity: int = 8) -> np.ndarray:
    """Remove the small connected components of True pixels.

    Parameters
    ----------
    mask : (M, N) array_like of bool
    min_size : int, optional
        Components of **fewer** than ``min_size`` pixels are removed
        (strict; scikit-image's ``min_size`` before 0.26, deprecated there).
    max_size : int, optional
        Instead: components of ``max_size`` pixels **or fewer** are removed
        (inclusive; scikit-image 0.26). Give one of the two; with neither,
        ``max_size=64`` (scikit-image 0.26's default).
    connectivity : {8, 4, 2, 1}
        Of the components (default 8; scikit-image defaults to 1, i.e. 4).

    Returns
    -------
    (M, N) ndarray of bool

    Raises
    ------
    InvalidInputError
        Bad mask, both thresholds given, or a negative one.

    Notes
    -----
    ``remove_small_objects(m, min_size=k)`` equals
    ``skimage.morphology.remove_small_objects(m, max_size=k - 1,
    connectivity=...)``. The paper's minor-region removal step.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.regions import remove_small_objects
    >>> a = np.array([[0, 0, 0, 1, 0], [1, 1, 1, 0, 0], [1, 1, 1, 0, 1]], bool)
    >>> remove_small_objects(a, max_size=5, connectivity=4).astype(int)
    array([[0, 0, 0, 0, 0],
           [1, 1, 1, 0, 0],
           [1, 1, 1, 0, 0]])
    >>> remove_small_objects(a, min_size=2).astype(int)
    array([[0, 0, 0, 1, 0],
           [1, 1, 1, 0, 0],
           [1, 1, 1, 0, 0]])
    """
    m = _bool_mask(mask)
    t = _size_threshold(min_size, max_size, "min_size")
    return _core.remove_small_components(m, t, _connectivity(connectivity), False)


def remove_small_holes(mask: Any, area_threshold: int | None = None, *, max_size: int | None = None,
                       connectivity: int = 4) -> np.ndarray:
    """Fill the small connected components of False pixels ("holes").

    Parameters
    ----------
    mask : (M, N) array_like of bool
    area_threshold : int, optional
        Holes of **fewer** than ``area_threshold`` pixels are filled
        (strict; scikit-image's ``area_threshold`` before 0.26).
    max_size : int, optional
        Instead: holes of ``max_size`` pixels **or fewer** are filled
        (inclusive; scikit-image 0.26). With neither, ``max_size=64``.
    connectivity : {4, 8, 1, 2}
        Of the holes (default 4, the dual of 8-connected objects).

    Returns
    -------
    (M, N) ndarray of bool

    Raises
    ------
    InvalidInputError
        Bad mask, both thresholds given, or a negative one.

    Notes
    -----
    As in scikit-image, background components that touch the image border
    are holes too (filled when small enough).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.regions import remove_small_holes
    >>> a = np.array([[1, 1, 1, 1, 1, 0], [1, 1, 1, 0, 1, 0],
    ...               [1, 0, 0, 1, 1, 0], [1, 1, 1, 1, 1, 0]], bool)
    >>> remove_small_holes(a, max_size=1).astype(int)
    array([[1, 1, 1, 1, 1, 0],
           [1, 1, 1, 1, 1, 0],
           [1, 0, 0, 1, 1, 0],
           [1, 1, 1, 1, 1, 0]])
    """
    m = _bool_mask(mask)
    t = _size_threshold(area_threshold, max_size, "area_threshold")
    return _core.remove_small_components(m, t, _connectivity(connectivity), True)


def seeded_region_growing(
    image: Any,
    seeds: Any,
    *,
    mask: Any = None,
    connectivity: int = 8,
    ties: Literal["nearest", "boundary"] = "nearest",
    queue: Literal["heap", "bucket"] = "heap",
    bucket_step: float = 0.25,
    channel_axis: int | None = -1,
) -> np.ndarray:
    """Seeded region growing (Adams & Bischof 1994).

    Regions grow from the seeds one pixel at a time: the unlabelled pixel
    next to a region with the smallest ``δ = |g(x) - mean(region)|``
    (Euclidean norm over channels, raw sample values) joins it, and the
    region's mean is updated.

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        uint8, uint16 or float in [0, 1].
    seeds : (M, N) array_like of int
        0 unlabelled, ``1..`` the regions (``2**32 - 1`` is reserved).
    mask : (M, N) array_like of bool, optional
        Growable pixels; pixels outside are never labelled (0), seeds
        there included.
    connectivity : {8, 4, 2, 1}
        Neighbourhood (default 8).
    ties : {"nearest", "boundary"}
        A pixel next to several regions joins the one of smallest δ (then
        smallest label), or becomes :data:`SRG_BOUNDARY` (``2**32 - 1``),
        joins nothing and does not grow.
    queue : {"heap", "bucket"}
        ``"heap"``: exact order on (δ, insertion counter). ``"bucket"``:
        order on (floor(δ₈ / bucket_step), insertion counter), δ₈ being δ
        on the 8-bit scale; faster, approximate (see Notes).
    bucket_step : float
        Bucket width on the 8-bit scale (default 0.25), ``"bucket"`` only.
    channel_axis : int or None, optional
        Channel axis of a 3-D image (keyword-only).

    Returns
    -------
    (M, N) ndarray of uint32
        Region labels; 0 where no region reached; :data:`SRG_BOUNDARY`
        for boundary pixels.

    Raises
    ------
    InvalidInputError
        Shape mismatch, negative or reserved seed labels, float samples
        outside [0, 1], a bad option.
    InvalidDtypeError
        Non-numeric image or seeds.

    Notes
    -----
    Exact rules (sheet G.1): every unlabelled growable pixel next to a seed
    is queued in raster order with δ from the seed means; popped pixels
    already decided are skipped; after a pixel joins a region, each of its
    unlabelled growable neighbours (row above left to right, left, right,
    row below) is queued with δ = min over its adjacent regions' current
    means. Queued entries keep their δ (no re-sorting); equal δ are taken
    first in first out. A push that cannot pop before the pixel's earlier
    entry is skipped, which changes nothing but the queue size.

    The bucket queue gives the same labels as the heap whenever the
    entries that share a bucket have equal δ, e.g. integer images whose
    region means stay integers with ``bucket_step <= 1``; otherwise pixels
    whose δ differ by less than the step are taken in insertion order,
    which may move a few pixels near region borders.

    References
    ----------
    R. Adams and L. Bischof, "Seeded region growing", IEEE Trans. PAMI
    16(6), 1994, 641-647.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.regions import seeded_region_growing
    >>> img = np.array([[10, 12, 11, 200, 198, 201]], np.uint8)
    >>> seeded_region_growing(img, np.array([[1, 0, 0, 0, 0, 2]]))
    array([[1, 1, 1, 2, 2, 2]], dtype=uint32)
    """
    arr = as_array(image, "image")
    a = sample_dtype(channels_last(arr, channel_axis), "image", unit_floats=True)
    s = as_array(seeds, "seeds")
    if s.ndim != 2:
        raise InvalidInputError(f"seeds: expected an (M, N) label image, got {_describe(s)}")
    if s.dtype == np.bool_:
        s = s.astype(np.uint32)
    if s.dtype.kind not in "ui":
        raise InvalidDtypeError(f"seeds: expected an integer dtype, got {s.dtype}")
    if s.shape != a.shape[:2]:
        raise InvalidInputError(f"seeds: expected shape {a.shape[:2]} to match the image, got {s.shape}")
    if s.size:
        lo, hi = int(s.min()), int(s.max())
        if lo < 0:
            raise InvalidInputError(f"seeds: labels must be >= 0, found {lo}")
        if hi >= SRG_BOUNDARY:  # sparse ids are fine: the native core compacts them
            raise InvalidInputError(f"seeds: labels must be below {SRG_BOUNDARY}, found {hi}")
    s = np.ascontiguousarray(s, dtype=np.uint32)
    m = mask_array(mask, a.shape[:2]) if mask is not None else None
    return _core.seeded_region_growing(
        a, s, m, _connectivity(connectivity), ties, queue, float_param("bucket_step", bucket_step, 0.0, 1e12, low_open=True)
    )
