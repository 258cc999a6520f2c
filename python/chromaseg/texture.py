"""Texture code images: the local binary pattern (LBP) family, LDP, LPQ and SDH.

Each function maps every pixel of every channel to one or more integer
codes computed from the pixel (the centre ``g_c``) and its neighbours
``g_p``. Region descriptors are histograms of these codes over the pixels
of each region, e.g. with :func:`chromaseg.regions.code_histograms`
(``n_bins`` from the matching ``*_bins`` function).

==================  ===========================  ======  =======================================
descriptor          neighbourhood                planes  bins per plane (``n_bins``)
==================  ===========================  ======  =======================================
:func:`lbp`         circle (P, R) or 3x3 square  1       2**P; ror 2**P; uniform P+2;
                                                         nri_uniform / u2 P(P-1)+3 (59 for P=8)
:func:`cs_lbp`      circle (P, R)                1       2**(P/2) (16 for P=8)
:func:`oc_lbp`      circle (P, R)                P/4     16
:func:`ltp`         3x3 square                   2       256 (59 with ``mapping="u2"``)
:func:`iltp`        3x3 square + centre          2       512
:func:`lqp`         3x3 square                   4       256
:func:`lbp3d`       3x3 square                   4       256
:func:`ldp`         5x5 (second derivatives)     4       256
:func:`lpq`         m x m window (STFT phase)    1       256
:func:`sdh`         pixel pairs per displacement 2 each  2 * levels - 1 (63 at 32 levels)
==================  ===========================  ======  =======================================

:func:`sdh_features` gives Unser's nine scalar features of one displacement.

Conventions shared by every function:

* ``image``: ``(M, N)`` grey, or a colour image whose channel axis is
  given by the keyword-only ``channel_axis`` (default ``None``: 2-D only).
  uint8 is native; other integer dtypes must lie in 0..255; floats must be
  finite and in [0, 1] and are quantised to ``floor(255 * v + 0.5)``
  (round half up, the library's unit-float convention); bool is rejected.
* Output: grey input gives ``(M, N)`` for one code plane, else
  ``(M, N, K)``; a colour image with ``C`` channels gives
  ``(M, N, C * K)``, channel-major (plane ``c * K + k`` is code ``k`` of
  channel ``c``), so that ``code_histograms`` yields one block per
  (channel, code). dtype uint8 when every code is below 256, else uint16.
  Always full size.
* ``mode``: what neighbours outside the image read: ``"nearest"`` (the
  nearest edge pixel, default) or ``"constant"`` (0, scikit-image's LBP).
* Neighbour ``p`` of ``(r, c)`` sits at row ``r - R sin(2 pi p / P)``, column
  ``c + R cos(2 pi p / P)``: ``p = 0`` is east, counter-clockwise on screen,
  bit ``p`` weighs ``2**p``. Square neighbours follow the same order (E, NE,
  N, NW, W, SW, S, SE).
* Thresholds are on the 8-bit scale (0-255) whatever the input dtype.
* Every comparison is exact (integer arithmetic), so the tie rules stated
  in each docstring hold on flat areas.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np

from . import _core
from ._validate import int_param
from ._texture_common import image_u8 as _image_u8
from ._texture_common import mode_name as _mode
from ._texture_common import shape_out as _shape_out
from .errors import InvalidInputError

__all__ = [
    "lbp",
    "lbp_bins",
    "cs_lbp",
    "cs_lbp_bins",
    "oc_lbp",
    "oc_lbp_bins",
    "ltp",
    "ltp_bins",
    "iltp",
    "iltp_bins",
    "lqp",
    "lqp_bins",
    "lbp3d",
    "lbp3d_bins",
    "ldp",
    "ldp_bins",
    "lpq",
    "lpq_bins",
    "sdh",
    "sdh_bins",
    "sdh_features",
]

Mode = Literal["nearest", "constant"]
LbpMethod = Literal["default", "ror", "uniform", "nri_uniform", "u2"]
_METHODS = ("default", "ror", "uniform", "nri_uniform", "u2")

# ------------------------------------------------------------ validation


def _real(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidInputError(f"{name}: expected a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise InvalidInputError(f"{name}: expected a finite number, got {value!r}")
    return v


def _choice(name: str, value: Any, allowed: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in allowed:
        raise InvalidInputError(f"{name}: expected one of {', '.join(map(repr, allowed))}, got {value!r}")
    return value


def _points(P: Any, multiple: int = 1) -> int:
    p = int_param("P", P, 4, 16)
    if p % multiple:
        raise InvalidInputError(f"P: expected a multiple of {multiple} in [4, 16], got {p}")
    return p


def _radius(R: Any) -> float:
    r = _real("R", R)
    if not 0.0 < r <= 64.0:
        raise InvalidInputError(f"R: expected a radius in (0, 64], got {R!r}")
    return r


def _threshold(value: Any, name: str = "threshold") -> float:
    t = _real(name, value)
    if t < 0:
        raise InvalidInputError(f"{name}: expected a number >= 0, got {value!r}")
    return t


def _lbp_params(P: Any, R: Any, method: Any, sampling: Any, mode: Any) -> tuple[int, float, str, str, str]:
    p, r = _points(P), _radius(R)
    m = _choice("method", method, _METHODS)
    s = _choice("sampling", sampling, ("circular", "square"))
    if s == "square":
        if p != 8:
            raise InvalidInputError(f"P: square sampling needs P = 8, got {p}")
        if r != int(r):
            raise InvalidInputError(f"R: square sampling needs an integer radius, got {R!r}")
    return p, r, m, s, _choice("mode", mode, ("nearest", "constant"))


def _lqp_thresholds(thresholds: Any) -> tuple[float, float]:
    try:
        t1, t2 = thresholds
    except (TypeError, ValueError):
        raise InvalidInputError(f"thresholds: expected a pair (t1, t2), got {thresholds!r}") from None
    a, b = _real("thresholds", t1), _real("thresholds", t2)
    if not 0 < a < b:
        raise InvalidInputError(f"thresholds: expected 0 < t1 < t2, got {thresholds!r}")
    return a, b



# ------------------------------------------------------------------- LBP


def lbp(
    image: Any,
    P: int = 8,
    R: float = 1.0,
    method: LbpMethod = "default",
    *,
    sampling: Literal["circular", "square"] = "circular",
    mode: Mode = "nearest",
    channel_axis: int | None = None,
) -> np.ndarray:
    """Local binary patterns (Ojala et al.), per channel.

    ``LBP = sum_p s(g_p - g_c) 2**p`` with ``s(x) = 1`` iff ``x >= 0``, then
    the label mapping ``method``.

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        uint8, integers in 0..255, or float in [0, 1] (quantised to
        ``floor(255 v + 0.5)``).
    P : int
        Number of neighbours, 4..16 (8 for ``sampling="square"``).
    R : float
        Radius, in (0, 64] (a positive integer for square sampling).
    method : {"default", "ror", "uniform", "nri_uniform", "u2"}
        ``"default"``: the raw code, 0..2**P-1, n_bins = 2**P.
        ``"ror"``: rotation invariant, the minimum of the P circular
        rotations (values up to 2**P-1; n_bins = 2**P; 36 distinct values
        for P = 8). ``"uniform"``: riu2, the number of ones of a uniform
        code (at most 2 circular 0/1 transitions), P+1 for the others;
        0..P+1, n_bins = P+2. ``"nri_uniform"``: u2 in scikit-image's label
        order, 0..P(P-1)+2, n_bins = P(P-1)+3 (59 for P = 8). ``"u2"``: the
        same classes in the Oulu ``getmapping(P, 'u2')`` order (uniform codes
        numbered 0, 1, 2, ... by increasing code, non-uniform P(P-1)+2);
        n_bins = P(P-1)+3.
    sampling : {"circular", "square"}
        ``"circular"``: neighbours on the circle of radius R, bilinearly
        interpolated (scikit-image, Oulu ``lbp.m``). ``"square"``: the 8
        pixels at Chebyshev distance R in the 8 compass directions, no
        interpolation (R = 1: the 3x3 square; a different operator).
    mode : {"nearest", "constant"}
        Border rule: samples outside the image are the nearest edge pixel,
        or 0 (scikit-image's ``local_binary_pattern``).
    channel_axis : int or None
        Channel axis of a colour image; None (default) for a 2-D image.

    Returns
    -------
    ndarray
        ``(M, N)`` for grey input, ``(M, N, C)`` for colour; uint8 when
        n_bins <= 256, else uint16.

    Raises
    ------
    InvalidInputError
        Wrong shape, empty image, samples out of range or not finite, or a
        bad ``P``, ``R``, ``method``, ``sampling`` or ``mode``.
    InvalidDtypeError
        bool or a non-numeric dtype.

    Notes
    -----
    Ties: a neighbour equal to the centre sets its bit (``>=``). The
    interpolated samples use scikit-image's offsets (rounded to 5 decimals)
    and integer weights out of 10**10, so the comparison with the centre is
    exact: with ``mode="constant"`` the codes equal
    ``skimage.feature.local_binary_pattern(image, P, R, method)`` wherever
    no interpolated sample equals the centre exactly; where one does (a flat
    patch, or symmetric weights cancelling), this function always sets the
    bit, while scikit-image's floating-point rounding may not.

    References
    ----------
    T. Ojala, M. Pietikainen, T. Maenpaa, "Multiresolution gray-scale and
    rotation invariant texture classification with local binary patterns",
    IEEE TPAMI 24(7), 2002, 971-987.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.texture import lbp
    >>> img = np.full((3, 3), 10, np.uint8); img[1, 2] = 0  # east darker
    >>> int(lbp(img)[1, 1])  # bits 0 (east) and 1, 7 (diagonals sampling it) clear
    124
    >>> lbp(np.zeros((4, 5, 3)), method="uniform", channel_axis=-1).shape
    (4, 5, 3)
    """
    p, r, m, s, md = _lbp_params(P, R, method, sampling, mode)
    a, grey = _image_u8(image, channel_axis)
    return _shape_out(_core.lbp(a, p, r, m, s, md), grey)


def lbp_bins(
    P: int = 8,
    R: float = 1.0,
    method: LbpMethod = "default",
    *,
    sampling: Literal["circular", "square"] = "circular",
    mode: Mode = "nearest",
    channel_axis: int | None = None,
) -> tuple[int, int]:
    """``(planes per channel, bins per plane)`` of :func:`lbp` with these
    parameters: ``(1, 2**P)``, ``(1, P + 2)`` for ``"uniform"``,
    ``(1, P(P-1) + 3)`` for ``"nri_uniform"`` and ``"u2"``.

    Examples
    --------
    >>> from chromaseg.texture import lbp_bins
    >>> lbp_bins(), lbp_bins(8, 1, "uniform"), lbp_bins(method="u2")
    ((1, 256), (1, 10), (1, 59))
    """
    p, _, m, _, _ = _lbp_params(P, R, method, sampling, mode)
    bins = {"default": 1 << p, "ror": 1 << p, "uniform": p + 2}.get(m, p * (p - 1) + 3)
    return 1, bins


# ---------------------------------------------------------------- CS-LBP


def cs_lbp(
    image: Any,
    P: int = 8,
    R: float = 1.0,
    threshold: float = 0.0,
    *,
    mode: Mode = "nearest",
    channel_axis: int | None = None,
) -> np.ndarray:
    """Centre-symmetric LBP (Heikkila, Pietikainen & Schmid), per channel.

    ``CS-LBP = sum_{i < P/2} s(g_i - g_{i+P/2}) 2**i`` with ``s(x) = 1`` iff
    ``x > T`` (strict), on the circularly sampled neighbours of :func:`lbp`.
    Codes 0..2**(P/2)-1, n_bins = 2**(P/2) (16 for P = 8).

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        As for :func:`lbp`.
    P : int
        Number of neighbours, even, 4..16.
    R : float
        Radius, in (0, 64].
    threshold : float
        T >= 0 on the 8-bit scale (default 0; the authors' 0.01 on [0, 1]
        data is about 2.5).
    mode : {"nearest", "constant"}
        Border rule (see :func:`lbp`).
    channel_axis : int or None
        Channel axis of a colour image.

    Returns
    -------
    ndarray of uint8
        ``(M, N)`` or ``(M, N, C)``.

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        As for :func:`lbp`; also a negative or non-finite ``threshold``, or
        an odd ``P``.

    Notes
    -----
    Ties: equal opposite samples give 0 (strict ``>``), so a flat image codes
    0. The interpolated differences are computed exactly (integer weights
    out of 10**10); ``T`` is applied on that grid.

    References
    ----------
    M. Heikkila, M. Pietikainen, C. Schmid, "Description of interest regions
    with local binary patterns", Pattern Recognition 42(3), 2009, 425-436.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.texture import cs_lbp
    >>> img = np.full((3, 3), 10, np.uint8)
    >>> int(cs_lbp(img)[1, 1])
    0
    >>> img[1, 2] = 20  # east > west; interpolated north-east > south-west
    >>> int(cs_lbp(img)[1, 1])
    3
    """
    p, r = _points(P, 2), _radius(R)
    t, md = _threshold(threshold), _mode(mode)
    a, grey = _image_u8(image, channel_axis)
    return _shape_out(_core.cs_lbp(a, p, r, t, md), grey)


def cs_lbp_bins(
    P: int = 8,
    R: float = 1.0,
    threshold: float = 0.0,
    *,
    mode: Mode = "nearest",
    channel_axis: int | None = None,
) -> tuple[int, int]:
    """``(1, 2**(P/2))``, the planes and bins of :func:`cs_lbp`.

    Examples
    --------
    >>> from chromaseg.texture import cs_lbp_bins
    >>> cs_lbp_bins()
    (1, 16)
    """
    p = _points(P, 2)
    _radius(R), _threshold(threshold), _mode(mode)
    return 1, 1 << (p // 2)


# ---------------------------------------------------------------- OC-LBP


def oc_lbp(
    image: Any,
    P: int = 8,
    R: float = 1.0,
    *,
    mode: Mode = "nearest",
    channel_axis: int | None = None,
) -> np.ndarray:
    """Orthogonal combination of LBP (Zhu, Bichot & Chen), per channel.

    The P neighbours split into P/4 orthogonal groups
    ``{i, i + P/4, i + P/2, i + 3P/4}``; each is coded like an LBP (``>=``,
    circular sampling as :func:`lbp`) into 4 bits, bit ``j`` for neighbour
    ``i + j P/4``. P/4 code planes per channel, codes 0..15, n_bins = 16
    (so 2 x 16 = 32 bins per channel for P = 8).

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        As for :func:`lbp`.
    P : int
        Number of neighbours, a multiple of 4 in 4..16.
    R : float
        Radius, in (0, 64].
    mode : {"nearest", "constant"}
        Border rule (see :func:`lbp`).
    channel_axis : int or None
        Channel axis of a colour image.

    Returns
    -------
    ndarray of uint8
        ``(M, N)`` for P = 4 grey, ``(M, N, P/4)`` grey, ``(M, N, C P/4)``
        colour (plane ``c P/4 + i`` is group ``i`` of channel ``c``).

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        As for :func:`lbp`; also ``P`` not a multiple of 4.

    Notes
    -----
    Ties: a neighbour equal to the centre sets its bit (``>=``), exactly
    (see :func:`lbp`); a flat image codes 15 in every plane.

    References
    ----------
    C. Zhu, C.-E. Bichot, L. Chen, "Image region description using
    orthogonal combination of local binary patterns enhanced with color
    information", Pattern Recognition 46(7), 2013, 1949-1963.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.texture import oc_lbp
    >>> img = np.full((3, 3), 10, np.uint8); img[0, 1] = 0  # north darker
    >>> oc_lbp(img)[1, 1].tolist()  # group 0 = E, N, W, S; group 1 = diagonals
    [13, 12]
    """
    p, r, md = _points(P, 4), _radius(R), _mode(mode)
    a, grey = _image_u8(image, channel_axis)
    return _shape_out(_core.oc_lbp(a, p, r, md), grey)


def oc_lbp_bins(
    P: int = 8,
    R: float = 1.0,
    *,
    mode: Mode = "nearest",
    channel_axis: int | None = None,
) -> tuple[int, int]:
    """``(P/4, 16)``, the planes and bins of :func:`oc_lbp`.

    Examples
    --------
    >>> from chromaseg.texture import oc_lbp_bins
    >>> oc_lbp_bins()
    (2, 16)
    """
    p = _points(P, 4)
    _radius(R), _mode(mode)
    return p // 4, 16


# ------------------------------------------------------------------- LTP


def ltp(
    image: Any,
    threshold: float = 5,
    *,
    mapping: Literal["u2"] | None = None,
    mode: Mode = "nearest",
    channel_axis: int | None = None,
) -> np.ndarray:
    """Local ternary patterns (Tan & Triggs), per channel, split into an
    upper and a lower binary code.

    With ``d = g_p - g_c`` over the 3x3 square (LBP order), the ternary
    value is +1 if ``d >= t``, -1 if ``d <= -t``, 0 otherwise; the upper code
    has bit ``p`` set iff it is +1, the lower iff it is -1. Two planes
    (upper, lower) per channel; codes 0..255, n_bins = 256 (2 x 256 = 512
    per channel), or with ``mapping="u2"`` the Oulu u2 labels 0..58,
    n_bins = 59.

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        As for :func:`lbp`.
    threshold : float
        t >= 0 on the 8-bit scale (default 5, the algorithm sheet's choice).
    mapping : {None, "u2"}
        Optional label mapping of both codes (see :func:`lbp`, ``"u2"``).
    mode : {"nearest", "constant"}
        Border rule (see :func:`lbp`).
    channel_axis : int or None
        Channel axis of a colour image.

    Returns
    -------
    ndarray of uint8
        ``(M, N, 2)`` grey or ``(M, N, 2C)`` colour: plane ``2c`` upper,
        ``2c + 1`` lower.

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        As for :func:`lbp`; also a negative or non-finite ``threshold`` or a
        bad ``mapping``.

    Notes
    -----
    Ties: the comparisons are ``d >= t`` and ``d <= -t`` on integers, so a
    flat image codes (0, 0) for t > 0; with t = 0 a tie sets the bit in
    both codes (255, 255).

    References
    ----------
    X. Tan, B. Triggs, "Enhanced local texture feature sets for face
    recognition under difficult lighting conditions", IEEE TIP 19(6), 2010,
    1635-1650.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.texture import ltp
    >>> img = np.full((3, 3), 100, np.uint8)
    >>> img[1, 2], img[1, 0], img[2, 1] = 105, 96, 90  # east +5, west -4, south -10
    >>> ltp(img)[1, 1].tolist()  # upper bit 0 (east), lower bit 6 (south)
    [1, 64]
    """
    t, md = _threshold(threshold), _mode(mode)
    if mapping is not None:
        _choice("mapping", mapping, ("u2",))
    a, grey = _image_u8(image, channel_axis)
    return _shape_out(_core.ltp(a, t, mapping, md), grey)


def ltp_bins(
    threshold: float = 5,
    *,
    mapping: Literal["u2"] | None = None,
    mode: Mode = "nearest",
    channel_axis: int | None = None,
) -> tuple[int, int]:
    """``(2, 256)``, or ``(2, 59)`` with ``mapping="u2"``: the planes and
    bins of :func:`ltp`.

    Examples
    --------
    >>> from chromaseg.texture import ltp_bins
    >>> ltp_bins(threshold=5), ltp_bins(mapping="u2")
    ((2, 256), (2, 59))
    """
    _threshold(threshold), _mode(mode)
    if mapping is not None:
        _choice("mapping", mapping, ("u2",))
    return 2, 59 if mapping == "u2" else 256


# ------------------------------------------------------------------ ILTP


def iltp(
    image: Any,
    threshold: float = 5,
    *,
    mode: Mode = "nearest",
    channel_axis: int | None = None,
) -> np.ndarray:
    """Improved local ternary patterns (Nanni, Brahnam & Lumini), per
    channel.

    The 9 pixels ``q`` of the 3x3 patch, centre included, are coded against
    the patch mean ``mu``: +1 if ``q >= mu + t``, -1 if ``q <= mu - t``, 0
    otherwise; split into an upper and a lower 9-bit code (neighbours are
    bits 0..7 in LBP order, the centre is bit 8). Two planes per channel;
    codes 0..511, n_bins = 512.

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        As for :func:`lbp`.
    threshold : float
        t >= 0 on the 8-bit scale (default 5).
    mode : {"nearest", "constant"}
        Border rule (see :func:`lbp`; the mean includes the padded samples).
    channel_axis : int or None
        Channel axis of a colour image.

    Returns
    -------
    ndarray of uint16
        ``(M, N, 2)`` grey or ``(M, N, 2C)`` colour: plane ``2c`` upper,
        ``2c + 1`` lower.

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        As for :func:`lbp`; also a negative or non-finite ``threshold``.

    Notes
    -----
    Exact: computed as ``9 q - S >= ceil(9 t)`` and ``S - 9 q >= ceil(9 t)``
    with ``S`` the integer patch sum. A flat image codes (0, 0) for t > 0,
    (511, 511) for t = 0.

    References
    ----------
    L. Nanni, S. Brahnam, A. Lumini, "A local approach based on a local
    binary patterns variant texture descriptor for classifying pain states",
    Expert Systems with Applications 37(12), 2010, 7888-7894.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.texture import iltp
    >>> img = np.full((3, 3), 100, np.uint8); img[1, 1] = 190  # mean 110
    >>> iltp(img)[1, 1].tolist()  # upper: the centre (bit 8); lower: the 8 neighbours
    [256, 255]
    """
    t, md = _threshold(threshold), _mode(mode)
    a, grey = _image_u8(image, channel_axis)
    return _shape_out(_core.iltp(a, t, md), grey)


def iltp_bins(
    threshold: float = 5,
    *,
    mode: Mode = "nearest",
    channel_axis: int | None = None,
) -> tuple[int, int]:
    """``(2, 512)``, the planes and bins of :func:`iltp`.

    Examples
    --------
    >>> from chromaseg.texture import iltp_bins
    >>> iltp_bins()
    (2, 512)
    """
    _threshold(threshold), _mode(mode)
    return 2, 512


# ------------------------------------------------------------------- LQP


def lqp(
    image: Any,
    thresholds: tuple[float, float] = (3, 10),
    *,
    mode: Mode = "nearest",
    channel_axis: int | None = None,
) -> np.ndarray:
    """Local quinary patterns (Nanni, Lumini & Brahnam), per channel.

    With ``d = g_p - g_c`` over the 3x3 square (LBP order) and
    ``(t1, t2) = thresholds``: ``q = 2`` if ``d >= t2``; 1 if
    ``t1 <= d < t2``; 0 if ``|d| < t1``; -1 if ``-t2 < d <= -t1``; -2 if
    ``d <= -t2``. Plane ``k`` has bit ``p`` set iff ``q_p = k``, for
    ``k = 2, 1, -1, -2`` in that order. Four planes per channel; codes
    0..255, n_bins = 256 (4 x 256 = 1024 per channel).

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        As for :func:`lbp`.
    thresholds : (float, float)
        ``0 < t1 < t2`` on the 8-bit scale (default (3, 10), the algorithm
        sheet's choice).
    mode : {"nearest", "constant"}
        Border rule (see :func:`lbp`).
    channel_axis : int or None
        Channel axis of a colour image.

    Returns
    -------
    ndarray of uint8
        ``(M, N, 4)`` grey or ``(M, N, 4C)`` colour (plane ``4c + j``).

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        As for :func:`lbp`; also thresholds that are not ``0 < t1 < t2``.

    Notes
    -----
    Ties: the boundaries belong to the outer class (``d = t1`` is 1,
    ``d = t2`` is 2, mirrored for negatives), as in LTP; a flat image codes
    0 in every plane.

    References
    ----------
    L. Nanni, A. Lumini, S. Brahnam, "Local binary patterns variants as
    texture descriptors for medical image analysis", Artificial Intelligence
    in Medicine 49(2), 2010, 117-125.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.texture import lqp
    >>> img = np.full((3, 3), 100, np.uint8); img[1, 2] = 110; img[0, 1] = 97
    >>> lqp(img)[1, 1].tolist()  # east +10 -> q = 2 (bit 0); north -3 -> q = -1 (bit 2)
    [1, 0, 4, 0]
    """
    t1, t2 = _lqp_thresholds(thresholds)
    md = _mode(mode)
    a, grey = _image_u8(image, channel_axis)
    return _shape_out(_core.lqp(a, t1, t2, md), grey)


def lqp_bins(
    thresholds: tuple[float, float] = (3, 10),
    *,
    mode: Mode = "nearest",
    channel_axis: int | None = None,
) -> tuple[int, int]:
    """``(4, 256)``, the planes and bins of :func:`lqp`.

    Examples
    --------
    >>> from chromaseg.texture import lqp_bins
    >>> lqp_bins()
    (4, 256)
    """
    _lqp_thresholds(thresholds), _mode(mode)
    return 4, 256


# ---------------------------------------------------------------- 3D-LBP


def lbp3d(
    image: Any,
    step: int = 1,
    *,
    mode: Mode = "nearest",
    channel_axis: int | None = None,
) -> np.ndarray:
    """3D-LBP (Huang, Wang & Tan), per channel.

    Each difference ``DD_p = g_p - g_c`` over the 3x3 square (LBP order) is
    coded on 4 bits: a sign bit ``[DD_p >= 0]`` and the 3 bits of
    ``m_p = min(floor(|DD_p| / step), 7)``. Collecting bit ``p`` of each
    layer over the 8 neighbours gives four planes per channel, in this
    order: the sign code, then the codes of ``m``'s bit 2 (most
    significant), bit 1 and bit 0. Codes 0..255, n_bins = 256 (4 x 256 =
    1024 per channel).

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        As for :func:`lbp`.
    step : int
        Quantisation step ``q >= 1`` of the magnitudes (default 1, Huang's
        operator).
    mode : {"nearest", "constant"}
        Border rule (see :func:`lbp`).
    channel_axis : int or None
        Channel axis of a colour image.

    Returns
    -------
    ndarray of uint8
        ``(M, N, 4)`` grey or ``(M, N, 4C)`` colour (plane ``4c + j``).

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        As for :func:`lbp`; also a ``step`` that is not an int >= 1.

    Notes
    -----
    Ties: a neighbour equal to the centre sets the sign bit and has
    magnitude 0; a flat image codes (255, 0, 0, 0). Huang et al. designed
    it for depth images; this is the variant listed with LTP, ILTP and LQP
    in LBP surveys (algorithm sheet D.6).

    References
    ----------
    Y. Huang, Y. Wang, T. Tan, "Combining statistics of geometrical and
    correlative features for 3D face recognition", BMVC 2006.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.texture import lbp3d
    >>> img = np.full((3, 3), 100, np.uint8); img[1, 2] = 105; img[0, 1] = 97
    >>> lbp3d(img)[1, 1].tolist()  # east +5 = sign 1, 0b101; north -3 = sign 0, 0b011
    [251, 1, 4, 5]
    """
    q = int_param("step", step, 1, 2**32 - 1)
    md = _mode(mode)
    a, grey = _image_u8(image, channel_axis)
    return _shape_out(_core.lbp3d(a, q, md), grey)


def lbp3d_bins(
    step: int = 1,
    *,
    mode: Mode = "nearest",
    channel_axis: int | None = None,
) -> tuple[int, int]:
    """``(4, 256)``, the planes and bins of :func:`lbp3d`.

    Examples
    --------
    >>> from chromaseg.texture import lbp3d_bins
    >>> lbp3d_bins()
    (4, 256)
    """
    int_param("step", step, 1, 2**32 - 1), _mode(mode)
    return 4, 256


# LDP, LPQ and SDH (sheet D.7, D.9, D.10) live in their own file.
from ._texture_ext import ldp, ldp_bins, lpq, lpq_bins, sdh, sdh_bins, sdh_features  # noqa: E402
