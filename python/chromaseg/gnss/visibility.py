"""Line of sight from a sky mask: LOS / NLOS verdicts, skyline, sky-view factor.

The mask is read through the camera's *polar grid*: rays at ``bins``
azimuths (``360 / bins`` degrees apart), sampled every ``step`` degrees of
elevation from the edge of the field of view to the zenith, each sample
being the mask pixel nearest to that direction. The sample indices and
their unit vectors are computed once per camera and cached on it, so that
a frame costs one gather of the mask and a few vector operations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import as_array, choice_param, instance_param, mask_array, real_array
from ..errors import InvalidInputError
from ._common import MAX_OFFSET, angles, integer, nearest_time, real, times
from .camera import FisheyeCamera
from .satellites import Satellites

__all__ = [
    "LOS",
    "NLOS",
    "OUTSIDE",
    "Visibility",
    "Skyline",
    "TimeMatch",
    "classify_satellites",
    "skyline",
    "sky_view_factor",
    "match_times",
    "format_skyline",
]

LOS, NLOS, OUTSIDE = "LOS", "NLOS", "outside"


def _mask(sky_mask: Any, camera: FisheyeCamera) -> np.ndarray:
    instance_param("camera", camera, FisheyeCamera, allow_none=False)
    m = mask_array(sky_mask, camera.shape, "sky_mask") if sky_mask is not None else None
    if m is None:
        raise InvalidInputError(f"sky_mask: expected a bool mask of shape {camera.shape}, got None")
    return m


@dataclass(frozen=True)
class _Grid:
    bins: int
    step: float
    az: np.ndarray        # (J,)
    el: np.ndarray        # (K,) increasing
    index: np.ndarray     # (J, K) flat pixel index (0 where not valid)
    valid: np.ndarray     # (J, K)
    edge_el: np.ndarray   # (J * K, 3) midpoint below each sample (the first row: half a step under the edge)
    edge_az: np.ndarray   # (J * K, 3) midpoint between column j and j + 1
    weight_cos: np.ndarray
    weight_solid: np.ndarray
    norm_cos: float
    norm_solid: float


def _unit(az: np.ndarray, el: np.ndarray) -> np.ndarray:
    a, e = np.radians(az), np.radians(el)
    return np.stack([np.cos(e) * np.sin(a), np.cos(e) * np.cos(a), np.sin(e)], axis=-1)


def _grid(camera: FisheyeCamera, bins: int, step: float) -> _Grid:
    key = f"grid:{bins}:{step!r}"
    g = camera._cache.get(key)
    if g is not None:
        return g  # type: ignore[no-any-return]
    el_min = max(-90.0, 90.0 - camera.fov / 2.0 - abs(camera.pitch) - abs(camera.roll))
    k = int(math.ceil((90.0 - el_min) / step))
    el = 90.0 - step / 2.0 - step * np.arange(k)[::-1]
    az = np.arange(bins) * (360.0 / bins)
    aa, ee = np.meshgrid(az, el, indexing="ij")
    p = camera.project(aa, ee)
    # clipped before the cast: a far-off pixel (outside, not valid) never overflows int64
    xi = np.floor(np.clip(p.x, -1.0, camera.width) + 0.5).astype(np.int64)
    yi = np.floor(np.clip(p.y, -1.0, camera.height) + 0.5).astype(np.int64)
    valid = p.inside
    index = np.where(valid, yi * camera.width + np.clip(xi, 0, camera.width - 1), 0).astype(np.intp)
    edge_el = np.ascontiguousarray(_unit(aa, ee - step / 2.0).reshape(-1, 3))
    edge_az = np.ascontiguousarray(_unit(aa + 180.0 / bins, ee).reshape(-1, 3))
    da, de = math.radians(360.0 / bins), math.radians(step)
    up = ee > 0
    wc = np.where(up, np.sin(np.radians(ee)) * np.cos(np.radians(ee)), 0.0) * da * de
    ws = np.where(up, np.cos(np.radians(ee)), 0.0) * da * de
    g = _Grid(bins, step, az, el, index, valid, edge_el, edge_az, wc * valid, ws * valid, float(wc.sum()),
              float(ws.sum()))
    camera._cache[key] = g
    return g


#: Largest polar grid (rays x elevation samples over 180 degrees) accepted.
MAX_GRID = 4_000_000
#: Grid samples always accepted, whatever the image size: the default grid
#: (360 rays x 360 samples of 0.5 degree) and twice finer in elevation.
MIN_GRID = 360 * 720


def _params(bins: Any, step: Any, camera: FisheyeCamera) -> tuple[int, float]:
    """Grid parameters, bounded so that the grid's size follows the image's:
    at most ``max(MIN_GRID, min(MAX_GRID, 4 H W))`` samples (a grid finer
    than the pixels reads the same pixels again)."""
    b, st = integer("bins", bins, 4, 7200), real("step", step, 0.01, 5.0)
    limit = max(MIN_GRID, min(MAX_GRID, 4 * camera.width * camera.height))
    n = b * math.ceil(180.0 / st)
    if n > limit:
        raise InvalidInputError(f"bins, step: {b} rays of {math.ceil(180.0 / st)} samples ({n}) exceed the "
                                f"{limit} grid samples accepted for a {camera.width}x{camera.height} image "
                                f"(max({MIN_GRID}, min({MAX_GRID}, 4 x pixels))); use fewer bins or a larger step")
    return b, st


@dataclass(frozen=True)
class Visibility:
    """Per-satellite verdicts of :func:`classify_satellites`.

    Attributes
    ----------
    verdict : (N,) str
        ``"LOS"`` (the satellite's pixel is sky), ``"NLOS"`` (not sky) or
        ``"outside"`` (beyond the field of view or the image).
    margin : (N,) float64
        Angle in degrees, in [0, 180], from the satellite to the nearest
        boundary of the observed sky on the polar grid (between sky and not
        sky, or the edge of what the camera sees: the field of view or the
        image); for ``"outside"`` satellites, how far they are from entering
        the view. 180 when the grid has no boundary (nothing observed).
        Always finite. The grid's resolution (``step``, ``360 / bins``)
        bounds its accuracy.
    x, y : (N,) float64
        The satellites' pixels.
    """

    verdict: np.ndarray
    margin: np.ndarray
    x: np.ndarray
    y: np.ndarray

    def __post_init__(self) -> None:
        v = as_array(self.verdict, "verdict")
        if v.ndim != 1 or (v.size and not np.isin(v, [LOS, NLOS, OUTSIDE]).all()):
            raise InvalidInputError(f"verdict: expected a 1-D array of {LOS!r}, {NLOS!r} or {OUTSIDE!r}")
        object.__setattr__(self, "verdict", v.astype("U7"))
        for name in ("margin", "x", "y"):
            a = real_array(getattr(self, name), name, ndim=1)
            if a.size != v.size:
                raise InvalidInputError(f"{name}: expected {v.size} values (one per verdict), got {a.size}")
            object.__setattr__(self, name, a)

    def __len__(self) -> int:
        return len(self.verdict)

    @property
    def los(self) -> np.ndarray:
        return self.verdict == LOS

    @property
    def nlos(self) -> np.ndarray:
        return self.verdict == NLOS


def classify_satellites(sky_mask: Any, camera: FisheyeCamera, satellites: Satellites | Any, *,
                        bins: int = 360, step: float = 0.5) -> Visibility:
    """Decide line of sight for each satellite from a sky mask.

    The satellite's direction is projected with ``camera``; its verdict is
    the mask value at the nearest pixel. Its margin is
    ``min_b arccos(s . b)`` over the boundary directions ``b`` of the
    polar grid (midpoints between adjacent samples of different class,
    the field-of-view edge included).

    Parameters
    ----------
    sky_mask : (H, W) array_like of bool
        True = sky; the camera's image size.
    camera : FisheyeCamera
    satellites : Satellites or (N, 2) array_like
        The table (its azimuth, elevation) or (azimuth, elevation) pairs in
        degrees.
    bins : int
        Polar grid: azimuth rays, in [4, 7200].
    step : float
        Polar grid: elevation step in degrees, in [0.01, 5]. The grid
        (``bins * ceil(180 / step)`` samples) may hold at most
        ``max(259200, min(4e6, 4 H W))`` samples: its memory follows the
        image's size, never the parameters alone.

    Returns
    -------
    Visibility

    Raises
    ------
    InvalidInputError
        The mask's shape is not the camera's, ``camera`` is not a
        :class:`FisheyeCamera`, bad grid parameters, satellites not a
        table nor (N, 2) pairs.
    InvalidDtypeError
        A mask neither bool nor integer; non-real angles.

    Notes
    -----
    With ``s`` the satellite's unit vector and ``B`` the grid's boundary
    midpoints, ``margin = degrees(arccos(max_b s . b))`` for every
    satellite, "outside" ones included (their distance to the edge of the
    view).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.gnss import RadialCamera, classify_satellites
    >>> cam = RadialCamera.from_lens_circle(50.0, 50.0, 45.0, width=101, height=101)
    >>> yy, xx = np.mgrid[0:101, 0:101]
    >>> sky = (xx - 50) ** 2 + (yy - 50) ** 2 <= 30 ** 2   # sky above el ~ 29-31 deg (1 px = 2 deg)
    >>> v = classify_satellites(sky, cam, [[0.0, 60.0], [90.0, 10.0], [0.0, -10.0]])
    >>> v.verdict.tolist(), np.round(v.margin).tolist()   # the third: 10 deg below the view's edge (horizon)
    (['LOS', 'NLOS', 'outside'], [29.0, 10.0, 10.0])
    """
    m = _mask(sky_mask, camera)
    b, st = _params(bins, step, camera)
    if isinstance(satellites, Satellites):
        az, el = satellites.azimuth, satellites.elevation
    else:
        a = angles("satellites", satellites)
        if a.ndim != 2 or a.shape[1] != 2:
            raise InvalidInputError(f"satellites: expected a Satellites table or (N, 2) azimuth, elevation pairs, "
                                    f"got shape {a.shape}")
        az, el = a[:, 0], a[:, 1]
    p = camera.project(az, el)
    xi = np.floor(np.clip(p.x, 0.0, camera.width - 1) + 0.5).astype(np.int64)
    yi = np.floor(np.clip(p.y, 0.0, camera.height - 1) + 0.5).astype(np.int64)
    sky = m[yi, xi]
    verdict = np.where(~p.inside, OUTSIDE, np.where(sky, LOS, NLOS))
    g = _grid(camera, b, st)
    samp = m.ravel().take(g.index)
    cls = np.where(g.valid, samp.astype(np.int8), np.int8(-1))
    diff_el = np.empty(cls.shape, bool)
    diff_el[:, 0] = cls[:, 0] != -1
    np.not_equal(cls[:, 1:], cls[:, :-1], out=diff_el[:, 1:])
    diff_az = np.empty(cls.shape, bool)
    np.not_equal(cls[:-1], cls[1:], out=diff_az[:-1])
    np.not_equal(cls[-1], cls[0], out=diff_az[-1])
    bnd = np.concatenate([g.edge_el.take(np.flatnonzero(diff_el), axis=0),
                          g.edge_az.take(np.flatnonzero(diff_az), axis=0)])
    margin = np.full(az.shape, 180.0)
    if bnd.shape[0] and az.size:
        s = _unit(az, el)
        best = np.full(az.shape, -1.0)
        # blocks of satellites x boundaries bounded to ~4M dot products
        chunk = max(1, 4_000_000 // bnd.shape[0])
        for i in range(0, az.size, chunk):
            best[i:i + chunk] = (s[i:i + chunk] @ bnd.T).max(axis=1)
        margin = np.degrees(np.arccos(np.clip(best, -1.0, 1.0)))
    return Visibility(verdict, margin, p.x, p.y)


@dataclass(frozen=True)
class Skyline:
    """Elevation mask per azimuth.

    Attributes
    ----------
    azimuth : (bins,) float64
        Degrees, ``j * 360 / bins``.
    elevation : (bins,) float64
        Degrees: above it, the ray is sky up to the zenith. It is the
        elevation half a step above the highest non-sky sample; where the
        whole observed ray is sky, the lowest observed elevation minus half a
        step (the field of view's edge); 90 where the ray sees nothing.
    """

    azimuth: np.ndarray
    elevation: np.ndarray

    def __post_init__(self) -> None:
        az, el = real_array(self.azimuth, "azimuth"), real_array(self.elevation, "elevation")
        if az.ndim != 1 or az.shape != el.shape or az.size == 0:
            raise InvalidInputError(f"azimuth, elevation: expected two non-empty 1-D arrays of one length, got "
                                    f"shapes {az.shape} and {el.shape}")
        object.__setattr__(self, "azimuth", az)
        object.__setattr__(self, "elevation", el)


def skyline(sky_mask: Any, camera: FisheyeCamera, *, bins: int = 360, step: float = 0.5) -> Skyline:
    """The elevation mask of a sky mask: the obstacle height per azimuth.

    Parameters
    ----------
    sky_mask : (H, W) array_like of bool
    camera : FisheyeCamera
    bins : int
        Number of azimuths, in [4, 7200] (360: one per degree, the layout
        of :func:`format_skyline`).
    step : float
        Elevation sampling step in degrees, in [0.01, 5]; the grid size is
        bounded as in :func:`classify_satellites`.

    Returns
    -------
    Skyline

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        As :func:`classify_satellites`.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.gnss import RadialCamera, skyline
    >>> cam = RadialCamera.from_lens_circle(50.0, 50.0, 45.0, width=101, height=101)
    >>> yy, xx = np.mgrid[0:101, 0:101]
    >>> s = skyline((xx - 50) ** 2 + (yy - 50) ** 2 <= 30 ** 2, cam, bins=4)
    >>> s.azimuth.tolist(), np.round(s.elevation).tolist()
    ([0.0, 90.0, 180.0, 270.0], [29.0, 29.0, 29.0, 29.0])
    """
    m = _mask(sky_mask, camera)
    b, st = _params(bins, step, camera)
    g = _grid(camera, b, st)
    samp = m.ravel().take(g.index)
    blocked = g.valid & ~samp
    k = g.el.size
    # highest blocked sample per ray (rows run from low to high elevation)
    rev = blocked[:, ::-1]
    top = k - 1 - rev.argmax(axis=1)
    has = blocked.any(axis=1)
    anyv = g.valid.any(axis=1)
    lowest = g.valid.argmax(axis=1)
    el = np.where(has, g.el[top] + st / 2.0, np.where(anyv, g.el[lowest] - st / 2.0, 90.0))
    return Skyline(g.az.copy(), np.minimum(el, 90.0))


def sky_view_factor(sky_mask: Any, camera: FisheyeCamera, *, weighting: str = "cosine", step: float = 0.5,
                    bins: int = 360) -> float:
    """Fraction of the upper hemisphere that is sky.

    ``weighting="cosine"``: ``SVF = (1 / pi) sum sky sin(el) cos(el) dA``
    over the polar grid (the radiative sky-view factor of Steyn 1980, the
    one of hemispherical photographs); ``"solid_angle"``:
    ``sum sky cos(el) dA / (2 pi)``, with ``dA = d_az d_el``. Both are
    normalised by the same sum over the whole hemisphere on the grid;
    directions outside the field of view count as not sky.

    Parameters
    ----------
    sky_mask : (H, W) array_like of bool
    camera : FisheyeCamera
    weighting : {"cosine", "solid_angle"}
    step, bins : float, int
        The polar grid, as in :func:`classify_satellites`.

    Returns
    -------
    float
        In [0, 1]; 0 when the camera sees nothing of the upper hemisphere.

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        As :func:`classify_satellites`, or an unknown ``weighting``.

    References
    ----------
    Steyn, D. G. (1980). The calculation of view factors from fisheye-lens
    photographs. Atmosphere-Ocean 18(3), 254-258.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.gnss import RadialCamera, sky_view_factor
    >>> cam = RadialCamera.from_lens_circle(50.0, 50.0, 45.0, width=101, height=101)
    >>> round(sky_view_factor(np.ones((101, 101), bool), cam), 3)
    1.0
    """
    m = _mask(sky_mask, camera)
    b, st = _params(bins, step, camera)
    choice_param("weighting", weighting, ("cosine", "solid_angle"))
    g = _grid(camera, b, st)
    samp = m.ravel().take(g.index) & g.valid
    w, n = (g.weight_cos, g.norm_cos) if weighting == "cosine" else (g.weight_solid, g.norm_solid)
    if not n > 0.0:  # pragma: no cover - the grid always reaches the zenith
        return 0.0
    return float(min(1.0, (w * samp).sum() / n))


def format_skyline(sky: Skyline) -> str:
    """The skyline as text: a header line, then one ``azimuth elevation``
    line per azimuth (degrees, 0.01 precision) — with 360 bins the
    one-value-per-degree horizon mask that receivers and RTKLIB-style tools
    read.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.gnss.visibility import Skyline, format_skyline
    >>> print(format_skyline(Skyline(np.array([0.0, 180.0]), np.array([12.5, 3.0]))))
    # azimuth_deg elevation_deg
    0 12.50
    180 3.00

    Raises
    ------
    InvalidInputError
        ``sky`` is not a :class:`Skyline`.
    """
    instance_param("sky", sky, Skyline, allow_none=False)
    out = ["# azimuth_deg elevation_deg"]
    out += [f"{a:g} {e:.2f}" for a, e in zip(sky.azimuth.tolist(), sky.elevation.tolist())]
    return "\n".join(out)


@dataclass(frozen=True)
class TimeMatch:
    """Frame-to-epoch matches of :func:`match_times`.

    Attributes
    ----------
    index : (F,) int64
        Index of the nearest epoch, -1 when none is within ``max_offset``.
    offset : (F,) float64
        Frame time minus epoch time, seconds; 0 where ``index`` is -1 (test
        ``matched``, never the offset, for a match).
    """

    index: np.ndarray
    offset: np.ndarray

    @property
    def matched(self) -> np.ndarray:
        """(F,) bool: frames with an epoch within ``max_offset``."""
        return self.index >= 0


def match_times(frame_times: Any, epoch_times: Any, *, max_offset: float = 0.5) -> TimeMatch:
    """Match each frame to the nearest GNSS epoch within ``max_offset`` seconds.

    Parameters
    ----------
    frame_times, epoch_times : array_like
        datetime64 values (any unit, from 1678-01-01 to 2262-01-01, within
        datetime64[ns]'s range), ISO 8601 strings, or real numbers taken as nanoseconds
        since 1970 (the integer value of datetime64[ns]); any shape, read
        flattened. Both in the same time scale (NMEA is UTC, RINEX GPST:
        GPST = UTC + leap seconds).
    max_offset : float
        Seconds, in [0, 86400] (:data:`MAX_OFFSET`); compared with the
        offsets in whole nanoseconds (``max_offset`` rounded to the
        nearest ns), so ``0`` matches equal times only.

    Returns
    -------
    TimeMatch

    Raises
    ------
    InvalidInputError
        ``max_offset`` not a finite number in range; NaT, NaN or
        out-of-range times.
    InvalidDtypeError
        Times of another dtype.

    Notes
    -----
    With the epochs sorted, the nearest one to a frame time ``t`` is
    ``e[j - 1]`` or ``e[j]`` with ``j`` the insertion index of ``t``
    (``searchsorted``); ties go to the earlier epoch. Differences are
    exact integer nanoseconds (uint64 arithmetic, no overflow over the
    whole datetime64[ns] range).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.gnss import match_times
    >>> ep = np.array(["2021-10-15T04:44:00", "2021-10-15T04:44:01"], "datetime64[ms]")
    >>> fr = np.array(["2021-10-15T04:44:00.300", "2021-10-15T04:44:05"], "datetime64[ms]")
    >>> m = match_times(fr, ep, max_offset=0.5)
    >>> m.index.tolist(), m.offset.round(3).tolist(), m.matched.tolist()
    ([0, -1], [0.3, 0.0], [True, False])
    """
    mo = real("max_offset", max_offset, 0.0, MAX_OFFSET)
    f = times("frame_times", frame_times).ravel()
    e = times("epoch_times", epoch_times).ravel()
    idx = np.full(f.size, -1, np.int64)
    off = np.zeros(f.size)
    if e.size == 0 or f.size == 0:
        return TimeMatch(idx, off)
    order = np.argsort(e, kind="stable")
    pick, mag, sign = nearest_time(e[order].view(np.int64), f.view(np.int64))
    ok = mag <= np.uint64(round(mo * 1e9))
    idx[ok] = order[pick[ok]]
    off[ok] = sign[ok] * (mag[ok].astype(np.float64) / 1e9)
    return TimeMatch(idx, off)
