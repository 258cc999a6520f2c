"""Exposure control: the exposure-value helpers of Kim and Kim's eqs. 1–3."""

from __future__ import annotations

import math

from .._validate import float_param
from ..errors import InvalidInputError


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
