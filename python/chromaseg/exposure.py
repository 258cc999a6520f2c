"""Saturation detection and two-exposure fusion for light-invariant SLAM.

Kim and Kim's method ("Light condition invariant visual SLAM via entropy
based image fusion", 2017): two cameras side by side, one exposed 2–3 EV
below the other; where the primary frame has lost its information to over-
or under-exposure, the pixels are taken from the secondary frame and
blended across the boundary with Laplacian pyramids. Every stage is public:

1. :func:`activity` — the pixel activity of Ferraro et al. (entropy
   production under heat diffusion, the paper's eq. 14), with numpy's FFT as
   the paper computes it (``method="fft"``) or as the equivalent Gaussian
   blur minus the image in Rust (``method="spatial"``, the fast default).
2. :func:`saturation_mask` — the activity enhanced by a median filter, the
   near-zero-activity mask (threshold 0.1 on the normalised activity),
   split into over- and under-exposed parts by brightness, cleaned
   morphologically; a frame-level verdict.
3. :func:`intensity_mapping` — the radiometric alignment of the secondary
   frame onto the primary one (an intensity mapping function estimated from
   the two histograms, from pixels valid in both, or from given exposure
   values), so that restored pixels are photometrically consistent with the
   primary camera. :func:`phase_correlation` and
   :func:`chromaseg.geometry.warp_homography` align two side-by-side
   cameras geometrically.
4. :func:`fusion_weights` and :func:`chromaseg.pyramid.laplacian_blend`
   (Burt and Adelson) — :func:`fuse` assembles them and returns a
   :class:`FusionResult`.
5. :class:`ExposureFuser` for streams (skips frames that need no
   restoration, as the paper does) and the exposure-value helpers of the
   paper's eqs. 1–3 (:func:`exposure_value`, :func:`next_exposure_value`,
   :func:`secondary_exposure_value`).

:data:`PAPER` is the paper's configuration (FFT activity, binary saturation
mask, plain replacement, Laplacian blending); :data:`DEFAULT` is chromaseg's,
chosen on the brackets of ``docs/evaluation.md`` (soft activity-based
weights, histogram-based radiometric alignment of the low-frequency band,
the spatial activity). The choices are listed in each parameter's
description.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal, Mapping

import numpy as np

from . import _core, filters
from ._validate import as_array, bool_param, check_fields, choice_param, float_param, instance_param, int_param, real_array
from .errors import InvalidDtypeError, InvalidInputError

__all__ = [
    "FusionParams",
    "PAPER",
    "DEFAULT",
    "SaturationMask",
    "FusionResult",
    "activity",
    "saturation_mask",
    "fusion_weights",
    "intensity_mapping",
    "phase_correlation",
    "fuse",
    "ExposureFuser",
    "exposure_value",
    "exposure_ratio",
    "next_exposure_value",
    "secondary_exposure_value",
    "exposure_time",
]

_TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------
# input handling
# --------------------------------------------------------------------------


def _frame(image: Any, name: str) -> np.ndarray:
    """A frame as a C-contiguous (M, N) or (M, N, C) array of uint8, uint16,
    float32 or float64 (floats finite, nominally in [0, 1])."""
    a = as_array(image, name)
    if a.ndim not in (2, 3):
        raise InvalidInputError(f"{name}: expected a frame of shape (M, N) or (M, N, 3), got shape {a.shape}")
    if a.ndim == 3 and a.shape[2] not in (1, 3):
        raise InvalidInputError(
            f"{name}: expected 1 or 3 channels on the last axis, got shape {a.shape}"
        )
    if a.shape[0] == 0 or a.shape[1] == 0:
        raise InvalidInputError(f"{name}: the frame is empty (shape {a.shape})")
    dt = a.dtype
    if dt == np.bool_ or dt.kind not in "uif":
        raise InvalidDtypeError(f"{name}: expected uint8, uint16 or float, got dtype {dt}")
    if not dt.isnative:
        a = a.astype(dt.newbyteorder("="))
    if a.dtype.kind == "f":
        if a.dtype not in (np.float32, np.float64):
            a = a.astype(np.float64 if a.dtype.itemsize > 4 else np.float32)
        if not np.isfinite(a).all():
            raise InvalidInputError(f"{name}: contains NaN or infinite values")
    elif a.dtype not in (np.uint8, np.uint16):
        raise InvalidDtypeError(f"{name}: expected uint8, uint16 or float, got dtype {a.dtype}")
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[:, :, 0]
    return np.ascontiguousarray(a)


def _full_scale(a: np.ndarray) -> float:
    return {np.dtype(np.uint8): 255.0, np.dtype(np.uint16): 65535.0}.get(a.dtype, 1.0)


def _luma(a: np.ndarray) -> np.ndarray:
    """Rec. 601 luma on the unit scale, float32 (M, N)."""
    if a.ndim == 3:
        y = _core.luminance(a)
        return np.ascontiguousarray(y, dtype=np.float32)
    if a.dtype == np.uint8:
        return _core.apply_lut(a[:, :, None], _UNIT_LUT)[:, :, 0]
    return (a.astype(np.float32) / np.float32(_full_scale(a))).astype(np.float32)


_UNIT_LUT = (np.arange(256, dtype=np.float32) / np.float32(255.0))[None, :].copy()
_IDENTITY_LUT = np.arange(256, dtype=np.float32)[None, :].copy()


def _as_u8(a: np.ndarray) -> np.ndarray:
    """An 8-bit view of a frame for histograms and tables (exact for uint8)."""
    if a.dtype == np.uint8:
        return a
    x = a.astype(np.float32) * np.float32(255.0 / _full_scale(a))
    return _core.to_u8(np.ascontiguousarray(x))


# --------------------------------------------------------------------------
# parameters
# --------------------------------------------------------------------------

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
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise InvalidInputError(f"unknown fusion parameter(s): {', '.join(sorted(unknown))}")
        return dataclasses.replace(self, **changes)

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


# --------------------------------------------------------------------------
# activity and saturation
# --------------------------------------------------------------------------


def _dct2_axis(x: np.ndarray, axis: int) -> np.ndarray:
    """Unnormalised DCT-II along one axis with one complex FFT of the same
    length (Makhoul 1980): the spectrum of the half-sample-symmetric
    extension, without building it."""
    x = np.moveaxis(x, axis, -1)
    n = x.shape[-1]
    v = np.concatenate([x[..., 0::2], x[..., 1::2][..., ::-1]], axis=-1)
    X = (np.fft.fft(v, axis=-1) * np.exp(-1j * np.pi * np.arange(n) / (2 * n))).real
    return np.moveaxis(X, -1, axis)


def _idct2_axis(X: np.ndarray, axis: int) -> np.ndarray:
    """The inverse of :func:`_dct2_axis` (a DCT-III, scaled)."""
    X = np.moveaxis(X, axis, -1)
    n = X.shape[-1]
    rev = np.concatenate([np.zeros(X.shape[:-1] + (1,)), X[..., :0:-1]], axis=-1)
    v = np.fft.ifft(np.exp(1j * np.pi * np.arange(n) / (2 * n)) * (X - 1j * rev), axis=-1).real
    x = np.empty_like(v)
    h = (n + 1) // 2
    x[..., 0::2] = v[..., :h]
    x[..., 1::2] = v[..., h:][..., ::-1]
    return np.moveaxis(x, -1, axis)


def _activity_fft(f: np.ndarray, n: float, boundary: str) -> np.ndarray:
    """The paper's eq. 14 with numpy's FFT on one (M, N) float plane.

    "periodic": ``rfft2`` of the frame as it is. "mirror": the FFT of the
    frame reflected to 2M × 2N, computed as a DCT-II per axis with FFTs of
    the original length (the symmetric extension's spectrum is real and
    even; frequencies πk/N, πl/M); equal to padding with
    ``np.pad(mode="symmetric")`` and ``fft2`` to ~1e-15, at a third of the
    cost."""
    h, w = f.shape
    x = f.astype(np.float64)
    if boundary == "mirror":
        F = _dct2_axis(_dct2_axis(x, 0), 1)
        v = np.pi * np.arange(h) / h
        u = np.pi * np.arange(w) / w
        F *= np.expm1(-n * (v[:, None] ** 2 + u[None, :] ** 2))
        return (_idct2_axis(_idct2_axis(F, 1), 0) / _TWO_PI).astype(np.float32)
    v = _TWO_PI * np.fft.fftfreq(h)
    u = _TWO_PI * np.fft.rfftfreq(w)
    symbol = np.expm1(-n * (v[:, None] ** 2 + u[None, :] ** 2))
    a = np.fft.irfft2(np.fft.rfft2(x) * symbol, s=(h, w)) / _TWO_PI
    return a.astype(np.float32)


def activity(
    image: Any,
    n: float = 5.0,
    *,
    method: ActivityMethod = "spatial",
    boundary: Boundary = "mirror",
    per_channel: bool = False,
    truncate: float = 4.0,
) -> np.ndarray:
    r"""Pixel activity: the change of each pixel during a heat diffusion of
    duration N (Ferraro et al.; Kim and Kim's eq. 14).

    .. math:: a = \mathcal{F}^{-1}\{\mathcal{F}\{f\}\,(e^{-N(u^2+v^2)} - 1)\} / 2\pi

    with f the frame on the unit scale (uint8 / 255, uint16 / 65535, floats
    as they are) and u, v angular frequencies in rad/pixel (numpy ``fftfreq``
    order × 2π), so that the diffusion equals a Gaussian blur of
    σ = √(2N) px: a = (G_σ * f − f) / 2π. It is negative on bright details,
    positive on dark ones and zero where the frame is flat — in particular
    on saturated plateaus.

    Parameters
    ----------
    image : (M, N) or (M, N, 3) array_like
        Frame. Colour frames use their Rec. 601 luma unless ``per_channel``.
    n : float
        Diffusion time N > 0.
    method : {"spatial", "fft"}, keyword-only
        "fft": numpy's real FFT (float64 inside), as the paper; "spatial":
        the sampled Gaussian of radius ⌈truncate·σ⌉ in Rust (float32), the
        fast path. They agree to ~1e-4 of the activity's range for N ≥ 1
        (the Gaussian's truncation and sampling).
    boundary : {"mirror", "periodic"}, keyword-only
        FFT border rule: "mirror" is the FFT of the frame reflected to
        2M × 2N (no flux across the border, sheet H.1), computed as a DCT-II
        per axis with same-length FFTs; "periodic" wraps around. The spatial
        path always mirrors (half-sample symmetric).
    per_channel : bool, keyword-only
        Return one activity per channel, (M, N, C).
    truncate : float, keyword-only
        Spatial path: kernel radius in σ.

    Returns
    -------
    (M, N) or (M, N, C) float32 ndarray

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        Bad frame (shape, dtype, NaN) or parameter.

    References
    ----------
    M. Ferraro, G. Boccignone, T. Caelli, "Entropy-based representation of
    image information", Pattern Recognition Letters 23(12), 2002.
    J. Makhoul, "A fast cosine transform in one and two dimensions", IEEE
    Trans. ASSP 28(1), 1980 (the DCT by same-length FFTs).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.exposure import activity
    >>> f = np.zeros((32, 32), np.uint8); f[16, 16] = 255
    >>> a = activity(f, 1.0)
    >>> bool(a[16, 16] < 0 < a[16, 18]), bool(abs(activity(np.full((8, 8), 255, np.uint8))).max() < 1e-6)
    (True, True)
    >>> spatial, fft = activity(f, 5.0), activity(f, 5.0, method="fft")
    >>> bool(np.abs(spatial - fft).max() < 1e-4 * np.abs(fft).max() + 1e-6)
    True
    """
    a = _frame(image, "image")
    n = float_param("n", n, 1e-3, 1e4)
    choice_param("method", method, ("spatial", "fft"))
    choice_param("boundary", boundary, ("mirror", "periodic"))
    truncate = float_param("truncate", truncate, 0.5, 100.0)
    if bool_param("per_channel", per_channel) and a.ndim == 3:
        planes = [np.ascontiguousarray(a[:, :, c]) for c in range(a.shape[2])]
        return np.stack([_activity_plane(p, n, method, boundary, truncate) for p in planes], axis=-1)
    plane = _luma(a) if a.ndim == 3 else a
    return _activity_plane(plane, n, method, boundary, truncate)


def _activity_plane(p: np.ndarray, n: float, method: str, boundary: str, truncate: float) -> np.ndarray:
    if method == "fft":
        f = p.astype(np.float64) / _full_scale(p)
        return _activity_fft(f, n, boundary)
    if p.dtype == np.uint8:
        return _core.activity_spatial(p, float(n), 1.0 / 255.0, float(truncate))
    f32 = np.ascontiguousarray(p, dtype=np.float32)
    return _core.activity_spatial(f32, float(n), 1.0 / _full_scale(p), float(truncate))


@dataclass(frozen=True)
class SaturationMask:
    """The saturation detection of one frame (:func:`saturation_mask`).

    Attributes
    ----------
    mask : (M, N) bool ndarray
        Saturated pixels (over or under), after morphology.
    over, under : (M, N) bool ndarray
        Over- and under-exposed parts of ``mask``.
    activity : (M, N) float32 ndarray
        The enhanced (median-filtered) activity.
    fraction, over_fraction, under_fraction : float
        Shares of the frame.
    needs_restoration : bool
        ``fraction >= min_fraction``.
    """

    mask: np.ndarray
    over: np.ndarray
    under: np.ndarray
    activity: np.ndarray
    fraction: float
    over_fraction: float
    under_fraction: float
    needs_restoration: bool


def _median(a: np.ndarray, size: int) -> np.ndarray:
    if size <= 1:
        return a
    return _core.median_filter_f32(np.ascontiguousarray(a, dtype=np.float32), int(size))


def _activity_of(a: np.ndarray, luma: np.ndarray, p: FusionParams) -> np.ndarray:
    if p.method == "fft":
        act = _activity_fft(luma.astype(np.float64), p.n, p.boundary)
    elif a.ndim == 2 and a.dtype == np.uint8:
        act = _core.activity_spatial(a, float(p.n), 1.0 / 255.0, 4.0)
    else:
        act = _core.activity_spatial(luma, float(p.n), 1.0, 4.0)
    return _median(act, p.median_size)


def _morph(m: np.ndarray, p: FusionParams) -> np.ndarray:
    if p.opening > 0 and m.any():
        m = filters.binary_dilation(filters.binary_erosion(m, p.opening, shape="disk"), p.opening, shape="disk")
    if p.dilation > 0 and m.any():
        m = filters.binary_dilation(m, p.dilation, shape="disk")
    return m


def _classes(luma: np.ndarray, act: np.ndarray, p: FusionParams) -> tuple[np.ndarray, np.ndarray]:
    cls, _, _, _ = _core.saturation_classes(
        luma,
        act,
        float(p.threshold),
        p.threshold_mode == "normalised",
        float(p.over_level),
        float(p.under_level),
        float(p.clip_high),
        float(p.clip_low),
    )
    return cls == 1, cls == 2


def saturation_mask(image: Any, params: FusionParams = DEFAULT, **overrides: Any) -> SaturationMask:
    """Detect the over- and under-exposed regions of a frame.

    The activity (:func:`activity`, ``params.method``) is enhanced with a
    median filter; pixels whose |a| is near zero (≤ ``threshold`` × max|a|)
    have lost their information. Those with luma ≥ ``over_level`` are
    over-exposed, those ≤ ``under_level`` under-exposed; clipped pixels
    (``clip_high`` / ``clip_low``) are saturated whatever their activity.
    Each part is opened (radius ``opening``) and dilated (``dilation``).

    Parameters
    ----------
    image : (M, N) or (M, N, 3) array_like
        uint8, uint16 or float frame (floats on [0, 1]).
    params : FusionParams
        Detection parameters (the other fields are ignored).
    **overrides
        Parameters to change, by name.

    Returns
    -------
    SaturationMask

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        Bad frame or parameter.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.exposure import saturation_mask
    >>> rng = np.random.default_rng(0)
    >>> f = rng.integers(40, 200, (64, 64)).astype(np.uint8)
    >>> f[:, 32:] = 255                    # the right half is burnt out
    >>> s = saturation_mask(f)
    >>> bool(s.over[:, 40:].all()), bool(s.over[:, :24].any()), s.needs_restoration
    (True, False, True)
    """
    instance_param("params", params, FusionParams, allow_none=False)
    p = params.replace(**overrides) if overrides else params
    p.validate()
    a = _frame(image, "image")
    return _detect(a, _luma(a), p)


def _detect(a: np.ndarray, luma: np.ndarray, p: FusionParams) -> SaturationMask:
    """The detection of :func:`saturation_mask` on a validated frame."""
    act = _activity_of(a, luma, p)
    over, under = _classes(luma, act, p)
    over, under = _morph(over, p), _morph(under, p)
    under &= ~over
    mask = over | under
    size = mask.size
    frac = float(np.count_nonzero(mask)) / size
    return SaturationMask(
        mask=mask,
        over=over,
        under=under,
        activity=act,
        fraction=frac,
        over_fraction=float(np.count_nonzero(over)) / size,
        under_fraction=float(np.count_nonzero(under)) / size,
        needs_restoration=frac >= p.min_fraction and frac > 0,
    )


def fusion_weights(
    luma_primary: Any,
    luma_secondary: Any,
    activity_primary: Any,
    activity_secondary: Any,
    *,
    sigma: float = 0.3,
    floor: float = 0.02,
    clip_high: float = 0.97,
    clip_low: float = 0.03,
) -> np.ndarray:
    """Soft weight of the secondary exposure at each pixel.

    wₓ = (|aₓ| / A + floor) · exp(−(fₓ − ½)² / 2σ²), A the largest |a| over
    both frames, and M = w_s / (w_p + w_s) (½ where both are 0); where one
    frame is clipped (luma ≥ ``clip_high`` or ≤ ``clip_low``) and the other
    is not, M goes wholly to the other. M = 1 takes the secondary. The
    exponential is read from a 1024-step table (relative error < 1e-3).

    Parameters
    ----------
    luma_primary, luma_secondary : (M, N) array_like
        Lumas on the unit scale.
    activity_primary, activity_secondary : (M, N) array_like
        Their (enhanced) activities.
    sigma, floor, clip_high, clip_low : float, keyword-only

    Returns
    -------
    (M, N) float32 ndarray in [0, 1]

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.exposure import fusion_weights
    >>> fp, fs = np.array([[1.0, 0.5]]), np.array([[0.6, 0.5]])
    >>> a = np.array([[0.0, 0.1]])
    >>> fusion_weights(fp, fs, a, a)
    array([[1. , 0.5]], dtype=float32)
    """
    arrs = []
    for name, v in (
        ("luma_primary", luma_primary),
        ("luma_secondary", luma_secondary),
        ("activity_primary", activity_primary),
        ("activity_secondary", activity_secondary),
    ):
        x = as_array(v, name)
        if x.ndim != 2 or x.dtype.kind not in "uif":
            raise InvalidInputError(f"{name}: expected a real (M, N) array, got shape {x.shape}, dtype {x.dtype}")
        x = np.ascontiguousarray(x, dtype=np.float32)
        if not np.isfinite(x).all():
            raise InvalidInputError(f"{name}: contains NaN or infinite values")
        arrs.append(x)
    for name, v in (("sigma", sigma), ("floor", floor)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0 or (name == "floor" and v == 0)):
            raise InvalidInputError(f"{name}: expected a positive number, got {v!r}")
    return _core.fusion_weights(arrs[0], arrs[1], arrs[2], arrs[3], float(sigma), float(floor), float(clip_high), float(clip_low))


# --------------------------------------------------------------------------
# radiometric alignment
# --------------------------------------------------------------------------


def _rolloff(g: np.ndarray, knee: float, white: float) -> tuple[np.ndarray, bool, bool]:
    """Bring a mapping that leaves the 8-bit range back into it smoothly
    (8-bit scale, one row per channel).

    A row whose values exceed 255 is rolled off above ``knee`` towards
    ``white`` (y = knee + s·(1 − e^{−(g − knee)/s}), s = white − knee: slope 1
    at the knee); a row that darkens (its mean gain below 0.95) gets the
    mirrored toe below 255 − knee towards 255 − white, so that shadows it
    maps under the primary's black stay distinguishable. Rows that stay in
    range and do not darken (an identity mapping, for one) are unchanged.
    Also returns whether any row was rolled off at the top and at the
    bottom.
    """
    out = g.astype(np.float64).copy()
    span = white - knee
    lv = np.arange(1, 256, dtype=np.float64)
    exceeds = darkens = False
    for c in range(out.shape[0]):
        row = out[c]
        if row.max() > 255.5:
            exceeds = True
            hi = row > knee
            row[hi] = knee + span * -np.expm1(-(row[hi] - knee) / span)
        if np.mean(row[1:] / lv) < 0.95:
            darkens = True
            toe = 255.0 - knee
            lo = row < toe
            row[lo] = toe - span * -np.expm1(-(toe - row[lo]) / span)
    return out, exceeds, darkens


def _soft_clip(x: np.ndarray, knee: float, white: float, *, highlights: bool) -> np.ndarray:
    """The highlight roll-off of :func:`_rolloff` (``highlights``) or its
    mirrored toe on every value of an 8-bit-scale float image (float32)."""
    span = white - knee
    y = x.astype(np.float32, copy=True)
    if highlights:
        hi = y > knee
        y[hi] = knee + span * -np.expm1(-(y[hi] - knee) / span)
    else:
        toe = 255.0 - knee
        lo = y < toe
        y[lo] = toe - span * -np.expm1(-(toe - y[lo]) / span)
    return y


def _imf_histogram(hs: np.ndarray, hp: np.ndarray, clip_lo: int = 2, clip_hi: int = 253, minq: float = 0.002) -> np.ndarray | None:
    """One channel's mapping from the two 256-bin histograms (histogram
    specification), extrapolated by proportion beyond the primary's clipped
    ends; None when they overlap too little."""
    lv = np.arange(256, dtype=np.float64)
    ns, np_ = hs.sum(), hp.sum()
    if ns == 0 or np_ == 0:
        return None
    fs = np.cumsum(hs) / ns
    fp = np.cumsum(hp) / np_
    qs = fs - hs / ns / 2.0
    qp = fp - hp / np_ / 2.0
    keep = hp > 0
    g = np.interp(qs, qp[keep], lv[keep])
    qlo, qhi = fp[clip_lo], fp[clip_hi - 1]
    ok = (qs > qlo + minq) & (qs < qhi - minq) & (hs > 0)
    idx = np.nonzero(ok)[0]
    if idx.size < 2:
        return None
    i0, i1 = idx[0], idx[-1]
    g = np.interp(lv, lv[idx], g[idx])
    hi = lv > i1
    g[hi] = g[i1] * (lv[hi] + 0.5) / (i1 + 0.5)
    lo = lv < i0
    g[lo] = g[i0] * (lv[lo] + 0.5) / (i0 + 0.5)
    return np.maximum.accumulate(g)


def _imf_joint(s: np.ndarray, pr: np.ndarray, valid: np.ndarray, min_count: int = 5) -> np.ndarray | None:
    """One channel's mapping from corresponding pixels valid in both: the
    mean primary level of each secondary level, monotone, extrapolated by
    proportion."""
    lv = np.arange(256, dtype=np.float64)
    ss, pp = s[valid], pr[valid].astype(np.float64)
    cnt = np.bincount(ss, minlength=256).astype(np.float64)
    tot = np.bincount(ss, weights=pp, minlength=256)
    ok = cnt >= min_count
    idx = np.nonzero(ok)[0]
    if idx.size < 2:
        return None
    g = np.interp(lv, lv[idx], tot[idx] / cnt[idx])
    i0, i1 = idx[0], idx[-1]
    hi = lv > i1
    g[hi] = g[i1] * (lv[hi] + 0.5) / (i1 + 0.5)
    lo = lv < i0
    g[lo] = g[i0] * (lv[lo] + 0.5) / (i0 + 0.5)
    return np.maximum.accumulate(g)


def intensity_mapping(
    secondary: Any,
    primary: Any,
    *,
    method: Radiometric = "histogram",
    valid: Any = None,
    exposure_values: tuple[float, float] | None = None,
    gamma: float = 2.2,
    knee: float | None = 190.0 / 255.0,
    white: float = 240.0 / 255.0,
) -> tuple[np.ndarray, float]:
    """Radiometric alignment: a table mapping the secondary frame's 8-bit
    levels onto the primary's, per channel.

    Parameters
    ----------
    secondary, primary : (M, N) or (M, N, 3) array_like
        The two frames, same shape and dtype (non-uint8 frames are
        quantised to 8 bits for the estimate).
    method : {"histogram", "joint", "ratio", "exposure", "none"}, keyword-only
        "histogram": histogram specification g = F_p⁻¹ ∘ F_s (the intensity
        mapping function of a static scene can be read from the two
        histograms alone, Grossberg and Nayar 2003), trusted where the
        primary is not clipped (levels 2–252) and extrapolated by proportion
        beyond; "joint": the mean primary level of each secondary level over
        corresponding pixels valid in both (levels 8–247 in both; needs the
        frames registered); "ratio": the single gain per channel that best
        matches the histogram mapping (median of g(s)/s over the trusted
        levels, count-weighted); "exposure": the gain
        2^((EV_s − EV_p)/γ)... see ``exposure_values``; "none": identity.
    valid : (M, N) bool array_like, optional, keyword-only
        Pixels to use ("joint" and "histogram"; e.g. the overlap of two
        registered cameras).
    exposure_values : (float, float), keyword-only
        (EV_primary, EV_secondary) for "exposure": the secondary received
        2^(EV_s − EV_p) times less light, so its samples are multiplied by
        2^((EV_s − EV_p)/γ) (a pure-gamma camera response).
    gamma : float, keyword-only
    knee, white : float or None, keyword-only
        Roll-off of the mapped values above ``knee`` towards ``white`` (and
        the mirrored toe), unit scale; None: no roll-off (the table may then
        leave [0, 255]).

    Returns
    -------
    lut : (C, 256) float32 ndarray
        Mapped 8-bit level per channel (C = 1 for grey frames).
    ratio : float
        The estimated gain at the secondary's median level (lut / level,
        averaged over channels): the exposure ratio on the sample scale.

    Raises
    ------
    InvalidInputError
        Mismatched frames, bad method or missing exposure values.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.exposure import intensity_mapping
    >>> rng = np.random.default_rng(1)
    >>> dark = rng.integers(0, 100, (64, 64, 3)).astype(np.uint8)
    >>> bright = (dark * 2).astype(np.uint8)          # the same scene, twice the gain
    >>> lut, ratio = intensity_mapping(dark, bright, knee=None)
    >>> round(ratio, 1), bool(np.abs(lut[:, 10:90] - 2 * np.arange(10, 90)).max() <= 2)
    (2.0, True)
    """
    s = _frame(secondary, "secondary")
    pr = _frame(primary, "primary")
    if s.shape != pr.shape:
        raise InvalidInputError(f"secondary: shape {s.shape} does not match the primary's {pr.shape}")
    choice_param("method", method, ("histogram", "joint", "ratio", "exposure", "none"))
    gamma = float_param("gamma", gamma, 0.1, 10.0)
    if exposure_values is not None:
        if not isinstance(exposure_values, (tuple, list)) or len(exposure_values) != 2:
            raise InvalidInputError(f"exposure_values: expected (EV_primary, EV_secondary), got {exposure_values!r}")
        exposure_values = (float_param("exposure_values", exposure_values[0], -EV_LIMIT, EV_LIMIT),
                           float_param("exposure_values", exposure_values[1], -EV_LIMIT, EV_LIMIT))
    if knee is not None:
        knee = float_param("knee", knee, 0.0, 1.0)
        white = float_param("white", white, 0.0, 1.0)
        if white <= knee:
            raise InvalidInputError(f"white: must exceed knee ({knee}), got {white}")
    vmask = None
    if valid is not None:
        vmask = np.ascontiguousarray(as_array(valid, "valid"), dtype=bool)
        if vmask.shape != s.shape[:2]:
            raise InvalidInputError(f"valid: expected shape {s.shape[:2]}, got {vmask.shape}")
    g, ratio = _mapping(s, pr, method, vmask, exposure_values, gamma)
    if knee is not None:
        g = _rolloff(g, 255.0 * float(knee), 255.0 * float(white))[0]
    return np.ascontiguousarray(g, dtype=np.float32), ratio


def _mapping(
    s: np.ndarray,
    pr: np.ndarray,
    method: str,
    vmask: np.ndarray | None,
    exposure_values: tuple[float, float] | None,
    gamma: float,
) -> tuple[np.ndarray, float]:
    """:func:`intensity_mapping` on validated frames, before the roll-off:
    the (C, 256) float64 table and the gain at the secondary's median."""
    s8, p8 = _as_u8(s), _as_u8(pr)
    if s8.ndim == 2:
        s8, p8 = s8[:, :, None], p8[:, :, None]
    c = s8.shape[2]
    lv = np.arange(256, dtype=np.float64)
    if method == "none":
        g = np.tile(lv, (c, 1))
    elif method == "exposure":
        if exposure_values is None or len(exposure_values) != 2:
            raise InvalidInputError("exposure_values: method='exposure' needs (EV_primary, EV_secondary)")
        gain = 2.0 ** ((float(exposure_values[1]) - float(exposure_values[0])) / float(gamma))
        g = np.tile(lv * gain, (c, 1))
    else:
        if method == "joint":
            ys = [_luma(np.ascontiguousarray(x)) for x in (s8 if c == 3 else s8[:, :, 0], p8 if c == 3 else p8[:, :, 0])]
            both = (ys[0] > 8 / 255) & (ys[0] < 247 / 255) & (ys[1] > 8 / 255) & (ys[1] < 247 / 255)
            if vmask is not None:
                both &= vmask
            rows = [_imf_joint(s8[:, :, k], p8[:, :, k], both) for k in range(c)]
        else:
            if vmask is None:
                hs = _core.channel_histograms(np.ascontiguousarray(s8)).astype(np.float64)
                hp = _core.channel_histograms(np.ascontiguousarray(p8)).astype(np.float64)
            else:
                hs = np.stack([np.bincount(s8[:, :, k][vmask], minlength=256) for k in range(c)]).astype(np.float64)
                hp = np.stack([np.bincount(p8[:, :, k][vmask], minlength=256) for k in range(c)]).astype(np.float64)
            rows = [_imf_histogram(hs[k], hp[k]) for k in range(c)]
            if method == "ratio":
                gains: list[float | None] = []
                for k, r in enumerate(rows):
                    if r is None:
                        gains.append(None)
                        continue
                    w = hs[k][1:].copy()
                    ratio_k = r[1:] / lv[1:]
                    order = np.argsort(ratio_k)
                    cw = np.cumsum(w[order])
                    gains.append(float(ratio_k[order][np.searchsorted(cw, cw[-1] / 2)]) if cw[-1] > 0 else None)
                rows = [None if gk is None else lv * gk for gk in gains]
        good = [r for r in rows if r is not None]
        if not good:
            fallback = lv
        else:
            fallback = np.mean(good, axis=0)
        g = np.stack([r if r is not None else fallback for r in rows])
    # the gain at the secondary's median level, before the roll-off
    hs_all = hs if (method in ("histogram", "ratio") and vmask is None) else _core.channel_histograms(np.ascontiguousarray(s8))
    hist = np.asarray(hs_all).sum(axis=0)
    lvl = int(min(max(int(np.searchsorted(np.cumsum(hist), hist.sum() / 2.0)), 1), 255))
    return g, float(np.mean(g[:, lvl]) / lvl)


