"""Image-quality and segmentation metrics.

Image quality
    :func:`mef_ssim` and :func:`mef_ms_ssim`, the MEF-SSIM index of a fused
    image against its exposure sequence (Ma, Zeng and Wang 2015), computed as
    the authors' MATLAB ``mef_ssim.m`` / ``mef_ms_ssim.m`` compute it (sheet
    O.1), so that scores are comparable with published benchmarks (MEFB).

Segmentation
    Pixel-level scores of a binary segmentation against a reference mask,
    sky (or any object class) being the positive class (sheet I.3):
    :func:`confusion` counts, :func:`recall`, :func:`precision`,
    :func:`f1_score`, :func:`accuracy`, :func:`mcc` and :func:`segmentation_scores`
    (all five, per image and pooled over a sequence), each inside an optional
    region of interest. :func:`oracle_labels` and :func:`oracle_scores` give
    the best any classifier of a segmentation's regions can do (every region
    labelled by its majority), separating segmentation error from
    classification error.

Everything here is pure numpy (no native code) and vectorised.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validate import as_array, int_param, label_image, mask_array
from .errors import InvalidDtypeError, InvalidInputError

__all__ = [
    "mef_ssim",
    "mef_ms_ssim",
    "Confusion",
    "confusion",
    "recall",
    "precision",
    "f1_score",
    "accuracy",
    "mcc",
    "SegmentationScores",
    "segmentation_scores",
    "oracle_labels",
    "oracle_scores",
]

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


# ------------------------------------------------------- segmentation scores


def _binary(x: Any, name: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
    a = as_array(x, name)
    if a.dtype != np.bool_:
        if a.dtype.kind not in "ui":
            raise InvalidDtypeError(f"{name}: expected a boolean or integer mask, got dtype {a.dtype}")
        a = a != 0
    if a.ndim != 2:
        raise InvalidInputError(f"{name}: expected a 2-D mask, got shape {a.shape}")
    if shape is not None and a.shape != shape:
        raise InvalidInputError(f"{name}: expected shape {shape} to match the prediction, got {a.shape}")
    return a


@dataclass(frozen=True)
class Confusion:
    """Pixel counts of a binary segmentation (positive = the object class).

    Counts are Python ints (no overflow). Adding two ``Confusion`` pools
    their counts (micro averaging over images).
    """

    tp: int
    fp: int
    tn: int
    fn: int

    def __add__(self, other: Confusion) -> Confusion:
        if not isinstance(other, Confusion):
            return NotImplemented
        return Confusion(self.tp + other.tp, self.fp + other.fp, self.tn + other.tn, self.fn + other.fn)

    @property
    def n(self) -> int:
        """Number of counted (valid) pixels."""
        return self.tp + self.fp + self.tn + self.fn


def confusion(pred: Any, truth: Any, roi: Any = None) -> Confusion:
    """Count TP, FP, TN and FN of a predicted mask against a reference.

    Parameters
    ----------
    pred, truth : (M, N) array_like of bool
        Predicted and reference masks (True = positive, e.g. sky). Integer
        masks count nonzero as True (0/255 PNGs work as they are).
    roi : (M, N) array_like of bool, optional
        Pixels to count (e.g. a fisheye lens circle); default all.

    Returns
    -------
    Confusion

    Raises
    ------
    InvalidInputError
        Masks are not 2-D or their shapes differ.
    InvalidDtypeError
        A mask is neither boolean nor integer.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.metrics import confusion
    >>> confusion(np.array([[1, 1, 0, 0]]), np.array([[1, 0, 1, 0]]))
    Confusion(tp=1, fp=1, tn=1, fn=1)
    """
    p = _binary(pred, "pred")
    t = _binary(truth, "truth", p.shape)
    r = mask_array(roi, (p.shape[0], p.shape[1]), "roi")
    if r is not None:
        p = p[r]
        t = t[r]
    tp = int(np.count_nonzero(p & t))
    npos = int(np.count_nonzero(p))
    tpos = int(np.count_nonzero(t))
    n = int(p.size)
    return Confusion(tp=tp, fp=npos - tp, fn=tpos - tp, tn=n - npos - tpos + tp)


def _ratio(num: float, den: float, zero_division: float) -> float:
    return float(num) / float(den) if den else float(zero_division)


def _counts(pred: Any, truth: Any, roi: Any) -> Confusion:
    if isinstance(pred, Confusion):
        if truth is not None or roi is not None:
            raise InvalidInputError("truth, roi: not used when pred is a Confusion")
        return pred
    if truth is None:
        raise InvalidInputError("truth: a reference mask is required")
    return confusion(pred, truth, roi)


def _zero_division(z: Any) -> float:
    if isinstance(z, bool) or not isinstance(z, (int, float, np.integer, np.floating)) or not 0 <= z <= 1:
        raise InvalidInputError(f"zero_division: expected a number in [0, 1], got {z!r}")
    return float(z)


def recall(pred: Any, truth: Any = None, roi: Any = None, *, zero_division: float = 0.0) -> float:
    """TP / (TP + FN), the fraction of the reference positives found.

    ``pred`` may be a :class:`Confusion` (then give neither ``truth`` nor
    ``roi``). A zero denominator gives ``zero_division`` (0, as
    scikit-learn's ``recall_score`` after its warning).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.metrics import recall
    >>> recall(np.array([[1, 1, 0, 0]]), np.array([[1, 0, 1, 1]]))
    0.3333333333333333
    """
    c = _counts(pred, truth, roi)
    return _ratio(c.tp, c.tp + c.fn, _zero_division(zero_division))


def precision(pred: Any, truth: Any = None, roi: Any = None, *, zero_division: float = 0.0) -> float:
    """TP / (TP + FP), the fraction of predicted positives that are right.

    As :func:`recall` for the arguments.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.metrics import precision
    >>> precision(np.array([[1, 1, 0, 0]]), np.array([[1, 0, 1, 1]]))
    0.5
    """
    c = _counts(pred, truth, roi)
    return _ratio(c.tp, c.tp + c.fp, _zero_division(zero_division))


def f1_score(pred: Any, truth: Any = None, roi: Any = None, *, zero_division: float = 0.0) -> float:
    """2TP / (2TP + FP + FN), the harmonic mean of precision and recall.

    As :func:`recall` for the arguments.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.metrics import f1_score
    >>> f1_score(np.array([[1, 1, 0, 0]]), np.array([[1, 0, 1, 1]]))
    0.4
    """
    c = _counts(pred, truth, roi)
    return _ratio(2 * c.tp, 2 * c.tp + c.fp + c.fn, _zero_division(zero_division))


def accuracy(pred: Any, truth: Any = None, roi: Any = None) -> float:
    """(TP + TN) / N, the fraction of counted pixels labelled right.

    As :func:`recall` for the arguments; there is no ``zero_division``:
    a ROI that covers nothing raises instead of returning a score.

    Raises
    ------
    InvalidInputError
        No pixel is counted (empty image or ROI).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.metrics import accuracy
    >>> accuracy(np.array([[1, 1, 0, 0]]), np.array([[1, 0, 1, 0]]))
    0.5
    """
    c = _counts(pred, truth, roi)
    if c.n == 0:
        raise InvalidInputError("roi: no pixel to score (the region of interest is empty)")
    return (c.tp + c.tn) / c.n


def mcc(pred: Any, truth: Any = None, roi: Any = None, *, zero_division: float = 0.0) -> float:
    """Matthews correlation coefficient, in [-1, 1].

    (TP·TN − FP·FN) / √((TP+FP)(TP+FN)(TN+FP)(TN+FN)), computed with exact
    integer products and one float square root (no overflow whatever the
    image size). A zero denominator (prediction or reference of a single
    class) gives ``zero_division`` (0, as scikit-learn's
    ``matthews_corrcoef``).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.metrics import mcc
    >>> mcc(np.array([[1, 1, 0, 0]]), np.array([[1, 1, 0, 0]]))
    1.0
    """
    c = _counts(pred, truth, roi)
    z = _zero_division(zero_division)
    den = (c.tp + c.fp) * (c.tp + c.fn) * (c.tn + c.fp) * (c.tn + c.fn)
    if den == 0:
        return z
    return float(c.tp * c.tn - c.fp * c.fn) / float(np.sqrt(float(den)))


_SCORES = ("recall", "precision", "f1", "accuracy", "mcc")


@dataclass(frozen=True)
class SegmentationScores:
    """Recall, precision, F1, accuracy and MCC of one image or a sequence.

    For a sequence, ``per_image`` holds one row per image (columns in
    :attr:`names` order), the attributes are the **mean of the per-image
    scores** (macro averaging, what papers usually print), and ``pooled``
    holds the scores of the pooled counts (micro averaging). For a single
    image both are the same.
    """

    recall: float
    precision: float
    f1: float
    accuracy: float
    mcc: float
    confusion: Confusion
    per_image: np.ndarray
    pooled: dict[str, float]

    names = _SCORES

    def as_dict(self) -> dict[str, float]:
        """The five (mean) scores by name."""
        return {k: float(getattr(self, k)) for k in _SCORES}


def _five(c: Confusion, zero_division: float) -> dict[str, float]:
    return {
        "recall": recall(c, zero_division=zero_division),
        "precision": precision(c, zero_division=zero_division),
        "f1": f1_score(c, zero_division=zero_division),
        "accuracy": accuracy(c),
        "mcc": mcc(c, zero_division=zero_division),
    }


def segmentation_scores(
    pred: Any, truth: Any, roi: Any = None, *, zero_division: float = 0.0
) -> SegmentationScores:
    """All five scores of one mask, or of a sequence of masks.

    Parameters
    ----------
    pred, truth : (M, N) array_like of bool, or sequences of them
        One prediction and its reference, or two equally long sequences
        (images may differ in size).
    roi : (M, N) array_like of bool, or a sequence, optional
        Pixels to count: one mask for every image (same size), or one per
        image.
    zero_division : float
        Value of a score whose denominator is 0 (default 0, as scikit-learn).

    Returns
    -------
    SegmentationScores
        Mean per-image scores, ``per_image`` and ``pooled`` (micro) scores.

    Raises
    ------
    InvalidInputError
        Sequences of different lengths, an empty sequence, shapes that do not
        match, an image with no pixel inside its ROI.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.metrics import segmentation_scores
    >>> s = segmentation_scores(np.array([[1, 1, 0, 0]]), np.array([[1, 0, 0, 0]]))
    >>> round(s.precision, 3), s.recall, s.accuracy
    (0.5, 1.0, 0.75)
    """
    z = _zero_division(zero_division)
    single = isinstance(pred, np.ndarray) and pred.ndim == 2
    if single:
        preds, truths = [pred], [truth]
        rois: list[Any] = [roi]
    else:
        preds = list(pred) if isinstance(pred, Iterable) else [pred]
        truths = list(truth) if isinstance(truth, Iterable) else [truth]
        if len(preds) != len(truths):
            raise InvalidInputError(f"truth: expected {len(preds)} masks to match pred, got {len(truths)}")
        if roi is None or (isinstance(roi, np.ndarray) and roi.ndim == 2):
            rois = [roi] * len(preds)
        else:
            if not isinstance(roi, Iterable) or isinstance(roi, (str, bytes)):
                raise InvalidInputError(f"roi: expected a mask or a sequence of masks, got {type(roi).__name__}")
            rois = list(roi)
            if len(rois) != len(preds):
                raise InvalidInputError(f"roi: expected one mask or {len(preds)}, got {len(rois)}")
    if not preds:
        raise InvalidInputError("pred: no mask to score")
    rows = []
    total = Confusion(0, 0, 0, 0)
    for p, t, r in zip(preds, truths, rois):
        c = confusion(p, t, r)
        if c.n == 0:
            raise InvalidInputError("roi: an image has no pixel to score (its region of interest is empty)")
        total = total + c
        d = _five(c, z)
        rows.append([d[k] for k in _SCORES])
    per = np.array(rows, dtype=np.float64)
    mean = per.mean(axis=0)
    return SegmentationScores(
        recall=float(mean[0]),
        precision=float(mean[1]),
        f1=float(mean[2]),
        accuracy=float(mean[3]),
        mcc=float(mean[4]),
        confusion=total,
        per_image=per,
        pooled=_five(total, z),
    )


def _region_counts(
    labels: np.ndarray, truth: np.ndarray, roi: np.ndarray | None, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """Valid pixels and positive pixels of every region (float64, length ``n``)."""
    flat = labels.ravel() if roi is None else labels[roi]
    tv = truth.ravel() if roi is None else truth[roi]
    total = np.bincount(flat, minlength=n).astype(np.float64)
    pos = np.bincount(flat, weights=tv, minlength=n)
    return total, pos


def oracle_labels(labels: Any, truth: Any, roi: Any = None, *, n_regions: int | None = None) -> np.ndarray:
    """The majority class of every region: what a perfect region classifier says.

    A region is positive when at least half of its pixels inside ``roi`` are
    positive in ``truth`` (ties go to the positive class). Regions with no
    pixel inside the ROI are negative.

    Parameters
    ----------
    labels : (M, N) array_like of int
        A segmentation (e.g. :func:`chromaseg.regions.srm`'s labels).
    truth : (M, N) array_like of bool
    roi : (M, N) array_like of bool, optional
    n_regions : int, optional
        Length of the output (default the largest label + 1).

    Returns
    -------
    (R,) ndarray of bool

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.metrics import oracle_labels
    >>> oracle_labels(np.array([[0, 0, 0, 1]]), np.array([[1, 1, 0, 0]]))
    array([ True, False])
    """
    lab, n = label_image(labels, n_regions=n_regions)
    t = _binary(truth, "truth", lab.shape)
    r = mask_array(roi, (lab.shape[0], lab.shape[1]), "roi")
    total, pos = _region_counts(lab, t, r, n)
    out: np.ndarray = (total > 0) & (2 * pos >= total)
    return out


def oracle_scores(
    labels: Any, truth: Any, roi: Any = None, *, zero_division: float = 0.0
) -> SegmentationScores:
    """Scores of :func:`oracle_labels`: the ceiling a segmentation sets.

    ``labels``, ``truth`` and ``roi`` may be single arrays or sequences (as
    in :func:`segmentation_scores`). The difference between a classifier's
    scores and these is its classification error; the difference between
    these and 1 is the segmentation's.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.metrics import oracle_scores
    >>> oracle_scores(np.array([[0, 0, 0, 1]]), np.array([[1, 1, 0, 0]])).accuracy
    0.75
    """
    single = isinstance(labels, np.ndarray) and labels.ndim == 2
    if not single and not isinstance(labels, (list, tuple)):
        raise InvalidInputError(f"labels: expected an (M, N) label image or a sequence of them, got {type(labels).__name__}")
    if not single and not isinstance(truth, (list, tuple)):
        raise InvalidInputError(f"truth: expected a sequence of masks to match labels, got {type(truth).__name__}")
    labs = [labels] if single else list(labels)
    truths = [truth] if single else list(truth)
    if len(labs) != len(truths):
        raise InvalidInputError(f"truth: expected {len(labs)} masks to match labels, got {len(truths)}")
    if single or roi is None or (isinstance(roi, np.ndarray) and roi.ndim == 2):
        rois: list[Any] = [roi] * len(labs)
    else:
        rois = list(roi)
    preds = []
    for lab, t, r in zip(labs, truths, rois):
        la = label_image(lab)[0]
        preds.append(oracle_labels(la, t, r)[la])
    if single:
        return segmentation_scores(preds[0], truths[0], rois[0], zero_division=zero_division)
    return segmentation_scores(preds, truths, rois, zero_division=zero_division)
