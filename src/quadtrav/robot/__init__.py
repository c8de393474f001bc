"""Simulated ANYmal-like quadruped: MJCF model, kinematics and a blind trot controller."""

from .batch import RobotBatch
from .config import RobotConfig
from .controller import RobotState, TrotController
from .model import build_mjcf, build_model, ground_height, place_robot, set_heightfield

__all__ = [
    "RobotBatch",
    "RobotConfig",
    "RobotState",
    "TrotController",
    "build_mjcf",
    "build_model",
    "ground_height",
    "place_robot",
    "set_heightfield",
]
