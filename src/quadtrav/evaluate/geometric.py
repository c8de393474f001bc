"""A geometric traversability baseline: slope, roughness and step filters on each patch.

In the style of the traversability estimation of Wermelinger et al. (2016), "Navigation
planning for legged robots in challenging terrain" (ETH Zurich): three geometric features
of the terrain, each compared with a critical value the robot can just handle. A patch is
non-traversable if any feature reaches its critical value; otherwise each filter scores
``1 - value / critical`` and the traversability is their weighted mean.

Patches are what :func:`quadtrav.dataset.patches.extract` cuts: (N, P, P) heights in
metres relative to the ground under the robot, on a square grid of ``spacing_m`` metres
(1.6 m / 32 = 0.05 m by default); columns run ahead along the robot's heading, rows to its
left. The features of a patch (:data:`FEATURES`, :func:`geometric_features`):

- ``slope_rad``: the angle from vertical of the normal of the least-squares plane
  ``z = a u + b v + c`` through all of its samples, ``arctan(hypot(a, b))``;
- ``roughness_m``: the standard deviation of the heights' residuals from that plane;
- ``step_m``: the largest height range (max - min) of the residuals within any
  ``step_window`` x ``step_window`` window of samples (3 x 3 = 0.1 m by default): a wall or
  a stair edge gives a large step, a smooth slope (removed by the plane) none.

The critical values are either given or fitted on a training set by :func:`fit_geometric`,
maximising training accuracy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from quadtrav.errors import QuadtravError

FEATURES = ("slope_rad", "roughness_m", "step_m")
"""The columns of :func:`geometric_features`, and the critical values' attribute names."""

SPACING_M = 0.05
"""Default patch sample spacing: 1.6 m patch side / 32 samples."""

STEP_WINDOW = 3
"""Default step window side, in samples (0.1 m between its outer samples at 0.05 m)."""

CHUNK = 512
"""Patches per vectorised block: bounds the working memory (a few float32 copies of a
block, 2 MB each at 32 x 32) whatever the number of patches, and keeps it in cache (the
features are memory-bound: larger blocks are slower)."""


# ----------------------------------------------------------------------------- features

def _check_patches(patches: np.ndarray, where: str) -> np.ndarray:
    """``patches`` as an (N, P, P) array with P >= 3 (NaN is checked per chunk)."""
    patches = np.asarray(patches)
    if patches.ndim != 3 or patches.shape[1] != patches.shape[2] or patches.shape[1] < 3:
        raise QuadtravError(where, f"patches must be an (N, P, P) array of heights with "
                                   f"P >= 3, got shape {patches.shape}")
    if patches.dtype.kind not in "iuf":
        raise QuadtravError(where, f"patches must hold numbers, got dtype {patches.dtype}")
    return patches


def _check_positive(where: str, **values: float) -> None:
    """Raise unless every value is a finite number > 0."""
    for key, value in values.items():
        if not (isinstance(value, int | float | np.floating | np.integer)
                and np.isfinite(value) and value > 0):
            raise QuadtravError(where, f"{key} must be a finite number > 0, got {value!r}")


def plane_weights(size: int, spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(centres, weights), each (size,), of the least-squares plane fit over a patch.

    ``centres`` are the sample coordinates along either axis, metres, centred on the patch.
    On this centred square grid the design columns (u, v, 1) of ``z = a u + b v + c`` are
    orthogonal, so the plane's pseudo-inverse is precomputed as one weight per column (for
    ``a``) or row (for ``b``): ``a = sum_c weights[c] * (sum of column c)``, likewise
    ``b`` over rows, and ``c`` the mean height. Applied through row and column sums this
    needs no BLAS call (whose thread pool is slow on small products when cores are busy)."""
    centres = (np.arange(size) - (size - 1) / 2.0) * spacing_m
    return centres, centres / (size * np.sum(centres**2))


def _plane_residuals(block: np.ndarray, centres: np.ndarray,
                     weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(a, b, residuals) of the plane fit to each patch of (n, P, P) ``block``: the grade
    ``a`` ahead and ``b`` to the left (m/m, each (n,)) and the heights minus the plane."""
    a = (block.sum(axis=1) * weights).sum(axis=1)
    b = (block.sum(axis=2) * weights).sum(axis=1)
    residual = block - block.mean(axis=(1, 2))[:, None, None]
    residual -= a[:, None, None] * centres
    residual -= b[:, None, None] * centres[:, None]
    return a, b, residual


