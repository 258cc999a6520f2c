"""Input normalisation shared by the public functions (private module).

The Rust core accepts C-contiguous channel-last arrays of a few dtypes; this
module turns anything the public API accepts into that, or raises a
:mod:`chromaseg.errors` exception that says what was expected and what came.
"""

from __future__ import annotations

import dataclasses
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


def axis_param(channel_axis: Any, ndim: int = 3) -> int:
    """A channel axis of an ``ndim``-D array, as an int in [-ndim, ndim - 1]."""
    if isinstance(channel_axis, (bool, np.bool_)) or not isinstance(channel_axis, (int, np.integer)):
        raise InvalidInputError(f"channel_axis: expected an int, got {channel_axis!r}")
    if not -ndim <= channel_axis < ndim:
        raise InvalidInputError(f"channel_axis: must be in [{-ndim}, {ndim - 1}] for a {ndim}-D image, got {channel_axis}")
    return int(channel_axis)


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
    ok = not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, np.integer))
    if not ok or value < low or (high is not None and value > high):
        bound = f"in [{low}, {high}]" if high is not None else f">= {low}"
        raise InvalidInputError(f"{name}: expected an int {bound}, got {value!r}")
    return int(value)


def restore_channel_axis(out: np.ndarray, channel_axis: int) -> np.ndarray:
    """Move the last (channel) axis of an output back to ``channel_axis``."""
    if channel_axis in (-1, 2):
        return out
    return np.moveaxis(out, -1, channel_axis)


def is_int(value: Any) -> bool:
    """An integral Python or numpy scalar (bool excluded)."""
    return not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, np.integer))


def float_param(
    name: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """A finite real parameter (int or float, bool excluded) in a range, as a
    Python float, or InvalidInputError naming it."""
    ok = not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, float, np.integer, np.floating))
    v = float("nan")
    if ok:
        try:
            v = float(value)
        except OverflowError:
            ok = False
    if ok and np.isfinite(v):
        below = low is not None and (v <= low if low_open else v < low)
        above = high is not None and (v >= high if high_open else v > high)
        if not below and not above:
            return v
    lo = "" if low is None else ("(" if low_open else "[") + f"{low}"
    hi = "" if high is None else f"{high}" + (")" if high_open else "]")
    bound = f" in {lo or '(-inf'}, {hi or 'inf)'}" if (low is not None or high is not None) else ""
    raise InvalidInputError(f"{name}: expected a finite number{bound}, got {value!r}")


def choice_param(name: str, value: Any, options: tuple[Any, ...]) -> Any:
    """One of ``options`` (compared by type and value, so arrays never reach
    ``==``), or InvalidInputError."""
    for o in options:
        if o is None and value is None:
            return None
        if o is not None and type(value) is type(o) and value == o:
            return o
        if isinstance(o, int) and is_int(value) and value == o:
            return o
    raise InvalidInputError(f"{name}: expected one of {', '.join(repr(o) for o in options)}, got {value!r}")