# --------------------------------------------------------------------------
# geometric alignment
# --------------------------------------------------------------------------


def phase_correlation(reference: Any, moving: Any, *, upsample: bool = True) -> tuple[float, float, float]:
    """Global translation between two frames by phase correlation.

    Both frames (grey, or their luma) are windowed with a Hann window; the
    peak of the inverse FFT of the normalised cross-power spectrum gives the
    shift, refined to sub-pixel by a 3-point parabola per axis.

    Parameters
    ----------
    reference, moving : (M, N) or (M, N, 3) array_like
        Same shape.
    upsample : bool, keyword-only
        Sub-pixel refinement.

    Returns
    -------
    (dy, dx, response) : tuple of float
        ``moving`` shifted by (dy, dx) matches ``reference`` (so the matrix
        [[1, 0, dx], [0, 1, dy], [0, 0, 1]] maps moving onto reference);
        ``response`` is the peak height in (0, 1], a confidence.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.exposure import phase_correlation
    >>> rng = np.random.default_rng(2)
    >>> ref = rng.random((64, 80))
    >>> mov = np.roll(ref, (3, -5), axis=(0, 1))
    >>> dy, dx, r = phase_correlation(ref, mov)
    >>> round(dy), round(dx)
    (-3, 5)
    """
    a, b = _frame(reference, "reference"), _frame(moving, "moving")
    if a.shape != b.shape:
        raise InvalidInputError(f"moving: shape {b.shape} does not match the reference's {a.shape}")
    fa = _luma(a).astype(np.float64)
    fb = _luma(b).astype(np.float64)
    h, w = fa.shape
    win = np.outer(np.hanning(h), np.hanning(w)) if h > 1 and w > 1 else np.ones((h, w))
    A = np.fft.rfft2((fa - fa.mean()) * win)
    B = np.fft.rfft2((fb - fb.mean()) * win)
    cross = A * np.conj(B)
    mag = np.abs(cross)
    cross = np.where(mag > 1e-12, cross / np.maximum(mag, 1e-12), 0)
    r = np.fft.irfft2(cross, s=(h, w))
    iy, ix = np.unravel_index(int(np.argmax(r)), r.shape)
    peak = float(r[iy, ix])

    def sub(vm: float, v0: float, vp: float) -> float:
        d = vm - 2 * v0 + vp
        return 0.0 if abs(d) < 1e-12 else float(np.clip(0.5 * (vm - vp) / d, -0.5, 0.5))

    dy, dx = float(iy), float(ix)
    if upsample:
        dy += sub(r[(iy - 1) % h, ix], r[iy, ix], r[(iy + 1) % h, ix]) if h > 2 else 0.0
        dx += sub(r[iy, (ix - 1) % w], r[iy, ix], r[iy, (ix + 1) % w]) if w > 2 else 0.0
    if dy > h / 2:
        dy -= h
    if dx > w / 2:
        dx -= w
    return dy, dx, max(min(peak, 1.0), 0.0)