def _window_range(values: np.ndarray, window: int) -> np.ndarray:
    """Height range (max - min) of every full ``window`` x ``window`` window of (n, P, P)
    ``values``, (n, P - window + 1, P - window + 1).

    Running max and min along rows, then columns, with shifted slices (several times
    faster than ``scipy.ndimage.maximum_filter``). Windows clipped at the patch edge are
    left out: each lies inside a full window, so its range is no larger."""
    def running(op: np.ufunc, x: np.ndarray, axis: int) -> np.ndarray:
        count = x.shape[axis] - window + 1
        take = [slice(None)] * x.ndim
        take[axis] = slice(0, count)
        out = x[tuple(take)].copy()
        for offset in range(1, window):
            take[axis] = slice(offset, offset + count)
            op(out, x[tuple(take)], out=out)
        return out

    high = running(np.maximum, running(np.maximum, values, 1), 2)
    low = running(np.minimum, running(np.minimum, values, 1), 2)
    return high - low


def _chunk_features(block: np.ndarray, centres: np.ndarray, weights: np.ndarray,
                    window: int) -> np.ndarray:
    """Features (n, 3) of one block (n, P, P) of finite heights, computed in float32
    (heights of a few metres, so errors of micrometres) for speed."""
    block = block.astype(np.float32, copy=False)
    a, b, residual = _plane_residuals(block, centres.astype(np.float32),
                                      weights.astype(np.float32))
    out = np.empty((len(block), 3))
    out[:, 0] = np.arctan(np.hypot(a, b))
    out[:, 1] = residual.std(axis=(1, 2))
    out[:, 2] = _window_range(residual, window).max(axis=(1, 2))
    return out


def geometric_features(patches: np.ndarray, spacing_m: float = SPACING_M,
                       step_window: int = STEP_WINDOW, chunk: int = CHUNK) -> np.ndarray:
    """float64 (N, 3) features of (N, P, P) patches, columns :data:`FEATURES`: slope (rad),
    roughness (m) and step (m), as defined in the module docstring.

    Heights are in metres (relative to the ground under the robot: they are processed in
    float32) on a grid of ``spacing_m`` metres, ``chunk`` patches at a time. NaN or
    infinite heights raise :class:`~quadtrav.errors.QuadtravError` naming the first bad
    patch."""
    where = "geometric_features"
    patches = _check_patches(patches, where)
    _check_positive(where, spacing_m=spacing_m, chunk=chunk)
    size = patches.shape[1]
    if not (isinstance(step_window, int | np.integer) and 2 <= step_window <= size):
        raise QuadtravError(where, f"step_window must be an integer in [2, {size}], "
                                   f"got {step_window!r}")
    centres, weights = plane_weights(size, spacing_m)
    out = np.empty((len(patches), 3))
    for start in range(0, len(patches), int(chunk)):
        block = patches[start:start + int(chunk)]
        finite = np.isfinite(block).reshape(len(block), -1).all(axis=1)
        if not finite.all():
            first = start + int(np.argmin(finite))
            raise QuadtravError(where, f"patch {first} holds NaN or infinite heights")
        out[start:start + len(block)] = _chunk_features(block, centres, weights,
                                                         int(step_window))
    return out


# ----------------------------------------------------------------------------- classifier

