"""Binary classification metrics for traversability, with terrain-clustered bootstrap intervals.

Conventions: label 1 = traversable, 0 = not ("blocked"); ``prob`` = P(traversable); a sample
is predicted traversable iff ``prob >= threshold``. Traversable is the positive class, so
``fpr`` is the share of blocked samples predicted traversable: the error that sends a robot
onto terrain it cannot cross. ``fnr`` is the share of traversable samples predicted blocked.

Everything here is computed from counts, in numpy only: a 2x2 confusion matrix for the
thresholded metrics and, for the ROC-AUC, per-class histograms of ``prob`` (the Mann-Whitney
statistic counts, for each traversable sample, the blocked samples scored below it, ties
counted half). Counts add up over samples, so the counts of each group (terrain), computed
once, give the counts of any resample of groups by one matrix product. That is what makes
the cluster bootstrap vectorised, 1000 resamples of 100k samples in milliseconds, where
calling a per-sample library metric (scikit-learn, the tests' oracle) 1000 times would take
seconds.

Undefined ratios (0/0: the fpr of a set without blocked samples, the precision of a class
never predicted, the AUC of a set with one class) are NaN, never an error. Empty or
malformed input raises :class:`~quadtrav.errors.QuadtravError`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from quadtrav.errors import QuadtravError

THRESHOLD = 0.5
"""Default decision threshold on P(traversable)."""

METRIC_KEYS = (
    "accuracy", "balanced_accuracy", "auc", "fpr", "fnr",
    "precision_traversable", "recall_traversable", "f1_traversable",
    "precision_blocked", "recall_blocked", "f1_blocked",
    "samples", "traversable_share",
)
"""The keys of :func:`classification_metrics`, in order."""

GROUP_KEYS = ("accuracy", "fpr", "fnr", "samples", "traversable_share")
"""The keys of each group's entry in :func:`group_metrics`."""

AUC_BINS = 1024
"""Score bins of the bootstrap's AUC (see :func:`bootstrap_intervals`)."""


# ----------------------------------------------------------------------------- validation

def _labels(label: np.ndarray | Sequence, where: str) -> np.ndarray:
    """``label`` as a 1-D int64 array of 0 and 1."""
    label = np.asarray(label)
    if label.ndim != 1:
        raise QuadtravError(where, f"labels must be a 1-D array, got shape {label.shape}")
    if label.size == 0:
        raise QuadtravError(where, "no samples: the labels are empty")
    if label.dtype.kind not in "biuf" or not np.isin(label, (0, 1)).all():
        raise QuadtravError(where, "labels must be 0 (blocked) or 1 (traversable)")
    return label.astype(np.int64)


def _inputs(label: np.ndarray | Sequence, prob: np.ndarray | Sequence,
            where: str) -> tuple[np.ndarray, np.ndarray]:
    """(label as int64 0/1, prob as float64), both 1-D, of equal length, prob finite."""
    label = _labels(label, where)
    prob = np.asarray(prob, dtype=np.float64)
    if prob.shape != label.shape:
        raise QuadtravError(where, f"prob has shape {prob.shape}, the labels {label.shape}: "
                                   "they must be 1-D arrays of equal length")
    if not np.isfinite(prob).all():
        raise QuadtravError(where, f"prob has {int((~np.isfinite(prob)).sum())} "
                                   "non-finite values (NaN or inf)")
    return label, prob


def _predicted(prob: np.ndarray, threshold: float, where: str) -> np.ndarray:
    """int64 0/1: predicted traversable iff ``prob >= threshold``."""
    if not np.isfinite(threshold):
        raise QuadtravError(where, f"threshold must be a finite number, got {threshold}")
    return (prob >= threshold).astype(np.int64)


def _group_index(groups: np.ndarray | Sequence, size: int,
                 where: str) -> tuple[np.ndarray, np.ndarray]:
    """(distinct group values, index of each sample's group into them)."""
    groups = np.asarray(groups)
    if groups.shape != (size,):
        raise QuadtravError(where, f"groups has shape {groups.shape}, expected ({size},): "
                                   "one group per sample")
    values, index = np.unique(groups, return_inverse=True)
    return values, index.reshape(-1)


