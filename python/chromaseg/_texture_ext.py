"""Texture code images: local derivative patterns (LDP), local phase
quantisation (LPQ) and Unser's sum and difference codes (SDH).

Each function returns a full-size code image, ready for
:func:`chromaseg.regions.code_histograms`:

* a 2-D ``(M, N)`` grey image gives ``(M, N)`` when the descriptor has one
  code plane (LPQ), else ``(M, N, K)``;
* a colour image (``channel_axis`` given) with C channels gives
  ``(M, N, C * K)``, channel-major: plane ``c * K + k`` is code ``k`` of
  channel ``c``.

Input dtypes: uint8 as it is; other integer dtypes must lie in 0..255;
float images must be finite and in [0, 1] and are mapped to
``floor(255 * v + 0.5)`` (round half up, the library's unit-float
convention); bool is rejected. ``<name>_bins(...)`` gives (codes per
channel K, bins per code plane) for the same parameters.

The work runs in chromaseg's thread pool with the interpreter released.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from . import _core
from ._texture_common import image_u8 as _u8_image
from ._texture_common import mode_name as _mode
from ._texture_common import shape_out as _finish
from ._validate import int_param, mask_array
from .errors import InvalidInputError

__all__ = [
    "ldp",
    "ldp_bins",
    "lpq",
    "lpq_bins",
    "sdh",
    "sdh_bins",
    "sdh_features",
]

_FREQS = ("uniform", "gaussian", "derivative")
_DEFAULT_DISPLACEMENTS = ((0, 1), (1, 1), (1, 0), (1, -1))


def _bool(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidInputError(f"{name}: expected a bool, got {value!r}")
    return bool(value)


# ------------------------------------------------------------------ LDP


def ldp(
    image: Any,
    *,
    mode: Literal["nearest", "constant"] = "nearest",
    strict: bool = False,
    channel_axis: int | None = None,
) -> np.ndarray:
    """Second-order local derivative pattern, four directions.

    For each direction α ∈ {0°, 45°, 90°, 135°} the first-order derivative
    at a pixel Z is the backward difference ``I'_α(Z) = I(Z) - I(Z + o_α)``
    with ``o_α`` (row, col) = (0, +1) (right), (-1, +1) (up-right),
    (-1, 0) (up), (-1, -1) (up-left). The code of Z0 = (r, c) in direction
    α has one bit per neighbour Z1..Z8 = (r-1, c-1), (r-1, c), (r-1, c+1),
    (r, c+1), (r+1, c+1), (r+1, c), (r+1, c-1), (r, c-1), Z1 the most
    significant (bit 7): the bit is 1 iff ``I'_α(Z0) * I'_α(Zi) <= 0``.

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        uint8, integers in 0..255, or floats in [0, 1] (mapped to
        ``floor(255 * v + 0.5)``).
    mode : {"nearest", "constant"}
        Border rule: the derivatives reach two pixels up, left and right of
        Z0 (one down), so the image is padded by two pixels, replicating
        its edge pixels ("nearest", default) or with zeros ("constant"),
        before the derivatives are taken.
    strict : bool
        False (default, the paper): bit = 1 iff the product is <= 0.
        True: iff < 0, the rule of Sebastien Paris's reco toolbox. They
        differ wherever a derivative is 0, which is common on flat 8-bit
        areas.
    channel_axis : int or None
        Channel axis of a colour image (keyword-only); None: a 2-D image.

    Returns
    -------
    codes : (M, N, 4) or (M, N, 4 * C) ndarray of uint8
        Plane ``4 * c + k`` is direction k (0°, 45°, 90°, 135°) of channel
        c. Codes 0..255, n_bins = 256 per plane (1024 per channel).

    Raises
    ------
    InvalidDtypeError
        bool or non-numeric dtype.
    InvalidInputError
        Bad shape, empty image, samples out of range or NaN, bad ``mode``
        or ``channel_axis``.

    Notes
    -----
    With "nearest" every pixel at least two pixels from each side (one
    from the bottom) has exactly the code of the unpadded definition. A
    constant image has all derivatives 0, hence code 255 everywhere (0 with
    ``strict=True``). Sheet D.7 of the algorithm specification.

    References
    ----------
    B. Zhang, Y. Gao, S. Zhao, J. Liu, "Local derivative pattern versus
    local binary pattern: face recognition with high-order local pattern
    descriptor", IEEE TIP 19(2), 2010, 533-544.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.texture import ldp
    >>> img = np.array([[10, 20, 30, 40, 50], [10, 60, 30, 40, 50], [10, 20, 90, 40, 50],
    ...                 [10, 20, 30, 40, 50], [0, 0, 0, 0, 0]], np.uint8)
    >>> codes = ldp(img)
    >>> codes.shape, codes.dtype
    ((5, 5, 4), dtype('uint8'))
    >>> [int(v) for v in codes[2, 2]], [int(v) for v in ldp(img, strict=True)[2, 2]]
    ([127, 127, 127, 8], [127, 127, 5, 8])
    """
    a, two_d = _u8_image(image, channel_axis)
    out = _core.ldp(a, _mode(mode), _bool("strict", strict))
    return _finish(out, two_d)


def ldp_bins(*, mode: str = "nearest", strict: bool = False, channel_axis: int | None = None) -> tuple[int, int]:
    """(codes per channel, bins per code) of :func:`ldp`: always (4, 256).

    Examples
    --------
    >>> from chromaseg.texture import ldp_bins
    >>> ldp_bins()
    (4, 256)
    """
    _mode(mode)
    _bool("strict", strict)
    return (4, 256)


# ------------------------------------------------------------------ LPQ

#: lpq.m's near-identity perturbation, which keeps the singular values apart.
_LPQ_A = np.diag([1.000007, 1.000006, 1.000005, 1.000004, 1.000003, 1.000002, 1.000001, 1.0])


def _window(window: Any) -> int:
    w = int_param("window", window, 3, 101)
    if w % 2 == 0:
        raise InvalidInputError(f"window: expected an odd int >= 3, got {window!r}")
    return w


def _freq(freq_estimation: Any) -> str:
    if not isinstance(freq_estimation, str) or freq_estimation not in _FREQS:
        raise InvalidInputError(f"freq_estimation: expected 'uniform', 'gaussian' or 'derivative', got {freq_estimation!r}")
    return freq_estimation


def _rho(rho: Any) -> float:
    ok = not isinstance(rho, bool) and isinstance(rho, (int, float, np.integer, np.floating))
    if not ok or not 0.0 < float(rho) < 1.0:
        raise InvalidInputError(f"rho: expected a float in (0, 1), got {rho!r}")
    return float(rho)


@functools.lru_cache(maxsize=32)
def _lpq_whitening(window: int, rho: float, freq_estimation: str) -> np.ndarray:
    """lpq.m's whitening matrix V (8 × 8): the SVD of A·D·A, each column
    flipped so that its largest-magnitude entry is positive. Depends only on
    the parameters, so it is computed once per combination (numpy's SVD;
    ``D`` comes from the Rust core's ``lpq_covariance``)."""
    d = _core.lpq_covariance(window, rho, freq_estimation)
    _, _, vh = np.linalg.svd(_LPQ_A @ d @ _LPQ_A)
    v = vh.T.copy()
    ii = np.argmax(np.abs(v), axis=0)
    flip = v[ii, np.arange(8)] < -np.finfo(np.float64).eps
    v[:, flip] *= -1.0
    v.flags.writeable = False
    return v


def lpq(
    image: Any,
    window: int = 3,
    *,
    decorrelate: bool = True,
    rho: float = 0.9,
    freq_estimation: Literal["uniform", "gaussian", "derivative"] = "uniform",
    mode: Literal["nearest", "constant"] = "nearest",
    channel_axis: int | None = None,
) -> np.ndarray:
    """Local phase quantisation code image, with the semantics of the
    authors' ``lpq.m`` (2010 release).

    The short-term Fourier transform over the ``window × window``
    neighbourhood is taken at the frequencies (α, 0), (0, α), (α, α),
    (α, -α), α = 1/window, with separable 1-D filters; the feature vector
    ``[Re F1, Im F1, ..., Re F4, Im F4]`` is optionally decorrelated
    (whitened) and bit j of the code is ``v_j > 0``.

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        uint8, integers in 0..255, or floats in [0, 1] (mapped to
        ``floor(255 * v + 0.5)``).
    window : int
        Window size m, odd, 3..101 (default 3, lpq.m's documented default).
    decorrelate : bool
        Whiten the feature vector as lpq.m does (default True): pixel
        correlation ``rho ** distance``, ``D = M C M^T``, V from
        ``svd(A D A)`` with ``A = diag(1.000007, ..., 1.000001, 1)``, each
        singular vector's sign flipped so that its largest-magnitude entry
        is positive, then ``v <- V^T v``.
    rho : float
        Correlation coefficient in (0, 1) of the decorrelation (default
        0.9).
    freq_estimation : {"uniform", "gaussian", "derivative"}
        lpq.m's ``freqestim`` 1, 2, 3: STFT with a uniform window
        (default); STFT with a Gaussian window, σ = (m - 1)/4; Gaussian
        derivative quadrature filter pair, σ = 8/(m - 1).
    mode : {"nearest", "constant"}
        Border rule: the image is padded by r = (m - 1)/2 pixels,
        replicating edge pixels ("nearest", default) or with zeros, so the
        output is full size and its interior (r pixels from each side) is
        lpq.m's "valid" code image.
    channel_axis : int or None
        Channel axis of a colour image (keyword-only); None: a 2-D image.

    Returns
    -------
    codes : (M, N) or (M, N, C) ndarray of uint8
        One code per pixel and channel, 0..255, n_bins = 256.

    Raises
    ------
    InvalidDtypeError
        bool or non-numeric dtype.
    InvalidInputError
        Bad shape, empty image, samples out of range or NaN, even or small
        ``window``, ``rho`` outside (0, 1), bad ``freq_estimation``,
        ``mode`` or ``channel_axis``.

    Notes
    -----
    Ties: a component that is 0 in exact arithmetic (every component on a
    flat area, since all filters but w0 have zero mean) gives bit 0, so a
    constant image codes 0. The kernel counts a component as positive when
    it exceeds 1e-11 times a bound on its magnitude (255 times its filter's
    L1 norm), far above its f64 rounding (~1e-15 of the bound) and below
    the genuine non-zero components of 8-bit images (all above 1e-9 of it
    in the tests); lpq.m's bits for exact zeros are the signs of rounding
    errors. Elsewhere the codes are lpq.m's (tested bit for bit against a
    numpy transcription of lpq.m for the three estimations, with and
    without decorrelation, windows 3 to 9). On CPUs with AVX2 and FMA the
    kernel uses fused multiply-adds; its rounding then differs by ~1e-16 of
    the bound, far below the guard.

    The whitening matrix depends only on (window, rho, freq_estimation); it
    is computed once per combination in this module (``_lpq_whitening``,
    numpy's SVD of the 8 × 8 matrix the Rust core's ``lpq_covariance``
    returns) and passed to the kernel. Sheet D.9 of the algorithm
    specification.

    References
    ----------
    V. Ojansivu, J. Heikkilä, "Blur insensitive texture classification
    using local phase quantization", ICISP 2008, LNCS 5099, 236-243.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.texture import lpq
    >>> img = np.zeros((5, 5), np.uint8); img[:, 3:] = 200
    >>> codes = lpq(img, decorrelate=False)
    >>> codes.shape, codes.dtype
    ((5, 5), dtype('uint8'))
    >>> [int(v) for v in codes[2]]  # flat columns code 0
    [0, 0, 2, 3, 0]
    """
    a, two_d = _u8_image(image, channel_axis)
    window = _window(window)
    freq = _freq(freq_estimation)
    rho = _rho(rho)
    white = _lpq_whitening(window, rho, freq) if _bool("decorrelate", decorrelate) else None
    out = _core.lpq(a, window, freq, white, _mode(mode))
    return _finish(out, two_d)


def lpq_bins(
    window: int = 3,
    *,
    decorrelate: bool = True,
    rho: float = 0.9,
    freq_estimation: str = "uniform",
    mode: str = "nearest",
    channel_axis: int | None = None,
) -> tuple[int, int]:
    """(codes per channel, bins per code) of :func:`lpq`: always (1, 256).

    Examples
    --------
    >>> from chromaseg.texture import lpq_bins
    >>> lpq_bins(7)
    (1, 256)
    """
    _window(window)
    _bool("decorrelate", decorrelate)
    _rho(rho)
    _freq(freq_estimation)
    _mode(mode)
    return (1, 256)


# ------------------------------------------------------------------ SDH


def _levels(levels: Any) -> int:
    return int_param("levels", levels, 2, 256)


def _displacement(d: Any, name: str) -> tuple[int, int]:
    try:
        pair = tuple(d)
    except TypeError:
        raise InvalidInputError(f"{name}: expected a (drow, dcol) pair of ints, got {d!r}") from None
    lim = 2**31 - 1
    ok = len(pair) == 2 and all(not isinstance(v, (bool, np.bool_)) and isinstance(v, (int, np.integer)) for v in pair)
    if not ok:
        raise InvalidInputError(f"{name}: expected a (drow, dcol) pair of ints, got {d!r}")
    dr, dc = int(pair[0]), int(pair[1])
    if dr == 0 and dc == 0:
        raise InvalidInputError(f"{name}: (0, 0) pairs each pixel with itself")
    if abs(dr) > lim or abs(dc) > lim:
        raise InvalidInputError(f"{name}: components must be at most {lim} in magnitude, got {d!r}")
    return dr, dc


def _displacements(displacements: Any) -> list[tuple[int, int]]:
    if isinstance(displacements, (str, bytes)) or not isinstance(displacements, (Sequence, np.ndarray)):
        raise InvalidInputError(f"displacements: expected a sequence of (drow, dcol) pairs, got {displacements!r}")
    out = [_displacement(d, "displacements") for d in displacements]
    if not out:
        raise InvalidInputError("displacements: expected at least one (drow, dcol) pair, got none")
    return out


def sdh(
    image: Any,
    displacements: Sequence[tuple[int, int]] = _DEFAULT_DISPLACEMENTS,
    levels: int = 32,
    *,
    mode: Literal["nearest", "constant"] = "nearest",
    channel_axis: int | None = None,
) -> np.ndarray:
    """Unser's sum and difference codes.

    Samples are quantised to ``levels`` grey levels, ``q = floor(v *
    levels / 256)``. For each displacement (drow, dcol) the pixel (r, c)
    pairs with (r + drow, c + dcol), and its two codes are the sum
    ``s = q1 + q2`` and the shifted difference ``d = q1 - q2 + (levels -
    1)``, both in 0..2 (levels - 1).

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        uint8, integers in 0..255, or floats in [0, 1] (mapped to
        ``floor(255 * v + 0.5)``).
    displacements : sequence of (drow, dcol)
        Non-zero integer offsets; default distance 1 at 0°, 45°, 90°,
        135°: ((0, 1), (1, 1), (1, 0), (1, -1)) (rows down).
    levels : int
        Grey levels G, 2..256 (default 32).
    mode : {"nearest", "constant"}
        How a partner outside the image is read: "nearest" (default) clamps
        its coordinates to the image; "constant" reads 0. Histograms that
        must be exact marginals of the co-occurrence matrix should only
        count pixels whose partner is inside (see :func:`sdh_features`).
    channel_axis : int or None
        Channel axis of a colour image (keyword-only); None: a 2-D image.

    Returns
    -------
    codes : (M, N, 2 D) or (M, N, 2 D C) ndarray
        For D displacements, plane ``2 D c + 2 k`` is the sum and
        ``2 D c + 2 k + 1`` the difference code of displacement k and
        channel c. n_bins = 2 levels - 1 per plane (63 for 32 levels).
        uint8 when n_bins <= 256 (levels <= 128), else uint16.

    Raises
    ------
    InvalidDtypeError
        bool or non-numeric dtype.
    InvalidInputError
        Bad shape, empty image, samples out of range or NaN, ``levels``
        outside 2..256, an empty, malformed or (0, 0) displacement, bad
        ``mode`` or ``channel_axis``.

    Notes
    -----
    The histograms of the two planes over the pixels whose partner is
    inside the image are the marginals of the co-occurrence matrix P(i, j)
    of the same offset: ``P_s(k) = sum_{i+j=k} P(i, j)``, ``P_d(k) =
    sum_{i-j=k-(G-1)} P(i, j)``. Sheet D.10 of the algorithm specification.

    References
    ----------
    M. Unser, "Sum and difference histograms for texture classification",
    IEEE PAMI 8(1), 1986, 118-125.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.texture import sdh
    >>> img = np.array([[0, 64, 128, 255]], np.uint8)
    >>> codes = sdh(img, [(0, 1)], levels=4)
    >>> codes[0].T.tolist()  # sums, then differences (+3); q = 0, 1, 2, 3
    [[1, 3, 5, 6], [2, 2, 2, 3]]
    """
    a, two_d = _u8_image(image, channel_axis)
    disp = _displacements(displacements)
    return _core.sdh(a, disp, _levels(levels), _mode(mode))


def sdh_bins(
    displacements: Sequence[tuple[int, int]] = _DEFAULT_DISPLACEMENTS,
    levels: int = 32,
    *,
    mode: str = "nearest",
    channel_axis: int | None = None,
) -> tuple[int, int]:
    """(codes per channel, bins per code) of :func:`sdh`:
    ``(2 * len(displacements), 2 * levels - 1)``.

    Examples
    --------
    >>> from chromaseg.texture import sdh_bins
    >>> sdh_bins()
    (8, 63)
    >>> sdh_bins([(0, 1)], levels=256)
    (2, 511)
    """
    disp = _displacements(displacements)
    g = _levels(levels)
    _mode(mode)
    return (2 * len(disp), 2 * g - 1)


def sdh_features(
    image: Any,
    displacement: tuple[int, int] = (0, 1),
    levels: int = 256,
    *,
    mask: Any = None,
) -> dict[str, float]:
    """Unser's nine texture features from the sum and difference histograms
    of one displacement.

    With the grey levels quantised as in :func:`sdh` and the normalised
    histograms ``P_s(i)``, i = 0..2(G-1), of sums and ``P_d(j)``,
    j = -(G-1)..G-1, of differences ``q1 - q2`` over the valid pairs:

    * mean ``mu = 1/2 sum_i i P_s(i)``
    * variance ``1/2 [sum_i (i - 2 mu)^2 P_s(i) + sum_j j^2 P_d(j)]``
    * energy ``sum_i P_s(i)^2 * sum_j P_d(j)^2``
    * correlation ``1/2 [sum_i (i - 2 mu)^2 P_s(i) - sum_j j^2 P_d(j)]``
    * entropy ``-sum_i P_s log P_s - sum_j P_d log P_d`` (natural log,
      0 log 0 = 0)
    * contrast ``sum_j j^2 P_d(j)``
    * homogeneity ``sum_j P_d(j) / (1 + j^2)``
    * cluster_shade ``sum_i (i - 2 mu)^3 P_s(i)``
    * cluster_prominence ``sum_i (i - 2 mu)^4 P_s(i)``

    Parameters
    ----------
    image : (M, N) array_like
        A grey image: uint8, integers in 0..255, or floats in [0, 1].
    displacement : (drow, dcol)
        The pixel (r, c) pairs with (r + drow, c + dcol); default (0, 1).
    levels : int
        Grey levels G, 2..256 (default 256: no quantisation of uint8).
    mask : (M, N) array_like of bool, optional
        Valid pixels; a pair counts when both its pixels are valid and
        inside the image.

    Returns
    -------
    dict of str to float
        The nine features, keyed "mean", "variance", "energy",
        "correlation", "entropy", "contrast", "homogeneity",
        "cluster_shade", "cluster_prominence". The mean and moments are in
        quantised grey levels.

    Raises
    ------
    InvalidInputError
        Not 2-D, samples out of range or NaN, bad ``displacement`` or
        ``levels``, a mask of the wrong shape, or no valid pair at all
        (e.g. a 1×1 image, or an all-False mask).
    InvalidDtypeError
        bool or non-numeric image, or a non-integer, non-bool mask.

    References
    ----------
    M. Unser, "Sum and difference histograms for texture classification",
    IEEE PAMI 8(1), 1986, 118-125.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.texture import sdh_features
    >>> f = sdh_features(np.array([[0, 2, 0, 2]], np.uint8))
    >>> f["mean"], f["contrast"], f["correlation"]
    (1.0, 4.0, -2.0)
    """
    a, _ = _u8_image(image, None)
    dr, dc = _displacement(displacement, "displacement")
    g = _levels(levels)
    q = ((a[:, :, 0].astype(np.int64) * g) >> 8).astype(np.int64)
    h, w = q.shape
    m = mask_array(mask, (h, w))
    # Pairs (r, c) -> (r + dr, c + dc) with both pixels inside.
    r0, r1 = max(0, -dr), min(h, h - dr)
    c0, c1 = max(0, -dc), min(w, w - dc)
    if r0 >= r1 or c0 >= c1:
        raise InvalidInputError(f"displacement: {(dr, dc)} leaves no pixel pair inside a {h}×{w} image")
    q1 = q[r0:r1, c0:c1]
    q2 = q[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
    if m is not None:
        valid = m[r0:r1, c0:c1] & m[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        q1, q2 = q1[valid], q2[valid]
    n = q1.size
    if n == 0:
        raise InvalidInputError("mask: no valid pixel pair (both pixels valid) for this displacement")
    ps = np.bincount((q1 + q2).ravel(), minlength=2 * g - 1) / n
    pd = np.bincount((q1 - q2 + (g - 1)).ravel(), minlength=2 * g - 1) / n
    return _unser_features(ps, pd, g)


def _unser_features(ps: np.ndarray, pd: np.ndarray, g: int) -> dict[str, float]:
    i = np.arange(2 * g - 1, dtype=np.float64)
    j = i - (g - 1)
    mu = 0.5 * float(np.dot(i, ps))
    ci = i - 2.0 * mu
    s2 = float(np.dot(ci**2, ps))
    d2 = float(np.dot(j**2, pd))
    nz_s, nz_d = ps[ps > 0], pd[pd > 0]
    return {
        "mean": mu,
        "variance": 0.5 * (s2 + d2),
        "energy": float(np.dot(ps, ps) * np.dot(pd, pd)),
        "correlation": 0.5 * (s2 - d2),
        "entropy": float(-np.dot(nz_s, np.log(nz_s)) - np.dot(nz_d, np.log(nz_d))),
        "contrast": d2,
        "homogeneity": float(np.dot(pd, 1.0 / (1.0 + j**2))),
        "cluster_shade": float(np.dot(ci**3, ps)),
        "cluster_prominence": float(np.dot(ci**4, ps)),
    }
