"""The satellites table and NMEA GSV reading.

Systems are named by their RINEX letter: ``G`` GPS, ``R`` GLONASS, ``E``
Galileo, ``C`` BeiDou, ``J`` QZSS, ``S`` SBAS, ``I`` NavIC; satellite
numbers are the RINEX ones (``G05``, ``R12``, ``S23`` for PRN 123).
"""

from __future__ import annotations

import datetime
import os
from dataclasses import dataclass, field
from typing import Any, Iterable

import numpy as np

from ..errors import InvalidDtypeError, InvalidInputError
from .._validate import as_array, choice_param, is_int, real_array
from ._common import read_bytes, read_text, times

__all__ = ["Satellites", "NmeaLog", "read_nmea", "parse_nmea", "SYSTEMS", "nmea_satellite"]

#: RINEX system letters known to the readers.
SYSTEMS = ("G", "R", "E", "C", "J", "S", "I")


def _cn0(a: np.ndarray, n: int) -> np.ndarray:
    """C/N0 values: real, NaN -> 0 (not measured), finite and >= 0."""
    if a.dtype == np.bool_ or a.dtype.kind not in "iuf":
        raise InvalidDtypeError(f"cn0: expected real numbers, got dtype {a.dtype}")
    c = np.nan_to_num(a.astype(np.float64), nan=0.0, posinf=np.inf, neginf=-np.inf)
    if c.shape != (n,) or not np.isfinite(c).all() or (c.size and c.min() < 0):
        raise InvalidInputError(f"cn0: expected {n} finite dB-Hz values >= 0 (0 or NaN: not measured), "
                                f"got shape {a.shape}")
    return c


def _times(value: Any, n: int) -> np.ndarray:
    t = times("time", value)
    if t.size != n and t.size != 1:
        raise InvalidInputError(f"time: expected one time or {n} (one per row), got shape {t.shape}")
    return np.broadcast_to(t.ravel(), (n,)).copy()


