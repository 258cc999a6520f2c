"""Fisheye camera models: sky direction (azimuth, elevation) <-> pixel.

Conventions (every model)
-------------------------
* **Image axes.** ``x`` is the column (to the right), ``y`` the row (down);
  integer coordinates are pixel *centres*, ``(0, 0)`` the centre of the
  top-left pixel (the OpenCV and OCamCalib C convention).
* **Sky directions.** Azimuth in degrees clockwise from north (0 = north,
  90 = east), elevation in degrees above the horizon; the local
  east-north-up (ENU) unit vector of a direction is
  ``d = (cos el sin az, cos el cos az, sin el)``.
* **Orientation.** ``heading`` is the azimuth the top of the image points to
  (the direction of decreasing row). ``pitch`` tilts the optical axis from
  the zenith towards azimuth ``heading``, then ``roll`` tilts it towards
  azimuth ``heading + 90``; both in degrees. With ``h, p, r`` those angles,
  ``f = (sin h, cos h, 0)``, ``s = (cos h, -sin h, 0)`` and
  ``u = (0, 0, 1)``, the components ``a = d.s, b = d.f, c = d.u`` become
  ``b' = b cos p - c sin p``, ``c' = b sin p + c cos p`` (pitch), then
  ``a'' = a cos r - c' sin r``, ``c'' = a sin r + c' cos r`` (roll); the
  angle from the optical axis is ``theta = arccos c''``.
* **Mirror.** The camera-frame vector is ``X = -a''`` if ``mirror`` else
  ``a''``, ``Y = -b'``, ``Z = c''`` (OpenCV axes: X right, Y down, Z along
  the optical axis). A real upward camera is seen from below: with north at
  the top, east is on the **left** (``mirror=True``, the right-handed
  OpenCV frame). ``mirror=False`` gives the sky-plot view (east on the
  right), the one of Suzuki's ``proj_fisheye.m`` and of Google Earth
  renders.
* Each model then maps ``theta`` and the image-plane direction
  ``(X, Y) / hypot(X, Y)`` to a pixel.

Models
------
:class:`RadialCamera` (ideal equidistant / equisolid / orthographic /
stereographic mappings from a lens circle), :class:`KannalaBrandtCamera`
(OpenCV ``cv::fisheye``; :func:`read_opencv_yaml`), :class:`OCamCamera`
(Scaramuzza's OCamCalib; :func:`read_ocamcalib`) and
:class:`PolynomialCamera` (a polynomial elevation -> radius table;
:func:`read_fishcam_xml`).
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from .._validate import as_array, choice_param
from ..errors import DecodeError, InvalidDtypeError, InvalidInputError
from ._common import angles, flag, integer, path_arg, read_text, real

__all__ = [
    "Pixels",
    "Directions",
    "FisheyeCamera",
    "RadialCamera",
    "KannalaBrandtCamera",
    "OCamCamera",
    "PolynomialCamera",
    "read_opencv_yaml",
    "read_ocamcalib",
    "read_fishcam_xml",
    "read_camera",
    "RADIAL_MODELS",
]

#: The ideal fisheye mappings r(theta) / f.
RADIAL_MODELS = ("equidistant", "equisolid", "orthographic", "stereographic")

#: Largest magnitude of a pixel-scale parameter (principal point, focal
#: length, OCamCalib centre): 1e7 px, 150 times the largest image side, so
#: that projections stay finite.
PIXEL_BOUND = 1e7
#: Largest magnitude of a model coefficient (distortion, polynomial, affine).
COEFF_BOUND = 1e12


@dataclass(frozen=True)
class Pixels:
    """Pixel positions of sky directions.

    Attributes
    ----------
    x, y : ndarray of float64
        Column and row (pixel centres at integers); finite everywhere (a
        direction outside the field of view keeps the position of the model's
        edge ray and ``inside`` False).
    inside : ndarray of bool
        The direction is within the field of view and its pixel (rounded to
        the nearest) lies in the image.
    """

    x: np.ndarray
    y: np.ndarray
    inside: np.ndarray


@dataclass(frozen=True)
class Directions:
    """Sky directions of pixels.

    Attributes
    ----------
    azimuth, elevation : ndarray of float64
        Degrees (azimuth in [0, 360), clockwise from north).
    valid : ndarray of bool
        The pixel is inside the model's image domain (within the field of
        view); azimuth and elevation are 0 where it is not.
    """

    azimuth: np.ndarray
    elevation: np.ndarray
    valid: np.ndarray


def _orientation(heading: float, pitch: float, roll: float) -> np.ndarray:
    """3x3 matrix M with camera (a'', b', c'') = M @ ENU."""
    h, p, r = (math.radians(v) for v in (heading, pitch, roll))
    base = np.array([[math.cos(h), -math.sin(h), 0.0],   # s (right of heading)
                     [math.sin(h), math.cos(h), 0.0],    # f (heading)
                     [0.0, 0.0, 1.0]])                  # u
    cp, sp, cr, sr = math.cos(p), math.sin(p), math.cos(r), math.sin(r)
    pitch_m = np.array([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]])
    roll_m = np.array([[cr, 0.0, -sr], [0.0, 1.0, 0.0], [sr, 0.0, cr]])
    return roll_m @ pitch_m @ base


