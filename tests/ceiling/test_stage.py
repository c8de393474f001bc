"""The probe's pose sample, its per-pose tallies and what its report counts them
over, on hand-made sets."""

from __future__ import annotations

import numpy as np
import pytest

from quadtrav.ceiling.config import CeilingConfig
from quadtrav.ceiling.stage import (
    ALWAYS,
    gaps_over_terrains,
    group_report,
    pose_outcomes,
    sample_poses,
    unreached_report,
    walk_ends,
)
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


def test_every_figure_counts_the_reached_poses_only():
    """Four poses: two reached (3 of 4 and 4 of 4 walks through), two never reached, which
    the dataset labels 'not traversable' and the classifier calls traversable: counted, they
    would move the dataset's share and the label accuracy."""
    s, n, attempts = np.array([3, 4, 0, 0]), np.array([4, 4, 0, 0]), np.full(4, 4)
    labels = np.array([1, 0, 0, 0])
    prob = np.array([0.9, 0.2, 0.9, 0.9])
    out = group_report(s, n, attempts, {"cnn": prob}, labels, repeats=4, threshold=0.5,
                       resamples=20, seed=0)
    assert (out["poses"], out["reached_poses"]) == (4, 2)
    assert out["traversable_share"] == pytest.approx(7 / 8)
    assert out["dataset_traversable_share"] == pytest.approx(1 / 2)   # not 1 / 4
    cnn = out["classifiers"]["cnn"]
    assert cnn["expected_accuracy"] == pytest.approx((3 / 4 + 0) / 2)  # says 1, then 0
    assert cnn["label_accuracy"] == pytest.approx(1.0)                # not 2 / 4
    assert out["classifiers"][ALWAYS]["expected_accuracy"] == pytest.approx(7 / 8)


def test_unreached_poses_are_counted_apart_with_how_their_walks_ended():
    # target 0: one walk labeled, one fell; target 1: both fell before reaching it; target
    # 2: one left the map, one timed out
    arrays = {"target": np.array([0, 0, 1, 1, 2, 2]),
              "label": np.array([1, NOT_REACHED, NOT_REACHED, NOT_REACHED, NOT_REACHED,
                                 NOT_REACHED], np.int8),
              "end_reason": np.array([0, 2, 2, 2, 1, 0], np.int8)}  # END_REASONS indices
    ends = walk_ends(arrays, 3)
    n = pose_outcomes(arrays, 3)["walks"]
    out = unreached_report(n, ends, np.ones(3, bool))
    assert out["poses"] == 2
    assert out["walks_by_end"] == {"fell": 2, "left_map": 1, "unstable": 0, "timeout": 1}
    assert unreached_report(n, ends, np.array([True, False, False]))["poses"] == 0


def test_the_gap_over_each_classifier_is_paired_over_terrains():
    rng = np.random.default_rng(0)
    terrain = np.repeat(np.arange(8), 25)
    family = terrain // 2                                # two terrains per family
    p = rng.choice([0.05, 0.95], len(terrain))
    n = np.full(len(terrain), 8)
    s = rng.binomial(n, p)
    perfect = (s / n > 0.5).astype(float)               # the rule p > 1/2 from the walks
    out = gaps_over_terrains(s, n, family, terrain, {"perfect": perfect,
                                                     "coin": rng.random(len(terrain))},
                             threshold=0.5, resamples=50, seed=0)
    assert out["terrains"] == 8
    low, high = out["ceiling_interval"]
    assert low <= out["ceiling"] <= high
    perfect_row, coin = out["classifiers"]["perfect"], out["classifiers"]["coin"]
    assert perfect_row["gap"] == pytest.approx(out["ceiling"] - perfect_row["expected_accuracy"])
    assert abs(perfect_row["gap"]) < 0.02                # the Bayes rule sits at the ceiling
    assert coin["gap"] > 0.3 and coin["gap_interval"][0] > 0.3
    assert ALWAYS in out["classifiers"]