@dataclass(frozen=True)
class Satellites:
    """A table of satellite sightings: one row per satellite and epoch.

    Attributes
    ----------
    time : (N,) datetime64[ns]
        Epoch of the row (the time scale of the source: UTC for NMEA, the
        receiver's GPS time for RINEX).
    system : (N,) str
        RINEX system letter (:data:`SYSTEMS`).
    prn : (N,) int
        RINEX satellite number within the system.
    azimuth, elevation : (N,) float64
        Degrees (azimuth clockwise from north in [0, 360), elevation in
        [-90, 90]); always finite.
    cn0 : (N,) float64
        Carrier-to-noise density, dB-Hz, >= 0 and finite; 0 where the source
        has none (a satellite in view but not tracked: NMEA's empty SNR
        field, or no observation), see :attr:`measured`. NaN given to the
        constructors means "not measured" too and is stored as 0.
    signal : (N,) str
        Signal of the C/N0: the NMEA 4.10 signal ID ("1" = GPS L1 C/A ...),
        or the RINEX observation code ("S1C"); "" when unknown.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.gnss import Satellites
    >>> s = Satellites.from_arrays(time=np.datetime64("2021-10-15T04:44:00"), system=["G", "E"],
    ...                            prn=[5, 11], azimuth=[10.0, 200.0], elevation=[45.0, 12.5])
    >>> len(s), s.ids.tolist(), s.cn0.tolist()
    (2, ['G05', 'E11'], [0.0, 0.0])
    """

    time: np.ndarray
    system: np.ndarray
    prn: np.ndarray
    azimuth: np.ndarray
    elevation: np.ndarray
    cn0: np.ndarray
    signal: np.ndarray = field(default_factory=lambda: np.zeros(0, "U3"))

    def __post_init__(self) -> None:
        # Every column a 1-D array of one length and its documented dtype, so
        # that the methods and the functions taking a table never meet a
        # wrong object; the value ranges are :meth:`from_arrays`'s business.
        prn = as_array(self.prn, "prn")
        if prn.ndim != 1:
            raise InvalidInputError(f"prn: expected a 1-D array of satellite numbers, got shape {prn.shape}")
        if prn.dtype == np.bool_ or prn.dtype.kind not in "iu":
            raise InvalidDtypeError(f"prn: expected integers, got dtype {prn.dtype}")
        n = prn.size
        cols: dict[str, np.ndarray] = {"prn": prn.astype(np.int64)}
        for name in ("time", "system", "azimuth", "elevation", "cn0", "signal"):
            v = getattr(self, name)
            if name == "signal" and (v is None or (isinstance(v, np.ndarray) and v.size == 0 and n)):
                cols[name] = np.full(n, "", "U3")
                continue
            a = as_array(v, name)
            if a.ndim != 1 or a.size != n:
                raise InvalidInputError(f"{name}: expected {n} values (one per row) in a 1-D array, got shape "
                                        f"{a.shape}")
            if name == "time":
                a = times("time", a)
            elif name in ("system", "signal"):
                if a.size == 0:  # np.array([]) is float64
                    a = a.astype("U3" if name == "signal" else "U1")
                elif a.dtype.kind != "U":
                    raise InvalidDtypeError(f"{name}: expected strings, got dtype {a.dtype}")
            elif name == "cn0":
                a = _cn0(a, n)
            else:
                a = real_array(a, name)
            cols[name] = a
        for name, a in cols.items():
            object.__setattr__(self, name, a)

    @classmethod
    def from_arrays(cls, *, time: Any, system: Any, prn: Any, azimuth: Any, elevation: Any, cn0: Any = None,
                    signal: Any = None) -> Satellites:
        """Validated table from arrays (``time`` may be a single datetime64).

        Raises
        ------
        InvalidInputError
            Lengths differ, unknown system, PRN outside 1..999, non-finite or
            out-of-range angles.
        InvalidDtypeError
            Non-numeric angles or PRNs.
        """
        sysa = np.asarray(system, dtype="U1").ravel()
        n = sysa.size
        bad = ~np.isin(sysa, SYSTEMS)
        if bad.any():
            raise InvalidInputError(f"system: expected letters among {''.join(SYSTEMS)}, got {sysa[bad][0]!r}")
        p = np.asarray(prn)
        if p.dtype.kind not in "iu":
            raise InvalidDtypeError(f"prn: expected integers, got dtype {p.dtype}")
        p = p.astype(np.int64).ravel()
        if p.size != n or (p.size and (p.min() < 1 or p.max() > 999)):
            raise InvalidInputError(f"prn: expected {n} integers in 1..999, got {p.size} values")
        out = []
        for name, v, lo, hi in (("azimuth", azimuth, -360.0, 360.0), ("elevation", elevation, -90.0, 90.0)):
            a = np.asarray(v)
            if a.dtype.kind not in "iuf":
                raise InvalidDtypeError(f"{name}: expected real numbers, got dtype {a.dtype}")
            a = a.astype(np.float64).ravel()
            if a.size != n or not np.isfinite(a).all() or (a.size and (a.min() < lo or a.max() > hi)):
                raise InvalidInputError(f"{name}: expected {n} finite degrees in [{lo}, {hi}]")
            out.append(a)
        az = out[0] % 360.0
        c = np.zeros(n) if cn0 is None else _cn0(as_array(cn0, "cn0").ravel(), n)
        sig = np.full(n, "", "U3") if signal is None else np.asarray(signal, dtype="U3").ravel()
        return cls(_times(time, n), sysa, p, az, out[1], c, sig)

    def __len__(self) -> int:
        return len(self.prn)

    @property
    def measured(self) -> np.ndarray:
        """(N,) bool: rows with a C/N0 (``cn0 > 0``)."""
        return self.cn0 > 0

    @property
    def ids(self) -> np.ndarray:
        """Satellite names such as ``"G05"``."""
        return np.char.add(self.system, np.char.zfill(self.prn.astype("U3"), 2))

    @property
    def epochs(self) -> np.ndarray:
        """The distinct epochs, sorted."""
        return np.unique(self.time)

    def select(self, keep: Any) -> Satellites:
        """The rows where ``keep`` selects: an (N,) bool mask or a 1-D array
        of row indices in [-N, N).

        Raises
        ------
        InvalidInputError, InvalidDtypeError
            Another shape, dtype or an index out of range.
        """
        k = as_array(keep, "keep")
        n = len(self)
        if k.ndim != 1:
            raise InvalidInputError(f"keep: expected a 1-D bool mask or index array, got shape {k.shape}")
        if k.dtype == np.bool_:
            if k.size != n:
                raise InvalidInputError(f"keep: expected a mask of {n} values, got {k.size}")
        elif k.size == 0:
            k = k.astype(np.intp)
        elif k.dtype.kind in "iu":
            if k.min() < -n or k.max() >= n:
                raise InvalidInputError(f"keep: row indices must lie in [{-n}, {n}), got [{k.min()}, {k.max()}]")
        else:
            raise InvalidDtypeError(f"keep: expected a bool mask or integer indices, got dtype {k.dtype}")
        return Satellites(self.time[k], self.system[k], self.prn[k], self.azimuth[k], self.elevation[k],
                          self.cn0[k], self.signal[k])

    def at(self, time: Any) -> Satellites:
        """The rows of one epoch (exact match); ``time`` as in :func:`match_times`."""
        t = times("time", time)
        if t.size != 1:
            raise InvalidInputError(f"time: expected one epoch, got shape {t.shape}")
        return self.select(self.time == t.ravel()[0])

    def unique(self) -> Satellites:
        """One row per (time, system, prn): the one with the highest C/N0
        (NMEA 4.10 lists a satellite once per signal)."""
        if not len(self):
            return self
        order = np.lexsort((-self.cn0, self.prn, self.system, self.time))
        t, s, p = self.time[order], self.system[order], self.prn[order]
        first = np.ones(len(order), bool)
        first[1:] = (t[1:] != t[:-1]) | (s[1:] != s[:-1]) | (p[1:] != p[:-1])
        return self.select(order[first])

    @staticmethod
    def concat(parts: Iterable[Satellites]) -> Satellites:
        """Rows of several tables, in order."""
        ps = list(parts)
        if not ps:
            return Satellites(np.zeros(0, "datetime64[ns]"), np.zeros(0, "U1"), np.zeros(0, np.int64),
                              np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0, "U3"))
        return Satellites(*(np.concatenate([getattr(p, f) for p in ps]) for f in
                            ("time", "system", "prn", "azimuth", "elevation", "cn0", "signal")))


