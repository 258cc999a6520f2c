"""Input normalisation shared by the public functions (private module).

The Rust core accepts C-contiguous channel-last arrays of a few dtypes; this
module turns anything the public API accepts into that, or raises a
:mod:`chromaseg.errors` exception that says what was expected and what came.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import InvalidDtypeError, InvalidInputError

#: dtypes accepted as colour images, and what each means.
COLOR_DTYPES = "uint8 (0-255), uint16 (0-65535) or float (0-1)"


def _describe(a: np.ndarray) -> str:
    return f"array of shape {a.shape} and dtype {a.dtype}"


def as_array(x: Any, name: str) -> np.ndarray:
    """``np.asarray`` that names the argument when it fails."""
    try:
        return np.asarray(x)
    except Exception as e:  # ragged lists and the like
        raise InvalidInputError(f"{name}: cannot be converted to an array ({e})") from e


def color_image(image: Any, channel_axis: int, name: str = "image", channels: int = 3) -> np.ndarray:
    """Validate a colour image and return it as a C-contiguous ``(M, N, C)``
    array of dtype uint8, uint16, float32 or float64 (float16 becomes float32).
    """
    a = as_array(image, name)
    if a.ndim != 3:
        raise InvalidInputError(
            f"{name}: expected a colour image of shape (M, N, {channels}) "
            f"(channels on channel_axis={channel_axis}), got {_describe(a)}"
        )
    if not isinstance(channel_axis, (int, np.integer)) or isinstance(channel_axis, bool):
        raise InvalidInputError(f"channel_axis: expected an int, got {channel_axis!r}")
    if not -3 <= channel_axis <= 2:
        raise InvalidInputError(f"channel_axis: must be in [-3, 2] for a 3-D image, got {channel_axis}")
    a = np.moveaxis(a, channel_axis, -1)
    if a.shape[-1] != channels:
        raise InvalidInputError(
            f"{name}: expected {channels} channels on channel_axis={channel_axis}, got {a.shape[-1]} "
            f"({_describe(a)} after moving the channel axis last)"
        )
    a = _color_dtype(a, name)
    return np.ascontiguousarray(a)


def _color_dtype(a: np.ndarray, name: str) -> np.ndarray:
    dt = a.dtype
    if not dt.isnative and dt.kind in "uif":  # e.g. big-endian data read from disk
        a = a.astype(dt.newbyteorder("="))
        dt = a.dtype
    if dt == np.uint8 or dt == np.uint16 or dt == np.float32 or dt == np.float64:
        return a
    if dt == np.float16:
        return a.astype(np.float32)
    if dt.kind == "f":  # longdouble and the like
        return a.astype(np.float64)
    raise InvalidDtypeError(f"{name}: expected dtype {COLOR_DTYPES}, got {dt}")


def real_image(image: Any, name: str = "image") -> tuple[np.ndarray, bool]:
    """Validate a real-valued image of shape ``(M, N)`` or ``(M, N, C)`` (C last).

    Returns a C-contiguous 3-D float32/float64 array and whether the input was
    2-D. Integers up to 16 bits and float16/float32 become float32; others float64.
    """
    a = as_array(image, name)
    if a.ndim not in (2, 3):
        raise InvalidInputError(f"{name}: expected shape (M, N) or (M, N, C), got {_describe(a)}")
    dt = a.dtype
    if dt.kind not in "uif" or dt == np.bool_:
        raise InvalidDtypeError(f"{name}: expected a real (integer or float) dtype, got {dt}")
    target: type[np.floating]
    if dt == np.float64 or (dt.kind == "f" and dt.itemsize > 8):
        target = np.float64
    elif dt.kind == "f" or dt.itemsize <= 2:
        target = np.float32
    else:
        target = np.float64
    two_d = a.ndim == 2
    if two_d:
        a = a[:, :, np.newaxis]
    return np.ascontiguousarray(a, dtype=target), two_d


def mask_array(mask: Any, shape: tuple[int, int], name: str = "mask") -> np.ndarray | None:
    """Validate an optional ``(M, N)`` boolean mask."""
    if mask is None:
        return None
    m = as_array(mask, name)
    if m.dtype != np.bool_:
        if m.dtype.kind not in "ui":
            raise InvalidDtypeError(f"{name}: expected a boolean or integer array, got dtype {m.dtype}")
        m = m != 0  # integer masks (e.g. 0/255 PNGs): nonzero is valid
    if m.shape != tuple(shape):
        raise InvalidInputError(f"{name}: expected shape {tuple(shape)} to match the image, got {m.shape}")
    return np.ascontiguousarray(m)


def channels_last(image: Any, channel_axis: int | None, name: str = "image") -> np.ndarray:
    """An (M, N) or (M, N, C) numeric image as a C-contiguous (M, N, C)
    array in native byte order (any number of channels; a 2-D image gets
    one)."""
    a = as_array(image, name)
    if a.ndim == 2:
        a = a[:, :, np.newaxis]
    elif a.ndim == 3:
        if channel_axis is None:
            raise InvalidInputError(f"{name}: a 3-D image needs channel_axis, got None")
        if isinstance(channel_axis, bool) or not isinstance(channel_axis, (int, np.integer)):
            raise InvalidInputError(f"channel_axis: expected an int, got {channel_axis!r}")
        if not -3 <= channel_axis <= 2:
            raise InvalidInputError(f"channel_axis: must be in [-3, 2] for a 3-D image, got {channel_axis}")
        a = np.moveaxis(a, channel_axis, -1)
    else:
        raise InvalidInputError(f"{name}: expected shape (M, N) or (M, N, C), got {_describe(a)}")
    if a.dtype == np.bool_ or a.dtype.kind not in "uif":
        raise InvalidDtypeError(f"{name}: expected an integer or float dtype, got {a.dtype}")
    if not a.dtype.isnative:
        a = a.astype(a.dtype.newbyteorder("="))
    return np.ascontiguousarray(a)


def sample_dtype(a: np.ndarray, name: str, *, unit_floats: bool) -> np.ndarray:
    """uint8 / uint16 / float32 / float64 as they are; other integers as
    float64 (raw values), float16 as float32."""
    if a.dtype in (np.uint8, np.uint16, np.float32, np.float64):
        return a
    if a.dtype == np.float16:
        return a.astype(np.float32)
    if a.dtype.kind == "f":
        return a.astype(np.float64)
    if unit_floats:
        raise InvalidDtypeError(f"{name}: expected uint8, uint16 or float (0-1), got {a.dtype}")
    return a.astype(np.float64)


def int_param(name: str, value: Any, low: int, high: int | None = None) -> int:
    """An int parameter (bool excluded) in ``[low, high]``, or InvalidInputError."""
    ok = not isinstance(value, bool) and isinstance(value, (int, np.integer))
    if not ok or value < low or (high is not None and value > high):
        bound = f"in [{low}, {high}]" if high is not None else f">= {low}"
        raise InvalidInputError(f"{name}: expected an int {bound}, got {value!r}")
    return int(value)


def restore_channel_axis(out: np.ndarray, channel_axis: int) -> np.ndarray:
    """Move the last (channel) axis of an output back to ``channel_axis``."""
    if channel_axis in (-1, 2):
        return out
    return np.moveaxis(out, -1, channel_axis)
