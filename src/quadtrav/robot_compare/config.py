"""The ``robot_compare`` section of the config (``conf/robot_compare/default.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import DictConfig

from quadtrav.config import section
from quadtrav.errors import QuadtravError
from quadtrav.robot.config import CONTROLLERS


@dataclass
class RobotCompareConfig:
    set: str = "val"
    controllers: list[str] = field(default_factory=lambda: list(CONTROLLERS))


def robot_compare_config(cfg: DictConfig, where: str | Path = "params.yaml",
                         held_out: str | None = None) -> RobotCompareConfig:
    compare = section(cfg, "robot_compare", RobotCompareConfig, where)
    unknown = [c for c in compare.controllers if c not in CONTROLLERS]
    if unknown or not compare.controllers or len(set(compare.controllers)) < len(
            compare.controllers):
        raise QuadtravError(f"{where}: robot_compare.controllers",
                            f"distinct names of {', '.join(CONTROLLERS)}, got "
                            f"{compare.controllers}")
    if held_out is not None and compare.set == held_out:
        raise QuadtravError(f"{where}: robot_compare.set",
                            f"'{held_out}' is the held-out test set: the robot is chosen on "
                            "val, never on test")
    return compare
