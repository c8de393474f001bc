"""MJCF generation for the ANYmal-like quadruped and terrain heightfields.

The robot is built from primitives using :class:`RobotConfig`. Terrain is a
numpy heightmap ``heights[iy, ix]`` (metres) with sample spacing ``resolution``;
sample ``(ix, iy)`` sits at world ``(ix * resolution, iy * resolution)``. It is
turned into a MuJoCo hfield whose vertex (0, 0) lies at the world origin:

* hfield ``size = (hx, hy, zscale, base)`` with ``hx = (ncol - 1) * res / 2``;
  MuJoCo spaces ``ncol`` vertices over ``2 * hx``, so the spacing is ``res``;
* rows of ``hfield_data`` run along +y, matching ``heights[iy, ix]``;
* data are normalised to [0, 1]; the geom sits at ``z = min(heights)`` and
  ``zscale = max - min``, so world heights equal the input heights.

Robot geoms are in geom group 1 and never collide with each other; terrain and
any extra world geoms are in group 0 (used by :func:`place_robot`'s rays).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from .config import RobotConfig
from .kinematics import KNEE_SIGN, LEG_NAMES, SIGN_X, SIGN_Y, LegGeometry, inverse

TERRAIN_GROUP = 0
ROBOT_GROUP = 1
_MIN_ZSCALE = 1e-3  # MuJoCo needs a positive hfield z-scale even for flat maps


def _v(values) -> str:
    return " ".join(f"{float(v):.6g}" for v in values)


def _box_inertia(mass: float, size) -> list[float]:
    a, b, c = size
    return [mass / 12.0 * (b * b + c * c), mass / 12.0 * (a * a + c * c),
            mass / 12.0 * (a * a + b * b)]


def _rod_inertia(mass: float, length: float, radius: float) -> list[float]:
    axial = 0.5 * mass * radius * radius
    lateral = mass * (3.0 * radius * radius + length * length) / 12.0
    return [lateral, lateral, axial]


def _leg_xml(cfg: RobotConfig, i: int) -> str:
    b, lg = cfg.body, cfg.leg
    name, sx, sy, ks = LEG_NAMES[i], SIGN_X[i], SIGN_Y[i], KNEE_SIGN[i]
    haa = (sx * b.haa_pos[0], sy * b.haa_pos[1], b.haa_pos[2])
    hfe = (sx * b.hfe_offset[0], sy * b.hfe_offset[1], b.hfe_offset[2])
    haa_lo, haa_hi = lg.haa_range if sy > 0 else (-lg.haa_range[1], -lg.haa_range[0])
    kfe_lo, kfe_hi = sorted((ks * lg.kfe_range[0], ks * lg.kfe_range[1]))
    l1, l2, rf = lg.thigh_length, lg.shank_length, lg.foot_radius
    hip_r = 2.0 * lg.thigh_radius
    hip_i = [0.4 * lg.hip_mass * hip_r * hip_r] * 3
    return f"""
      <body name="{name}_hip" pos="{_v(haa)}">
        <inertial pos="0 0 0" mass="{lg.hip_mass}" diaginertia="{_v(hip_i)}"/>
        <joint name="{name}_HAA" axis="1 0 0" range="{haa_lo} {haa_hi}"/>
        <body name="{name}_thigh" pos="{_v(hfe)}">
          <inertial pos="0 0 {-l1 / 2}" mass="{lg.thigh_mass}"
                    diaginertia="{_v(_rod_inertia(lg.thigh_mass, l1, lg.thigh_radius))}"/>
          <joint name="{name}_HFE" axis="0 1 0" range="{_v(lg.hfe_range)}"/>
          <geom name="{name}_thigh" type="capsule" size="{lg.thigh_radius}"
                fromto="0 0 0 0 0 {-l1}"/>
          <body name="{name}_shank" pos="0 0 {-l1}">
            <inertial pos="0 0 {-l2 / 2}" mass="{lg.shank_mass}"
                      diaginertia="{_v(_rod_inertia(lg.shank_mass, l2, lg.shank_radius))}"/>
            <joint name="{name}_KFE" axis="0 1 0" range="{kfe_lo} {kfe_hi}"/>
            <geom name="{name}_shank" type="capsule" size="{lg.shank_radius}"
                  fromto="0 0 0 0 0 {-(l2 - 2.0 * rf)}"/>
            <geom name="{name}_foot" type="sphere" size="{rf}" pos="0 0 {-l2}"
                  friction="{cfg.sim.foot_friction} 0.005 0.0001"/>
            <site name="{name}_touch" type="sphere" size="{rf * lg.touch_site_scale}"
                  pos="0 0 {-l2}" rgba="1 0 0 0.2"/>
          </body>
        </body>
      </body>"""


def _terrain_xml(cfg: RobotConfig, heights: np.ndarray | None, resolution: float | None):
    """(asset xml, worldbody xml) for the ground."""
    fr = cfg.sim.terrain_friction
    if heights is None:
        geom = (f'<geom name="terrain" type="plane" size="0 0 1" group="{TERRAIN_GROUP}" '
                f'friction="{fr} 0.005 0.0001"/>')
        return "", geom
    if resolution is None or resolution <= 0:
        raise ValueError("a heightmap needs a positive resolution")
    ny, nx = heights.shape
    hmin, hmax = float(heights.min()), float(heights.max())
    zscale = max(hmax - hmin, _MIN_ZSCALE)
    hx, hy = 0.5 * (nx - 1) * resolution, 0.5 * (ny - 1) * resolution
    asset = (f'<hfield name="terrain" nrow="{ny}" ncol="{nx}" '
             f'size="{hx:.9g} {hy:.9g} {zscale:.9g} {cfg.sim.hfield_base}"/>')
    geom = (f'<geom name="terrain" type="hfield" hfield="terrain" '
            f'pos="{hx:.9g} {hy:.9g} {hmin:.9g}" group="{TERRAIN_GROUP}" '
            f'friction="{fr} 0.005 0.0001"/>')
    return asset, geom


def build_mjcf(cfg: RobotConfig, heights: np.ndarray | None = None,
               resolution: float | None = None, extra_world_xml: str = "") -> str:
    """MJCF text of the robot on a plane (``heights=None``) or on a heightfield.

    The hfield elevation data are not part of the text; :func:`build_model`
    writes them into ``model.hfield_data`` after compiling.
    ``extra_world_xml`` is inserted into ``<worldbody>`` (group-0 obstacles etc.).
    """
    b, lg, act, sim = cfg.body, cfg.leg, cfg.actuator, cfg.sim
    asset, terrain = _terrain_xml(cfg, heights, resolution)
    base_half = [0.5 * s for s in b.collision_size]
    legs = "".join(_leg_xml(cfg, i) for i in range(4))
    joints = [f"{n}_{j}" for n in LEG_NAMES for j in ("HAA", "HFE", "KFE")]
    actuators = "\n    ".join(
        f'<position name="{j}" joint="{j}" kp="{act.kp}" kv="{act.kv}" '
        f'forcerange="{-act.torque_limit} {act.torque_limit}"/>' for j in joints)
    sensors = "\n    ".join(f'<touch name="{n}_touch" site="{n}_touch"/>' for n in LEG_NAMES)
    return f"""<mujoco model="{cfg.name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{sim.timestep}" integrator="{sim.integrator}"
          iterations="{sim.solver_iterations}" ls_iterations="{sim.ls_iterations}"/>
  <size memory="8M"/>
  <default>
    <geom solref="{sim.contact_timeconst} 1"/>
    <default class="robot">
      <joint armature="{lg.armature}" damping="{lg.damping}" frictionloss="{lg.frictionloss}"/>
      <geom contype="2" conaffinity="1" group="{ROBOT_GROUP}" condim="3"
            solref="{sim.contact_timeconst} 1"/>
    </default>
  </default>
  <asset>{asset}</asset>
  <worldbody>
    {terrain}
    {extra_world_xml}
    <body name="base" childclass="robot" pos="0 0 {cfg.gait.height}">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="{b.mass}"
                diaginertia="{_v(_box_inertia(b.mass, b.inertia_size))}"/>
      <geom name="base" type="box" size="{_v(base_half)}"/>{legs}
    </body>
  </worldbody>
  <actuator>
    {actuators}
  </actuator>
  <sensor>
    {sensors}
  </sensor>
