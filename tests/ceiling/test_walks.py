"""Approach walks: each labeled at its sample nearest the pose, on a hand-made walk; in
MuJoCo, on flat ground every walk reaches its pose and is traversable, in front of a wall
no walk gets through."""

from __future__ import annotations

import numpy as np
import pytest

from quadtrav.ceiling.walks import (
    NOT_REACHED,
    NearestSample,
    approach_starts,
    labels_at_targets,
    walk_approaches,
)
from quadtrav.config import compose, section
from quadtrav.dataset.config import LabelConfig, SamePatch
from quadtrav.heightmap import Heightmap
from quadtrav.robot import RobotConfig
from quadtrav.rollouts.config import RolloutsConfig
from quadtrav.rollouts.records import TerrainRollouts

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


def straight_walk(speed: float, seconds: float, hz: float = 20.0, y: float = 0.0,
                  stop_at: float | None = None) -> np.ndarray:
    """Base poses (N, 6) of a walk along +x from x = 0 at ``speed``, stopping at ``stop_at``."""
    x = speed * np.arange(0.0, seconds, 1.0 / hz)
    if stop_at is not None:
        x = np.minimum(x, stop_at)
    pose = np.zeros((len(x), 6))
    pose[:, 0], pose[:, 1] = x, y
    return pose


def test_a_walk_is_labeled_at_its_sample_nearest_the_pose_not_the_first_within_reach():
    target = np.array([1.0, 0.0, 0.0])
    nearest = NearestSample(1)
    poses = straight_walk(0.45, 4.0, y=0.03)
    first = None
    for tick, pose in enumerate(poses):
        if nearest.offer(0, tick, pose, target, SamePatch()) and first is None:
            first = tick
    assert np.hypot(*(poses[first, :2] - target[:2])) > 0.08  # the first within 10 cm
    best = int(np.argmin(np.hypot(poses[:, 0] - 1.0, poses[:, 1])))
    assert nearest.tick[0] == best
    assert nearest.distance[0] == pytest.approx(np.hypot(poses[best, 0] - 1.0, 0.03))
    never = NearestSample(1)
    for tick, pose in enumerate(straight_walk(0.45, 4.0, y=0.3)):  # 30 cm to the side
        never.offer(0, tick, pose, target, SamePatch())
    assert never.tick[0] == -1 and np.isinf(never.distance[0])


def test_labels_at_targets_read_the_rule_at_the_nearest_sample():
    """A walk that stops 0.2 m past its target is labeled at the sample nearest the target:
    not traversable there (it advances 0.2 m of the 0.538 m needed), where a sample 1 s
    earlier on the way would still have been."""
    hz, dt = 20.0, 0.002
    pose = straight_walk(0.45, 6.0, hz, stop_at=1.2)
    n = len(pose)
    walked = TerrainRollouts(trial=np.zeros(n, int), t=np.arange(n) / hz, pose=pose,
                             velocity=np.zeros((n, 4)), command=np.zeros((n, 2)),
                             start=np.zeros((1, 3)), phase=np.zeros(1), group=np.zeros(1, int),
                             end_reason=np.array([0]), end_time=np.array([n / hz]))
    at = int(np.argmin(np.abs(pose[:, 0] - 1.0)))
    label = labels_at_targets(walked, np.array([round(at / hz / dt)]), LABEL, FLAT_M, hz, dt)
    assert label.tolist() == [0]
    earlier = labels_at_targets(walked, np.array([round((at - 20) / hz / dt)]), LABEL, FLAT_M,
                                hz, dt)
    assert earlier.tolist() == [1]
    assert labels_at_targets(walked, np.array([-1]), LABEL, FLAT_M, hz, dt).tolist() == \
        [NOT_REACHED]
