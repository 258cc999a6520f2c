"""Colour edges and straight lines (algorithm sheet J).

* :func:`di_zenzo` — the Di Zenzo colour gradient (edge strength and
  direction of a multi-channel image), optionally only inside a mask;
* :func:`color_canny` — thin colour edges: non-maximum suppression along
  the Di Zenzo direction, then hysteresis;
* :func:`hough_line`, :func:`hough_line_points` — the standard Hough
  transform for lines, bit-identical to :func:`skimage.transform.hough_line`,
  with optional oriented voting; :func:`hough_line_peaks` — scikit-image's
  peak picking, quirks included;
* :func:`fit_line`, :func:`refine_line` — robust total least-squares line
  fitting and the refinement of a Hough line with its segment.

Coordinates: images are ``(M, N)``; ``x`` is the column and ``y`` the row
(pointing down), origin at the top-left pixel. A line is
``rho = x * cos(theta) + y * sin(theta)`` with ``theta`` in
``[-pi/2, pi/2)`` (scikit-image's convention; on screen ``theta`` turns
clockwise). Point lists are ``(K, 2)`` arrays of ``(row, col)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from . import _core
from ._validate import (
    _describe,
    as_array,
    channels_last,
    choice_param,
    float_param,
    int_param,
    mask_array,
    real_array,
    sample_dtype,
)
from .errors import InvalidDtypeError, InvalidInputError

#: Most robust-fit iterations (``max_iter``).
MAX_ITER = 10_000
#: Largest point coordinate accepted by the line fits (pixels).
MAX_COORDINATE = 1e15

__all__ = [
    "di_zenzo",
    "color_canny",
    "hough_line",
    "hough_line_points",
    "hough_line_peaks",
    "LineFit",
    "RefinedLine",
    "fit_line",
    "refine_line",
    "edge_points",
]


def _image(image: Any, channel_axis: int | None) -> np.ndarray:
    arr = as_array(image, "image")
    a = sample_dtype(channels_last(arr, channel_axis), "image", unit_floats=False)
    if a.size == 0:
        raise InvalidInputError(f"image: the image is empty ({_describe(arr)})")
    if a.dtype.kind == "f":
        hi = float(np.max(np.abs(a)))
        if not np.isfinite(hi) or hi > MAX_SAMPLE:
            raise InvalidInputError(f"image: samples must be finite with |x| <= {MAX_SAMPLE:g}, found {hi:g}")
    return a


#: Largest raw sample magnitude of the gradient kernels: the float32 strength
#: of a Sobel tensor over 16 channels stays finite.
MAX_SAMPLE = 1e18


def _real(name: str, value: Any, *, low: float | None = 0.0, positive: bool = False) -> float:
    return float_param(name, value, 0.0 if positive else low, None, low_open=positive)


def di_zenzo(image: Any, *, mask: Any = None, channel_axis: int | None = -1) -> tuple[np.ndarray, np.ndarray]:
    """Di Zenzo colour gradient: edge strength and direction.

    Per channel, unnormalised Sobel derivatives with a replicated border;
    the tensor ``gxx = sum c_x**2``, ``gyy = sum c_y**2``,
    ``gxy = sum c_x * c_y``; the strength ``sqrt(lambda+)`` of its largest
    eigenvalue and the direction ``0.5 * atan2(2 gxy, gxx - gyy)``.

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        Any number of channels (a grey image works: then the strength is
        the Sobel gradient norm). uint8, uint16 or float; raw values are
        used (no rescaling), so the strength is in the input's units.
    mask : (M, N) array_like of bool, optional
        Compute only at these pixels (0 elsewhere). The cost is about
        proportional to the mask's area (a band of 20 % of the frame costs
        about 20 %).
    channel_axis : int or None, optional
        Channel axis of a 3-D image (keyword-only).

    Returns
    -------
    magnitude : (M, N) ndarray of float32
        ``sqrt(lambda+)``, computed in float64 and rounded once.
    direction : (M, N) ndarray of float32
        In ``(-pi/2, pi/2]`` radians: the normal of the edge in the
        ``(x = col, y = row)`` frame, i.e. the ``theta`` of a Hough line
        through it. Flat pixels give 0.

    Raises
    ------
    InvalidInputError
        Bad shape, empty image, non-finite samples or samples larger than
        :data:`MAX_SAMPLE` (1e18) in magnitude, mask of another shape.
    InvalidDtypeError
        Non-numeric image, non-boolean mask.

    Notes
    -----
    Sobel: ``s = I[y-1] + 2 I[y] + I[y+1]``, ``c_x = s[x+1] - s[x-1]``;
    ``d = I[y+1] - I[y-1]``, ``c_y = d[x-1] + 2 d[x] + d[x+1]``;
    ``lambda+ = ((gxx + gyy) + sqrt(a**2 + b**2)) / 2`` with
    ``a = gxx - gyy``, ``b = 2 gxy`` (float64, in this order). The direction
    uses a float32 arctangent within 3e-7 rad of the exact value.

    References
    ----------
    S. Di Zenzo, "A note on the gradient of a multi-image", CVGIP 33(1),
    1986, 116-125.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.edges import di_zenzo
    >>> img = np.zeros((4, 5, 3), np.uint8); img[:, 3:, 0] = 10
    >>> mag, theta = di_zenzo(img)
    >>> mag[1].tolist()
    [0.0, 0.0, 40.0, 40.0, 0.0]
    >>> float(theta[1, 2])
    0.0
    """
    a = _image(image, channel_axis)
    m = mask_array(mask, a.shape[:2])
    return _core.di_zenzo(a, m)  # type: ignore[no-any-return]


def color_canny(
    image: Any,
    low: float,
    high: float,
    *,
    mask: Any = None,
    channel_axis: int | None = -1,
) -> np.ndarray:
    """Thin colour edges (Canny on the Di Zenzo gradient).

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        As for :func:`di_zenzo`.
    low, high : float
        Hysteresis thresholds on the magnitude ``sqrt(lambda+)`` (the
        input's raw units: 0-255 for uint8; unnormalised Sobel, so a clean
        step of ``k`` levels in one channel gives ``4 k``), ``0 <= low <=
        high``.
    mask : (M, N) array_like of bool, optional
        Gradient computed on it only; edges lie inside it, eroded by one
        pixel (3 x 3).
    channel_axis : int or None, optional
        Channel axis of a 3-D image (keyword-only).

    Returns
    -------
    (M, N) ndarray of bool
        The edges.

    Raises
    ------
    InvalidInputError
        As :func:`di_zenzo`, or ``low``/``high`` negative, not finite or
        ``low > high``.

    Notes
    -----
    Non-maximum suppression is scikit-image's bilinear octant rule with the
    grey gradient replaced by the principal eigenvector ``v`` of the Di
    Zenzo tensor (``v = (r + a, b)`` if ``a >= 0`` else ``(b, r - a)``,
    ``r = sqrt(a**2 + b**2)``): along ``v`` the two neighbours on each side
    are interpolated with weight ``min(|vx|, |vy|) / max(|vx|, |vy|)`` and
    the pixel survives if both are ``<= m``. Candidates have ``m >= low``
    and ``m > 0`` and are off the image border. Hysteresis keeps survivors
    with ``m >= high`` and every survivor 8-connected to them through
    survivors. On a grey image this is exactly ``skimage.feature.canny``
    with ``sigma=0``, ``mode='nearest'``, the same thresholds and the image
    given as float64 raw values. No quantile thresholds: take
    ``np.quantile`` of :func:`di_zenzo`'s magnitude if needed.

    References
    ----------
    J. Canny, "A computational approach to edge detection", IEEE PAMI 8(6),
    1986. A. Cumani, "Edge detection in multispectral images", CVGIP:
    Graphical Models and Image Processing 53(1), 1991.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.edges import color_canny
    >>> img = np.zeros((6, 8, 3), np.uint8); img[:, 4:, 1] = 100
    >>> color_canny(img, 50, 100)[2].astype(int).tolist()
    [0, 0, 0, 1, 1, 0, 0, 0]
    """
    a = _image(image, channel_axis)
    lo = _real("low", low)
    hi = _real("high", high)
    if lo > hi:
        raise InvalidInputError(f"low: must be <= high ({hi}), got {lo}")
    m = mask_array(mask, a.shape[:2])
    return _core.color_canny(a, lo, hi, m)  # type: ignore[no-any-return]


def _theta(theta: Any) -> np.ndarray:
    if theta is None:
        return np.linspace(-np.pi / 2, np.pi / 2, 180, endpoint=False)
    t = as_array(theta, "theta")
    if t.dtype.kind not in "uif" or t.dtype == np.bool_:
        raise InvalidDtypeError(f"theta: expected real angles, got dtype {t.dtype}")
    t = np.ascontiguousarray(t, dtype=np.float64)
    if t.ndim != 1:
        raise InvalidInputError(f"theta: expected a 1-D array of angles, got {_describe(t)}")
    if not np.all(np.isfinite(t)):
        raise InvalidInputError("theta: angles must be finite")
    return t


def _dists(shape: tuple[int, int]) -> np.ndarray:
    d = int(np.ceil(np.sqrt(float(shape[0]) ** 2 + float(shape[1]) ** 2)))
    return np.linspace(-d, d, 2 * d + 1)


def hough_line(
    image: Any,
    theta: Any = None,
    *,
    orientation: Any = None,
    angle_tolerance: float = np.pi / 18,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Straight-line Hough transform, as :func:`skimage.transform.hough_line`.

    Parameters
    ----------
    image : (M, N) array_like
        Nonzero pixels are edge points.
    theta : (K,) array_like, optional
        Angles in radians. Default: 180 angles evenly spaced in
        ``[-pi/2, pi/2)``.
    orientation : (M, N) array_like, optional
        Oriented voting (O'Gorman & Clowes): the direction of each edge
        pixel's normal (e.g. :func:`di_zenzo`'s ``direction``); a pixel
        votes only for the angles within ``angle_tolerance`` of it, modulo
        pi.
    angle_tolerance : float
        Radians, used with ``orientation`` only (default pi/18 = 10 deg).

    Returns
    -------
    hspace : (2D + 1, K) ndarray of uint64
        Accumulator; ``D = ceil(hypot(M, N))``.
    angles : (K,) ndarray of float64
        ``theta``.
    dists : (2D + 1,) ndarray of float64
        ``-D .. D``.

    Raises
    ------
    InvalidInputError
        Not 2-D, empty, bad ``theta`` / ``orientation`` / tolerance.

    Notes
    -----
    Pixel ``(x = col, y = row)`` votes in bin
    ``round(cos(t) * x + sin(t) * y) + D`` (half away from zero, float64),
    with numpy's ``cos`` / ``sin`` tables: the accumulator is identical to
    scikit-image 0.26's. The work is split over blocks of 8 angles, each
    owning its columns of the accumulator, so counts do not depend on the
    number of threads.

    References
    ----------
    R. O. Duda, P. E. Hart, "Use of the Hough transformation to detect
    lines and curves in pictures", CACM 15(1), 1972. F. O'Gorman,
    M. B. Clowes, "Finding picture edges through collinearity of feature
    points", IEEE Trans. Computers 25(4), 1976.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.edges import hough_line
    >>> img = np.zeros((10, 10), bool); img[4, :] = True
    >>> h, angles, dists = hough_line(img)
    >>> i, j = np.unravel_index(np.argmax(h), h.shape)
    >>> int(h[i, j]), float(dists[i]), round(float(angles[j]), 4)
    (10, -4.0, -1.5708)
    """
    a = as_array(image, "image")
    if a.ndim != 2:
        raise InvalidInputError(f"image: expected an (M, N) edge image, got {_describe(a)}")
    if a.size == 0:
        raise InvalidInputError(f"image: the image is empty ({_describe(a)})")
    edges = np.ascontiguousarray(a != 0)
    t = _theta(theta)
    o = None
    tol = 0.0
    if orientation is not None:
        o = _orientation(orientation, a.shape)
        tol = _real("angle_tolerance", angle_tolerance)
    h = _core.hough_line(edges, t, np.cos(t), np.sin(t), o, tol)
    return h, t, _dists(a.shape)


