"""Colour kernels: purity, saturation, luminance, the high-intensity mask,
the HSI purity display, the 21 colorimetric invariants and the exponential
transform.

Conventions (see the README): images are ``(M, N, 3)`` RGB arrays with the
channel axis given by the keyword-only ``channel_axis`` (default -1); dtypes
uint8 (0-255), uint16 (0-65535) and float (0-1) are accepted. Float outputs
are float64 for float64 input and float32 otherwise. No output ever contains
NaN or infinity. The work runs in chromaseg's thread pool with the
interpreter released.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from . import _core
from ._validate import as_array, axis_param, color_image, float_param, mask_array, real_image, restore_channel_axis
from .errors import InvalidInputError

__all__ = [
    "purity",
    "saturation",
    "luminance",
    "high_intensity_mask",
    "purity_display",
    "INVARIANTS",
    "INVARIANT_CHANNELS",
    "invariant",
    "exponential_transform",
]

#: The 21 colorimetric invariants of El Merabet et al. (2017), Table 1, by
#: name, in the table's order.
INVARIANTS: tuple[str, ...] = tuple(name for name, _ in _core.invariant_names())

#: Output channel count of each invariant (2 for ``"crcb"`` and ``"o1o2"``).
INVARIANT_CHANNELS: dict[str, int] = dict(_core.invariant_names())


def purity(image: Any, *, channel_axis: int = -1) -> np.ndarray:
    """Colour purity S' = 1 - min(R, G, B) / max(R, G, B).

    The modified saturation of Doignon, Nageotte and de Mathelin (their
    eq. 2). It is 0 for achromatic (grey) pixels and 1 when a channel is 0,
    is invariant to intensity scaling, and separates chromatic from
    achromatic pixels more than the HSI saturation does (S' >= S).

    Parameters
    ----------
    image : (M, N, 3) array_like
        RGB image, uint8, uint16 or float in [0, 1].
    channel_axis : int, optional
        Axis of the colour channels (keyword-only).

    Returns
    -------
    (M, N) ndarray
        Purity in [0, 1]; float64 for float64 input, float32 otherwise.
        Black pixels (max = 0) give 0.

    Raises
    ------
    InvalidInputError
        Wrong shape or channel count, empty image, floats outside [0, 1] or NaN.
    InvalidDtypeError
        Unsupported dtype (bool, signed integers, ...).

    References
    ----------
    C. Doignon, F. Nageotte, M. de Mathelin, "Detection of grey regions in
    color images: application to the segmentation of a surgical instrument
    in robotized laparoscopy", IROS 2004.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.color import purity
    >>> purity(np.array([[[3, 6, 3], [3, 4, 5]]], dtype=np.uint8))
    array([[0.5, 0.4]], dtype=float32)
    """
    return _core.purity(color_image(image, channel_axis))


def saturation(image: Any, *, channel_axis: int = -1) -> np.ndarray:
    """HSI saturation S = 1 - 3 min(R, G, B) / (R + G + B).

    The grey-regions paper's eq. 1, given for comparison with :func:`purity`.

    Parameters
    ----------
    image : (M, N, 3) array_like
        RGB image, uint8, uint16 or float in [0, 1].
    channel_axis : int, optional
        Axis of the colour channels (keyword-only).

    Returns
    -------
    (M, N) ndarray
        Saturation in [0, 1] (float64 for float64 input, else float32);
        black pixels give 0.

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        As :func:`purity`.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.color import saturation
    >>> saturation(np.array([[[3, 6, 3]]], dtype=np.uint8))
    array([[0.25]], dtype=float32)
    """
    return _core.saturation(color_image(image, channel_axis))


def luminance(image: Any, *, channel_axis: int = -1) -> np.ndarray:
    """Luma Y = 0.299 R + 0.587 G + 0.114 B (ITU-R BT.601) on [0, 1].

    Parameters
    ----------
    image : (M, N, 3) array_like
        RGB image, uint8, uint16 or float in [0, 1].
    channel_axis : int, optional
        Axis of the colour channels (keyword-only).

    Returns
    -------
    (M, N) ndarray
        Luma on the unit scale whatever the input dtype (float64 for float64
        input, else float32).

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        As :func:`purity`.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.color import luminance
    >>> luminance(np.array([[[255, 0, 0], [255, 255, 255]]], dtype=np.uint8)).round(3)
    array([[0.299, 1.   ]], dtype=float32)
    """
    return _core.luminance(color_image(image, channel_axis))


Measure = Literal["intensity", "max", "luminance"]


def high_intensity_mask(
    image: Any,
    threshold: float = 0.9,
    *,
    measure: Measure = "intensity",
    channel_axis: int = -1,
) -> np.ndarray:
    """Pixels too bright for purity to mean anything.

    The grey-regions paper labels pixels whose intensity exceeds 90 % of full
    scale as meaningless (after Ikonomakis et al.) and leaves them out of the
    purity histogram: specular highlights on metal are white whatever the
    surface colour.

    Parameters
    ----------
    image : (M, N, 3) array_like
        RGB image, uint8, uint16 or float in [0, 1].
    threshold : float, optional
        Fraction of full scale in [0, 1]; a pixel is high-intensity when its
        brightness is strictly greater than ``threshold * full_scale``.
    measure : {"intensity", "max", "luminance"}, optional
        Brightness measure: HSI intensity (R + G + B) / 3 (default, as
        Ikonomakis et al.), HSV value max(R, G, B) (flags a pixel as soon as
        one channel clips) or BT.601 luma.
    channel_axis : int, optional
        Axis of the colour channels (keyword-only).

    Returns
    -------
    (M, N) ndarray of bool
        True for high-intensity pixels.

    Raises
    ------
    InvalidInputError
        ``threshold`` outside [0, 1], unknown ``measure``, or bad image.
    InvalidDtypeError
        Unsupported dtype.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.color import high_intensity_mask
    >>> img = np.array([[[250, 240, 235], [250, 20, 20]]], dtype=np.uint8)
    >>> high_intensity_mask(img)
    array([[ True, False]])
    >>> high_intensity_mask(img, measure="max")
    array([[ True,  True]])
    """
    img = color_image(image, channel_axis)
    return _core.high_intensity_mask(img, float_param("threshold", threshold, 0.0, 1.0), measure)


def purity_display(image: Any, *, channel_axis: int = -1) -> np.ndarray:
    """The image with its HSI saturation S replaced by the purity S'.

    Reproduces the grey-regions paper's Fig. 2: RGB to HSI, S replaced by
    S', back to RGB. For fixed hue and intensity the HSI inverse is affine in
    S, so the round trip is computed exactly as ``I + (S'/S) (C - I)``;
    achromatic pixels are unchanged. Because S' >= S some colours leave the
    RGB cube: channels are clipped to the valid range (which can shift the
    hue of those pixels). Integer outputs are rounded half up.

    Parameters
    ----------
    image : (M, N, 3) array_like
        RGB image, uint8, uint16 or float in [0, 1].
    channel_axis : int, optional
        Axis of the colour channels (keyword-only); the output keeps it.

    Returns
    -------
    ndarray
        Same shape and dtype as ``image`` (float16 is computed in float32).

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        As :func:`purity`.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.color import purity_display
    >>> purity_display(np.array([[[128, 128, 128], [200, 100, 100]]], dtype=np.uint8))
    array([[[128, 128, 128],
            [255,  67,  67]]], dtype=uint8)
    """
    a = as_array(image, "image")
    out = _core.purity_display(color_image(a, channel_axis))
    if a.dtype == np.float16:
        out = out.astype(np.float16)
    return restore_channel_axis(out, channel_axis)


def invariant(
    image: Any,
    name: str,
    mask: Any = None,
    *,
    window: int | None = None,
    offset: float = 1.0,
    tolerance: float = 1e-7,
    max_iter: int = 50,
    method: Literal["iterative", "log"] = "iterative",
    channel_axis: int = -1,
) -> np.ndarray:
    """One of the 21 colorimetric invariants of El Merabet et al. (2017).

    ``name`` is one of :data:`INVARIANTS` (the lower-case acronyms of the
    paper's Table 1). Every invariant is computed on the 8-bit scale
    (R, G, B in [0, 255]) whatever the input dtype, so a uint8 image and the
    same image as floats in [0, 1] give the same values.

    ===============  ======================================================  =========
    name             definition                                              scope
    ===============  ======================================================  =========
    affine           (C - mean) / std per channel; std = 0 gives 0            image or window
    greyworld        C / mean(C); mean = 0 gives 0                           image
    rgb_rank         #{q valid : C(q) <= C(p)} / N, per channel              image
    ccci             4-neighbour Laplacian of ln(C + offset)                 3x3
    maxrgb           C / max(C); max = 0 gives 0                             image
    chromaticity     C / (R + G + B); black gives 1/3                        pixel
    comprehensive    Finlayson-Schiele-Crowley iteration (or ``method="log"``)  image
    c1c2c3           atan2(R, max(G, B)), ... in [0, pi/2]                    pixel
    m1m2m3           gradient magnitude of ln((R+o)/(G+o)), ...               3x3
    l1l2l3           (R-G)^2 / D, ... ; grey gives 1/3                        pixel
    l4l5l6           |R-G| / D1, ... ; grey gives 1/3 (provisional)           pixel
    c4c5c6           c1c2c3 of the greyworld-normalised image (chromaseg's)  image
    crcgcb           R - Y, G - Y, B - Y with BT.601 Y (provisional)          pixel
    m4m5m6           signed horizontal central difference of the m1m2m3
                     log ratios (chromaseg's)                                 3x3
    a1a2a3           atan2(G', R'), atan2(B', G'), atan2(R', B') of the
                     affine-normalised image (chromaseg's)                   image or window
    l2               C / sqrt(R^2 + G^2 + B^2); black gives 1/sqrt(3)         pixel
    mintensity       C / max(R, G, B); black gives 0                          pixel
    hsl              (H, S, L) of the HLS double hexcone, in [0, 1]          pixel
    crcb             (Cr, Cb) of full-range BT.601 YCbCr (2 channels)         pixel
    o1o2             ((R - G)/sqrt 2, (R + G - 2B)/sqrt 6) (2 channels)       pixel
    redcoord         global per-channel z-score (provisional)                 image
    ===============  ======================================================  =========

    Six invariants are defined by no source we could reach. ``l4l5l6``,
    ``crcgcb`` and ``redcoord`` use the algorithm sheet's provisional
    candidates; ``c4c5c6``, ``m4m5m6`` and ``a1a2a3`` are chromaseg's own
    definitions, each chosen within its family so that it keeps the
    invariance its family claims: c4c5c6 is c1c2c3 made invariant to the
    illuminant colour (per-channel gains) by greyworld normalisation;
    m4m5m6 keeps the sign and direction of the cross-ratio that m1m2m3's
    gradient magnitude discards (m1m2m3 is its magnitude combined with the
    vertical difference); a1a2a3 are the angles of the affine-normalised
    colour in the RG, GB and BR planes, invariant to per-channel gain and
    offset. With ``window=None``, ``redcoord`` equals ``affine`` (the sheet's
    candidate is the global z-score; the paper's Table 1 lists reduced
    coordinates among 2-D spaces, so this definition is provisional).

    Hue (``hsl`` channel 0) is circular but is returned as a linear value:
    hues near 0 and near 1 are both red.

    Precision: per-pixel arithmetic runs in the output precision (float32
    for all but float64 input); per-image statistics are accumulated in
    float64 (exact integer histograms for uint8). float32 angles (c1c2c3,
    c4c5c6, a1a2a3) use a minimax arctangent within 3.1e-7 rad of the
    correctly rounded value; float64 results use the C library.

    Parameters
    ----------
    image : (M, N, 3) array_like
        RGB image, uint8, uint16 or float in [0, 1].
    name : str
        Invariant name, one of :data:`INVARIANTS` (case-insensitive).
    mask : (M, N) array_like of bool, optional
        Valid pixels (e.g. a fisheye lens circle). Per-image statistics
        (means, deviations, maxima, ranks, the comprehensive sums) use only
        these; pixels outside are transformed with the same statistics.
        Integer masks count nonzero as valid.
    window : odd int, optional
        ``affine`` and ``a1a2a3`` only: size of a local square window for the
        mean and deviation (clipped at the border, valid pixels only); None
        (default) uses the whole image. A window whose variance is below
        1e-9 counts as flat (output 0).
    offset : float, optional
        Added before logarithms (``ccci``, ``m1m2m3``, ``m4m5m6``), on the
        8-bit scale; must be > 0.
    tolerance, max_iter : float, int, optional
        ``comprehensive``: stop when no value changes by more than
        ``tolerance``, or after ``max_iter`` iterations.
    method : {"iterative", "log"}, optional
        ``comprehensive``: the iterative Finlayson-Schiele-Crowley form
        (default) or the log-domain form of Finlayson and Xu as in Kovesi's
        ``logcolournormalization.m`` (unit scale, clipped to [0, 1]).
    channel_axis : int, optional
        Axis of the colour channels (keyword-only); the output puts its
        channels on the same axis.

    Returns
    -------
    ndarray
        ``(M, N, K)`` with K = :data:`INVARIANT_CHANNELS` [name]; float64 for
        float64 input, float32 otherwise; always finite.

    Raises
    ------
    InvalidInputError
        Unknown name (the message lists the valid ones), bad image, mask of
        the wrong shape or all False, even or zero ``window``,
        ``offset <= 0``, bad ``tolerance`` / ``max_iter`` / ``method``.
    InvalidDtypeError
        Unsupported image or mask dtype.

    References
    ----------
    Y. El Merabet, Y. Ruichek et al., "Sky / not-sky region classification
    from fisheye images", Neurocomputing 265 (2017) 28-41, Table 1.
    T. Gevers, A. Smeulders, "Color-based object recognition", Pattern
    Recognition 32 (1999) (c1c2c3, l1l2l3, m1m2m3).
    G. Finlayson, B. Schiele, J. Crowley, "Comprehensive colour image
    normalization", ECCV 1998.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.color import invariant
    >>> img = np.array([[[200, 100, 0], [0, 0, 0]]], dtype=np.uint8)
    >>> invariant(img, "chromaticity").round(4)
    array([[[0.6667, 0.3333, 0.    ],
            [0.3333, 0.3333, 0.3333]]], dtype=float32)
    >>> invariant(img, "o1o2").shape
    (1, 2, 2)
    """
    if not isinstance(name, str):
        raise InvalidInputError(f"name: expected an invariant name (str), got {type(name).__name__}")
    a = color_image(image, channel_axis)
    m = mask_array(mask, a.shape[:2])
    if window is not None:
        window = _positive_int(window, "window")
    out = _core.invariant(
        a,
        name,
        mask=m,
        window=window,
        offset=float_param("offset", offset),
        tolerance=float_param("tolerance", tolerance),
        max_iter=_positive_int(max_iter, "max_iter"),
        method=method,
    )
    return restore_channel_axis(out, channel_axis)


def _positive_int(v: Any, name: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise InvalidInputError(f"{name}: expected an int, got {v!r}")
    if v < 1:
        raise InvalidInputError(f"{name}: must be >= 1, got {v}")
    return int(v)


def exponential_transform(
    image: Any,
    *,
    out_range: tuple[float, float] = (0.0, 255.0),
    mask: Any = None,
    percentiles: tuple[float, float] | None = None,
    channel_axis: int = -1,
) -> np.ndarray:
    """The exponential transform (ET) of El Merabet et al. (2017), eq. 1.

    Per channel, ``I' = exp(chi / xi) - 1 + I'_min`` with
    ``chi = I - I_min`` and ``xi = (I_max - I_min) / ln(I'_max - I'_min + 1)``,
    where I_min and I_max are the channel's extremes over the valid pixels.
    The map is convex and increasing: it compresses dark values and
    stretches bright ones (the sky), so that SRM merges less of the bright
    detail. Paired with an invariant, it is the paper's image simplification.

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        Real-valued image (an invariant's output, or any integer or float
        image); any finite values.
    out_range : (float, float), optional
        (I'_min, I'_max); the default (0, 255) feeds SRM with 256 levels.
    mask : (M, N) array_like of bool, optional
        Valid pixels for I_min and I_max. Values outside the valid range
        (outside the mask or beyond the percentiles) are clipped to it.
    percentiles : (float, float), optional
        Robust variant: I_min and I_max are these percentiles (in percent,
        numpy's linear interpolation) of each channel's valid values.
    channel_axis : int, optional
        Axis of the channels of a 3-D image (keyword-only); ignored for 2-D.

    Returns
    -------
    ndarray
        Same shape as ``image``, values in ``out_range``; float64 for float64
        (or >16-bit integer) input, float32 otherwise. A flat channel maps to
        I'_min. float32 results are computed in float32 with a vectorised
        exponential (within 2.5e-7 relative of the exact value).

    Raises
    ------
    InvalidInputError
        ``out_range`` not increasing, bad ``percentiles``, NaN or infinite
        values, bad mask, empty image.
    InvalidDtypeError
        Non-real dtype (bool, complex, object).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.color import exponential_transform
    >>> exponential_transform(np.array([[0.0, 0.5, 1.0]]))
    array([[  0.,  15., 255.]])
    """
    arr = as_array(image, "image")
    if arr.ndim == 3:
        arr = np.moveaxis(arr, axis_param(channel_axis), -1)
    a, two_d = real_image(arr)
    lo, hi = _pair(out_range, "out_range")
    pct = None if percentiles is None else _pair(percentiles, "percentiles")
    m = mask_array(mask, a.shape[:2])
    out = _core.exponential_transform(a, out_min=lo, out_max=hi, mask=m, percentiles=pct)
    if two_d:
        return out[:, :, 0]
    return restore_channel_axis(out, channel_axis)


def _pair(v: Any, name: str) -> tuple[float, float]:
    if not isinstance(v, (tuple, list, np.ndarray)) or len(v) != 2:
        raise InvalidInputError(f"{name}: expected a pair of numbers, got {v!r}")
    return float_param(name, v[0]), float_param(name, v[1])
