# Type stubs for the native module chromaseg._core (src/python/).
# Checked against the compiled module by `python -m mypy.stubtest chromaseg._core`.
# The public, documented API is in chromaseg.color, chromaseg.io,
# chromaseg.regions, chromaseg.filters, chromaseg.edges and chromaseg.instrument; these
# functions expect arrays already validated and made C-contiguous there.

import os
from typing import final

import numpy as np
import numpy.typing as npt

__all__ = [
    "__version__",
    "purity",
    "saturation",
    "luminance",
    "high_intensity_mask",
    "purity_display",
    "invariant",
    "exponential_transform",
    "invariant_names",
    "sigma_filter",
    "srm",
    "quantize",
    "region_graph",
    "merge_labels",
    "merge_similar",
    "color_histograms",
    "code_histograms",
    "pixel_classes",
    "imread",
    "imwrite_png",
    "set_num_threads",
    "get_num_threads",
    "_after_fork_child",
    "_debug_panic",
]

__version__: str

def purity(image: npt.NDArray[np.generic]) -> npt.NDArray[np.floating]: ...
def saturation(image: npt.NDArray[np.generic]) -> npt.NDArray[np.floating]: ...
def luminance(image: npt.NDArray[np.generic]) -> npt.NDArray[np.floating]: ...
def high_intensity_mask(
    image: npt.NDArray[np.generic], threshold: float, measure: str
) -> npt.NDArray[np.bool_]: ...
def purity_display(image: npt.NDArray[np.generic]) -> npt.NDArray[np.generic]: ...
def grey_maps(
    image: npt.NDArray[np.generic],
    feature: str,
    high_intensity: float,
    dark_level: float | None = None,
    direction: tuple[float, float] | None = None,
) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.bool_], npt.NDArray[np.bool_], tuple[float, float]]: ...
def invariant(
    image: npt.NDArray[np.generic],
    name: str,
    mask: npt.NDArray[np.bool_] | None = None,
    window: int | None = None,
    offset: float = 1.0,
    tolerance: float = 1e-07,
    max_iter: int = 50,
    method: str = "iterative",
) -> npt.NDArray[np.floating]: ...
def exponential_transform(
    image: npt.NDArray[np.floating],
    out_min: float = 0.0,
    out_max: float = 255.0,
    mask: npt.NDArray[np.bool_] | None = None,
    percentiles: tuple[float, float] | None = None,
) -> npt.NDArray[np.floating]: ...
def invariant_names() -> list[tuple[str, int]]: ...
def imread(path: str | os.PathLike[str], max_pixels: int = ...) -> npt.NDArray[np.generic]: ...
def imwrite_png(path: str | os.PathLike[str], image: npt.NDArray[np.generic]) -> None: ...
def set_num_threads(n: int) -> None: ...
def get_num_threads() -> int: ...
def _after_fork_child() -> None: ...
def _debug_panic(in_worker: bool = False) -> None: ...
def srm(
    image: npt.NDArray[np.generic],
    q: float,
    levels: int,
    log_delta: str,
    factor: float,
    strict: bool,
    tie_order: str,
    min_size: int,
    small_regions: str,
) -> tuple[npt.NDArray[np.uint32], npt.NDArray[np.float64]]: ...
def quantize(image: npt.NDArray[np.generic], low: float, high: float, levels: int) -> npt.NDArray[np.uint16]: ...
def region_graph(
    labels: npt.NDArray[np.uint32], image: npt.NDArray[np.generic] | None = None, n_regions: int | None = None
) -> dict[str, npt.NDArray[np.generic]]: ...
def merge_labels(
    labels: npt.NDArray[np.uint32], pairs: npt.NDArray[np.uint32], n_regions: int | None = None
) -> tuple[npt.NDArray[np.uint32], npt.NDArray[np.uint32]]: ...
def merge_similar(
    labels: npt.NDArray[np.uint32],
    area: npt.NDArray[np.uint64],
    mean: npt.NDArray[np.float64],
    edges: npt.NDArray[np.uint32],
    threshold: float,
    min_area: int,
    criterion: str,
) -> tuple[npt.NDArray[np.uint32], npt.NDArray[np.uint32]]: ...
def color_histograms(
    labels: npt.NDArray[np.uint32],
    image: npt.NDArray[np.generic],
    levels: int,
    mask: npt.NDArray[np.bool_] | None,
    n_regions: int | None,
    normalize: bool,
    sqrt: bool,
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint64]]: ...
def code_histograms(
    labels: npt.NDArray[np.uint32],
    codes: npt.NDArray[np.generic],
    n_bins: int,
    mask: npt.NDArray[np.bool_] | None,
    n_regions: int | None,
    normalize: bool,
    sqrt: bool,
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint64]]: ...
def pixel_classes(
    labels: npt.NDArray[np.uint32],
    classes: npt.NDArray[np.bool_],
    roi: npt.NDArray[np.bool_] | None = None,
    rgb: npt.NDArray[np.uint8] | None = None,
    table: npt.NDArray[np.bool_] | None = None,
    shift: int = 0,
) -> npt.NDArray[np.bool_]: ...
def sigma_filter(
    image: npt.NDArray[np.generic],
    half_window: int,
    sigma: float,
    range_factor: float,
    min_fraction: float,
    min_count: int | None,
    fallback: str,
    iterations: int,
) -> npt.NDArray[np.generic]: ...
# ---- connected components, minor-region removal, seeded region growing, binary morphology (feat-grow)
__all__ += [
    "SRG_BOUNDARY",
    "label_components",
    "remove_small_components",
    "seeded_region_growing",
    "binary_morphology",
    "boundary_band",
]
SRG_BOUNDARY: int
def label_components(
    mask: npt.NDArray[np.bool_], connectivity: int
) -> tuple[npt.NDArray[np.uint32], npt.NDArray[np.uint64], npt.NDArray[np.uint32]]: ...
def remove_small_components(
    mask: npt.NDArray[np.bool_], max_size: int, connectivity: int, holes: bool
) -> npt.NDArray[np.bool_]: ...
def seeded_region_growing(
    image: npt.NDArray[np.generic],
    seeds: npt.NDArray[np.uint32],
    mask: npt.NDArray[np.bool_] | None,
    connectivity: int,
    ties: str,
    queue: str,
    bucket_step: float,
) -> npt.NDArray[np.uint32]: ...
def binary_morphology(
    mask: npt.NDArray[np.bool_], radius: int, shape: str, iterations: int, dilate: bool
) -> npt.NDArray[np.bool_]: ...
def boundary_band(mask: npt.NDArray[np.bool_], inner: int, outer: int, shape: str) -> npt.NDArray[np.bool_]: ...