@dataclass
class GeometricClassifier:
    """Slope, roughness and step filters with critical values; a :class:`Classifier`.

    Scores (:meth:`score`), from the ratios ``r_k = value_k / critical_k`` of the three
    features: when every ``r_k < 1`` (traversable), ``0.5 + 0.5 * weighted mean of
    (1 - r_k)``, in (0.5, 1]; otherwise (non-traversable) ``0.5 / (1 + max r_k)``, in
    (0, 0.25], decreasing with the worst ratio. So ``score >= 0.5`` iff traversable, and
    the score ranks patches (for the AUC): traversable ones by their weighted margin,
    blocked ones by how far their worst feature exceeds its critical value."""

    slope_rad: float = float(np.deg2rad(30.0))
    """Critical slope, radians (30 degrees by default)."""
    roughness_m: float = 0.05
    """Critical roughness: residual height std, metres."""
    step_m: float = 0.2
    """Critical step: largest local residual height range, metres."""
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Weights of the slope, roughness and step scores in the mean (normalised)."""
    spacing_m: float = SPACING_M
    """Patch sample spacing, metres."""
    step_window: int = STEP_WINDOW
    """Step window side, samples."""
    train_accuracy: float | None = None
    """Accuracy on the training set, when fitted by :func:`fit_geometric`."""
    name: str = "geometric"

    def __post_init__(self) -> None:
        where = "GeometricClassifier"
        _check_positive(where, slope_rad=self.slope_rad, roughness_m=self.roughness_m,
                        step_m=self.step_m, spacing_m=self.spacing_m)
        try:
            weights = np.asarray(self.weights, dtype=np.float64)
        except (TypeError, ValueError):
            weights = np.full(1, np.nan)
        if weights.shape != (3,) or not np.isfinite(weights).all() or (weights < 0).any() \
                or weights.sum() <= 0:
            raise QuadtravError(where, f"weights must be 3 finite numbers >= 0, not all 0 "
                                       f"(slope, roughness, step), got {self.weights!r}")
        self.weights = tuple(float(w) for w in weights)

    @property
    def critical(self) -> np.ndarray:
        """The critical values, (3,) in the order of :data:`FEATURES`."""
        return np.array([self.slope_rad, self.roughness_m, self.step_m])

    def traversable(self, features: np.ndarray) -> np.ndarray:
        """bool (N,): every feature of (N, 3) ``features`` below its critical value."""
        return (np.asarray(features) < self.critical).all(axis=1)

    def score(self, features: np.ndarray) -> np.ndarray:
        """float32 (N,) traversability score of (N, 3) features (see the class docstring)."""
        ratios = np.asarray(features, dtype=np.float64) / self.critical
        weights = np.asarray(self.weights) / sum(self.weights)
        worst = ratios.max(axis=1)
        margin = (1.0 - ratios) @ weights
        score = np.where(worst < 1.0, 0.5 + 0.5 * margin, 0.5 / (1.0 + worst))
        return score.astype(np.float32)

    def predict(self, patches: np.ndarray) -> np.ndarray:
        """float32 (N,) score of (N, P, P) patches, ``>= 0.5`` iff traversable."""
        return self.score(geometric_features(patches, self.spacing_m, self.step_window))

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a JSON-able dict (weights as a list)."""
        out = asdict(self)
        out["weights"] = list(self.weights)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GeometricClassifier:
        """The classifier of a :meth:`to_dict` dict; unknown keys raise."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise QuadtravError("GeometricClassifier", f"unknown keys {unknown}, expected "
                                                       f"some of {sorted(known)}")
        data = dict(data)
        if "weights" in data:
            data["weights"] = tuple(data["weights"])
        return cls(**data)


# ----------------------------------------------------------------------------- fitting

def _labels(labels: np.ndarray | Sequence, size: int, where: str) -> np.ndarray:
    """``labels`` as bool (N,): True = traversable."""
    labels = np.asarray(labels)
    if labels.shape != (size,):
        raise QuadtravError(where, f"labels have shape {labels.shape}, expected ({size},): "
                                   "one per patch")
    if size == 0:
        raise QuadtravError(where, "no training patches")
    if labels.dtype.kind not in "biuf" or not np.isin(labels, (0, 1)).all():
        raise QuadtravError(where, "labels must be 0 (blocked) or 1 (traversable)")
    return labels.astype(bool)


def _candidates(values: np.ndarray, low: float, high: float, count: int) -> np.ndarray:
    """Sorted candidate critical values in [low, high]: the window's ends, quantiles of the
    feature values inside it, all > 0."""
    inside = values[(values >= low) & (values <= high)]
    grid = [np.array([low, high])]
    if inside.size:
        grid.append(np.quantile(inside, np.linspace(0.0, 1.0, count)))
    out = np.unique(np.concatenate(grid))
    return out[out > 0]


def _grid_accuracy(features: np.ndarray, labels: np.ndarray,
                   grids: list[np.ndarray]) -> np.ndarray:
    """Training accuracy (K0, K1, K2) of every combination of candidate critical values.

    A patch is predicted traversable under (c0[i], c1[j], c2[k]) iff each feature is below
    its critical value, i.e. iff its bin counts (how many candidates are <= its feature)
    are at most (i, j, k). So a 3-D histogram of the bin counts per class, summed
    cumulatively along the three axes, counts the predicted-traversable patches of every
    combination at once."""
    shape = tuple(len(g) + 1 for g in grids)
    bins = [np.searchsorted(g, features[:, d], side="right") for d, g in enumerate(grids)]
    flat = np.ravel_multi_index(bins, shape)
    accepted = []
    for cls in (False, True):
        hist = np.bincount(flat[labels == cls], minlength=int(np.prod(shape)))
        hist = hist.reshape(shape).cumsum(0).cumsum(1).cumsum(2)
        accepted.append(hist[:-1, :-1, :-1])
    blocked = int((~labels).sum())
    return (accepted[1] + blocked - accepted[0]) / len(labels)


def _midpoint_below(values: np.ndarray, critical: float) -> float:
    """Move ``critical`` down to halfway to the largest value below it: same training
    predictions (``value < critical``), a margin on both sides."""
    below = values[values < critical]
    return float((below.max() + critical) / 2) if below.size else float(critical)


def fit_thresholds(features: np.ndarray, labels: np.ndarray | Sequence,
                   candidates: int = 32, rounds: int = 4) -> tuple[np.ndarray, float]:
    """(critical values (3,), training accuracy) maximising the accuracy of the rule
    "traversable iff every feature < its critical value" on (N, 3) ``features``.

    Coarse-to-fine grid search: the first grid per feature holds ``candidates`` quantiles
    of it plus a value above its maximum (the filter switched off); every 3-D combination
    is scored at once (:func:`_grid_accuracy`); each later round searches between the
    neighbours of the best candidates, on quantiles of the values there. Heuristic (a
    coarse grid may miss a narrow optimum), exact once a window holds few distinct values.
    Ties go to the largest critical values: the most permissive of the best rules."""
    where = "fit_thresholds"
    features = np.asarray(features, dtype=np.float64)
    if features.ndim != 2 or features.shape[1] != 3 or not np.isfinite(features).all():
        raise QuadtravError(where, f"features must be a finite (N, 3) array, got shape "
                                   f"{features.shape}")
    labels = _labels(labels, len(features), where)
    if candidates < 2 or rounds < 1:
        raise QuadtravError(where, f"need candidates >= 2 and rounds >= 1, got {candidates} "
                                   f"and {rounds}")
    top = features.max(axis=0) * 1.05 + 1e-6
    windows = [(0.0, float(t)) for t in top]
    best, accuracy = top, 0.0
    for _ in range(rounds):
        grids = [_candidates(features[:, d], lo, hi, candidates)
                 for d, (lo, hi) in enumerate(windows)]
        scores = _grid_accuracy(features, labels, grids)
        flipped = int(np.argmax(scores[::-1, ::-1, ::-1]))  # ties: the largest values
        index = tuple(n - 1 - i for n, i in
                      zip(scores.shape, np.unravel_index(flipped, scores.shape), strict=True))
        accuracy = float(scores[index])
        best = np.array([g[i] for g, i in zip(grids, index, strict=True)])
        windows = [(float(g[max(i - 1, 0)]), float(g[min(i + 1, len(g) - 1)]))
                   for g, i in zip(grids, index, strict=True)]
    critical = np.array([_midpoint_below(features[:, d], best[d]) for d in range(3)])
    return critical, accuracy


def fit_geometric(patches: np.ndarray, labels: np.ndarray | Sequence,
                  spacing_m: float = SPACING_M, weights: Sequence[float] = (1.0, 1.0, 1.0),
                  step_window: int = STEP_WINDOW, candidates: int = 32, rounds: int = 4,
                  name: str = "geometric") -> GeometricClassifier:
    """A :class:`GeometricClassifier` whose critical values maximise the accuracy on a
    TRAINING set of (N, P, P) patches and labels (1 traversable, 0 blocked).

    Features are computed once (:func:`geometric_features`), then searched by
    :func:`fit_thresholds`; ``train_accuracy`` records the accuracy reached. The weights
    do not change the decision, only the score's ranking, so they are given, not fitted."""
    patches = _check_patches(patches, "fit_geometric")
    labels = _labels(labels, len(patches), "fit_geometric")
    features = geometric_features(patches, spacing_m, step_window)
    critical, accuracy = fit_thresholds(features, labels, candidates, rounds)
    return GeometricClassifier(
        slope_rad=float(critical[0]), roughness_m=float(critical[1]), step_m=float(critical[2]),
        weights=tuple(weights), spacing_m=spacing_m, step_window=step_window,
        train_accuracy=accuracy, name=name)
