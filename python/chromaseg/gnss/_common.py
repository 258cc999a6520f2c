"""Shared validation helpers of chromaseg.gnss (private)."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InvalidDtypeError, InvalidInputError

#: Largest text file the readers accept (bytes): a day of 1 Hz multi-GNSS
#: NMEA is about 80 MB; RINEX files of a day at 1 Hz are of the same order.
MAX_TEXT_BYTES = 1 << 31


def real(name: str, value: Any, low: float | None = None, high: float | None = None, *,
         low_open: bool = False) -> float:
    """A finite real parameter within [low, high] (``low`` excluded if low_open)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidInputError(f"{name}: expected a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise InvalidInputError(f"{name}: expected a finite number, got {value!r}")
    if low is not None and (v < low or (low_open and v == low)):
        raise InvalidInputError(f"{name}: expected a value {'>' if low_open else '>='} {low}, got {value!r}")
    if high is not None and v > high:
        raise InvalidInputError(f"{name}: expected a value <= {high}, got {value!r}")
    return v


def integer(name: str, value: Any, low: int, high: int | None = None) -> int:
    """An int parameter within [low, high] (bool refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidInputError(f"{name}: expected an int, got {value!r}")
    v = int(value)
    if v < low or (high is not None and v > high):
        rng = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise InvalidInputError(f"{name}: expected an int {rng}, got {value!r}")
    return v


def flag(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidInputError(f"{name}: expected a bool, got {value!r}")
    return bool(value)


def angles(name: str, value: Any) -> np.ndarray:
    """A finite real float64 array (any shape) of angles in degrees."""
    a = np.asarray(value)
    if a.dtype == object or not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)) \
            or a.dtype == np.bool_:
        raise InvalidDtypeError(f"{name}: expected real numbers, got dtype {a.dtype}")
    a = a.astype(np.float64, copy=False)
    if not np.isfinite(a).all():
        raise InvalidInputError(f"{name}: expected finite values, got NaN or inf")
    return a


def read_text(path: str | os.PathLike[str], name: str) -> str:
    """Read a text file (ASCII / Latin-1 tolerant) with a size limit."""
    return read_bytes(path, name).decode("latin-1")


def read_bytes(path: str | os.PathLike[str], name: str) -> bytes:
    """Read a file's bytes with a size limit."""
    p = Path(path)
    try:
        size = p.stat().st_size
    except OSError as e:
        raise InvalidInputError(f"{name}: cannot read {str(p)!r}: {e.strerror}") from None
    if size > MAX_TEXT_BYTES:
        raise InvalidInputError(f"{name}: {str(p)!r} is {size} bytes, more than the {MAX_TEXT_BYTES} accepted")
    try:
        return p.read_bytes()
    except OSError as e:
        raise InvalidInputError(f"{name}: cannot read {str(p)!r}: {e.strerror}") from None
