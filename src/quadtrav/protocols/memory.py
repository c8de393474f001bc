"""What a split lets a model remember: near-copies of test patches among the training ones.

Pure functions of two :class:`~quadtrav.dataset.records.PatchSet` (a split's training and
test parts). Poses are compared on the same map only (by terrain name), in metres, with the
heading scaled in: ``d = sqrt(dx^2 + dy^2 + (k * dheading)^2)``, ``k`` metres per degree
(0.01 weighs 5 degrees like 5 cm), the heading difference taken the short way round.

- :func:`leakage`: the share of test patches with a training patch of the same map within
  each radius of its base *and* within a heading tolerance: a near-copy whose outcome ahead
  is most likely the same;
- :func:`nearest_by_pose`: each test patch's nearest training patch of the same map and its
  distance (none where the map has no training patch);
- :func:`nearest_by_content`: each query patch's nearest training patch by height content
  (L2 over the patch, any map);
- :func:`memorizer_scores`: the classifier that learns nothing, each test patch given its
  nearest neighbour's label: where it answers, how often it is right, and with the training
  part's majority label where it does not.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from quadtrav.dataset.records import PatchSet

NONE = -1
"""The neighbour index of a test patch whose map has no training patch."""


def _maps(part: PatchSet) -> np.ndarray:
    return np.asarray(part.meta["terrains"])[part.terrain]


def _turn(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| for angles in radians, the short way round."""
    return np.abs((a - b + np.pi) % (2.0 * np.pi) - np.pi)


def leakage(train: PatchSet, test: PatchSet, radii_m: list[float], yaw_deg: float
            ) -> dict[str, float]:
    """Per radius r (key ``f"{r:g}"``, metres): the share of ``test``'s patches with a patch
    of ``train`` on the same map whose base lies within r and heading within ``yaw_deg``.
    NaN for an empty test part."""
    if len(test) == 0:
        return {f"{r:g}": float("nan") for r in radii_m}
    train_maps, test_maps = _maps(train), _maps(test)
    nearest = np.full(len(test), np.inf)  # the closest base within the heading tolerance
    reach = max(radii_m)
    for name in np.intersect1d(np.unique(train_maps), np.unique(test_maps)):
        a = np.flatnonzero(test_maps == name)
        b = np.flatnonzero(train_maps == name)
        pairs = cKDTree(test.pose[a, :2].astype(np.float64)).sparse_distance_matrix(
            cKDTree(train.pose[b, :2].astype(np.float64)), reach, output_type="ndarray")
        i, j, distance = pairs["i"], pairs["j"], pairs["v"]
        aligned = _turn(test.pose[a[i], 2].astype(np.float64),
                        train.pose[b[j], 2].astype(np.float64)) <= np.radians(yaw_deg)
        np.minimum.at(nearest, a[i[aligned]], distance[aligned])
    return {f"{r:g}": float(np.mean(nearest <= r)) for r in radii_m}


def nearest_by_pose(train: PatchSet, test: PatchSet, metres_per_degree: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Per test patch: the row of ``train`` nearest to it on the same map in the pose
    distance (x, y, heading scaled by ``metres_per_degree``), and that distance; ``NONE``
    and inf where its map has no training patch."""
    scale = metres_per_degree * 180.0 / np.pi  # metres per radian
    row = np.full(len(test), NONE, np.int64)
    distance = np.full(len(test), np.inf)
    train_maps, test_maps = _maps(train), _maps(test)
    for name in np.intersect1d(np.unique(train_maps), np.unique(test_maps)):
        a = np.flatnonzero(test_maps == name)
        b = np.flatnonzero(train_maps == name)
        points = np.column_stack([train.pose[b, :2].astype(np.float64),
                                  scale * train.pose[b, 2].astype(np.float64)])
        # a heading near +-pi is near one near -+pi: the training poses once more on each
        # side of the circle, so the nearest point found is the short way round
        turn = np.array([0.0, 0.0, 2.0 * np.pi * scale])
        tiled = np.concatenate([points, points + turn, points - turn])
        queries = np.column_stack([test.pose[a, :2].astype(np.float64),
                                   scale * test.pose[a, 2].astype(np.float64)])
        found, index = cKDTree(tiled).query(queries, k=1)
        row[a], distance[a] = b[index % len(b)], found
    return row, distance


def nearest_by_content(train: PatchSet, queries: np.ndarray, chunk: int = 256) -> np.ndarray:
    """Per query patch (rows of ``queries``, (Q, P, P) heights): the row of ``train`` whose
    patch is nearest in L2 over its heights."""
    flat = train.patches.reshape(len(train), -1).astype(np.float32)
    norms = np.einsum("ij,ij->i", flat, flat)
    out = np.empty(len(queries), np.int64)
    for start in range(0, len(queries), chunk):
        block = queries[start:start + chunk].reshape(-1, flat.shape[1]).astype(np.float32)
        # |q - t|^2 = |q|^2 + |t|^2 - 2 q.t; |q|^2 is the same for every t of a query
        out[start:start + chunk] = np.argmin(norms[None, :] - 2.0 * block @ flat.T, axis=1)
    return out


def memorizer_scores(train_label: np.ndarray, test_label: np.ndarray,
                     neighbour: np.ndarray) -> dict[str, Any]:
    """The memorizer's figures: each test patch given the label of its neighbour (a row of
    the training labels, ``NONE`` for no answer). ``coverage``: the share it answers;
    ``accuracy_answered``: how often it is right there; ``accuracy``: over every test patch,
    the training part's majority label where it gives none."""
    answered = neighbour != NONE
    majority = int(np.mean(train_label) >= 0.5) if len(train_label) else 1
    said = np.where(answered, train_label[np.maximum(neighbour, 0)], majority)
    right = said == test_label
    return {"coverage": round(float(np.mean(answered)), 6) if len(test_label) else None,
            "accuracy_answered": round(float(np.mean(right[answered])), 6)
            if answered.any() else None,
            "accuracy": round(float(np.mean(right)), 6) if len(test_label) else None,
            "fallback_label": majority, "samples": int(len(test_label))}


def distance_quantiles(distance: np.ndarray, levels: tuple[float, ...] = (0.1, 0.25, 0.5,
                                                                         0.75, 0.9)
                       ) -> dict[str, float | None]:
    """Quantiles of the nearest-neighbour distances (metres) over the patches that have a
    neighbour; None where none has."""
    finite = distance[np.isfinite(distance)]
    return {f"q{round(100 * q)}": round(float(np.quantile(finite, q)), 5) if len(finite)
            else None for q in levels}
