"""Input conversion shared by the texture code-image functions."""

from __future__ import annotations

from typing import Any

import numpy as np

from ._validate import as_array
from .errors import InvalidDtypeError, InvalidInputError

MODES = ("nearest", "constant")


def image_u8(image: Any, channel_axis: int | None, name: str = "image") -> tuple[np.ndarray, bool]:
    """The image as a C-contiguous (M, N, C) uint8 array, and whether it was grey."""
    a = as_array(image, name)
    if channel_axis is None:
        if a.ndim != 2:
            raise InvalidInputError(
                f"{name}: expected a 2-D (M, N) image when channel_axis is None, got shape {a.shape} "
                "(pass channel_axis for a colour image)"
            )
        grey = True
        a = a[:, :, np.newaxis]
    else:
        if isinstance(channel_axis, bool) or not isinstance(channel_axis, (int, np.integer)):
            raise InvalidInputError(f"channel_axis: expected an int or None, got {channel_axis!r}")
        if a.ndim != 3:
            raise InvalidInputError(f"{name}: expected a 3-D colour image with channel_axis, got shape {a.shape}")
        if not -3 <= channel_axis <= 2:
            raise InvalidInputError(f"channel_axis: must be in [-3, 2] for a 3-D image, got {channel_axis}")
        grey = False
        a = np.moveaxis(a, channel_axis, -1)
    dt = a.dtype
    if dt == np.bool_ or dt.kind not in "uif":
        raise InvalidDtypeError(f"{name}: expected uint8, an integer dtype in 0..255 or float in [0, 1], got {dt}")
    if a.size == 0:
        raise InvalidInputError(f"{name}: the image is empty (shape {a.shape})")
    if dt == np.uint8:
        return np.ascontiguousarray(a), grey
    if dt.kind in "ui":
        lo, hi = int(a.min()), int(a.max())
        if lo < 0 or hi > 255:
            raise InvalidInputError(f"{name}: integer samples must lie in 0..255, found range [{lo}, {hi}]")
        return np.ascontiguousarray(a, dtype=np.uint8), grey
    f = a.astype(np.float64) if dt.itemsize > 8 else a
    if not np.isfinite(f).all():
        raise InvalidInputError(f"{name}: float samples must be finite (found NaN or infinity)")
    lo_f, hi_f = float(f.min()), float(f.max())
    if lo_f < 0.0 or hi_f > 1.0:
        raise InvalidInputError(f"{name}: float samples must lie in [0, 1], found range [{lo_f}, {hi_f}]")
    q = np.floor(f.astype(np.float64) * 255.0 + 0.5)
    return np.ascontiguousarray(q, dtype=np.uint8), grey


def shape_out(out: np.ndarray, grey: bool) -> np.ndarray:
    """Drop the plane axis of a one-plane code image of a grey input."""
    if grey and out.shape[2] == 1:
        return out[:, :, 0]
    return out


def mode_name(mode: Any) -> str:
    """The border rule, validated."""
    if not isinstance(mode, str) or mode not in MODES:
        raise InvalidInputError(f"mode: expected 'nearest' or 'constant', got {mode!r}")
    return mode
