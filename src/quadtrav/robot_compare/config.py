"""The ``robot_compare`` section of the config (``conf/robot_compare/default.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import DictConfig

from quadtrav.config import section
from quadtrav.errors import QuadtravError
from quadtrav.robot.config import CONTROLLERS


@dataclass
class Robot:
    controller: str = "blind"
    """``robot.perception.controller``: blind or perceptive."""
    difficulty: list[float] | None = None
    """``terrain.difficulty`` of the terrains this robot walks (the set's maps regenerated,
    same seeds and families); None: the pipeline's own terrains."""


@dataclass
class RobotCompareConfig:
    set: str = "val"
    robots: dict[str, Robot] = field(default_factory=lambda: {
        name: Robot(controller=name) for name in CONTROLLERS})


def robot_compare_config(cfg: DictConfig, where: str | Path = "params.yaml",
                         held_out: str | None = None) -> RobotCompareConfig:
    compare = section(cfg, "robot_compare", RobotCompareConfig, where)
    if not compare.robots:
        raise QuadtravError(f"{where}: robot_compare.robots", "no robot to compare")
    for name, robot in compare.robots.items():
        if robot.controller not in CONTROLLERS:
            raise QuadtravError(f"{where}: robot_compare.robots.{name}.controller",
                                f"must be one of {', '.join(CONTROLLERS)}, got "
                                f"{robot.controller!r}")
        span = robot.difficulty
        if span is not None and not (len(span) == 2 and 0 <= span[0] <= span[1] <= 1):
            raise QuadtravError(f"{where}: robot_compare.robots.{name}.difficulty",
                                f"a range [low, high] within [0, 1], got {span}")
    if held_out is not None and compare.set == held_out:
        raise QuadtravError(f"{where}: robot_compare.set",
                            f"'{held_out}' is the held-out test set: the robot is chosen on "
                            "val, never on test")
    return compare
