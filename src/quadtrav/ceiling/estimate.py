"""What R walks per pose say about the best accuracy any classifier of the pose can reach.

At pose i the robot gets through with probability p_i; the walks that reached it give
``successes`` s_i of ``walks`` n_i. A classifier sees the pose, never the walk, so the best
one says traversable where p_i > 1/2 and reaches the **Bayes ceiling** E[max(p, 1 - p)];
two walks disagree with probability 2p(1 - p), so **d** = E[2p(1 - p)].

- d is estimated without bias from each pose's own walks: 2 s (n - s) / (n (n - 1)), the
  share of its pairs of walks that disagree (poses with two walks or more).
- max(p, 1 - p) has no unbiased estimator from n draws, and the plug-in max(s/n, 1 - s/n)
  is biased upward (p = 1/2 with n = 8 gives 0.64 on average, not 0.5). The finite-R
  correction estimates the distribution of p over the poses instead: its nonparametric
  maximum-likelihood estimate on a grid (EM over the binomial likelihood of every pose's
  s of n), of which E[max(p, 1 - p)] is then a plain integral. It is consistent as poses
  grow whatever R is; the tests check it by simulation.
- The NPMLE pools every pose into one distribution of p, which assumes p does not depend
  on how many walks reached the pose. On hard ground it does (fewer walks reach, and those
  that do are coin flips), so :func:`stratified_ceiling` estimates the distribution apart
  in each stratum (a family of terrain) and weighs the strata by their reached poses.
- A classifier's expected accuracy on the poses, E[p where it says traversable, else
  1 - p], is linear in p, so s/n estimates it without bias; its ECE is against s/n too.

Intervals come from a bootstrap over poses (:func:`bootstrap`) or, where poses of one
terrain are not independent, over terrains within each family (:func:`terrain_bootstrap`):
the ceiling and every classifier's expected accuracy on the same resampled terrains, so their
differences are paired.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import binom

GRID = 101
"""Grid points of p in [0, 1] for the estimated distribution."""


def _counts(successes: np.ndarray, walks: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                               np.ndarray]:
    """The distinct (s, n) of the poses with a walk, and how many poses have each."""
    keep = walks > 0
    pairs = np.column_stack([successes[keep], walks[keep]]).astype(np.int64)
    if not len(pairs):
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    distinct, count = np.unique(pairs, axis=0, return_counts=True)
    return distinct[:, 0], distinct[:, 1], count.astype(np.float64)


def p_distribution(successes: np.ndarray, walks: np.ndarray, grid: int = GRID,
                   iterations: int = 1000) -> tuple[np.ndarray, np.ndarray]:
    """The NPMLE of the distribution of p over poses: (grid points, their masses)."""
    s, n, count = _counts(np.asarray(successes), np.asarray(walks))
    points = np.linspace(0.0, 1.0, grid)
    mass = np.full(grid, 1.0 / grid)
    if not len(s) or count.sum() <= 0:
        return points, mass
    likelihood = binom.pmf(s[:, None], n[:, None], points[None, :])  # (distinct, grid)
    share = count / count.sum()
    for _ in range(iterations):
        joint = likelihood * mass
        posterior = joint / np.maximum(joint.sum(axis=1, keepdims=True), 1e-300)
        mass = share @ posterior
    return points, mass


def bayes_ceiling(successes: np.ndarray, walks: np.ndarray) -> float:
    """E[max(p, 1 - p)] under the estimated distribution of p (NaN without walks)."""
    if not (np.asarray(walks) > 0).any():
        return float("nan")
    points, mass = p_distribution(successes, walks)
    return float(mass @ np.maximum(points, 1.0 - points))


def stratified_ceiling(successes: np.ndarray, walks: np.ndarray, strata: np.ndarray) -> float:
    """E[max(p, 1 - p)] with the distribution of p estimated apart in each stratum
    (:func:`bayes_ceiling`), the strata weighed by their poses with a walk (NaN without)."""
    successes, walks, strata = (np.asarray(a) for a in (successes, walks, strata))
    reached = walks > 0
    if not reached.any():
        return float("nan")
    total = 0.0
    for stratum in np.unique(strata[reached]):
        inside = strata == stratum
        total += (reached & inside).sum() * bayes_ceiling(successes[inside], walks[inside])
    return float(total / reached.sum())


def plug_in_ceiling(successes: np.ndarray, walks: np.ndarray) -> float:
    """The mean of max(s/n, 1 - s/n) over poses with a walk: biased upward for small n."""
    keep = np.asarray(walks) > 0
    if not keep.any():
        return float("nan")
    p = np.asarray(successes)[keep] / np.asarray(walks)[keep]
    return float(np.mean(np.maximum(p, 1.0 - p)))


def pair_disagreement(successes: np.ndarray, walks: np.ndarray) -> float:
    """E[2p(1 - p)] from each pose's pairs of walks (poses with two walks or more)."""
    s, n = np.asarray(successes, np.float64), np.asarray(walks, np.float64)
    keep = n >= 2
    if not keep.any():
        return float("nan")
    return float(np.mean(2.0 * s[keep] * (n[keep] - s[keep]) / (n[keep] * (n[keep] - 1.0))))


