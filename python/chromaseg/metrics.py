"""Image-quality and segmentation metrics.

Image quality
    :func:`mef_ssim` and :func:`mef_ms_ssim`, the MEF-SSIM index of a fused
    image against its exposure sequence (Ma, Zeng and Wang 2015), computed as
    the authors' MATLAB ``mef_ssim.m`` / ``mef_ms_ssim.m`` compute it (sheet
    O.1), so that scores are comparable with published benchmarks (MEFB).

Segmentation
    Pixel-level scores of a binary segmentation against a reference mask
    (to come: recall, precision, F1, accuracy, MCC; sheet I.3).

Everything here is pure numpy (no native code) and vectorised.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ._validate import as_array, int_param
from .errors import InvalidDtypeError, InvalidInputError

__all__ = ["mef_ssim", "mef_ms_ssim"]

#: Luma coefficients of MATLAB's ``rgb2gray`` (first row of the inverse of the
#: NTSC YIQ matrix), which the published scores use. The rounded values
#: 0.2989, 0.5870, 0.1140 of MATLAB's documentation are not what it computes.
RGB2GRAY = (0.298936021293775, 0.587043074451121, 0.114020904255103)

_WIN = 11  # MEF-SSIM window side (box and Gaussian)
_SIGMA = 1.5  # standard deviation of the Gaussian window
_EPS = float(np.finfo(np.float64).eps)  # MATLAB's eps, 2.2204e-16
_C = (0.03 * 255.0) ** 2  # stabilising constant (K = 0.03, L = 255)
_BAND = 64  # output rows per band (bounds the memory of the K(K+1)/2 product maps)


def _gauss_1d() -> np.ndarray:
    r = np.arange(_WIN, dtype=np.float64) - (_WIN - 1) / 2
    g = np.exp(-(r * r) / (2 * _SIGMA * _SIGMA))
    return g / g.sum()


_G1 = _gauss_1d()


def _to_grey(a: Any, name: str, shape: tuple[int, ...] | None) -> np.ndarray:
    """One image as a float64 (M, N) array on the 0-255 scale (see the Notes of mef_ssim)."""
    x = as_array(a, name)
    if x.ndim not in (2, 3) or (x.ndim == 3 and x.shape[2] != 3):
        raise InvalidInputError(f"{name}: expected shape (M, N) or (M, N, 3), got shape {x.shape}")
    if shape is not None and x.shape != shape:
        raise InvalidInputError(f"{name}: expected shape {shape} like the other images, got {x.shape}")
    dt = x.dtype
    if dt == np.uint8:
        v = x.astype(np.float64)
    elif dt == np.uint16:
        v = x.astype(np.float64) * (255.0 / 65535.0)
    elif dt.kind == "f":
        v = x.astype(np.float64)
        if not np.all(np.isfinite(v)):
            raise InvalidInputError(f"{name}: samples must be finite (found NaN or infinity)")
        if v.size and (v.min() < 0.0 or v.max() > 1.0):
            raise InvalidInputError(
                f"{name}: float samples must lie in [0, 1], found [{v.min():g}, {v.max():g}] "
                "(clip, e.g. np.clip(img, 0, 1), or pass uint8)"
            )
        v = v * 255.0
    else:
        raise InvalidDtypeError(f"{name}: expected dtype uint8 (0-255), uint16 (0-65535) or float (0-1), got {dt}")
    if v.ndim == 3:
        s = RGB2GRAY[0] * v[:, :, 0] + RGB2GRAY[1] * v[:, :, 1] + RGB2GRAY[2] * v[:, :, 2]
        v = np.floor(s + 0.5)  # MATLAB's round (half away from zero; s >= 0)
    return v


def _prepare(images: Any, fused: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validate and convert: (K, M, N) exposures and the (M, N) fused image."""
    if isinstance(images, (str, bytes)) or not isinstance(images, (Sequence, np.ndarray)):
        raise InvalidInputError(f"images: expected a sequence of images, got {type(images).__name__}")
    f = as_array(fused, "fused")
    if f.ndim not in (2, 3):
        raise InvalidInputError(f"fused: expected shape (M, N) or (M, N, 3), got shape {f.shape}")
    y = _to_grey(f, "fused", None)
    if len(images) == 0:
        raise InvalidInputError("images: the exposure sequence is empty (need at least one image)")
    xs = [_to_grey(im, f"images[{i}]", f.shape) for i, im in enumerate(images)]
    return np.stack(xs), y


