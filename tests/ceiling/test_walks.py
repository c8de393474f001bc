"""Approach walks in MuJoCo: on flat ground every walk reaches its pose and is traversable;
in front of a wall no walk gets through."""

from __future__ import annotations

import numpy as np
import pytest

from quadtrav.ceiling.walks import NOT_REACHED, approach_starts, walk_approaches
from quadtrav.config import compose, section
from quadtrav.dataset.config import LabelConfig, SamePatch
from quadtrav.heightmap import Heightmap
from quadtrav.robot import RobotConfig
from quadtrav.rollouts.config import RolloutsConfig

RES = 0.05
FLAT_M = 0.9  # about what the robot advances on flat ground in 2 s at 0.45 m/s
LABEL = LabelConfig(window_s=2.0, threshold_share=0.6, reference="distance", warmup_s=1.0)


def setup():
    cfg = compose()
    robot = RobotConfig.from_dict(dict(cfg.robot))
    rollouts = section(cfg, "rollouts", RolloutsConfig)
    return robot, rollouts


def walk(heights: np.ndarray, targets: np.ndarray, repeats: int = 2):
    robot, rollouts = setup()
    starts, phases, target = approach_starts(targets, repeats, 1.5, rollouts.jitter_m,
                                             rollouts.jitter_deg, seed=[0, 1])
    return walk_approaches(Heightmap(heights, RES), robot, rollouts, targets, starts, phases,
                           target, LABEL, FLAT_M, SamePatch(), max_duration_s=8.0), starts


def test_approach_starts_lie_behind_their_targets():
    targets = np.array([[5.0, 5.0, 0.0], [4.0, 6.0, np.pi / 2]])
    starts, phases, target = approach_starts(targets, 3, 1.5, 0.02, 2.0, seed=[0, 0])
    np.testing.assert_array_equal(target, [0, 0, 0, 1, 1, 1])
    behind = targets[target, :2] - 1.5 * np.column_stack([np.cos(targets[target, 2]),
                                                          np.sin(targets[target, 2])])
    assert np.abs(starts[:, :2] - behind).max() <= 0.02 + 1e-9
    assert np.abs(starts[:, 2] - targets[target, 2]).max() <= np.radians(2.0) + 1e-9
    assert ((phases >= 0) & (phases < 1)).all() and len(np.unique(phases)) == 6
    again = approach_starts(targets, 3, 1.5, 0.02, 2.0, seed=[0, 0])
    np.testing.assert_array_equal(again[0], starts)


@pytest.mark.slow
def test_flat_ground_is_reached_and_traversable_and_a_wall_is_not():
    heights = np.zeros((121, 121))
    targets = np.array([[3.0, 3.0, 0.0], [3.0, 4.5, 0.0]])
    flat, _ = walk(heights, targets)
    assert (flat.label == 1).all(), flat.label
    assert np.nanmax(flat.reach_time) < 6.0
    walled = heights.copy()
    walled[:, int(3.65 / RES):int(3.95 / RES)] = 0.6  # a 0.6 m wall 0.65 m ahead of the poses
    blocked, _ = walk(walled, targets)
    assert ((blocked.label == 0) | (blocked.label == NOT_REACHED)).all(), blocked.label
    assert (blocked.label == 0).any()  # the walks reach the poses, then stop at the wall
