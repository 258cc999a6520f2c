"""Front end of :mod:`chromaseg.sky`: the lens ROI, the simplification and SRM."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from .. import _core, color, pyramid, regions
from .._validate import as_array, color_image, float_param, int_param, mask_array, unit_range
from ..errors import InvalidInputError



def lens_roi(image: Any, *, tolerance: float = 24.0, margin: int = 2, channel_axis: int = -1) -> np.ndarray:
    """Detect the lens circle of a fisheye frame: the valid-pixel ROI.

    The background outside the circle is taken from the four corners (their
    median colour: black on most cameras, white on some datasets). Pixels
    whose colour differs from it by more than ``tolerance`` (8-bit scale,
    largest channel difference) are foreground; the circle is centred on the
    foreground's extent (the longest runs of consecutive rows and columns
    holding foreground, so that isolated specks do not count) with half its
    larger side as radius, shrunk by
    ``margin`` pixels to drop the lens rim. The extent, unlike the area, is
    not fooled by sky as bright as the surround touching part of the rim. When the corners
    are not a uniform background (an ordinary, non-fisheye image), the whole
    image is the ROI.

    Parameters
    ----------
    image : (M, N, 3) array_like
        RGB image (uint8, uint16 or float in [0, 1]).
    tolerance : float
        Colour distance from the background, on the 8-bit scale.
    margin : int
        Pixels removed inside the fitted circle's edge (>= 0).
    channel_axis : int

    Returns
    -------
    (M, N) ndarray of bool

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import lens_roi
    >>> yy, xx = np.mgrid[:41, :41]
    >>> img = np.zeros((41, 41, 3), np.uint8)
    >>> img[(yy - 20) ** 2 + (xx - 20) ** 2 <= 18 ** 2] = 120
    >>> roi = lens_roi(img, margin=0)
    >>> bool(roi[20, 20]), bool(roi[0, 0]), abs(int(roi.sum()) - int(np.pi * 18 ** 2)) < 40
    (True, False, True)
    """
    a = _unit_rgb(image, channel_axis).astype(np.float32)
    margin = int_param("margin", margin, 0, 2**31)
    tolerance = float_param("tolerance", tolerance, 0.0)
    h, w = a.shape[:2]
    full = np.ones((h, w), dtype=bool)
    c = max(1, min(h, w) // 32)
    if h < 4 or w < 4:
        return full
    corners = np.concatenate(
        [a[:c, :c].reshape(-1, 3), a[:c, -c:].reshape(-1, 3), a[-c:, :c].reshape(-1, 3), a[-c:, -c:].reshape(-1, 3)]
    )
    bg = np.median(corners, axis=0)
    if np.max(np.abs(corners - bg)) > tolerance:  # corners are not one background
        return full
    fg = np.max(np.abs(a - bg), axis=2) > tolerance
    # The circle's extent: the longest run of consecutive rows (and columns)
    # holding foreground; isolated specks elsewhere form shorter runs and are
    # ignored. Extremes rather than the area: sky as bright as a white
    # surround can touch part of the rim, but the rim of an upward lens (the
    # horizon) is mostly foreground.
    r0, r1 = _longest_run(fg.any(axis=1))
    c0, c1 = _longest_run(fg.any(axis=0))
    if r1 < r0 or c1 < c0:
        return full
    cy, cx = 0.5 * (r0 + r1), 0.5 * (c0 + c1)
    r = 0.5 * max(r1 - r0, c1 - c0) - margin
    if r <= 0:
        return full
    y, x = np.ogrid[:h, :w]
    out: np.ndarray = (y - cy) ** 2 + (x - cx) ** 2 <= r * r
    return out


def _longest_run(v: np.ndarray) -> tuple[int, int]:
    """First and last index of the longest run of True in ``v`` ((0, -1) if none)."""
    d = np.diff(np.concatenate([[0], v.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    if starts.size == 0:
        return 0, -1
    i = int(np.argmax(ends - starts))
    return int(starts[i]), int(ends[i])


def _roi(roi: Any, image: np.ndarray) -> np.ndarray | None:
    """A validated ROI for a channels-last image: a mask, None or ``"auto"``."""
    if isinstance(roi, str):
        if roi != "auto":
            raise InvalidInputError(f"roi: expected a mask, None or 'auto', got {roi!r}")
        return lens_roi(image)
    m = mask_array(roi, image.shape[:2], "roi")
    if m is not None and not m.any():
        raise InvalidInputError("roi: covers no pixel")
    return m



def _unit_rgb(image: Any, channel_axis: int) -> np.ndarray:
    """The image as uint8 RGB, channels last."""
    src = as_array(image, "image")
    a = color_image(src, channel_axis)
    if a.dtype == np.uint8:
        return np.ascontiguousarray(a)
    if src.dtype == np.uint16:
        return np.ascontiguousarray((a.astype(np.uint32) * 255 + 32767) // 65535).astype(np.uint8)
    x = np.moveaxis(src, channel_axis, -1).astype(np.float64)
    unit_range(x, "image")
    return np.ascontiguousarray(np.clip(np.rint(x * 255.0), 0, 255).astype(np.uint8))


# ---------------------------------------------------- simplification and SRM


def simplify(
    image: Any,
    invariant: str | None = "affine",
    *,
    transform: Literal["exponential"] | None = "exponential",
    roi: Any = None,
    out_range: tuple[float, float] = (0.0, 255.0),
    window: int | None = None,
    channel_axis: int = -1,
) -> np.ndarray:
    """The paper's image simplification: a colour invariant, then the ET.

    Parameters
    ----------
    image : (M, N, 3) array_like
        RGB image (uint8, uint16 or float in [0, 1]).
    invariant : str or None
        One of :data:`chromaseg.color.INVARIANTS`, or None / ``"rgb"`` for
        the image itself. Default ``"affine"`` (the paper's choice, Table 3).
    transform : {"exponential", None}
        The exponential transform (:func:`chromaseg.color.exponential_transform`)
        or none.
    roi : (M, N) array_like of bool, ``"auto"`` or None
        Valid pixels (the lens circle; ``"auto"`` detects it with
        :func:`lens_roi`). Every per-image statistic (the invariant's means,
        deviations, ranks; the ET's extremes) uses only these pixels.
    out_range : (float, float)
        The ET's output range (I'_min, I'_max).
    window : int, optional
        Local window of ``affine`` / ``a1a2a3`` (see
        :func:`chromaseg.color.invariant`).
    channel_axis : int

    Returns
    -------
    (M, N, K) ndarray of float32
        K = 3, or 2 for the 2-channel invariants. With the ET the values
        lie in ``out_range``; without it, the invariant's own values (or
        the image as float32 for ``"rgb"``).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import simplify
    >>> img = np.random.default_rng(0).integers(0, 256, (8, 8, 3), dtype=np.uint8)
    >>> s = simplify(img)
    >>> s.shape, s.dtype, float(s.min()) >= 0, float(s.max()) <= 255
    ((8, 8, 3), dtype('float32'), True, True)
    """
    a = color_image(image, channel_axis)
    m = _roi(roi, a)
    if invariant is None or (isinstance(invariant, str) and invariant.lower() == "rgb"):
        src = as_array(image, "image")
        x = np.moveaxis(src, channel_axis, -1).astype(np.float32)
        if src.dtype.kind == "f":
            x = x * 255.0
        elif src.dtype == np.uint16:
            x = x / 257.0
    else:
        x = color.invariant(a, invariant, m, window=window).astype(np.float32, copy=False)
    if transform is None:
        return x
    if transform != "exponential":
        raise InvalidInputError(f"transform: expected 'exponential' or None, got {transform!r}")
    out = color.exponential_transform(x, out_range=out_range, mask=m)
    return out.astype(np.float32, copy=False)


def segment(
    image: Any,
    invariant: str | None = "affine",
    *,
    transform: Literal["exponential"] | None = "exponential",
    roi: Any = None,
    q: float = 32.0,
    min_size: int | float = 0,
    scale: int = 1,
    window: int | None = None,
    channel_axis: int = -1,
) -> regions.SRMResult:
    """Simplify (:func:`simplify`) and segment with SRM (Q = ``q``).

    The simplified image is quantised to 256 levels over ``(0, 255)`` (the
    ET's output range) -- or over its own range without the ET -- and
    segmented by :func:`chromaseg.regions.srm` with the paper's ln(6n²).
    ``min_size`` > 0 merges smaller regions into their most similar
    neighbour (SRM's ``small_regions="sorted"`` pass).

    ``scale`` = 2 or 4 (chromaseg's option) segments the simplified image
    reduced by a Gaussian pyramid (:func:`chromaseg.pyramid.pyr_down`, once
    or twice) and returns its labels repeated back to full size: SRM, the
    costliest stage, then runs on a quarter (a sixteenth) of the pixels.
    The simplification stays at full resolution: reducing the RGB frame
    first and simplifying the reduced frame is faster but scored 0.4 points
    of accuracy lower on the fisheye frames (the ET is not linear).
    ``min_size`` counts reduced pixels; the returned ``means`` are those of
    the reduced image.

    Returns
    -------
    chromaseg.regions.SRMResult

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import segment
    >>> img = np.zeros((6, 8, 3), np.uint8); img[:, 4:] = (90, 160, 230)
    >>> segment(img, invariant=None).n_regions
    2
    """
    if isinstance(scale, bool) or scale not in (1, 2, 4):
        raise InvalidInputError(f"scale: expected 1, 2 or 4, got {scale!r}")
    s = simplify(image, invariant, transform=transform, roi=roi, window=window, channel_axis=channel_axis)
    h, w = s.shape[:2]
    for _ in range({1: 0, 2: 1, 4: 2}[scale]):
        s = pyramid.pyr_down(s, channel_axis=-1)
    if transform is None:
        lo, hi = float(s.min()), float(s.max())
        if hi <= lo:
            hi = lo + 1.0
        rng = (lo, hi)
    else:
        rng = (0.0, 255.0)
    kw: dict[str, Any] = {}
    if min_size:
        kw = {"min_size": min_size, "small_regions": "sorted"}
    seg = regions.srm(s, q, data_range=rng, **kw)
    if scale == 1:
        return seg
    lab = np.repeat(np.repeat(seg.labels, scale, axis=0), scale, axis=1)[:h, :w]
    return regions.SRMResult(labels=np.ascontiguousarray(lab), means=seg.means)


def _segment_u8(
    rgb: np.ndarray,
    roi: np.ndarray | None,
    invariant: str | None,
    transform: str | None,
    q: float,
    min_size: int | float,
    scale: int,
    window: int | None,
) -> regions.SRMResult:
    """:func:`segment` of an already validated frame, natively: ``rgb`` is
    C-contiguous uint8 (M, N, 3), ``roi`` None or a C-contiguous bool mask
    with a valid pixel, the options as :class:`SkyClassifier` checked them
    (``invariant`` lower-case, never ``"rgb"``). Same labels and means as
    :func:`segment` (``_core.sky_front_end`` computes the simplification,
    reduction and quantisation bit for bit as the stages do)."""
    h, w = rgb.shape[:2]
    levels = _core.sky_front_end(rgb, roi, invariant, window, transform == "exponential", scale)
    if isinstance(min_size, (float, np.floating)) and not float(min_size).is_integer():
        min_pixels = int(np.floor(float(min_size) * levels.shape[0] * levels.shape[1]))
    else:
        min_pixels = int(min_size)
    small = "sorted" if min_pixels else "nielsen"
    labels, means = _core.srm(levels, float(q), 256, "paper", 1.0, False, "fiji", min_pixels, small)
    if scale != 1:
        labels = _core.sky_upsample_labels(labels, scale, h, w)
    return regions.SRMResult(labels=labels, means=means)