# ----------------------------------------------------------------------------- counts

def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """num / den elementwise, NaN where den is 0."""
    num, den = np.broadcast_arrays(np.asarray(num, np.float64), np.asarray(den, np.float64))
    return np.divide(num, den, out=np.full(num.shape, np.nan), where=den > 0)


def confusion(label: np.ndarray | Sequence, pred: np.ndarray | Sequence) -> np.ndarray:
    """2x2 int64 counts: rows = actual (0 blocked, 1 traversable), columns = predicted.

    ``pred`` is the 0/1 (or bool) prediction, not the probability."""
    label = _labels(label, "confusion")
    pred = np.asarray(pred)
    if pred.shape != label.shape:
        raise QuadtravError("confusion", f"pred has shape {pred.shape}, the labels "
                                         f"{label.shape}: they must be of equal length")
    if pred.dtype.kind not in "biuf" or not np.isin(pred, (0, 1)).all():
        raise QuadtravError("confusion", "predictions must be 0 (blocked) or 1 (traversable)")
    return np.bincount(2 * label + pred.astype(np.int64), minlength=4).reshape(2, 2)


def _count_metrics(counts: np.ndarray) -> dict[str, np.ndarray]:
    """The thresholded metrics (all keys but ``auc``) from confusion counts (..., 2, 2),
    each an array of shape (...), vectorised over the leading axes."""
    counts = np.asarray(counts, np.float64)
    tn, fp = counts[..., 0, 0], counts[..., 0, 1]
    fn, tp = counts[..., 1, 0], counts[..., 1, 1]
    blocked, traversable = tn + fp, fn + tp
    samples = blocked + traversable
    recall_t, recall_b = _ratio(tp, traversable), _ratio(tn, blocked)
    return {
        "accuracy": _ratio(tn + tp, samples),
        "balanced_accuracy": (recall_t + recall_b) / 2,
        "fpr": _ratio(fp, blocked),
        "fnr": _ratio(fn, traversable),
        "precision_traversable": _ratio(tp, tp + fp),
        "recall_traversable": recall_t,
        "f1_traversable": _ratio(2 * tp, 2 * tp + fp + fn),
        "precision_blocked": _ratio(tn, tn + fn),
        "recall_blocked": recall_b,
        "f1_blocked": _ratio(2 * tn, 2 * tn + fn + fp),
        "samples": samples,
        "traversable_share": _ratio(traversable, samples),
    }


def _auc_from_histograms(hist: np.ndarray) -> np.ndarray:
    """ROC-AUC from per-class score histograms (..., 2, B): [..., 0, :] blocked and
    [..., 1, :] traversable counts per score bin, bins in increasing score order.

    Mann-Whitney: each (traversable, blocked) pair scores 1 if the traversable sample's bin
    is higher, 1/2 if it is the same bin; NaN without both classes."""
    blocked, traversable = hist[..., 0, :], hist[..., 1, :]
    below = np.cumsum(blocked, axis=-1) - blocked
    wins = (traversable * (below + 0.5 * blocked)).sum(axis=-1)
    return _ratio(wins, traversable.sum(axis=-1) * blocked.sum(axis=-1))


def _histograms(label: np.ndarray, bins: np.ndarray, n_bins: int) -> np.ndarray:
    """Per-class counts of each score bin, (2, n_bins) float64."""
    return np.bincount(label * n_bins + bins, minlength=2 * n_bins).reshape(2, n_bins) \
        .astype(np.float64)


def auc_score(label: np.ndarray | Sequence, prob: np.ndarray | Sequence) -> float:
    """Exact ROC-AUC (ties counted half, = scikit-learn's ``roc_auc_score``); NaN unless
    both classes occur."""
    label, prob = _inputs(label, prob, "auc")
    values, bins = np.unique(prob, return_inverse=True)
    return float(_auc_from_histograms(_histograms(label, bins.reshape(-1), len(values))))


