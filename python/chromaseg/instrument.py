"""Grey-region detection: the surgical-instrument pipeline.

Doignon, Nageotte and de Mathelin's method (IROS 2004, their Fig. 1), every
stage a public function, assembled by :func:`segment`:

1. :func:`deinterlace` — optional, one video field, line-doubled back.
2. :func:`grey_maps` — colour purity S' = 1 − min/max (the paper) or
   chromaseg's scene chroma, as an 8-bit image, and the *meaningless*
   pixels: high intensity (the paper) and dark (chromaseg); the dark
   surround of a circular optic is outside the view (:func:`field_of_view`).
3. :func:`chromaseg.filters.sigma_filter` on the 8-bit feature.
4. :func:`chromaseg.threshold.histogram` over meaningful pixels, Gaussian
   smoothing (σ = 2 bins), :func:`chromaseg.threshold.recursive_otsu` toward
   low values, "until no new peak is found" (at most 3 levels).
5. Minor-region removal (:func:`chromaseg.regions.remove_small_objects`,
   :func:`~chromaseg.regions.remove_small_holes`), connected components
   (:func:`chromaseg.regions.label`), :func:`border_ratios` (the paper's ρ:
   the share of a region's contour on the image border), the choice of the
   candidates, :func:`chromaseg.regions.seeded_region_growing`.
6. :func:`chromaseg.filters.boundary_band` around the region, edges (the
   region's contour, or Di Zenzo colour edges as in the paper:
   :func:`chromaseg.edges.di_zenzo`, :func:`~chromaseg.edges.color_canny`),
   the Hough transform (:func:`chromaseg.edges.hough_line_points`) and
   :func:`fit_line_pair` (robust fits, :func:`chromaseg.edges.fit_line`).

:data:`PAPER` is the paper's configuration; :data:`DEFAULT` is chromaseg's.
It differs where it measured better on the EndoVis 2015 frames (see
``docs/evaluation.md``; the defaults were chosen on those same frames, there
is no held-out set): the scene-chroma feature (dark grey and black shafts
have a noisy purity), dark pixels and the optic's black surround excluded
and a 3 px margin inside the view, a smaller sigma-filter window (w = 4,
σ = 12), every candidate that touches the border with ρ <= 0.35, at least
1 % of the view and a sharp contour (several instruments), region growing in
an opponent colour space at half resolution from the grey cores against
chromatic background seeds, holes filled, and the shaft lines taken from the
grown region's outer contour and moved onto the colour edges next to it.

Beyond the paper (its last step, "the 3-D localization of the insertion
point"): :func:`cylinder_axis` turns a line pair into the shaft's 3-D axis
given the intrinsics (:class:`Intrinsics`, optional lens undistortion) and
the shaft radius; :func:`intersect_lines_2d`, :func:`intersect_lines_3d`,
:func:`intersect_planes` and the online :class:`InsertionPointEstimator`
give the insertion point, which :class:`InstrumentTracker` estimates as it
goes and can use to constrain the line search. They live in
``chromaseg._instrument_pose``, whose docstring says what is observable with
a static or moving endoscope.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

from . import _core, edges, filters, regions, threshold
from ._instrument_pose import (
    CylinderAxis,
    InsertionPoint,
    InsertionPointEstimator,
    Intrinsics,
    Undistorter,
    cylinder_axis,
    intersect_lines_2d,
    intersect_lines_3d,
    intersect_planes,
    segment_distance,
)
from ._validate import (
    as_array,
    bool_param,
    check_fields,
    choice_param,
    color_image,
    float_param,
    instance_param,
    int_param,
    label_image,
    mask_array,
    real_array,
)
from .errors import InvalidDtypeError, InvalidInputError

__all__ = [
    "InstrumentParams",
    "PAPER",
    "DEFAULT",
    "Candidate",
    "Line",
    "LinePair",
    "InstrumentResult",
    "deinterlace",
    "GreyMaps",
    "grey_maps",
    "grey_feature",
    "meaningless_mask",
    "field_of_view",
    "border_ratios",
    "fit_line_pair",
    "segment",
    "overlay",
    "InstrumentTracker",
    "Undistorter",
    "Intrinsics",
    "CylinderAxis",
    "cylinder_axis",
    "InsertionPoint",
    "intersect_lines_2d",
    "intersect_lines_3d",
    "intersect_planes",
    "InsertionPointEstimator",
    "segment_distance",
]

Feature = Literal["purity", "scene_chroma"]


@dataclass(frozen=True)
class InstrumentParams:
    """Every parameter of :func:`segment`, with the paper's values where it
    gives them.

    Attributes
    ----------
    deinterlace : {None, "even", "odd"}
        Keep one field of an interlaced frame (the paper's first stage).
    feature : {"purity", "scene_chroma"}
        Grey-ness measure (:func:`grey_feature`).
    high_intensity : float
        Pixels with HSI intensity above this fraction of full scale are
        meaningless (paper: 0.9, after Ikonomakis et al.).
    dark_level : float or None
        Pixels whose max(R, G, B) is below this fraction of full scale are
        meaningless (their purity is noise). None: no dark rule (paper).
    use_field_of_view : bool
        Treat the dark surround connected to the image border (a circular
        optic's black corners) as outside the view: excluded from regions,
        and its boundary counts as image border for ρ.
    view_margin : int
        The view is eroded by this many pixels, the image border included,
        before regions are formed; a region touching the eroded view's
        boundary touches the border. 0: the paper (no margin).
    half_window, sigma, min_fraction : int, float, float
        Sigma filter on the 8-bit feature (paper: w = 6, σ = 8, 9 %;
        chromaseg's default w = 4, σ = 12, measured better on the scene
        chroma feature).
    histogram_sigma : float
        Gaussian smoothing of the feature histogram, in bins (paper: 2).
    max_iterations, eta_min, min_pixels, min_peaks : int, float, float, int
        Recursive Otsu stopping rules (paper: at most 3 iterations, "until
        no new peak is found": min_peaks = 2; see
        :func:`chromaseg.threshold.recursive_otsu`).
    core_level : int or "auto"
        Index into the thresholds of the one that defines grey cores
        (-1: the last, the paper's choice), or "auto": every level is tried
        and the one whose best candidate has the lowest ρ wins (ties: the
        deeper level).
    background_level : int or None
        Index of the threshold above which pixels seed the background for
        region growing (None: grow against the complement of the cores).
    min_region : float
        Minor-region removal: components and holes smaller than this
        fraction of the view are removed / filled.
    connectivity : {4, 8}
        Of components and region growing.
    max_border_ratio : float
        Candidates must have 0 < ρ <= this (they must touch the border,
        the instrument enters through the trocar).
    min_area : float
        Candidates smaller than this fraction of the view are dropped
        (default 1 %, measured; the paper has no such rule).
    select : {"lowest", "all"}
        "lowest": the single candidate of lowest ρ (the paper); "all": every
        candidate passing the rules (several instruments).
    max_candidates : int
        At most this many candidates are kept (ranked by ρ).
    min_elongation : float
        Candidates must be at least this elongated: sqrt(λ1/λ2) of the
        covariance of their pixel coordinates (a shaft is long and thin,
        tissue in shadow is not); 0 turns the rule off (the paper).
    min_contrast : float
        Candidates must have at least this mean Di Zenzo edge strength
        (unnormalised Sobel, 8-bit scale) on their contour: metal against
        tissue has a sharp edge, a shadow does not. 0: off (the paper).
    relative_ratio : float or None
        Keep only candidates with ρ <= relative_ratio · ρ_best + 0.05
        (None: no relative rule).
    fallback_lowest : bool
        When no region passes ``max_border_ratio``, keep the one of lowest ρ
        among those of at least ``min_area`` and ρ <= 0.6 (a region whose
        contour lies mostly on the border is the view itself, not an
        instrument).
    grow : bool
        Run seeded region growing from the chosen cores.
    fill_holes : float
        After growing, holes smaller than this fraction of the view are
        filled (logos, screws, highlights); 0 turns it off (the paper).
    grow_space : {"opponent", "rgb", "feature"}
        Space of the growing distance δ: opponent = (intensity/2,
        R − (G+B)/2, √3/2 (G − B)), RGB, or the filtered feature.
    grow_scale : int
        Grow on the image reduced by this factor (1 = full resolution).
    grow_queue : {"heap", "bucket"}
        Exact priority queue, or the faster bucket queue (δ quantised in
        steps of 0.25; see :func:`chromaseg.regions.seeded_region_growing`).
    band_inner, band_outer : int
        Erosion / dilation radii (px) of the band around the region
        boundary where edges are searched (paper: 2 iterations).
    edge_source : {"color", "mask"}
        Hough input: Di Zenzo edges in the band ("color", the paper) or the
        region's own boundary pixels ("mask", chromaseg's default: the grown
        region's contour is cleaner Hough input than the colour edges of
        textured tissue; measured in docs/evaluation.md).
    edge_quantile : float
        Colour edges: the hysteresis high threshold is this quantile of the
        Di Zenzo magnitude in the band, the low one half of it.
    n_theta : int
        Hough angles over [-π/2, π/2).
    num_peaks : int
        Hough peaks examined for the line pair.
    epsilon : float
        Inlier distance (px) of the robust line refinement.
    max_pair_angle : float
        Largest angle (degrees) between the two shaft lines.
    min_pair_width : float
        Smallest distance (px) between the two lines at their midpoints.
    peak_threshold : float
        Hough peaks must reach this fraction of the highest cell.
    max_gap, min_inliers, min_fill : float, int, float
        Gap splitting, minimum support and region fill of the line pair
        (:func:`fit_line_pair`).
    max_line_candidates : int
        Line pairs are fitted for this many of the best candidates.
    refine_distance : float
        With ``edge_source="mask"``, each line is then moved onto the Di
        Zenzo colour edges within this many pixels of it (0: off).
    """

    deinterlace: Literal["even", "odd"] | None = None
    feature: Feature = "scene_chroma"
    high_intensity: float = 0.9
    dark_level: float | None = 0.05
    use_field_of_view: bool = True
    view_margin: int = 3
    half_window: int = 4
    sigma: float = 12.0
    min_fraction: float = 0.09
    histogram_sigma: float = 2.0
    max_iterations: int = 3
    eta_min: float = 0.0
    min_pixels: float = 0.0
    min_peaks: int = 2
    core_level: int | Literal["auto"] = -1
    background_level: int | None = 1
    min_region: float = 0.002
    connectivity: int = 8
    max_border_ratio: float = 0.35
    min_area: float = 0.01
    select: Literal["lowest", "all"] = "all"
    fallback_lowest: bool = True
    max_candidates: int = 8
    min_elongation: float = 0.0
    min_contrast: float = 40.0
    relative_ratio: float | None = None
    grow: bool = True
    fill_holes: float = 0.01
    grow_space: Literal["opponent", "rgb", "feature"] = "opponent"
    grow_scale: int = 2
    grow_queue: Literal["heap", "bucket"] = "bucket"
    band_inner: int = 2
    band_outer: int = 2
    edge_source: Literal["color", "mask"] = "mask"
    edge_quantile: float = 0.8
    n_theta: int = 180
    num_peaks: int = 8
    epsilon: float = 1.5
    max_pair_angle: float = 15.0
    min_pair_width: float = 6.0
    peak_threshold: float = 0.25
    max_gap: float = 10.0
    min_inliers: int = 20
    min_fill: float = 0.7
    max_line_candidates: int = 3
    refine_distance: float = 6.0

    def replace(self, **changes: Any) -> InstrumentParams:
        """A copy with some parameters changed (unknown names raise)."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise InvalidInputError(f"unknown instrument parameter(s): {', '.join(sorted(unknown))}")
        return dataclasses.replace(self, **changes)

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise :class:`InvalidInputError` naming the first bad parameter
        (every field has a type and bounds, :data:`_RULES`)."""
        check_fields(self, _RULES)


_FRACTION = ("float", 0.0, 1.0)
_LENGTH = ("float", 0.0, 1e6)
#: Type and bounds of every :class:`InstrumentParams` field; the upper bounds
#: keep memory and time proportional to the frame whatever the parameters.
_RULES: dict[str, tuple[Any, ...]] = {
    "deinterlace": ("choice", (None, "even", "odd")),
    "feature": ("choice", ("purity", "scene_chroma")),
    "high_intensity": _FRACTION,
    "dark_level": ("float?", 0.0, 1.0),
    "use_field_of_view": ("bool",),
    "view_margin": ("int", 0, 4096),
    "half_window": ("int", 0, 64),
    "sigma": ("float", 0.0, 1e6),
    "min_fraction": _FRACTION,
    "histogram_sigma": ("float", 0.0, 256.0),
    "max_iterations": ("int", 0, 64),
    "eta_min": _FRACTION,
    "min_pixels": ("float", 0.0, 1e12),
    "min_peaks": ("int", 0, 256),
    "core_level": ("int|choice", -256, 256, ("auto",)),
    "background_level": ("int?", 0, 256),
    "min_region": _FRACTION,
    "connectivity": ("choice", (4, 8)),
    "max_border_ratio": _FRACTION,
    "min_area": _FRACTION,
    "select": ("choice", ("lowest", "all")),
    "fallback_lowest": ("bool",),
    "max_candidates": ("int", 1, 1024),
    "min_elongation": _LENGTH,
    "min_contrast": _LENGTH,
    "relative_ratio": ("float?", 0.0, 1e6),
    "grow": ("bool",),
    "fill_holes": _FRACTION,
    "grow_space": ("choice", ("opponent", "rgb", "feature")),
    "grow_scale": ("int", 1, 64),
    "grow_queue": ("choice", ("heap", "bucket")),
    "band_inner": ("int", 0, 4096),
    "band_outer": ("int", 0, 4096),
    "edge_source": ("choice", ("color", "mask")),
    "edge_quantile": _FRACTION,
    "n_theta": ("int", 1, 7200),
    "num_peaks": ("int", 1, 1024),
    "epsilon": _LENGTH,
    "max_pair_angle": ("float", 0.0, 180.0),
    "min_pair_width": _LENGTH,
    "peak_threshold": _FRACTION,
    "max_gap": _LENGTH,
    "min_inliers": ("int", 0, 10**9),
    "min_fill": _FRACTION,
    "max_line_candidates": ("int", 0, 1024),
    "refine_distance": _LENGTH,
}


#: The paper's configuration: purity, no dark rule, recursion "until no new
#: peak is found" (at most 3 levels), the single candidate of lowest border
#: ratio, grown on the purity against the chromatic class, colour edges.
PAPER = InstrumentParams(
    feature="purity",
    half_window=6,
    sigma=8.0,
    min_area=0.0,
    max_border_ratio=1.0,
    dark_level=None,
    use_field_of_view=False,
    view_margin=0,
    fill_holes=0.0,
    min_contrast=0.0,
    select="lowest",
    background_level=0,
    grow_space="feature",
    grow_scale=1,
    edge_source="color",
)

#: chromaseg's default configuration (see the module docstring).
DEFAULT = InstrumentParams()


# ---------------------------------------------------------------- stages


def deinterlace(image: Any, field: Literal["even", "odd"] = "even") -> np.ndarray:
    """Keep one field of an interlaced frame and line-double it back.

    Rows of the other field are replaced by the mean of the field rows
    above and below (the last row repeats its neighbour), so moving objects
    lose their comb artefacts and the frame keeps its size.

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
    field : {"even", "odd"}
        Rows 0, 2, 4, ... ("even") or 1, 3, 5, ... ("odd") are kept.

    Returns
    -------
    ndarray
        Same shape and dtype as the input.

    Examples
    --------
    >>> deinterlace(np.array([[0], [9], [4], [9]], dtype=np.uint8))[:, 0]
    array([0, 2, 4, 4], dtype=uint8)
    """
    a = as_array(image, "image")
    if a.ndim not in (2, 3) or a.shape[0] < 2:
        raise InvalidInputError(f"image: expected (M, N) or (M, N, C) with M >= 2, got shape {a.shape}")
    if a.dtype == np.bool_ or a.dtype.kind not in "uif":
        raise InvalidDtypeError(f"image: expected an integer or float dtype, got {a.dtype}")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        raise InvalidInputError("image: contains NaN or infinite values")
    choice_param("field", field, ("even", "odd"))
    start = 0 if field == "even" else 1
    out = a.copy()
    kept = a[start::2].astype(np.float64)
    # rows of the other field: mean of the kept rows around them
    other = np.arange(1 - start, a.shape[0], 2)
    above = (other - 1 - start) // 2
    below = above + 1
    above = np.clip(above, 0, kept.shape[0] - 1)
    below = np.clip(below, 0, kept.shape[0] - 1)
    vals = 0.5 * (kept[above] + kept[below])
    if a.dtype.kind in "ui":
        vals = np.floor(vals + 0.5)
    out[other] = vals.astype(a.dtype)
    return out


def _unit_rgb(img: np.ndarray) -> tuple[np.ndarray, float]:
    """RGB as float32 on the 8-bit scale, and the full scale of the input."""
    if img.dtype == np.uint8:
        return img.astype(np.float32), 255.0
    if img.dtype == np.uint16:
        return img.astype(np.float32) * np.float32(255.0 / 65535.0), 65535.0
    return img.astype(np.float32) * np.float32(255.0), 1.0


@dataclass(frozen=True)
class GreyMaps:
    """Output of :func:`grey_maps`.

    Attributes
    ----------
    feature : (M, N) ndarray of uint8
        Grey-ness, low = grey.
    high : (M, N) ndarray of bool
        High-intensity pixels.
    dark : (M, N) ndarray of bool
        Dark pixels (all False without a dark rule).
    direction : (float, float)
        Unit chroma direction used by ``"scene_chroma"`` ((1, 0) for purity).
    """

    feature: np.ndarray
    high: np.ndarray
    dark: np.ndarray
    direction: tuple[float, float]

    @property
    def meaningless(self) -> np.ndarray:
        """High-intensity or dark: pixels whose feature means nothing."""
        return self.high | self.dark


def grey_maps(
    image: Any,
    feature: Feature = "purity",
    *,
    high_intensity: float = 0.9,
    dark_level: float | None = None,
    direction: tuple[float, float] | None = None,
    channel_axis: int = -1,
) -> GreyMaps:
    """The 8-bit grey-ness image that the pipeline thresholds, and the
    masks of the pixels where it means nothing, in one pass.

    ``feature="purity"``
        S' = 1 − min(R, G, B) / max(R, G, B) (the paper's eq. 2) on the
        8-bit scale, rounded half up (exactly, in integers, for uint8).
        Black gives 0.
    ``feature="scene_chroma"``
        chromaseg's definition. The chroma vector of the hexcone plane,
        c = (R − (G + B)/2, √3/2 (G − B)) on the 8-bit scale, projected on
        the unit direction u of the scene's mean chroma (over the pixels
        that are neither high-intensity nor dark; red when that mean is
        shorter than 1, or ``direction`` when given), clipped to [0, 128]
        and scaled to 0–255. It measures how much of the scene's own colour
        a pixel has in absolute terms, so dark grey and black shafts are
        low, where their purity is noise (a ratio of two small numbers).
        Measured on the EndoVis frames, it is the better feature (see
        ``docs/evaluation.md``).

    High intensity: HSI intensity (R + G + B)/3 strictly above
    ``high_intensity`` of full scale (the paper's rule, as
    :func:`chromaseg.color.high_intensity_mask`). Dark: max(R, G, B) strictly
    below ``dark_level`` of full scale (chromaseg's addition; None: off).

    Parameters
    ----------
    image : (M, N, 3) array_like
        RGB, uint8, uint16 or float in [0, 1].
    feature : {"purity", "scene_chroma"}
    high_intensity : float, optional
    dark_level : float or None, optional
    direction : (float, float), optional
        Fixed chroma direction for ``"scene_chroma"`` (normalised here).
    channel_axis : int, optional

    Returns
    -------
    GreyMaps

    Examples
    --------
    >>> img = np.array([[[200, 100, 100], [90, 90, 90], [255, 250, 250]]], dtype=np.uint8)
    >>> m = grey_maps(img)
    >>> m.feature, m.high
    (array([[128,   0,   5]], dtype=uint8), array([[False, False,  True]]))
    >>> grey_maps(img, "scene_chroma").feature
    array([[199,   0,  10]], dtype=uint8)
    """
    img = color_image(image, channel_axis)
    choice_param("feature", feature, ("purity", "scene_chroma"))
    high_intensity = float_param("high_intensity", high_intensity, 0.0, 1.0)
    if dark_level is not None:
        dark_level = float_param("dark_level", dark_level, 0.0, 1.0)
    d = None
    if direction is not None:
        if not isinstance(direction, (tuple, list, np.ndarray)) or len(direction) != 2:
            raise InvalidInputError(f"direction: expected a (u1, u2) pair, got {direction!r}")
        d = (float_param("direction[0]", direction[0], -1e6, 1e6), float_param("direction[1]", direction[1], -1e6, 1e6))
    f, hi, dk, u = _core.grey_maps(img, feature, float(high_intensity),
                                   None if dark_level is None else float(dark_level), d)
    return GreyMaps(f, hi, dk, (float(u[0]), float(u[1])))


def grey_feature(image: Any, feature: Feature = "purity", *, channel_axis: int = -1) -> np.ndarray:
    """The 8-bit grey-ness image alone (:func:`grey_maps` with the default
    masks).

    Examples
    --------
    >>> grey_feature(np.array([[[3, 6, 3], [3, 4, 5]]], dtype=np.uint8))
    array([[128, 102]], dtype=uint8)
    """
    return grey_maps(image, feature, channel_axis=channel_axis).feature


def meaningless_mask(
    image: Any,
    high_intensity: float = 0.9,
    dark_level: float | None = None,
    *,
    channel_axis: int = -1,
) -> np.ndarray:
    """Pixels whose grey-ness means nothing: too bright, or too dark.

    Returns
    -------
    (M, N) ndarray of bool

    Examples
    --------
    >>> img = np.array([[[250, 250, 250], [5, 3, 2], [120, 60, 60]]], dtype=np.uint8)
    >>> meaningless_mask(img, dark_level=0.05)
    array([[ True,  True, False]])
    """
    return grey_maps(image, high_intensity=high_intensity, dark_level=dark_level,
                     channel_axis=channel_axis).meaningless


def field_of_view(dark: Any, *, connectivity: int = 4) -> np.ndarray:
    """The view of the optic: everything but the dark surround.

    The surround is the union of the dark components that touch the image
    border (a circular optic's black corners, letterbox bars). Dark pixels
    inside the view (a black shaft that does not touch the border, shadows)
    stay in the view.

    Parameters
    ----------
    dark : (M, N) array_like of bool
        Dark pixels, e.g. ``max(R, G, B) < 5 %`` of full scale.
    connectivity : {4, 8}

    Returns
    -------
    (M, N) ndarray of bool
        True inside the view.

    Examples
    --------
    >>> d = np.zeros((4, 5), bool); d[:, 0] = True; d[2, 2] = True
    >>> field_of_view(d).astype(int)
    array([[0, 1, 1, 1, 1],
           [0, 1, 1, 1, 1],
           [0, 1, 1, 1, 1],
           [0, 1, 1, 1, 1]])
    """
    raw = as_array(dark, "dark")
    if raw.ndim != 2:
        raise InvalidInputError(f"dark: expected an (M, N) mask, got shape {raw.shape}")
    d = mask_array(raw, raw.shape, "dark")
    assert d is not None
    labels = regions.label(d, connectivity=connectivity)
    edge = np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
    touching = np.unique(edge[edge > 0])
    if touching.size == 0:
        return np.ones(d.shape, dtype=bool)
    lut = np.zeros(int(labels.max()) + 1, dtype=bool)
    lut[touching] = True
    return ~lut[labels]


def border_ratios(labels: Any, outside: Any = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's ratio ρ for every region of a label image.

    ρ = (contour sides on the border) / (all contour sides), counting
    4-neighbour pixel sides between a region and anything else. The border
    is the image edge and, when ``outside`` is given, every side shared
    with an outside pixel (the optic's dark surround). Region 0 is the
    background and gets ρ = 0.

    Parameters
    ----------
    labels : (M, N) array_like of int
        0 = background, 1..n regions.
    outside : (M, N) array_like of bool, optional
        Pixels outside the view; they belong to no region.

    Returns
    -------
    rho, border, perimeter : (n + 1,) ndarrays
        float64 ratio and the int64 side counts.

    Examples
    --------
    >>> lab = np.array([[1, 1, 0], [1, 1, 0], [0, 0, 0]])
    >>> border_ratios(lab)[0]
    array([0. , 0.5])
    """
    lab, n = label_image(labels)
    n -= 1
    m = mask_array(outside, lab.shape, "outside")
    out = np.zeros(lab.shape, bool) if m is None else m
    rho, border, perimeter, _ = _border_stats(lab, out, n)
    return rho, border, perimeter


def _border_stats(lab: np.ndarray, out: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """ρ, border sides, perimeter and area of regions 0..n in one region
    graph pass: the outside pixels become region n + 1, and their shared
    boundary with a region counts as border."""
    if out.any():
        lab = np.where(out, n + 1, lab).astype(np.uint32)
        g = regions.region_graph(lab, n_regions=n + 2)
        perimeter = np.asarray(g.perimeter, dtype=np.int64)[: n + 1].copy()
        border = np.asarray(g.border_length, dtype=np.int64)[: n + 1].copy()
        e = np.asarray(g.edges)
        length = np.asarray(g.edge_length, dtype=np.int64)
        sel = e[:, 1] == n + 1
        np.add.at(border, e[sel, 0], length[sel])
    else:
        g = regions.region_graph(lab.astype(np.uint32, copy=False), n_regions=n + 1)
        perimeter = np.asarray(g.perimeter, dtype=np.int64).copy()
        border = np.asarray(g.border_length, dtype=np.int64).copy()
    area = np.asarray(g.area, dtype=np.int64)[: n + 1]
    rho = np.zeros(n + 1)
    nz = perimeter > 0
    rho[nz] = border[nz] / perimeter[nz]
    rho[0] = 0.0
    return rho, border, perimeter, area


@dataclass(frozen=True)
class Candidate:
    """A grey region touching the border, a possible instrument.

    Attributes
    ----------
    label : int
        Its value in :attr:`InstrumentResult.labels`.
    area : int
        Pixels (after growing when it ran).
    border_ratio : float
        ρ of the core region (the ranking key; lower is better).
    bbox : tuple of int
        (min_row, min_col, max_row, max_col), max exclusive.
    centroid : tuple of float
        (row, col).
    selected : bool
        Part of the instrument mask.
    lines : LinePair or None
        The shaft lines of this region (computed for the first
        ``max_line_candidates`` candidates).
    """

    label: int
    area: int
    border_ratio: float
    bbox: tuple[int, int, int, int]
    centroid: tuple[float, float]
    selected: bool
    lines: LinePair | None = None


@dataclass(frozen=True)
class Line:
    """A fitted straight line: ρ = x cos θ + y sin θ (x = column, y = row,
    origin at the top-left pixel, θ in [-π/2, π/2)), its segment end points
    as (row, col) and its support."""

    rho: float
    theta: float
    p0: tuple[float, float]
    p1: tuple[float, float]
    n_inliers: int
    rms: float

    @property
    def direction(self) -> tuple[float, float]:
        """Unit direction (d_row, d_col) of the line."""
        return (math.cos(self.theta), -math.sin(self.theta))

    @property
    def length(self) -> float:
        """Length of the segment in pixels."""
        return math.hypot(self.p1[0] - self.p0[0], self.p1[1] - self.p0[1])


@dataclass(frozen=True)
class LinePair:
    """The two straight limbs of the instrument's shaft and its axis.

    Attributes
    ----------
    lines : (Line, Line)
    axis : Line
        The bisector of the two lines (exact for parallel limbs), through
        the middle of the pair, spanning their common extent.
    confidence : float
        In [0, 1]: the inlier density of the pair, (n1 + n2) / (len1 + len2)
        with lengths in pixels, times the angular agreement
        1 − Δθ / max_pair_angle.
    """

    lines: tuple[Line, Line]
    axis: Line
    confidence: float


@dataclass(frozen=True)
class InstrumentResult:
    """What :func:`segment` found.

    Attributes
    ----------
    mask : (M, N) ndarray of bool
        The instrument.
    labels : (M, N) ndarray of uint32
        Candidate regions (0 elsewhere), numbered by rank (1 = best).
    candidates : tuple of Candidate
        Ranked, best first.
    thresholds : tuple of int
        Recursive-Otsu thresholds on the 8-bit feature.
    etas : tuple of float
        Their separabilities η.
    lines : LinePair or None
        The shaft's two lines, when found: the pair of largest inlier count
        among the candidates' pairs (each candidate has its own,
        :attr:`Candidate.lines`).
    timings : mapping of str to float
        Seconds per stage, in pipeline order.
    reason : str or None
        Why the result is empty or has no lines (None when both were found).
    params : InstrumentParams
    """

    mask: np.ndarray
    labels: np.ndarray
    candidates: tuple[Candidate, ...]
    thresholds: tuple[int, ...]
    etas: tuple[float, ...]
    lines: LinePair | None
    timings: Mapping[str, float]
    reason: str | None
    params: InstrumentParams = field(repr=False)
    feature: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 0), np.uint8))

    @property
    def found(self) -> bool:
        """True when the instrument mask is not empty."""
        return bool(self.mask.any())

    @property
    def total_time(self) -> float:
        """Sum of the stage timings, seconds."""
        return float(sum(self.timings.values()))


