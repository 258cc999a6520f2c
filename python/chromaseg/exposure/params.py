"""The parameters of the exposure pipeline: :class:`FusionParams`, :data:`DEFAULT`, :data:`PAPER`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from .._validate import check_fields, replace_fields, float_param
from ..errors import InvalidInputError


ActivityMethod = Literal["spatial", "fft"]
Boundary = Literal["mirror", "periodic"]
Weights = Literal["activity", "mask"]
Radiometric = Literal["histogram", "joint", "ratio", "exposure", "none"]


@dataclass(frozen=True)
class FusionParams:
    """Every parameter of :func:`fuse`, with the paper's values where it
    gives them.

    Attributes
    ----------
    method : {"spatial", "fft"}
        How the activity is computed (:func:`activity`). "fft": the paper's
        eq. 14 with numpy's FFT; "spatial": the same quantity as a Gaussian
        blur of σ = √(2N) minus the image (Rust), the fast default.
    n : float
        Diffusion time N (sheet H.1; σ_equiv = √(2N) px). The paper does not
        give it; 5 (σ = 3.2 px) by default.
    boundary : {"mirror", "periodic"}
        Border rule of the FFT path (mirror = no flux, Neumann; periodic =
        the FFT's wrap-around). The spatial path always mirrors.
    median_size : int
        The activity-enhancement median filter (odd; the paper does not
        give the size; 5 by default, 1 disables).
    threshold : float
        Near-zero activity threshold (paper: 0.1), on |a| / max|a| when
        ``threshold_mode="normalised"`` (sheet H.1), on the raw |a| when
        "absolute".
    threshold_mode : {"normalised", "absolute"}
    over_level, under_level : float
        A low-activity pixel is over-exposed when its luma is at least
        ``over_level``, under-exposed when at most ``under_level`` (the paper
        splits the two cases by brightness without giving levels).
    clip_high, clip_low : float
        Clipped pixels (luma ≥ ``clip_high`` or ≤ ``clip_low``) are saturated
        whatever their activity (chromaseg: the activity of a clipped
        plateau's rim is not zero). ``clip_high > 1`` / ``clip_low < 0``
        disable the rule.
    opening, dilation : int
        Radii (disk) of the morphological opening that removes specks from
        the saturation mask and of the dilation that makes it cover the
        boundary of the saturated regions.
    min_fraction : float
        A frame needs restoration when at least this fraction of its pixels
        is saturated; below it :func:`fuse` returns the primary frame.
    weights : {"activity", "mask"}
        "mask": the paper — the secondary is taken inside the saturation
        mask (where the secondary itself is not clipped), optionally
        feathered. "activity": chromaseg's soft form — the secondary's
        weight M = w_s / (w_p + w_s), wₓ = (|aₓ|/A + floor) · exp(−(fₓ − ½)² /
        2σ²) with the clip rule (:func:`fusion_weights`), restricted to
        nothing when the frame needs no restoration.
    exposedness_sigma, activity_floor : float
        σ and floor of the "activity" weights.
    feather : float
        σ (px) of a Gaussian blur of the binary mask with ``weights="mask"``
        (0: none, the paper).
    radiometric : {"histogram", "joint", "ratio", "exposure", "none"}
        Radiometric alignment of the secondary (:func:`intensity_mapping`).
        "histogram": an intensity mapping function from the two histograms
        (no pixel correspondence needed, Grossberg and Nayar); "joint": from
        pixels valid in both frames (needs geometric alignment); "ratio": one
        gain per channel; "exposure": the gain from ``exposure_values``;
        "none": the paper (pixels replaced as they are).
    exposure_values : tuple of float or None
        (EV_primary, EV_secondary) for ``radiometric="exposure"``.
    gamma : float
        Encoding gamma of 8-bit frames, used by "exposure" to turn a linear
        exposure ratio into a gain on the samples.
    alignment_strength : float
        λ in [0, 1]: how far the secondary is moved onto the primary's
        radiometry (0: not at all, the paper; 1: wholly, the default — the
        restored image is photometrically consistent with the primary up to
        the roll-off, measured as a mean change of ~11 levels of the
        primary's well-exposed pixels against ~60 for MergeMertens).
    alignment_band : {"base", "full"}
        "full": the aligned table applied to every pixel; "base": only the
        low-pass band (the Laplacian levels from ``alignment_level`` up) is
        aligned and the finer detail keeps the secondary's own contrast.
    alignment_level : int
        Pyramid level from which "base" aligns (6: structures of ≳ 64 px).
    knee, white : float
        An aligned table that leaves the 8-bit range (an over-exposed
        primary's highlights cannot be reproduced in its own range) is
        rolled off smoothly above ``knee`` towards ``white`` (unit scale,
        slope 1 at the knee); a darkening table gets the mirrored toe below
        ``1 − knee`` towards ``1 − white``. The default 0.5 / 0.8 leaves
        headroom for the secondary's own detail, which is added on top of the
        aligned base.
    protect : float or None
        After blending, restored values above this luma-scale level are
        rolled off towards ``protect + 0.6 (1 − protect)`` in proportion to
        the secondary's weight w (by min(1, 2w)) (toe below ``1 − protect`` when restoring
        shadows), so that restored pixels stay distinguishable from clipped
        ones; the primary's own pixels are untouched. None: off (the
        paper).
    geometric : {"none", "phase"}
        Geometric alignment of the secondary: none (co-located cameras or a
        given ``homography`` in :func:`fuse`), or a global shift from
        :func:`phase_correlation`.
    levels : int
        Levels of the Laplacian pyramids, the base included (capped so that
        the top level has a side ≥ 1).
    """

    method: ActivityMethod = "spatial"
    n: float = 5.0
    boundary: Boundary = "mirror"
    median_size: int = 5
    threshold: float = 0.1
    threshold_mode: Literal["normalised", "absolute"] = "normalised"
    over_level: float = 0.85
    under_level: float = 0.15
    clip_high: float = 0.97
    clip_low: float = 0.03
    opening: int = 1
    dilation: int = 3
    min_fraction: float = 0.001
    weights: Weights = "activity"
    exposedness_sigma: float = 0.3
    activity_floor: float = 0.02
    feather: float = 2.0
    radiometric: Radiometric = "histogram"
    exposure_values: tuple[float, float] | None = None
    gamma: float = 2.2
    alignment_strength: float = 1.0
    alignment_band: Literal["base", "full"] = "base"
    alignment_level: int = 6
    knee: float = 0.5
    white: float = 0.8
    geometric: Literal["none", "phase"] = "none"
    levels: int = 7
    protect: float | None = 0.92

    def replace(self, **changes: Any) -> FusionParams:
        """A copy with some parameters changed (unknown names raise)."""
        result: FusionParams = replace_fields(self, "fusion", changes)
        return result

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise :class:`InvalidInputError` naming the first bad parameter
        (every field has a type and bounds, :data:`_RULES`)."""
        check_fields(self, _RULES)
        if self.median_size % 2 == 0:
            raise InvalidInputError(f"median_size: expected an odd size, got {self.median_size}")
        if self.white <= self.knee:
            raise InvalidInputError(f"white: must exceed knee ({self.knee}), got {self.white}")
        ev = self.exposure_values
        if ev is not None:
            if not isinstance(ev, (tuple, list)) or len(ev) != 2:
                raise InvalidInputError(f"exposure_values: expected (EV_primary, EV_secondary), got {ev!r}")
            for v in ev:
                float_param("exposure_values", v, -1e3, 1e3)
        elif self.radiometric == "exposure":
            raise InvalidInputError("exposure_values: radiometric='exposure' needs (EV_primary, EV_secondary), got None")


_UNIT = ("float", 0.0, 1.0)
#: Type and bounds of every :class:`FusionParams` field.
_RULES: dict[str, tuple[Any, ...]] = {
    "method": ("choice", ("spatial", "fft")),
    "n": ("float", 1e-3, 1e4),
    "boundary": ("choice", ("mirror", "periodic")),
    "median_size": ("int", 1, 99),
    "threshold": ("float", 0.0, 1e6),
    "threshold_mode": ("choice", ("normalised", "absolute")),
    "over_level": _UNIT,
    "under_level": _UNIT,
    "clip_high": ("float", 0.0, 2.0),
    "clip_low": ("float", -1.0, 1.0),
    "opening": ("int", 0, 64),
    "dilation": ("int", 0, 256),
    "min_fraction": _UNIT,
    "weights": ("choice", ("activity", "mask")),
    "exposedness_sigma": ("float", 0.05, 10.0),
    "activity_floor": ("float", 0.0, 10.0),
    "feather": ("float", 0.0, 256.0),
    "radiometric": ("choice", ("histogram", "joint", "ratio", "exposure", "none")),
    "exposure_values": ("any",),
    "gamma": ("float", 0.1, 10.0),
    "alignment_strength": _UNIT,
    "alignment_band": ("choice", ("base", "full")),
    "alignment_level": ("int", 1, 16),
    "knee": _UNIT,
    "white": _UNIT,
    "geometric": ("choice", ("none", "phase")),
    "levels": ("int", 1, 32),
    "protect": ("float?", 0.0, 1.0),
}


DEFAULT = FusionParams()
"""chromaseg's configuration (see the module notes and docs/evaluation.md)."""

PAPER = FusionParams(
    method="fft",
    boundary="periodic",
    clip_high=2.0,
    clip_low=-1.0,
    weights="mask",
    feather=0.0,
    radiometric="none",
    alignment_strength=0.0,
    protect=None,
)
"""Kim and Kim's configuration: FFT activity (periodic, as a plain FFT
implies), binary saturation mask from near-zero activity only, pixels
replaced without radiometric alignment, Laplacian blending."""
