"""The ``robot_compare`` section of the config (``conf/robot_compare/default.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from quadtrav.config import section
from quadtrav.errors import QuadtravError
from quadtrav.robot.config import CONTROLLERS

_ABSENT = object()


@dataclass
class Robot:
    controller: str = "blind"
    """``robot.perception.controller``: blind or perceptive."""
    difficulty: list[float] | None = None
    """``terrain.difficulty`` of the terrains this robot walks (the set's maps regenerated,
    same seeds and families); None: the pipeline's own terrains."""
    settings: list[str] = field(default_factory=list)
    """Further overrides of this robot's ``robot`` section, as Hydra overrides relative to
    it (``perception.noise_m=0.02``): the same controller walked with other settings."""

    @property
    def described(self) -> str:
        """The controller and any further settings, as the report names them."""
        return ", ".join([self.controller, *self.settings])


@dataclass
class RobotCompareConfig:
    set: str = "val"
    probe: bool = True
    """Each robot also walks the approach probe of the set (the ceiling stage's walks and
    estimates, under the ``ceiling`` section's poses, repeats and seed)."""
    robots: dict[str, Robot] = field(default_factory=dict)
    """The robots by name; no default, since a default dict would be merged into the one
    given (the structured schema's keys are kept), and a robot left out would walk anyway."""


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
        for setting in robot.settings:
            key, equals, _ = setting.partition("=")
            if not equals or not key or key.startswith(("robot.", "+", "~")):
                raise QuadtravError(f"{where}: robot_compare.robots.{name}.settings",
                                    f"each a key=value of the robot section "
                                    f"(perception.noise_m=0.02), got {setting!r}")
            if OmegaConf.select(cfg.robot, key, default=_ABSENT) is _ABSENT:
                raise QuadtravError(f"{where}: robot_compare.robots.{name}.settings",
                                    f"the robot section has no {key!r} (in {setting!r})")
    if held_out is not None and compare.set == held_out:
        raise QuadtravError(f"{where}: robot_compare.set",
                            f"'{held_out}' is the held-out test set: the robot is chosen on "
                            "val, never on test")
    return compare
