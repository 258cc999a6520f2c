"""Shared validation helpers of chromaseg.gnss (private)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import as_array, bool_param, float_param, int_param, real_array
from ..errors import InvalidDtypeError, InvalidInputError
from ..io import _path

#: Largest text file the readers accept (bytes): a day of 1 Hz multi-GNSS
#: NMEA is about 80 MB; RINEX files of a day at 1 Hz are of the same order.
MAX_TEXT_BYTES = 1 << 31

#: Largest ``max_offset`` of :func:`chromaseg.gnss.match_times` and
#: :func:`chromaseg.gnss.with_cn0`: a day, in seconds.
MAX_OFFSET = 86400.0


def real(name: str, value: Any, low: float | None = None, high: float | None = None, *,
         low_open: bool = False) -> float:
    """A finite real parameter within [low, high] (``low`` excluded if
    low_open): :func:`chromaseg._validate.float_param`."""
    return float_param(name, value, low, high, low_open=low_open)


def integer(name: str, value: Any, low: int, high: int | None = None) -> int:
    """An int parameter within [low, high] (bool refused): :func:`chromaseg._validate.int_param`."""
    return int_param(name, value, low, high)


def flag(name: str, value: Any) -> bool:
    """A bool parameter: :func:`chromaseg._validate.bool_param`."""
    return bool_param(name, value)


def angles(name: str, value: Any) -> np.ndarray:
    """A finite real float64 array of angles in degrees, of the input's
    shape (0-d kept: :func:`chromaseg._validate.real_array` makes it 1-D)."""
    a = as_array(value, name)
    if a.dtype == np.bool_ or a.dtype.kind not in "uif":
        raise InvalidDtypeError(f"{name}: expected real numbers, got dtype {a.dtype}")
    out = np.asarray(a, dtype=np.float64)
    if out.size and not np.isfinite(out).all():
        raise InvalidInputError(f"{name}: expected finite values, got NaN or inf (or values too large for float64)")
    return out


def times(name: str, value: Any) -> np.ndarray:
    """Times as a datetime64[ns] array of the input's shape.

    Accepted: datetime64 values of any unit from 1678-01-01 to 2262-01-01
    (within datetime64[ns]'s range), ISO 8601 strings (the same range), or
    real numbers taken as nanoseconds since 1970-01-01 (the integer value
    of datetime64[ns]). NaT, NaN, out-of-range values and other dtypes
    raise.
    """
    a = as_array(value, name)
    if a.dtype.kind in "US":
        try:
            a = a.astype("datetime64")  # the strings' own unit, range-checked below
        except (ValueError, TypeError, OverflowError):
            raise InvalidInputError(f"{name}: expected ISO 8601 times, got {a.ravel()[:1].tolist()!r}...") from None
    if a.dtype.kind == "M":
        unit, _ = np.datetime_data(a.dtype)
        if a.size and np.isnat(a).any():
            raise InvalidInputError(f"{name}: NaT values")
        if unit not in ("ns", "ps", "fs", "as") and a.size:
            # bounds inside datetime64[ns]'s range (1677-09-21 .. 2262-04-11) in every unit
            lo = np.datetime64("1678-01-01", "D").astype(a.dtype)
            hi = np.datetime64("2262-01-01", "D").astype(a.dtype)
            if (a < lo).any() or (a > hi).any():
                raise InvalidInputError(f"{name}: times outside 1678-01-01 .. 2262-01-01 (datetime64[ns]'s "
                                        "range)")
        out = a.astype("datetime64[ns]")
    elif a.dtype != np.bool_ and a.dtype.kind in "uif":
        f = real_array(a, name)
        if f.size and np.abs(f).max() >= 9.2e18:
            raise InvalidInputError(f"{name}: numbers are nanoseconds since 1970 and must lie within "
                                    "+-9.2e18 (datetime64[ns]'s range)")
        out = (a.astype(np.int64) if a.dtype.kind in "iu" else np.round(f).astype(np.int64)).astype("datetime64[ns]")
    else:
        raise InvalidDtypeError(f"{name}: expected datetime64 values, ISO 8601 strings or nanoseconds, "
                                f"got dtype {a.dtype}")
    if out.size and np.isnat(out).any():
        raise InvalidInputError(f"{name}: NaT values")
    return out


def path_arg(path: Any) -> str:
    """The readers' one path check (:func:`chromaseg.io._path`'s rules): a
    str, bytes or os.PathLike naming a file, else InvalidDtypeError (not a
    path) or InvalidInputError (empty, NUL characters)."""
    return _path(path)


def read_text(path: str | os.PathLike[str], name: str) -> str:
    """Read a text file (ASCII / Latin-1 tolerant) with a size limit."""
    return read_bytes(path, name).decode("latin-1")


def read_rinex3(path: str | os.PathLike[str], kind: str) -> tuple[list[str], float]:
    """The lines of a RINEX 3.xx file and its version, or DecodeError
    naming what the first line lacks (``kind`` names the file in messages:
    "navigation", "observation")."""
    from ..errors import DecodeError

    lines = read_text(path, "path").splitlines()
    if not lines or "RINEX VERSION / TYPE" not in lines[0]:
        raise DecodeError(f"path: {str(path)!r} is not a RINEX file (no RINEX VERSION / TYPE line)")
    try:
        version = float(lines[0][:9])
    except ValueError:
        raise DecodeError(f"path: {str(path)!r}: unreadable RINEX version {lines[0][:9]!r}") from None
    if not 3.0 <= version < 4.0:
        raise DecodeError(f"path: {str(path)!r} is RINEX {version:.2f}; only RINEX 3.xx {kind} files are read")
    return lines, version


def read_bytes(path: str | os.PathLike[str], name: str) -> bytes:
    """Read a file's bytes with a size limit (the path checked by :func:`path_arg`)."""
    p = Path(path_arg(path))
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


def nearest_time(sorted_ns: np.ndarray, query_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each query, the index of the nearest value of a sorted int64
    nanosecond array (non-empty), ``|query - value|`` as uint64 and its sign.

    The distances are computed in uint64 (modular) arithmetic, exact over
    datetime64[ns]'s whole range, where int64 differences could overflow.
    Ties go to the earlier value.
    """
    s = sorted_ns.astype(np.int64, copy=False)
    q = query_ns.astype(np.int64, copy=False)
    j = np.searchsorted(s, q)
    lo, hi = np.clip(j - 1, 0, s.size - 1), np.clip(j, 0, s.size - 1)
    su, qu = s.view(np.uint64), q.view(np.uint64)
    offset = np.uint64(1 << 63)  # order-preserving map of int64 onto uint64
    su, qu = su ^ offset, qu ^ offset
    d_lo = qu - su[lo]  # >= 0 in the interior (s[lo] <= q)
    d_hi = su[hi] - qu  # >= 0 in the interior (q <= s[hi])
    pick = np.where(j == 0, hi, np.where(j == s.size, lo, np.where(d_lo <= d_hi, lo, hi)))
    after = qu >= su[pick]
    mag = np.where(after, qu - su[pick], su[pick] - qu)
    return pick, mag, np.where(after, 1.0, -1.0)