# --- edges: Di Zenzo colour edges, colour Canny, Hough lines, line fits (sheet J) ---
from typing import Any  # noqa: E402  (kept inside this block to ease merging)

__all__ += [
    "di_zenzo",
    "color_canny",
    "hough_line",
    "hough_line_points",
    "hough_line_peaks",
    "fit_line",
    "refine_line",
]

def di_zenzo(
    image: npt.NDArray[np.generic], mask: npt.NDArray[np.bool_] | None = None
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
def color_canny(
    image: npt.NDArray[np.generic], low: float, high: float, mask: npt.NDArray[np.bool_] | None = None
) -> npt.NDArray[np.bool_]: ...
def hough_line(
    edges: npt.NDArray[np.bool_],
    theta: npt.NDArray[np.float64],
    cos: npt.NDArray[np.float64],
    sin: npt.NDArray[np.float64],
    orientation: npt.NDArray[np.float32] | None = None,
    tolerance: float = 0.0,
) -> npt.NDArray[np.uint64]: ...
def hough_line_points(
    rows: npt.NDArray[np.int64],
    cols: npt.NDArray[np.int64],
    shape: tuple[int, int],
    theta: npt.NDArray[np.float64],
    cos: npt.NDArray[np.float64],
    sin: npt.NDArray[np.float64],
    orientation: npt.NDArray[np.float32] | None = None,
    tolerance: float = 0.0,
) -> npt.NDArray[np.uint64]: ...
def hough_line_peaks(
    hspace: npt.NDArray[np.uint64],
    min_distance: int,
    min_angle: int,
    threshold: float | None = None,
    num_peaks: int | None = None,
) -> tuple[npt.NDArray[np.uint64], npt.NDArray[np.int64], npt.NDArray[np.int64]]: ...
def fit_line(
    points: npt.NDArray[np.float64],
    weights: npt.NDArray[np.float64] | None,
    loss: str,
    scale: float | None,
    max_iter: int,
) -> dict[str, Any]: ...
def refine_line(
    points: npt.NDArray[np.float64],
    rho: float,
    theta: float,
    epsilon: float,
    loss: str,
    scale: float | None,
    max_iter: int,
) -> dict[str, Any] | None: ...

# --- instrument pipeline helpers (grey-ness maps, block reductions, masked histogram)
__all__ += ["grey_maps", "block_counts", "opponent_blocks", "masked_histogram"]

def block_counts(mask: npt.NDArray[np.bool_], factor: int) -> npt.NDArray[np.uint16]: ...
def opponent_blocks(image: npt.NDArray[np.generic], factor: int) -> npt.NDArray[np.float32]: ...
def masked_histogram(image: npt.NDArray[np.uint8], mask: npt.NDArray[np.bool_] | None = None) -> npt.NDArray[np.uint64]: ...

# --- exposure (saturation classes, fusion weights, channel histograms) -------
__all__ += ["saturation_classes", "fusion_weights", "channel_histograms", "apply_lut", "finish_u8"]

def saturation_classes(
    luma: npt.NDArray[np.float32],
    activity: npt.NDArray[np.float32],
    threshold: float,
    normalised: bool,
    high: float,
    low: float,
    clip_high: float,
    clip_low: float,
) -> tuple[npt.NDArray[np.uint8], int, int, float]: ...
def fusion_weights(
    luma_primary: npt.NDArray[np.float32],
    luma_secondary: npt.NDArray[np.float32],
    activity_primary: npt.NDArray[np.float32],
    activity_secondary: npt.NDArray[np.float32],
    sigma: float,
    floor: float,
    clip_high: float,
    clip_low: float,
) -> npt.NDArray[np.float32]: ...
def channel_histograms(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint64]: ...
def apply_lut(image: npt.NDArray[np.uint8], lut: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]: ...
def finish_u8(
    image: npt.NDArray[np.float32],
    weights: npt.NDArray[np.float32] | None = None,
    protect: tuple[float, float, bool] | None = None,
) -> npt.NDArray[np.uint8]: ...
def clipped_count(image: npt.NDArray[np.uint8], high: float, low: float) -> int: ...

# --- the fused exposure-fusion engine (src/exposure/engine.rs) ---------------
__all__ += ["FusionEngine", "clipped_count"]

@final
class FusionEngine:
    def __new__(
        cls,
        h: int,
        w: int,
        c: int,
        *,
        n: float,
        truncate: float,
        median_size: int,
        threshold: float,
        normalised: bool,
        high: float,
        low: float,
        clip_high: float,
        clip_low: float,
        opening: int,
        dilation: int,
        weights: str,
        sigma: float,
        floor: float,
        feather: float,
        levels: int,
        alignment_level: int,
    ) -> FusionEngine: ...
    @property
    def shape(self) -> tuple[int, int, int]: ...
    def pass_times(self) -> list[tuple[str, float]]: ...
    def detect(
        self,
        primary: npt.NDArray[np.uint8],
        secondary: npt.NDArray[np.uint8] | None = None,
        activity: npt.NDArray[np.float32] | None = None,
    ) -> tuple[int, int, float]: ...
    def masks(self) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_], npt.NDArray[np.float32]]: ...
    def histograms(self) -> tuple[npt.NDArray[np.uint64], npt.NDArray[np.uint64] | None]: ...
    def blend(
        self,
        primary: npt.NDArray[np.uint8],
        secondary: npt.NDArray[np.uint8],
        alignment: str,
        table: npt.NDArray[np.float32] | None = None,
        activity: npt.NDArray[np.float32] | None = None,
        cover: npt.NDArray[np.bool_] | None = None,
        protect: tuple[float, float, bool] | None = None,
    ) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.float32]]: ...

