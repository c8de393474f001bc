"""The convex stance MPC against problems small enough to solve by hand."""

from __future__ import annotations

import numpy as np
import pytest

from quadtrav.errors import QuadtravError
from quadtrav.robot.config import MpcParams
from quadtrav.robot.mpc import NX, ConvexMpc, skew

MASS, G, DT = 40.0, 9.81, 0.04
INERTIA = (1.0, 2.0, 2.5)
FEET = np.array([[0.3, 0.2, -0.45], [0.3, -0.2, -0.45], [-0.3, 0.2, -0.45],
                 [-0.3, -0.2, -0.45]])


def mpc(horizon=1, weights=None, force_weight=1e-4, f_min=0.0, f_max=1e4) -> ConvexMpc:
    w = (0.0,) * 9 + (1.0, 1.0, 1.0) if weights is None else weights
    return ConvexMpc(MpcParams(horizon=horizon, dt=DT, decimation=1, weights=w,
                               force_weight=force_weight, f_min=f_min, f_max=f_max),
                     MASS, INERTIA, G)


def at_rest(k=1, horizon=1):
    x0 = np.zeros((k, NX))
    x0[:, 12] = 1.0
    ref = np.repeat(x0[:, None], horizon, axis=1)
    feet = np.broadcast_to(FEET, (k, horizon, 4, 3)).copy()
    stance = np.ones((k, horizon, 4), bool)
    normal = np.tile([0.0, 0.0, 1.0], (k, 1))
    return x0, ref, feet, stance, normal


def test_skew_is_the_cross_product():
    a, b = np.array([0.3, -1.2, 2.0]), np.array([1.5, 0.4, -0.7])
    np.testing.assert_allclose(skew(a) @ b, np.cross(a, b))


def test_holding_still_splits_the_weight_as_solved_by_hand():
    """One step, weight 1 on the velocity only: minimise (dt (F/m - g))^2 + alpha F^2 / 4
    over the total normal force F shared by four symmetric feet, so
    F = (dt^2 g / m) / (dt^2 / m^2 + alpha / 4), no horizontal force, no moment."""
    alpha = 1e-4
    forces, failed = mpc(force_weight=alpha).forces(*at_rest(), mu=0.6)
    total = (DT**2 * G / MASS) / (DT**2 / MASS**2 + alpha / 4.0)
    assert not failed.any()
    np.testing.assert_allclose(forces[0, :, 2], total / 4.0, rtol=1e-6)
    np.testing.assert_allclose(forces[0, :, :2], 0.0, atol=1e-6)


def test_friction_cone_limits_a_hard_push():
    """Asking for 2 m/s of forward speed in one 0.04 s step needs more traction than a
    friction coefficient of 0.3 allows: every foot ends on the edge of its pyramid."""
    x0, ref, feet, stance, normal = at_rest()
    ref[:, :, 9] = 2.0
    forces, _ = mpc().forces(x0, ref, feet, stance, normal, mu=0.3)
    fx, fy, fz = forces[0].T
    assert (fz > 0).all()
    np.testing.assert_allclose(fx, 0.3 * fz, rtol=1e-5)
    np.testing.assert_allclose(fy, 0.0, atol=1e-6)


def test_normal_force_bounds_hold():
    forces, _ = mpc(f_max=50.0, force_weight=1e-8).forces(*at_rest(), mu=0.6)
    np.testing.assert_allclose(forces[0, :, 2], 50.0, rtol=1e-6)  # 4 x 50 N < m g: capped


