"""Segmentation scores against scikit-learn (sheet I.3) and the oracle score."""

from __future__ import annotations

import numpy as np
import pytest

from chromaseg import InvalidDtypeError, InvalidInputError, metrics

sklearn_metrics = pytest.importorskip("sklearn.metrics")


def _sk(p: np.ndarray, t: np.ndarray) -> dict[str, float]:
    p, t = p.ravel(), t.ravel()
    return {
        "recall": sklearn_metrics.recall_score(t, p, zero_division=0),
        "precision": sklearn_metrics.precision_score(t, p, zero_division=0),
        "f1": sklearn_metrics.f1_score(t, p, zero_division=0),
        "accuracy": sklearn_metrics.accuracy_score(t, p),
        "mcc": sklearn_metrics.matthews_corrcoef(t, p),
    }


@pytest.mark.parametrize("seed", range(8))
def test_scores_match_sklearn(seed: int) -> None:
    rng = np.random.default_rng(seed)
    h, w = rng.integers(1, 40, 2)
    t = rng.random((h, w)) < rng.random()
    p = np.where(rng.random((h, w)) < 0.8, t, ~t)
    ref = _sk(p, t)
    assert metrics.recall(p, t) == pytest.approx(ref["recall"], abs=1e-12)
    assert metrics.precision(p, t) == pytest.approx(ref["precision"], abs=1e-12)
    assert metrics.f1_score(p, t) == pytest.approx(ref["f1"], abs=1e-12)
    assert metrics.accuracy(p, t) == pytest.approx(ref["accuracy"], abs=1e-12)
    assert metrics.mcc(p, t) == pytest.approx(ref["mcc"], abs=1e-12)
    s = metrics.segmentation_scores(p, t)
    for k, v in ref.items():
        assert getattr(s, k) == pytest.approx(v, abs=1e-12)
        assert s.pooled[k] == pytest.approx(v, abs=1e-12)


def test_roi_counts_only_its_pixels() -> None:
    rng = np.random.default_rng(3)
    t = rng.random((30, 30)) < 0.4
    p = rng.random((30, 30)) < 0.5
    roi = rng.random((30, 30)) < 0.6
    ref = _sk(p[roi], t[roi])
    s = metrics.segmentation_scores(p, t, roi)
    for k, v in ref.items():
        assert getattr(s, k) == pytest.approx(v, abs=1e-12)
    c = metrics.confusion(p, t, roi)
    assert c.n == roi.sum()
    assert c.tp == np.sum(p & t & roi) and c.fn == np.sum(~p & t & roi)


def test_sequences_mean_and_pooled() -> None:
    rng = np.random.default_rng(5)
    preds, truths = [], []
    for shape in [(10, 12), (20, 7), (5, 5)]:
        t = rng.random(shape) < 0.5
        preds.append(np.where(rng.random(shape) < 0.7, t, ~t))
        truths.append(t)
    s = metrics.segmentation_scores(preds, truths)
    per = [_sk(p, t) for p, t in zip(preds, truths)]
    for j, k in enumerate(metrics.SegmentationScores.names):
        np.testing.assert_allclose(s.per_image[:, j], [d[k] for d in per], atol=1e-12)
        assert getattr(s, k) == pytest.approx(np.mean([d[k] for d in per]), abs=1e-12)
    pooled = _sk(np.concatenate([p.ravel() for p in preds]), np.concatenate([t.ravel() for t in truths]))
    for k, v in pooled.items():
        assert s.pooled[k] == pytest.approx(v, abs=1e-12)


def test_zero_denominators_follow_sklearn() -> None:
    t = np.zeros((4, 4), bool)
    p = np.zeros((4, 4), bool)
    assert metrics.recall(p, t) == 0.0 and metrics.precision(p, t) == 0.0 and metrics.f1_score(p, t) == 0.0
    t2 = np.zeros((4, 4), bool)
    t2[0, 0] = True  # sklearn warns on a single class in both; one positive in truth only
    assert metrics.mcc(p, t2) == 0.0 == sklearn_metrics.matthews_corrcoef(t2.ravel(), p.ravel())
    assert metrics.mcc(p, t) == 0.0
    assert metrics.accuracy(p, t) == 1.0
    assert metrics.recall(p, t, zero_division=1) == 1.0
    assert metrics.mcc(np.ones((4, 4), bool), np.ones((4, 4), bool)) == 0.0


def test_mcc_large_counts_do_not_overflow() -> None:
    c = metrics.Confusion(tp=3 * 10**9, fp=10**8, tn=4 * 10**9, fn=2 * 10**8)
    num = c.tp * c.tn - c.fp * c.fn
    den = float(c.tp + c.fp) * (c.tp + c.fn) * (c.tn + c.fp) * (c.tn + c.fn)
    assert metrics.mcc(c) == pytest.approx(num / np.sqrt(den), rel=1e-12)
    assert -1.0 <= metrics.mcc(c) <= 1.0


def test_integer_masks_and_confusion_sum() -> None:
    p = np.array([[255, 0], [255, 255]], np.uint8)
    t = np.array([[1, 0], [0, 1]], np.int64)
    c = metrics.confusion(p, t)
    assert c == metrics.Confusion(tp=2, fp=1, tn=1, fn=0)
    assert (c + c).tp == 4


def test_oracle_labels_and_scores() -> None:
    rng = np.random.default_rng(0)
    labels = rng.integers(0, 20, (25, 25)).astype(np.uint32)
    t = rng.random((25, 25)) < 0.5
    roi = rng.random((25, 25)) < 0.8
    lab = metrics.oracle_labels(labels, t, roi)
    for r in range(20):
        inside = (labels == r) & roi
        n = inside.sum()
        assert lab[r] == (n > 0 and 2 * np.sum(t & inside) >= n)
    s = metrics.oracle_scores(labels, t, roi)
    assert s.accuracy == pytest.approx(metrics.accuracy(lab[labels], t, roi))
    # A segmentation that follows the truth exactly has a perfect oracle.
    exact = t.astype(np.uint32)
    assert metrics.oracle_scores(exact, t).accuracy == 1.0
    # No classifier of a segmentation's regions beats its oracle.
    for _ in range(5):
        guess = rng.random(20) < 0.5
        assert metrics.accuracy(guess[labels], t, roi) <= s.accuracy + 1e-12


def test_bad_input() -> None:
    p = np.zeros((3, 3), bool)
    with pytest.raises(InvalidInputError, match="truth"):
        metrics.confusion(p, np.zeros((3, 4), bool))
    with pytest.raises(InvalidInputError, match="2-D"):
        metrics.confusion(np.zeros(3, bool), np.zeros(3, bool))
    with pytest.raises(InvalidDtypeError, match="pred"):
        metrics.confusion(np.zeros((3, 3)), p)
    with pytest.raises(InvalidInputError, match="roi"):
        metrics.accuracy(p, p, np.zeros((3, 3), bool))
    with pytest.raises(InvalidInputError, match="roi"):
        metrics.segmentation_scores(p, p, np.zeros((3, 3), bool))
    with pytest.raises(InvalidInputError, match="zero_division"):
        metrics.recall(p, p, zero_division=2)
    with pytest.raises(InvalidInputError, match="truth"):
        metrics.segmentation_scores([p, p], [p])
    with pytest.raises(InvalidInputError, match="no mask"):
        metrics.segmentation_scores([], [])
    with pytest.raises(InvalidDtypeError, match="labels"):  # as every label consumer (regions._labels)
        metrics.oracle_labels(np.zeros((3, 3)), p)
