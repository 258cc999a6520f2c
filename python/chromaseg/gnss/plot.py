"""Sky plots and frame overlays drawn with numpy (write them with
:func:`chromaseg.io.imwrite`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import as_array, instance_param, mask_array
from ..errors import InvalidDtypeError, InvalidInputError
from ._common import integer, real
from .satellites import Satellites
from .visibility import LOS, NLOS, Skyline, Visibility

__all__ = ["overlay", "sky_plot", "VERDICT_COLORS"]

#: RGB colour of each verdict.
VERDICT_COLORS = {LOS: (0, 200, 0), NLOS: (230, 0, 0), "outside": (128, 128, 128)}


def _disc(img: np.ndarray, x: float, y: float, r: int, color: tuple[int, int, int], ring: bool = False) -> None:
    h, w = img.shape[:2]
    x0, x1 = max(0, int(x) - r - 1), min(w, int(x) + r + 2)
    y0, y1 = max(0, int(y) - r - 1), min(h, int(y) + r + 2)
    if x0 >= x1 or y0 >= y1:
        return
    yy, xx = np.mgrid[y0:y1, x0:x1]
    d2 = (xx - x) ** 2 + (yy - y) ** 2
    sel = d2 <= r * r
    if ring:
        sel &= d2 >= (r - 2) ** 2
    img[y0:y1, x0:x1][sel] = color


def _rgb(image: Any) -> np.ndarray:
    a = as_array(image, "image")
    if a.dtype != np.bool_ and a.dtype.kind not in "uif":
        raise InvalidDtypeError(f"image: expected a bool, integer or float image, got dtype {a.dtype}")
    if a.ndim == 2:
        a = np.repeat(a[..., None], 3, axis=2)
    if a.ndim != 3 or a.shape[2] not in (3, 4):
        raise InvalidInputError(f"image: expected (H, W), (H, W, 3) or (H, W, 4), got shape {a.shape}")
    a = a[..., :3]
    if a.dtype == np.bool_:
        return a.astype(np.uint8) * 255
    if a.dtype.kind == "f":
        return (np.clip(np.nan_to_num(a), 0, 1) * 255 + 0.5).astype(np.uint8)
    if a.dtype == np.uint16:
        return (a >> 8).astype(np.uint8)
    return np.clip(a, 0, 255).astype(np.uint8)


def overlay(image: Any, visibility: Visibility, *, sky_mask: Any = None, radius: int = 8,
            alpha: float = 0.35) -> np.ndarray:
    """The frame with each satellite drawn at its pixel, coloured by verdict.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) array_like
        The frame (or a mask).
    visibility : Visibility
        From :func:`chromaseg.gnss.classify_satellites` on this frame.
    sky_mask : (H, W) array_like of bool, optional
        Tinted blue where sky, by ``alpha``.
    radius : int
        Marker radius in pixels, in [1, 200].
    alpha : float
        Tint opacity, in [0, 1].

    Returns
    -------
    (H, W, 3) ndarray of uint8

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        A bad image, mask, visibility or parameter.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.gnss import RadialCamera, classify_satellites
    >>> from chromaseg.gnss.plot import overlay
    >>> cam = RadialCamera.from_lens_circle(50.0, 50.0, 45.0, width=101, height=101)
    >>> v = classify_satellites(np.ones((101, 101), bool), cam, [[0.0, 90.0]])
    >>> overlay(np.zeros((101, 101, 3), np.uint8), v)[50, 50].tolist()
    [0, 200, 0]
    """
    img = _rgb(image)
    instance_param("visibility", visibility, Visibility, allow_none=False)
    r = integer("radius", radius, 1, 200)
    alpha = real("alpha", alpha, 0.0, 1.0)
    m = mask_array(sky_mask, img.shape[:2], "sky_mask")
    if m is not None:
        tint = np.array([60, 120, 255], np.float64)
        img = img.astype(np.float64)
        img[m] = img[m] * (1 - alpha) + tint * alpha
        img = (img + 0.5).astype(np.uint8)
    for x, y, v in zip(visibility.x.tolist(), visibility.y.tolist(), visibility.verdict.tolist()):
        if v == "outside":
            continue
        _disc(img, x, y, r, (255, 255, 255))
        _disc(img, x, y, r - 2, VERDICT_COLORS[v])
    return img


def sky_plot(satellites: Satellites, visibility: Visibility | None = None, *, skyline: Skyline | None = None,
             size: int = 512) -> np.ndarray:
    """A polar sky plot as receivers draw it: north up, east right (a map
    view, the mirror image of an upward camera's frame), elevation rings
    every 30 degrees, azimuth spokes every 30, the skyline filled grey,
    satellites coloured by verdict (:data:`VERDICT_COLORS`).

    Radius ``(90 - el) / 90 * R`` (equidistant), ``x = c + r sin az``,
    ``y = c - r cos az``.

    Parameters
    ----------
    satellites : Satellites
    visibility : Visibility, optional
        Verdicts of the satellites (same length); grey "outside" if None.
    skyline : Skyline, optional
    size : int
        Image side in pixels, in [64, 4096].

    Returns
    -------
    (size, size, 3) ndarray of uint8

    Raises
    ------
    InvalidInputError
        Wrong objects, a visibility of another length, a bad size.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.gnss import Satellites
    >>> from chromaseg.gnss.plot import sky_plot
    >>> s = Satellites.from_arrays(time=np.datetime64("2021-10-15"), system=["G"], prn=[1],
    ...                            azimuth=[90.0], elevation=[0.0])
    >>> img = sky_plot(s, size=101)
    >>> img.shape, img[50, 95].tolist()    # the satellite at the east horizon
    ((101, 101, 3), [128, 128, 128])
    """
    instance_param("satellites", satellites, Satellites, allow_none=False)
    instance_param("visibility", visibility, Visibility)
    instance_param("skyline", skyline, Skyline)
    n = integer("size", size, 64, 4096)
    img = np.full((n, n, 3), 255, np.uint8)
    c = (n - 1) / 2.0
    rr = c - 5
    yy, xx = np.mgrid[0:n, 0:n]
    dx, dy = xx - c, c - yy
    rad = np.hypot(dx, dy)
    az = np.degrees(np.arctan2(dx, dy)) % 360
    el = 90 - rad / rr * 90
    if skyline is not None:
        j = np.floor(az / 360 * skyline.elevation.size + 0.5).astype(np.int64) % skyline.elevation.size
        img[(el <= skyline.elevation[j]) & (el >= 0)] = (200, 200, 200)
    for ring in (0, 30, 60):
        rp = (90 - ring) / 90 * rr
        img[np.abs(rad - rp) < 0.7] = (120, 120, 120)
    for a in range(0, 360, 30):
        ang = np.abs((az - a + 180) % 360 - 180)
        img[(ang * np.pi / 180 * rad < 0.6) & (rad <= rr)] = (170, 170, 170)
    verdicts = visibility.verdict.tolist() if visibility is not None else ["outside"] * len(satellites)
    if len(verdicts) != len(satellites):
        raise InvalidInputError(f"visibility: expected {len(satellites)} verdicts, got {len(verdicts)}")
    for a_, e_, v in zip(satellites.azimuth.tolist(), satellites.elevation.tolist(), verdicts):
        if e_ < 0:
            continue
        r = (90 - e_) / 90 * rr
        x, y = c + r * np.sin(np.radians(a_)), c - r * np.cos(np.radians(a_))
        _disc(img, x, y, max(3, n // 100), VERDICT_COLORS[v])
    return img
