"""The simulated quadruped: model, terrain, controller behaviour, batching and determinism.

Every test simulates at most ~10 s of robot time on small terrains; the file runs in well
under a minute on two CPU cores.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from quadtrav.heightmap import Heightmap
from quadtrav.robot import RobotBatch, RobotConfig, build_model, ground_height
from quadtrav.robot.controller import STATE_FIELDS, TrotController, quat_to_mat

from ..conftest import ROOT

RES = 0.05


@pytest.fixture(scope="module")
def cfg() -> RobotConfig:
    return RobotConfig.from_yaml(ROOT / "conf" / "robot" / "anymal_like.yaml")


def flat_map(size_x: float, size_y: float) -> Heightmap:
    nx, ny = int(round(size_x / RES)) + 1, int(round(size_y / RES)) + 1
    return Heightmap(np.zeros((ny, nx)), RES)


def rough_map(size_x: float, size_y: float, amplitude: float, seed: int) -> Heightmap:
    nx, ny = int(round(size_x / RES)) + 1, int(round(size_y / RES)) + 1
    return Heightmap(np.random.default_rng(seed).uniform(0.0, amplitude, (ny, nx)), RES)


def model_of(cfg: RobotConfig, heightmap: Heightmap) -> mujoco.MjModel:
    return build_model(cfg, heightmap.heights, heightmap.resolution)


def run(batch: RobotBatch, v_cmd, w_cmd, ticks: int, active=None) -> np.ndarray:
    """Step ``ticks`` control ticks; (ticks + 1, K, 7) base poses (position, quaternion)."""
    poses = []
    for _ in range(ticks):
        state = batch.step(v_cmd, w_cmd, active=active)
        poses.append(np.concatenate([state.base_pos, state.base_quat], axis=1))
    state = batch.state()
    poses.append(np.concatenate([state.base_pos, state.base_quat], axis=1))
    return np.array(poses)


def tilt_deg(quat: np.ndarray) -> np.ndarray:
    """Angle between the base z axis and the vertical."""
    return np.degrees(np.arccos(np.clip(quat_to_mat(quat)[..., 2, 2], -1.0, 1.0)))


def yaw_of(quat: np.ndarray) -> np.ndarray:
    rot = quat_to_mat(quat)
    return np.arctan2(rot[..., 1, 0], rot[..., 0, 0])


def qpos_of(batch: RobotBatch) -> np.ndarray:
    return np.array([d.qpos.copy() for d in batch.datas])


def ticks_for(cfg: RobotConfig, seconds: float) -> int:
    return int(round(seconds / cfg.control_dt))


# --- model and terrain ---------------------------------------------------------------------


def test_mass_and_actuation(cfg):
    model = build_model(cfg)
    total = float(model.body_mass.sum())
    assert 30.0 <= total <= 50.0
    assert total == pytest.approx(cfg.total_mass)
    assert model.nu == 12
    assert (model.actuator_trntype == int(mujoco.mjtTrn.mjTRN_JOINT)).all()
    joints = model.actuator_trnid[:, 0]
    assert len(set(joints)) == 12
    assert (model.jnt_type[joints] == int(mujoco.mjtJoint.mjJNT_HINGE)).all()
    assert model.actuator_forcelimited.all()
    limit = cfg.actuator.torque_limit
    np.testing.assert_array_equal(model.actuator_forcerange, np.tile([-limit, limit], (12, 1)))


def test_heightfield_matches_heightmap(cfg):
    # non-square and asymmetric, above zero, so a transposed/flipped/offset hfield shows
    rng = np.random.default_rng(0)
    heights = 0.3 + rng.uniform(0.0, 0.4, (41, 61))
    model = model_of(cfg, Heightmap(heights, RES))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for ix, iy in [(5, 7), (30, 12), (52, 33), (17, 36), (44, 3)]:
        got = ground_height(model, data, ix * RES, iy * RES)
        assert got == pytest.approx(heights[iy, ix], abs=1e-4), (ix, iy)

    # between samples: on a tilted plane every interpolation agrees
    ny, nx = 41, 61
    x, y = np.meshgrid(np.arange(nx) * RES, np.arange(ny) * RES)
    plane = Heightmap(0.2 + 0.1 * x - 0.05 * y, RES)
    model = model_of(cfg, plane)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for px, py in [(0.512, 0.377), (1.234, 1.61), (2.777, 0.2049)]:
        got = ground_height(model, data, px, py)
        assert got == pytest.approx(float(plane.height_at(px, py)), abs=1e-4), (px, py)


# --- controller behaviour on flat ground and against a wall --------------------------------


def test_stands_still(cfg):
    batch = RobotBatch(cfg, [model_of(cfg, flat_map(8, 8))])
    batch.place(np.array([[4.0, 4.0, 0.3]]))
    poses = run(batch, 0.0, 0.0, ticks_for(cfg, 5.0))
    drift = np.linalg.norm(poses[:, 0, :2] - poses[0, 0, :2], axis=-1)
    assert drift.max() < 0.02
    assert tilt_deg(poses[:, 0, 3:]).max() < 1.0
    assert np.abs(poses[:, 0, 2] - cfg.gait.height).max() < 0.03


def test_walks_forward(cfg):
    """10 s at 0.45 m/s after standing: at least 95% of the commanded speed once up to
    speed, roll and pitch within +-3 degrees all the way (the envelope's flat-ground bound)."""
    yaw = 0.3
    batch = RobotBatch(cfg, [model_of(cfg, flat_map(10, 6))])
    batch.place(np.array([[1.5, 2.0, yaw]]))
    poses = run(batch, 0.45, 0.0, ticks_for(cfg, 10.0))
    heading = np.array([np.cos(yaw), np.sin(yaw)])
    settled = ticks_for(cfg, 5.0)
    speed = (poses[-1, 0, :2] - poses[settled, 0, :2]) @ heading / 5.0
    assert speed >= 0.95 * 0.45
    assert tilt_deg(poses[:, 0, 3:]).max() < 3.0
    assert np.abs(poses[:, 0, 2] - cfg.gait.height).max() < 0.03


def test_virtual_model_stance_still_walks(cfg):
    """The former stance controller stays selectable (gait.stance) for comparison."""
    vmc = dataclasses.replace(cfg, gait=dataclasses.replace(cfg.gait, stance="virtual_model"))
    batch = RobotBatch(vmc, [model_of(vmc, flat_map(8, 4))])
    batch.place(np.array([[1.5, 2.0, 0.0]]))
    poses = run(batch, 0.45, 0.0, ticks_for(vmc, 6.0))
    assert poses[-1, 0, 0] - poses[0, 0, 0] > 2.0
    assert tilt_deg(poses[:, 0, 3:]).max() < 30.0  # it rolls about 14 degrees each stride


def test_unknown_stance_controller_is_refused(cfg):
    bad = dataclasses.replace(cfg, gait=dataclasses.replace(cfg.gait, stance="magic"))
    with pytest.raises(ValueError, match="gait.stance"):
        TrotController(bad, 1)


def test_wall_blocks(cfg):
    start_x, wall_x = 1.0, 2.5  # the wall's near face 1.5 m ahead of the start
    terrain = flat_map(8, 4)
    xs = np.arange(terrain.shape[1]) * RES
    heights = terrain.heights.copy()
    heights[:, (xs >= wall_x) & (xs <= wall_x + 0.2)] = 0.5
    batch = RobotBatch(cfg, [model_of(cfg, Heightmap(heights, RES))])
    batch.place(np.array([[start_x, 2.0, 0.0]]))
    poses = run(batch, 0.45, 0.0, ticks_for(cfg, 10.0))
    x = poses[:, 0, 0]
    assert x.max() > wall_x - 1.0  # it did walk up to the wall
    assert x.max() < wall_x  # and its base never got past it


def test_tracks_yaw_rate(cfg):
    batch = RobotBatch(cfg, [model_of(cfg, flat_map(8, 8))] * 2)
    batch.place(np.array([[3.0, 3.0, 0.0], [5.0, 5.0, 0.0]]))
    v_cmd, w_cmd = np.array([0.0, 0.3]), np.array([0.5, -0.5])
    seconds, settle = 10.0, 1.0
    poses = run(batch, v_cmd, w_cmd, ticks_for(cfg, seconds))
    yaw = np.unwrap(yaw_of(poses[:, :, 3:]), axis=0)
    start = ticks_for(cfg, settle)
    rate = (yaw[-1] - yaw[start]) / (seconds - settle)
    np.testing.assert_allclose(rate, w_cmd, rtol=0.2)


# --- determinism and batching --------------------------------------------------------------


def test_same_poses_same_trajectory(cfg):
    model = model_of(cfg, rough_map(6, 6, 0.08, seed=1))
    poses = np.array([[2.0, 2.0, 0.4], [3.0, 4.0, -1.0], [2.0, 2.0, 0.4]])
    runs = []
    for _ in range(2):
        batch = RobotBatch(cfg, [model] * 3)
        batch.place(poses)
        run(batch, 0.45, 0.2, 200)
        runs.append(qpos_of(batch))
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0][0], runs[0][2])  # separate worlds: no interaction


