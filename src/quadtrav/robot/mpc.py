"""Convex model-predictive stance control: single-rigid-body dynamics, one QP per robot.

The formulation follows Di Carlo et al. (2018), "Dynamic Locomotion in the MIT Cheetah 3
Through Convex Model-Predictive Control", written for the horizontal frame H of
:mod:`quadtrav.robot.controller` (origin at the base, z along gravity, x along the heading),
in which roll and pitch stay small and the yaw of the prediction is measured from the
heading now.

State (13): roll, pitch, yaw, position (3), angular velocity (3), linear velocity (3),
and a constant 1 that carries gravity. Inputs: the ground reaction force of every foot in
stance at every step of the horizon. With small roll and pitch the continuous dynamics are

    d(angles)/dt = omega,   d(p)/dt = v,
    d(omega)/dt = I^-1 sum_i r_i x f_i,   d(v)/dt = sum_i f_i / m - g e_z,

where ``r_i`` is foot i relative to the predicted centre of mass. They are discretised with
explicit Euler over ``horizon`` steps of ``dt`` and condensed, ``X = Aqp x0 + Bqp U``, so the
QP has only forces as variables:

    min_U  (X - Xref)' L (X - Xref) + alpha |U|^2
    s.t.   f_min <= n . f_i <= f_max,   |t_k . f_i| <= mu n . f_i   (k = 1, 2)

with a pyramid friction cone around the estimated ground normal ``n``. Forces of feet in
swing at a step are not variables at all (the reduced problem: about 60 variables for a
trot), so the solver (DAQP, a dual active-set method) sees a small dense problem.

The matrices of all K robots are built together with vectorised numpy; each robot's QP is
solved on its own, so a robot's forces do not depend on the other robots in the batch.
"""

from __future__ import annotations

import daqp
import numpy as np

from quadtrav.errors import QuadtravError

from .config import MpcParams

NX = 13  # state size
_ANG, _POS, _OMEGA, _VEL, _ONE = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), 12
_DAQP_OPTIMAL = (1, 2)  # exit flags: optimal, optimal with soft constraints violated



def skew(v: np.ndarray) -> np.ndarray:
    """(..., 3, 3) cross-product matrices: ``skew(a) @ b == cross(a, b)``."""
    s = np.zeros(v.shape[:-1] + (3, 3))
    s[..., 0, 1], s[..., 0, 2] = -v[..., 2], v[..., 1]
    s[..., 1, 0], s[..., 1, 2] = v[..., 2], -v[..., 0]
    s[..., 2, 0], s[..., 2, 1] = -v[..., 1], v[..., 0]
    return s