def _orientation(orientation: Any, shape: tuple[int, ...]) -> np.ndarray:
    o = as_array(orientation, "orientation")
    if o.dtype.kind not in "uif" or o.dtype == np.bool_:
        raise InvalidDtypeError(f"orientation: expected real angles, got dtype {o.dtype}")
    if o.shape != tuple(shape):
        raise InvalidInputError(f"orientation: expected shape {tuple(shape)}, got {o.shape}")
    o = np.ascontiguousarray(o, dtype=np.float32)
    if not np.all(np.isfinite(o)):
        raise InvalidInputError("orientation: angles must be finite")
    return o


def hough_line_points(
    rows: Any,
    cols: Any,
    shape: tuple[int, int],
    theta: Any = None,
    *,
    orientation: Any = None,
    angle_tolerance: float = np.pi / 18,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`hough_line` of a point list, without building an edge image.

    Parameters
    ----------
    rows, cols : (P,) array_like of int
        Edge point coordinates, inside ``shape``. The accumulator does not
        depend on their order.
    shape : (int, int)
        Image size ``(M, N)``, which sets ``D = ceil(hypot(M, N))``.
    theta, angle_tolerance
        As :func:`hough_line`.
    orientation : (P,) array_like, optional
        One direction per point (oriented voting).

    Returns
    -------
    hspace, angles, dists
        As :func:`hough_line`.

    Raises
    ------
    InvalidInputError
        Mismatched lengths, points outside the image, bad shape.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.edges import hough_line_points
    >>> h, a, d = hough_line_points([0, 1, 2], [3, 3, 3], (5, 6))
    >>> int(h[np.searchsorted(d, 3.0), 90])
    3
    """
    if (
        not isinstance(shape, (tuple, list))
        or len(shape) != 2
        or not all(isinstance(s, (int, np.integer)) and not isinstance(s, bool) and s > 0 for s in shape)
    ):
        raise InvalidInputError(f"shape: expected two positive ints (M, N), got {shape!r}")
    shp = (int(shape[0]), int(shape[1]))
    r = _coords(rows, "rows")
    c = _coords(cols, "cols")
    if r.shape != c.shape:
        raise InvalidInputError(f"rows: rows and cols must have the same length, got {r.size} and {c.size}")
    t = _theta(theta)
    o = None
    tol = 0.0
    if orientation is not None:
        o = _orientation(orientation, r.shape)
        tol = _real("angle_tolerance", angle_tolerance)
    h = _core.hough_line_points(r, c, shp, t, np.cos(t), np.sin(t), o, tol)
    return h, t, _dists(shp)


def _coords(v: Any, name: str) -> np.ndarray:
    a = as_array(v, name)
    if a.ndim != 1:
        raise InvalidInputError(f"{name}: expected a 1-D array, got {_describe(a)}")
    if a.size and (a.dtype.kind not in "ui" or a.dtype == np.bool_):
        raise InvalidDtypeError(f"{name}: expected integer coordinates, got dtype {a.dtype}")
    return np.ascontiguousarray(a, dtype=np.int64)


def hough_line_peaks(
    hspace: Any,
    angles: Any,
    dists: Any,
    *,
    min_distance: int = 9,
    min_angle: int = 10,
    threshold: float | None = None,
    num_peaks: float = np.inf,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Peaks of a Hough accumulator, as :func:`skimage.transform.hough_line_peaks`.

    Parameters
    ----------
    hspace : (P, K) array_like of non-negative int
        An accumulator (e.g. from :func:`hough_line`).
    angles : (K,) array_like
        Its angles.
    dists : (P,) array_like
        Its distances.
    min_distance : int
        Half-size of the suppression window along the distances (default 9).
    min_angle : int
        Half-size along the angles, in bins (default 10; clipped to K).
    threshold : float, optional
        Peaks must exceed it; default ``0.5 * hspace.max()``.
    num_peaks : int, optional
        Keep at most this many (the largest).

    Returns
    -------
    accum : ndarray
        Peak values (uint64; float64 when there is no peak at all, as
        scikit-image returns).
    angles, dists : ndarray of float64
        Angle and distance of each peak.

    Raises
    ------
    InvalidInputError
        Bad shapes or parameters.

    Notes
    -----
    A faithful port of scikit-image 0.26's ``_prominent_peaks``, quirks
    included: candidates are the pixels equal to the separable maximum
    filter (zero padding) and above the threshold, grouped in 8-connected
    components represented by their centroid rounded half to even; they are
    visited by decreasing maximum (equal maxima: later component first),
    each reading the filtered accumulator at its centroid as modified by
    the earlier visits; a peak zeroes its window, except distance row 0,
    with the angle axis wrapped onto ``rows - i``. With more than
    ``num_peaks`` peaks, the largest are kept with ``np.argsort`` exactly as
    scikit-image does (so equal values come out in numpy's order).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.edges import hough_line, hough_line_peaks
    >>> img = np.zeros((40, 40), bool); img[10, :] = True; img[:, 25] = True
    >>> acc, a, d = hough_line_peaks(*hough_line(img))
    >>> sorted(zip(np.round(a, 3).tolist(), d.tolist()))
    [(-1.571, -10.0), (0.0, 25.0)]
    """
    h = as_array(hspace, "hspace")
    if h.ndim != 2:
        raise InvalidInputError(f"hspace: expected a 2-D accumulator, got {_describe(h)}")
    if h.dtype.kind not in "ui" or h.dtype == np.bool_:
        raise InvalidDtypeError(f"hspace: expected an integer accumulator, got dtype {h.dtype}")
    if h.dtype.kind == "i" and h.size and h.min() < 0:
        raise InvalidInputError("hspace: counts must be >= 0")
    h = np.ascontiguousarray(h, dtype=np.uint64)
    ang = np.asarray(as_array(angles, "angles"))
    dst = np.asarray(as_array(dists, "dists"))
    if ang.shape != (h.shape[1],) or dst.shape != (h.shape[0],):
        raise InvalidInputError(
            f"angles, dists: expected shapes ({h.shape[1]},) and ({h.shape[0]},) to match hspace {h.shape}, "
            f"got {ang.shape} and {dst.shape}"
        )
    if not (np.issubdtype(ang.dtype, np.number) and np.issubdtype(dst.dtype, np.number)) or ang.dtype.kind == "c" \
            or dst.dtype.kind == "c" or not (np.isfinite(ang).all() and np.isfinite(dst).all()):
        raise InvalidInputError("angles, dists: expected finite real values")
    # Windows wider than the accumulator cover all of it: clamp (same result).
    md = min(int_param("min_distance", min_distance, 0, 2**31 - 1), h.shape[0])
    ma = min(int_param("min_angle", min_angle, 0, 2**31 - 1), h.shape[1])
    thr = None if threshold is None else _real("threshold", threshold, low=None)
    if isinstance(num_peaks, bool):
        raise InvalidInputError(f"num_peaks: expected an int >= 0 or inf, got {num_peaks!r}")
    if isinstance(num_peaks, (float, np.floating)) and num_peaks == np.inf:
        npk = None
    else:
        npk = int_param("num_peaks", num_peaks, 0)
    vals, di, ai = _core.hough_line_peaks(h, md, ma, thr, None)
    if vals.size == 0:
        return np.array([]), np.array([]), np.array([])
    if npk is not None and npk < vals.size:
        # numpy's own (unstable) argsort, as scikit-image truncates: equal
        # values come out in exactly its order.
        idx = np.argsort(vals)[::-1][:npk]
        vals, di, ai = vals[idx], di[idx], ai[idx]
        if vals.size == 0:
            return vals, np.array([]), np.array([])
    return vals, ang[ai], dst[di]


@dataclass(frozen=True)
class LineFit:
    """A fitted line (see :func:`fit_line`).

    Attributes
    ----------
    point : tuple of float
        ``(row, col)`` of the weighted centroid, a point of the line.
    direction : tuple of float
        Unit ``(d_row, d_col) = (cos(theta), -sin(theta))``: pointing down
        the image, or to the right for a horizontal line.
    rho, theta : float
        ``rho = x cos(theta) + y sin(theta)``, ``theta`` in ``[-pi/2, pi/2)``.
    weights : (K,) ndarray of float64
        Final robust weight of each point in ``[0, 1]`` (1 for ``"l2"``).
    rms : float
        Weighted rms distance to the line with the final weights.
    n_inliers : int
        Points within the loss's cut-off (``1.345 * scale`` Huber,
        ``4.685 * scale`` Tukey; all points for ``"l2"``).
    scale : float
        The scale of the last iteration (px; 0 for ``"l2"``).
    iterations : int
        IRLS refits done.
    """

    point: tuple[float, float]
    direction: tuple[float, float]
    rho: float
    theta: float
    weights: np.ndarray
    rms: float
    n_inliers: int
    scale: float
    iterations: int


@dataclass(frozen=True)
class RefinedLine:
    """A Hough line refined by :func:`refine_line`.

    Attributes
    ----------
    fit : LineFit
        The robust fit of the points within ``epsilon`` of the Hough line.
    start, end : tuple of float
        ``(row, col)`` ends of the segment: the extreme projections onto
        the refined line of its inliers, ``start`` first along
        ``fit.direction``.
    n_inliers : int
        Points within ``epsilon`` of the refined line.
    inliers : (K,) ndarray of bool
        Which points those are.
    """

    fit: LineFit
    start: tuple[float, float]
    end: tuple[float, float]
    n_inliers: int
    inliers: np.ndarray

    @property
    def rho(self) -> float:
        """``fit.rho``."""
        return self.fit.rho

    @property
    def theta(self) -> float:
        """``fit.theta``."""
        return self.fit.theta

    @property
    def length(self) -> float:
        """Segment length in pixels."""
        return float(np.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1]))