@dataclass(frozen=True, eq=False)
class FisheyeCamera:
    """Base class of the fisheye models (see the module notes for the axes).

    Parameters
    ----------
    width, height : int
        Image size in pixels.
    heading, pitch, roll : float
        Orientation in degrees (module notes).
    mirror : bool
        True for the view of a real upward camera (north up puts east on the
        left), False for the sky-plot view.
    fov : float
        Full field of view in degrees, in (0, 360).
    """

    width: int
    height: int
    heading: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0
    mirror: bool = True
    fov: float = 180.0
    _cache: dict[str, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    kind: ClassVar[str] = "base"

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", integer("width", self.width, 1, 1 << 16))
        object.__setattr__(self, "height", integer("height", self.height, 1, 1 << 16))
        object.__setattr__(self, "heading", real("heading", self.heading, -360.0, 360.0))
        object.__setattr__(self, "pitch", real("pitch", self.pitch, -90.0, 90.0))
        object.__setattr__(self, "roll", real("roll", self.roll, -90.0, 90.0))
        object.__setattr__(self, "mirror", flag("mirror", self.mirror))
        object.__setattr__(self, "fov", real("fov", self.fov, 0.0, 359.0, low_open=True))
        self._check()

    def _check(self) -> None:  # model-specific validation
        pass

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width) of the images the camera takes."""
        return (self.height, self.width)

    @property
    def theta_max(self) -> float:
        """Half field of view, radians."""
        return math.radians(self.fov) / 2.0

    def _matrix(self) -> np.ndarray:
        m = self._cache.get("matrix")
        if m is None:
            m = _orientation(self.heading, self.pitch, self.roll)
            self._cache["matrix"] = m
        return m

    # model part: theta (radians) and unit image-plane direction -> pixel, and back
    def _to_pixel(self, theta: np.ndarray, ux: np.ndarray, uy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def _from_pixel(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def project(self, azimuth: Any, elevation: Any) -> Pixels:
        """Pixels of sky directions (forward model).

        Parameters
        ----------
        azimuth, elevation : array_like
            Degrees, broadcast together.

        Returns
        -------
        Pixels

        Raises
        ------
        InvalidDtypeError, InvalidInputError
            Non-numeric or non-finite angles.

        Examples
        --------
        >>> from chromaseg.gnss import RadialCamera
        >>> cam = RadialCamera.from_lens_circle(100.0, 100.0, 90.0, width=201, height=201)
        >>> p = cam.project([0.0, 90.0], [90.0, 0.0])   # zenith, east horizon
        >>> p.x.round(6).tolist(), p.y.round(6).tolist(), p.inside.tolist()
        ([100.0, 10.0], [100.0, 100.0], [True, True])
        """
        az_, el_ = angles("azimuth", azimuth), angles("elevation", elevation)
        try:
            az, el = np.broadcast_arrays(az_, el_)
        except ValueError:
            raise InvalidInputError(f"azimuth, elevation: shapes {az_.shape} and {el_.shape} do not broadcast "
                                    "together") from None
        a, e = np.radians(az), np.radians(el)
        ce = np.cos(e)
        enu = np.stack([ce * np.sin(a), ce * np.cos(a), np.sin(e)])
        cam = np.tensordot(self._matrix(), enu, axes=1)
        x_c = -cam[0] if self.mirror else cam[0]
        y_c = -cam[1]
        z_c = np.clip(cam[2], -1.0, 1.0)
        rho = np.hypot(x_c, y_c)
        theta = np.arctan2(rho, z_c)
        safe = rho > 1e-12
        ux = np.where(safe, x_c / np.where(safe, rho, 1.0), 0.0)
        uy = np.where(safe, y_c / np.where(safe, rho, 1.0), 0.0)
        in_fov = theta <= self.theta_max + 1e-12
        x, y = self._to_pixel(np.minimum(theta, self.theta_max), ux, uy)
        xr, yr = np.floor(x + 0.5), np.floor(y + 0.5)
        inside = in_fov & (xr >= 0) & (xr < self.width) & (yr >= 0) & (yr < self.height)
        return Pixels(np.asarray(x, np.float64), np.asarray(y, np.float64), np.asarray(inside))

    def unproject(self, x: Any, y: Any) -> Directions:
        """Sky directions of pixels (inverse model).

        Parameters
        ----------
        x, y : array_like
            Column and row, broadcast together.

        Returns
        -------
        Directions

        Raises
        ------
        InvalidDtypeError, InvalidInputError
            Non-numeric or non-finite pixels, shapes that do not broadcast.

        Examples
        --------
        >>> from chromaseg.gnss import RadialCamera
        >>> cam = RadialCamera.from_lens_circle(100.0, 100.0, 90.0, width=201, height=201)
        >>> d = cam.unproject([100.0, 100.0], [100.0, 55.0])   # centre; half way up
        >>> d.azimuth.round(6).tolist(), d.elevation.round(6).tolist()
        ([0.0, 0.0], [90.0, 45.0])
        """
        x_, y_ = angles("x", x), angles("y", y)
        try:
            xs, ys = np.broadcast_arrays(x_, y_)
        except ValueError:
            raise InvalidInputError(f"x, y: shapes {x_.shape} and {y_.shape} do not broadcast together") from None
        theta, ux, uy, valid = self._from_pixel(xs, ys)
        valid = valid & (theta <= self.theta_max + 1e-9)
        st = np.sin(theta)
        x_c, y_c, z_c = st * ux, st * uy, np.cos(theta)
        cam = np.stack([-x_c if self.mirror else x_c, -y_c, z_c])
        enu = np.tensordot(self._matrix().T, cam, axes=1)
        el = np.degrees(np.arcsin(np.clip(enu[2], -1.0, 1.0)))
        az = np.degrees(np.arctan2(enu[0], enu[1])) % 360.0
        az = np.where(az >= 360.0, 0.0, az)
        return Directions(np.where(valid, az, 0.0), np.where(valid, el, 0.0), valid)

    def pixel_directions(self) -> Directions:
        """Azimuth and elevation of every pixel centre, (height, width) arrays.

        Computed once per camera and cached (read-only arrays).

        Examples
        --------
        >>> from chromaseg.gnss import RadialCamera
        >>> cam = RadialCamera.from_lens_circle(2.0, 2.0, 2.0, width=5, height=5)
        >>> d = cam.pixel_directions()
        >>> d.elevation[2].round(1).tolist(), d.valid[0].tolist()
        ([0.0, 45.0, 90.0, 45.0, 0.0], [False, False, True, False, False])
        """
        d = self._cache.get("pixels")
        if d is None:
            yy, xx = np.mgrid[0:self.height, 0:self.width].astype(np.float64)
            d = self.unproject(xx, yy)
            for a in (d.azimuth, d.elevation, d.valid):
                a.setflags(write=False)
            self._cache["pixels"] = d
        return d

    def fov_mask(self) -> np.ndarray:
        """(height, width) bool: the pixels inside the field of view (cached)."""
        return self.pixel_directions().valid

    def oriented(self, *, heading: float | None = None, pitch: float | None = None, roll: float | None = None,
                 mirror: bool | None = None) -> FisheyeCamera:
        """A copy with another orientation (the model parameters kept).

        Examples
        --------
        >>> from chromaseg.gnss import RadialCamera
        >>> cam = RadialCamera.from_lens_circle(100.0, 100.0, 90.0, width=201, height=201)
        >>> cam.oriented(heading=90.0).project([90.0], [0.0]).y.round(6).tolist()   # east at the top
        [10.0]
        """
        import dataclasses

        kw: dict[str, Any] = {}
        for k, v in (("heading", heading), ("pitch", pitch), ("roll", roll), ("mirror", mirror)):
            if v is not None:
                kw[k] = v
        return dataclasses.replace(self, **kw)


def _pixel(name: str, value: Any, positive: bool = False) -> float:
    """A pixel-scale parameter: finite, |value| <= PIXEL_BOUND (> 0 if positive)."""
    return real(name, value, 0.0 if positive else -PIXEL_BOUND, PIXEL_BOUND, low_open=positive)


def _coeffs(name: str, value: Any, sizes: tuple[int, int], bound: float = COEFF_BOUND) -> np.ndarray:
    """A read-only float64 vector of ``sizes[0]..sizes[1]`` finite coefficients of magnitude <= bound."""
    if value is None:
        raise InvalidInputError(f"{name}: expected {sizes[0]} to {sizes[1]} coefficients, got None")
    a = as_array(value, name)
    if a.dtype == np.bool_ or a.dtype.kind not in "uif":
        raise InvalidDtypeError(f"{name}: expected real coefficients, got dtype {a.dtype}")
    v = a.astype(np.float64).ravel()
    if not sizes[0] <= v.size <= sizes[1] or not np.isfinite(v).all() or (v.size and np.abs(v).max() > bound):
        raise InvalidInputError(f"{name}: expected {sizes[0]} to {sizes[1]} finite coefficients of magnitude <= "
                                f"{bound:g}, got {v.size} values{'' if np.isfinite(v).all() else ' (NaN or inf)'}")
    v.setflags(write=False)
    return v


def _radial_r(kind: str, theta: np.ndarray) -> np.ndarray:
    if kind == "equidistant":
        return theta
    if kind == "equisolid":
        return 2.0 * np.sin(theta / 2.0)
    if kind == "orthographic":
        return np.sin(theta)
    return 2.0 * np.tan(theta / 2.0)


def _radial_theta(kind: str, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """theta of a normalised radius r/f, and whether r is in the model's range."""
    if kind == "equidistant":
        return r, np.ones(r.shape, bool)
    if kind == "equisolid":
        ok = r <= 2.0
        return 2.0 * np.arcsin(np.clip(r / 2.0, 0.0, 1.0)), ok
    if kind == "orthographic":
        ok = r <= 1.0
        return np.arcsin(np.clip(r, 0.0, 1.0)), ok
    return 2.0 * np.arctan(r / 2.0), np.ones(r.shape, bool)