# --- fusion kernels (blur, activity, median, pyramids, Laplacian blending)
__all__ += [
    "gaussian_blur_f32",
    "activity_spatial",
    "median_filter_f32",
    "pyr_down_f32",
    "pyr_up_f32",
    "laplacian_blend",
    "to_u8",
]

def gaussian_blur_f32(image: npt.NDArray[np.float32], sigma: float, truncate: float) -> npt.NDArray[np.float32]: ...
def activity_spatial(
    image: npt.NDArray[np.uint8] | npt.NDArray[np.float32], n: float, scale: float, truncate: float
) -> npt.NDArray[np.float32]: ...
def median_filter_f32(image: npt.NDArray[np.float32], size: int) -> npt.NDArray[np.float32]: ...
def pyr_down_f32(image: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]: ...
def pyr_up_f32(image: npt.NDArray[np.float32], dst_h: int, dst_w: int) -> npt.NDArray[np.float32]: ...
def laplacian_blend(
    a: npt.NDArray[np.uint8] | npt.NDArray[np.float32],
    b: npt.NDArray[np.uint8] | npt.NDArray[np.float32],
    mask: npt.NDArray[np.float32],
    levels: int,
    lut_a: npt.NDArray[np.float32] | None = None,
) -> npt.NDArray[np.float32]: ...
def to_u8(image: npt.NDArray[np.float32]) -> npt.NDArray[np.uint8]: ...