def test_feet_in_swing_carry_nothing_and_the_horizon_plans_ahead():
    """Two diagonal feet now, all four from the next step on: the swing feet get no force
    now, the stance pair carries about the weight."""
    x0, ref, feet, stance, normal = at_rest(horizon=5)
    stance[:, 0, 1:3] = False
    weights = (1.0, 1.0, 0.0, 0.0, 0.0, 1.0) + (0.1,) * 3 + (1.0,) * 3
    forces, failed = mpc(horizon=5, weights=weights, force_weight=1e-8).forces(
        x0, ref, feet, stance, normal, mu=0.6)
    assert not failed.any()
    np.testing.assert_array_equal(forces[0, 1:3], 0.0)
    assert forces[0, [0, 3], 2].sum() == pytest.approx(MASS * G, rel=0.1)


def test_robots_are_solved_independently():
    """A robot's forces do not depend on the other robots of the batch."""
    x0, ref, feet, stance, normal = at_rest(k=3, horizon=4)
    ref[1, :, 9] = 0.4
    ref[2, :, 0] = 0.1
    controller = mpc(horizon=4, weights=(1.0,) * 12)
    together, _ = controller.forces(x0, ref, feet, stance, normal, mu=0.6)
    alone, _ = controller.forces(x0[1:2], ref[1:2], feet[1:2], stance[1:2], normal[1:2],
                                 mu=0.6)
    np.testing.assert_array_equal(together[1], alone[0])


def test_weights_of_the_wrong_length_are_refused():
    with pytest.raises(QuadtravError, match="weights"):
        mpc(weights=(1.0,) * 11)


def test_a_standing_robot_plans_no_lift_off_and_a_walking_one_does():
    """The contact schedule follows the gait clock: stopped (commanded to stand, four feet
    down) it lifts no foot over the horizon; running, the diagonal pair due next lifts."""
    from quadtrav.robot.controller import contact_schedule

    t = DT * np.arange(10)  # 0.4 s ahead, half of a 0.8 s trot cycle
    phase = np.array([0.55, 0.55])  # every leg in stance now (duty 0.6): lift-off is near
    loaded = np.ones((2, 4), bool)
    stance, holding = contact_schedule(phase, np.array([False, True]), loaded, t,
                                       period=0.8, duty=0.6)
    assert stance[0].all() and holding[0].all()
    assert stance[1, 0].all()  # the first step is the feet loaded now
    lifts = ~stance[1].all(axis=0)
    np.testing.assert_array_equal(lifts, [True, False, False, True])  # the pair at phase 0


def test_each_feet_cone_is_about_its_own_normal():
    """Per-foot normals: the same normal for every foot plans the same forces as the one
    shared normal; a foot on a plane tilted 20 degrees about y pushes within the cone about
    that plane's normal, at its edge when the push asks for more than it allows."""
    x0, ref, feet, stance, normal = at_rest(horizon=3)
    ref[:, :, 9] = 2.0  # a hard forward push: every foot at the edge of its cone
    controller = mpc(horizon=3)
    shared, _ = controller.forces(x0, ref, feet, stance, normal, mu=0.3)
    each, _ = controller.forces(x0, ref, feet, stance, np.repeat(normal[:, None], 4, 1), mu=0.3)
    np.testing.assert_array_equal(each, shared)

    tilt = np.radians(20.0)
    tilted = np.array([-np.sin(tilt), 0.0, np.cos(tilt)])  # a plane rising along +x
    per_foot = np.repeat(normal[:, None], 4, 1)
    per_foot[0, 0] = tilted
    forces, failed = controller.forces(x0, ref, feet, stance, per_foot, mu=0.3)
    assert not failed.any()
    rows = ConvexMpc._cone_rows(per_foot, 0.3)  # (1, 4, 5, 3)
    np.testing.assert_allclose(rows[0, 0, 0], tilted)
    np.testing.assert_allclose(rows[0, 0, 1:] @ tilted, -0.3, atol=1e-12)  # t1, t2 _|_ n
    f = forces[0, 0]
    along = f - (f @ tilted) * tilted
    assert f @ tilted > 0
    assert np.linalg.norm(along) == pytest.approx(0.3 * (f @ tilted), rel=1e-4)
    assert not np.allclose(f, shared[0, 0])  # a different cone: a different force
