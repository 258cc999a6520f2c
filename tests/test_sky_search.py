"""The native similarity search of the sky classifier (``_core.sky_search``,
used by ``SkyClassifier.predict``) against a numpy transcription of the MSRC
and KNN rules in float64: Bhattacharyya coefficients as one dense product,
clipped to [0, 1]; MSRC = mean of the K best per class, sky when
``score_sky >= score_other``; KNN = the K best pooled (equal similarities
taken in database order), majority vote, tied votes to the larger summed
similarity, then to sky."""

from __future__ import annotations

import numpy as np
import pytest

import chromaseg
from chromaseg import InvalidInputError, sky
from chromaseg.sky.similarity import _search, _sparse_index


def _hists(rng: np.random.Generator, n: int, bins: int, nnz: int, centre: int) -> np.ndarray:
    """Square-rooted normalised histograms with ``nnz`` nonzero bins around ``centre``."""
    out = np.zeros((n, bins), np.float32)
    for i in range(n):
        cols = np.unique(np.clip(centre + rng.integers(-3 * nnz, 3 * nnz, nnz), 0, bins - 1))
        w = rng.random(cols.size) + 0.05
        out[i, cols] = np.sqrt(w / w.sum())
    return out


def _database(rng: np.random.Generator, bins: int = 512) -> tuple[np.ndarray, np.ndarray]:
    h = np.concatenate([_hists(rng, 70, bins, 12, 100), _hists(rng, 90, bins, 12, 160)])
    y = np.zeros(h.shape[0], bool)
    y[:70] = True
    perm = rng.permutation(h.shape[0])
    return h[perm], y[perm]


def _similarity(q: np.ndarray, d: np.ndarray) -> np.ndarray:
    s: np.ndarray = np.clip(q.astype(np.float64) @ d.astype(np.float64).T, 0.0, 1.0)
    return s


