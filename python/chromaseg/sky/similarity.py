"""Similarity and decision rules of :mod:`chromaseg.sky`: Bhattacharyya, MSRC, KNN."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _core
from .._validate import as_array, int_param, real_array
from ..errors import DatabaseError, InvalidDtypeError, InvalidInputError

# -------------------------------------------------------------- classifiers


def bhattacharyya(a: Any, b: Any) -> np.ndarray:
    """Bhattacharyya coefficients of every pair of rows, as one product.

    ``a`` and ``b`` hold square-rooted normalised histograms (rows of
    :attr:`RegionDescriptors.hist`), so BC = ``a @ b.T``, clipped to
    [0, 1] against rounding. Bins that are zero in every row of ``a`` are
    skipped (region histograms are sparse), which gives the same result.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import bhattacharyya
    >>> p = np.sqrt(np.array([[0.5, 0.5, 0.0], [0.0, 0.0, 1.0]], np.float32))
    >>> bhattacharyya(p, p).round(3)
    array([[1., 0.],
           [0., 1.]], dtype=float32)
    """
    x = real_array(a, "a", ndim=2, dtype=np.float32)
    y = real_array(b, "b", ndim=2, dtype=np.float32)
    if x.shape[1] != y.shape[1]:
        raise InvalidInputError(f"a, b: expected 2-D arrays with the same number of bins, got {x.shape} and {y.shape}")
    return _bc_t(x, y.T)


def _bc_t(x: np.ndarray, yt: np.ndarray) -> np.ndarray:
    """``x @ yt`` clipped to [0, 1], over the bins that are nonzero in ``x``
    only (``yt`` is (bins, N), ideally C-contiguous so rows gather fast)."""
    cols = np.flatnonzero(x.any(axis=0))
    if cols.size < x.shape[1] // 2:
        s = x[:, cols] @ yt[cols]
    else:
        s = x @ yt
    np.clip(s, 0.0, 1.0, out=s)
    out: np.ndarray = s
    return out


def _topk_mean(s: np.ndarray, k: int) -> np.ndarray:
    if s.shape[1] == 0:
        return np.zeros(s.shape[0], np.float64)
    k = min(k, s.shape[1])
    part = np.partition(s, s.shape[1] - k, axis=1)[:, s.shape[1] - k :]
    out: np.ndarray = part.astype(np.float64).mean(axis=1)
    return out


def _k(k: Any) -> int:
    return int_param("k", k, 1, MAX_K)


#: Largest K of MSRC / KNN.
MAX_K = 10_000


def msrc(similarity_sky: Any, similarity_other: Any, k: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """The MSRC rule (paper Algorithm 1, eq. 7).

    For every test region, the score of each class is the mean of its K
    largest similarities to that class's learning regions (all of them when
    a class has fewer than K); the region is sky when
    ``score_sky >= score_other`` (ties go to sky, as the paper's ``≥``).
    With K = 1 this is the 1-nearest-neighbour rule.

    Parameters
    ----------
    similarity_sky, similarity_other : (R, Ns) and (R, No) array_like
        Similarities of the R test regions to the sky and non-sky regions.
    k : int

    Returns
    -------
    sky : (R,) ndarray of bool
    scores : (R, 2) ndarray of float64
        (score_sky, score_other).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import msrc
    >>> sky, sc = msrc([[0.9, 0.2, 0.1]], [[0.8, 0.7, 0.6]], k=2)
    >>> bool(sky[0]), sc.round(3).tolist()
    (False, [[0.55, 0.75]])
    """
    k = _k(k)
    s1 = real_array(similarity_sky, "similarity_sky", ndim=2, dtype=np.float32)
    s0 = real_array(similarity_other, "similarity_other", ndim=2, dtype=np.float32)
    if s1.shape[0] != s0.shape[0]:
        raise InvalidInputError("similarity_sky, similarity_other: expected 2-D arrays with the same rows")
    if s1.shape[1] == 0 or s0.shape[1] == 0:
        raise DatabaseError("database: MSRC needs learning regions of both classes")
    scores = np.stack([_topk_mean(s1, k), _topk_mean(s0, k)], axis=1)
    return scores[:, 0] >= scores[:, 1], scores


def knn(similarity: Any, sky: Any, k: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """K-nearest-neighbour vote with the same similarity (the paper's baseline).

    The K most similar learning regions, pooled over both classes, vote; a
    tied vote (even K) goes to the class with the larger summed similarity
    among the K, then to sky.

    Parameters
    ----------
    similarity : (R, N) array_like
        Similarities of the test regions to all learning regions.
    sky : (N,) array_like of bool
        Class of each learning region.
    k : int

    Returns
    -------
    sky : (R,) ndarray of bool
    scores : (R, 2) ndarray of float64
        Fraction of the K votes for sky and for not-sky.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import knn
    >>> out, sc = knn([[0.9, 0.8, 0.1]], [True, False, False], k=3)
    >>> bool(out[0]), sc.round(3).tolist()
    (False, [[0.333, 0.667]])
    """
    k = _k(k)
    s = real_array(similarity, "similarity", ndim=2, dtype=np.float32)
    y = as_array(sky, "sky")
    if y.dtype != np.bool_:
        raise InvalidDtypeError(f"sky: expected a boolean array, got dtype {y.dtype}")
    if s.ndim != 2 or y.ndim != 1 or s.shape[1] != y.size:
        raise InvalidInputError("similarity, sky: expected (R, N) similarities and N labels")
    if y.size == 0:
        raise DatabaseError("database: KNN needs at least one learning region")
    k = min(k, y.size)
    idx = np.argpartition(s, y.size - k, axis=1)[:, y.size - k :]
    top = np.take_along_axis(s, idx, axis=1).astype(np.float64)
    vote = y[idx]
    n_sky = vote.sum(axis=1)
    w_sky = np.where(vote, top, 0.0).sum(axis=1)
    w_oth = np.where(vote, 0.0, top).sum(axis=1)
    out = (2 * n_sky > k) | ((2 * n_sky == k) & (w_sky >= w_oth))
    scores = np.stack([n_sky / k, 1.0 - n_sky / k], axis=1)
    return out, scores


@dataclass(frozen=True)
class _SparseIndex:
    """A database's histograms by bin (CSC): bin ``b``'s nonzero entries are
    ``rows[indptr[b]:indptr[b + 1]]`` (learning-region indices, ascending)
    with values ``vals[...]``; ``sky`` is each learning region's class."""

    indptr: np.ndarray
    rows: np.ndarray
    vals: np.ndarray
    sky: np.ndarray


def _sparse_index(hist: np.ndarray, sky: np.ndarray) -> _SparseIndex:
    """The inverted index of a database's ``(N, B)`` histograms."""
    n_bins = hist.shape[1]
    r, b = np.nonzero(hist)  # row-major: by row, then bin
    order = np.argsort(b, kind="stable")  # by bin, rows ascending within a bin
    rows, bins = r[order], b[order]
    indptr = np.zeros(n_bins + 1, np.uint64)
    np.cumsum(np.bincount(bins, minlength=n_bins), out=indptr[1:])
    return _SparseIndex(
        indptr=indptr,
        rows=np.ascontiguousarray(rows, dtype=np.uint32),
        vals=np.ascontiguousarray(hist[rows, bins], dtype=np.float32),
        sky=np.ascontiguousarray(sky, dtype=bool),
    )


def _search(query: np.ndarray, index: _SparseIndex, k: int, rule: str) -> tuple[np.ndarray, np.ndarray]:
    """Native MSRC / KNN of ``query`` (R, B) float32 against ``index``: the
    decisions of :func:`msrc` / :func:`knn` with similarities summed in
    float64 (KNN ties at the K-th place taken in database order)."""
    q = np.ascontiguousarray(query, dtype=np.float32)
    sky, scores = _core.sky_search(q, index.indptr, index.rows, index.vals, index.sky, k, rule)
    return sky, scores
