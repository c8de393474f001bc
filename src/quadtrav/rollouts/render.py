"""Render one recorded trial with MuJoCo's offscreen renderer.

The trial is simulated again from its recorded start (trajectories are deterministic, so it
retraces the recording; the largest deviation from the recorded base path is reported) and
a camera follows the robot. Output is an animated GIF (``.gif``) or a folder of PNG frames.

Offscreen rendering needs EGL or OSMesa (Debian packages ``libegl1 libegl-mesa0
libgl1-mesa-dri`` or ``libosmesa6``; ``make render-deps`` installs them). The backend is
chosen through ``MUJOCO_GL``: left unset, EGL is tried, then OSMesa.
"""

from __future__ import annotations

import io
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quadtrav.atomic import write_bytes
from quadtrav.errors import QuadtravError

BACKENDS = ("egl", "osmesa")
_SUN = '<light name="sun" pos="0 0 10" dir="0.3 0.2 -1" directional="true" diffuse="0.7 0.7 0.7"/>'
_GROUND_RGBA = (0.62, 0.56, 0.46, 1.0)
_BASE_RGBA = (0.9, 0.45, 0.1, 1.0)
_LEG_RGBA = (0.3, 0.3, 0.33, 1.0)


def _colour(model, mujoco) -> None:
    """Display colours and lighting, set on the compiled model (physics is unaffected)."""
    model.vis.headlight.ambient[:] = 0.35
    model.vis.headlight.diffuse[:] = 0.45
    for geom in range(model.ngeom):
        if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_HFIELD:
            model.geom_rgba[geom] = _GROUND_RGBA
        elif model.geom_bodyid[geom] == model.body("base").id:
            model.geom_rgba[geom] = _BASE_RGBA
        elif model.geom_bodyid[geom] > 0 and model.geom_rgba[geom][3] > 0:
            model.geom_rgba[geom] = _LEG_RGBA


@dataclass
class RenderResult:
    frames: int
    out: Path
    max_deviation_m: float
    backend: str


def select_backend() -> str:
    """Find the first offscreen GL backend that opens a context here (probed in a child
    process: a failed GL initialisation cannot be undone in this one) and select it through
    ``MUJOCO_GL``. Must run before ``mujoco`` is imported."""
    candidates = [os.environ["MUJOCO_GL"]] if os.environ.get("MUJOCO_GL") else list(BACKENDS)
    probe = ("import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco/>'); "
             "mujoco.Renderer(m, 16, 16).close()")
    for backend in candidates:
        result = subprocess.run([sys.executable, "-c", probe], capture_output=True,
                                env={**os.environ, "MUJOCO_GL": backend}, timeout=120)
        if result.returncode == 0:
            os.environ["MUJOCO_GL"] = backend
            return backend
    tried = ", ".join(candidates)
    raise QuadtravError("render-trial", f"no offscreen renderer works here (tried MUJOCO_GL="
                                        f"{tried}); install EGL or OSMesa: make render-deps")


def render_trial(rollout_file: Path, heightmap_file: Path, trial: int, out: Path,
                 robot_dict: dict, rollouts_dict: dict, width: int = 640, height: int = 480,
                 every: int = 1) -> RenderResult:
    """Re-simulate ``trial`` of ``rollout_file`` on ``heightmap_file`` and write its frames."""
    if "mujoco" in sys.modules and not os.environ.get("MUJOCO_GL"):
        raise RuntimeError("call select_backend() before mujoco is imported")
    backend = os.environ.get("MUJOCO_GL") or select_backend()
    import mujoco
    from PIL import Image

    from quadtrav.heightmap import Heightmap
    from quadtrav.robot import RobotBatch, RobotConfig, build_model
    from quadtrav.rollouts.records import TerrainRollouts
    from quadtrav.rollouts.stage import section_from_dict
    from quadtrav.rollouts.trials import base_pose

    rollouts = TerrainRollouts.load(rollout_file)
    if not 0 <= trial < rollouts.n_trials:
        raise QuadtravError(rollout_file, f"has trials 0..{rollouts.n_trials - 1}, not {trial}")
    heightmap = Heightmap.load(heightmap_file)
    robot = RobotConfig.from_dict(robot_dict)
    cfg = section_from_dict(rollouts_dict)
    model = build_model(robot, heightmap.heights, heightmap.resolution, extra_world_xml=_SUN)
    _colour(model, mujoco)
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    batch = RobotBatch(robot, [model])
    batch.place(rollouts.start[trial : trial + 1].astype(np.float64),
                phase=rollouts.phase[trial : trial + 1].astype(np.float64))

    rows = rollouts.samples_of(trial)
    recorded = rollouts.pose[rows]
    record_every = int(round(1.0 / (cfg.record_hz * robot.control_dt)))
    camera = mujoco.MjvCamera()
    camera.distance, camera.elevation = 2.8, -22.0
    frames, deviation = [], 0.0
    with mujoco.Renderer(model, height, width) as renderer:
        for sample in range(len(recorded)):
            pose = base_pose(batch.state())[0]
            deviation = max(deviation, float(np.linalg.norm(pose[:3] - recorded[sample, :3])))
            if sample % every == 0:
                camera.lookat[:] = pose[:3]
                camera.azimuth = float(np.degrees(pose[5])) + 150.0
                renderer.update_scene(batch.datas[0], camera)
                frames.append(Image.fromarray(renderer.render()))
            for _ in range(record_every):
                batch.step(np.array([cfg.speed_mps]), np.array([cfg.yaw_rate]))

    if not frames:
        raise QuadtravError(rollout_file, f"trial {trial} has no recorded samples")
    if out.suffix.lower() == ".gif":
        buffer = io.BytesIO()
        duration_ms = int(round(1000 * every / cfg.record_hz))
        frames[0].save(buffer, format="GIF", save_all=True, append_images=frames[1:],
                       duration=duration_ms, loop=0)
        write_bytes(out, buffer.getvalue())
    else:
        out.mkdir(parents=True, exist_ok=True)
        for i, frame in enumerate(frames):
            frame.save(out / f"frame_{i:04d}.png")
    return RenderResult(len(frames), out, deviation, backend)
