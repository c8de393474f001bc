"""The config of the DWA local planner: the ``dwa`` section (``conf/dwa/default.yaml``).

Every field is required, so the YAML file is the single source of truth. :func:`dwa_config`
validates the section with :func:`quadtrav.config.section` (mistyped or missing keys, wrong
types) and then checks the ranges, each fault one :class:`QuadtravError` naming the key,
e.g. ``params.yaml: dwa.v_max: must be positive``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig

from quadtrav.config import section
from quadtrav.errors import QuadtravError

_STEP_TOLERANCE = 1e-6
"""horizon_s / dt may be off an integer by this much (decimal rounding of the YAML)."""


@dataclass
class DWAConfig:
    """Dynamic Window Approach settings. Units: m, s, rad; v forward speed, w yaw rate
    (counter-clockwise positive)."""

    v_min: float
    """m/s, slowest forward speed (0, or slightly negative to allow reversing)."""
    v_max: float
    """m/s, fastest forward speed."""
    w_max: float
    """rad/s, fastest yaw rate either way."""
    a_max: float
    """m/s^2, linear acceleration limit (both speeding up and braking)."""
    alpha_max: float
    """rad/s^2, angular acceleration limit."""
    dt: float
    """s, control period: how long each command is held."""
    horizon_s: float
    """s, rollout length, a whole number of dt."""
    v_samples: int
    """Samples of v across the dynamic window."""
    w_samples: int
    """Samples of w across the dynamic window."""
    heading_gain: float
    """Weight of |bearing to goal - heading| / pi at the trajectory's end."""
    progress_gain: float
    """Weight of the change of distance to goal over the trajectory (normalised)."""
    speed_gain: float
    """Weight of (v_max - v) / (v_max - v_min)."""
    traversability_gain: float
    """Weight of 1 - the mean P(traversable) along the trajectory (the paper's cost)."""
    risk_gain: float
    """Weight of 1 - the least P(traversable) along the trajectory (its worst pose)."""
    reject_below: float
    """A trajectory walking through a pose with P(traversable) below this is inadmissible."""
    goal_tolerance: float
    """m, the goal is reached within this distance."""

    @property
    def steps(self) -> int:
        """Rollout steps: horizon_s / dt."""
        return int(round(self.horizon_s / self.dt))

    @property
    def samples(self) -> int:
        """(v, w) pairs evaluated per planning step."""
        return self.v_samples * self.w_samples


def dwa_config(cfg: DictConfig, where: str | Path = "params.yaml") -> DWAConfig:
    """Validate the ``dwa`` section of a composed config (types, then ranges)."""
    dwa = section(cfg, "dwa", DWAConfig, where)
    check(dwa, where)
    return dwa


def check(dwa: DWAConfig, where: str | Path = "params.yaml") -> None:
    """Raise one :class:`QuadtravError` for the first value out of range."""
    def bad(name: str, problem: str) -> QuadtravError:
        return QuadtravError(f"{where}: dwa.{name}", problem)

    for name in ("v_max", "w_max", "a_max", "alpha_max", "dt", "horizon_s", "goal_tolerance"):
        if not getattr(dwa, name) > 0:
            raise bad(name, f"must be positive, got {getattr(dwa, name)}")
    if not -dwa.v_max <= dwa.v_min <= 0:
        raise bad("v_min", f"must be in [-v_max, 0] (the robot must be able to stop), "
                           f"got {dwa.v_min}")
    steps = dwa.horizon_s / dwa.dt
    if steps < 1 - _STEP_TOLERANCE or abs(steps - round(steps)) > _STEP_TOLERANCE * steps:
        raise bad("horizon_s", f"must be a whole number (>= 1) of dt = {dwa.dt} s, "
                               f"got {dwa.horizon_s}")
    for name in ("v_samples", "w_samples"):
        if getattr(dwa, name) < 2:
            raise bad(name, "must be at least 2 (the window's two edges)")
    gains = ("heading_gain", "progress_gain", "speed_gain", "traversability_gain", "risk_gain")
    for name in gains:
        if getattr(dwa, name) < 0:
            raise bad(name, "must not be negative")
    if not any(getattr(dwa, name) > 0 for name in gains):
        raise bad("heading_gain", "at least one gain must be positive")
    if not 0.0 <= dwa.reject_below <= 1.0:
        raise bad("reject_below", f"must be a probability in [0, 1], got {dwa.reject_below}")