# --- geometry: homography warp (feat-mefssim) --------------------------------
__all__ += ["warp_homography"]

def warp_homography(
    image: npt.NDArray[np.generic],
    matrix: list[list[float]],
    out_h: int,
    out_w: int,
    border: str,
    return_valid: bool,
) -> tuple[npt.NDArray[np.generic], npt.NDArray[np.bool_] | None]: ...

# --- texture: LBP-family code images (feat-tex) ------------------------------
__all__ += ["lbp", "cs_lbp", "oc_lbp", "ltp", "iltp", "lqp", "lbp3d"]

def lbp(
    image: npt.NDArray[np.uint8], points: int, radius: float, method: str, sampling: str, mode: str
) -> npt.NDArray[np.uint8] | npt.NDArray[np.uint16]: ...
def cs_lbp(
    image: npt.NDArray[np.uint8], points: int, radius: float, threshold: float, mode: str
) -> npt.NDArray[np.uint8]: ...
def oc_lbp(image: npt.NDArray[np.uint8], points: int, radius: float, mode: str) -> npt.NDArray[np.uint8]: ...
def ltp(
    image: npt.NDArray[np.uint8], threshold: float, mapping: str | None, mode: str
) -> npt.NDArray[np.uint8]: ...
def iltp(image: npt.NDArray[np.uint8], threshold: float, mode: str) -> npt.NDArray[np.uint16]: ...
def lqp(image: npt.NDArray[np.uint8], t1: float, t2: float, mode: str) -> npt.NDArray[np.uint8]: ...
def lbp3d(image: npt.NDArray[np.uint8], step: int, mode: str) -> npt.NDArray[np.uint8]: ...

