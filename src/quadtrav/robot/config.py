"""Robot and gait parameters as plain dataclasses.

The values live in ``conf/robot/anymal_like.yaml``; :meth:`RobotConfig.from_dict`
turns that mapping (e.g. ``OmegaConf.to_container(cfg.robot)``) into typed,
immutable parameters. Every field is required so the YAML is the single source
of truth; unknown or missing keys raise.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

Vec3 = tuple[float, float, float]
STANCE_CONTROLLERS = ("mpc", "virtual_model")
"""How stance feet distribute the body's load: the convex MPC or the single-tick virtual model."""
CONTROLLERS = ("blind", "perceptive")
"""The blind trot (proprioception only) or the perceptive one that reads the map it walks on."""
Range = tuple[float, float]


@dataclass(frozen=True)
class BodyParams:
    mass: float
    inertia_size: Vec3
    collision_size: Vec3
    haa_pos: Vec3
    hfe_offset: Vec3


@dataclass(frozen=True)
class LegParams:
    hip_mass: float
    thigh_mass: float
    shank_mass: float
    thigh_length: float
    shank_length: float
    thigh_radius: float
    shank_radius: float
    foot_radius: float
    touch_site_scale: float
    haa_range: Range
    hfe_range: Range
    kfe_range: Range
    armature: float
    damping: float
    frictionloss: float


@dataclass(frozen=True)
class ActuatorParams:
    torque_limit: float
    kp: float
    kv: float


@dataclass(frozen=True)
class SimParams:
    timestep: float
    control_decimation: int
    integrator: str
    solver_iterations: int
    ls_iterations: int
    foot_friction: float
    terrain_friction: float
    hfield_base: float
    contact_timeconst: float


@dataclass(frozen=True)
class GaitParams:
    height: float
    stance_width: float
    stance_x_offset: float
    period: float
    duty: float
    swing_height: float
    stumble_height: float
    lift_fraction: float
    touchdown_min_phase: float
    stumble_window: Range
    raibert_gain: float
    max_step: float
    search_speed: float
    search_depth: float
    contact_threshold: float
    stop_threshold: float
    kp_height: float
    kd_height: float
    kv_xy: float
    ki_xy: float
    stance_feedforward: float
    vel_integral_max: float
    kp_attitude: float
    kd_attitude: float
    kp_yaw: float
    kd_yaw: float
    heading_error_max: float
    body_inertia: Vec3
    friction_coef: float
    slope_follow: float
    stance: str
    ground_filter: float
    height_filter: float


@dataclass(frozen=True)
class MpcParams:
    horizon: int
    dt: float
    decimation: int
    weights: tuple[float, ...]
    force_weight: float
    f_min: float
    f_max: float


@dataclass(frozen=True)
class PerceptionParams:
    controller: str
    clearance_m: float
    swing_samples: int
    foothold_window_m: float
    foothold_cells: int
    distance_weight: float
    slope_weight: float
    edge_weight: float
    rough_weight: float
    edge_step_m: float
    edge_radius_m: float
    noise_m: float
    foot_normals: bool


@dataclass(frozen=True)
class RobotConfig:
    name: str
    body: BodyParams
    leg: LegParams
    actuator: ActuatorParams
    sim: SimParams
    gait: GaitParams
    mpc: MpcParams
    perception: PerceptionParams

    @property
    def total_mass(self) -> float:
        leg = self.leg
        return self.body.mass + 4.0 * (leg.hip_mass + leg.thigh_mass + leg.shank_mass)

    @property
    def control_dt(self) -> float:
        return self.sim.timestep * self.sim.control_decimation

    @classmethod
    def from_dict(cls, cfg: Mapping[str, Any]) -> RobotConfig:
        """Build from a nested mapping with exactly the fields of the dataclasses; a value
        no controller can run with is a ValueError that names its key."""
        robot = _build(cls, cfg)
        robot.check()
        return robot

    def check(self) -> None:
        """Raise ValueError, naming the key, for the first value the robot cannot run with,
        so a bad config fails before any simulation, not inside a worker process."""
        g, p, sim = self.gait, self.mpc, self.sim
        problems = [
            ("gait.stance", g.stance not in STANCE_CONTROLLERS,
             f"must be one of {', '.join(STANCE_CONTROLLERS)}, got {g.stance!r}"),
            ("gait.duty", not 0.0 < g.duty < 1.0,
             f"the stance share of a gait cycle lies in (0, 1), got {g.duty}"),
            ("gait.period", g.period <= 0, f"must be positive, got {g.period}"),
            ("sim.timestep", sim.timestep <= 0, f"must be positive, got {sim.timestep}"),
            ("sim.control_decimation", sim.control_decimation < 1,
             f"must be at least 1, got {sim.control_decimation}"),
            ("mpc.horizon", p.horizon < 1, f"must be at least 1, got {p.horizon}"),
            ("mpc.decimation", p.decimation < 1, f"must be at least 1, got {p.decimation}"),
            ("mpc.dt", p.dt <= 0, f"must be positive, got {p.dt}"),
            ("mpc.weights", len(p.weights) != 12,
             f"needs 12 values (angles, position, omega, velocity: 3 each), "
             f"got {len(p.weights)}"),
            ("mpc.f_min", not 0 <= p.f_min <= p.f_max,
             f"must lie in [0, mpc.f_max = {p.f_max}], got {p.f_min}"),
            ("perception.controller", self.perception.controller not in CONTROLLERS,
             f"must be one of {', '.join(CONTROLLERS)}, got {self.perception.controller!r}"),
            ("perception.foothold_cells", self.perception.foothold_cells < 1
             or self.perception.foothold_cells % 2 == 0,
             f"an odd number of cells a side (the nominal foothold in the middle), got "
             f"{self.perception.foothold_cells}"),
            ("perception.swing_samples", self.perception.swing_samples < 2,
             f"must be at least 2 (lift-off and touch-down), got "
             f"{self.perception.swing_samples}"),
        ]
        for key, bad, message in problems:
            if bad:
                raise ValueError(f"{key}: {message}")

    @classmethod
    def from_yaml(cls, path: str | Path) -> RobotConfig:
        with open(path, encoding="utf-8") as f:
            return cls.from_dict(yaml.safe_load(f))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _build(cls: type, cfg: Mapping[str, Any]) -> Any:
    fields = {f.name: f for f in dataclasses.fields(cls)}
    missing = fields.keys() - cfg.keys()
    unknown = cfg.keys() - fields.keys()
    if missing or unknown:
        raise ValueError(
            f"{cls.__name__}: missing keys {sorted(missing)}, unknown keys {sorted(unknown)}"
        )
    kwargs = {}
    for name in fields:
        value = cfg[name]
        sub = _SECTIONS.get(name) if cls is RobotConfig else None
        if sub is not None:
            value = _build(sub, value)
        elif isinstance(value, (list, tuple)):
            value = tuple(float(v) for v in value)
        kwargs[name] = value
    return cls(**kwargs)


_SECTIONS: dict[str, type] = {
    "body": BodyParams,
    "leg": LegParams,
    "actuator": ActuatorParams,
    "sim": SimParams,
    "gait": GaitParams,
    "mpc": MpcParams,
    "perception": PerceptionParams,
}
