"""Calibrated probabilities: a classifier's score mapped to the chance its patch is
traversable, fitted on the ``val`` set, and the measures of how well that holds.

A CNN's softmax and the geometric baseline's margin are both scores in [0, 1], but neither
is a probability: 0.8 from one source does not mean what 0.8 means from another, so one
planner threshold (``dwa.reject_below``) would treat the sources differently. Each source
gets an isotonic regression (scikit-learn's :class:`~sklearn.isotonic.IsotonicRegression`:
the monotone step function that fits the val labels best in least squares, so it never
reorders patches, though it may tie neighbours within one step, which can move ROC-AUC
slightly), kept as its
breakpoints so that applying it is one :func:`numpy.interp` (the same linear
interpolation between breakpoints, clipped at the ends, as scikit-learn's ``predict``).

The expected calibration error (Guo et al. 2017) is the mean over equal-width bins of
|fraction traversable - mean P| weighted by the bin's share of patches.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quadtrav.errors import QuadtravError

CALIBRATION_FILE = Path("data/calibration/calibration.json")
"""Where the ``calibrate`` stage writes every classifier's calibration."""


@dataclass(frozen=True)
class Calibration:
    """A monotone map from a classifier's score to calibrated P(traversable)."""

    scores: tuple[float, ...]
    """Breakpoints on the score axis, increasing."""
    probabilities: tuple[float, ...]
    """Calibrated P at each breakpoint, non-decreasing, in [0, 1]."""

    def apply(self, score: np.ndarray) -> np.ndarray:
        """Calibrated P of scores (any shape, dtype kept for floats); a score that is not
        finite stays not finite (a planner treats it as blocked)."""
        score = np.asarray(score)
        out = np.interp(score, self.scores, self.probabilities)
        out = np.where(np.isfinite(score), out, score)
        return out.astype(score.dtype if np.issubdtype(score.dtype, np.floating) else np.float64)

    def to_dict(self) -> dict[str, list[float]]:
        return {"scores": [round(v, 6) for v in self.scores],
                "probabilities": [round(v, 6) for v in self.probabilities]}

    @classmethod
    def from_dict(cls, values: dict) -> Calibration:
        scores = tuple(float(v) for v in values["scores"])
        probabilities = tuple(float(v) for v in values["probabilities"])
        if not scores or len(scores) != len(probabilities):
            raise ValueError("scores and probabilities must be non-empty and of one length")
        if np.any(np.diff(scores) < 0) or np.any(np.diff(probabilities) < 0):
            raise ValueError("scores and probabilities must be non-decreasing")
        if min(probabilities) < 0 or max(probabilities) > 1:
            raise ValueError("probabilities must lie in [0, 1]")
        return cls(scores, probabilities)


def fit(score: np.ndarray, label: np.ndarray) -> Calibration:
    """The isotonic calibration of ``score`` (N,) against the 0/1 ``label`` (N,)."""
    from sklearn.isotonic import IsotonicRegression

    score = np.asarray(score, np.float64)
    label = np.asarray(label, np.float64)
    if score.shape != label.shape or score.ndim != 1 or not len(score):
        raise ValueError("score and label must be two non-empty 1-D arrays of one length")
    finite = np.isfinite(score)
    model = IsotonicRegression(y_min=0.0, y_max=1.0, increasing=True, out_of_bounds="clip")
    model.fit(score[finite], label[finite])
    return Calibration(tuple(float(v) for v in model.X_thresholds_),
                       tuple(float(v) for v in model.y_thresholds_))


@dataclass(frozen=True)
class Reliability:
    """A reliability diagram's bins (equal width over [0, 1])."""

    edges: np.ndarray
    """(B + 1,) bin edges."""
    count: np.ndarray
    """(B,) patches in each bin."""
    mean_p: np.ndarray
    """(B,) mean P of the patches in each bin (NaN where empty)."""
    fraction: np.ndarray
    """(B,) fraction traversable in each bin (NaN where empty)."""

    @property
    def ece(self) -> float:
        """Expected calibration error: sum over bins of share x |fraction - mean P|."""
        filled = self.count > 0
        share = self.count[filled] / self.count.sum()
        return float(np.sum(share * np.abs(self.fraction[filled] - self.mean_p[filled])))


def reliability(prob: np.ndarray, label: np.ndarray, bins: int = 15) -> Reliability:
    """The reliability bins of P(traversable) ``prob`` against 0/1 ``label``; a P of
    exactly 1 falls in the last bin."""
    prob = np.asarray(prob, np.float64)
    label = np.asarray(label, np.float64)
    edges = np.linspace(0.0, 1.0, bins + 1)
    which = np.clip(np.digitize(prob, edges[1:-1], right=False), 0, bins - 1)
    count = np.bincount(which, minlength=bins).astype(np.int64)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_p = np.bincount(which, prob, minlength=bins) / count
        fraction = np.bincount(which, label, minlength=bins) / count
    return Reliability(edges, count, mean_p, fraction)


def expected_calibration_error(prob: np.ndarray, label: np.ndarray, bins: int = 15) -> float:
    return reliability(prob, label, bins).ece


def load_calibrations(path: Path = CALIBRATION_FILE) -> dict[str, Calibration]:
    """Each classifier's calibration from the ``calibrate`` stage's file; faults are one
    :class:`QuadtravError` naming it."""
    path = Path(path)
    if not path.is_file():
        raise QuadtravError(path, "no calibration (run `dvc repro calibrate`)")
    try:
        record = json.loads(path.read_text())
        return {str(name): Calibration.from_dict(entry)
                for name, entry in record["classifiers"].items()}
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise QuadtravError(path, f"not a calibration file ({exc})") from exc