def _fit_from(d: dict[str, Any]) -> LineFit:
    return LineFit(
        point=(float(d["point"][0]), float(d["point"][1])),
        direction=(float(d["direction"][0]), float(d["direction"][1])),
        rho=float(d["rho"]),
        theta=float(d["theta"]),
        weights=d["weights"],
        rms=float(d["rms"]),
        n_inliers=int(d["n_inliers"]),
        scale=float(d["scale"]),
        iterations=int(d["iterations"]),
    )


def _points(points: Any) -> np.ndarray:
    p = as_array(points, "points")
    if p.ndim != 2 or p.shape[1] != 2:
        raise InvalidInputError(f"points: expected a (K, 2) array of (row, col), got {_describe(p)}")
    if p.dtype.kind not in "uif" or p.dtype == np.bool_:
        raise InvalidDtypeError(f"points: expected real coordinates, got dtype {p.dtype}")
    p = np.ascontiguousarray(p, dtype=np.float64)
    if not np.all(np.isfinite(p)) or (p.size and np.abs(p).max() > MAX_COORDINATE):
        raise InvalidInputError(f"points: coordinates must be finite, of magnitude <= {MAX_COORDINATE:g} (pixels)")
    return p


def _fit_options(loss: Any, scale: Any, max_iter: Any) -> tuple[str, float | None, int]:
    choice_param("loss", loss, ("huber", "tukey", "l2"))
    s = None if scale is None else _real("scale", scale, positive=True)
    return str(loss), s, int_param("max_iter", max_iter, 0, MAX_ITER)


