"""Histogram thresholding: Otsu, the separability η and recursive Otsu.

These work on histograms (a few hundred bins), so they are numpy code: the
pixel work is building the histogram, which :func:`histogram` does in one
pass. Conventions follow scikit-image: a threshold ``t`` splits the levels
into ``C0 = [0, t]`` and ``C1 = [t + 1, L - 1]``, so ``image > t`` is the
bright class, as with :func:`skimage.filters.threshold_otsu`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from . import _core
from ._validate import as_array, choice_param, float_param, int_param, mask_array, real_array
from .errors import InvalidDtypeError, InvalidInputError

__all__ = [
    "histogram",
    "smooth_histogram",
    "otsu_threshold",
    "separability",
    "recursive_otsu",
    "count_peaks",
    "RecursiveOtsu",
]


#: Most levels :func:`histogram` counts (2**24).
MAX_BINS = 1 << 24


def histogram(image: Any, mask: Any = None, *, n_bins: int = 256) -> np.ndarray:
    """Histogram of a uint8 (or small-integer) image over an optional mask.

    Parameters
    ----------
    image : (M, N) array_like of uint8 or uint16
        Levels ``0 .. n_bins - 1``.
    mask : (M, N) array_like of bool, optional
        Only pixels where the mask is True are counted.
    n_bins : int, optional
        Number of levels (default 256); a level ``>= n_bins`` is an error.

    Returns
    -------
    (n_bins,) ndarray of int64
        Pixel counts per level (uint8 images are counted in the native
        core, in parallel; others with ``numpy.bincount``).

    Raises
    ------
    InvalidDtypeError
        Not an unsigned integer image.
    InvalidInputError
        Wrong dimensionality, mask of another shape, or a level out of range.

    Examples
    --------
    >>> import numpy as np
    >>> histogram(np.array([[0, 1, 1]], dtype=np.uint8), n_bins=3)
    array([1, 2, 0])
    """
    a = as_array(image, "image")
    if a.dtype not in (np.uint8, np.uint16):
        raise InvalidDtypeError(f"image must be uint8 or uint16, got {a.dtype}")
    if a.ndim != 2:
        raise InvalidInputError(f"image must be 2-D (M, N), got shape {a.shape}")
    n_bins = int_param("n_bins", n_bins, 1, MAX_BINS)
    m = mask_array(mask, a.shape) if mask is not None else None
    if a.dtype == np.uint8 and n_bins >= 256:
        counts = _core.masked_histogram(np.ascontiguousarray(a), m).astype(np.int64)
        return np.concatenate([counts, np.zeros(int(n_bins) - 256, np.int64)]) if n_bins > 256 else counts
    values = a if m is None else a[m]
    if values.size and (int(values.min()) < 0 or int(values.max()) >= n_bins):
        raise InvalidInputError(f"image: levels must lie in [0, n_bins = {n_bins}), found [{values.min()}, {values.max()}]")
    return np.bincount(values.ravel(), minlength=n_bins).astype(np.int64, copy=False)


def smooth_histogram(hist: Any, sigma: float = 2.0, *, truncate: float = 4.0) -> np.ndarray:
    """Gaussian smoothing of a histogram, in bins.

    The grey-regions paper smooths the purity histogram with a Gaussian of
    σ = 2 bins before thresholding, to remove unreliable peaks and valleys.
    Out-of-range bins count as empty (zero padding), so no mass is invented
    at the ends; mass that spills past the ends is dropped.

    Parameters
    ----------
    hist : (L,) array_like
        Counts or probabilities (non-negative, finite).
    sigma : float, optional
        Standard deviation in bins; 0 returns a float copy.
    truncate : float, optional
        Kernel radius in standard deviations (as scipy.ndimage).

    Returns
    -------
    (L,) ndarray of float64

    Examples
    --------
    >>> smooth_histogram([0, 0, 4, 0, 0], sigma=1.0).round(2)
    array([0.22, 0.97, 1.6 , 0.97, 0.22])
    """
    h = _hist(hist)
    sigma = float_param("sigma", sigma, 0.0, 1e4)
    truncate = float_param("truncate", truncate, 0.0, 100.0)
    if sigma == 0:
        return h.copy()
    radius = int(truncate * sigma + 0.5)
    x = np.arange(-radius, radius + 1, dtype=np.float64)
    k = np.exp(-0.5 * (x / sigma) ** 2)
    k /= k.sum()
    return np.convolve(h, k, mode="same") if h.size >= k.size else np.convolve(h, k, mode="full")[radius:-radius]


def _hist(hist: Any) -> np.ndarray:
    h = real_array(hist, "hist")
    if h.ndim != 1 or h.size == 0:
        raise InvalidInputError(f"hist must be a non-empty 1-D array, got shape {h.shape}")
    if not np.all(np.isfinite(h)) or np.any(h < 0):
        raise InvalidInputError("hist must be finite and non-negative")
    return h


def _nonempty_hist(hist: Any) -> np.ndarray:
    h = _hist(hist)
    if h.sum() <= 0:
        raise InvalidInputError("hist is empty (all counts are 0)")
    return h


def _otsu(h: np.ndarray) -> tuple[int, float, np.ndarray]:
    """k*, η and η(t) for a histogram h (float64, non-negative, nonzero sum)."""
    total = h.sum()
    p = h / total
    i = np.arange(h.size, dtype=np.float64)
    omega = np.cumsum(p)
    mu = np.cumsum(i * p)
    mu_t = mu[-1]
    var_t = float(np.dot((i - mu_t) ** 2, p))
    valid = (omega > 1e-12) & (omega < 1.0 - 1e-12)
    sb = np.zeros_like(omega)
    sb[valid] = (mu_t * omega[valid] - mu[valid]) ** 2 / (omega[valid] * (1.0 - omega[valid]))
    if var_t <= 0.0 or not valid.any():
        nz = np.flatnonzero(h)
        return int(nz[0]), 0.0, np.zeros_like(omega)
    eta = sb / var_t
    k = int(np.argmax(np.where(valid, sb, -1.0)))  # first maximum: smallest k on ties
    return k, float(min(eta[k], 1.0)), eta


def otsu_threshold(hist: Any) -> int:
    """Otsu's threshold of a histogram.

    k* maximises the between-class variance σ_B²(k); the classes are
    ``[0, k]`` and ``[k + 1, L - 1]``; ties go to the smallest k. A
    histogram with a single occupied level returns that level (as
    :func:`skimage.filters.threshold_otsu` does for a constant image).

    Parameters
    ----------
    hist : (L,) array_like
        Non-negative counts with a positive sum.

    Returns
    -------
    int

    Examples
    --------
    >>> otsu_threshold([5, 5, 0, 0, 5, 5])
    1
    """
    return _otsu(_nonempty_hist(hist))[0]


def separability(hist: Any) -> np.ndarray:
    """Otsu's separability η(t) = σ_B²(t) / σ_T² for every threshold t.

    Parameters
    ----------
    hist : (L,) array_like
        Non-negative counts with a positive sum.

    Returns
    -------
    (L,) ndarray of float64
        η(t) in [0, 1]; 0 where a class is empty or σ_T² = 0.

    Examples
    --------
    >>> separability([1, 0, 1]).round(3)
    array([1., 1., 0.])
    """
    return np.clip(_otsu(_nonempty_hist(hist))[2], 0.0, 1.0)


def count_peaks(hist: Any) -> int:
    """Number of local maxima of a histogram.

    A level i is a maximum when ``h[i] > h[i-1]`` (or i = 0) and
    ``h[i] >= h[i+1]`` (or i = L-1), and ``h[i] > 0``: a plateau counts once,
    at its left end.

    Examples
    --------
    >>> count_peaks([0, 3, 3, 1, 2, 0])
    2
    """
    h = _hist(hist)
    left = np.concatenate(([True], h[1:] > h[:-1]))
    right = np.concatenate((h[:-1] >= h[1:], [True]))
    return int(np.count_nonzero(left & right & (h > 0)))


@dataclass(frozen=True)
class RecursiveOtsu:
    """Result of :func:`recursive_otsu`.

    Attributes
    ----------
    thresholds : tuple of int
        One per recursion, in the order found (decreasing for ``keep="dark"``).
    etas : tuple of float
        Separability η of each threshold on the sub-histogram it split.
    stop : str
        Why the recursion stopped: ``"iterations"``, ``"eta"``,
        ``"min_pixels"``, ``"peaks"``, ``"levels"`` or ``"empty"``.
    """

    thresholds: tuple[int, ...]
    etas: tuple[float, ...]
    stop: str

    @property
    def last(self) -> int | None:
        """The final threshold, or None when none was found."""
        return self.thresholds[-1] if self.thresholds else None


def recursive_otsu(
    hist: Any,
    max_iterations: int = 3,
    *,
    eta_min: float = 0.0,
    min_pixels: float = 0.0,
    min_peaks: int = 0,
    keep: Literal["dark", "bright"] = "dark",
) -> RecursiveOtsu:
    """Recursive Otsu thresholding (Cheriet, Said and Suen 1998).

    Each step applies Otsu to the current sub-histogram, records the
    threshold and its η, and recurses into the kept class: ``[lo, k]`` for
    ``keep="dark"`` (the grey-regions paper searches toward low purity),
    ``[k + 1, hi]`` for ``"bright"``. The recursion stops, before recording a
    threshold, when:

    * ``max_iterations`` thresholds have been found (the paper's a-priori
      number; its example stops after 3: τ = 99, 56, 34),
    * η of the new split is below ``eta_min`` (the rest is not bimodal),
    * the class to split has fewer than ``min_pixels`` pixels (a count, or a
      fraction of the whole histogram when < 1) — rule ``"min_pixels"``,
    * it has fewer than ``min_peaks`` local maxima — rule ``"peaks"``, the
      paper's "until no new peak is found" (a maximum is a level higher than
      its left neighbour and not lower than its right one, ends included;
      run it on a smoothed histogram),
    * it holds fewer than 2 occupied levels, or has zero variance.

    Equivalent to repeated :func:`skimage.filters.threshold_otsu` on the
    kept pixels (``image[image <= t]``), which is how it is tested.

    Parameters
    ----------
    hist : (L,) array_like
        Non-negative (possibly smoothed) counts.
    max_iterations : int, optional
        Maximum number of thresholds (default 3).
    eta_min : float, optional
        Minimum separability in [0, 1] (default 0: no η rule).
    min_pixels : float, optional
        Minimum mass of the class to split; a value below 1 is a fraction of
        the total.
    min_peaks : int, optional
        Minimum number of local maxima of the class to split (default 0:
        no peak rule; 2 asks for a bimodal class).
    keep : {"dark", "bright"}, optional
        Which class to recurse into.

    Returns
    -------
    RecursiveOtsu

    Examples
    --------
    >>> import numpy as np
    >>> h = np.zeros(256); h[[40, 120, 200]] = [100, 100, 300]
    >>> recursive_otsu(h, 2).thresholds
    (120, 40)
    """
    h = _hist(hist)
    max_iterations = int_param("max_iterations", max_iterations, 0, 64)
    eta_min = float_param("eta_min", eta_min, 0.0, 1.0)
    min_pixels = float_param("min_pixels", min_pixels, 0.0)
    min_peaks = int_param("min_peaks", min_peaks, 0, 2**31)
    choice_param("keep", keep, ("dark", "bright"))
    total = h.sum()
    if total <= 0:
        return RecursiveOtsu((), (), "empty")
    floor = min_pixels * total if min_pixels < 1 else min_pixels
    lo, hi = 0, h.size - 1
    ts: list[int] = []
    etas: list[float] = []
    stop = "iterations"
    while len(ts) < max_iterations:
        sub = h[lo : hi + 1]
        mass = sub.sum()
        if mass <= 0 or np.count_nonzero(sub) < 2:
            stop = "levels" if mass > 0 else "empty"
            break
        if mass < floor:
            stop = "min_pixels"
            break
        if min_peaks and count_peaks(sub) < min_peaks:
            stop = "peaks"
            break
        k, eta, _ = _otsu(sub)
        if eta <= 0.0:
            stop = "levels"
            break
        if eta < eta_min:
            stop = "eta"
            break
        t = lo + k
        ts.append(t)
        etas.append(eta)
        if keep == "dark":
            hi = t
        else:
            lo = t + 1
    return RecursiveOtsu(tuple(ts), tuple(etas), stop)