@dataclass(frozen=True, eq=False)
class RadialCamera(FisheyeCamera):
    """Ideal fisheye: the pixel radius is a function of theta alone.

    ========================  =====================
    ``model``                 ``r(theta)``
    ========================  =====================
    ``"equidistant"``         ``f theta``
    ``"equisolid"``           ``2 f sin(theta / 2)``
    ``"orthographic"``        ``f sin(theta)``
    ``"stereographic"``       ``2 f tan(theta / 2)``
    ========================  =====================

    The pixel is ``(cx + r ux, cy + r uy)`` with ``(ux, uy)`` the unit
    image-plane direction (module notes). Build one from a lens circle with
    :meth:`from_lens_circle` or from an ROI mask with :meth:`from_roi`.

    Parameters
    ----------
    cx, cy : float
        Principal point (column, row), |.| <= :data:`PIXEL_BOUND`.
    focal : float
        ``f`` in pixels, in (0, :data:`PIXEL_BOUND`].
    model : str
        One of :data:`RADIAL_MODELS`.
    width, height, heading, pitch, roll, mirror, fov
        As in :class:`FisheyeCamera`; the orthographic model needs
        ``fov <= 180``.

    References
    ----------
    Kannala, J., Brandt, S. S. (2006). A generic camera model and calibration
    method for conventional, wide-angle, and fish-eye lenses. IEEE TPAMI
    28(8), 1335-1340 (the four projections, eq. 1-4).
    """

    cx: float = 0.0
    cy: float = 0.0
    focal: float = 1.0
    model: str = "equidistant"

    kind: ClassVar[str] = "radial"

    def _check(self) -> None:
        choice_param("model", self.model, tuple(RADIAL_MODELS))
        object.__setattr__(self, "cx", _pixel("cx", self.cx))
        object.__setattr__(self, "cy", _pixel("cy", self.cy))
        object.__setattr__(self, "focal", _pixel("focal", self.focal, positive=True))
        limit = {"orthographic": 180.0, "stereographic": 358.0, "equisolid": 358.0}.get(self.model, 359.0)
        if self.fov > limit:
            raise InvalidInputError(f"fov: the {self.model} model covers at most {limit} degrees, got {self.fov}")

    @classmethod
    def from_lens_circle(cls, cx: float, cy: float, radius: float, *, width: int, height: int,
                         model: str = "equidistant", fov: float = 180.0, heading: float = 0.0,
                         pitch: float = 0.0, roll: float = 0.0, mirror: bool = True) -> RadialCamera:
        """The camera whose lens circle (centre, radius in pixels) spans ``fov``.

        ``f = radius / g(fov / 2)`` with ``g`` the model's ``r(theta) / f``.

        Examples
        --------
        >>> from chromaseg.gnss import RadialCamera
        >>> cam = RadialCamera.from_lens_circle(462.0, 462.0, 462.0, width=926, height=926)
        >>> round(cam.focal, 4)     # 462 / (pi / 2)
        294.1183
        """
        choice_param("model", model, tuple(RADIAL_MODELS))
        rad = real("radius", radius, 0.0, low_open=True)
        fv = real("fov", fov, 0.0, 359.0, low_open=True)
        g = float(_radial_r(model, np.array(math.radians(fv) / 2.0)))
        return cls(width=width, height=height, heading=heading, pitch=pitch, roll=roll, mirror=mirror, fov=fv,
                   cx=cx, cy=cy, focal=rad / g, model=model)

    @classmethod
    def from_roi(cls, roi: Any, *, model: str = "equidistant", fov: float = 180.0, heading: float = 0.0,
                 pitch: float = 0.0, roll: float = 0.0, mirror: bool = True) -> RadialCamera:
        """The camera of a lens-circle ROI mask (e.g. :func:`chromaseg.sky.lens_roi`).

        The centre is the middle of the ROI's extent and the radius half its
        larger side: ``cx = (x_min + x_max) / 2``,
        ``radius = (max(x_max - x_min, y_max - y_min) + 1) / 2``.

        Raises
        ------
        InvalidInputError
            ``roi`` is not a 2-D mask or is empty.
        InvalidDtypeError
            ``roi`` is neither boolean nor integer.

        Examples
        --------
        >>> import numpy as np
        >>> from chromaseg.gnss import RadialCamera
        >>> yy, xx = np.mgrid[0:9, 0:9]
        >>> cam = RadialCamera.from_roi((xx - 4) ** 2 + (yy - 4) ** 2 <= 16)
        >>> cam.cx, cam.cy, round(cam.focal * np.pi / 2, 6)
        (4.0, 4.0, 4.5)
        """
        m = as_array(roi, "roi")
        if m.ndim != 2:
            raise InvalidInputError(f"roi: expected a 2-D mask, got shape {m.shape}")
        if m.dtype != np.bool_ and m.dtype.kind not in "iu":
            raise InvalidDtypeError(f"roi: expected a boolean or integer mask, got dtype {m.dtype}")
        m = m != 0
        rows, cols = np.flatnonzero(m.any(axis=1)), np.flatnonzero(m.any(axis=0))
        if rows.size == 0:
            raise InvalidInputError("roi: the mask is empty")
        cx, cy = (cols[0] + cols[-1]) / 2.0, (rows[0] + rows[-1]) / 2.0
        radius = (max(cols[-1] - cols[0], rows[-1] - rows[0]) + 1) / 2.0
        return cls.from_lens_circle(float(cx), float(cy), float(radius), width=m.shape[1], height=m.shape[0],
                                    model=model, fov=fov, heading=heading, pitch=pitch, roll=roll, mirror=mirror)

    def _to_pixel(self, theta: np.ndarray, ux: np.ndarray, uy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r = self.focal * _radial_r(self.model, theta)
        return self.cx + r * ux, self.cy + r * uy

    def _from_pixel(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        dx, dy = x - self.cx, y - self.cy
        r = np.hypot(dx, dy)
        theta, ok = _radial_theta(self.model, r / self.focal)
        safe = r > 0
        return (theta, np.where(safe, dx / np.where(safe, r, 1.0), 0.0),
                np.where(safe, dy / np.where(safe, r, 1.0), 0.0), ok)


def _monotone_limit(fn: Any, dfn: Any, theta_max: float) -> float:
    """The largest theta <= theta_max up to which fn increases (derivative > 0)."""
    t = np.linspace(0.0, theta_max, 2049)
    bad = np.flatnonzero(dfn(t) <= 0)
    return float(t[bad[0] - 1]) if bad.size and bad[0] > 0 else (theta_max if not bad.size else 0.0)


def _invert(fn: Any, dfn: Any, target: np.ndarray, t_max: float) -> tuple[np.ndarray, np.ndarray]:
    """theta in [0, t_max] with fn(theta) = target: a table guess and 6 Newton steps."""
    grid = np.linspace(0.0, t_max, 4097)
    vals = fn(grid)
    ok = (target >= -1e-12) & (target <= vals[-1] * (1 + 1e-9))
    t = np.interp(target, vals, grid)
    for _ in range(6):
        d = dfn(t)
        t = np.clip(t - (fn(t) - target) / np.where(d > 1e-12, d, 1e-12), 0.0, t_max)
    return t, ok


@dataclass(frozen=True, eq=False)
class KannalaBrandtCamera(FisheyeCamera):
    """OpenCV's fisheye model (``cv::fisheye``, Kannala-Brandt).

    ``theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)``,
    ``x_d = theta_d ux``, ``y_d = theta_d uy`` and the pixel
    ``u = fx (x_d + alpha y_d) + cx``, ``v = fy y_d + cy``. The inverse
    solves for theta by Newton's method. ``fov`` is cut to the range where
    ``theta_d`` increases.

    Parameters
    ----------
    K : (3, 3) array_like
        Camera matrix ``[[fx, alpha fx, cx], [0, fy, cy], [0, 0, 1]]``
        (fx, fy > 0, entries |.| <= :data:`PIXEL_BOUND`).
    D : (4,) array_like
        ``k1, k2, k3, k4`` (|.| <= 1e6).
    width, height, heading, pitch, roll, mirror, fov
        As in :class:`FisheyeCamera` (OpenCV's frame is right-handed: an
        upward camera is ``mirror=True``).

    References
    ----------
    OpenCV, "Fisheye camera model" (``cv::fisheye::projectPoints``).
    """

    K: Any = None
    D: Any = None

    kind: ClassVar[str] = "kannala_brandt"

    def _check(self) -> None:
        k = _coeffs("K", self.K, (9, 9), PIXEL_BOUND)
        if as_array(self.K, "K").shape != (3, 3) or k[0] <= 0 or k[4] <= 0:
            raise InvalidInputError(f"K: expected a 3x3 camera matrix with fx, fy > 0, got {self.K!r}")
        k = k.reshape(3, 3)
        d = _coeffs("D", self.D, (4, 4), 1e6)
        object.__setattr__(self, "K", k)
        object.__setattr__(self, "D", d)
        tm = _monotone_limit(self._td, self._dtd, math.radians(self.fov) / 2.0)
        if tm <= 0:
            raise InvalidInputError(f"D: theta_d does not increase from theta = 0 (D = {d.tolist()})")
        object.__setattr__(self, "fov", math.degrees(2 * tm))

    def _td(self, t: np.ndarray) -> np.ndarray:
        k1, k2, k3, k4 = self.D
        t2 = t * t
        return t * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))

    def _dtd(self, t: np.ndarray) -> np.ndarray:
        k1, k2, k3, k4 = self.D
        t2 = t * t
        return 1 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + t2 * 9 * k4)))

    def _to_pixel(self, theta: np.ndarray, ux: np.ndarray, uy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        td = self._td(theta)
        xd, yd = td * ux, td * uy
        fx, fy, cx, cy = self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2]
        alpha = self.K[0, 1] / fx
        return fx * (xd + alpha * yd) + cx, fy * yd + cy

    def _from_pixel(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        fx, fy, cx, cy = self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2]
        alpha = self.K[0, 1] / fx
        yd = (y - cy) / fy
        xd = (x - cx) / fx - alpha * yd
        td = np.hypot(xd, yd)
        theta, ok = _invert(self._td, self._dtd, td, self.theta_max)
        safe = td > 0
        return (theta, np.where(safe, xd / np.where(safe, td, 1.0), 0.0),
                np.where(safe, yd / np.where(safe, td, 1.0), 0.0), ok)


