"""Lockstep stepping of K independent robots (one MjData each).

Robots may share one :class:`mujoco.MjModel` (same terrain, separate worlds) or
use one model each (different terrains of the same size signature). One
control tick = read all states into preallocated arrays, one vectorised
controller call, then ``control_decimation`` physics steps per active robot.

Robots do not interact: each has its own MjData, and the controller treats
every row of the batch independently (per-robot LAPACK solves, no reductions
across robots), so a robot's trajectory is bitwise the same whatever the batch
size, its slot, or the other robots in the batch.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from .config import RobotConfig
from .controller import RobotState
from .model import place_robot
from .perceptive import make_controller


class RobotBatch:
    """K robots stepped in lockstep with a shared vectorised trot controller (blind, or
    perceptive reading each robot's own terrain: ``robot.perception.controller``)."""

    def __init__(self, cfg: RobotConfig, models: Sequence[mujoco.MjModel]):
        self.cfg = cfg
        self.models = list(models)
        self.datas = [mujoco.MjData(m) for m in self.models]
        k = len(self.models)
        self.controller = make_controller(cfg, self.models)
        self._qpos = np.zeros((k, self.models[0].nq))
        self._qvel = np.zeros((k, self.models[0].nv))
        self._touch = np.zeros((k, 4))
        self._body_contact = np.zeros(k, bool)
        self._base_geoms = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "base")
                            for m in self.models]

    @property
    def size(self) -> int:
        return len(self.datas)

    def _active(self, active: np.ndarray) -> np.ndarray:
        """``active`` checked to be a (K,) boolean mask (indices would silently misread)."""
        active = np.asarray(active)
        if active.shape != (self.size,) or active.dtype != bool:
            raise ValueError(f"active must be a boolean array of shape ({self.size},), "
                             f"got {active.dtype} array of shape {active.shape}")
        return active

    def place(self, poses: np.ndarray, mask: np.ndarray | None = None,
              phase: np.ndarray | None = None) -> None:
        """Put robots at rest at ``poses[i] = (x, y, yaw)`` and reset their controller state,
        gait clocks at ``phase[i]`` (a fraction of the cycle; default 0)."""
        sel = np.ones(self.size, bool) if mask is None else np.asarray(mask, bool)
        for i in np.flatnonzero(sel):
            place_robot(self.models[i], self.datas[i], self.cfg, *poses[i])
        self.controller.reset(self.state(), sel, phase)

    def state(self) -> RobotState:
        """Current proprioceptive state of all robots (views of internal buffers)."""
        qpos, qvel, touch = self._qpos, self._qvel, self._touch
        for i, d in enumerate(self.datas):
            qpos[i] = d.qpos
            qvel[i] = d.qvel
            touch[i] = d.sensordata
            # the base geom collides with terrain geoms only (robot geoms never collide
            # with each other), so any contact of it is the body on the ground
            base = self._base_geoms[i]
            contact = d.contact
            self._body_contact[i] = bool(np.any((contact.geom1 == base) |
                                                (contact.geom2 == base)))
        k = self.size
        return RobotState(
            base_pos=qpos[:, 0:3], base_quat=qpos[:, 3:7],
            base_linvel=qvel[:, 0:3], base_angvel=qvel[:, 3:6],
            q=qpos[:, 7:19].reshape(k, 4, 3), qd=qvel[:, 6:18].reshape(k, 4, 3),
            touch=touch, body_contact=self._body_contact)

    def step(self, v_cmd, w_cmd, active: np.ndarray | None = None) -> RobotState:
        """One control tick; returns the state the command was computed from.

        ``v_cmd`` (m/s) and ``w_cmd`` (rad/s) are scalars or (K,) arrays. ``active`` is an
        optional (K,) boolean mask (default: all robots): robots not active are paused, i.e.
        neither physics-stepped nor given a new ``ctrl`` (their MjData is left as is), and
        their controller memory (gait phase, integrators, terrain estimate) is kept, so a
        paused robot resumes where it stopped. The controller itself still runs vectorised
        over all K rows, which costs little next to the physics it saves.
        """
        st = self.state()
        nstep = self.cfg.sim.control_decimation
        if active is None:
            ctrl = self.controller.act(st, v_cmd, w_cmd)
            for m, d, c in zip(self.models, self.datas, ctrl, strict=True):
                d.ctrl[:] = c
                mujoco.mj_step(m, d, nstep)
            return st
        run = self._active(active)
        idle = ~run
        saved = self.controller.snapshot(idle) if idle.any() else None
        ctrl = self.controller.act(st, v_cmd, w_cmd, active=run)
        if saved is not None:
            self.controller.restore(idle, saved)
        for i in np.flatnonzero(run):
            d = self.datas[i]
            d.ctrl[:] = ctrl[i]
            mujoco.mj_step(self.models[i], d, nstep)
        return st