# --------------------------------------------------------------- lines


def _line_from_refined(ref: Any) -> Line:
    fit = ref.fit
    return Line(
        rho=float(fit.rho),
        theta=float(fit.theta),
        p0=(float(ref.start[0]), float(ref.start[1])),
        p1=(float(ref.end[0]), float(ref.end[1])),
        n_inliers=int(ref.n_inliers),
        rms=float(fit.rms),
    )


def _angle_diff(t1: float, t2: float) -> float:
    """Angle between two line normals modulo π, in [0, π/2]."""
    d = abs(t1 - t2) % math.pi
    return min(d, math.pi - d)


def _distance_at(line: Line, row: float, col: float) -> float:
    return col * math.cos(line.theta) + row * math.sin(line.theta) - line.rho


def _bisector(a: Line, b: Line) -> Line:
    """Axis between two lines: the mean direction through the midpoint of
    the segment midpoints, spanning the union of their projections."""
    da = np.array(a.direction)
    db = np.array(b.direction)
    if float(np.dot(da, db)) < 0:
        db = -db
    d = da + db
    d /= np.linalg.norm(d)
    mid = 0.25 * (np.array(a.p0) + np.array(a.p1) + np.array(b.p0) + np.array(b.p1))
    pts = np.array([a.p0, a.p1, b.p0, b.p1])
    s = (pts - mid) @ d
    p0 = mid + d * s.min()
    p1 = mid + d * s.max()
    # normal (cos θ, sin θ) in (x, y) = (col, row) is perpendicular to d = (drow, dcol)
    theta = math.atan2(-d[1], d[0])  # d = (cos θ, -sin θ)
    if theta >= math.pi / 2:
        theta -= math.pi
    elif theta < -math.pi / 2:
        theta += math.pi
    rho = mid[1] * math.cos(theta) + mid[0] * math.sin(theta)
    return Line(rho, theta, (float(p0[0]), float(p0[1])), (float(p1[0]), float(p1[1])),
                a.n_inliers + b.n_inliers, 0.5 * (a.rms + b.rms))