def test_trajectory_independent_of_batch_composition(cfg):
    """A robot alone == the same robot in slot 3 of 8 (others at other poses and commands)
    == the same robot started in a reused slot while other slots are paused."""
    model = model_of(cfg, rough_map(6, 6, 0.08, seed=2))
    pose, v, w, ticks = np.array([3.0, 3.0, 0.4]), 0.45, 0.2, 300

    alone = RobotBatch(cfg, [model])
    alone.place(pose[None])
    run(alone, np.array([v]), np.array([w]), ticks)
    expected = qpos_of(alone)[0]

    rng = np.random.default_rng(5)
    k, slot = 8, 3
    poses = rng.uniform([1.0, 1.0, -3.0], [5.0, 5.0, 3.0], (k, 3))
    poses[slot] = pose
    v_cmd, w_cmd = rng.uniform(0.0, 0.6, k), rng.uniform(-0.5, 0.5, k)
    v_cmd[slot], w_cmd[slot] = v, w
    batch = RobotBatch(cfg, [model] * k)
    batch.place(poses)
    run(batch, v_cmd, w_cmd, ticks)
    np.testing.assert_array_equal(qpos_of(batch)[slot], expected)

    # slot refilling as in the rollout stage: slot 5 gets the trial after another one
    refill = np.zeros(k, bool)
    refill[5] = True
    new_poses = np.zeros((k, 3))
    new_poses[5] = pose
    batch.place(new_poses, refill)
    active = np.ones(k, bool)
    active[[1, 6]] = False
    v_cmd[5], w_cmd[5] = v, w
    run(batch, v_cmd, w_cmd, ticks, active=active)
    np.testing.assert_array_equal(qpos_of(batch)[5], expected)