def _box_valid(a: np.ndarray) -> np.ndarray:
    """Sums over every 11x11 window fully inside the last two axes.

    Cumulative sums: exact when the samples are integers (or multiples of
    1/4 or 1/16, as after downsampling integers), because every partial sum
    is then an exactly representable float64.
    """
    n = _WIN
    c = np.cumsum(a, axis=-2)
    r = c[..., n - 1 :, :].copy()
    r[..., 1:, :] -= c[..., :-n, :]
    c = np.cumsum(r, axis=-1)
    out = c[..., :, n - 1 :].copy()
    out[..., :, 1:] -= c[..., :, :-n]
    return out


def _gauss_valid(a: np.ndarray) -> np.ndarray:
    """Correlation with the 11x11 Gaussian window (sigma 1.5, sum 1), valid region."""
    n = _WIN
    h = a.shape[-2] - n + 1
    w = a.shape[-1] - n + 1
    t = _G1[0] * a[..., 0:h, :]
    for i in range(1, n):
        t += _G1[i] * a[..., i : i + h, :]
    out = _G1[0] * t[..., :, 0:w]
    for j in range(1, n):
        out += _G1[j] * t[..., :, j : j + w]
    return out


def _quality_map(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """MEF-SSIM quality map of y (M, N) against the sequence x (K, M, N)."""
    k_n = x.shape[0]
    m, n = y.shape
    hv, wv = m - _WIN + 1, n - _WIN + 1
    npx = float(_WIN * _WIN)
    # Shift by a constant (all statistics are shift-invariant): smaller
    # magnitudes, and integers stay integers.
    x = x - 128.0
    y = y - 128.0
    pairs = [(k, l) for k in range(k_n) for l in range(k, k_n)]
    q = np.empty((hv, wv))
    for r0 in range(0, hv, _BAND):
        r1 = min(r0 + _BAND, hv)
        xb = x[:, r0 : r1 + _WIN - 1, :]
        yb = y[r0 : r1 + _WIN - 1, :]
        prods = np.stack([xb[k] * xb[l] for k, l in pairs])
        # Box-window statistics (sheet O.1 steps 3-5).
        bx = _box_valid(xb)
        bxx = _box_valid(prods)
        cov = {}  # sum over the patch of (x_k - mu_k)(x_l - mu_l), exact for integer data
        for i, (k, l) in enumerate(pairs):
            cov[k, l] = (npx * bxx[i] - bx[k] * bx[l]) / npx
        norms = np.stack([np.sqrt(np.maximum(cov[k, k], 0.0)) for k in range(k_n)])
        ed = norms + 0.001  # contrast c_k
        den = norms.sum(axis=0)
        num2 = sum(cov[k, l] if k == l else 2.0 * cov[k, l] for k, l in pairs)
        num = np.sqrt(np.maximum(num2, 0.0))
        rr = (num + _EPS) / (den + _EPS)
        rr[rr > 1] = 1 - _EPS
        rr[rr < 0] = _EPS
        p = np.tan(np.pi / 2 * rr)
        p[p > 10] = 10.0
        wgt = (ed / _WIN) ** p + _EPS
        wgt /= wgt.sum(axis=0)
        a = wgt / ed  # coefficient of (x_k - mu_k) in the desired patch
        max_ed = ed.max(axis=0)
        # |r|^2 of r = sum_k a_k (x_k - mu_k), then the scale to |x_hat| = max_ed.
        r2 = sum((1.0 if k == l else 2.0) * a[k] * a[l] * cov[k, l] for k, l in pairs)
        nz = r2 > 0
        s = np.where(nz, max_ed / np.sqrt(np.where(nz, r2, 1.0)), 0.0)
        # Gaussian-window statistics (step 7): the variance of x_hat, its
        # covariance with y, and the variance of y.
        gst = _gauss_valid(np.concatenate([xb, prods, (xb * yb)[:], yb[None], (yb * yb)[None]]))
        gx = gst[:k_n]
        gxx = gst[k_n : k_n + len(pairs)]
        gxy = gst[k_n + len(pairs) : 2 * k_n + len(pairs)]
        gy = gst[-2]
        gyy = gst[-1]
        var_r = sum((1.0 if k == l else 2.0) * a[k] * a[l] * (gxx[i] - gx[k] * gx[l]) for i, (k, l) in enumerate(pairs))
        cov_ry = sum(a[k] * (gxy[k] - gx[k] * gy) for k in range(k_n))
        # Both variances are >= 0 (MATLAB sums squares about the mean); the
        # one-pass forms can round below 0, and q can round past +-1.
        var_r = np.maximum(var_r, 0.0)
        var_y = np.maximum(gyy - gy * gy, 0.0)
        qb = (2.0 * s * cov_ry + _C) / (s * s * var_r + var_y + _C)
        q[r0:r1] = np.clip(qb, -1.0, 1.0)
    return q


def _check_size(shape: tuple[int, ...], levels: int) -> None:
    side = min(shape[1], shape[2])
    if side / 2 ** (levels - 1) < _WIN:
        what = "" if levels == 1 else f" at {levels} scales (min(M, N) / 2**(levels - 1) >= 11)"
        raise InvalidInputError(
            f"images: MEF-SSIM is undefined for {shape[1]}x{shape[2]} images{what}: "
            f"the {_WIN}x{_WIN} window must fit"
        )


def mef_ssim(images: Sequence[Any], fused: Any, *, return_map: bool = False) -> Any:
    """MEF-SSIM, the structural quality of a multi-exposure fused image.

    For every 11x11 patch, the exposures' patches are combined into a
    desired zero-mean patch: the largest contrast among the exposures, and a
    structure that is the contrast-weighted average of theirs, the weights
    sharpening toward the strongest exposure where the exposures'
    structures disagree. The fused patch is scored against it with SSIM's
    contrast-structure term (Gaussian window); luminance is discarded. The
    score is the mean over all patches fully inside the image.

    Parameters
    ----------
    images : sequence of (M, N) or (M, N, 3) array_like
        The exposure sequence x_1 ... x_K (K >= 1, any order), all of the
        same shape as ``fused``. uint8 (0-255), uint16 (0-65535) or float
        in [0, 1]; colour images are RGB, channels last.
    fused : (M, N) or (M, N, 3) array_like
        The fused image y, same shape and dtype policy.
    return_map : bool, optional
        Also return the per-patch quality map (keyword-only).

    Returns
    -------
    score : float
        MEF-SSIM in [-1, 1] (1 for a perfect fusion).
    quality_map : (M - 10, N - 10) ndarray of float64
        Only with ``return_map``: the score of the patch whose top-left
        corner is each pixel; ``score`` is its mean.

    Raises
    ------
    InvalidInputError
        Empty sequence, shapes that differ or are not (M, N) / (M, N, 3),
        images smaller than 11x11, floats outside [0, 1], NaN or infinity.
    InvalidDtypeError
        Unsupported dtype (bool, signed integers, ...).

    See Also
    --------
    mef_ms_ssim : the three-scale version that benchmarks report.

    Notes
    -----
    This follows the authors' MATLAB ``mef_ssim.m`` (Ma, Zeng, Wang 2015,
    as distributed with MEFB; sheet O.1) step by step:

    1. Images are converted to grey on the 0-255 scale. uint8 is taken as
       it is, uint16 scaled by 255/65535, float multiplied by 255. Colour
       images become ``round(0.298936021293775 R + 0.587043074451121 G +
       0.114020904255103 B)`` (half away from zero), which is what
       MATLAB's ``rgb2gray`` computes on uint8 (its documentation rounds
       the coefficients to 0.2989, 0.5870, 0.1140; its code uses these).
       Grey images are not rounded. To reproduce published scores, pass
       the uint8 images.
    2. Box window over each 11x11 patch: mean mu_k, contrast
       c_k = ||x_k - mu_k|| + 0.001.
    3. Structural consistency R = (||sum_k (x_k - mu_k)|| + eps) /
       (sum_k ||x_k - mu_k|| + eps) (eps = 2.2e-16), set to 1 - eps above 1;
       p = tan(pi R / 2), capped at 10.
    4. Weights w_k = (c_k / 11)^p + eps, normalised over k; desired patch
       x^ = max_k c_k * s / ||s|| with s = sum_k w_k (x_k - mu_k) / c_k
       (x^ = 0 if s = 0, e.g. where every exposure is flat).
    5. Per-patch score with the normalised 11x11 Gaussian window
       (sigma = 1.5): q = (2 sigma_x^y + C) / (sigma_x^^2 + sigma_y^2 + C),
       C = (0.03 * 255)^2, the window-weighted (co)variances computed about
       the window-weighted means, as MATLAB does.

    The MATLAB code loops over patches; here every statistic is a sliding
    (box or Gaussian) sum of the images and their pairwise products, which
    gives the same numbers to about 1e-12 (box sums are exact for integer
    samples). Where the desired patch is zero only up to rounding in
    MATLAB (every exposure flat) MATLAB's result depends on that rounding
    by < 1e-15; here x^ is exactly 0 for integer samples.

    Memory is O(K^2) maps of 64 image rows; time O(K^2 M N).

    References
    ----------
    K. Ma, K. Zeng, Z. Wang, "Perceptual quality assessment for
    multi-exposure image fusion", IEEE Trans. Image Processing 24(11),
    3345-3356, 2015.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.metrics import mef_ssim
    >>> rng = np.random.default_rng(0)
    >>> x = rng.integers(0, 256, (32, 40), dtype=np.uint8)
    >>> round(mef_ssim([x], x), 6)  # a one-image sequence fused as itself
    1.0
    >>> dark, bright = x // 2, 127 + x // 2
    >>> score, qmap = mef_ssim([dark, bright], x, return_map=True)
    >>> qmap.shape
    (22, 30)
    """
    if not isinstance(return_map, (bool, np.bool_)):
        raise InvalidInputError(f"return_map: expected a bool, got {return_map!r}")
    x, y = _prepare(images, fused)
    _check_size(x.shape, 1)
    qmap = _quality_map(x, y)
    score = float(qmap.mean())
    return (score, qmap) if return_map else score


def _downsample(a: np.ndarray) -> np.ndarray:
    """MATLAB's ``imfilter(a, ones(2)/4, 'symmetric', 'same')`` then
    ``(1:2:end, 1:2:end)``: means of 2x2 blocks, the last row / column
    repeated when the size is odd. Works on the last two axes."""
    if a.shape[-2] % 2:
        a = np.concatenate([a, a[..., -1:, :]], axis=-2)
    if a.shape[-1] % 2:
        a = np.concatenate([a, a[..., :, -1:]], axis=-1)
    return 0.25 * (a[..., 0::2, 0::2] + a[..., 1::2, 0::2] + a[..., 0::2, 1::2] + a[..., 1::2, 1::2])


def mef_ms_ssim(
    images: Sequence[Any],
    fused: Any,
    *,
    levels: int = 3,
    weights: Sequence[float] = (0.0448, 0.2856, 0.3001),
) -> float:
    """Multi-scale MEF-SSIM, the score MEF benchmarks (MEFB) report.

    :func:`mef_ssim` at ``levels`` scales, each halving the previous one,
    combined as the weighted geometric mean prod_l Q_l ** w_l.

    Parameters
    ----------
    images : sequence of (M, N) or (M, N, 3) array_like
        The exposure sequence (K >= 1), as in :func:`mef_ssim`.
    fused : (M, N) or (M, N, 3) array_like
        The fused image, same shape.
    levels : int, optional
        Number of scales (keyword-only), >= 1.
    weights : sequence of float, optional
        One non-negative weight per scale, finest first (keyword-only);
        normalised to sum 1. The default is MATLAB's
        [0.0448, 0.2856, 0.3001], i.e. [0.07105, 0.45297, 0.47597].

    Returns
    -------
    float
        The multi-scale score, in [0, 1].

    Raises
    ------
    InvalidInputError
        As :func:`mef_ssim`; also when min(M, N) / 2**(levels - 1) < 11
        (MATLAB returns -Inf), when ``len(weights) != levels``, or for
        negative, non-finite or all-zero weights.
    InvalidDtypeError
        Unsupported dtype.

    Notes
    -----
    As the authors' MATLAB ``mef_ms_ssim.m``: between scales every image is
    filtered with a 2x2 mean (symmetric border) and every other row and
    column is kept (sizes become ceil(M / 2), ceil(N / 2)); grey
    conversion happens once, before the first scale. Two differences: the
    weights are always normalised (MATLAB normalises only its default), and
    a scale whose score is negative (a fused image anti-correlated with
    the desired structure; MATLAB would return a complex number) counts as
    0, so the product is 0.

    References
    ----------
    K. Ma, K. Zeng, Z. Wang, "Perceptual quality assessment for
    multi-exposure image fusion", IEEE Trans. Image Processing 24(11),
    3345-3356, 2015.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.metrics import mef_ms_ssim
    >>> rng = np.random.default_rng(0)
    >>> x = rng.integers(0, 256, (48, 48), dtype=np.uint8)
    >>> round(mef_ms_ssim([x], x), 6)
    1.0
    """
    levels = int_param("levels", levels, 1)
    try:
        w = np.asarray(weights, dtype=np.float64).ravel()
    except (TypeError, ValueError) as e:
        raise InvalidInputError(f"weights: expected a sequence of numbers, got {weights!r}") from e
    if w.size != levels:
        raise InvalidInputError(f"weights: expected {levels} weights (one per level), got {w.size}")
    if not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
        raise InvalidInputError(f"weights: expected non-negative finite weights with a positive sum, got {weights!r}")
    w = w / w.sum()
    x, y = _prepare(images, fused)
    _check_size(x.shape, levels)
    score = 1.0
    for lev in range(levels):
        if lev:
            x = _downsample(x)
            y = _downsample(y)
        ql = max(float(_quality_map(x, y).mean()), 0.0)
        score *= ql ** w[lev]
    return float(score)