# --------------------------------------------------------------------------------------------------- NMEA

#: NMEA talker -> the system of its GSV satellites (GN: decided by number).
_TALKERS = {"GP": "G", "GL": "R", "GA": "E", "GB": "C", "BD": "C", "GQ": "J", "QZ": "J", "GI": "I", "GN": "N"}


def nmea_satellite(talker: str, number: int) -> tuple[str, int] | None:
    """RINEX system and number of a GSV satellite ID, or None if unknown.

    Follows NMEA 4.10 / 4.11 and the u-blox extended numbering: GPS 1-32,
    SBAS 33-64 (PRN 120-151) and 120-158, GLONASS 65-96 (slot + 64),
    QZSS 193-202, BeiDou 201-263 and 401-463, Galileo 301-336, and the
    native 1..n numbers under a system's own talker.

    Examples
    --------
    >>> from chromaseg.gnss import nmea_satellite
    >>> nmea_satellite("GP", 5), nmea_satellite("GL", 70), nmea_satellite("GN", 301), nmea_satellite("XX", 1)
    (('G', 5), ('R', 6), ('E', 1), None)

    Raises
    ------
    InvalidInputError
        ``talker`` is not a str or ``number`` not an int.
    """
    if not isinstance(talker, str):
        raise InvalidInputError(f"talker: expected a two-letter str such as 'GP', got {type(talker).__name__}")
    if not is_int(number):
        raise InvalidInputError(f"number: expected an int satellite ID, got {number!r}")
    n = int(number)
    sys_ = _TALKERS.get(talker)
    if sys_ is None or n < 1:
        return None
    if 33 <= n <= 64 and sys_ in "GN":
        return ("S", n + 87 - 100)
    if 120 <= n <= 158:
        return ("S", n - 100)
    if 65 <= n <= 96 and sys_ in "GRN":
        return ("R", n - 64)
    if 193 <= n <= 202:
        return ("J", n - 192)
    if 201 <= n <= 263 and sys_ in "CN":
        return ("C", n - 200)
    if 301 <= n <= 336:
        return ("E", n - 300)
    if 401 <= n <= 463:
        return ("C", n - 400)
    if sys_ == "N":
        return ("G", n) if n <= 32 else None
    if n <= 63 and sys_ != "N":
        return (sys_, n)
    return None