def bool_param(name: str, value: Any) -> bool:
    """A bool (or numpy bool), or InvalidInputError."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise InvalidInputError(f"{name}: expected True or False, got {value!r}")


def instance_param(name: str, value: Any, cls: type, allow_none: bool = True) -> Any:
    """``value`` if it is an instance of ``cls`` (or None when allowed)."""
    if (value is None and allow_none) or isinstance(value, cls):
        return value
    raise InvalidInputError(f"{name}: expected a {cls.__name__}{' or None' if allow_none else ''}, got {type(value).__name__}")


#: A field rule of :func:`check_fields`: ``("int", lo, hi)``, ``("float", lo,
#: hi)``, ``("choice", options)`` or ``("bool",)``; a trailing ``"?"`` on the
#: kind also accepts None.
FieldRule = tuple[Any, ...]


def replace_fields(obj: Any, what: str, changes: dict[str, Any]) -> Any:
    """``dataclasses.replace`` of a parameter set, refusing unknown names
    (``what``: "fusion", "instrument", ... for the message)."""
    unknown = set(changes) - {f.name for f in dataclasses.fields(obj)}
    if unknown:
        raise InvalidInputError(f"unknown {what} parameter(s): {', '.join(sorted(unknown))}")
    return dataclasses.replace(obj, **changes)


def check_fields(obj: Any, rules: dict[str, FieldRule]) -> None:
    """Validate every field of a parameter dataclass against its rule; a
    field without a rule is a bug (every parameter has bounds)."""
    import dataclasses

    names = [f.name for f in dataclasses.fields(obj)]
    missing = [n for n in names if n not in rules]
    if missing:  # pragma: no cover - guarded by the test suite
        raise AssertionError(f"{type(obj).__name__}: no validation rule for {missing}")
    for name in names:
        rule = rules[name]
        v = getattr(obj, name)
        kind = rule[0]
        if kind.endswith("?"):
            if v is None:
                continue
            kind = kind[:-1]
        if kind == "int":
            int_param(name, v, rule[1], rule[2])
        elif kind == "float":
            float_param(name, v, rule[1], rule[2])
        elif kind == "choice":
            choice_param(name, v, rule[1])
        elif kind == "bool":
            bool_param(name, v)
        elif kind == "any":  # checked by the class itself
            continue
        elif kind == "int|choice":
            if not (is_int(v) and rule[1] <= v <= rule[2]):
                choice_param(name, v, rule[3])
        else:  # pragma: no cover
            raise AssertionError(f"unknown rule {rule!r}")


def real_array(x: Any, name: str, *, ndim: int | None = None, dtype: Any = np.float64) -> np.ndarray:
    """A finite real (integer or float, not bool) array converted to ``dtype``,
    of ``ndim`` dimensions if given, or InvalidInputError / InvalidDtypeError."""
    a = as_array(x, name)
    if a.dtype == np.bool_ or a.dtype.kind not in "uif":
        raise InvalidDtypeError(f"{name}: expected a real (integer or float) array, got dtype {a.dtype}")
    if ndim is not None and a.ndim != ndim:
        raise InvalidInputError(f"{name}: expected a {ndim}-D array, got {_describe(a)}")
    out = np.ascontiguousarray(a, dtype=dtype)
    if out.size and not np.isfinite(out).all():
        raise InvalidInputError(f"{name}: contains NaN or infinite values (or values too large for {np.dtype(dtype)})")
    return out


def unit_range(a: np.ndarray, name: str) -> None:
    """The README's float contract: float samples lie in [0, 1] and are finite."""
    if a.dtype.kind == "f" and a.size:
        lo, hi = float(np.min(a)), float(np.max(a))
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise InvalidInputError(f"{name}: samples must be finite; found NaN or infinity")
        if lo < 0.0 or hi > 1.0:
            raise InvalidInputError(f"{name}: float samples must lie in [0, 1]; found values in [{lo:g}, {hi:g}]")


#: Fewest regions a label image may always declare (mirrors the native
#: core's ``region::MIN_REGION_LIMIT``).
MIN_REGION_LIMIT = 1024


def max_regions(pixels: int) -> int:
    """Most regions (largest label + 1) a label image of ``pixels`` pixels may
    declare: ``max(pixels, MIN_REGION_LIMIT)``. A label image cannot hold
    more regions than pixels, so only sparse ids are refused, and every
    per-region output stays proportional to the image."""
    return max(pixels, MIN_REGION_LIMIT)


def label_image(labels: Any, name: str = "labels", n_regions: Any = None) -> tuple[np.ndarray, int]:
    """Validate an ``(M, N)`` label image: a non-empty integer array of labels
    ``>= 0``. Returns it as C-contiguous uint32 and the region count R (the
    largest label + 1, or ``n_regions``), bounded by :func:`max_regions`."""
    a = as_array(labels, name)
    if a.ndim != 2:
        raise InvalidInputError(f"{name}: expected an (M, N) label image, got {_describe(a)}")
    if a.dtype == np.bool_ or a.dtype.kind not in "ui":
        raise InvalidDtypeError(f"{name}: expected an integer dtype, got {a.dtype}")
    if a.size == 0:
        raise InvalidInputError(f"{name}: the label image is empty (shape {a.shape})")
    lo, hi = int(a.min()), int(a.max())
    if lo < 0:
        raise InvalidInputError(f"{name}: labels must be >= 0, found {lo}")
    limit = max_regions(a.size)
    if hi >= limit:
        raise InvalidInputError(
            f"{name}: label {hi} is too large for {a.size} pixels (labels must be below max(pixels, "
            f"{MIN_REGION_LIMIT}) = {limit}); relabel sparse ids compactly, e.g. with "
            "numpy.unique(labels, return_inverse=True)"
        )
    n = hi + 1
    if n_regions is not None:
        r = int_param("n_regions", n_regions, 1, limit)
        if r < n:
            raise InvalidInputError(f"n_regions: must exceed the largest label {hi}, got {r}")
        n = r
    return np.ascontiguousarray(a, dtype=np.uint32), n
