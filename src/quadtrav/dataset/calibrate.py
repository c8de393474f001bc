"""What the robot achieves on flat ground: the yardstick of the traversability label.

K robots walk a flat map at the rollouts' commanded velocity; the flat-ground advancement
is the median, over all their samples past the start-up transient, of the advancement
along the heading in one label window. Labels then ask for a share of it. One walk serves
every window (:func:`advancement_on`), so label rules with different windows are compared
on the same yardstick.
"""

from __future__ import annotations

import numpy as np

from quadtrav.dataset.config import CalibrationConfig, LabelConfig
from quadtrav.dataset.labels import window_advancement
from quadtrav.heightmap import Heightmap
from quadtrav.robot import RobotConfig
from quadtrav.rollouts.config import RolloutsConfig
from quadtrav.rollouts.records import END_REASONS, TerrainRollouts
from quadtrav.rollouts.trials import walk_terrain

_RESOLUTION = 0.1


def flat_walk(robot: RobotConfig, rollouts: RolloutsConfig,
              cfg: CalibrationConfig) -> TerrainRollouts:
    """``cfg.robots`` independent robots walking a flat map at the commanded velocity."""
    reach = rollouts.speed_mps * cfg.duration_s + 2.0
    size = 2 * reach + 2 * rollouts.end.edge_margin_m
    n = int(np.ceil(size / _RESOLUTION)) + 1
    flat = Heightmap(np.zeros((n, n)), _RESOLUTION, {"name": "flat-calibration"})
    walk = RolloutsConfig(**{
        **rollouts.__dict__, "trials_per_map": cfg.robots, "max_trials_per_map": cfg.robots,
        "simulated_s_per_map": 0.0, "duration_s": cfg.duration_s,
        "batch_size": cfg.robots, "start_margin_m": (n - 1) * _RESOLUTION / 2 - 0.5,
        "repeats": 1,  # independent robots: the calibration is a mean, not a patch's label
    })
    return walk_terrain(flat, robot, walk, map_seed=0)


def advancement_on(walk: TerrainRollouts, label: LabelConfig,
                   record_hz: float) -> dict[str, float]:
    """Median advancement of a flat walk in one label window, and the numbers behind it."""
    steps = int(round(label.window_s * record_hz))
    values = []
    for trial in range(walk.n_trials):
        rows, advancement, complete = window_advancement(walk, trial, steps)
        values.append(advancement[complete & (walk.t[rows] >= label.warmup_s)])
    advancements = np.concatenate(values)
    if not len(advancements):
        raise RuntimeError("flat-ground calibration produced no complete window")
    median = float(np.median(advancements))
    return {
        "flat_advancement_m": round(median, 4),
        "flat_speed_mps": round(median / label.window_s, 4),
        "window_s": label.window_s,
        "p10_m": round(float(np.percentile(advancements, 10)), 4),
        "p90_m": round(float(np.percentile(advancements, 90)), 4),
        "falls": int((walk.end_reason == END_REASONS.index("fell")).sum()),
    }


def calibration_of(walk: TerrainRollouts, rollouts: RolloutsConfig,
                   label: LabelConfig) -> dict[str, float]:
    """The calibration record of a flat walk for one label window: :func:`advancement_on`
    and the commanded speed."""
    return {**advancement_on(walk, label, rollouts.record_hz),
            "commanded_speed_mps": rollouts.speed_mps}


def flat_advancement(robot: RobotConfig, rollouts: RolloutsConfig, label: LabelConfig,
                     cfg: CalibrationConfig) -> dict[str, float]:
    """Median flat-ground advancement in one window, and the numbers behind it."""
    return calibration_of(flat_walk(robot, rollouts, cfg), rollouts, label)
