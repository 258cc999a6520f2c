"""Saturation detection and the soft fusion weights."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _core, filters
from .._validate import as_array, instance_param
from ..errors import InvalidInputError
from ._frames import _frame, _luma
from .activity import _activity_fft
from .params import DEFAULT, FusionParams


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