def fit_line_pair(
    points: Any,
    shape: tuple[int, int],
    *,
    n_theta: int = 180,
    num_peaks: int = 8,
    epsilon: float = 1.5,
    max_pair_angle: float = 15.0,
    min_pair_width: float = 6.0,
    orientation: Any = None,
    peak_threshold: float = 0.25,
    max_gap: float = 10.0,
    min_inliers: int = 20,
    region: Any = None,
    min_fill: float = 0.7,
    max_outside_fill: float = 0.5,
    exact_peaks: bool = False,
    axis_point: tuple[float, float] | None = None,
    axis_tolerance: float = 20.0,
) -> LinePair | None:
    """The pair of straight lines bounding a cylinder's image (sheet J.3).

    Hough transform of the edge points (θ over [-π/2, π/2), 1 px in ρ),
    ``num_peaks`` peaks (scikit-image's peak rules), each refined by a robust
    (Huber) total-least-squares fit of the points within ``epsilon`` px. A
    pair is two refined lines whose angle differs by at most
    ``max_pair_angle`` degrees, whose distance at their common middle is at
    least ``min_pair_width`` px, and whose extents overlap along the common
    direction; the pair of largest total inlier count wins (ties: the first
    peaks).

    Parameters
    ----------
    points : (K, 2) array_like
        Edge pixels as (row, col).
    shape : (int, int)
        Image shape (sets the Hough distance range).
    orientation : (K,) array_like, optional
        Gradient direction of each point (radians, Di Zenzo's θ) for oriented
        voting; None votes for every angle.
    peak_threshold : float
        Hough peaks must reach this fraction of the highest accumulator
        cell (scikit-image's default is 0.5; a lower value keeps the weaker
        second limb).
    max_gap : float
        Gap splitting: a refined line keeps the longest run of its inliers
        whose consecutive projections are at most this far apart (px), and
        is refitted (Huber) on that run alone.
    min_inliers : int
        Lines with fewer inliers in their run are dropped.
    region : (M, N) array_like of bool, optional
        The region the pair must bound: at least ``min_fill`` of the points
        sampled along the pair's axis must lie in it, and at most
        ``max_outside_fill`` of the points 5 px outside each line.
    max_outside_fill : float
        See ``region``: rejects pairs of lines inside the region.
    exact_peaks : bool
        Pick peaks with :func:`chromaseg.edges.hough_line_peaks` (exactly
        scikit-image's rules, a few ms) instead of the greedy picker (the
        highest cells first, each suppressing a 9-distance × 10-angle
        window around it, with the angle wrap; about 0.1 ms).
    axis_point : (float, float), optional
        (row, col), possibly outside the image: pairs whose axis (the
        bisector) passes within ``axis_tolerance`` px of it
        (:func:`segment_distance`: the offset at the axis segment's middle
        that would explain the miss, an angular criterion far away) are
        preferred, when they have at least half the support of the best
        pair,
        to the others whatever their support (the tracker's insertion-point
        constraint, :class:`InstrumentTracker`); when none does, the
        unconstrained choice is kept.
    axis_tolerance : float
        See ``axis_point``.

    Returns
    -------
    LinePair or None
        None when fewer than two lines or no valid pair exist.
    """
    pts = real_array(points, "points")
    if pts.size % 2 or (pts.ndim == 2 and pts.shape[1] != 2) or pts.ndim > 2:
        raise InvalidInputError(f"points: expected (P, 2) (row, col) coordinates, got shape {pts.shape}")
    pts = pts.reshape(-1, 2)
    if not isinstance(shape, (tuple, list)) or len(shape) != 2:
        raise InvalidInputError(f"shape: expected (rows, cols), got {shape!r}")
    shape = (int_param("shape[0]", shape[0], 1, 2**31 - 1), int_param("shape[1]", shape[1], 1, 2**31 - 1))
    for name, value in (("n_theta", n_theta), ("num_peaks", num_peaks), ("epsilon", epsilon),
                        ("max_pair_angle", max_pair_angle), ("min_pair_width", min_pair_width),
                        ("peak_threshold", peak_threshold), ("max_gap", max_gap), ("min_inliers", min_inliers),
                        ("min_fill", min_fill)):
        rule = _RULES[name]
        (int_param if rule[0] == "int" else float_param)(name, value, rule[1], rule[2])
    float_param("max_outside_fill", max_outside_fill, 0.0, 1.0)
    bool_param("exact_peaks", exact_peaks)
    axis_tolerance = float_param("axis_tolerance", axis_tolerance, 0.0, None)
    if axis_point is not None:
        if not isinstance(axis_point, (tuple, list, np.ndarray)) or len(axis_point) != 2:
            raise InvalidInputError(f"axis_point: expected (row, col), got {axis_point!r}")
        axis_point = (float_param("axis_point", axis_point[0]), float_param("axis_point", axis_point[1]))
    if np.abs(pts).max(initial=0.0) > 2**31:
        raise InvalidInputError("points: coordinates must be pixel positions (|x| <= 2**31)")
    if region is not None:
        region = mask_array(region, shape, "region")
    if pts.shape[0] < 4:
        return None
    ipts = np.round(pts).astype(np.intp)
    hs = edges.hough_line_points(ipts[:, 0], ipts[:, 1], shape, np.linspace(-np.pi / 2, np.pi / 2, n_theta, endpoint=False),
                                 orientation=orientation)
    hspace = hs[0]
    top = float(hspace.max()) if hspace.size else 0.0
    if exact_peaks:
        _, ang, dist = edges.hough_line_peaks(*hs, num_peaks=num_peaks, threshold=max(peak_threshold * top, 2.0))
    else:
        ang, dist = _greedy_peaks(hspace, hs[1], hs[2], num_peaks, max(peak_threshold * top, 2.0))
    lines: list[Line] = []
    for th, rh in zip(ang, dist):
        ref = edges.refine_line(pts, float(rh), float(th), epsilon=epsilon)
        if ref is None or ref.n_inliers < 2:
            continue
        ln = _longest_run(pts[ref.inliers], max_gap, epsilon)
        if ln is not None and ln.n_inliers >= min_inliers:
            lines.append(ln)
    best: tuple[float, int, int] | None = None
    best_near: tuple[float, int, int] | None = None
    max_angle = math.radians(max_pair_angle)
    reg = None if region is None else np.asarray(region, dtype=bool)
    for i in range(len(lines)):
        for j in range(i + 1, len(lines)):
            a, b = lines[i], lines[j]
            dth = _angle_diff(a.theta, b.theta)
            if dth > max_angle:
                continue
            mid = 0.25 * (np.array(a.p0) + np.array(a.p1) + np.array(b.p0) + np.array(b.p1))
            width = abs(_distance_at(a, mid[0], mid[1]) - _distance_at(b, mid[0], mid[1]) * _same_side(a, b))
            if width < min_pair_width:
                continue
            if not _overlap(a, b):
                continue
            if reg is not None and _fill(a, b, reg) < min_fill:
                continue
            if reg is not None and _outside_fill(a, b, reg) > max_outside_fill:
                continue
            score = a.n_inliers + b.n_inliers
            if best is None or score > best[0]:
                best = (score, i, j)
            if axis_point is not None and (best_near is None or score > best_near[0]) \
                    and segment_distance(_bisector(a, b), *axis_point) <= axis_tolerance:
                best_near = (score, i, j)
    if best is None:
        return None
    if best_near is not None and best_near[0] >= 0.5 * best[0]:
        best = best_near
    a, b = lines[best[1]], lines[best[2]]
    density = (a.n_inliers + b.n_inliers) / max(a.length + b.length, 1.0)
    agreement = 1.0 - _angle_diff(a.theta, b.theta) / max(max_angle, 1e-9)
    conf = float(np.clip(density, 0.0, 1.0) * np.clip(agreement, 0.0, 1.0))
    return LinePair((a, b), _bisector(a, b), conf)