def fit_line(
    points: Any,
    *,
    weights: Any = None,
    loss: Literal["huber", "tukey", "l2"] = "huber",
    scale: float | None = None,
    max_iter: int = 5,
) -> LineFit:
    """Robust total least-squares line through ``(row, col)`` points.

    Parameters
    ----------
    points : (K, 2) array_like
        ``(row, col)`` coordinates (``y = row``, ``x = col``), ``K >= 2``.
    weights : (K,) array_like, optional
        Non-negative weights.
    loss : {"huber", "tukey", "l2"}
        ``"l2"``: plain total least squares; ``"huber"`` (k = 1.345) and
        ``"tukey"`` (c = 4.685): IRLS from the l2 fit.
    scale : float, optional
        Fixed residual scale in pixels; default: ``1.4826 * median(|r|)``
        re-estimated at each iteration (floored at 1e-6 px).
    max_iter : int
        Largest number of IRLS refits (stops earlier once the line moves
        by less than 1e-12).

    Returns
    -------
    LineFit

    Raises
    ------
    InvalidInputError
        Bad shapes, fewer than 2 points, non-finite values, negative
        weights or weights summing to 0, bad loss or scale.

    Notes
    -----
    The line passes through the weighted centroid along the principal
    eigenvector of the weighted scatter matrix (angle
    ``0.5 * atan2(2 sxy, sxx - syy)``). ``loss="huber", scale=1.0`` is the
    weighting of ``cv2.fitLine(..., cv2.DIST_HUBER, 0, ...)`` (its C =
    1.345 px); ``loss="l2"`` is ``skimage.measure.LineModelND``'s fit.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.edges import fit_line
    >>> pts = np.array([[0, 0], [1, 1], [2, 2], [3, 3], [4, 4], [5, 5], [0, 5]], float)
    >>> f = fit_line(pts, loss="tukey")
    >>> round(f.theta, 6), round(f.rho, 6), f.n_inliers, f.weights.round(3).tolist()
    (-0.785398, 0.0, 6, [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0])
    """
    p = _points(points)
    w = None
    if weights is not None:
        w = real_array(weights, "weights")
        if w.shape != (p.shape[0],):
            raise InvalidInputError(f"weights: expected shape ({p.shape[0]},), got {w.shape}")
    lo, s, it = _fit_options(loss, scale, max_iter)
    return _fit_from(_core.fit_line(p, w, lo, s, it))