def _warp(image: np.ndarray, matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from .geometry import warp_homography

    out, valid = warp_homography(image, matrix, border="replicate", return_valid=True)
    return np.ascontiguousarray(out), np.asarray(valid, dtype=bool)


# --------------------------------------------------------------------------
# fusion
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class FusionResult:
    """The output of :func:`fuse`.

    Attributes
    ----------
    image : ndarray
        The restored frame, same shape and dtype as the primary (the primary
        itself, uncopied, when no restoration was needed).
    restored : bool
        Whether pixels were taken from the secondary.
    weights : (M, N) float32 ndarray or None
        Weight of the secondary at each pixel (None when not restored).
    saturation : SaturationMask
        The primary's saturation detection.
    lut : (C, 256) float32 ndarray or None
        The radiometric table applied to the secondary.
    ratio : float
        Estimated gain from the secondary's samples to the primary's (1 when
        not estimated).
    shift : (float, float) or None
        (dy, dx) of the geometric alignment, when one was estimated.
    timings : Mapping[str, float]
        Seconds per stage: "detect" (activity, median, mask), "align"
        (radiometric and geometric), "blend" (weights, pyramids, output).
    params : FusionParams
    """

    image: np.ndarray
    restored: bool
    weights: np.ndarray | None
    saturation: SaturationMask
    lut: np.ndarray | None
    ratio: float
    shift: tuple[float, float] | None
    timings: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    params: FusionParams = DEFAULT


def _kept(prim: np.ndarray, sat: SaturationMask, detect: float, p: FusionParams) -> FusionResult:
    """The result for a frame that needs no restoration: the primary itself."""
    return FusionResult(
        image=prim,
        restored=False,
        weights=None,
        saturation=sat,
        lut=None,
        ratio=1.0,
        shift=None,
        timings=MappingProxyType({"detect": detect, "align": 0.0, "blend": 0.0}),
        params=p,
    )


def _check_pair(primary: Any, secondary: Any) -> tuple[np.ndarray, np.ndarray]:
    p = _frame(primary, "primary")
    s = _frame(secondary, "secondary")
    if p.ndim != s.ndim:
        kinds = {2: "grey", 3: "colour"}
        raise InvalidInputError(
            f"secondary: a {kinds[s.ndim]} frame cannot be fused with a {kinds[p.ndim]} primary "
            f"(shapes {s.shape} and {p.shape})"
        )
    if p.shape != s.shape:
        raise InvalidInputError(f"secondary: shape {s.shape} does not match the primary's {p.shape}")
    if p.dtype != s.dtype:
        raise InvalidDtypeError(f"secondary: dtype {s.dtype} does not match the primary's {p.dtype}")
    return p, s


def _lowpass(x: np.ndarray, levels: int) -> np.ndarray:
    shapes = []
    y = x
    for _ in range(levels):
        if min(y.shape[0], y.shape[1]) < 2:
            break
        shapes.append(y.shape[:2])
        y = _core.pyr_down_f32(y)
    for shp in reversed(shapes):
        y = _core.pyr_up_f32(y, shp[0], shp[1])
    return y


def _output(x: np.ndarray, like: np.ndarray) -> np.ndarray:
    """The blended float32 result on the primary's scale → its dtype."""
    if like.dtype == np.uint8:
        out = _core.to_u8(np.ascontiguousarray(x))
    else:
        scale = _full_scale(like)
        y = np.clip(x / np.float32(255.0), 0.0, 1.0)
        y = np.nan_to_num(y, nan=0.0)
        out = np.round(y * scale).astype(like.dtype) if like.dtype == np.uint16 else y.astype(like.dtype)
    return out.reshape(like.shape)


def fuse(
    primary: Any,
    secondary: Any,
    params: FusionParams = DEFAULT,
    *,
    homography: Any = None,
    **overrides: Any,
) -> FusionResult:
    """Restore the saturated regions of ``primary`` from ``secondary``.

    Stages (each timed): the primary's saturation detection
    (:func:`saturation_mask`); if the frame needs restoration, the
    geometric alignment of the secondary (a given ``homography`` mapping
    secondary pixels onto primary pixels, or ``geometric="phase"``), its
    radiometric alignment (:func:`intensity_mapping`, applied with strength
    λ to the low-pass band or to every pixel, with a highlight roll-off), the
    weights (``weights="mask"``: the saturation mask where the secondary is
    not clipped, optionally feathered; ``"activity"``: :func:`fusion_weights`
    on the two frames' enhanced activities) and the Laplacian-pyramid blend
    (:func:`chromaseg.pyramid.laplacian_blend`). Pixels the secondary does
    not cover after warping keep the primary.

    Parameters
    ----------
    primary, secondary : (M, N) or (M, N, 3) array_like
        The two exposures, same shape and dtype (uint8, uint16 or float on
        [0, 1]). Either may be the brighter one.
    params : FusionParams
        :data:`DEFAULT` or :data:`PAPER`, or your own.
    homography : (3, 3) array_like, optional, keyword-only
        Maps the secondary's pixel coordinates onto the primary's.
    **overrides
        Parameters to change, by name.

    Returns
    -------
    FusionResult

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        Frames of different shapes, dtypes or kinds (grey / colour), NaN or
        infinite samples, bad parameters.

    Notes
    -----
    Constant, all-black or all-white frames are valid: a constant primary
    is wholly saturated if its level is past ``over_level`` /
    ``under_level``, and the result then comes from the secondary; a
    mid-grey constant primary needs no restoration. The output never holds
    NaN.

    References
    ----------
    J. Kim, A. Kim, "Light condition invariant visual SLAM via entropy based
    image fusion", URAI 2017. P. J. Burt, E. H. Adelson, "A multiresolution
    spline with application to image mosaics", ACM TOG 2(4), 1983.
    M. D. Grossberg, S. K. Nayar, "Determining the camera response from
    images: what is knowable?", IEEE PAMI 25(11), 2003.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.exposure import fuse
    >>> rng = np.random.default_rng(0)
    >>> ramp = np.linspace(0.1, 1.0, 128)[None, :, None]           # brighter to the right
    >>> scene = ramp * (0.8 + 0.2 * rng.random((96, 128, 1))) * np.ones(3)
    >>> bright = np.clip(scene * 400, 0, 255).astype(np.uint8)   # right half clipped
    >>> dark = np.clip(scene * 100, 0, 255).astype(np.uint8)
    >>> r = fuse(bright, dark)
    >>> r.restored, r.image.dtype, r.image.shape
    (True, dtype('uint8'), (96, 128, 3))
    >>> clipped = lambda x: float((x.mean(axis=2) >= 250).mean())
    >>> clipped(r.image) < clipped(bright)
    True
    """
    t0 = time.perf_counter()
    instance_param("params", params, FusionParams, allow_none=False)
    p = params.replace(**overrides) if overrides else params
    p.validate()
    prim, sec = _check_pair(primary, secondary)
    luma_p = _luma(prim)
    sat = _detect(prim, luma_p, p)
    act_p, over, under = sat.activity, sat.over, sat.under
    t1 = time.perf_counter()
    if not sat.needs_restoration:
        return _kept(prim, sat, t1 - t0, p)

    # geometric alignment
    shift = None
    cover = None
    mat = None
    if homography is not None:
        mat = real_array(homography, "homography")
        if mat.shape != (3, 3):
            raise InvalidInputError(f"homography: expected a finite (3, 3) matrix, got shape {mat.shape}")
    elif p.geometric == "phase":
        dy, dx, _ = phase_correlation(prim, sec)
        shift = (dy, dx)
        mat = np.array([[1.0, 0.0, dx], [0.0, 1.0, dy], [0.0, 0.0, 1.0]])
    if mat is not None:
        sec, cover = _warp(sec, mat)

    # radiometric alignment
    lut = None
    ratio = 1.0
    exceeds = darkens = False
    if p.radiometric != "none" and p.alignment_strength > 0:
        raw, ratio = _mapping(sec, prim, p.radiometric, cover, p.exposure_values, p.gamma)
        rolled, exceeds, darkens = _rolloff(raw, 255.0 * p.knee, 255.0 * p.white)
        lut = rolled.astype(np.float32)
    lam = float(p.alignment_strength)
    ident = _IDENTITY_LUT
    lut_a = None
    if prim.dtype == np.uint8:
        s3 = sec if sec.ndim == 3 else sec[:, :, None]
        b_img: np.ndarray = prim if prim.ndim == 3 else prim[:, :, None]
        if lut is None:
            a_img: np.ndarray = s3
        elif p.alignment_band == "full":
            a_img = s3
            lut_a = np.ascontiguousarray((1 - lam) * ident + lam * lut, dtype=np.float32)
        else:
            diff = _core.apply_lut(s3, np.ascontiguousarray(lam * (lut - ident), dtype=np.float32))
            low = _lowpass(diff, p.alignment_level)
            a_img = np.add(_core.apply_lut(s3, _IDENTITY_LUT), low, out=low)
            b_img = _core.apply_lut(np.ascontiguousarray(b_img), _IDENTITY_LUT)
    else:
        # uint16 / float frames: blend on the 8-bit scale in float32, the
        # table interpolated between its levels
        k = np.float32(255.0 / _full_scale(prim))
        s3f = sec.astype(np.float32) * k
        s3f = s3f if s3f.ndim == 3 else s3f[:, :, None]
        b_img = prim.astype(np.float32) * k
        b_img = b_img if b_img.ndim == 3 else b_img[:, :, None]
        if lut is None:
            a_img = s3f
        else:
            mapped = np.stack(
                [np.interp(s3f[:, :, c], np.arange(256), lut[min(c, lut.shape[0] - 1)]) for c in range(s3f.shape[2])],
                axis=-1,
            ).astype(np.float32)
            if p.alignment_band == "full":
                a_img = s3f + np.float32(lam) * (mapped - s3f)
            else:
                a_img = s3f + np.float32(lam) * _lowpass(np.ascontiguousarray(mapped - s3f), p.alignment_level)
        b_img = np.ascontiguousarray(b_img)
    t2 = time.perf_counter()

    # weights
    luma_s = _luma(sec)
    if p.weights == "mask":
        # the secondary replaces saturated pixels where it is not clipped itself
        m = (over & (luma_s < min(p.clip_high, 0.98))) | (under & (luma_s > max(p.clip_low, 0.02)))
        w = m.astype(np.float32)
        if p.feather > 0:
            w = np.clip(filters.gaussian_blur(w, p.feather), 0.0, 1.0).astype(np.float32)
    else:
        act_s = _activity_of(sec, luma_s, p)
        w = _core.fusion_weights(luma_p, luma_s, act_p, act_s, float(p.exposedness_sigma), float(p.activity_floor), float(p.clip_high), float(p.clip_low))
    if cover is not None:
        w = np.where(cover, w, np.float32(0.0)).astype(np.float32)
    w = np.ascontiguousarray(w, dtype=np.float32)
    if a_img.dtype == np.uint8 and b_img.dtype == np.uint8:
        blended = _core.laplacian_blend(a_img, b_img, w, int(p.levels), lut_a)
    else:
        blended = _core.laplacian_blend(
            np.ascontiguousarray(a_img, dtype=np.float32), np.ascontiguousarray(b_img, dtype=np.float32), w, int(p.levels), None
        )
    protect = None
    if p.protect is not None and lut is not None and (exceeds or darkens):
        # roll restored values off instead of clipping them, in proportion
        # to the secondary's weight (the primary's own pixels are untouched)
        protect = (255.0 * p.protect, 255.0 * (p.protect + 0.6 * (1.0 - p.protect)), exceeds)
    if prim.dtype == np.uint8:
        b3 = blended if blended.ndim == 3 else blended[:, :, None]
        image = _core.finish_u8(np.ascontiguousarray(b3), w, protect).reshape(prim.shape)
    else:
        if protect is not None:
            soft = _soft_clip(blended, protect[0], protect[1], highlights=protect[2])
            wk = np.minimum(2.0 * w, 1.0)
            wk = wk[:, :, None] if blended.ndim == 3 else wk
            blended = (blended + wk * (soft - blended)).astype(np.float32)
        image = _output(blended, prim)
    t3 = time.perf_counter()
    return FusionResult(
        image=image,
        restored=True,
        weights=w,
        saturation=sat,
        lut=lut,
        ratio=ratio,
        shift=shift,
        timings=MappingProxyType({"detect": t1 - t0, "align": t2 - t1, "blend": t3 - t2}),
        params=p,
    )


# --------------------------------------------------------------------------
# streams and exposure control
# --------------------------------------------------------------------------


class ExposureFuser:
    """Fuse a stream of (primary, secondary) frame pairs, skipping the work
    on frames that need no restoration, as the paper does.

    A cheap pre-check counts the primary's clipped pixels (luma ≥
    ``clip_high`` or ≤ ``clip_low``); when they are fewer than
    ``skip_below`` of the frame, the primary is returned as it is, without
    the activity. Otherwise :func:`fuse` runs (its own detection may still
    find nothing to restore). Each frame is fused on its own: no state but
    the counters is carried between frames.

    Parameters
    ----------
    params : FusionParams
    skip_below : float
        Pre-check threshold on the clipped fraction (0 disables the
        pre-check: every frame runs the full detection).
    **overrides
        Parameters to change, by name.

    Attributes
    ----------
    frames, restored, skipped : int
        Counters.
    last : FusionResult or None

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.exposure import ExposureFuser
    >>> rng = np.random.default_rng(0)
    >>> fuser = ExposureFuser()
    >>> ok = rng.integers(30, 220, (48, 64, 3)).astype(np.uint8)
    >>> burnt = ok.copy(); burnt[:, 32:] = 255
    >>> [fuser.process(f, ok).restored for f in (ok, burnt)]
    [False, True]
    >>> fuser.frames, fuser.skipped
    (2, 1)
    """

    def __init__(self, params: FusionParams = DEFAULT, *, skip_below: float = 0.001, **overrides: Any) -> None:
        instance_param("params", params, FusionParams, allow_none=False)
        self.params = params.replace(**overrides) if overrides else params
        self.params.validate()
        self.skip_below = float_param("skip_below", skip_below, 0.0, 1.0)
        self.frames = 0
        self.restored = 0
        self.skipped = 0
        self.last: FusionResult | None = None

    def clipped_fraction(self, frame: Any) -> float:
        """Share of the frame's pixels whose luma is clipped."""
        return self._clipped(_frame(frame, "primary"))

    def _clipped(self, a: np.ndarray) -> float:
        y = _luma(a)
        hi = float(min(self.params.clip_high, 1.0))
        lo = float(max(self.params.clip_low, 0.0))
        n = np.count_nonzero(y >= hi) + np.count_nonzero(y <= lo)
        return float(n) / y.size

    def process(self, primary: Any, secondary: Any, *, homography: Any = None) -> FusionResult:
        """Fuse one pair (see :func:`fuse`); skipped frames return the
        primary with ``restored=False`` and empty masks."""
        t0 = time.perf_counter()
        self.frames += 1
        if self.skip_below > 0:
            prim, _ = _check_pair(primary, secondary)
            if self._clipped(prim) < self.skip_below:
                self.skipped += 1
                empty = np.zeros(prim.shape[:2], bool)
                sat = SaturationMask(empty, empty, empty, np.zeros(prim.shape[:2], np.float32), 0.0, 0.0, 0.0, False)
                res = _kept(prim, sat, time.perf_counter() - t0, self.params)
                self.last = res
                return res
        res = fuse(primary, secondary, self.params, homography=homography)
        if res.restored:
            self.restored += 1
        else:
            self.skipped += 1
        self.last = res
        return res


def exposure_value(f_number: float, exposure_time: float) -> float:
    """Exposure value EV = log₂(F² / T) (the paper's eq. 1).

    Parameters
    ----------
    f_number : float
        F, focal length over aperture diameter (> 0).
    exposure_time : float
        T in seconds (> 0).

    Examples
    --------
    >>> from chromaseg.exposure import exposure_value
    >>> exposure_value(2.0, 1 / 125)
    8.965784284662087
    """
    f = float_param("f_number", f_number, 0.0, 1e6, low_open=True)
    t = float_param("exposure_time", exposure_time, 0.0, 1e12, low_open=True)
    ev = 2.0 * math.log2(f) - math.log2(t)
    if not -EV_LIMIT <= ev <= EV_LIMIT:
        raise InvalidInputError(f"f_number, exposure_time: EV {ev:.6g} lies outside [-{EV_LIMIT}, {EV_LIMIT}]")
    return ev


#: Exposure values are accepted in [-EV_LIMIT, EV_LIMIT] (physical scenes span
#: about -6 (starlight) to +20 (sunlit snow); the bound keeps every 2^EV
#: finite).
EV_LIMIT = 100.0


def exposure_time(ev: float, f_number: float) -> float:
    """The exposure time T = F² / 2^EV that gives ``ev`` at ``f_number``.

    Examples
    --------
    >>> from chromaseg.exposure import exposure_time, exposure_value
    >>> round(exposure_time(exposure_value(2.8, 0.01), 2.8), 6)
    0.01
    """
    f = float_param("f_number", f_number, 0.0, 1e6, low_open=True)
    e = float_param("ev", ev, -EV_LIMIT, EV_LIMIT)
    return f * f / 2.0**e


def exposure_ratio(ev_primary: float, ev_secondary: float) -> float:
    """How many times more light the primary receives: 2^(EV_s − EV_p).

    Examples
    --------
    >>> from chromaseg.exposure import exposure_ratio
    >>> exposure_ratio(8.0, 10.0)
    4.0
    """
    p = float_param("ev_primary", ev_primary, -EV_LIMIT, EV_LIMIT)
    s = float_param("ev_secondary", ev_secondary, -EV_LIMIT, EV_LIMIT)
    return float(2.0 ** (s - p))


def next_exposure_value(ev: float, brightness: float, target: float) -> float:
    """The next frame's EV from the current one and its brightness level
    (the paper's eq. 3): EV_{n+1} = EV_n + log₂ BL_n − log₂ BL_target.

    A frame brighter than the target gets a larger EV (less light).

    Parameters
    ----------
    ev : float
        Current EV.
    brightness : float
        Current brightness level BL_n (mean brightness, > 0, any scale).
    target : float
        Wanted brightness level on the same scale (> 0).

    Examples
    --------
    >>> from chromaseg.exposure import next_exposure_value
    >>> next_exposure_value(8.0, 0.8, 0.4)
    9.0
    """
    e = float_param("ev", ev, -EV_LIMIT, EV_LIMIT)
    b = float_param("brightness", brightness, 0.0, None, low_open=True)
    t = float_param("target", target, 0.0, None, low_open=True)
    return e + math.log2(b) - math.log2(t)


def secondary_exposure_value(ev_primary: float, steps: float = 2.0) -> float:
    """EV of the second camera, ``steps`` stops below the primary's
    exposure (the paper chooses 2 or 3): EV_p + steps, i.e. 2^steps times
    less light.

    Examples
    --------
    >>> from chromaseg.exposure import secondary_exposure_value
    >>> secondary_exposure_value(9.0, 3)
    12.0
    """
    e = float_param("ev_primary", ev_primary, -EV_LIMIT, EV_LIMIT)
    return e + float_param("steps", steps, 0.0, 64.0)