</mujoco>
"""


def build_model(cfg: RobotConfig, heights: np.ndarray | None = None,
                resolution: float | None = None, extra_world_xml: str = "") -> mujoco.MjModel:
    """Compile the robot with an optional heightmap terrain (see module docstring)."""
    model = mujoco.MjModel.from_xml_string(build_mjcf(cfg, heights, resolution, extra_world_xml))
    if heights is not None:
        set_heightfield(model, heights)
    return model


def set_heightfield(model: mujoco.MjModel, heights: np.ndarray) -> None:
    """Write a heightmap of the compiled shape into ``model`` without recompiling.

    Only elevations may change: the map must have the model's (nrow, ncol) and
    span no more height than the compiled z-scale, and its minimum defines the
    new geom height (the resolution is fixed by the compiled hfield size).
    """
    nrow, ncol = int(model.hfield_nrow[0]), int(model.hfield_ncol[0])
    if heights.shape != (nrow, ncol):
        raise ValueError(f"heightmap shape {heights.shape} != compiled ({nrow}, {ncol})")
    hmin = float(heights.min())
    zscale = float(model.hfield_size[0, 2])
    if float(heights.max()) - hmin > zscale * (1.0 + 1e-6):
        raise ValueError("heightmap spans more than the compiled hfield z-scale; rebuild the model")
    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "terrain")
    model.geom_pos[gid, 2] = hmin
    model.hfield_data[:] = ((heights - hmin) / zscale).astype(np.float32).ravel()


def standing_joint_angles(cfg: RobotConfig, foot_z: np.ndarray | None = None) -> np.ndarray:
    """(4, 3) joint angles for the nominal stance; ``foot_z`` are base-frame foot heights."""
    geo = LegGeometry.from_config(cfg)
    g = cfg.gait
    feet = np.stack([geo.haa[:, 0] + g.stance_x_offset,
                     SIGN_Y * g.stance_width,
                     np.full(4, -(g.height - cfg.leg.foot_radius))], axis=-1)
    if foot_z is not None:
        feet[:, 2] = foot_z
    return inverse(geo, feet)


def ground_height(model: mujoco.MjModel, data: mujoco.MjData, x: float, y: float) -> float:
    """Height of the group-0 (terrain/obstacle) surface below world (x, y), via a ray."""
    top = float(model.stat.extent) + 100.0
    groups = np.zeros(6, np.uint8)
    groups[TERRAIN_GROUP] = 1
    geomid = np.full(1, -1, np.int32)
    dist = mujoco.mj_ray(model, data, np.array([x, y, top]), np.array([0.0, 0.0, -1.0]),
                         groups, 1, -1, geomid)
    return top - dist if dist >= 0 else 0.0


def place_robot(model: mujoco.MjModel, data: mujoco.MjData, cfg: RobotConfig,
                x: float, y: float, yaw: float) -> None:
    """Reset ``data`` with the robot standing at rest on the ground at (x, y, yaw).

    The base is put at the nominal height above the highest ground point under
    the four nominal feet; each foot is placed on its own local ground when the
    leg can reach it.
    """
    mujoco.mj_resetData(model, data)
    mujoco.mj_kinematics(model, data)
    geo = LegGeometry.from_config(cfg)
    g = cfg.gait
    c, s = math.cos(yaw), math.sin(yaw)
    fx = geo.haa[:, 0] + g.stance_x_offset
    fy = SIGN_Y * g.stance_width
    ground = np.array([ground_height(model, data, x + c * a - s * b, y + s * a + c * b)
                       for a, b in zip(fx, fy, strict=True)])
    rf = cfg.leg.foot_radius
    base_z = float(ground.max()) + g.height
    reach = 0.97 * (geo.l1 + geo.l2)
    foot_z = np.maximum(ground + rf - base_z, -reach)
    q = standing_joint_angles(cfg, foot_z)
    data.qpos[0:3] = (x, y, base_z)
    data.qpos[3:7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    data.qpos[7:19] = q.ravel()
    data.ctrl[:] = q.ravel()
    mujoco.mj_forward(model, data)
