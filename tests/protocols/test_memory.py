"""What a split lets a model remember, on hand-made sets: leakage at several radii, the
nearest training patch by pose and by content, and the memorizer built on them."""

from __future__ import annotations

import numpy as np
import pytest

from quadtrav.dataset.records import PatchSet
from quadtrav.protocols.memory import (
    NONE,
    distance_quantiles,
    leakage,
    memorizer_scores,
    nearest_by_content,
    nearest_by_pose,
)
from quadtrav.protocols.splits import patch_split, trajectory_split

from .test_splits import walked_set

RADII = [0.025, 0.05, 0.10]


def at(poses: list[tuple[float, float, float]], labels: list[int], maps: list[str],
       terrain: list[int] | None = None) -> PatchSet:
    """Patches at hand-placed poses (x, y, heading in degrees)."""
    n = len(poses)
    pose = np.array([(x, y, np.radians(h)) for x, y, h in poses], np.float32)
    return PatchSet(patches=np.zeros((n, 2, 2), np.float16), label=np.array(labels, np.int8),
                    advancement=np.zeros(n), terrain=np.array(terrain or [0] * n),
                    family=np.zeros(n), pose=pose, meta={"terrains": maps})


def test_leakage_at_each_radius_counts_the_near_copies():
    train = at([(1.0, 1.0, 0.0)], [1], ["m"])
    test = at([(1.02, 1.0, 0.0), (1.04, 1.0, 0.0), (1.08, 1.0, 0.0), (1.3, 1.0, 0.0)],
              [1, 1, 1, 1], ["m"])
    assert leakage(train, test, RADII, 5.0) == pytest.approx(
        {"0.025": 1 / 4, "0.05": 2 / 4, "0.1": 3 / 4})


def test_leakage_needs_the_heading_within_tolerance_and_the_same_map():
    train = at([(1.0, 1.0, 0.0)], [1], ["m"])
    turned = at([(1.0, 1.0, 20.0), (1.0, 1.0, 4.0)], [1, 1], ["m"])
    assert leakage(train, turned, RADII, 5.0)["0.1"] == pytest.approx(1 / 2)
    elsewhere = at([(1.0, 1.0, 0.0)], [1], ["another map"])
    assert leakage(train, elsewhere, RADII, 5.0) == {"0.025": 0.0, "0.05": 0.0, "0.1": 0.0}
    across = at([(1.0, 1.0, 178.0)], [1], ["m"])        # 4 degrees from -178 the short way
    assert leakage(at([(1.0, 1.0, -178.0)], [1], ["m"]), across, RADII, 5.0)["0.025"] == 1.0


def test_a_random_patch_split_leaks_where_a_trajectory_split_does_not():
    patch_set = walked_set(starts=10, repeats=1)
    by_walk = trajectory_split(patch_set, 0.2, seed=0)
    by_patch = patch_split(len(patch_set), [0.8, 0.1, 0.1], seed=0)

    def leaked(split) -> dict:
        return leakage(patch_set.subset(split.train), patch_set.subset(split.test), RADII, 5.0)

    assert leaked(by_walk)["0.1"] == 0.0  # starts lie a metre apart
    assert leaked(by_patch)["0.025"] > 0.9  # a neighbour 2.25 cm away is almost always in


def test_nearest_by_pose_weighs_heading_as_distance_and_stays_on_its_map():
    train = at([(1.0, 1.0, 0.0), (1.06, 1.0, 90.0), (1.0, 1.0, 0.0)], [1, 0, 0],
               ["m", "n"], terrain=[0, 0, 1])
    # 4 cm from the first; the second is 2 cm closer in place but 90 degrees (0.9 m) off;
    # the third stands at the same place on another map
    test = at([(1.04, 1.0, 0.0), (5.0, 5.0, 0.0)], [1, 1], ["m", "q"], terrain=[0, 1])
    row, distance = nearest_by_pose(train, test, metres_per_degree=0.01)
    assert row.tolist() == [0, NONE]                    # the other map's patch answers none
    assert distance[0] == pytest.approx(0.04, abs=1e-6) and np.isinf(distance[1])
    wrapped = at([(1.0, 1.0, 179.0)], [1], ["m"])
    back = at([(1.0, 1.0, -179.0), (1.0, 1.0, 120.0)], [1, 0], ["m"])
    row, distance = nearest_by_pose(back, wrapped, metres_per_degree=0.01)
    assert row.tolist() == [0] and distance[0] == pytest.approx(0.02, abs=1e-5)  # 2 degrees


def test_nearest_by_content_finds_the_closest_heights():
    train = at([(0, 0, 0)] * 3, [0, 1, 0], ["m"])
    train.patches[:] = np.array([0.0, 0.1, 0.3])[:, None, None]
    queries = np.array([0.29, 0.02, 0.12], np.float16)[:, None, None] * np.ones((1, 2, 2))
    assert nearest_by_content(train, queries, chunk=2).tolist() == [2, 0, 1]


def test_the_memorizer_gives_a_near_copy_its_label_and_another_map_none():
    train_label = np.array([1, 0, 0, 0])             # majority: not traversable
    test_label = np.array([1, 1, 0])
    out = memorizer_scores(train_label, test_label, np.array([0, 1, NONE]))
    assert out["coverage"] == pytest.approx(2 / 3)
    assert out["accuracy_answered"] == pytest.approx(1 / 2)  # right on the first only
    assert out["accuracy"] == pytest.approx(2 / 3)    # the third falls back to the majority
    assert out["fallback_label"] == 0
    nothing = memorizer_scores(train_label, test_label, np.full(3, NONE))
    assert nothing["coverage"] == 0.0 and nothing["accuracy_answered"] is None


def test_distance_quantiles_skip_the_patches_without_a_neighbour():
    out = distance_quantiles(np.array([0.01, 0.02, 0.03, np.inf]), levels=(0.5,))
    assert out == {"q50": pytest.approx(0.02)}
    assert distance_quantiles(np.array([np.inf]), levels=(0.5,)) == {"q50": None}
