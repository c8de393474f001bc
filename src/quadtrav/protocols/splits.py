"""How each evaluation protocol splits a training set, and how much its test split leaks.

Pure functions of a :class:`~quadtrav.dataset.records.PatchSet` and a seed. Each split is
three disjoint, sorted arrays of row indices (train, validation, test):

- :func:`trajectory_split` holds out whole starts of every map: a start (``group``) and all
  its repeats stay on one side, so every sample of one trial is on one side too;
- :func:`patch_split` shuffles the patches themselves, whatever map or trial they are from.

What a split lets through (near-copies of test patches among the training ones) is
measured by :mod:`quadtrav.protocols.memory`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadtrav.dataset.records import PatchSet


@dataclass(frozen=True)
class Split:
    """Row indices of one set on each side of a protocol's split."""

    train: np.ndarray
    val: np.ndarray
    test: np.ndarray


def trajectory_split(patch_set: PatchSet, holdout_share: float, seed: int) -> Split:
    """Per map, a seeded ``holdout_share`` of its starts held out (at least two where it
    has three or more, one where it has two, none where it has one), alternately to
    validation and test (the alternation runs on across maps); every other start trains.
    Raises ``ValueError`` when the set does not record its samples' starts."""
    if (patch_set.group < 0).any():
        raise ValueError("the set does not record each sample's start (group): rebuild it "
                         "with the dataset stage")
    rng = np.random.default_rng(seed)
    side = np.zeros(len(patch_set), np.int8)  # 0 train, 1 val, 2 test
    turn = 0
    for terrain in np.unique(patch_set.terrain):
        rows = np.flatnonzero(patch_set.terrain == terrain)
        starts = np.unique(patch_set.group[rows])
        held = max(int(round(holdout_share * len(starts))), 2)
        held = min(held, len(starts) - 1)
        for start in rng.permutation(starts)[:held]:
            side[rows[patch_set.group[rows] == start]] = 1 + turn % 2
            turn += 1
    return Split(*(np.flatnonzero(side == k) for k in range(3)))


def patch_split(n: int, fractions: list[float], seed: int) -> Split:
    """A seeded random permutation of ``n`` rows cut at ``fractions`` (train, val, test)."""
    if len(fractions) != 3 or min(fractions) <= 0:
        raise ValueError(f"fractions must be three positive shares, got {fractions}")
    shares = np.asarray(fractions, np.float64) / sum(fractions)
    order = np.random.default_rng(seed).permutation(n)
    cuts = np.rint(np.cumsum(shares)[:2] * n).astype(int)
    return Split(*(np.sort(part) for part in np.split(order, cuts)))