def _msrc_ref(q: np.ndarray, d: np.ndarray, y: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    s = _similarity(q, d)
    sc = np.zeros((q.shape[0], 2))
    for c, cls in enumerate((y, ~y)):
        part = -np.sort(-s[:, cls], axis=1)[:, :k]
        sc[:, c] = part.mean(axis=1)
    return sc[:, 0] >= sc[:, 1], sc


def _knn_ref(q: np.ndarray, d: np.ndarray, y: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    s = _similarity(q, d)
    k = min(k, d.shape[0])
    out = np.zeros(q.shape[0], bool)
    sc = np.zeros((q.shape[0], 2))
    for i in range(q.shape[0]):
        order = np.lexsort((np.arange(d.shape[0]), -s[i]))[:k]  # similarity desc, then index
        n_sky = int(y[order].sum())
        w_sky, w_oth = s[i, order][y[order]].sum(), s[i, order][~y[order]].sum()
        out[i] = 2 * n_sky > k or (2 * n_sky == k and w_sky >= w_oth)
        sc[i] = (n_sky / k, 1 - n_sky / k)
    return out, sc


@pytest.mark.parametrize("k", [1, 2, 5, 40, 500])
def test_msrc_matches_the_numpy_transcription(k: int) -> None:
    rng = np.random.default_rng(k)
    d, y = _database(rng)
    q = np.concatenate([_hists(rng, 30, 512, 10, 100), _hists(rng, 30, 512, 10, 130), _hists(rng, 30, 512, 10, 160)])
    got, sc = _search(q, _sparse_index(d, y), k, "msrc")
    ref, rsc = _msrc_ref(q, d, y, k)
    np.testing.assert_allclose(sc, rsc, rtol=0, atol=1e-12)
    assert np.array_equal(got, ref)
    assert 0 < got.sum() < got.size  # both classes decided: the test can fail
    # And the same decisions as the public float32 rule on the same data.
    pub, _ = sky.msrc(sky.bhattacharyya(q, d[y]), sky.bhattacharyya(q, d[~y]), k)
    margin = np.abs(rsc[:, 0] - rsc[:, 1]) > 1e-5
    assert np.array_equal(pub[margin], got[margin])


@pytest.mark.parametrize("k", [1, 2, 4, 7, 1000])
def test_knn_matches_the_numpy_transcription(k: int) -> None:
    rng = np.random.default_rng(100 + k)
    d, y = _database(rng)
    q = np.concatenate([_hists(rng, 30, 512, 10, 100), _hists(rng, 30, 512, 10, 130), _hists(rng, 30, 512, 10, 160)])
    got, sc = _search(q, _sparse_index(d, y), k, "knn")
    ref, rsc = _knn_ref(q, d, y, k)
    np.testing.assert_array_equal(sc, rsc)
    assert np.array_equal(got, ref)
    if k < 100:  # K beyond the database's 160 regions: every query gets the same pooled vote
        assert 0 < got.sum() < got.size


def test_ties_hand_computed() -> None:
    # Learning regions: 0 sky, 1 other, 2 other, 3 sky -- 0..2 identical (bin 0), 3 in bin 1.
    d = np.array([[1, 0], [1, 0], [1, 0], [0, 1]], np.float32)
    y = np.array([True, False, False, True])
    idx = _sparse_index(d, y)
    q = np.array([[1, 0], [0.6, 0.8]], np.float32)
    # KNN K = 1: the three at similarity 1 tie; database order takes region 0 (sky).
    assert _search(q[:1], idx, 1, "knn")[0].tolist() == [True]
    # K = 2: regions 0 and 1 -> one vote each, equal summed similarity -> sky.
    assert _search(q[:1], idx, 2, "knn")[0].tolist() == [True]
    # K = 3: 0, 1, 2 -> two of three votes for not-sky.
    out, sc = _search(q[:1], idx, 3, "knn")
    assert out.tolist() == [False] and sc.tolist() == [[1 / 3, 1 - 1 / 3]]
    # MSRC K = 1 on the second query: sky best 0.8 (region 3), other best 0.6.
    out, sc = _search(q, idx, 1, "msrc")
    np.testing.assert_allclose(sc, [[1.0, 1.0], [np.float32(0.8), np.float32(0.6)]], atol=1e-7)
    assert out.tolist() == [True, True]  # the first query's tie goes to sky (>=)
    # An all-zero query scores (0, 0): sky by the rule's >=, as the public msrc.
    z = np.zeros((1, 2), np.float32)
    assert _search(z, idx, 3, "msrc")[1].tolist() == [[0.0, 0.0]]


def test_results_do_not_depend_on_the_thread_count() -> None:
    rng = np.random.default_rng(7)
    d, y = _database(rng)
    q = _hists(rng, 200, 512, 10, 130)
    idx = _sparse_index(d, y)
    before = chromaseg.get_num_threads()
    try:
        chromaseg.set_num_threads(1)
        a = _search(q, idx, 5, "msrc")
        chromaseg.set_num_threads(2)
        b = _search(q, idx, 5, "msrc")
    finally:
        chromaseg.set_num_threads(before)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_classifier_uses_the_native_search_with_the_transcribed_rule() -> None:
    rng = np.random.default_rng(3)

    def frame() -> tuple[np.ndarray, np.ndarray]:
        img = np.empty((48, 48, 3), np.uint8)
        img[:24] = (110, 160, 230)
        img[24:] = (60, 90, 40)
        img[30:40, 10:20] = (150, 180, 220)  # a bright facade patch
        img = np.clip(img + rng.normal(0, 9, img.shape), 0, 255).astype(np.uint8)
        truth = np.zeros((48, 48), bool)
        truth[:24] = True
        return img, truth

    train = [frame() for _ in range(4)]
    clf = sky.SkyClassifier(min_region=5, scale=1, q=512.0, refine=False)
    clf.fit([i for i, _ in train], [m for _, m in train])
    img, _ = frame()
    pred = clf.predict_regions(img)
    d = clf._describe(*clf._prepare(img, None)[:1], pred.labels, None)
    valid = d.counts > 0
    ref, rsc = _msrc_ref(d.hist[valid], clf.database.hist, clf.database.sky, clf.k)
    assert np.array_equal(pred.sky[valid], ref)
    np.testing.assert_allclose(pred.scores[valid], rsc, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda a: a.__setitem__("indptr", a["indptr"][:-1]), "indptr"),
        (lambda a: a.__setitem__("query", a["query"][:, :-1].copy()), "query"),
        (lambda a: a.__setitem__("rows", a["rows"] + np.uint32(1000)), "rows"),
        (lambda a: a.__setitem__("vals", np.where(a["vals"] > 0.5, np.nan, a["vals"]).astype(np.float32)), "vals"),
        (lambda a: a.__setitem__("indptr", a["indptr"][::-1].copy()), "indptr"),
        (lambda a: a.__setitem__("rule", "nearest"), "rule"),
        (lambda a: a.__setitem__("k", 0), "k"),
    ],
)
def test_the_native_entry_point_refuses_a_bad_index(edit: object, match: str) -> None:
    rng = np.random.default_rng(0)
    d, y = _database(rng, 64)
    idx = _sparse_index(d, y)
    a = {"query": d[:3].copy(), "indptr": idx.indptr, "rows": idx.rows, "vals": idx.vals, "sky": idx.sky,
         "k": 5, "rule": "msrc"}
    edit(a)  # type: ignore[operator]
    with pytest.raises(InvalidInputError, match=match):
        chromaseg._core.sky_search(a["query"], a["indptr"], a["rows"], a["vals"], a["sky"], a["k"], a["rule"])


def test_many_query_regions_in_several_groups() -> None:
    # More regions than the native search holds at once (512): same scores.
    rng = np.random.default_rng(11)
    d, y = _database(rng, 128)
    q = np.concatenate([_hists(rng, 600, 128, 6, 40), _hists(rng, 600, 128, 6, 60)])
    for rule, ref in (("msrc", _msrc_ref), ("knn", _knn_ref)):
        got, sc = _search(q, _sparse_index(d, y), 3, rule)
        rg, rsc = ref(q, d, y, 3)
        np.testing.assert_allclose(sc, rsc, rtol=0, atol=1e-12)
        assert np.array_equal(got, rg)