# --- texture (LDP, LPQ, SDH) (feat-tex2) -------------------------------------
__all__ += ["ldp", "lpq", "lpq_covariance", "sdh"]

def ldp(image: npt.NDArray[np.uint8], mode: str, strict: bool) -> npt.NDArray[np.uint8]: ...
def lpq(
    image: npt.NDArray[np.uint8],
    window: int,
    freq_estimation: str,
    whitening: npt.NDArray[np.float64] | None,
    mode: str,
) -> npt.NDArray[np.uint8]: ...
def lpq_covariance(window: int, rho: float, freq_estimation: str) -> npt.NDArray[np.float64]: ...
def sdh(
    image: npt.NDArray[np.uint8], displacements: list[tuple[int, int]], levels: int, mode: str
) -> npt.NDArray[np.uint8] | npt.NDArray[np.uint16]: ...

# --- instrument pipeline stages, one call each (feat-inst, issue 16) ----------
__all__ += ["instrument_grow", "instrument_level", "instrument_line_pairs", "instrument_longest_run", "instrument_view"]

def instrument_grow(
    small: npt.NDArray[np.generic] | None,
    feature: npt.NDArray[np.uint8],
    cores: npt.NDArray[np.uint32],
    view: npt.NDArray[np.bool_],
    scale: int,
    connectivity: int,
    queue: str,
    background_threshold: int | None,
    fill_max: int | None,
) -> npt.NDArray[np.uint32]: ...

_Segment = tuple[float, float, tuple[float, float], tuple[float, float], int, float]

def instrument_line_pairs(
    points: npt.NDArray[np.float64],
    shape: tuple[int, int],
    theta: npt.NDArray[np.float64],
    cos: npt.NDArray[np.float64],
    sin: npt.NDArray[np.float64],
    orientation: npt.NDArray[np.float32] | None,
    tolerance: float,
    region: npt.NDArray[np.bool_] | None,
    num_peaks: int,
    epsilon: float,
    max_pair_angle: float,
    min_pair_width: float,
    peak_threshold: float,
    max_gap: float,
    min_inliers: int,
    min_fill: float,
    max_outside_fill: float,
) -> tuple[list[_Segment], list[tuple[int, int]]]: ...
def instrument_longest_run(points: npt.NDArray[np.float64], max_gap: float) -> _Segment | None: ...
def instrument_level(
    feature: npt.NDArray[np.uint8],
    high: npt.NDArray[np.bool_],
    view: npt.NDArray[np.bool_],
    image: npt.NDArray[np.generic] | None,
    threshold: int,
    min_region: int,
    connectivity: int,
    elongation: bool,
    contrast: bool,
) -> tuple[
    npt.NDArray[np.uint32],
    npt.NDArray[np.float64],
    npt.NDArray[np.uint64],
    npt.NDArray[np.uint64],
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
]: ...
def instrument_view(
    dark: npt.NDArray[np.bool_] | None, shape: tuple[int, int], margin: int
) -> npt.NDArray[np.bool_]: ...
# --- sky: native similarity search and front end (feat-sky) ------------------
__all__ += ["sky_search", "sky_front_end", "sky_upsample_labels"]

def sky_search(
    query: npt.NDArray[np.float32],
    indptr: npt.NDArray[np.uint64],
    rows: npt.NDArray[np.uint32],
    vals: npt.NDArray[np.float32],
    sky: npt.NDArray[np.bool_],
    k: int,
    rule: str,
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.float64]]: ...
def sky_front_end(
    rgb: npt.NDArray[np.uint8],
    roi: npt.NDArray[np.bool_] | None,
    invariant: str | None,
    window: int | None,
    exponential: bool,
    scale: int,
) -> npt.NDArray[np.uint16]: ...
def sky_upsample_labels(labels: npt.NDArray[np.uint32], scale: int, h: int, w: int) -> npt.NDArray[np.uint32]: ...