@dataclass(frozen=True)
class NmeaLog:
    """What :func:`read_nmea` found.

    Attributes
    ----------
    satellites : Satellites
        One row per GSV satellite entry with an azimuth and an elevation,
        timed by the last RMC / GGA / GNS / ZDA / GLL sentence before it
        (UTC). NMEA 4.10 logs list a satellite once per signal; see
        :meth:`Satellites.unique`.
    n_lines : int
        Non-empty lines read.
    n_gsv : int
        Valid GSV sentences used.
    skipped : dict
        Lines or entries skipped, by reason: ``"checksum"`` (bad or missing
        checksum), ``"malformed"`` (truncated or non-numeric fields),
        ``"talker"`` (unknown talker or satellite number), ``"no_time"``
        (GSV before any time sentence), ``"no_position"`` (satellite without
        azimuth or elevation), ``"incomplete_group"`` (multi-sentence groups
        missing a part; their other sentences are kept).
    """

    satellites: Satellites
    n_lines: int
    n_gsv: int
    skipped: dict[str, int]


def parse_nmea(text: str, *, date: Any = None, engine: str = "builtin") -> NmeaLog:
    """Satellites of NMEA 0183 text (see :func:`read_nmea`)."""
    if not isinstance(text, str):
        raise InvalidInputError(f"text: expected str, got {type(text).__name__}")
    if choice_param("engine", engine, ("builtin", "pynmeagps")) == "pynmeagps":
        return _parse_pynmeagps(text, date)
    return _parse_builtin(text.encode("latin-1", errors="replace"), date)


def _day(date: Any) -> np.datetime64 | None:
    if date is None:
        return None
    if not isinstance(date, (str, np.datetime64, datetime.date)):
        raise InvalidInputError(f"date: expected a date str (e.g. '2021-10-15'), datetime64 or datetime.date, "
                                f"got {type(date).__name__}")
    try:
        d = np.datetime64(date, "D")  # type: ignore[call-overload]
    except (ValueError, TypeError, OverflowError):
        raise InvalidInputError(f"date: expected a date (e.g. '2021-10-15'), got {date!r}") from None
    if np.isnat(d) or not np.datetime64("1678-01-01", "D") <= d <= np.datetime64("2262-01-01", "D"):
        raise InvalidInputError(f"date: expected a date from 1678-01-01 to 2262-01-01 (datetime64[ns]), got "
                                f"{date!r}")
    return d


def _parse_builtin(raw: bytes, date: Any) -> NmeaLog:
    from ._nmea_fast import parse

    try:
        c = parse(raw, _day(date), nmea_satellite)
    except ValueError:
        raise InvalidInputError("date: the log has no RMC or ZDA sentence giving the date; pass date=") from None
    if "time" not in c:
        return NmeaLog(Satellites.concat([]), c["n_lines"], c["n_gsv"], c["skipped"])
    sats = Satellites(c["time"], c["system"], c["prn"], c["azimuth"], c["elevation"], c["cn0"], c["signal"])
    return NmeaLog(sats, c["n_lines"], c["n_gsv"], c["skipped"])


def _parse_pynmeagps(text: str, date: Any) -> NmeaLog:
    """The same table through pynmeagps (the ``gnss`` extra)."""
    try:
        from pynmeagps import NMEAReader  # type: ignore[import-untyped]
    except ImportError:
        raise ImportError("engine='pynmeagps' needs pynmeagps: pip install 'chromaseg[gnss]'") from None
    day = _day(date)
    skipped = {"checksum": 0, "malformed": 0, "talker": 0, "no_time": 0, "no_position": 0, "incomplete_group": 0}
    rows: list[tuple[Any, str, int, float, float, float, str]] = []
    t_cur: Any = None
    n_lines = n_gsv = 0
    prev_tod = None
    for line in text.splitlines():
        if not line.strip():
            continue
        n_lines += 1
        try:
            msg = NMEAReader.parse(line.strip(), validate=1)  # checksum validation
        except Exception as err:  # noqa: BLE001  (pynmeagps raises several types for bad sentences)
            skipped["checksum" if "checksum" in str(err).lower() else "malformed"] += 1
            continue
        ident = getattr(msg, "msgID", "")
        if ident in ("RMC", "GGA", "GNS", "ZDA", "GLL"):
            tm = getattr(msg, "time", None)
            if ident == "RMC" and getattr(msg, "date", None):
                d = msg.date
                day = np.datetime64(f"{d.year:04d}-{d.month:02d}-{d.day:02d}", "D")
            elif ident == "ZDA" and getattr(msg, "year", None):
                day = np.datetime64(f"{msg.year:04d}-{msg.month:02d}-{msg.day:02d}", "D")
            if tm is not None and tm != "" and day is not None:
                tod = tm.hour * 3600 + tm.minute * 60 + tm.second + tm.microsecond / 1e6
                if prev_tod is not None and tod + 43200 < prev_tod and ident not in ("RMC", "ZDA"):
                    day = day + np.timedelta64(1, "D")
                prev_tod = tod
                t_cur = day.astype("datetime64[ns]") + np.timedelta64(int(round(tod * 1e6)), "us")
        elif ident == "GSV":
            n_gsv += 1
            talker = msg.talker
            sig = str(getattr(msg, "signalID", "") or "")
            for k in range(1, 5):
                sv = getattr(msg, f"svid_{k:02d}", None)
                if sv in (None, ""):
                    continue
                m = nmea_satellite(talker, int(sv))
                if m is None:
                    skipped["talker"] += 1
                    continue
                el, az, cn = (getattr(msg, f"{n}_{k:02d}", "") for n in ("elv", "az", "cno"))
                if el == "" or az == "":
                    skipped["no_position"] += 1
                    continue
                if t_cur is None:
                    skipped["no_time"] += 1
                    continue
                rows.append((t_cur, m[0], m[1], float(az) % 360.0, float(el), 0.0 if cn == "" else float(cn),
                             sig))
    if not rows:
        return NmeaLog(Satellites.concat([]), n_lines, n_gsv, skipped)
    cols = list(zip(*rows))
    return NmeaLog(Satellites(np.array(cols[0], "datetime64[ns]"), np.array(cols[1], "U1"),
                              np.array(cols[2], np.int64), np.array(cols[3]), np.array(cols[4]), np.array(cols[5]),
                              np.array(cols[6], "U3")), n_lines, n_gsv, skipped)