def _mjdata_snapshot(data: mujoco.MjData) -> dict[str, np.ndarray]:
    fields = ("qpos", "qvel", "act", "ctrl", "qacc_warmstart", "sensordata", "xpos")
    return {"time": np.array(data.time), **{f: getattr(data, f).copy() for f in fields}}


def test_active_mask_pauses_inactive_robots(cfg):
    model = model_of(cfg, flat_map(6, 6))
    poses = np.array([[1.5, 1.5, 0.0], [1.5, 3.0, 0.5], [1.5, 4.5, -0.5]])
    batch = RobotBatch(cfg, [model] * 3)
    batch.place(poses)
    run(batch, 0.45, 0.3, 50)  # mid-stride: every state field is non-trivial

    active = np.array([True, False, True])
    before = _mjdata_snapshot(batch.datas[1])
    memory = batch.controller.snapshot(~active)
    others = qpos_of(batch)[active]
    run(batch, 0.45, 0.3, 40, active=active)
    after = _mjdata_snapshot(batch.datas[1])
    for name, value in before.items():
        np.testing.assert_array_equal(after[name], value, err_msg=name)
    for name, value in batch.controller.snapshot(~active).items():
        np.testing.assert_array_equal(value, memory[name], err_msg=name)
    assert (np.abs(qpos_of(batch)[active, 0] - others[:, 0]) > 0.1).all()  # these moved on

    # a paused robot resumes where it stopped: same state as a robot never paused
    run(batch, 0.45, 0.3, 40, active=~active)
    reference = RobotBatch(cfg, [model])
    reference.place(poses[1:2])
    run(reference, 0.45, 0.3, 90)
    np.testing.assert_array_equal(qpos_of(batch)[1], qpos_of(reference)[0])


def test_active_mask_must_be_boolean_per_robot(cfg):
    batch = RobotBatch(cfg, [build_model(cfg)] * 3)
    batch.place(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="active"):
        batch.step(0.0, 0.0, active=np.array([0, 2]))  # indices, not a mask
    with pytest.raises(ValueError, match="active"):
        batch.step(0.0, 0.0, active=np.array([True, False]))


def test_snapshot_covers_all_controller_memory(cfg):
    """STATE_FIELDS must list every per-robot array the controller keeps, or a paused
    robot's memory would drift."""
    controller = TrotController(cfg, 5)
    per_robot = {name for name, value in vars(controller).items()
                 if isinstance(value, np.ndarray) and value.shape[:1] == (5,)}
    assert per_robot == set(STATE_FIELDS)


def test_a_flat_heightfield_walks_like_a_plane(cfg):
    """The same gait on a plane and on a flat hfield (same contact settings: pyramid cones,
    default impratio and zero margins for both geoms): speed and attitude agree."""
    plane = build_model(cfg)
    hfield = model_of(cfg, flat_map(10, 6))
    batch = RobotBatch(cfg, [plane, hfield])
    batch.place(np.array([[1.5, 3.0, 0.0], [1.5, 3.0, 0.0]]))
    poses = run(batch, 0.45, 0.0, ticks_for(cfg, 6.0))
    settled = ticks_for(cfg, 2.0)
    speed = (poses[-1, :, 0] - poses[settled, :, 0]) / 4.0
    assert speed[1] == pytest.approx(speed[0], rel=0.03)
    tilt = tilt_deg(poses[settled:, :, 3:]).max(axis=0)
    assert tilt.max() < 3.0 and abs(tilt[1] - tilt[0]) < 1.0
    heights = poses[settled:, :, 2].mean(axis=0)
    assert heights[1] == pytest.approx(heights[0], abs=0.01)