def _greedy_peaks(hspace: np.ndarray, angles: np.ndarray, dists: np.ndarray, num_peaks: int,
                  threshold: float, min_distance: int = 9, min_angle: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Highest accumulator cells first, each suppressing its neighbourhood;
    ties in raster order of (distance, angle). Suppression wraps in angle,
    mirroring the distance (θ and θ ± π are the same line with -ρ)."""
    h = np.asarray(hspace)
    n_d, n_a = h.shape
    flat = h.ravel()
    cand = np.flatnonzero(flat >= threshold)
    if cand.size == 0:
        return np.zeros(0), np.zeros(0)
    if cand.size > 4096:
        part = np.argpartition(-flat[cand], 4096)[:4096]
        cand = cand[part]
    order = cand[np.lexsort((cand, -flat[cand]))]
    chosen_d: list[int] = []
    chosen_a: list[int] = []
    rd, ra = min_distance // 2, min_angle // 2
    for idx in order:
        d, a = divmod(int(idx), n_a)
        ok = True
        for cd, ca in zip(chosen_d, chosen_a):
            da = abs(a - ca)
            if da <= ra and abs(d - cd) <= rd:
                ok = False
                break
            if n_a - da <= ra and abs((n_d - 1 - d) - cd) <= rd:  # across the wrap
                ok = False
                break
        if ok:
            chosen_d.append(d)
            chosen_a.append(a)
            if len(chosen_d) >= num_peaks:
                break
    return np.asarray(angles)[chosen_a], np.asarray(dists)[chosen_d]


def _longest_run(pts: np.ndarray, max_gap: float, epsilon: float) -> Line | None:
    """Refit the longest gap-free run of collinear points."""
    if pts.shape[0] < 2:
        return None
    fit = edges.fit_line(pts, loss="huber")
    d = np.asarray(fit.direction, dtype=np.float64)
    t = (pts - np.asarray(fit.point)) @ d
    order = np.argsort(t, kind="stable")
    ts = t[order]
    cuts = np.flatnonzero(np.diff(ts) > max_gap)
    starts = np.concatenate(([0], cuts + 1))
    ends = np.concatenate((cuts + 1, [ts.size]))
    k = int(np.argmax(ends - starts))
    run = pts[order[starts[k]:ends[k]]]
    if run.shape[0] < 2:
        return None
    fit = edges.fit_line(run, loss="huber")
    d = np.asarray(fit.direction, dtype=np.float64)
    c = np.asarray(fit.point, dtype=np.float64)
    tt = (run - c) @ d
    p0 = c + d * tt.min()
    p1 = c + d * tt.max()
    return Line(float(fit.rho), float(fit.theta), (float(p0[0]), float(p0[1])), (float(p1[0]), float(p1[1])),
                int(run.shape[0]), float(fit.rms))


def _fill(a: Line, b: Line, region: np.ndarray, n: int = 24) -> float:
    """Share of points between the two lines (on segments joining their
    matched samples) that lie in the region."""
    da = np.array(a.direction)
    pa0, pa1 = np.array(a.p0), np.array(a.p1)
    pb0, pb1 = np.array(b.p0), np.array(b.p1)
    if float(np.dot(pb1 - pb0, da)) < 0:
        pb0, pb1 = pb1, pb0
    s = np.linspace(0.1, 0.9, n)[:, None]
    qa = pa0 + (pa1 - pa0) * s
    qb = pb0 + (pb1 - pb0) * s
    pts = np.concatenate([qa + (qb - qa) * f for f in (0.3, 0.5, 0.7)])
    r = np.clip(np.round(pts[:, 0]).astype(int), 0, region.shape[0] - 1)
    c = np.clip(np.round(pts[:, 1]).astype(int), 0, region.shape[1] - 1)
    return float(region[r, c].mean())


def _fill_all_holes(mask: np.ndarray) -> np.ndarray:
    """The mask with every hole filled: background components (4-connected)
    that do not touch the image border."""
    lab = regions.label(~mask, connectivity=4)
    edge = np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]])
    outer = np.zeros(int(lab.max()) + 1, bool)
    outer[edge] = True
    outer[0] = True  # label 0 is the mask itself
    return mask | ~outer[lab]


def _outside_fill(a: Line, b: Line, region: np.ndarray, offset: float = 5.0, n: int = 24) -> float:
    """Share of points just outside the pair (``offset`` px beyond each line,
    away from the other one) that lie in the region: low for the two limbs
    of a region, high for two lines inside it (highlights, logos)."""
    h, w = region.shape
    vals = []
    for ln, other in ((a, b), (b, a)):
        nrm = np.array([math.sin(ln.theta), math.cos(ln.theta)])  # (row, col) of the normal
        mid_o = 0.5 * (np.array(other.p0) + np.array(other.p1))
        if float(np.dot(mid_o - np.array(ln.p0), nrm)) > 0:
            nrm = -nrm  # point away from the other line
        s = np.linspace(0.1, 0.9, n)[:, None]
        q = np.array(ln.p0) + (np.array(ln.p1) - np.array(ln.p0)) * s + offset * nrm
        r = np.round(q[:, 0]).astype(int)
        c = np.round(q[:, 1]).astype(int)
        inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        if inside.any():
            vals.append(region[r[inside], c[inside]])
    return float(np.concatenate(vals).mean()) if vals else 0.0


def _same_side(a: Line, b: Line) -> float:
    """+1 when the normals of a and b point the same way, else -1."""
    na = (math.cos(a.theta), math.sin(a.theta))
    nb = (math.cos(b.theta), math.sin(b.theta))
    return 1.0 if na[0] * nb[0] + na[1] * nb[1] >= 0 else -1.0


def _overlap(a: Line, b: Line) -> bool:
    d = np.array(a.direction)
    sa = sorted([float(np.dot(a.p0, d)), float(np.dot(a.p1, d))])
    sb = sorted([float(np.dot(b.p0, d)), float(np.dot(b.p1, d))])
    return min(sa[1], sb[1]) > max(sa[0], sb[0])


# ------------------------------------------------------------ pipeline


class _Clock:
    def __init__(self) -> None:
        self.t = time.perf_counter()
        self.times: dict[str, float] = {}

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.times[name] = self.times.get(name, 0.0) + now - self.t
        self.t = now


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


def _reduce_mask(m: np.ndarray, k: int, need: float) -> np.ndarray:
    """Blocks of k×k pixels where at least ``need`` of the pixels are set."""
    if k == 1:
        return m
    counts = _core.block_counts(np.ascontiguousarray(m, dtype=bool), k)
    return counts >= math.ceil(need * k * k - 1e-9)


def _expand(m: np.ndarray, k: int, shape: tuple[int, int]) -> np.ndarray:
    if k == 1:
        return m
    hb, wb = m.shape
    out = np.empty(shape, dtype=m.dtype)
    out[: hb * k, : wb * k].reshape(hb, k, wb, k)[...] = m[:, None, :, None]
    if hb * k < shape[0]:
        out[hb * k:, : wb * k] = out[hb * k - 1: hb * k, : wb * k]
    if wb * k < shape[1]:
        out[:, wb * k:] = out[:, wb * k - 1: wb * k]
    return out


def _boundary_contrast(img: np.ndarray, labels: np.ndarray, n: int, view: np.ndarray) -> np.ndarray:
    """Mean Di Zenzo edge strength (on the 8-bit scale) on each region's
    inner contour (pixels with a 4-neighbour outside the region), the image
    border and the view's edge excluded."""
    inner = (labels > 0) & ~filters.binary_erosion(labels > 0, 1, shape="cross")
    inner[0] = inner[-1] = False
    inner[:, 0] = inner[:, -1] = False
    if not view.all():
        inner &= ~filters.binary_dilation(~view, 2)
    mag, _ = edges.di_zenzo(img, mask=inner)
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
        grey = regions.remove_small_objects(grey, min_px, connectivity=p.connectivity)
        grey = regions.remove_small_holes(grey, min_px) & view
    labels, n_lab = regions.label(grey, connectivity=p.connectivity, return_num=True)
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
    g = regions.region_graph(labels.astype(np.uint32, copy=False), coords, n_regions=n)
    var = np.asarray(g.var, dtype=np.float64)
    vr, vc, vs = var[:, 0], var[:, 1], var[:, 2]
    cov = 0.5 * (vs - vr - vc)
    tr = vr + vc
    det = vr * vc - cov * cov
    disc = np.sqrt(np.maximum(tr * tr / 4 - det, 0.0))
    l1 = tr / 2 + disc
    l2 = np.maximum(tr / 2 - disc, 1e-9)
    out = np.sqrt(np.maximum(l1, 1e-9) / l2)
    out[np.asarray(g.area) < 2] = 1.0
    return out


def _nearest_label(labels: np.ndarray, filled: np.ndarray) -> np.ndarray:
    """Give the filled-in pixels the label of the region around them (the
    label of the first labelled pixel to their left, else above)."""
    out = labels.copy()
    holes = filled & (labels == 0)
    if not holes.any():
        return out
    if int(labels.max()) == 1:
        out[holes] = 1
        return out
    # forward-fill along rows: each hole pixel takes the last label seen
    idx = np.where(labels > 0, np.arange(labels.shape[1])[None, :], 0)
    np.maximum.accumulate(idx, axis=1, out=idx)
    left = np.take_along_axis(labels, idx, axis=1)
    out[holes] = left[holes]
    still = holes & (out == 0)
    if still.any():
        out[still] = labels.max()  # a hole with no region to its left: rare, any label of the frame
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
        v &= ~filters.binary_dilation(~view, m)
    return v


def _empty(shape: tuple[int, int], reason: str, p: InstrumentParams, clock: _Clock,
           thresholds: tuple[int, ...] = (), etas: tuple[float, ...] = (),
           feat: np.ndarray | None = None) -> InstrumentResult:
    return InstrumentResult(
        mask=np.zeros(shape, bool),
        labels=np.zeros(shape, np.uint32),
        candidates=(),
        thresholds=thresholds,
        etas=etas,
        lines=None,
        timings=MappingProxyType(dict(clock.times)),
        reason=reason,
        params=p,
        feature=feat if feat is not None else np.zeros(shape, np.uint8),
    )


def segment(image: Any, params: InstrumentParams | None = None, *, channel_axis: int = -1,
            roi: tuple[int, int, int, int] | None = None, thresholds: tuple[int, ...] | None = None,
            axis_hint: tuple[float, float, float] | None = None, **overrides: Any) -> InstrumentResult:
    """Detect grey instruments in a colour laparoscopy frame.

    Runs the stages listed in the module docstring with ``params``
    (default :data:`DEFAULT`; :data:`PAPER` for the paper's configuration),
    any of whose fields can be overridden by keyword.

    Parameters
    ----------
    image : (M, N, 3) array_like
        RGB frame, uint8, uint16 or float in [0, 1].
    params : InstrumentParams, optional
    channel_axis : int, optional
    roi : (row0, col0, row1, col1), optional
        Only this rectangle is searched (the tracker's region of interest);
        results are in full-frame coordinates.
    thresholds : tuple of int, optional
        Skip recursive Otsu and use these thresholds (levels 0-255 of the
        8-bit feature; the tracker's reuse). Their η are reported as 0.
    axis_hint : (row, col, tolerance), optional
        Full-frame point (possibly outside the image) the shaft's axis
        should pass within ``tolerance`` px of (the tracker's insertion
        point): line pairs and candidates whose axis does are preferred
        when they have at least half the support of the best one
        (``axis_point`` of :func:`fit_line_pair`).
    **overrides
        Fields of :class:`InstrumentParams`.

    Returns
    -------
    InstrumentResult
        Empty (``found`` False) with a ``reason`` for frames with no grey
        region touching the border, all-grey, black or saturated frames.

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        Bad image or parameter.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> img = np.empty((120, 160, 3), np.uint8)
    >>> img[:] = (170, 60, 50)                      # red tissue
    >>> img[50:70, :90] = (110, 110, 112)           # a grey shaft from the left
    >>> img = np.clip(img + rng.normal(0, 3, img.shape), 0, 255).astype(np.uint8)
    >>> r = segment(img)
    >>> r.found, bool(r.mask[50:70, :90].mean() > 0.9), int(r.mask.sum()) < 2100
    (True, True, True)
    """
    instance_param("params", params, InstrumentParams)
    p = DEFAULT if params is None else params
    if overrides:
        p = p.replace(**overrides)
    p.validate()
    clock = _Clock()
    img = color_image(image, channel_axis)
    full_shape = img.shape[:2]
    if min(full_shape) < 8:
        raise InvalidInputError(f"image: expected at least 8x8 pixels, got {full_shape}")
    r0 = c0 = 0
    if roi is not None:
        if not isinstance(roi, (tuple, list, np.ndarray)) or len(roi) != 4 or not all(
            isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in roi
        ):
            raise InvalidInputError(f"roi: expected four ints (row0, col0, row1, col1), got {roi!r}")
        r0, c0, r1, c1 = (int(v) for v in roi)
        if not (0 <= r0 < r1 <= full_shape[0] and 0 <= c0 < c1 <= full_shape[1]) or min(r1 - r0, c1 - c0) < 8:
            raise InvalidInputError(f"roi: expected (row0, col0, row1, col1) inside {full_shape}, at least 8x8, got {roi}")
        img = np.ascontiguousarray(img[r0:r1, c0:c1])
    hint = _axis_hint(axis_hint, r0, c0)
    if p.deinterlace is not None:
        img = deinterlace(img, p.deinterlace)
        clock.lap("deinterlace")
    shape = img.shape[:2]

    maps = grey_maps(img, p.feature, high_intensity=p.high_intensity, dark_level=p.dark_level)
    meaningless, high = maps.meaningless, maps.high
    clock.lap("high-intensity classification and purity computation")
    if p.use_field_of_view and p.dark_level is not None:
        view = field_of_view(maps.dark)
    else:
        view = np.ones(shape, bool)
    if p.view_margin > 0:
        view = _shrink_view(view, p.view_margin)
    clock.lap("field of view")
    feat = maps.feature
    filt = filters.sigma_filter(feat, p.half_window, p.sigma, min_fraction=p.min_fraction)
    clock.lap("sigma filtering")
    counted = view & ~meaningless
    n_counted = int(counted.sum())
    if n_counted == 0:
        reason = "no meaningful pixel (black, saturated or empty view)"
        return _wrap(_empty(shape, reason, p, clock, feat=filt), full_shape, r0, c0)
    if thresholds is None:
        hist = threshold.smooth_histogram(threshold.histogram(filt, counted), p.histogram_sigma)
        clock.lap("histogram computation and smoothing")
        rec = threshold.recursive_otsu(hist, p.max_iterations, eta_min=p.eta_min, min_pixels=p.min_pixels,
                                       min_peaks=p.min_peaks)
        ts, etas = rec.thresholds, rec.etas
        clock.lap("iterative thresholding")
    else:
        try:
            ts = tuple(int(t) for t in thresholds)
        except (TypeError, ValueError):
            raise InvalidInputError(f"thresholds: expected a sequence of ints, got {thresholds!r}") from None
        if any(not 0 <= t <= 255 for t in ts):
            raise InvalidInputError(f"thresholds: levels must lie in [0, 255], got {ts}")
        etas = tuple(0.0 for _ in ts)  # not recomputed
    if not ts:
        reason = "feature histogram has a single mode (all-grey or uniform frame)"
        return _wrap(_empty(shape, reason, p, clock, feat=filt), full_shape, r0, c0)
    view_px = max(int(view.sum()), 1)
    if p.core_level == "auto":
        levels = list(range(len(ts)))
    else:
        lv = int(p.core_level)
        levels = [lv % len(ts) if -len(ts) <= lv < len(ts) else len(ts) - 1]
    best_level: tuple[float, int, Any] | None = None
    for lv in levels:
        level = _level_candidates(filt, high, view, ts[lv], view_px, p, img)
        labels, rho, keep, order = level
        score = float(rho[keep[0]]) if keep else math.inf
        # the level whose best candidate lies least on the border; ties: deeper
        if best_level is None or score <= best_level[0]:
            best_level = (score, lv, level)
    assert best_level is not None
    labels, rho, keep, order = best_level[2]
    if keep and p.relative_ratio is not None:
        limit = p.relative_ratio * float(rho[keep[0]]) + 0.05
        keep = [i for i in keep if rho[i] <= limit]
    keep = keep[: p.max_candidates]
    if p.select == "lowest":
        keep = keep[:1] if keep else order[:1]
    clock.lap("minor region removal and region choice")
    if not keep:
        reason = "no grey region touches the image border"
        return _wrap(_empty(shape, reason, p, clock, ts, etas, filt), full_shape, r0, c0)
    # rank: 1..k for the kept cores
    rank = np.zeros(rho.size, np.uint32)
    for r, i in enumerate(keep, start=1):
        rank[i] = r
    cores = rank[labels]
    if p.grow:
        cores = _grow(img, filt, cores, view, ts, p)
    if p.fill_holes > 0:
        # holes in a grown region are logos, screws and highlights on the shaft
        filled = regions.remove_small_holes(cores > 0, int(p.fill_holes * view_px)) & view
        if filled.sum() > (cores > 0).sum():
            near = _nearest_label(cores, filled)
            cores = np.where(filled, near, 0).astype(np.uint32)
    clock.lap("region growing")
    cand_labels = cores.astype(np.uint32, copy=False)
    mask = cand_labels > 0
    g = regions.region_graph(cand_labels, n_regions=len(keep) + 1)
    cands = []
    for r, i in enumerate(keep, start=1):
        bb = tuple(int(v) for v in np.asarray(g.bbox)[r])
        cen = tuple(float(v) for v in np.asarray(g.centroid)[r])
        cands.append(Candidate(r, int(np.asarray(g.area)[r]), float(rho[i]), bb, cen, True))  # type: ignore[arg-type]
    pairs, why = _lines_in_box(img, cand_labels, len(keep), view, p, clock, hint)
    cands = [dataclasses.replace(c, lines=q) for c, q in zip(cands, pairs)]
    with_lines = [q for q in pairs if q is not None]
    # the best supported pair is the shaft the result reports (near the axis hint first)
    lines = max(with_lines, key=lambda q: q.lines[0].n_inliers + q.lines[1].n_inliers) if with_lines else None
    if hint is not None and lines is not None:
        top = lines.lines[0].n_inliers + lines.lines[1].n_inliers
        close = [q for q in with_lines if segment_distance(q.axis, hint[0], hint[1]) <= hint[2]
                 and q.lines[0].n_inliers + q.lines[1].n_inliers >= 0.5 * top]
        if close:
            lines = max(close, key=lambda q: q.lines[0].n_inliers + q.lines[1].n_inliers)
    return _wrap(InstrumentResult(
        mask=mask,
        labels=cand_labels,
        candidates=tuple(cands),
        thresholds=tuple(ts),
        etas=tuple(etas),
        lines=lines,
        timings=MappingProxyType(dict(clock.times)),
        reason=why,
        params=p,
        feature=filt,
    ), full_shape, r0, c0)


def _grow(img: np.ndarray, filt: np.ndarray, cores: np.ndarray, view: np.ndarray,
          ts: tuple[int, ...], p: InstrumentParams) -> np.ndarray:
    """Seeded region growing of the ranked cores against background seeds."""
    k = p.grow_scale
    n = int(cores.max())
    shape = cores.shape
    if p.grow_space == "opponent":
        small = _core.opponent_blocks(img, k)
    else:
        space = _grow_space(img, filt, p.grow_space)
        small = _reduce(space, k)
        if small.dtype != np.uint8 and space.dtype == np.uint8:
            small = small * np.float32(1.0 / 255.0)  # block means of the 8-bit feature
    seeds = np.zeros(small.shape[:2], np.uint32)
    if p.background_level is not None and -len(ts) <= p.background_level < len(ts):
        bg_t = ts[p.background_level]
        bg = _reduce_mask((filt > bg_t) & view, k, 1.0)
    else:
        bg = _reduce_mask((cores == 0) & view, k, 1.0)
    # each background component is its own region: the background is multi-modal
    bgl = regions.label(bg, connectivity=p.connectivity)
    seeds[bg] = bgl[bg] + n
    # a block entirely inside the cores lies in one core (a fully covered
    # block is connected), so its top-left pixel's label is the block's
    full = _reduce_mask(cores > 0, k, 1.0)
    hb, wb = full.shape
    corner = cores[: hb * k: k, : wb * k: k] if k > 1 else cores
    seeds[full] = corner[full]
    outside = _reduce_mask(~view, k, 0.5)
    grown = regions.seeded_region_growing(small, seeds, mask=~outside, connectivity=p.connectivity, queue=p.grow_queue)
    grown = np.where(grown <= n, grown, 0).astype(np.uint32)
    out = _expand(grown, k, shape)
    if k > 1:
        # keep the full-resolution cores, and nothing outside the view
        out = np.where(cores > 0, cores, out)
    return np.where(view, out, 0).astype(np.uint32)


def _axis_hint(hint: Any, r0: int, c0: int) -> tuple[float, float, float] | None:
    """Validate a (row, col, tolerance) hint and move it into roi coordinates."""
    if hint is None:
        return None
    try:
        row, col, tol = (float(v) for v in hint)
    except (TypeError, ValueError):
        raise InvalidInputError(f"axis_hint: expected (row, col, tolerance), got {hint!r}") from None
    if not (math.isfinite(row) and math.isfinite(col) and math.isfinite(tol) and tol > 0):
        raise InvalidInputError(f"axis_hint: expected finite row, col and a tolerance > 0, got {hint!r}")
    return row - r0, col - c0, tol


def _lines(img: np.ndarray, labels: np.ndarray, n: int, view: np.ndarray, p: InstrumentParams,
           clock: _Clock, box: tuple[int, int, int, int], frame: tuple[int, int],
           axis_hint: tuple[float, float, float] | None = None) -> tuple[list[LinePair | None], str | None]:
    """Line pairs of the largest ``p.max_line_candidates`` candidates, in
    the box ``box`` = (r0, c0, r1, c1) of a frame of shape ``frame``."""
    mask = labels > 0
    # the contour on the image border or on the optic's surround is not an
    # edge of the instrument: keep the band away from both
    margin = p.band_outer + 2
    keep_out = np.zeros(mask.shape, bool)
    r0, c0, r1, c1 = box
    if r0 == 0:
        keep_out[:margin] = True
    if r1 == frame[0]:
        keep_out[-margin:] = True
    if c0 == 0:
        keep_out[:, :margin] = True
    if c1 == frame[1]:
        keep_out[:, -margin:] = True
    if not view.all():
        keep_out |= filters.binary_dilation(~view, margin)
    band = filters.boundary_band(mask, p.band_inner, p.band_outer) & ~keep_out
    clock.lap("erosion and dilation")
    if p.edge_source == "mask":
        # the outer contour only: holes (logos, highlights) have straight
        # edges inside the shaft
        solid = _fill_all_holes(mask)
        e = solid & ~filters.binary_erosion(solid, 1, shape="cross") & ~keep_out
        direction = None
    else:
        mag, direction = edges.di_zenzo(img, mask=band)
        vals = mag[band]
        if vals.size == 0 or float(vals.max()) <= 0:
            clock.lap("edge detection")
            return [None] * n, "no colour edge around the region"
        high = float(np.quantile(vals, p.edge_quantile))
        e = edges.color_canny(img, max(high * 0.5, 1e-6), max(high, 1e-6), mask=band)
    clock.lap("edge detection")
    pairs: list[LinePair | None] = []
    areas = np.bincount(labels.ravel(), minlength=n + 1)[1:]
    # the largest candidates get lines (a big region is a shaft, small ones
    # are tips, clips and specks)
    chosen = set((np.argsort(-areas, kind="stable")[: p.max_line_candidates] + 1).tolist())
    for r in range(1, n + 1):
        if r not in chosen:
            pairs.append(None)
            continue
        band_r = filters.boundary_band(labels == r, p.band_inner, p.band_outer) if n > 1 else band
        er = e & band_r
        pts = np.argwhere(er)
        orient = None if direction is None else direction[er]
        pairs.append(fit_line_pair(pts, img.shape[:2], n_theta=p.n_theta, num_peaks=p.num_peaks,
                                   epsilon=p.epsilon, max_pair_angle=p.max_pair_angle,
                                   min_pair_width=p.min_pair_width, orientation=orient,
                                   peak_threshold=p.peak_threshold, max_gap=p.max_gap,
                                   min_inliers=p.min_inliers, region=labels == r, min_fill=p.min_fill,
                                   axis_point=None if axis_hint is None else (axis_hint[0], axis_hint[1]),
                                   axis_tolerance=20.0 if axis_hint is None else axis_hint[2]))
    clock.lap("hough transform and robust line fitting")
    if p.edge_source == "mask" and p.refine_distance > 0 and any(q is not None for q in pairs):
        pairs = _refine_pairs_with_colour(img, mask, pairs, keep_out, p)
        clock.lap("colour-edge refinement")
    why = None if any(q is not None for q in pairs) else "no pair of straight lines bounds the region"
    return pairs, why


def _lines_in_box(img: np.ndarray, labels: np.ndarray, n: int, view: np.ndarray, p: InstrumentParams,
                  clock: _Clock, axis_hint: tuple[float, float, float] | None = None
                  ) -> tuple[list[LinePair | None], str | None]:
    """:func:`_lines` on the bounding box of the candidates (plus a margin),
    with the results moved back to frame coordinates. The image border and
    the view's edge keep their meaning: the box is cut only where the
    frame has more pixels."""
    rows = np.flatnonzero(labels.any(axis=1))
    cols = np.flatnonzero(labels.any(axis=0))
    if rows.size == 0:
        return [None] * n, "no region"
    m = max(p.band_outer, int(math.ceil(p.refine_distance))) + 4
    h, w = labels.shape
    r0, r1 = max(int(rows[0]) - m, 0), min(int(rows[-1]) + 1 + m, h)
    c0, c1 = max(int(cols[0]) - m, 0), min(int(cols[-1]) + 1 + m, w)
    if (r0, c0, r1, c1) == (0, 0, h, w):
        return _lines(img, labels, n, view, p, clock, (0, 0, h, w), (h, w), axis_hint)
    sub = np.ascontiguousarray(img[r0:r1, c0:c1])
    pairs, why = _lines(sub, np.ascontiguousarray(labels[r0:r1, c0:c1]), n,
                        np.ascontiguousarray(view[r0:r1, c0:c1]), p, clock, (r0, c0, r1, c1), (h, w),
                        None if axis_hint is None else (axis_hint[0] - r0, axis_hint[1] - c0, axis_hint[2]))
    out: list[LinePair | None] = []
    for q in pairs:
        if q is None:
            out.append(None)
            continue
        a, b = q.lines
        out.append(LinePair((_shift_line(a, r0, c0), _shift_line(b, r0, c0)), _shift_line(q.axis, r0, c0),
                            q.confidence))
    return out, why


def _refine_pairs_with_colour(img: np.ndarray, mask: np.ndarray, pairs: list[LinePair | None],
                              keep_out: np.ndarray, p: InstrumentParams) -> list[LinePair | None]:
    """Move each line of a mask-based pair onto the colour edges next to it.

    Di Zenzo edges (hysteresis at the ``edge_quantile`` of the magnitude in
    the band, low = high / 2) within ``refine_distance`` px of the line and
    within its extent are fitted robustly; the refined line replaces the
    mask line when it keeps at least half of its support and stays within
    ``refine_distance`` px of it.
    """
    d = p.refine_distance
    r = int(math.ceil(d)) + 1
    band = filters.boundary_band(mask, r, r) & ~keep_out
    mag, _ = edges.di_zenzo(img, mask=band)
    vals = mag[band]
    if vals.size == 0 or float(vals.max()) <= 0:
        return pairs
    high = float(np.quantile(vals, p.edge_quantile))
    e = edges.color_canny(img, max(high * 0.5, 1e-6), max(high, 1e-6), mask=band)
    pts = np.argwhere(e).astype(np.float64)
    if pts.shape[0] < 2:
        return pairs
    out: list[LinePair | None] = []
    for pair in pairs:
        if pair is None:
            out.append(None)
            continue
        new_lines = []
        for ln in pair.lines:
            dist = pts[:, 1] * math.cos(ln.theta) + pts[:, 0] * math.sin(ln.theta) - ln.rho
            dvec = np.array(ln.direction)
            t = (pts - np.array(ln.p0)) @ dvec
            sel = (np.abs(dist) <= d) & (t >= -p.max_gap) & (t <= ln.length + p.max_gap)
            best = ln
            if sel.sum() >= max(p.min_inliers, 2):
                ref = _longest_run(pts[sel], p.max_gap, p.epsilon)
                if ref is not None and ref.n_inliers >= 0.5 * ln.n_inliers:
                    mid = 0.5 * (np.array(ref.p0) + np.array(ref.p1))
                    off = abs(_distance_at(ln, mid[0], mid[1]))
                    if off <= d and _angle_diff(ref.theta, ln.theta) <= math.radians(5.0):
                        best = ref
            new_lines.append(best)
        a, b = new_lines
        out.append(LinePair((a, b), _bisector(a, b), pair.confidence))
    return out


def _shift_line(line: Line, r0: int, c0: int) -> Line:
    rho = line.rho + c0 * math.cos(line.theta) + r0 * math.sin(line.theta)
    return Line(rho, line.theta, (line.p0[0] + r0, line.p0[1] + c0), (line.p1[0] + r0, line.p1[1] + c0),
                line.n_inliers, line.rms)


def _wrap(res: InstrumentResult, full: tuple[int, int], r0: int, c0: int) -> InstrumentResult:
    """Place a result computed on a roi back into the full frame."""
    if res.mask.shape == full:
        return res
    h, w = res.mask.shape
    mask = np.zeros(full, bool)
    mask[r0:r0 + h, c0:c0 + w] = res.mask
    labels = np.zeros(full, np.uint32)
    labels[r0:r0 + h, c0:c0 + w] = res.labels
    feat = np.zeros(full, np.uint8)
    feat[r0:r0 + h, c0:c0 + w] = res.feature
    cands = tuple(dataclasses.replace(
        c, bbox=(c.bbox[0] + r0, c.bbox[1] + c0, c.bbox[2] + r0, c.bbox[3] + c0),
        centroid=(c.centroid[0] + r0, c.centroid[1] + c0)) for c in res.candidates)
    lines = None
    if res.lines is not None:
        a, b = res.lines.lines
        lines = LinePair((_shift_line(a, r0, c0), _shift_line(b, r0, c0)), _shift_line(res.lines.axis, r0, c0),
                         res.lines.confidence)
    return dataclasses.replace(res, mask=mask, labels=labels, candidates=cands, lines=lines, feature=feat)


# ------------------------------------------------------------- drawing


def overlay(image: Any, result: InstrumentResult, *, color_mask: tuple[int, int, int] = (0, 255, 0),
            alpha: float = 0.4, color_lines: tuple[int, int, int] = (255, 0, 255),
            color_axis: tuple[int, int, int] = (255, 255, 0), channel_axis: int = -1) -> np.ndarray:
    """The frame with the instrument mask blended in and the lines drawn.

    Parameters
    ----------
    image : (M, N, 3) array_like
        The frame given to :func:`segment` (any dtype it accepts).
    result : InstrumentResult
    color_mask, color_lines, color_axis : (int, int, int)
        RGB on the 8-bit scale.
    alpha : float
        Mask opacity in [0, 1].

    Returns
    -------
    (M, N, 3) ndarray of uint8
    """
    img = color_image(image, channel_axis)
    f, _ = _unit_rgb(img)
    instance_param("result", result, InstrumentResult, allow_none=False)
    alpha = float_param("alpha", alpha, 0.0, 1.0)
    color_mask, color_lines, color_axis = (_rgb_param(n, c) for n, c in (
        ("color_mask", color_mask), ("color_lines", color_lines), ("color_axis", color_axis)))
    if result.mask.shape != img.shape[:2]:
        raise InvalidInputError(f"result: mask shape {result.mask.shape} does not match the image {img.shape[:2]}")
    if not 0.0 <= alpha <= 1.0:
        raise InvalidInputError(f"alpha: expected a value in [0, 1], got {alpha!r}")
    out = f.copy()
    m = result.mask
    out[m] = (1 - alpha) * out[m] + alpha * np.asarray(color_mask, np.float32)
    out8 = np.clip(out + 0.5, 0, 255).astype(np.uint8)
    if result.lines is not None:
        for ln in result.lines.lines:
            _draw_segment(out8, ln.p0, ln.p1, color_lines)
        _draw_segment(out8, result.lines.axis.p0, result.lines.axis.p1, color_axis)
    return out8


def _rgb_param(name: str, value: Any) -> tuple[int, int, int]:
    if not isinstance(value, (tuple, list, np.ndarray)) or len(value) != 3:
        raise InvalidInputError(f"{name}: expected an (R, G, B) triple of ints 0-255, got {value!r}")
    r, g, b = (int_param(name, v, 0, 255) for v in value)
    return r, g, b


def _draw_segment(img: np.ndarray, p0: tuple[float, float], p1: tuple[float, float],
                  rgb: tuple[int, int, int], width: int = 2) -> None:
    n = int(max(abs(p1[0] - p0[0]), abs(p1[1] - p0[1]))) + 1
    rr = np.linspace(p0[0], p1[0], n)
    cc = np.linspace(p0[1], p1[1], n)
    for dr in range(-(width // 2), width - width // 2):
        for dc in range(-(width // 2), width - width // 2):
            r = np.clip(np.round(rr).astype(int) + dr, 0, img.shape[0] - 1)
            c = np.clip(np.round(cc).astype(int) + dc, 0, img.shape[1] - 1)
            img[r, c] = rgb


# ------------------------------------------------------------- tracking


class InstrumentTracker:
    """Segment a video, reusing the last frame's thresholds and region.

    The grey-regions paper's future work: after a successful frame, the next
    frame is searched only inside the previous instrument's bounding box
    grown by ``margin`` of the frame size on each side (clipped to the
    frame; the box keeps the border the instrument enters from), with the
    previous thresholds instead of a new recursive Otsu. Inside the box its
    edges count as image border for ρ. The track is lost, and the full pipeline runs again,
    when the roi result is empty, when its area changes by more than
    ``max_area_change`` relative to the previous frame, or every
    ``refresh`` frames.

    Beyond the paper, the tracker estimates the instrument's insertion point
    online (static endoscope): each frame's axis line (the pair's bisector,
    or with ``camera`` the perspective image of the 3-D axis,
    :func:`cylinder_axis`) updates an :class:`InsertionPointEstimator`,
    which rejects outlier frames. With ``axis_tolerance``, once the point is
    known the next frame's line search prefers line pairs whose axis passes
    within ``axis_tolerance`` px of it (``axis_hint`` of :func:`segment`).

    Parameters
    ----------
    params : InstrumentParams, optional
    margin : float
        Fraction of the frame size added around the previous box.
    max_area_change : float
        Relative area change that counts as a lost track.
    refresh : int
        Run the full pipeline at least every ``refresh`` frames (0: never).
    insertion : InsertionPointEstimator, optional
        The online insertion-point estimator (default: a new one with its
        default settings); None turns the estimate off.
    axis_tolerance : float, optional
        Constrain the line search to the insertion point (px, > 0, see
        :func:`segment_distance`); None: no constraint.
    max_sigma : float
        The constraint acts only while the estimate's 1-σ
        (:attr:`InsertionPointEstimator.sigma`, px) is at most this: axes
        that barely rotate leave the point undetermined along them.
    camera : Intrinsics, optional
        Intrinsics for the perspective axis image; None uses the bisector.

    Attributes
    ----------
    n_full, n_tracked : int
        How many frames ran the full pipeline / the tracked one.
    insertion_point : (float, float) or None
        The current insertion-point estimate, (row, col) in pixels.
    """

    def __init__(self, params: InstrumentParams | None = None, *, margin: float = 0.15,
                 max_area_change: float = 0.5, refresh: int = 30,
                 insertion: InsertionPointEstimator | None | Literal["default"] = "default",
                 axis_tolerance: float | None = None, max_sigma: float = 50.0, camera: Intrinsics | None = None,
                 **overrides: Any) -> None:
        instance_param("params", params, InstrumentParams)
        p = DEFAULT if params is None else params
        self.params = p.replace(**overrides) if overrides else p
        self.params.validate()
        self.margin = float_param("margin", margin, 0.0, 1.0)
        self.max_area_change = float_param("max_area_change", max_area_change, 0.0, 1e6, low_open=True)
        self.refresh = int_param("refresh", refresh, 0)
        if isinstance(insertion, str) and insertion == "default":
            insertion = InsertionPointEstimator()
        instance_param("insertion", insertion, InsertionPointEstimator)
        if axis_tolerance is not None:
            axis_tolerance = float_param("axis_tolerance", axis_tolerance, 0.0, None, low_open=True)
            if insertion is None:
                raise InvalidInputError("axis_tolerance: needs the insertion-point estimator (insertion is None)")
        self.max_sigma = float_param("max_sigma", max_sigma, 0.0, None, low_open=True)
        instance_param("camera", camera, Intrinsics)
        self.insertion = insertion
        self.axis_tolerance = axis_tolerance
        self.camera = camera
        self.reset()

    def reset(self) -> None:
        """Forget the track."""
        self._last: InstrumentResult | None = None
        self._since_full = 0
        self.n_full = 0
        self.n_tracked = 0
        if self.insertion is not None:
            self.insertion.reset()

    @property
    def insertion_point(self) -> tuple[float, float] | None:
        """The insertion-point estimate (row, col), or None."""
        return None if self.insertion is None else self.insertion.row_col

    def _observe(self, res: InstrumentResult) -> InstrumentResult:
        """Feed the frame's axis to the insertion-point estimator."""
        if self.insertion is not None and res.lines is not None:
            axis: Any = res.lines.axis
            if self.camera is not None:
                ax = cylinder_axis(res.lines, self.camera)
                rt = ax.image_axis_rho_theta if ax.estimable else None
                if rt is not None:
                    # the perspective axis, spanning the bisector's extent (its segment weighs it)
                    rho, th = rt
                    ends = []
                    for r_, c_ in (axis.p0, axis.p1):
                        off = c_ * math.cos(th) + r_ * math.sin(th) - rho
                        ends.append((r_ - off * math.sin(th), c_ - off * math.cos(th)))
                    axis = Line(rho, th, ends[0], ends[1], axis.n_inliers, axis.rms)
            self.insertion.update(axis)
        return res

    def _hint(self) -> tuple[float, float, float] | None:
        rc = self.insertion_point
        if self.axis_tolerance is None or rc is None or self.insertion is None:
            return None
        # only a well-determined point constrains (nearly parallel axes leave it free along them)
        sigma = self.insertion.sigma
        if not sigma <= self.max_sigma:
            return None
        return rc[0], rc[1], self.axis_tolerance

    def _roi(self, res: InstrumentResult) -> tuple[int, int, int, int]:
        h, w = res.mask.shape
        rows = np.flatnonzero(res.mask.any(axis=1))
        cols = np.flatnonzero(res.mask.any(axis=0))
        mr, mc = int(self.margin * h), int(self.margin * w)
        r0, r1 = max(int(rows[0]) - mr, 0), min(int(rows[-1]) + 1 + mr, h)
        c0, c1 = max(int(cols[0]) - mc, 0), min(int(cols[-1]) + 1 + mc, w)
        return r0, c0, r1, c1

    def update(self, frame: Any, *, channel_axis: int = -1) -> InstrumentResult:
        """Segment the next frame."""
        last = self._last
        use_track = (last is not None and last.found and bool(last.thresholds)
                     and (self.refresh == 0 or self._since_full < self.refresh))
        if use_track and last is not None:
            res = segment(frame, self.params, channel_axis=channel_axis, roi=self._roi(last),
                          thresholds=last.thresholds, axis_hint=self._hint())
            prev = float(last.mask.sum())
            ok = res.found and abs(float(res.mask.sum()) - prev) <= self.max_area_change * max(prev, 1.0)
            if ok:
                res = dataclasses.replace(res, etas=last.etas)
                self.n_tracked += 1
                self._since_full += 1
                self._last = res
                return self._observe(res)
        res = segment(frame, self.params, channel_axis=channel_axis, axis_hint=self._hint())
        self.n_full += 1
        self._since_full = 0
        self._last = res
        return self._observe(res)
