"""RINEX 3 observation files: C/N0 per satellite and epoch."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from .._validate import as_array, instance_param, real_array
from ..errors import DecodeError, InvalidDtypeError, InvalidInputError
from ._common import MAX_OFFSET, nearest_time, read_rinex3, real, times
from .satellites import Satellites

__all__ = ["Observations", "read_rinex_obs", "with_cn0"]


@dataclass(frozen=True)
class Observations:
    """C/N0 of a RINEX 3 observation file, one row per satellite and epoch.

    Attributes
    ----------
    time : (N,) datetime64[ns]
        Epoch (the file's time system, GPST for mixed files).
    system : (N,) str
    prn : (N,) int
    cn0 : (N,) float64
        dB-Hz of the chosen signal; rows without it are left out.
    signal : (N,) str
        Observation code, e.g. ``"S1C"``.
    version : float
    """

    time: np.ndarray
    system: np.ndarray
    prn: np.ndarray
    cn0: np.ndarray
    signal: np.ndarray
    version: float

    def __post_init__(self) -> None:
        prn = as_array(self.prn, "prn")
        if prn.ndim != 1 or prn.dtype == np.bool_ or prn.dtype.kind not in "iu":
            raise InvalidInputError(f"prn: expected a 1-D integer array, got shape {prn.shape} and dtype {prn.dtype}")
        n = prn.size
        cols: dict[str, np.ndarray] = {"prn": prn.astype(np.int64)}
        for name in ("time", "system", "cn0", "signal"):
            a = as_array(getattr(self, name), name)
            if a.ndim != 1 or a.size != n:
                raise InvalidInputError(f"{name}: expected {n} values (one per row) in a 1-D array, got shape "
                                        f"{a.shape}")
            if name == "time":
                a = times("time", a)
            elif name == "cn0":
                a = real_array(a, "cn0")
            elif a.size == 0:  # np.array([]) is float64
                a = a.astype("U3" if name == "signal" else "U1")
            elif a.dtype.kind != "U":
                raise InvalidDtypeError(f"{name}: expected strings, got dtype {a.dtype}")
            cols[name] = a
        for name, a in cols.items():
            object.__setattr__(self, name, a)
        object.__setattr__(self, "version", real("version", self.version, 0.0, 100.0))

    def __len__(self) -> int:
        return len(self.prn)


def read_rinex_obs(path: str | os.PathLike[str], *, band: str = "1") -> Observations:
    r"""Read the C/N0 (``S`` observables) of a RINEX 3 observation file.

    For each system the first ``S`` code of the header's ``SYS / # / OBS
    TYPES`` on ``band`` is used (``S1C`` for GPS, ``S1I`` / ``S2I`` for
    BeiDou B1I: band "1" falls back to "2" for BeiDou, as RINEX 3.02 names
    B1 "2"). Event epochs (flag > 1) are skipped with their header lines.

    Parameters
    ----------
    path : str or os.PathLike
    band : str
        Frequency band digit ("1", "2", "5", "7" ...).

    Returns
    -------
    Observations

    Raises
    ------
    InvalidDtypeError
        ``path`` is not a str, bytes or os.PathLike (the rules of :func:`chromaseg.io.imread`).
    DecodeError
        Not a RINEX 3 observation file (RINEX 2 and 4 are named), no ``S``
        observable, or a malformed epoch.

    References
    ----------
    IGS, RINEX The Receiver Independent Exchange Format, version 3.04,
    section 5 and tables A1-A3.

    Examples
    --------
    The first epoch of taroz/ge-gnss-visibility's static file (MIT), two
    satellites:

    >>> import os, tempfile
    >>> from chromaseg.gnss import read_rinex_obs
    >>> text = (
    ...     "     3.02           OBSERVATION DATA    M: Mixed            RINEX VERSION / TYPE\n"
    ...     "G    4 C1C L1C D1C S1C                                      SYS / # / OBS TYPES\n"
    ...     "C    4 C1I L1I D1I S1I                                      SYS / # / OBS TYPES\n"
    ...     "                                                            END OF HEADER\n"
    ...     "> 2021 10 15  4 43 55.0010000  0  2\n"
    ...     "G28  23974091.067   125984698.023        -649.716          36.000\n"
    ...     "C 3  38087310.904   198330622.457       -1419.514          43.000\n")
    >>> path = os.path.join(tempfile.mkdtemp(), "rover.obs")
    >>> with open(path, "w") as f:
    ...     _ = f.write(text)
    >>> obs = read_rinex_obs(path)
    >>> obs.system.tolist(), obs.prn.tolist(), obs.cn0.tolist(), obs.signal.tolist()
    (['G', 'C'], [28, 3], [36.0, 43.0], ['S1C', 'S1I'])
    """
    if not isinstance(band, str) or len(band) != 1 or not band.isdigit():
        raise InvalidInputError(f"band: expected one digit such as '1', got {band!r}")
    lines, version = read_rinex3(path, "observation")
    if lines[0][20:21] != "O":
        raise DecodeError(f"path: {str(path)!r} is a RINEX {lines[0][20:21]!r} file, not an observation (O) file")
    types: dict[str, list[str]] = {}
    i, cur = 1, ""
    while i < len(lines) and "END OF HEADER" not in lines[i]:
        ln = lines[i]
        if ln[60:].startswith("SYS / # / OBS TYPES"):
            if ln[0] != " ":
                cur = ln[0]
                types[cur] = []
            types.setdefault(cur, []).extend(ln[7:60].split())
        i += 1
    if i >= len(lines):
        raise DecodeError(f"path: {str(path)!r}: no END OF HEADER")
    col: dict[str, tuple[int, str]] = {}
    for s, ts in types.items():
        bands = (band, "2") if (s == "C" and band == "1") else (band,)
        for b in bands:
            k = next((j for j, t in enumerate(ts) if t[0] == "S" and t[1] == b), None)
            if k is not None:
                col[s] = (k, ts[k])
                break
    if not col:
        raise DecodeError(f"path: {str(path)!r}: no S (C/N0) observable on band {band}")
    times: list[np.datetime64] = []
    t_idx: list[int] = []
    sysl: list[str] = []
    prns: list[int] = []
    vals: list[float] = []
    sigs: list[str] = []
    i += 1
    n = len(lines)
    while i < n:
        ln = lines[i]
        if not ln.startswith(">"):
            raise DecodeError(f"path: {str(path)!r} line {i + 1}: expected an epoch record '>'")
        try:
            y, mo, d, h, mi = int(ln[2:6]), int(ln[7:9]), int(ln[10:12]), int(ln[13:15]), int(ln[16:18])
            sec = float(ln[18:29])
            flag_ = int(ln[31:32] or 0)
            nsat = int(ln[32:35])
        except ValueError:
            raise DecodeError(f"path: {str(path)!r} line {i + 1}: malformed epoch record") from None
        if not (1678 < y < 2262 and 0.0 <= sec < 61.0):  # datetime64[ns]'s range; a (leap) minute's seconds
            raise DecodeError(f"path: {str(path)!r} line {i + 1}: epoch year {y} or seconds {sec} out of range "
                              "(years 1679-2261, seconds in [0, 61))")
        if nsat < 0 or i + 1 + nsat > n:
            raise DecodeError(f"path: {str(path)!r} line {i + 1}: epoch announces {nsat} records past the end")
        if flag_ > 1:
            i += 1 + nsat
            continue
        try:
            t = np.datetime64(f"{y:04d}-{mo:02d}-{d:02d}T{h:02d}:{mi:02d}", "ns") + \
                np.timedelta64(int(round(sec * 1e9)), "ns")
        except ValueError:
            raise DecodeError(f"path: {str(path)!r} line {i + 1}: invalid epoch date") from None
        times.append(t)
        for r in lines[i + 1:i + 1 + nsat]:
            s = r[0:1]
            c = col.get(s)
            if c is None:
                continue
            field_ = r[3 + 16 * c[0]:3 + 16 * c[0] + 14].strip()
            if not field_:
                continue
            try:
                v = float(field_)
                p = int(r[1:3])
            except ValueError:
                raise DecodeError(f"path: {str(path)!r}: malformed observation line {r[:20]!r}") from None
            if v > 0 and np.isfinite(v):
                t_idx.append(len(times) - 1)
                sysl.append(s)
                prns.append(p)
                vals.append(v)
                sigs.append(c[1])
        i += 1 + nsat
    tarr = np.array(times, "datetime64[ns]")
    return Observations(tarr[np.array(t_idx, np.int64)] if t_idx else np.zeros(0, "datetime64[ns]"),
                        np.array(sysl, "U1"), np.array(prns, np.int64), np.array(vals, np.float64),
                        np.array(sigs, "U3"), version)


def with_cn0(satellites: Satellites, observations: Observations, *, max_offset: float = 0.5) -> Satellites:
    """The satellites with the C/N0 of the observation nearest in time.

    A row takes the C/N0 of the same satellite's observation whose epoch is
    within ``max_offset`` seconds (the nearest one); 0 (not measured) if
    none.

    Parameters
    ----------
    satellites : Satellites
    observations : Observations
    max_offset : float
        Seconds, in [0, 86400] (:data:`chromaseg.gnss.visibility.MAX_OFFSET`),
        compared in whole nanoseconds.

    Returns
    -------
    Satellites
        ``cn0`` is 0 (the table's "not measured") where no observation
        matches.

    Raises
    ------
    InvalidInputError
        ``satellites`` not a :class:`Satellites`, ``observations`` not an
        :class:`Observations`, ``max_offset`` out of range.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.gnss import Observations, Satellites, with_cn0
    >>> t = np.datetime64("2021-10-15T04:43:55", "ns")
    >>> obs = Observations(np.array([t, t]), np.array(["G", "C"]), np.array([28, 3]), np.array([36.0, 43.0]),
    ...                    np.array(["S1C", "S1I"]), 3.02)
    >>> s = Satellites.from_arrays(time=t + np.timedelta64(200, "ms"), system=["G", "G"], prn=[28, 5],
    ...                            azimuth=[10.0, 20.0], elevation=[30.0, 40.0])
    >>> with_cn0(s, obs).cn0.tolist()
    [36.0, 0.0]
    """
    instance_param("satellites", satellites, Satellites, allow_none=False)
    instance_param("observations", observations, Observations, allow_none=False)
    mo = real("max_offset", max_offset, 0.0, MAX_OFFSET)
    mo_ns = np.uint64(round(mo * 1e9))
    cn0 = np.zeros(len(satellites))
    sig = np.array(satellites.signal, copy=True)
    keys = np.char.add(observations.system, observations.prn.astype("U3"))
    skeys = np.char.add(satellites.system, satellites.prn.astype("U3"))
    tns = observations.time.astype(np.int64)
    for key in np.unique(skeys):
        rows = np.flatnonzero(skeys == key)
        obs = np.flatnonzero(keys == key)
        if not obs.size:
            continue
        ot = tns[obs]
        order = np.argsort(ot, kind="stable")
        ot, obs = ot[order], obs[order]
        best, dist, _ = nearest_time(ot, satellites.time[rows].view(np.int64))
        ok = dist <= mo_ns
        cn0[rows[ok]] = observations.cn0[obs[best[ok]]]
        sig[rows[ok]] = observations.signal[obs[best[ok]]]
    return Satellites(satellites.time, satellites.system, satellites.prn, satellites.azimuth, satellites.elevation,
                      cn0, sig)
