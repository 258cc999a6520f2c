"""Frame validation and conversions shared by the exposure stages."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _core
from .._validate import as_array
from ..errors import InvalidDtypeError, InvalidInputError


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
