"""How the protocols split a set, on hand-made sets."""

from __future__ import annotations

import numpy as np
import pytest

from quadtrav.dataset.records import PatchSet
from quadtrav.protocols.splits import patch_split, trajectory_split

STEP = 0.0225  # metres between samples of a walk at 0.45 m/s and 20 Hz


def walked_set(maps: int = 2, starts: int = 10, repeats: int = 2, samples: int = 20,
               name: str = "train") -> PatchSet:
    """``maps`` maps, each with ``starts`` starts walked ``repeats`` times along +x, one
    start per metre of y; a sample every 2.25 cm."""
    rows = [(m, s, r, k) for m in range(maps) for s in range(starts) for r in range(repeats)
            for k in range(samples)]
    terrain, group, repeat, k = (np.array(c) for c in zip(*rows, strict=True))
    n = len(rows)
    trial = group * repeats + repeat
    pose = np.stack([1.0 + STEP * k + 0.01 * repeat, 1.0 + group, np.zeros(n)], axis=1)
    return PatchSet(patches=np.zeros((n, 4, 4), np.float16), label=(k % 3 > 0).astype(np.int8),
                    advancement=np.zeros(n), terrain=terrain, family=np.zeros(n),
                    pose=pose.astype(np.float32), trial=trial, group=group,
                    meta={"set": name, "terrains": [f"map{i}" for i in range(maps)],
                          "families": ["f"]})


def test_trajectory_split_keeps_every_start_and_trial_whole_on_one_side():
    patch_set = walked_set()
    split = trajectory_split(patch_set, 0.2, seed=0)
    side = np.full(len(patch_set), -1)
    for k, rows in enumerate((split.train, split.val, split.test)):
        assert (side[rows] == -1).all()  # disjoint
        side[rows] = k
    assert (side >= 0).all()  # and every sample somewhere
    for key in (patch_set.trial, patch_set.group):
        for m in range(2):
            for unit in np.unique(key[patch_set.terrain == m]):
                rows = (patch_set.terrain == m) & (key == unit)
                assert len(np.unique(side[rows])) == 1
    for m in range(2):  # 20% of each map's 10 starts held out: one to val, one to test
        groups = patch_set.group[patch_set.terrain == m]
        for rows in (split.val, split.test):
            held = patch_set.group[rows][patch_set.terrain[rows] == m]
            assert len(np.unique(held)) == 1 and np.isin(held, groups).all()


def test_trajectory_split_is_seeded():
    patch_set = walked_set()
    first, again = (trajectory_split(patch_set, 0.2, seed=3) for _ in range(2))
    other = trajectory_split(patch_set, 0.2, seed=4)
    np.testing.assert_array_equal(first.test, again.test)
    assert not np.array_equal(first.test, other.test)


def test_trajectory_split_needs_recorded_starts():
    patch_set = walked_set()
    patch_set.group[:] = -1
    with pytest.raises(ValueError, match="start"):
        trajectory_split(patch_set, 0.2, seed=0)


def test_patch_split_is_seeded_disjoint_and_sized():
    split = patch_split(1000, [0.8, 0.1, 0.1], seed=1)
    parts = np.concatenate([split.train, split.val, split.test])
    assert sorted(parts.tolist()) == list(range(1000))
    assert (len(split.train), len(split.val), len(split.test)) == (800, 100, 100)
    np.testing.assert_array_equal(patch_split(1000, [0.8, 0.1, 0.1], seed=1).val, split.val)
    assert not np.array_equal(patch_split(1000, [0.8, 0.1, 0.1], seed=2).val, split.val)
