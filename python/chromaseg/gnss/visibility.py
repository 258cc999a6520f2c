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

from ..errors import InvalidDtypeError, InvalidInputError
from ._common import angles, integer, real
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
    if not isinstance(camera, FisheyeCamera):
        raise InvalidInputError(f"camera: expected a FisheyeCamera, got {type(camera).__name__}")
    m = np.asarray(sky_mask)
    if m.dtype != np.bool_:
        if m.dtype.kind not in "iu":
            raise InvalidDtypeError(f"sky_mask: expected a bool or integer mask, got dtype {m.dtype}")
        m = m != 0
    if m.shape != camera.shape:
        raise InvalidInputError(f"sky_mask: expected shape {camera.shape} (the camera's height, width), "
                                f"got {m.shape}")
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
    xi, yi = np.floor(p.x + 0.5).astype(np.int64), np.floor(p.y + 0.5).astype(np.int64)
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


def _params(bins: Any, step: Any) -> tuple[int, float]:
    b, st = integer("bins", bins, 4, 7200), real("step", step, 0.01, 5.0)
    if b * math.ceil(180.0 / st) > MAX_GRID:
        raise InvalidInputError(f"bins, step: {b} rays of {math.ceil(180.0 / st)} samples exceed the "
                                f"{MAX_GRID} grid samples accepted; use fewer bins or a larger step")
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
        Angle in degrees from the satellite to the nearest sky boundary
        (between sky and not sky, or the edge of the field of view) on the
        polar grid; NaN for ``"outside"``. The grid's resolution (``step``,
        ``360 / bins``) bounds its accuracy.
    x, y : (N,) float64
        The satellites' pixels.
    """

    verdict: np.ndarray
    margin: np.ndarray
    x: np.ndarray
    y: np.ndarray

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
    bins, step : int, float
        Polar grid: azimuth rays and elevation step in degrees.

    Returns
    -------
    Visibility

    Raises
    ------
    InvalidInputError
        The mask's shape is not the camera's, bad grid parameters.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.gnss import RadialCamera, classify_satellites
    >>> cam = RadialCamera.from_lens_circle(50.0, 50.0, 45.0, width=101, height=101)
    >>> yy, xx = np.mgrid[0:101, 0:101]
    >>> sky = (xx - 50) ** 2 + (yy - 50) ** 2 <= 30 ** 2   # sky above el ~ 29-31 deg (1 px = 2 deg)
    >>> v = classify_satellites(sky, cam, [[0.0, 60.0], [90.0, 10.0], [0.0, -10.0]])
    >>> v.verdict.tolist(), np.round(v.margin[:2]).tolist()
    (['LOS', 'NLOS', 'outside'], [29.0, 10.0])
    """
    m = _mask(sky_mask, camera)
    b, st = _params(bins, step)
    if isinstance(satellites, Satellites):
        az, el = satellites.azimuth, satellites.elevation
    else:
        a = angles("satellites", satellites)
        if a.ndim != 2 or a.shape[1] != 2:
            raise InvalidInputError(f"satellites: expected a Satellites table or (N, 2) azimuth, elevation pairs, "
                                    f"got shape {a.shape}")
        az, el = a[:, 0], a[:, 1]
    p = camera.project(az, el)
    xi = np.clip(np.floor(p.x + 0.5).astype(np.int64), 0, camera.width - 1)
    yi = np.clip(np.floor(p.y + 0.5).astype(np.int64), 0, camera.height - 1)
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
    margin = np.full(az.shape, np.nan)
    inside = p.inside
    if inside.any():
        s = _unit(az[inside], el[inside])
        if bnd.shape[0]:
            dots = np.clip((s @ bnd.T).max(axis=1), -1.0, 1.0)
            margin[inside] = np.degrees(np.arccos(dots))
        else:
            margin[inside] = 180.0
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


def skyline(sky_mask: Any, camera: FisheyeCamera, *, bins: int = 360, step: float = 0.5) -> Skyline:
    """The elevation mask of a sky mask: the obstacle height per azimuth.

    Parameters
    ----------
    sky_mask : (H, W) array_like of bool
    camera : FisheyeCamera
    bins : int
        Number of azimuths (360: one per degree, the layout of
        :func:`format_skyline`).
    step : float
        Elevation sampling step in degrees.

    Returns
    -------
    Skyline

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
    b, st = _params(bins, step)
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

    Returns
    -------
    float
        In [0, 1].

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
    b, st = _params(bins, step)
    if weighting not in ("cosine", "solid_angle"):
        raise InvalidInputError(f"weighting: expected 'cosine' or 'solid_angle', got {weighting!r}")
    g = _grid(camera, b, st)
    samp = m.ravel().take(g.index) & g.valid
    w, n = (g.weight_cos, g.norm_cos) if weighting == "cosine" else (g.weight_solid, g.norm_solid)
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
    """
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
        Frame time minus epoch time, seconds; NaN where ``index`` is -1.
    """

    index: np.ndarray
    offset: np.ndarray


def match_times(frame_times: Any, epoch_times: Any, *, max_offset: float = 0.5) -> TimeMatch:
    """Match each frame to the nearest GNSS epoch within ``max_offset`` seconds.

    Parameters
    ----------
    frame_times, epoch_times : datetime64 array_like
        Both in the same time scale (NMEA is UTC, RINEX GPST: GPST = UTC +
        leap seconds).
    max_offset : float
        Seconds (>= 0).

    Returns
    -------
    TimeMatch

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.gnss import match_times
    >>> ep = np.array(["2021-10-15T04:44:00", "2021-10-15T04:44:01"], "datetime64[ms]")
    >>> fr = np.array(["2021-10-15T04:44:00.300", "2021-10-15T04:44:05"], "datetime64[ms]")
    >>> m = match_times(fr, ep, max_offset=0.5)
    >>> m.index.tolist(), m.offset.round(3).tolist()
    ([0, -1], [0.3, nan])
    """
    mo = real("max_offset", max_offset, 0.0)
    try:
        f = np.atleast_1d(np.asarray(frame_times).astype("datetime64[ns]")).ravel()
        e = np.atleast_1d(np.asarray(epoch_times).astype("datetime64[ns]")).ravel()
    except (ValueError, TypeError):
        raise InvalidInputError("frame_times, epoch_times: expected datetime64 values") from None
    if np.isnat(f).any() or np.isnat(e).any():
        raise InvalidInputError("frame_times, epoch_times: NaT values")
    idx = np.full(f.size, -1, np.int64)
    off = np.full(f.size, np.nan)
    if e.size == 0 or f.size == 0:
        return TimeMatch(idx, off)
    order = np.argsort(e, kind="stable")
    es = e[order].astype(np.int64)
    fi = f.astype(np.int64)
    j = np.searchsorted(es, fi)
    lo, hi = np.clip(j - 1, 0, es.size - 1), np.clip(j, 0, es.size - 1)
    pick = np.where(np.abs(fi - es[lo]) <= np.abs(es[hi] - fi), lo, hi)
    d = (fi - es[pick]) / 1e9
    ok = np.abs(d) <= mo + 1e-9
    idx[ok] = order[pick[ok]]
    off[ok] = d[ok]
    return TimeMatch(idx, off)