def _score_bins(prob: np.ndarray, n_bins: int) -> tuple[np.ndarray, int]:
    """(bin of each sample, number of bins) for the bootstrap AUC. One bin per distinct score
    when there are at most ``n_bins`` of them (exact AUC), else bins between quantiles of
    ``prob``, so each holds about 1/n_bins of the samples; equal scores share a bin."""
    values = np.unique(prob)
    if len(values) <= n_bins:
        edges = values[1:]
    else:
        edges = np.unique(np.quantile(prob, np.linspace(0.0, 1.0, n_bins + 1)[1:-1]))
    return np.searchsorted(edges, prob, side="right"), len(edges) + 1


# ----------------------------------------------------------------------------- public API

def classification_metrics(label: np.ndarray | Sequence, prob: np.ndarray | Sequence,
                           threshold: float = THRESHOLD) -> dict[str, float]:
    """The metrics of :data:`METRIC_KEYS` for labels (1 traversable, 0 blocked) and scores
    ``prob`` = P(traversable), predicted traversable iff ``prob >= threshold``.

    ``auc`` is exact (Mann-Whitney, ties half); ``samples`` is the sample count and
    ``traversable_share`` the share of label 1. Undefined ratios are NaN."""
    label, prob = _inputs(label, prob, "classification_metrics")
    pred = _predicted(prob, threshold, "classification_metrics")
    values = _count_metrics(confusion(label, pred))
    values["auc"] = np.asarray(auc_score(label, prob))
    return {key: float(values[key]) for key in METRIC_KEYS}


def bootstrap_intervals(label: np.ndarray | Sequence, prob: np.ndarray | Sequence,
                        groups: np.ndarray | Sequence, n_resamples: int = 1000,
                        level: float = 0.95, seed: int = 0, threshold: float = THRESHOLD,
                        auc_bins: int = AUC_BINS) -> dict[str, tuple[float, float]]:
    """Cluster-bootstrap percentile intervals ``(low, high)`` of every metric of
    :data:`METRIC_KEYS`, at confidence ``level``.

    Resampling is over groups (``groups``: one terrain id per sample, any sortable values):
    patches of one terrain are strongly correlated, so resampling patches would understate
    the uncertainty. Each resample draws as many groups as there are, with replacement,
    and pools their samples. Deterministic for a given ``seed``; one group gives
    zero-width intervals.

    The thresholded metrics are exact for each resample. The AUC is computed from score
    histograms: exact when ``prob`` has at most ``auc_bins`` distinct values, else with
    ``auc_bins`` quantile bins of ``prob``, pairs within one bin counted half (an error of
    the order of 1/auc_bins, far below the bootstrap's spread). Resamples where a metric is
    undefined (e.g. no blocked sample for the fpr) are left out of its interval; a metric
    undefined in every resample gets ``(nan, nan)``."""
    where = "bootstrap_intervals"
    label, prob = _inputs(label, prob, where)
    if n_resamples < 1 or not 0.0 < level < 1.0 or auc_bins < 1:
        raise QuadtravError(where, f"need n_resamples >= 1, 0 < level < 1 and auc_bins >= 1, "
                                   f"got {n_resamples}, {level} and {auc_bins}")
    pred = _predicted(prob, threshold, where)
    values, group = _group_index(groups, len(label), where)
    n_groups = len(values)

    group_counts = np.bincount(4 * group + 2 * label + pred, minlength=4 * n_groups)
    bins, n_bins = _score_bins(prob, auc_bins)

    draws = np.random.default_rng(seed).integers(0, n_groups, size=(n_resamples, n_groups))
    rows = np.repeat(np.arange(n_resamples), n_groups)
    weights = np.bincount(rows * n_groups + draws.ravel(), minlength=n_resamples * n_groups)
    weights = weights.reshape(n_resamples, n_groups).astype(np.float64)

    counts = weights @ group_counts.reshape(n_groups, 4).astype(np.float64)
    resampled = _count_metrics(counts.reshape(n_resamples, 2, 2))
    hist = _resampled_histograms(weights, group, label * n_bins + bins, 2 * n_bins)
    resampled["auc"] = _auc_from_histograms(hist.reshape(n_resamples, 2, n_bins))
    return {key: _percentile_interval(resampled[key], level) for key in METRIC_KEYS}


