"""Blind trot controller, vectorised over K robots stepped in lockstep.

Control design
--------------
The controller runs at ``1 / control_dt`` (100 Hz by default) and outputs joint
position targets for MuJoCo ``position`` actuators (stiffness ``kp``, damping
``kv``), which close the joint loop at the physics rate. A feed-forward torque
``tau`` is encoded in the same signal as ``ctrl = q_target + tau / kp``, which
is exact because the actuator force is ``kp (ctrl - q) - kv qd`` (clipped to the
torque limit).

All planning happens in the *horizontal frame* H: origin at the base, z along
gravity, x along the base heading. Per tick:

1. **Gait clock.** A trot (diagonal pairs LF+RH / RF+LH) with period ``period``
   and stance fraction ``duty``. With a zero command the clock runs on until
   both pairs are in stance and then freezes, so the robot stands on four feet.
2. **Contact-adaptive leg states.** A swing leg that touches down after
   ``touchdown_min_phase`` becomes a stance leg early; a contact earlier in the
   swing (``stumble_window``) triggers the stumble reflex (higher apex). A leg
   whose scheduled touch-down found no ground keeps extending downwards
   (``search_speed`` up to ``search_depth``) until it touches.
3. **Terrain estimate (proprioceptive).** The world height of each foot is
   recorded while it is in loaded stance. Their mean sets the body height
   target; front/hind and left/right differences give a ground pitch / roll
   estimate of which the body adopts the fraction ``slope_follow``.
4. **Stance forces: convex MPC** (``gait.stance: mpc``, :mod:`quadtrav.robot.mpc`). Every
   ``mpc.decimation`` ticks (50 Hz) one QP per robot plans the stance-foot forces over a
   horizon of ``mpc.horizon`` steps of ``mpc.dt`` (half a trot cycle) for a single rigid
   body: references for height (above the stance-foot ground estimate, climbing with the
   estimated ground pitch), roll and pitch (the slope estimate), heading (the yaw-rate
   command integrated), yaw rate and horizontal velocity (with the integral of its error
   as in the virtual model); the contact schedule comes from the gait clock, the feet
   loaded now hold until their scheduled lift-off, landing feet are put at their nominal
   place ahead of the predicted base; friction pyramids are built around the estimated
   ground normal. The first step's forces are held until the next solve (zero for a foot
   that lifts). The former **virtual model** (``gait.stance: virtual_model``) stays for
   comparison: a body wrench from PD laws on height, roll and pitch, PI feedback on the
   horizontal velocity, PD on heading and yaw rate, plus weight support, distributed over
   the loaded stance feet by a regularised least-squares solve of
   ``sum f_i = F, sum r_i x f_i = M`` and clipped to a friction cone. Either way the
   forces map to joint torques ``-J^T f``.
   Because the forces are computed in H they stay gravity-aligned on slopes.
   The stance joint targets put the feet where they are now (shifted back by
   ``stance_feedforward`` ticks of commanded motion), seen from a body at the
   desired height and attitude (inverse kinematics), so the joint PD adds a
   stiff leg-length / attitude correction on top of the forces.
5. **Swing: box-shaped foot path** in H (i.e. vertical lift-off and
   touch-down whatever the body attitude): a lift of ``lift_fraction`` of the
   swing to ``swing_height`` above the higher of lift-off and expected
   touch-down height, a horizontal transfer, and a drop. The touch-down point
   follows Raibert's rule: nominal foot + ``v T_stance / 2`` +
   ``raibert_gain (v - v_cmd)`` + the yaw-rate rotation, clipped to
   ``max_step``.

The controller never sees the terrain: it uses joint positions/velocities,
base orientation, angular and linear velocity, base height (odometry) and
foot touch forces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import STANCE_CONTROLLERS, RobotConfig
from .kinematics import SIGN_Y, LegGeometry, forward, inverse
from .mpc import NX, ConvexMpc

GRAVITY = 9.81
# gait phase offsets of LF, RF, LH, RH for a trot
TROT_OFFSETS = np.array([0.0, 0.5, 0.5, 0.0])
_FRONT, _HIND, _LEFT, _RIGHT = [0, 1], [2, 3], [0, 2], [1, 3]
_REG = 1e-4  # relative regularisation of the force-distribution solve
# per-robot controller memory: arrays of leading dimension K that act() updates
STATE_FIELDS = ("phase", "swinging", "stumbled", "prev_sched_swing", "p_liftoff", "p_swing_end",
                "search", "ground", "height_target", "slope", "v_integral", "yaw_target",
                "mpc_force", "mpc_countdown", "mpc_solves", "mpc_failures", "clock_running")


@dataclass
class RobotState:
    """Proprioceptive state of K robots (world frame unless noted)."""

    base_pos: np.ndarray  # (K, 3)
    base_quat: np.ndarray  # (K, 4) w, x, y, z
    base_linvel: np.ndarray  # (K, 3) world frame
    base_angvel: np.ndarray  # (K, 3) base frame
    q: np.ndarray  # (K, 4, 3) joint angles per leg
    qd: np.ndarray  # (K, 4, 3)
    touch: np.ndarray  # (K, 4) foot normal force (N)
    body_contact: np.ndarray  # (K,) the base touches the terrain (not a controller input)


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r = np.empty(q.shape[:-1] + (3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - w * z)
    r[..., 0, 2] = 2 * (x * z + w * y)
    r[..., 1, 0] = 2 * (x * y + w * z)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - w * x)
    r[..., 2, 0] = 2 * (x * z - w * y)
    r[..., 2, 1] = 2 * (y * z + w * x)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def _roll_pitch_mat(roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """R = Ry(pitch) @ Rx(roll), batched."""
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    r = np.zeros(roll.shape + (3, 3))
    r[..., 0, 0] = cp
    r[..., 0, 1] = sp * sr
    r[..., 0, 2] = sp * cr
    r[..., 1, 1] = cr
    r[..., 1, 2] = -sr
    r[..., 2, 0] = -sp
    r[..., 2, 1] = cp * sr
    r[..., 2, 2] = cp * cr
    return r


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def contact_schedule(phase: np.ndarray, running: np.ndarray, loaded: np.ndarray,
                     t: np.ndarray, period: float, duty: float) -> tuple[np.ndarray, np.ndarray]:
    """Which feet carry load at the MPC's input steps at times ``t`` (N,) from now: (K, N, 4)
    ``stance``, and ``holding``, the feet loaded now that stay loaded until their next
    scheduled lift-off. Other feet carry load where the gait schedules stance. A robot whose
    gait clock is stopped (``running`` False: commanded to stand, all four feet down) keeps
    its clock over the horizon too, so its plan lifts no foot."""
    advance = t[None, :] / period * np.asarray(running, float)[:, None]  # (K, N)
    leg_phase = (phase[:, None, None] + advance[..., None] + TROT_OFFSETS) % 1.0
    sched = leg_phase < duty  # (K, N, 4)
    prev = np.concatenate([sched[:, :1], sched[:, :-1]], axis=1)
    lifted = np.cumsum(~sched & prev, axis=1) > 0
    lifted[:, 0] = False
    holding = loaded[:, None, :] & ~lifted
    stance = holding | (sched & ~holding & (lifted | ~loaded[:, None, :]))
    stance[:, 0] = loaded
    return stance, holding


class TrotController:
    """Trot controller for ``n`` robots; see the module docstring for the design.

    Usage per control tick: ``ctrl = controller.act(state, v_cmd, w_cmd)`` with
    ``ctrl`` of shape (K, 12) written to ``data.ctrl`` of each robot, after
    ``controller.reset(state)`` once the robots were placed.
    """

    def __init__(self, cfg: RobotConfig, n: int):
        self.cfg = cfg
        self.n = n
        self.geo = LegGeometry.from_config(cfg)
        g = cfg.gait
        self.dt = cfg.control_dt
        self.mass = cfg.total_mass
        self.inertia = np.asarray(g.body_inertia)
        self.kp = cfg.actuator.kp
        self.foot_offset = g.height - cfg.leg.foot_radius
        self.t_stance = g.duty * g.period
        self.nominal = np.stack(
            [self.geo.haa[:, 0] + g.stance_x_offset, SIGN_Y * g.stance_width, np.zeros(4)], axis=-1)
        self.hip_dx = float(self.geo.haa[_FRONT, 0].mean() - self.geo.haa[_HIND, 0].mean())
        self.hip_dy = 2.0 * g.stance_width
        self.phase = np.zeros(n)
        self.swinging = np.zeros((n, 4), bool)
        self.stumbled = np.zeros((n, 4), bool)
        self.prev_sched_swing = np.zeros((n, 4), bool)
        self.p_liftoff = np.zeros((n, 4, 3))
        self.p_swing_end = np.zeros((n, 4, 3))
        self.search = np.zeros((n, 4))
        self.ground = np.zeros((n, 4))
        self.height_target = np.zeros(n)
        self.slope = np.zeros((n, 2))  # ground roll, pitch estimates
        self.v_integral = np.zeros((n, 2))
        self.yaw_target = np.zeros(n)
        if g.stance not in STANCE_CONTROLLERS:
            raise ValueError(f"gait.stance must be one of {STANCE_CONTROLLERS}, got {g.stance!r}")
        self.mpc = ConvexMpc(cfg.mpc, self.mass, self.inertia, GRAVITY) \
            if g.stance == "mpc" else None
        self.mpc_force = np.zeros((n, 4, 3))  # forces of the last QP, held between solves
        self.mpc_countdown = np.zeros(n, np.int64)  # ticks until a robot's next QP
        self.clock_running = np.ones(n, bool)  # whose gait clock advanced this tick
        # per robot since its last reset: QPs solved, and those that found no solution
        # (the robot then keeps its last forces)
        self.mpc_solves = np.zeros(n, np.int64)
        self.mpc_failures = np.zeros(n, np.int64)

    def reset(self, state: RobotState, mask: np.ndarray | None = None,
              phase: np.ndarray | None = None) -> None:
        """(Re)initialise the robots selected by ``mask`` (all by default) from ``state``,
        with their gait clocks at ``phase`` (K,) in [0, 1) (default 0)."""
        m = np.ones(self.n, bool) if mask is None else np.asarray(mask, bool)
        feet_h, _, _, _, rz_t = self._feet_h(state)
        feet_w = state.base_pos[:, None, :] + np.einsum("kji,klj->kli", rz_t, feet_h)
        foot_z = feet_w[..., 2]
        self.phase[m] = 0.0 if phase is None else np.asarray(phase, float)[m] % 1.0
        self.swinging[m] = False
        self.stumbled[m] = False
        self.prev_sched_swing[m] = False
        self.search[m] = 0.0
        self.ground[m] = foot_z[m]
        self.height_target[m] = foot_z[m].mean(axis=1) + self.foot_offset
        self.slope[m] = 0.0
        self.v_integral[m] = 0.0
        self.yaw_target[m] = np.arctan2(rz_t[:, 0, 1], rz_t[:, 0, 0])[m]
        self.p_liftoff[m] = feet_w[m]
        self.p_swing_end[m] = feet_w[m]
        self.mpc_force[m] = 0.0
        self.mpc_countdown[m] = 0
        self.mpc_solves[m] = 0
        self.mpc_failures[m] = 0

    state_fields = STATE_FIELDS
    """The per-robot memory :meth:`snapshot` copies (a subclass adds its own)."""

    def snapshot(self, mask: np.ndarray) -> dict[str, np.ndarray]:
        """Copies of the controller memory of the robots selected by ``mask``."""
        return {name: getattr(self, name)[mask] for name in self.state_fields}

    def restore(self, mask: np.ndarray, saved: dict[str, np.ndarray]) -> None:
        """Put back the memory taken by :meth:`snapshot` with the same ``mask``."""
        for name in self.state_fields:
            getattr(self, name)[mask] = saved[name]

    def _feet_h(self, state: RobotState):
        rot = quat_to_mat(state.base_quat)
        yaw = np.arctan2(rot[:, 1, 0], rot[:, 0, 0])
        cy, sy = np.cos(yaw), np.sin(yaw)
        rz_t = np.zeros((self.n, 3, 3))
        rz_t[:, 0, 0], rz_t[:, 0, 1], rz_t[:, 1, 0], rz_t[:, 1, 1] = cy, sy, -sy, cy
        rz_t[:, 2, 2] = 1.0
        r_rp = rz_t @ rot
        p_b, jac = forward(self.geo, state.q)
        p_h = np.einsum("kij,klj->kli", r_rp, p_b)
        return p_h, p_b, jac, r_rp, rz_t

    def act(self, state: RobotState, v_cmd, w_cmd,
            active: np.ndarray | None = None) -> np.ndarray:
        """Joint position commands (K, 12) for forward speed ``v_cmd`` (m/s) and yaw rate
        ``w_cmd`` (rad/s). Only the ``active`` robots (a (K,) mask, default all) get stance
        forces planned (the costly part); the caller discards the others' commands and
        memory (see :meth:`RobotBatch.step`)."""
        g, dt, n = self.cfg.gait, self.dt, self.n
        v_cmd = np.broadcast_to(np.asarray(v_cmd, float), (n,))
        w_cmd = np.broadcast_to(np.asarray(w_cmd, float), (n,))
        p_h, p_b, jac, r_rp, rz_t = self._feet_h(state)
        yaw = np.arctan2(rz_t[:, 0, 1], rz_t[:, 0, 0])
        roll = np.arctan2(r_rp[:, 2, 1], r_rp[:, 2, 2])
        pitch = -np.arcsin(np.clip(r_rp[:, 2, 0], -1.0, 1.0))
        vel = np.einsum("kij,kj->ki", rz_t, state.base_linvel)
        omega = np.einsum("kij,kj->ki", r_rp, state.base_angvel)
        zb = state.base_pos[:, 2]
        contact = state.touch > g.contact_threshold

        # 1. gait clock
        stepping = (np.abs(v_cmd) > g.stop_threshold) | (np.abs(w_cmd) > g.stop_threshold)
        all_stance = np.all((self.phase[:, None] + TROT_OFFSETS) % 1.0 < g.duty, axis=1)
        all_stance &= ~self.swinging.any(axis=1)
        self.clock_running = stepping | ~all_stance  # this tick's; the MPC plans with it
        self.phase = np.where(self.clock_running, (self.phase + dt / g.period) % 1.0,
                              self.phase)
        leg_phase = (self.phase[:, None] + TROT_OFFSETS) % 1.0
        sched_swing = leg_phase >= g.duty
        s = np.clip((leg_phase - g.duty) / (1.0 - g.duty), 0.0, 1.0)

        # 2. leg states
        lift = sched_swing & ~self.prev_sched_swing
        self.prev_sched_swing = sched_swing
        self.swinging |= lift
        self.stumbled &= ~lift
        feet_w = state.base_pos[:, None, :] + np.einsum("kji,klj->kli", rz_t, p_h)
        self.feet_w, self.rz_t = feet_w, rz_t  # this tick's, for the terrain a subclass reads
        self.p_liftoff[lift] = feet_w[lift]
        lo, hi = g.stumble_window
        self.stumbled |= self.swinging & contact & (s >= lo) & (s < hi)
        self.swinging &= ~((contact & (s >= g.touchdown_min_phase)) | ~sched_swing)
        loaded = ~self.swinging & contact
        searching = ~self.swinging & ~contact
        self.search = np.where(searching,
                               np.minimum(self.search + g.search_speed * dt, g.search_depth), 0.0)

        # 3. terrain estimate
        foot_z = zb[:, None] + p_h[..., 2]
        self.ground = np.where(loaded, foot_z, self.ground)
        support = self._support()
        a_g = min(1.0, g.ground_filter * dt)
        slope_now = np.stack([
            np.arctan2(support[:, _LEFT].mean(1) - support[:, _RIGHT].mean(1), self.hip_dy),
            np.arctan2(support[:, _HIND].mean(1) - support[:, _FRONT].mean(1), self.hip_dx),
        ], axis=1)
        self.slope += a_g * (slope_now - self.slope)
        a_h = min(1.0, g.height_filter * dt)
        self.height_target += a_h * (support.mean(1) + self.foot_offset - self.height_target)
        roll_des = g.slope_follow * self.slope[:, 0]
        pitch_des = g.slope_follow * self.slope[:, 1]

        # 4. stance forces (virtual model in H); the heading target integrates the yaw-rate
        # command and is dragged along when the error saturates (robot blocked or pushed)
        self.yaw_target += w_cmd * dt
        heading_err = np.clip((self.yaw_target - yaw + np.pi) % (2.0 * np.pi) - np.pi,
                              -g.heading_error_max, g.heading_error_max)
        self.yaw_target = yaw + heading_err
        v_err = np.stack([v_cmd - vel[:, 0], -vel[:, 1]], axis=1)
        self.v_integral = np.clip(self.v_integral + v_err * dt,
                                  -g.vel_integral_max, g.vel_integral_max)
        f_xy = g.kv_xy * v_err + g.ki_xy * self.v_integral
        force = self.mass * np.stack([
            f_xy[:, 0],
            f_xy[:, 1],
            GRAVITY + g.kp_height * (self.height_target - zb) - g.kd_height * vel[:, 2],
        ], axis=1)
        moment = self.inertia * np.stack([
            g.kp_attitude * (roll_des - roll) - g.kd_attitude * omega[:, 0],
            g.kp_attitude * (pitch_des - pitch) - g.kd_attitude * omega[:, 1],
            g.kp_yaw * heading_err + g.kd_yaw * (w_cmd - omega[:, 2]),
        ], axis=1)
        if self.mpc is None:
            wrench = np.concatenate([force, moment], axis=1)
            f_h = self._distribute(wrench, p_h, loaded, g.friction_coef)
        else:
            f_h = self._mpc_forces(p_h, loaded, roll, pitch, roll_des, pitch_des, heading_err,
                                   omega, vel, zb, v_cmd, w_cmd, active)
        f_b = np.einsum("kji,klj->kli", r_rp, f_h)
        tau = -np.einsum("klji,klj->kli", jac, f_b)

        # 5. foot targets in H. Stance legs: feet where they are, shifted back by the
        # commanded body motion of one tick, seen from a body at the desired height and
        # attitude; swing / searching legs: their foot paths seen from the actual body.
        target = p_h.copy()
        target[..., 2] += (zb - self.height_target)[:, None]
        shift = np.stack([v_cmd, np.zeros(n)], axis=1)[:, None, :] \
            + w_cmd[:, None, None] * np.stack([-p_h[..., 1], p_h[..., 0]], axis=-1)
        target[..., :2] -= g.stance_feedforward * dt * shift
        swing_tgt = self._swing_targets(p_h, r_rp, rz_t, s, vel, v_cmd, w_cmd, state.base_pos)
        swing_w = state.base_pos[:, None, :] + np.einsum("kji,klj->kli", rz_t, swing_tgt)
        self.p_swing_end = np.where(self.swinging[..., None], swing_w, self.p_swing_end)
        search_tgt = np.einsum("kij,klj->kli", rz_t, self.p_swing_end - state.base_pos[:, None, :])
        search_tgt[..., 2] -= self.search
        free = ~loaded
        target[free] = np.where(self.swinging[..., None], swing_tgt, search_tgt)[free]
        r_des = _roll_pitch_mat(roll_des, pitch_des)
        tgt_b = np.where(loaded[..., None],
                         np.einsum("kji,klj->kli", r_des, target),
                         np.einsum("kji,klj->kli", r_rp, target))
        q_tgt = inverse(self.geo, tgt_b)
        return (q_tgt + tau / self.kp).reshape(n, 12)

    def _mpc_forces(self, p_h, loaded, roll, pitch, roll_des, pitch_des, heading_err, omega,
                    vel, zb, v_cmd, w_cmd, active):
        """Stance forces (K, 4, 3) in H from the convex MPC, re-planned every
        ``mpc.decimation`` ticks per robot and held in between (zero for feet that lifted)."""
        p = self.cfg.mpc
        due = self.mpc_countdown <= 0
        if active is not None:
            due &= active
        self.mpc_countdown = np.where(due, p.decimation, self.mpc_countdown) - 1
        if due.any():
            r = np.flatnonzero(due)
            self.mpc_force[r] = self._plan(
                r, p_h[r], loaded[r], roll[r], pitch[r], roll_des[r], pitch_des[r],
                heading_err[r], omega[r], vel[r], zb[r], v_cmd[r], w_cmd[r])
        return self.mpc_force * loaded[..., None]

    def _plan(self, r, p_h, loaded, roll, pitch, roll_des, pitch_des, heading_err, omega, vel,
              zb, v_cmd, w_cmd):
        """One QP for each robot of index array ``r`` (arguments already selected)."""
        g, p = self.cfg.gait, self.cfg.mpc
        k, n = len(r), p.horizon
        t = p.dt * np.arange(n + 1)  # times of x_0..x_N
        # reference: heading and speed as commanded, height and attitude from the terrain
        # estimate, climbing with the estimated ground pitch
        climb = -v_cmd * np.tan(self.slope[r, 1])
        ref = np.zeros((k, n + 1, NX))
        ref[..., 0] = roll_des[:, None]
        ref[..., 1] = pitch_des[:, None]
        ref[..., 2] = heading_err[:, None] + w_cmd[:, None] * t
        ref[..., 3] = v_cmd[:, None] * t
        ref[..., 5] = (self.height_target[r] - zb)[:, None] + climb[:, None] * t
        ref[..., 8] = w_cmd[:, None]
        # integral action on the horizontal velocity, as in the virtual model (ki / kv of it)
        v_ref = np.stack([v_cmd, np.zeros(k)], axis=1) + g.ki_xy / g.kv_xy * self.v_integral[r]
        ref[..., 9:11] = v_ref[:, None, :]
        ref[..., 11] = climb[:, None]
        ref[..., 12] = 1.0
        x0 = np.zeros((k, NX))
        x0[:, 0], x0[:, 1] = roll, pitch
        x0[:, 6:9], x0[:, 9:12], x0[:, 12] = omega, vel, 1.0
        stance, holding = contact_schedule(self.phase[r], self.clock_running[r], loaded,
                                           t[:n], g.period, g.duty)
        # where each foot is: a held foot where it is now; a foot that lands within the
        # horizon at its nominal place ahead of the predicted base, on the ground it last had
        com = np.zeros((k, n, 3))
        com[..., 0] = v_cmd[:, None] * t[:n]
        com[..., 2] = climb[:, None] * t[:n]
        landing = stance & ~holding
        first = np.argmax(landing, axis=1)  # (k, 4) step of the first landing
        com_land = np.take_along_axis(com[:, :, None, :], first[:, None, :, None], axis=1)[:, 0]
        td = np.empty((k, 4, 3))
        td[..., :2] = com_land[..., :2] + self.nominal[None, :, :2]
        td[..., 0] += (0.5 * self.t_stance * v_cmd)[:, None]
        td[..., 2] = self._support()[r] - zb[:, None]
        feet = np.where(holding[..., None], p_h[:, None], td[:, None]) - com[:, :, None, :]
        estimated = _roll_pitch_mat(self.slope[r, 0], self.slope[r, 1])[..., :, 2]
        normal = self._cone_normals(r, estimated)
        forces, failed = self.mpc.forces(x0, ref[:, 1:], feet, stance, normal, g.friction_coef)
        self.mpc_solves[r] += 1
        self.mpc_failures[r] += failed
        forces[failed] = self.mpc_force[r[failed]]
        return forces

    def _cone_normals(self, r: np.ndarray, estimated: np.ndarray) -> np.ndarray:
        """The ground normal(s) in H the stance QP's friction cones of robots ``r`` are built
        around: blind, the one normal (k, 3) of the slope estimate, ``estimated``."""
        return estimated

    def _swing_targets(self, p_h, r_rp, rz_t, s, vel, v_cmd, w_cmd, base_pos):
        """Swing foot targets in H; the path is planned in world coordinates so the foot
        leaves and meets the ground with zero world velocity."""
        g = self.cfg.gait
        nominal = np.einsum("kij,lj->kli", r_rp, self.nominal)
        vxy = vel[:, :2]
        err = vxy.copy()
        err[:, 0] -= v_cmd
        offset = (vxy * (0.5 * self.t_stance) + g.raibert_gain * err)[:, None, :]
        yaw_turn = (0.5 * self.t_stance) * w_cmd[:, None]
        tangent = np.stack([-nominal[..., 1], nominal[..., 0]], axis=-1)
        offset = offset + yaw_turn[..., None] * tangent
        norm = np.linalg.norm(offset, axis=-1, keepdims=True)
        offset *= np.minimum(1.0, g.max_step / np.maximum(norm, 1e-9))
        td_h = np.concatenate([nominal[..., :2] + offset, np.zeros_like(offset[..., :1])], axis=-1)
        td = self._touchdown(base_pos[:, None, :] + np.einsum("kji,klj->kli", rz_t, td_h))
        lo = self.p_liftoff
        lf = g.lift_fraction
        h = _smoothstep((s - lf) / (1.0 - 2.0 * lf))
        top = self._apex(lo, td)
        rise = lo[..., 2] + (top - lo[..., 2]) * _smoothstep(s / lf)
        fall = td[..., 2] + (top - td[..., 2]) * _smoothstep((1.0 - s) / lf)
        world = np.empty_like(p_h)
        world[..., :2] = lo[..., :2] + (td[..., :2] - lo[..., :2]) * h[..., None]
        world[..., 2] = np.where(s < 0.5, rise, fall)
        return np.einsum("kij,klj->kli", rz_t, world - base_pos[:, None, :])

    def _support(self) -> np.ndarray:
        """The height (K, 4) of the ground each foot stands or will stand on, which the body
        height, the slope estimate and the MPC's landing feet follow: blind, the height each
        foot last stood on."""
        return self.ground

    def _touchdown(self, td: np.ndarray) -> np.ndarray:
        """The swing feet's touch-down points (K, 4, 3) in world coordinates from the Raibert
        points ``td`` (z not yet set): blind, each foot lands at the height it last stood on."""
        td[..., 2] = self.ground
        return td

    def _apex(self, lo: np.ndarray, td: np.ndarray) -> np.ndarray:
        """Each swing's apex height (K, 4): blind, ``swing_height`` above the higher of its
        lift-off and touch-down (plus the stumble reflex's extra height)."""
        g = self.cfg.gait
        top = np.maximum(lo[..., 2], td[..., 2]) + g.swing_height  # (a + b) + c, as before
        return top + g.stumble_height * self.stumbled

    def _distribute(self, wrench, p_h, loaded, mu):
        """Least-squares foot forces (K, 4, 3) realising ``wrench`` with the loaded feet."""
        n = self.n
        a = np.zeros((n, 6, 12))
        w = loaded.astype(float)
        for i in range(4):
            rx, ry, rz = p_h[:, i, 0], p_h[:, i, 1], p_h[:, i, 2]
            c = slice(3 * i, 3 * i + 3)
            a[:, 0:3, c] = np.eye(3) * w[:, i, None, None]
            skew = np.zeros((n, 3, 3))
            skew[:, 0, 1], skew[:, 0, 2] = -rz, ry
            skew[:, 1, 0], skew[:, 1, 2] = rz, -rx
            skew[:, 2, 0], skew[:, 2, 1] = -ry, rx
            a[:, 3:6, c] = skew * w[:, i, None, None]
        aat = a @ a.transpose(0, 2, 1)
        reg = _REG * (np.trace(aat, axis1=1, axis2=2) + 1.0)
        aat += reg[:, None, None] * np.eye(6)
        x = np.linalg.solve(aat, wrench[..., None])
        f = (a.transpose(0, 2, 1) @ x).reshape(n, 4, 3)
        fz = np.maximum(f[..., 2], 0.0) * w
        fxy = f[..., :2] * w[..., None]
        norm = np.linalg.norm(fxy, axis=-1)
        scale = np.minimum(1.0, mu * fz / np.maximum(norm, 1e-9))
        f[..., :2] = fxy * scale[..., None]
        f[..., 2] = fz
        return f
