"""Traversability metrics against scikit-learn, and the cluster bootstrap's behaviour."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from sklearn import metrics as skm

from quadtrav.errors import QuadtravError
from quadtrav.evaluate.metrics import (
    METRIC_KEYS,
    auc_score,
    bootstrap_intervals,
    classification_metrics,
    confusion,
    group_metrics,
)


def scored(n: int, seed: int, ties: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Labels and informative scores; with ``ties``, scores rounded to 0.1 (many ties)."""
    rng = np.random.default_rng(seed)
    label = rng.integers(0, 2, n)
    prob = np.clip(0.35 * label + 0.65 * rng.random(n), 0.0, 1.0)
    return label, (np.round(prob, 1) if ties else prob)


def clustered(groups: int, per_group: int, seed: int) -> tuple[np.ndarray, ...]:
    """Samples whose classifier quality varies per group (terrain): label, prob, group."""
    rng = np.random.default_rng(seed)
    group = np.repeat(np.arange(groups), per_group)
    label = rng.integers(0, 2, group.size)
    skill = rng.uniform(0.0, 0.6, groups)[group]
    prob = skill * label + (1 - skill) * rng.random(group.size)
    return label, prob, group


@pytest.mark.parametrize("ties", [False, True])
@pytest.mark.parametrize("threshold", [0.5, 0.3])
def test_metrics_match_sklearn(ties: bool, threshold: float) -> None:
    label, prob = scored(2000, seed=3, ties=ties)
    pred = (prob >= threshold).astype(int)
    got = classification_metrics(label, prob, threshold=threshold)
    assert list(got) == list(METRIC_KEYS)
    precision, recall, f1, _ = skm.precision_recall_fscore_support(label, pred, labels=[0, 1])
    tn, fp, fn, tp = skm.confusion_matrix(label, pred, labels=[0, 1]).ravel()
    expected = {
        "accuracy": skm.accuracy_score(label, pred),
        "balanced_accuracy": skm.balanced_accuracy_score(label, pred),
        "auc": skm.roc_auc_score(label, prob),
        "fpr": fp / (fp + tn), "fnr": fn / (fn + tp),
        "precision_traversable": precision[1], "recall_traversable": recall[1],
        "f1_traversable": f1[1],
        "precision_blocked": precision[0], "recall_blocked": recall[0], "f1_blocked": f1[0],
        "samples": 2000, "traversable_share": label.mean(),
    }
    for key, value in expected.items():
        assert got[key] == pytest.approx(value, rel=1e-12, abs=1e-12), key


def test_auc_with_heavy_ties_matches_sklearn() -> None:
    rng = np.random.default_rng(5)
    label = rng.integers(0, 2, 500)
    prob = rng.integers(0, 3, 500) / 2.0
    assert auc_score(label, prob) == pytest.approx(skm.roc_auc_score(label, prob), abs=1e-12)
    assert auc_score([0, 1, 0, 1], [0.5] * 4) == 0.5


def test_confusion_matches_sklearn() -> None:
    label, prob = scored(300, seed=1)
    pred = prob >= 0.5
    counts = confusion(label, pred)
    assert counts.dtype == np.int64 and counts.shape == (2, 2)
    np.testing.assert_array_equal(counts, skm.confusion_matrix(label, pred, labels=[0, 1]))


def test_undefined_ratios_are_nan() -> None:
    only_traversable = classification_metrics([1, 1, 1], [0.9, 0.2, 0.7])
    assert math.isnan(only_traversable["fpr"])
    assert math.isnan(only_traversable["auc"])
    assert math.isnan(only_traversable["recall_blocked"])
    assert only_traversable["precision_blocked"] == 0.0
    assert math.isnan(only_traversable["balanced_accuracy"])
    assert only_traversable["fnr"] == pytest.approx(1 / 3)
    assert only_traversable["accuracy"] == pytest.approx(2 / 3)
    never_traversable = classification_metrics([0, 0, 1], [0.1, 0.2, 0.3])
    assert math.isnan(never_traversable["precision_traversable"])
    assert never_traversable["f1_traversable"] == 0.0
    all_blocked_right = classification_metrics([0, 0], [0.1, 0.2])
    assert math.isnan(all_blocked_right["f1_traversable"])
    assert all_blocked_right["fpr"] == 0.0


@pytest.mark.parametrize("label, prob", [
    ([], []),
    ([0, 1], [0.5]),
    ([0, 2], [0.5, 0.5]),
    ([0, 1], [0.5, float("nan")]),
    ([[0, 1]], [[0.5, 0.5]]),
])
def test_bad_input_raises(label: list, prob: list) -> None:
    with pytest.raises(QuadtravError):
        classification_metrics(label, prob)