def expected_accuracy(says_traversable: np.ndarray, successes: np.ndarray,
                      walks: np.ndarray) -> float:
    """E[p where the classifier says traversable, else 1 - p] over poses with a walk."""
    keep = np.asarray(walks) > 0
    if not keep.any():
        return float("nan")
    p = np.asarray(successes)[keep] / np.asarray(walks)[keep]
    return float(np.mean(np.where(np.asarray(says_traversable)[keep], p, 1.0 - p)))


def calibration_error(prob: np.ndarray, successes: np.ndarray, walks: np.ndarray,
                      bins: int = 10) -> float:
    """ECE of P(traversable) against the walks' success fraction: the pose-weighted mean
    of |mean prob - mean s/n| over equal-width probability bins."""
    keep = np.asarray(walks) > 0
    if not keep.any():
        return float("nan")
    prob = np.asarray(prob, np.float64)[keep]
    p = np.asarray(successes)[keep] / np.asarray(walks)[keep]
    which = np.minimum((prob * bins).astype(int), bins - 1)
    error = 0.0
    for b in np.unique(which):
        inside = which == b
        error += inside.sum() * abs(prob[inside].mean() - p[inside].mean())
    return float(error / len(prob))


def bootstrap(statistic, arrays: list[np.ndarray], resamples: int, seed: int,
              level: float = 0.95) -> list[float | None]:
    """Percentile interval of ``statistic(*arrays)`` over resamples of the poses."""
    n = len(arrays[0])
    if n == 0:
        return [None, None]
    rng = np.random.default_rng(seed)
    values = []
    for _ in range(resamples):
        rows = rng.integers(0, n, n)
        values.append(statistic(*(a[rows] for a in arrays)))
    return percentile_interval(np.asarray(values, np.float64), level)


def terrain_bootstrap(statistic, arrays: list[np.ndarray], terrain: np.ndarray,
                      strata: np.ndarray, resamples: int, seed: int) -> np.ndarray:
    """``statistic(*arrays)`` (a number or a vector) over ``resamples`` resamples of whole
    terrains: within each stratum (a family: each terrain lies in one) its terrains drawn with
    replacement, every pose of a drawn terrain taken. Returns (resamples, k) values."""
    terrain, strata = np.asarray(terrain), np.asarray(strata)
    rng = np.random.default_rng(seed)
    groups = [[np.flatnonzero(terrain == t) for t in np.unique(terrain[strata == f])]
              for f in np.unique(strata)]
    values = []
    for _ in range(resamples):
        rows = np.concatenate([group[k] for group in groups
                               for k in rng.integers(0, len(group), len(group))])
        values.append(np.atleast_1d(statistic(*(a[rows] for a in arrays))))
    return np.asarray(values, np.float64)


def percentile_interval(values: np.ndarray, level: float = 0.95) -> list[float | None]:
    """The percentile interval of bootstrap values (one column), None where none is
    finite."""
    values = np.asarray(values, np.float64)
    values = values[np.isfinite(values)]
    if not len(values):
        return [None, None]
    tail = 100 * (1 - level) / 2
    return [float(np.percentile(values, tail)), float(np.percentile(values, 100 - tail))]
