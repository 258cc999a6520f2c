"""Filters: Lee's sigma filter, and binary morphology on ``(M, N)`` boolean
masks (erosion, dilation, the boundary band).

Images are ``(M, N)`` or ``(M, N, C)`` arrays (keyword-only ``channel_axis``
for other layouts), uint8 (0-255), uint16 (0-65535) or float (0-1); outputs
have the input's shape and dtype. The work runs in chromaseg's thread pool
with the interpreter released.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from . import _core
from ._validate import (
    as_array,
    channels_last,
    choice_param,
    float_param,
    int_param,
    restore_channel_axis,
    sample_dtype,
)
from .errors import InvalidDtypeError, InvalidInputError

#: Most ``iterations`` of :func:`sigma_filter`.
MAX_ITERATIONS = 100
#: Largest ``size`` of :func:`median_filter`.
MAX_MEDIAN_SIZE = 255

__all__ = ["sigma_filter", "gaussian_blur", "median_filter", "binary_erosion", "binary_dilation", "boundary_band"]


def sigma_filter(
    image: Any,
    half_window: int = 6,
    sigma: float = 8.0,
    *,
    range_factor: float = 2.0,
    min_fraction: float = 0.09,
    min_count: int | None = None,
    fallback: Literal["keep", "neighbour_mean"] = "keep",
    iterations: int = 1,
    channel_axis: int | None = -1,
) -> np.ndarray:
    """Lee's sigma filter, channel by channel.

    Each pixel p becomes the mean of the pixels q of its
    ``(2w+1) × (2w+1)`` window with ``|I(q) - I(p)| <= range_factor * sigma``
    (p included), when there are enough of them; otherwise the fallback
    applies. The window is truncated at the image border (no padding: a
    padded value would count as in range).

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        uint8, uint16 or float in [0, 1].
    half_window : int
        w; the window is (2w+1) × (2w+1). Default 6 (13 × 13, the
        grey-regions paper). Values past M + N are clamped to it (the
        window is truncated at the border, so the result is the same).
    sigma : float
        Noise standard deviation on the 8-bit scale (0-255) whatever the
        dtype. Default 8 (the paper).
    range_factor : float
        Δ = range_factor · σ; 2 is Lee's two-sigma range.
    min_fraction : float
        The mean is taken when the in-range pixels are at least this
        fraction of the (truncated) window, the centre included. Default
        0.09 (the paper's "9 %" read as Lee's small count; see the algorithm
        sheet's decisions).
    min_count : int, optional
        Instead of ``min_fraction``: at least this many in-range pixels
        besides the centre (Lee's K).
    fallback : {"keep", "neighbour_mean"}
        ``"keep"`` leaves the pixel (the paper); ``"neighbour_mean"`` takes
        the mean of its in-image 8-neighbours (Lee's spot-noise rule; see
        Notes for WhiteboxTools).
    iterations : int
        Number of passes, 0 to :data:`MAX_ITERATIONS` (100).
    channel_axis : int or None, optional
        Channel axis of a 3-D image (keyword-only).

    Returns
    -------
    ndarray
        Same shape and dtype as ``image``; integer means are rounded half up.

    Notes
    -----
    Two exact kernels serve uint8 images, chosen by a cost model measured
    on x86-64 (both give identical results): for small windows a direct
    scan of the (2w+1)² offsets vectorised over 32 (AVX2) or 16 (SSE2)
    pixels of a row, exact while Δ = ⌊range_factor · sigma⌋ ≤ 126 (about
    0.6 ms for a 640×480 channel with w = 6 on two cores); for large windows
    sliding column histograms (Huang 1979; Perreault & Hébert 2007), whose
    work per pixel does not grow with the window. Other dtypes and other
    platforms use the direct scalar loop (uint16, float) or the histograms
    (uint8).

    WhiteboxTools' ``LeeSigmaFilter`` (filter size ``2w+1``, ``sigma``,
    ``m``) uses the range ``[z - sigma, z + sigma]`` and accepts the mean
    when more than ``m`` pixels (centre included) are in range, else takes
    the mean of the 8 immediate in-image neighbours. It is reproduced,
    rounded half up to the input dtype, by
    ``sigma_filter(image, w, sigma, range_factor=1.0, min_count=m,
    fallback="neighbour_mean")``.

    References
    ----------
    J.-S. Lee, "Digital image smoothing and the sigma filter", CVGIP 24(2),
    1983, 255-269.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.filters import sigma_filter
    >>> img = np.full((5, 5), 100, np.uint8); img[2, 2] = 104; img[0, 0] = 200
    >>> out = sigma_filter(img, half_window=1)
    >>> int(out[2, 2]), int(out[0, 0])
    (100, 200)
    """
    arr = as_array(image, "image")
    two_d = arr.ndim == 2
    a = sample_dtype(channels_last(arr, channel_axis), "image", unit_floats=True)
    # The window is truncated at the border: half-widths past M + N all give
    # the whole image, so they are clamped (time never grows with the value).
    half_window = min(int_param("half_window", half_window, 0), a.shape[0] + a.shape[1])
    iterations = int_param("iterations", iterations, 0, MAX_ITERATIONS)
    if min_count is not None:
        min_count = int_param("min_count", min_count, 0, 2**31 - 1)
    sigma = float_param("sigma", sigma, 0.0)
    range_factor = float_param("range_factor", range_factor, 0.0)
    min_fraction = float_param("min_fraction", min_fraction, 0.0, 1.0)
    choice_param("fallback", fallback, ("keep", "neighbour_mean"))
    out = _core.sigma_filter(
        a,
        half_window,
        float(sigma),
        float(range_factor),
        float(min_fraction),
        min_count,
        fallback,
        iterations,
    )
    if two_d:
        return out[:, :, 0]
    return restore_channel_axis(out, -1 if channel_axis is None else channel_axis)


# ------------------------------------------------------- blur and median


def gaussian_blur(image: Any, sigma: float, *, truncate: float = 4.0, channel_axis: int | None = None) -> np.ndarray:
    """Gaussian blur with scipy's "reflect" border, channel by channel.

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        Any real dtype; the values are blurred as they are (no rescaling).
    sigma : float
        Standard deviation in pixels, the same on both axes (>= 0; 0 copies).
    truncate : float
        The kernel radius is ``int(truncate * sigma + 0.5)``, as in scipy.
    channel_axis : int or None, optional
        Channel axis of a 3-D image (keyword-only); ``None`` requires a 2-D
        image.

    Returns
    -------
    ndarray of float32
        Same shape as ``image``. Unlike :func:`sigma_filter` the dtype is
        always float32 (a blur of integers is not an integer; float64 input
        is computed in float32).

    Raises
    ------
    InvalidInputError
        Not 2-D / 3-D, empty, non-finite samples, a negative or non-finite
        ``sigma``, a non-positive ``truncate``, or a 3-D image without
        ``channel_axis``.
    InvalidDtypeError
        A non-numeric dtype.

    Notes
    -----
    Equal to ``scipy.ndimage.gaussian_filter(image, sigma, mode="reflect",
    truncate=truncate)`` (σ = 0 along the channel axis) to float32
    rounding: the sampled kernel ``exp(-x**2 / (2 sigma**2))`` normalised to
    sum 1, the half-sample symmetric border ``d c b a | a b c d``, repeated
    when the radius exceeds the image. Separable, vertical then horizontal
    per output row.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.filters import gaussian_blur
    >>> img = np.zeros((5, 5), np.float32); img[2, 2] = 1
    >>> out = gaussian_blur(img, 1.0)
    >>> round(float(out.sum()), 5), bool(out[2, 2] > out[2, 1] > out[2, 0])
    (1.0, True)
    """
    arr = as_array(image, "image")
    two_d = arr.ndim == 2
    a = channels_last(arr, channel_axis)
    if a.size == 0:
        raise InvalidInputError(f"image: the image is empty (shape {arr.shape})")
    a = np.ascontiguousarray(a, dtype=np.float32)
    if not np.isfinite(a).all():
        raise InvalidInputError("image: samples must be finite (found NaN or infinity)")
    out = _core.gaussian_blur_f32(a[:, :, 0] if two_d else a, _float_param("sigma", sigma), _float_param("truncate", truncate))
    if two_d:
        return out
    return restore_channel_axis(out, -1 if channel_axis is None else channel_axis)


def _float_param(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidInputError(f"{name}: expected a number, got {value!r}")
    return float(value)


def median_filter(image: Any, size: int = 3) -> np.ndarray:
    """Median over the ``size × size`` square, border replicated.

    Parameters
    ----------
    image : (M, N) array_like
        A grey image, any real dtype, finite.
    size : int
        Odd window side (>= 1; 1 copies).

    Returns
    -------
    (M, N) ndarray
        uint8, uint16 and integers of at most 16 bits keep their dtype (the
        median is one of the window's values, exact in float32); other
        input gives float32.

    Raises
    ------
    InvalidInputError
        Not a non-empty 2-D image, non-finite samples, an even or
        non-positive ``size``.
    InvalidDtypeError
        A non-numeric dtype.

    Notes
    -----
    Equal to ``scipy.ndimage.median_filter(image, size, mode="nearest")``
    (exactly, on the float32 values). Sizes 3 and 5 use branch-free min/max
    networks vectorised across columns; other sizes select the middle of the
    gathered window. ``cv2.medianBlur`` gives the same result for 3 and 5
    on float32 (it also replicates the border).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.filters import median_filter
    >>> img = np.full((4, 4), 10, np.uint8); img[1, 1] = 255
    >>> median_filter(img)[1, 1]
    np.uint8(10)
    """
    arr = as_array(image, "image")
    if arr.ndim != 2 or arr.size == 0:
        raise InvalidInputError(f"image: expected a non-empty (M, N) image, got shape {arr.shape} and dtype {arr.dtype}")
    if arr.dtype == np.bool_ or arr.dtype.kind not in "uif":
        raise InvalidDtypeError(f"image: expected an integer or float dtype, got {arr.dtype}")
    size = int_param("size", size, 1, MAX_MEDIAN_SIZE)
    if size % 2 == 0:
        raise InvalidInputError(f"size: expected an odd int >= 1, got {size}")
    keep = arr.dtype.kind in "ui" and arr.dtype.itemsize <= 2
    a = np.ascontiguousarray(arr, dtype=np.float32)
    if not keep and not np.isfinite(a).all():
        raise InvalidInputError("image: samples must be finite (found NaN or infinity)")
    out = _core.median_filter_f32(a, size)
    return out.astype(arr.dtype) if keep else out


# ------------------------------------------------------- binary morphology

_SHAPES = ("square", "cross", "disk")


def _morph_mask(mask: Any) -> np.ndarray:
    m = as_array(mask, "mask")
    if m.ndim != 2:
        raise InvalidInputError(f"mask: expected an (M, N) mask, got shape {m.shape} and dtype {m.dtype}")
    if m.dtype != np.bool_:
        if m.dtype.kind not in "uif":
            raise InvalidDtypeError(f"mask: expected a boolean or numeric array, got dtype {m.dtype}")
        m = m != 0
    return np.ascontiguousarray(m)


def _shape(shape: Any) -> str:
    if shape not in _SHAPES:
        raise InvalidInputError(f"shape: expected 'square', 'cross' or 'disk', got {shape!r}")
    return str(shape)


def binary_erosion(
    mask: Any, radius: int = 1, *, shape: Literal["square", "cross", "disk"] = "square", iterations: int = 1
) -> np.ndarray:
    """Binary erosion by a square, cross or disk of radius ``radius``.

    A pixel stays True when every pixel of the footprint centred on it is
    True; pixels outside the image count as True (they never erode).

    Parameters
    ----------
    mask : (M, N) array_like of bool
        Nonzero numbers count as True.
    radius : int
        ``"square"``: the (2r+1) × (2r+1) square (radius 1 is 3 × 3);
        ``"cross"``: the plus with arms of r pixels (OpenCV's MORPH_CROSS);
        ``"disk"``: ``dy**2 + dx**2 <= r**2`` (``skimage.morphology.disk``).
        0 is the identity.
    shape : {"square", "cross", "disk"}
    iterations : int
        Times the erosion is applied (the border rule holds at each).
        Radii above M + N and iteration counts above M + N + 1 give the
        same result as those values and are clamped to them, so time never
        grows with the value.

    Returns
    -------
    (M, N) ndarray of bool

    Raises
    ------
    InvalidInputError
        Not a non-empty 2-D mask, a negative radius, ``iterations < 1`` or
        an unknown shape.

    Notes
    -----
    Identical to ``cv2.erode(mask.view(np.uint8), kernel,
    iterations=iterations)`` with OpenCV's default border and to
    ``skimage.morphology.erosion(mask, footprint, mode="ignore")`` (the
    default of ``binary_erosion``, deprecated in scikit-image 0.26)
    applied ``iterations`` times. Rows are bit-packed, 64 pixels a word;
    a square of radius r costs O(log r) word operations per row and pass.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.filters import binary_erosion
    >>> m = np.ones((3, 5), bool); m[:, 4] = False
    >>> binary_erosion(m).astype(int)
    array([[1, 1, 1, 0, 0],
           [1, 1, 1, 0, 0],
           [1, 1, 1, 0, 0]])
    """
    m = _morph_mask(mask)
    r, it = _radius_iterations(m, radius, iterations)
    return _core.binary_morphology(m, r, _shape(shape), it, False)


def binary_dilation(
    mask: Any, radius: int = 1, *, shape: Literal["square", "cross", "disk"] = "square", iterations: int = 1
) -> np.ndarray:
    """Binary dilation by a square, cross or disk of radius ``radius``.

    A pixel becomes True when the footprint centred on it covers a True
    pixel; pixels outside the image count as False. Parameters as
    :func:`binary_erosion`.

    Parameters
    ----------
    mask : (M, N) array_like of bool
    radius : int
    shape : {"square", "cross", "disk"}
    iterations : int

    Returns
    -------
    (M, N) ndarray of bool

    Raises
    ------
    InvalidInputError
        As :func:`binary_erosion`.

    Notes
    -----
    Identical to ``cv2.dilate`` with OpenCV's default border and to
    ``skimage.morphology.dilation(mask, footprint, mode="ignore")``.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.filters import binary_dilation
    >>> m = np.zeros((3, 3), bool); m[1, 1] = True
    >>> binary_dilation(m, shape="cross").astype(int)
    array([[0, 1, 0],
           [1, 1, 1],
           [0, 1, 0]])
    """
    m = _morph_mask(mask)
    r, it = _radius_iterations(m, radius, iterations)
    return _core.binary_morphology(m, r, _shape(shape), it, True)


def _radius_iterations(m: np.ndarray, radius: Any, iterations: Any) -> tuple[int, int]:
    """Radius and iteration count, clamped to where the result stops
    changing: a footprint of radius >= M + N covers the whole mask, and after
    M + N + 1 passes of radius >= 1 every pixel has seen every other, so
    larger values give the same result (and bounded time)."""
    r = int_param("radius", radius, 0)
    it = int_param("iterations", iterations, 1)
    span = m.shape[0] + m.shape[1]
    return min(r, span), (min(it, span + 1) if r > 0 else 1)


def boundary_band(
    mask: Any, inner: int = 2, outer: int = 2, *, shape: Literal["square", "cross", "disk"] = "square"
) -> np.ndarray:
    """The band around a region's boundary: ``dilate(outer) & ~erode(inner)``.

    The grey-regions paper searches the instrument's edges in this band
    (its Fig. 1 "erosion" and "dilation", 2 iterations: the default).

    Parameters
    ----------
    mask : (M, N) array_like of bool
    inner : int
        Radius of the erosion (the band's depth inside the region).
    outer : int
        Radius of the dilation (its extent outside).
    shape : {"square", "cross", "disk"}
        Footprint of both; for squares radius r equals r iterations of the
        3 × 3 square.

    Returns
    -------
    (M, N) ndarray of bool

    Raises
    ------
    InvalidInputError
        As :func:`binary_erosion`.

    Notes
    -----
    With the border rule of :func:`binary_erosion` the image border is no
    region boundary: a mask that fills the image has an empty band.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.filters import boundary_band
    >>> m = np.zeros((1, 9), bool); m[0, :5] = True
    >>> boundary_band(m, 1, 2).astype(int)
    array([[0, 0, 0, 0, 1, 1, 1, 0, 0]])
    """
    m = _morph_mask(mask)
    span = m.shape[0] + m.shape[1]  # wider bands cover the whole mask
    i = min(int_param("inner", inner, 0), span)
    o = min(int_param("outer", outer, 0), span)
    return _core.boundary_band(m, i, o, _shape(shape))