@dataclass(frozen=True, eq=False)
class OCamCamera(FisheyeCamera):
    """Scaramuzza's omnidirectional model (OCamCalib).

    Inverse (``cam2world``): with ``(row, col)`` the pixel,
    ``[xp, yp] = A^-1 [row - xc, col - yc]`` (``A = [[c, d], [e, 1]]``),
    ``rho = hypot(xp, yp)`` and ``zp = pol(rho) = a0 + a1 rho + ...``; the
    ray is ``(xp, yp, zp)`` in OCamCalib's frame (x along rows, y along
    columns, the scene at negative z). Forward (``world2cam``): with
    ``t = atan(z / hypot(x, y))``, ``rho = invpol(t)`` and
    ``[row, col] = A [x, y] rho / hypot(x, y) + [xc, yc]``. The OpenCV-axes
    ray is ``(X, Y, Z) = (y, x, -z)``.

    Parameters
    ----------
    pol : array_like
        Coefficients of the direct polynomial, lowest degree first (1 to
        64, |.| <= :data:`COEFF_BOUND`).
    invpol : array_like
        Coefficients of the inverse polynomial, lowest degree first (the
        same bounds).
    xc, yc : float
        Centre as OCamCalib writes it: **row** then **column** (0-based),
        |.| <= :data:`PIXEL_BOUND`.
    c, d, e : float
        Affine parameters, |.| <= 1e6, ``c - d e`` not 0.
    width, height, heading, pitch, roll, mirror, fov
        As in :class:`FisheyeCamera`.

    References
    ----------
    Scaramuzza, D., Martinelli, A., Siegwart, R. (2006). A toolbox for easily
    calibrating omnidirectional cameras. IROS 2006; ``ocam_functions.c``.
    """

    pol: Any = None
    invpol: Any = None
    xc: float = 0.0
    yc: float = 0.0
    c: float = 1.0
    d: float = 0.0
    e: float = 0.0

    kind: ClassVar[str] = "ocamcalib"

    def _check(self) -> None:
        for name in ("pol", "invpol"):
            object.__setattr__(self, name, _coeffs(name, getattr(self, name), (1, 64)))
        for name in ("xc", "yc"):
            object.__setattr__(self, name, _pixel(name, getattr(self, name)))
        for name in ("c", "d", "e"):
            object.__setattr__(self, name, real(name, getattr(self, name), -1e6, 1e6))
        if abs(self.c - self.d * self.e) < 1e-12:
            raise InvalidInputError(f"c, d, e: the affine matrix is singular (c - d e = {self.c - self.d * self.e})")
        if self.pol[0] >= 0:
            raise InvalidInputError(f"pol: expected a negative a0 (the scene at negative z), got {self.pol[0]}")

    def _to_pixel(self, theta: np.ndarray, ux: np.ndarray, uy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # OCam frame: x = Y (rows), y = X (columns), z = -Z: t = atan(z / norm) = theta - pi / 2
        t = theta - math.pi / 2.0
        rho = np.polynomial.polynomial.polyval(t, self.invpol)
        xo, yo = uy * rho, ux * rho
        row = xo * self.c + yo * self.d + self.xc
        col = xo * self.e + yo + self.yc
        return col, row

    def _from_pixel(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        inv = 1.0 / (self.c - self.d * self.e)
        xp = inv * ((y - self.xc) - self.d * (x - self.yc))
        yp = inv * (-self.e * (y - self.xc) + self.c * (x - self.yc))
        rho = np.hypot(xp, yp)
        zp = np.polynomial.polynomial.polyval(rho, self.pol)
        theta = np.arctan2(rho, -zp)
        safe = rho > 0
        return (theta, np.where(safe, yp / np.where(safe, rho, 1.0), 0.0),
                np.where(safe, xp / np.where(safe, rho, 1.0), 0.0), np.ones(theta.shape, bool))


@dataclass(frozen=True, eq=False)
class PolynomialCamera(FisheyeCamera):
    """A polynomial elevation -> radius table (``fishcam.xml``).

    ``r = p(el) - p(90)`` pixels with ``el = 90 - theta`` in degrees and
    ``p`` the polynomial of ``coefficients`` (highest degree first, as
    numpy.polyfit and MATLAB polyfit give them; the constant ``p(90)``, zero
    for an exact table, keeps the zenith at the centre); the pixel is ``(cx + r ux, cy + r uy)``.
    The inverse inverts ``p`` numerically (Newton from a table). The field
    of view is ``2 (90 - el_min)`` unless given, cut to where ``r`` grows
    with theta.

    Parameters
    ----------
    coefficients : array_like
        Polynomial in degrees of elevation, highest degree first (2 to 16
        coefficients, |.| <= :data:`COEFF_BOUND`).
    cx, cy : float
        Image centre (column, row), |.| <= :data:`PIXEL_BOUND`.
    width, height, heading, pitch, roll, mirror, fov
        As in :class:`FisheyeCamera`.
    """

    coefficients: Any = None
    cx: float = 0.0
    cy: float = 0.0

    kind: ClassVar[str] = "polynomial"

    def _check(self) -> None:
        object.__setattr__(self, "coefficients", _coeffs("coefficients", self.coefficients, (2, 16)))
        object.__setattr__(self, "cx", _pixel("cx", self.cx))
        object.__setattr__(self, "cy", _pixel("cy", self.cy))
        tm = _monotone_limit(self._r, self._dr, math.radians(self.fov) / 2.0)
        if tm <= 0:
            raise InvalidInputError("coefficients: the radius does not grow away from the zenith")
        object.__setattr__(self, "fov", math.degrees(2 * tm))

    def _r(self, t: np.ndarray) -> np.ndarray:
        c = self.coefficients
        return np.polyval(c, 90.0 - np.degrees(t)) - float(np.polyval(c, 90.0))

    def _dr(self, t: np.ndarray) -> np.ndarray:
        return -np.polyval(np.polyder(self.coefficients), 90.0 - np.degrees(t)) * (180.0 / math.pi)

    def _to_pixel(self, theta: np.ndarray, ux: np.ndarray, uy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r = self._r(theta)
        return self.cx + r * ux, self.cy + r * uy

    def _from_pixel(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        dx, dy = x - self.cx, y - self.cy
        r = np.hypot(dx, dy)
        theta, ok = _invert(self._r, self._dr, r, self.theta_max)
        safe = r > 0
        return (theta, np.where(safe, dx / np.where(safe, r, 1.0), 0.0),
                np.where(safe, dy / np.where(safe, r, 1.0), 0.0), ok)


# ----------------------------------------------------------------------------------------------- readers

_ORIENT = ("heading", "pitch", "roll", "mirror")


def _orient_kw(kw: dict[str, Any]) -> dict[str, Any]:
    bad = set(kw) - set(_ORIENT) - {"fov"}
    if bad:
        raise InvalidInputError(f"unexpected keyword(s) {', '.join(sorted(bad))}; expected heading, pitch, roll, "
                                "mirror, fov")
    return kw


_MATRIX_RE = re.compile(
    r"^(?P<name>[A-Za-z_][\w]*)\s*:\s*!!opencv-matrix\s*\n"
    r"(?P<body>(?:[ \t]+.*\n?)+)", re.MULTILINE)
_SCALAR_RE = re.compile(r"^(?P<name>[A-Za-z_]\w*)\s*:\s*(?P<value>[-+]?[0-9.eE+-]+)\s*$", re.MULTILINE)


def _opencv_matrices(text: str, path: str) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    mats: dict[str, np.ndarray] = {}
    for m in _MATRIX_RE.finditer(text):
        body = m.group("body")
        try:
            rows = int(re.search(r"rows\s*:\s*(\d+)", body).group(1))  # type: ignore[union-attr]
            cols = int(re.search(r"cols\s*:\s*(\d+)", body).group(1))  # type: ignore[union-attr]
            data = re.search(r"data\s*:\s*\[([^\]]*)\]", body, re.S).group(1)  # type: ignore[union-attr]
            vals = [float(v) for v in data.replace("\n", " ").split(",") if v.strip()]
        except (AttributeError, ValueError):
            raise DecodeError(f"path: {path!r}: matrix {m.group('name')!r} is not a readable !!opencv-matrix") from None
        if rows * cols != len(vals) or rows * cols > 64:
            raise DecodeError(f"path: {path!r}: matrix {m.group('name')!r} declares {rows}x{cols} "
                              f"but holds {len(vals)} values")
        mats[m.group("name")] = np.array(vals, np.float64).reshape(rows, cols)
    scalars = {m.group("name"): float(m.group("value")) for m in _SCALAR_RE.finditer(text)}
    return mats, scalars


def read_opencv_yaml(path: str | os.PathLike[str], **orientation: Any) -> KannalaBrandtCamera:
    """Read an OpenCV fisheye calibration (``cv::FileStorage`` YAML).

    The camera matrix is the ``!!opencv-matrix`` named ``K`` or
    ``camera_matrix``; the coefficients ``D`` or ``distortion_coefficients``
    (4 values); the image size ``image_width`` / ``image_height`` (or
    ``width`` / ``height``). The file is parsed as text (no YAML library, no
    code execution).

    Parameters
    ----------
    path : str or os.PathLike
    **orientation
        ``heading``, ``pitch``, ``roll``, ``mirror`` (default True), ``fov``.

    Returns
    -------
    KannalaBrandtCamera

    Raises
    ------
    DecodeError
        A matrix or the image size is missing or malformed.
    InvalidDtypeError
        ``path`` is not a str, bytes or os.PathLike (the rules of :func:`chromaseg.io.imread`).

    Examples
    --------
    >>> import os, tempfile
    >>> from chromaseg.gnss import read_opencv_yaml
    >>> text = '''%YAML:1.0
    ... ---
    ... image_width: 1280
    ... image_height: 960
    ... K: !!opencv-matrix
    ...    rows: 3
    ...    cols: 3
    ...    dt: d
    ...    data: [ 300., 0., 640., 0., 300., 480., 0., 0., 1. ]
    ... D: !!opencv-matrix
    ...    rows: 4
    ...    cols: 1
    ...    dt: d
    ...    data: [ 0.05, -0.01, 0.003, -0.0005 ]
    ... '''
    >>> path = os.path.join(tempfile.mkdtemp(), "fisheye.yaml")
    >>> with open(path, "w") as f:
    ...     _ = f.write(text)
    >>> cam = read_opencv_yaml(path)
    >>> cam.shape, cam.D.tolist(), cam.project([0.0], [90.0]).x.tolist()
    ((960, 1280), [0.05, -0.01, 0.003, -0.0005], [640.0])
    """
    text = read_text(path, "path")
    mats, scalars = _opencv_matrices(text, str(path))
    k = mats.get("K", mats.get("camera_matrix"))
    d = mats.get("D", mats.get("distortion_coefficients"))
    w = scalars.get("image_width", scalars.get("width"))
    h = scalars.get("image_height", scalars.get("height"))
    if k is None or d is None:
        raise DecodeError(f"path: {str(path)!r}: expected matrices K (or camera_matrix) and D "
                          f"(or distortion_coefficients), found {sorted(mats)}")
    if w is None or h is None or not (math.isfinite(w) and math.isfinite(h)) or w != int(w) or h != int(h):
        raise DecodeError(f"path: {str(path)!r}: expected integer image_width and image_height")
    return KannalaBrandtCamera(width=int(w), height=int(h), K=k, D=d.ravel()[:4] if d.size >= 4 else d,
                               **_orient_kw(orientation))


def read_ocamcalib(path: str | os.PathLike[str], **orientation: Any) -> OCamCamera:
    r"""Read OCamCalib's ``calib_results.txt``.

    The file holds, on its non-comment lines in this order: the direct
    polynomial (its length, then the coefficients), the inverse polynomial
    (likewise), the centre ``xc yc`` (row, column), the affine ``c d e`` and
    the image ``height width``.

    Raises
    ------
    DecodeError
        Fewer lines or values than that, or non-numbers.
    InvalidDtypeError
        ``path`` is not a str, bytes or os.PathLike (the rules of :func:`chromaseg.io.imread`).

    Examples
    --------
    >>> import os, tempfile
    >>> from chromaseg.gnss import read_ocamcalib
    >>> text = "\n".join(["#polynomial coefficients for the DIRECT mapping function", "",
    ...                   "3 -200.0 0.0 0.001", "", "#inverse", "", "2 200.0 120.0", "", "#center", "",
    ...                   "240.0 320.0", "", "#affine", "", "1.0 0.0 0.0", "", "#size", "", "480 640"])
    >>> path = os.path.join(tempfile.mkdtemp(), "calib_results.txt")
    >>> with open(path, "w") as f:
    ...     _ = f.write(text)
    >>> cam = read_ocamcalib(path)
    >>> cam.shape, (cam.xc, cam.yc), cam.project([0.0], [90.0]).x.tolist()   # zenith at column yc
    ((480, 640), (240.0, 320.0), [320.0])
    """
    text = read_text(path, "path")
    lines = [ln.split() for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    try:
        if len(lines) < 5:
            raise ValueError("expected 5 data lines")
        vals = [[float(v) for v in ln] for ln in lines[:5]]
        npol, ninv = int(vals[0][0]), int(vals[1][0])
        if vals[0][0] != npol or vals[1][0] != ninv or len(vals[0]) != npol + 1 or len(vals[1]) != ninv + 1:
            raise ValueError("polynomial lengths do not match their coefficient counts")
        (xc, yc), (c, d, e), (hh, ww) = vals[2][:2], vals[3][:3], vals[4][:2]
        if hh != int(hh) or ww != int(ww):
            raise ValueError("non-integer image size")
    except (ValueError, IndexError) as err:
        raise DecodeError(f"path: {str(path)!r} is not an OCamCalib calib_results.txt ({err})") from None
    return OCamCamera(width=int(ww), height=int(hh), pol=vals[0][1:], invpol=vals[1][1:], xc=xc, yc=yc, c=c, d=d,
                      e=e, **_orient_kw(orientation))


def read_fishcam_xml(path: str | os.PathLike[str], **orientation: Any) -> PolynomialCamera:
    """Read a polynomial elevation -> radius table like Suzuki's ``fishcam.xml``.

    Tags ``width``, ``hight`` (or ``height``), ``xc``, ``yc``, ``r`` and
    ``el`` (comma-separated samples) and ``degree``; the polynomial is the
    least-squares fit ``numpy.polyfit(el, r, degree)`` (as MATLAB polyfit in
    ``proj_fisheye.m``). As in that script, ``yc`` counts from the bottom:
    the centre row is ``height - yc``, and the image is the sky-plot view
    (``mirror=False`` unless given).

    Raises
    ------
    InvalidDtypeError
        ``path`` is not a str, bytes or os.PathLike (the rules of :func:`chromaseg.io.imread`).
    DecodeError
        Not XML, a tag missing or not numeric, fewer samples than
        ``degree + 1``.

    Examples
    --------
    >>> import os, tempfile
    >>> from chromaseg.gnss import read_fishcam_xml
    >>> text = ("<struct><width>600</width><hight>600</hight><xc>300</xc><yc>300</yc>"
    ...         "<r>0, 300</r><el>90, 0</el><degree>1</degree></struct>")
    >>> path = os.path.join(tempfile.mkdtemp(), "fishcam.xml")
    >>> with open(path, "w") as f:
    ...     _ = f.write(text)
    >>> cam = read_fishcam_xml(path)
    >>> p = cam.project([90.0], [45.0])       # east, half way down: 150 px right of the centre
    >>> p.x.round(6).tolist(), p.y.round(6).tolist(), cam.mirror
    ([450.0], [300.0], False)
    """
    text = read_text(path, "path")
    if "<!ENTITY" in text or "<!DOCTYPE" in text:
        raise DecodeError(f"path: {str(path)!r}: DTDs and entities are not accepted")
    try:
        root = ET.fromstring(text)

        def get(*names: str) -> str:
            for n in names:
                el = root.find(n)
                if el is not None and el.text is not None:
                    return el.text
            raise ValueError(f"missing <{names[0]}>")

        w, h = float(get("width")), float(get("hight", "height"))
        xc, yc = float(get("xc")), float(get("yc"))
        r = np.array([float(v) for v in get("r").split(",")])
        el = np.array([float(v) for v in get("el").split(",")])
        deg = int(get("degree"))
        if r.size != el.size or not 1 <= deg < r.size or deg > 15 or w != int(w) or h != int(h):
            raise ValueError("r and el must have the same length > degree >= 1, and the size integers")
    except (ET.ParseError, ValueError) as err:
        raise DecodeError(f"path: {str(path)!r} is not a fisheye table ({err})") from None
    coef = np.polyfit(el, r, deg)
    orientation.setdefault("mirror", False)
    orientation.setdefault("fov", min(359.0, 2.0 * (90.0 - float(el.min()))))
    return PolynomialCamera(width=int(w), height=int(h), coefficients=coef, cx=xc, cy=h - yc,
                            **_orient_kw(orientation))


def read_camera(path: str | os.PathLike[str], **orientation: Any) -> FisheyeCamera:
    """Read a camera file by its extension.

    ``.yaml`` / ``.yml``: :func:`read_opencv_yaml`; ``.xml``:
    :func:`read_fishcam_xml`; anything else: :func:`read_ocamcalib`.

    Parameters
    ----------
    path : str or os.PathLike
    **orientation
        ``heading``, ``pitch``, ``roll``, ``mirror``, ``fov``.

    Returns
    -------
    FisheyeCamera

    Raises
    ------
    DecodeError
        The file does not parse as its format.
    InvalidDtypeError
        ``path`` is not a str, bytes or os.PathLike.
    """
    p = path_arg(path).lower()
    if p.endswith((".yaml", ".yml")):
        return read_opencv_yaml(path, **orientation)
    if p.endswith(".xml"):
        return read_fishcam_xml(path, **orientation)
    return read_ocamcalib(path, **orientation)