class ConvexMpc:
    """Condensed single-rigid-body MPC for ``n`` robots of mass ``mass`` and inertia
    ``inertia`` (diagonal, in H)."""

    def __init__(self, params: MpcParams, mass: float, inertia, gravity: float):
        if len(params.weights) != NX - 1:
            raise QuadtravError("robot.mpc.weights", f"needs {NX - 1} values (angles, position, "
                                f"omega, velocity), got {len(params.weights)}")
        self.p = params
        self.mass = mass
        self.inv_inertia = np.diag(1.0 / np.asarray(inertia, float))
        n, dt = params.horizon, params.dt
        a = np.eye(NX)
        a[_ANG, _OMEGA] = dt * np.eye(3)
        a[_POS, _VEL] = dt * np.eye(3)
        a[11, _ONE] = -gravity * dt
        powers = [np.eye(NX)]
        for _ in range(n):
            powers.append(a @ powers[-1])
        self.a_powers = np.stack(powers[1:])  # A^(k+1), k = 0..N-1
        # T[k, j] = A^(k - j) for j <= k: the effect on x_(k+1) of the input at step j
        self.transfer = np.zeros((n, n, NX, NX))
        for k in range(n):
            for j in range(k + 1):
                self.transfer[k, j] = powers[k - j]
        self._bounds: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._block_rows: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._sense: dict[int, np.ndarray] = {}
        self.state_weights = np.tile(np.append(np.asarray(params.weights, float), 0.0), n)

    def forces(self, x0: np.ndarray, x_ref: np.ndarray, feet: np.ndarray, stance: np.ndarray,
               normal: np.ndarray, mu: float) -> tuple[np.ndarray, np.ndarray]:
        """First-step foot forces (K, 4, 3) in H and a (K,) flag of robots whose QP failed.

        ``x0`` (K, 13) is the state now, ``x_ref`` (K, N, 13) the reference of x_1..x_N,
        ``feet`` (K, N, 4, 3) each foot relative to the predicted centre of mass at each step,
        ``stance`` (K, N, 4) which feet carry load at each step, and ``normal`` the ground
        normal the friction cones are built around: (K, 3), one for all feet, or (K, 4, 3),
        each foot's own (its cone at every step of the horizon). A robot with no foot in stance
        at the first step, or whose QP fails, gets zero force and is flagged only in the
        latter case.
        """
        p = self.p
        k_robots, n = x0.shape[0], p.horizon
        b = np.zeros((k_robots, n, NX, 12))
        torque = (self.inv_inertia @ skew(feet)).transpose(0, 1, 3, 2, 4)  # (K, N, 3, 4, 3)
        b[:, :, 6:9, :] = p.dt * torque.reshape(k_robots, n, 3, 12)
        b[:, :, 9:12, :] = np.tile(p.dt / self.mass * np.eye(3), (1, 4))
        # (matmul, not einsum: it goes through BLAS, an order of magnitude faster here; only
        # the angular and linear velocity rows of B are not zero)
        bqp = (self.transfer[None, :, :, :, 6:12] @ b[:, None, :, 6:12]).transpose(0, 1, 3, 2, 4)
        bqp = bqp.reshape(k_robots, n * NX, n * 12)
        free = (self.a_powers[None] @ x0[:, None, :, None]).reshape(k_robots, n * NX)
        err = free - x_ref.reshape(k_robots, n * NX)
        w = self.state_weights
        per_foot = normal.ndim == 3
        cones = self._cone_rows(normal, mu)
        cones = cones.reshape(k_robots, 4, -1) if per_foot else cones.reshape(k_robots, -1)
        out = np.zeros((k_robots, 4, 3))
        failed = np.zeros(k_robots, bool)
        for r in range(k_robots):
            if not stance[r, 0].any():
                continue
            legs = np.flatnonzero(stance[r].reshape(-1))  # foot-steps in stance, step-major
            keep = (3 * legs[:, None] + np.arange(3)).reshape(-1)
            columns = bqp[r][:, keep]  # the condensed dynamics of this robot's variables
            weighted_t = (columns * w[:, None]).T
            h = weighted_t @ columns
            h[np.diag_indices_from(h)] += p.force_weight
            a, upper, lower = self._constraints(len(legs))
            a[self._block_rows[len(legs)]] = (cones[r][legs % 4].reshape(-1) if per_foot
                                              else np.tile(cones[r], len(legs)))
            x, _, flag, _ = daqp.solve(h, weighted_t @ err[r], a, upper, lower,
                                       self._sense[len(legs)])
            if flag not in _DAQP_OPTIMAL:
                failed[r] = True
                continue
            first = np.flatnonzero(stance[r, 0])
            out[r, first] = x[: 3 * len(first)].reshape(-1, 3)
        return out, failed

    def _constraints(self, feet: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A zero constraint matrix for ``feet`` foot-steps (its block-diagonal entries,
        ``_block_rows[feet]``, are filled by the caller) and the bounds of its rows."""
        if feet not in self._bounds:
            p = self.p
            rows = np.arange(5 * feet).reshape(feet, 5, 1)
            cols = (3 * np.arange(feet)[:, None, None] + np.arange(3)).reshape(feet, 1, 3)
            self._block_rows[feet] = tuple(i.reshape(-1) for i in np.broadcast_arrays(rows, cols))
            self._bounds[feet] = (np.tile([p.f_max, 0.0, 0.0, 0.0, 0.0], feet),
                                  np.tile([p.f_min, -1e30, -1e30, -1e30, -1e30], feet))
            self._sense[feet] = np.zeros(5 * feet, np.int32)
        upper, lower = self._bounds[feet]
        return np.zeros((5 * feet, 3 * feet)), upper, lower

    @staticmethod
    def _cone_rows(normal: np.ndarray, mu: float) -> np.ndarray:
        """(..., 5, 3) for normals (..., 3): the normal force, then t1 - mu n, -t1 - mu n,
        t2 - mu n, -t2 - mu n (each of the last four <= 0) for a pyramid cone around each."""
        n = normal / np.linalg.norm(normal, axis=-1, keepdims=True)
        ref = np.broadcast_to([0.0, 1.0, 0.0], n.shape)
        t1 = np.cross(ref, n)
        t1 /= np.linalg.norm(t1, axis=-1, keepdims=True)
        t2 = np.cross(n, t1)
        return np.stack([n, t1 - mu * n, -t1 - mu * n, t2 - mu * n, -t2 - mu * n], axis=-2)