def read_nmea(path: str | os.PathLike[str], *, date: Any = None, engine: str = "builtin") -> NmeaLog:
    """Read the satellites of an NMEA 0183 log (GSV sentences).

    Every talker (GP, GL, GA, GB / BD, GQ, GI, GN), multi-sentence groups,
    the NMEA 4.10 signal-ID field, empty C/N0 fields (0, not measured) and negative
    elevations are handled. Lines with a bad or missing checksum, truncated
    or non-numeric fields, unknown talkers or satellite numbers are skipped
    and counted in :attr:`NmeaLog.skipped`, never fatal.

    Parameters
    ----------
    path : str or os.PathLike
    date : str or datetime64, optional
        The UTC date of the first sentences when the log has no RMC or ZDA
        date (GGA only); later dates roll over at midnight.
    engine : {"builtin", "pynmeagps"}
        ``"builtin"``: chromaseg's vectorised reader (checksums with one XOR
        prefix sum over the file; fast enough for a day of 1 Hz logs).
        ``"pynmeagps"``: the same table through pynmeagps (``pip install
        'chromaseg[gnss]'``), about 50 times slower.

    Returns
    -------
    NmeaLog

    Raises
    ------
    InvalidInputError
        The file cannot be read, or it has no date and ``date`` is None.
    InvalidDtypeError
        ``path`` is not a str, bytes or os.PathLike (the rules of :func:`chromaseg.io.imread`).

    Notes
    -----
    The checksum of a sentence ``$<body>*hh`` is the XOR of the bytes of
    ``body``; with ``P`` the running XOR of the file, it is
    ``P[star - 1] ^ P[dollar]``.

    References
    ----------
    NMEA 0183 version 4.11, sentences GSV, RMC, GGA, ZDA; u-blox M8 / F9
    interface descriptions (satellite numbering).

    Examples
    --------
    >>> import os, tempfile
    >>> from chromaseg.gnss import read_nmea
    >>> log = ("$GPRMC,044400.00,A,3540.04,N,13947.50,E,0.0,,151021,,,A*79\\n"
    ...        "$GPGSV,1,1,02,05,45,010,42,12,-03,200,*57\\n"
    ...        "$GPGSV,1,1,01,07,10,100,40*4F\\n")          # bad checksum
    >>> path = os.path.join(tempfile.mkdtemp(), "log.nmea")
    >>> with open(path, "w") as f:
    ...     _ = f.write(log)
    >>> out = read_nmea(path)
    >>> out.satellites.ids.tolist(), out.satellites.elevation.tolist(), out.skipped["checksum"]
    (['G05', 'G12'], [45.0, -3.0], 1)
    >>> str(out.satellites.time[0])
    '2021-10-15T04:44:00.000000000'
    """
    if choice_param("engine", engine, ("builtin", "pynmeagps")) == "builtin":
        return _parse_builtin(read_bytes(path, "path"), date)
    return parse_nmea(read_text(path, "path"), date=date, engine=engine)
