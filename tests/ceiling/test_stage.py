"""The probe's pose sample and its per-pose tallies, on hand-made sets."""

from __future__ import annotations

import numpy as np

from quadtrav.ceiling.config import CeilingConfig
from quadtrav.ceiling.stage import pose_outcomes, sample_poses
from quadtrav.ceiling.walks import NOT_REACHED, UNLABELED
from quadtrav.dataset.records import PatchSet
from quadtrav.heightmap import Heightmap


def poses_set() -> PatchSet:
    """Two families on one 10 x 10 m map: 50 poses heading +x at x = 0.5..9.5 each."""
    n = 100
    x = np.tile(np.linspace(0.5, 9.5, 50), 2)
    pose = np.column_stack([x, np.full(n, 5.0), np.zeros(n)]).astype(np.float32)
    return PatchSet(patches=np.zeros((n, 2, 2)), label=np.ones(n, np.int8),
                    advancement=np.zeros(n), terrain=np.zeros(n, np.int16),
                    family=np.repeat([0, 1], 50), pose=pose,
                    meta={"terrains": ["m"], "families": ["a", "b"]})


def test_poses_are_split_over_families_and_leave_room_for_the_approach():
    patch_set = poses_set()
    maps = {"m": Heightmap(np.zeros((201, 201)), 0.05)}
    cfg = CeilingConfig(poses=11, approach_m=1.5)
    rows = sample_poses(patch_set, maps, cfg, margin_m=1.0, seed=[0, 0])
    assert sorted(np.bincount(patch_set.family[rows]).tolist()) == [5, 6]
    assert (patch_set.pose[rows, 0] - 1.5 >= 1.0).all()  # the start 1.5 m behind, inside
    np.testing.assert_array_equal(rows, sample_poses(patch_set, maps, cfg, 1.0, [0, 0]))
    assert not np.array_equal(rows, sample_poses(patch_set, maps, cfg, 1.0, [1, 0]))


def test_pose_outcomes_count_labeled_walks_apart_from_the_rest():
    arrays = {"target": np.array([0, 0, 0, 1, 1, 1]),
              "label": np.array([1, 0, NOT_REACHED, 1, 1, UNLABELED], np.int8)}
    out = pose_outcomes(arrays, 3)
    np.testing.assert_array_equal(out["successes"], [1, 2, 0])
    np.testing.assert_array_equal(out["walks"], [2, 2, 0])
    np.testing.assert_array_equal(out["attempts"], [3, 3, 0])
    np.testing.assert_array_equal(out["not_reached"], [1, 0, 0])