def _resampled_histograms(weights: np.ndarray, group: np.ndarray, cell: np.ndarray,
                          n_cells: int) -> np.ndarray:
    """Histograms (R, n_cells) of each sample's ``cell`` (class and score bin), pooled over
    the groups of each resample, ``weights`` (R, G) = how often each group was drawn.

    With few groups, per-group histograms (G, n_cells) times the weights (R G n_cells
    operations); with many (e.g. one per sample), weighted counts of the samples
    themselves (R N operations), a block of resamples at a time to bound memory."""
    n_resamples, n_groups = weights.shape
    if n_groups * n_cells <= len(cell):
        group_hist = np.bincount(group * n_cells + cell, minlength=n_groups * n_cells)
        return weights @ group_hist.reshape(n_groups, n_cells).astype(np.float64)
    out = np.empty((n_resamples, n_cells))
    block = max(1, 2**22 // len(cell))
    for start in range(0, n_resamples, block):
        sample_weights = weights[start:start + block][:, group]
        rows = len(sample_weights)
        flat = (np.arange(rows)[:, None] * n_cells + cell).ravel()
        counts = np.bincount(flat, weights=sample_weights.ravel(), minlength=rows * n_cells)
        out[start:start + rows] = counts.reshape(rows, n_cells)
    return out


def _percentile_interval(values: np.ndarray, level: float) -> tuple[float, float]:
    """The central ``level`` percentile interval of the defined (non-NaN) ``values``."""
    values = values[~np.isnan(values)]
    if values.size == 0:
        return (float("nan"), float("nan"))
    tail = 50.0 * (1.0 - level)
    low, high = np.percentile(values, [tail, 100.0 - tail])
    return (float(low), float(high))


def group_metrics(label: np.ndarray | Sequence, prob: np.ndarray | Sequence,
                  groups: np.ndarray | Sequence, names: Sequence[str],
                  threshold: float = THRESHOLD) -> dict[str, dict[str, float]]:
    """Per group name, the metrics of :data:`GROUP_KEYS` (accuracy, fpr, fnr, samples,
    traversable_share), e.g. per terrain family.

    ``groups`` holds each sample's group either as an integer code into ``names`` or as the
    name itself. Every name gets an entry, in the order of ``names``; a group without
    samples has ``samples`` 0 and NaN ratios."""
    where = "group_metrics"
    label, prob = _inputs(label, prob, where)
    pred = _predicted(prob, threshold, where)
    codes = _group_codes(groups, names, len(label), where)
    counts = np.bincount(4 * codes + 2 * label + pred, minlength=4 * len(names))
    values = _count_metrics(counts.reshape(len(names), 2, 2))
    return {name: {key: float(values[key][i]) for key in GROUP_KEYS}
            for i, name in enumerate(names)}


def _group_codes(groups: np.ndarray | Sequence, names: Sequence[str], size: int,
                 where: str) -> np.ndarray:
    """Each sample's index into ``names``, from integer codes or names."""
    names = list(names)
    if len(set(names)) != len(names):
        raise QuadtravError(where, f"group names must be distinct, got {names}")
    groups = np.asarray(groups)
    if groups.shape != (size,):
        raise QuadtravError(where, f"groups has shape {groups.shape}, expected ({size},): "
                                   "one group per sample")
    if groups.dtype.kind in "iub":
        codes = groups.astype(np.int64)
        if codes.size and (codes.min() < 0 or codes.max() >= len(names)):
            raise QuadtravError(where, f"group codes must lie in [0, {len(names)}), got "
                                       f"[{codes.min()}, {codes.max()}]")
        return codes
    index = {name: i for i, name in enumerate(names)}
    unknown = sorted({str(g) for g in groups.tolist()} - set(map(str, names)))
    if unknown:
        raise QuadtravError(where, f"groups not among the names: {unknown[:5]}")
    return np.array([index[g] for g in groups.tolist()], dtype=np.int64)
