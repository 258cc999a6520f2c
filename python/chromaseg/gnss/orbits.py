"""RINEX 3 navigation files, broadcast orbits, geodesy and azimuth / elevation.

Times are GPS time (GPST) labels as numpy datetime64 (RINEX observation
epochs are GPST); BeiDou time is GPST - 14 s, GLONASS ephemerides are
stamped in UTC (GPST - leap seconds).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import DecodeError, InvalidInputError
from .._validate import instance_param
from ._common import angles, flag, read_rinex3, real
from ._common import times as times_arg
from .satellites import Satellites

__all__ = [
    "Ephemerides",
    "read_rinex_nav",
    "satellite_positions",
    "satellites_from_nav",
    "SatellitePositions",
    "geodetic_to_ecef",
    "ecef_to_azel",
    "AzEl",
    "GPS_EPOCH",
]

#: GPS time origin.
GPS_EPOCH = np.datetime64("1980-01-06T00:00:00", "ns")
WEEK = 604800.0
#: WGS 84 ellipsoid.
WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
#: Earth rotation rate and gravitational constants (IS-GPS-200, Galileo OS SIS ICD, BeiDou ICD, GLONASS ICD).
OMEGA_E = {"G": 7.2921151467e-5, "J": 7.2921151467e-5, "E": 7.2921151467e-5, "C": 7.292115e-5, "R": 7.292115e-5}
MU = {"G": 3.986005e14, "J": 3.986005e14, "E": 3.986004418e14, "C": 3.986004418e14, "R": 3.9860044e14}
C_LIGHT = 299792458.0
#: BeiDou GEO satellites (PRN).
BDS_GEO = frozenset([1, 2, 3, 4, 5, 59, 60, 61, 62, 63])
#: Largest |t - toe| (seconds) an ephemeris is used for, per system.
#: Largest ECEF coordinate (m) of a satellite position: positions beyond it
#: (or non-finite), from corrupt ephemerides, are skipped. GEO orbits are at
#: 4.2e7 m.
MAX_ORBIT_RADIUS = 1e8

MAX_AGE = {"G": 7200.0 + 600, "J": 7200.0, "E": 10800.0, "C": 7200.0, "R": 1800.0 + 600}

_KEPLER = ("toc", "af0", "af1", "af2", "iode", "crs", "dn", "m0", "cuc", "e", "cus", "sqrta", "toe", "cic",
           "omega0", "cis", "i0", "crc", "omega", "omegadot", "idot", "x1", "week", "x2", "accuracy", "health")
_LINES = {"G": 8, "E": 8, "C": 8, "J": 8, "I": 8, "R": 4, "S": 4}


@dataclass(frozen=True)
class Ephemerides:
    """Broadcast ephemerides of a RINEX 3 navigation file.

    Attributes
    ----------
    version : float
        RINEX version.
    kepler : dict
        System letter (G, E, C, J) -> dict of (N,) arrays: ``prn``,
        ``toc_gps`` (GPST seconds since 1980-01-06 of the clock epoch),
        ``sqrta``, ``e``, ``i0``, ``omega0``, ``omega``, ``m0``, ``dn``,
        ``omegadot``, ``idot``, ``cuc``, ``cus``, ``crc``, ``crs``, ``cic``,
        ``cis``, ``toe`` (seconds of the system's week), ``week``,
        ``health``.
    glonass : dict
        (N,) arrays ``prn``, ``toe_gps`` (GPST seconds), ``pos`` (N, 3) m,
        ``vel`` (N, 3) m/s, ``acc`` (N, 3) m/s², ``health``, ``freq``,
        ``clock`` (-TauN, s) and ``gamma`` (GammaN): the satellite clock
        offset is ``clock + gamma (t - toe)``.
    leap_seconds : int
        GPST - UTC used for GLONASS (the header's LEAP SECONDS, else 18).
    skipped_systems : dict
        Records of systems without an orbit model here (SBAS, NavIC), by
        letter.
    """

    version: float
    kepler: dict[str, dict[str, np.ndarray]]
    glonass: dict[str, np.ndarray]
    leap_seconds: int
    skipped_systems: dict[str, int]

    @property
    def systems(self) -> list[str]:
        """Systems with at least one usable ephemeris."""
        out = [s for s, d in self.kepler.items() if d["prn"].size]
        return out + (["R"] if self.glonass["prn"].size else [])


def _f(s: str) -> float:
    s = s.strip().replace("D", "E").replace("d", "e")
    return float(s) if s else 0.0


def _gps_seconds(t: np.ndarray) -> np.ndarray:
    return (t.astype("datetime64[ns]") - GPS_EPOCH).astype(np.int64) / 1e9


def _epoch_seconds(y: int, mo: int, d: int, h: int, mi: int, s: float) -> float:
    t = np.datetime64(f"{y:04d}-{mo:02d}-{d:02d}T{h:02d}:{mi:02d}:00", "ns")
    return float((t - GPS_EPOCH).astype(np.int64) / 1e9 + s)


def read_rinex_nav(path: str | os.PathLike[str], *, leap_seconds: int | None = None) -> Ephemerides:
    """Read a RINEX 3 navigation file (mixed or single system).

    Parameters
    ----------
    path : str or os.PathLike
    leap_seconds : int, optional
        GPST - UTC for GLONASS epochs; default the header's LEAP SECONDS,
        else 18 (since 2017).

    Returns
    -------
    Ephemerides

    Raises
    ------
    InvalidDtypeError
        ``path`` is not a str, bytes or os.PathLike (the rules of :func:`chromaseg.io.imread`).
    DecodeError
        Not a RINEX navigation file, a version other than 3.xx (RINEX 2 and
        4 are named in the message), or a malformed record.

    References
    ----------
    IGS, RINEX The Receiver Independent Exchange Format, versions 3.02 -
    3.05 (navigation message files, tables A6-A16).

    Examples
    --------
    A one-record file (GPS PRN 1 of the DLR/GSOC BRDM file of 2023-03-14,
    MIT-licensed test data of gnss_lib_py):

    >>> import os, tempfile
    >>> import numpy as np
    >>> from chromaseg.gnss import read_rinex_nav, satellite_positions
    >>> rec = '''     3.04           NAVIGATION DATA     M                   RINEX VERSION / TYPE
    ...                                                             END OF HEADER
    ... G01 2023 03 14 00 00 00 2.030883915722e-04-3.865352482535e-12 0.000000000000e+00
    ...      1.200000000000e+01-7.940625000000e+01 3.783729036073e-09 2.407791404577e+00
    ...     -4.297122359276e-06 1.251155254431e-02 6.118789315224e-06 5.153655818939e+03
    ...      1.728000000000e+05-5.587935447693e-09-2.637111594763e+00-1.918524503708e-07
    ...      9.897955881821e-01 2.768750000000e+02 9.405539660537e-01-7.681391389355e-09
    ...     -1.153619481453e-10 1.000000000000e+00 2.253000000000e+03 0.000000000000e+00
    ...      2.000000000000e+00 0.000000000000e+00 4.656612873077e-09 1.200000000000e+01
    ...      1.656180000000e+05 4.000000000000e+00
    ... '''
    >>> path = os.path.join(tempfile.mkdtemp(), "brdm.rnx")
    >>> with open(path, "w") as f:
    ...     _ = f.write(rec)
    >>> nav = read_rinex_nav(path)
    >>> nav.systems, nav.kepler["G"]["prn"].tolist()
    (['G'], [1])
    >>> pos = satellite_positions(nav, "2023-03-14T00:30:00")
    >>> r = float(np.linalg.norm(pos.xyz[0])) / 1e3     # km: a (1 - e) < r < a (1 + e)
    >>> pos.system.tolist(), 26228 < r < 26893
    (['G'], True)

    Its satellite seen from Tokyo (:func:`satellites_from_nav`):

    >>> from chromaseg.gnss import satellites_from_nav
    >>> s = satellites_from_nav(nav, (35.667387, 139.791677, 2.0), np.datetime64("2023-03-14T00:30:00"))
    >>> s.ids.tolist(), s.elevation.round(1).tolist(), s.azimuth.round(1).tolist()   # below the horizon
    (['G01'], [-35.5], [258.7])
    """
    lines, version = read_rinex3(path, "navigation")
    ftype = lines[0][20:21]
    if ftype != "N":
        raise DecodeError(f"path: {str(path)!r} is a RINEX {ftype!r} file, not a navigation (N) file")
    leap = 18
    i = 1
    while i < len(lines) and "END OF HEADER" not in lines[i]:
        if "LEAP SECONDS" in lines[i][60:]:
            try:
                leap = int(lines[i][:6])
            except ValueError:
                pass
        i += 1
    if i >= len(lines):
        raise DecodeError(f"path: {str(path)!r}: no END OF HEADER")
    if leap_seconds is not None:
        if isinstance(leap_seconds, bool) or not isinstance(leap_seconds, int) or not 0 <= leap_seconds <= 100:
            raise InvalidInputError(f"leap_seconds: expected an int in [0, 100], got {leap_seconds!r}")
        leap = leap_seconds
    glo_lines = 5 if version >= 3.05 else 4
    kep: dict[str, list[list[float]]] = {s: [] for s in "GECJ"}
    glo: list[list[float]] = []
    skipped: dict[str, int] = {}
    i += 1
    while i < len(lines):
        ln = lines[i]
        if not ln.strip():
            i += 1
            continue
        sys_ = ln[0]
        n = glo_lines if sys_ == "R" else _LINES.get(sys_, 0)
        if n == 0:
            raise DecodeError(f"path: {str(path)!r} line {i + 1}: unknown system {sys_!r} in a RINEX 3 record")
        rec = lines[i:i + n]
        if len(rec) < n:
            raise DecodeError(f"path: {str(path)!r} line {i + 1}: truncated {sys_} record")
        i += n
        if sys_ not in "GECJR":
            skipped[sys_] = skipped.get(sys_, 0) + 1
            continue
        try:
            prn = int(ln[1:3])
            y, mo, d, h, mi = (int(ln[k:k + w]) for k, w in ((4, 4), (9, 2), (12, 2), (15, 2), (18, 2)))
            sec = float(ln[21:23])
            if not 1678 < y < 2262:  # datetime64[ns]'s range (numpy wraps round silently beyond it)
                raise ValueError(f"year {y}")
            vals = [_f(ln[23 + 19 * k:42 + 19 * k]) for k in range(3)]
            for r in rec[1:]:
                vals.extend(_f(r[4 + 19 * k:23 + 19 * k]) for k in range(4))
            t = _epoch_seconds(y, mo, d, h, mi, sec)
        except ValueError:
            raise DecodeError(f"path: {str(path)!r} line {i - n + 1}: malformed {sys_} record") from None
        if not all(math.isfinite(v) for v in vals):
            raise DecodeError(f"path: {str(path)!r} line {i - n + 1}: non-finite value in a {sys_} record")
        if sys_ == "R":
            glo.append([prn, t + leap] + vals)
        else:
            if sys_ == "C":
                t += 14.0  # BDT label -> GPST
            kep[sys_].append([prn, t] + vals)
    kepler: dict[str, dict[str, np.ndarray]] = {}
    for s, rows in kep.items():
        a = np.array(rows, np.float64).reshape(-1, 2 + 3 + 4 * 7)
        names = ("prn", "toc_gps", "af0", "af1", "af2", "iode", "crs", "dn", "m0", "cuc", "e", "cus", "sqrta",
                 "toe", "cic", "omega0", "cis", "i0", "crc", "omega", "omegadot", "idot", "x1", "week", "x2",
                 "accuracy", "health")
        cols: dict[str, np.ndarray] = {nm: a[:, j] for j, nm in enumerate(names)}
        cols["prn"] = cols["prn"].astype(np.int64)
        ok = (cols["sqrta"] > 1000) & (cols["e"] >= 0) & (cols["e"] < 1)
        kepler[s] = {nm: col[ok] for nm, col in cols.items()}
    g = np.array(glo, np.float64).reshape(-1, 2 + 3 + 4 * (glo_lines - 1))
    glonass = {"prn": g[:, 0].astype(np.int64), "toe_gps": g[:, 1],
               "pos": g[:, [5, 9, 13]] * 1e3, "vel": g[:, [6, 10, 14]] * 1e3, "acc": g[:, [7, 11, 15]] * 1e3,
               "health": g[:, 8], "freq": g[:, 12], "clock": g[:, 2], "gamma": g[:, 3]}
    return Ephemerides(version, kepler, glonass, leap, skipped)


def _kepler_xyz(eph: dict[str, np.ndarray], sys_: str, t_gps: np.ndarray) -> np.ndarray:
    """ECEF (N, 3) of Kepler ephemerides (one row per t) at GPST seconds t."""
    mu, we = MU[sys_], OMEGA_E[sys_]
    t_sys = t_gps - 14.0 if sys_ == "C" else t_gps
    tk = t_sys % WEEK - eph["toe"]
    tk = (tk + WEEK / 2) % WEEK - WEEK / 2
    a = eph["sqrta"] ** 2
    n = np.sqrt(mu / a**3) + eph["dn"]
    m = eph["m0"] + n * tk
    e = eph["e"]
    ea = m.copy()
    for _ in range(30):
        ea = ea - (ea - e * np.sin(ea) - m) / (1 - e * np.cos(ea))
    nu = np.arctan2(np.sqrt(1 - e * e) * np.sin(ea), np.cos(ea) - e)
    phi = nu + eph["omega"]
    s2, c2 = np.sin(2 * phi), np.cos(2 * phi)
    u = phi + eph["cus"] * s2 + eph["cuc"] * c2
    r = a * (1 - e * np.cos(ea)) + eph["crs"] * s2 + eph["crc"] * c2
    inc = eph["i0"] + eph["cis"] * s2 + eph["cic"] * c2 + eph["idot"] * tk
    xp, yp = r * np.cos(u), r * np.sin(u)
    geo = np.isin(eph["prn"], list(BDS_GEO)) if sys_ == "C" else np.zeros(tk.shape, bool)
    om = np.where(geo, eph["omega0"] + eph["omegadot"] * tk - we * eph["toe"],
                  eph["omega0"] + (eph["omegadot"] - we) * tk - we * eph["toe"])
    x = xp * np.cos(om) - yp * np.cos(inc) * np.sin(om)
    y = xp * np.sin(om) + yp * np.cos(inc) * np.cos(om)
    z = yp * np.sin(inc)
    if geo.any():
        # BeiDou GEO: rotate the inertial-like frame by -5 deg about X, then by we tk about Z (BDS ICD 5.2.4.12)
        f = math.radians(-5.0)
        cf, sf = math.cos(f), math.sin(f)
        yg = cf * y + sf * z
        zg = -sf * y + cf * z
        ang = we * tk
        ca, sa = np.cos(ang), np.sin(ang)
        xg = ca * x + sa * yg
        yg2 = -sa * x + ca * yg
        x, y, z = np.where(geo, xg, x), np.where(geo, yg2, y), np.where(geo, zg, z)
    return np.stack([x, y, z], axis=-1)


def _glonass_deriv(s: np.ndarray, acc: np.ndarray) -> np.ndarray:
    mu, ae, j2, we = 3.9860044e14, 6378136.0, 1.0826257e-3, 7.292115e-5
    p, v = s[:, :3], s[:, 3:]
    r2 = (p * p).sum(axis=1)
    r = np.sqrt(r2)
    c = -mu / (r2 * r)
    k = 1.5 * j2 * mu * ae * ae / (r2 * r2 * r)
    z2 = p[:, 2] ** 2 / r2
    ax = c * p[:, 0] - k * p[:, 0] * (1 - 5 * z2) + we * we * p[:, 0] + 2 * we * v[:, 1] + acc[:, 0]
    ay = c * p[:, 1] - k * p[:, 1] * (1 - 5 * z2) + we * we * p[:, 1] - 2 * we * v[:, 0] + acc[:, 1]
    az = c * p[:, 2] - k * p[:, 2] * (3 - 5 * z2) + acc[:, 2]
    return np.concatenate([v, np.stack([ax, ay, az], axis=1)], axis=1)


def _glonass_xyz(eph: dict[str, np.ndarray], t_gps: np.ndarray) -> np.ndarray:
    """PZ-90 ECEF of GLONASS ephemerides by RK4 integration (GLONASS ICD A.3.1.2), steps <= 60 s."""
    dt = t_gps - eph["toe_gps"]
    s = np.concatenate([eph["pos"], eph["vel"]], axis=1)
    acc = eph["acc"]
    nstep = int(np.ceil(np.abs(dt).max() / 60.0)) if dt.size else 0
    if nstep:
        h = (dt / nstep)[:, None]
        for _ in range(nstep):
            k1 = _glonass_deriv(s, acc)
            k2 = _glonass_deriv(s + h / 2 * k1, acc)
            k3 = _glonass_deriv(s + h / 2 * k2, acc)
            k4 = _glonass_deriv(s + h * k3, acc)
            s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s[:, :3]


def _select(toes: np.ndarray, prns: np.ndarray, health: np.ndarray, t: float, max_age: float,
            healthy_only: bool) -> np.ndarray:
    """Index of the ephemeris nearest t per PRN (within max_age), as an index array."""
    age = np.abs(toes - t)
    ok = age <= max_age
    if healthy_only:
        ok &= health == 0
    idx = np.flatnonzero(ok)
    if not idx.size:
        return idx
    order = idx[np.lexsort((age[idx], prns[idx]))]
    first = np.ones(order.size, bool)
    first[1:] = prns[order][1:] != prns[order][:-1]
    return order[first]


def _toe_gps(d: dict[str, np.ndarray], sys_: str) -> np.ndarray:
    week = d["week"] + (1356 if sys_ == "C" else 0)
    return week * WEEK + d["toe"] + (14.0 if sys_ == "C" else 0.0)


@dataclass(frozen=True)
class SatellitePositions:
    """ECEF positions of satellites at one epoch.

    Attributes
    ----------
    system : (N,) str
    prn : (N,) int
    xyz : (N, 3) float64
        Metres, ECEF (WGS 84; GLONASS in PZ-90.11, within centimetres).
    """

    system: np.ndarray
    prn: np.ndarray
    xyz: np.ndarray

    def __len__(self) -> int:
        return len(self.prn)


def satellite_positions(nav: Ephemerides, time: Any, *, systems: str = "GRECJ", healthy_only: bool = True,
                        max_age: dict[str, float] | None = None) -> SatellitePositions:
    """ECEF positions of every satellite with a valid ephemeris at a GPST epoch.

    Parameters
    ----------
    nav : Ephemerides
    time : datetime64 or str
        GPST epoch.
    systems : str
        System letters to compute.
    healthy_only : bool
        Skip ephemerides whose health field is not 0.
    max_age : dict, optional
        Per system, the largest ``|t - toe|`` in seconds, in [0, 86400]
        (a day; default :data:`MAX_AGE`); it bounds GLONASS's integration
        to 1440 steps of 60 s.

    Returns
    -------
    SatellitePositions
        Satellites whose orbit evaluates to a non-finite position or to
        a coordinate beyond :data:`MAX_ORBIT_RADIUS` (a corrupt record) are
        left out: every position is finite.

    Raises
    ------
    InvalidInputError
        ``nav`` not an :class:`Ephemerides`, bad time, unknown system
        letter, bad ``max_age``.

    Notes
    -----
    Kepler orbits per IS-GPS-200 table 20-IV (``A = sqrtA^2``,
    ``n = sqrt(mu / A^3) + dn``, ``M = M0 + n tk``, ``E - e sin E = M``,
    argument of latitude, radius and inclination corrected by the harmonic
    terms, ``Omega = Omega0 + (Omegadot - we) tk - we toe``); Galileo and
    QZSS are identical with their constants; BeiDou in BDT with the GEO
    satellites' extra -5 deg rotation; GLONASS by Runge-Kutta integration
    of the PZ-90 equations of motion with J2 and the broadcast luni-solar
    accelerations.
    """
    instance_param("nav", nav, Ephemerides, allow_none=False)
    ta = times_arg("time", time)
    if ta.size != 1:
        raise InvalidInputError(f"time: expected one epoch, got shape {ta.shape}")
    t64 = ta.ravel()[0]
    t = float(_gps_seconds(np.asarray(t64)))
    if not isinstance(systems, str):
        raise InvalidInputError(f"systems: expected a str of system letters such as 'GRECJ', got "
                                f"{type(systems).__name__}")
    if len(systems) > 64:
        raise InvalidInputError(f"systems: expected at most 64 letters, got {len(systems)}")
    healthy_only = flag("healthy_only", healthy_only)
    ages = dict(MAX_AGE)
    if max_age is not None:
        if not isinstance(max_age, dict):
            raise InvalidInputError(f"max_age: expected a dict of seconds per system letter, got "
                                    f"{type(max_age).__name__}")
        for k, v in max_age.items():
            if k not in ages:
                raise InvalidInputError(f"max_age: unknown system {k!r}; expected letters among {''.join(ages)}")
            ages[k] = real(f"max_age[{k!r}]", v, 0.0, 86400.0)
    out_s, out_p, out_x = [], [], []
    for s in systems:
        if s not in nav.kepler and s not in "RSI":
            raise InvalidInputError(f"systems: unknown system {s!r}; expected letters among GRECJ")
    for s in dict.fromkeys(systems):  # each system once
        with np.errstate(all="ignore"):  # corrupt ephemerides overflow; dropped below
            if s in nav.kepler:
                d = nav.kepler[s]
                sel = _select(_toe_gps(d, s), d["prn"], d["health"], t, ages[s], healthy_only)
                if sel.size:
                    xyz = _kepler_xyz({k: v[sel] for k, v in d.items()}, s, np.full(sel.size, t))
                    out_s += [s] * sel.size
                    out_p.append(d["prn"][sel])
                    out_x.append(xyz)
            elif s == "R":
                g = nav.glonass
                sel = _select(g["toe_gps"], g["prn"], g["health"], t, ages["R"], healthy_only)
                if sel.size:
                    out_s += ["R"] * sel.size
                    out_p.append(g["prn"][sel])
                    out_x.append(_glonass_xyz({k: v[sel] for k, v in g.items()}, np.full(sel.size, t)))
    if not out_p:
        return SatellitePositions(np.zeros(0, "U1"), np.zeros(0, np.int64), np.zeros((0, 3)))
    xyz_all = np.concatenate(out_x)
    with np.errstate(all="ignore"):
        # an orbit evaluating to a non-finite or implausible position (a corrupt record) is skipped
        good = np.isfinite(xyz_all).all(axis=1) & (np.abs(xyz_all).max(axis=1, initial=0.0) < MAX_ORBIT_RADIUS)
    return SatellitePositions(np.array(out_s, "U1")[good], np.concatenate(out_p)[good], xyz_all[good])


def geodetic_to_ecef(latitude: Any, longitude: Any, height: Any) -> np.ndarray:
    """WGS 84 geodetic coordinates (degrees, metres) to ECEF metres, shape (..., 3).

    ``N = a / sqrt(1 - e2 sin^2 lat)``, ``X = (N + h) cos lat cos lon``,
    ``Y = (N + h) cos lat sin lon``, ``Z = (N (1 - e2) + h) sin lat``.

    Parameters
    ----------
    latitude, longitude, height : array_like
        Degrees (latitude in [-90, 90]) and metres (|height| <= 1e8); real,
        finite, broadcastable together.

    Returns
    -------
    (..., 3) float64 ndarray

    Raises
    ------
    InvalidDtypeError, InvalidInputError
        Non-real or non-finite values, out-of-range latitude or height,
        shapes that do not broadcast.

    Examples
    --------
    >>> from chromaseg.gnss.orbits import geodetic_to_ecef
    >>> geodetic_to_ecef(0.0, 0.0, 0.0).tolist()
    [6378137.0, 0.0, 0.0]
    """
    la_, lo_, h_ = angles("latitude", latitude), angles("longitude", longitude), angles("height", height)
    try:
        lat, lon, h = np.broadcast_arrays(la_, lo_, h_)
    except ValueError:
        raise InvalidInputError(f"latitude, longitude, height: shapes {la_.shape}, {lo_.shape}, {h_.shape} do not "
                                "broadcast together") from None
    if (np.abs(lat) > 90).any():
        raise InvalidInputError("latitude: expected degrees in [-90, 90]")
    if (np.abs(h) > 1e8).any():
        raise InvalidInputError("height: expected metres in [-1e8, 1e8]")
    la, lo = np.radians(lat), np.radians(lon)
    e2 = WGS84_F * (2 - WGS84_F)
    n = WGS84_A / np.sqrt(1 - e2 * np.sin(la) ** 2)
    return np.stack([(n + h) * np.cos(la) * np.cos(lo), (n + h) * np.cos(la) * np.sin(lo),
                     (n * (1 - e2) + h) * np.sin(la)], axis=-1)


def _ecef_to_geodetic(xyz: np.ndarray) -> tuple[float, float]:
    x, y, z = (float(v) for v in xyz)
    e2 = WGS84_F * (2 - WGS84_F)
    lon = math.atan2(y, x)
    p = math.hypot(x, y)
    lat = math.atan2(z, p * (1 - e2))
    for _ in range(10):
        n = WGS84_A / math.sqrt(1 - e2 * math.sin(lat) ** 2)
        h = p / math.cos(lat) - n if abs(lat) < 1.5 else z / math.sin(lat) - n * (1 - e2)
        lat = math.atan2(z, p * (1 - e2 * n / (n + h)))
    return lat, lon


@dataclass(frozen=True)
class AzEl:
    """Azimuth and elevation, degrees (azimuth in [0, 360) clockwise from north)."""

    azimuth: np.ndarray
    elevation: np.ndarray


def ecef_to_azel(satellite: Any, receiver: Any) -> AzEl:
    """Azimuth and elevation of ECEF satellite positions seen from an ECEF receiver.

    The line of sight ``d = sat - rx`` in the receiver's local frame
    ``e = (-sin lon, cos lon, 0)``, ``n = (-sin lat cos lon,
    -sin lat sin lon, cos lat)``, ``u = (cos lat cos lon, cos lat sin lon,
    sin lat)`` (geodetic latitude): ``az = atan2(d.e, d.n)``,
    ``el = asin(d.u / |d|)``.

    Parameters
    ----------
    satellite : (N, 3) or (3,) array_like
        Metres.
    receiver : (3,) array_like
        Metres, 100 km <= |receiver| <= 1e8 m (not the Earth's centre).

    Returns
    -------
    AzEl

    Raises
    ------
    InvalidDtypeError, InvalidInputError
        Non-real or non-finite values, other shapes, a receiver off the
        Earth, a satellite at the receiver.

    Examples
    --------
    >>> from chromaseg.gnss.orbits import ecef_to_azel, geodetic_to_ecef
    >>> rx = geodetic_to_ecef(0.0, 0.0, 0.0)
    >>> r = ecef_to_azel([[7e6, 0.0, 0.0], [6378137.0, 1e5, 0.0]], rx)
    >>> r.azimuth.round(6).tolist(), r.elevation.round(6).tolist()
    ([0.0, 90.0], [90.0, 0.0])
    """
    s = angles("satellite", satellite)
    if s.shape == (3,):
        s = s.reshape(1, 3)
    if s.ndim != 2 or s.shape[1] != 3:
        raise InvalidInputError(f"satellite: expected ECEF positions of shape (N, 3) or (3,), got shape {s.shape}")
    r = angles("receiver", receiver)
    if r.shape != (3,):
        raise InvalidInputError(f"receiver: expected one ECEF position of shape (3,), got shape {r.shape}")
    if not 1e5 <= np.linalg.norm(r) <= 1e8:
        raise InvalidInputError("receiver: expected an ECEF position on the Earth (100 km <= |r| <= 1e8 m), got "
                                f"{r.tolist()}")
    if s.size and np.abs(s).max() > 1e12:
        raise InvalidInputError("satellite: expected ECEF metres within +-1e12 (beyond the solar system's "
                                "inner planets)")
    lat, lon = _ecef_to_geodetic(r)
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    d = s - r
    e = -so * d[:, 0] + co * d[:, 1]
    n = -sl * co * d[:, 0] - sl * so * d[:, 1] + cl * d[:, 2]
    u = cl * co * d[:, 0] + cl * so * d[:, 1] + sl * d[:, 2]
    rng = np.sqrt(e * e + n * n + u * u)
    if (rng <= 0).any():
        raise InvalidInputError("satellite: a position equals the receiver's")
    az = np.degrees(np.arctan2(e, n)) % 360.0
    el = np.degrees(np.arcsin(np.clip(u / rng, -1.0, 1.0)))
    return AzEl(np.where(az >= 360.0, 0.0, az), el)


def satellites_from_nav(nav: Ephemerides, position: Any, times: Any, *, systems: str = "GRECJ",
                        min_elevation: float = -90.0, healthy_only: bool = True) -> Satellites:
    """The satellites of a navigation file seen from a receiver at GPST epochs.

    Each satellite is placed at its transmission time ``t - tau`` (``tau``
    the mean light time ``|sat - rx| / c`` of the epoch's satellites; the
    spread of tau, < 70 ms with GEO / IGSO satellites, moves a satellite by
    < 300 m, under 0.001 deg seen from the ground)
    and rotated by the Earth's turn ``we tau_i`` during its own light time
    (Sagnac), then :func:`ecef_to_azel`.

    Parameters
    ----------
    nav : Ephemerides
    position : (3,) array_like
        Receiver latitude, longitude (degrees) and ellipsoidal height (m).
    times : datetime64 array_like
        GPST epochs (scalar or 1-D; at most 100 000).
    systems : str
        System letters.
    min_elevation : float
        Rows below this elevation are dropped.
    healthy_only : bool
        Skip ephemerides flagged unhealthy.

    Returns
    -------
    Satellites
        ``cn0`` 0, not measured (join observations with
        :func:`chromaseg.gnss.with_cn0`).

    Raises
    ------
    InvalidInputError
        Bad position, times or elevation.

    Examples
    --------
    See :func:`read_rinex_nav`.
    """
    instance_param("nav", nav, Ephemerides, allow_none=False)
    p = angles("position", position).ravel()
    if p.size != 3:
        raise InvalidInputError(f"position: expected (latitude, longitude, height), got {p.size} values")
    rx = geodetic_to_ecef(p[0], p[1], p[2])
    mel = real("min_elevation", min_elevation, -90.0, 90.0)
    healthy_only = flag("healthy_only", healthy_only)
    ts = np.atleast_1d(times_arg("times", times)).ravel()
    if ts.size > 100_000:
        raise InvalidInputError(f"times: expected at most 100000 valid epochs, got {ts.size}")
    parts = []
    for t in ts:
        sp = satellite_positions(nav, t, systems=systems, healthy_only=healthy_only)
        s, prn, xyz = sp.system, sp.prn, sp.xyz
        if not prn.size:
            continue
        tau = np.linalg.norm(xyz - rx, axis=1) / C_LIGHT
        sp2 = satellite_positions(nav, t - (tau.mean() * 1e9).astype("timedelta64[ns]"), systems=systems,
                                  healthy_only=healthy_only)
        s2, prn2, xyz2 = sp2.system, sp2.prn, sp2.xyz
        if prn2.size == prn.size and (prn2 == prn).all() and (s2 == s).all():
            xyz = xyz2
        we = np.array([OMEGA_E.get(v, 7.2921151467e-5) for v in s]) * tau
        x = np.cos(we) * xyz[:, 0] + np.sin(we) * xyz[:, 1]
        y = -np.sin(we) * xyz[:, 0] + np.cos(we) * xyz[:, 1]
        ae = ecef_to_azel(np.stack([x, y, xyz[:, 2]], axis=1), rx)
        keep = ae.elevation >= mel
        parts.append(Satellites(np.full(int(keep.sum()), t), s[keep], prn[keep], ae.azimuth[keep],
                                ae.elevation[keep], np.zeros(int(keep.sum())),
                                np.full(int(keep.sum()), "", "U3")))
    return Satellites.concat(parts)