def refine_line(
    points: Any,
    rho: float,
    theta: float,
    *,
    epsilon: float = 1.5,
    loss: Literal["huber", "tukey", "l2"] = "huber",
    scale: float | None = None,
    max_iter: int = 5,
) -> RefinedLine | None:
    """Refine a Hough line from the edge points near it.

    Collects the points within ``epsilon`` of the line ``(rho, theta)``,
    fits them with :func:`fit_line`, and measures the segment: the points
    within ``epsilon`` of the refined line (all of ``points``), and the
    extent of their projections onto it.

    Parameters
    ----------
    points : (K, 2) array_like
        All edge points, ``(row, col)`` (e.g. :func:`edge_points`).
    rho, theta : float
        The Hough line (``rho = x cos(theta) + y sin(theta)``).
    epsilon : float
        Inlier distance in pixels (default 1.5, sheet J.3).
    loss, scale, max_iter
        As :func:`fit_line`.

    Returns
    -------
    RefinedLine or None
        None when fewer than 2 points lie within ``epsilon`` of the line.

    Raises
    ------
    InvalidInputError
        As :func:`fit_line`; non-finite ``rho``/``theta``, ``epsilon <= 0``.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.edges import refine_line
    >>> pts = np.array([[r, 5.0] for r in range(2, 10)] + [[0.0, 30.0]])
    >>> ln = refine_line(pts, 5.4, 0.02)
    >>> ln.n_inliers, round(ln.rho, 9), ln.start, ln.end
    (8, 5.0, (2.0, 5.0), (9.0, 5.0))
    """
    p = _points(points)
    lo, s, it = _fit_options(loss, scale, max_iter)
    r = _real("rho", rho, low=None)
    t = _real("theta", theta, low=None)
    e = _real("epsilon", epsilon, positive=True)
    d = _core.refine_line(p, r, t, e, lo, s, it)
    if d is None:
        return None
    return RefinedLine(
        fit=_fit_from(d),
        start=(float(d["start"][0]), float(d["start"][1])),
        end=(float(d["end"][0]), float(d["end"][1])),
        n_inliers=int(d["segment_inliers"]),
        inliers=d["inliers"],
    )


def edge_points(edges: Any) -> np.ndarray:
    """``(K, 2)`` float64 ``(row, col)`` of the nonzero pixels, raster order.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.edges import edge_points
    >>> edge_points(np.eye(2, dtype=bool)).tolist()
    [[0.0, 0.0], [1.0, 1.0]]
    """
    e = as_array(edges, "edges")
    if e.ndim != 2:
        raise InvalidInputError(f"edges: expected an (M, N) array, got {_describe(e)}")
    return np.argwhere(e).astype(np.float64)