def test_bootstrap_contains_point_and_is_deterministic() -> None:
    label, prob, group = clustered(24, 400, seed=0)
    point = classification_metrics(label, prob)
    first = bootstrap_intervals(label, prob, group, n_resamples=500, seed=7)
    assert first == bootstrap_intervals(label, prob, group, n_resamples=500, seed=7)
    assert first != bootstrap_intervals(label, prob, group, n_resamples=500, seed=8)
    for key in ("accuracy", "balanced_accuracy", "auc", "fpr", "f1_traversable"):
        low, high = first[key]
        assert low < point[key] < high, key


def test_bootstrap_widens_with_fewer_groups_and_exceeds_sample_bootstrap() -> None:
    label, prob, group = clustered(24, 200, seed=1)

    def width(mask: np.ndarray, groups: np.ndarray, key: str = "accuracy") -> float:
        low, high = bootstrap_intervals(label[mask], prob[mask], groups[mask],
                                        n_resamples=400)[key]
        return high - low

    everything = np.ones(label.size, bool)
    assert width(group < 4, group) > 1.5 * width(everything, group)
    per_sample = np.arange(label.size)
    assert width(everything, group) > 1.5 * width(everything, per_sample)


def test_single_group_gives_zero_width() -> None:
    label, prob = scored(500, seed=2)
    intervals = bootstrap_intervals(label, prob, np.zeros(500, int), n_resamples=200)
    point = classification_metrics(label, prob)
    for key, (low, high) in intervals.items():
        assert low == high, key
        assert low == pytest.approx(point[key], abs=1e-9), key  # few distinct scores: exact


def test_bootstrap_binned_auc_is_close_and_fast() -> None:
    rng = np.random.default_rng(4)
    n = 100_000
    group = rng.integers(0, 24, n)
    label = rng.integers(0, 2, n)
    prob = np.clip(0.3 * label + 0.7 * rng.random(n), 0, 1)
    started = time.perf_counter()
    intervals = bootstrap_intervals(label, prob, group, n_resamples=1000)
    assert time.perf_counter() - started < 1.0
    single = bootstrap_intervals(label, prob, np.zeros(n, int), n_resamples=10)
    assert single["auc"][0] == pytest.approx(skm.roc_auc_score(label, prob), abs=1e-3)
    low, high = intervals["auc"]
    assert low < skm.roc_auc_score(label, prob) < high


def test_bootstrap_skips_undefined_resamples() -> None:
    label = np.array([1, 1, 0, 0, 1, 1])
    prob = np.array([0.9, 0.8, 0.1, 0.6, 0.7, 0.2])
    group = np.array([0, 0, 1, 1, 2, 2])
    intervals = bootstrap_intervals(label, prob, group, n_resamples=300)
    assert all(not math.isnan(v) for v in intervals["fpr"])
    only_traversable = bootstrap_intervals([1, 1], [0.3, 0.8], [0, 1], n_resamples=50)
    assert all(math.isnan(v) for v in only_traversable["fpr"])


def test_group_metrics_by_code_and_name() -> None:
    label = np.array([1, 0, 0, 1, 1, 0])
    prob = np.array([0.9, 0.7, 0.2, 0.4, 0.8, 0.1])
    codes = np.array([0, 0, 0, 1, 1, 1])
    names = ["stairs", "hills", "unused"]
    by_code = group_metrics(label, prob, codes, names)
    assert list(by_code) == names
    assert by_code["stairs"]["accuracy"] == pytest.approx(2 / 3)
    assert by_code["stairs"]["fpr"] == pytest.approx(1 / 2)
    assert by_code["stairs"]["samples"] == 3
    assert by_code["stairs"]["traversable_share"] == pytest.approx(1 / 3)
    assert by_code["hills"]["accuracy"] == pytest.approx(2 / 3)
    assert by_code["hills"]["fpr"] == 0.0
    assert by_code["unused"]["samples"] == 0 and math.isnan(by_code["unused"]["accuracy"])
    by_name = group_metrics(label, prob, np.array(names)[codes], names)
    np.testing.assert_equal(by_name, by_code)
    with pytest.raises(QuadtravError):
        group_metrics(label, prob, codes + 5, names)
    with pytest.raises(QuadtravError):
        group_metrics(label, prob, ["rocks"] * 6, names)
