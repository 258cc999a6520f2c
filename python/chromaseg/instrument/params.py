"""The parameters of the instrument pipeline: :class:`InstrumentParams`,
its validation rules and the :data:`PAPER` / :data:`DEFAULT` configurations."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from .._validate import check_fields, replace_fields
from ..errors import InvalidInputError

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
        result: InstrumentParams = replace_fields(self, "instrument", changes)
        return result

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
