"""Trial logic: seeded starts, end conditions, determinism, and what gets recorded."""

import numpy as np
import pytest

from quadtrav.config import compose
from quadtrav.heightmap import Heightmap
from quadtrav.robot import RobotBatch, RobotConfig, build_model
from quadtrav.rollouts.config import RolloutsConfig, budget_for
from quadtrav.rollouts.records import END_REASONS
from quadtrav.rollouts.trials import (
    base_pose,
    base_velocity,
    end_reasons,
    start_poses,
    trial_starts,
    trials_needed,
    walk_terrain,
)


@pytest.fixture(scope="module")
def robot() -> RobotConfig:
    return RobotConfig.from_dict(dict(compose().robot))


def flat(size_m=6.0, resolution=0.1) -> Heightmap:
    n = int(round(size_m / resolution)) + 1
    return Heightmap(np.zeros((n, n)), resolution, {"name": "flat"})


def short(**changes) -> RolloutsConfig:
    trials = changes.pop("trials_per_map", 3)
    return RolloutsConfig(**{"trials_per_map": trials, "max_trials_per_map": trials,
                             "simulated_s_per_map": 0.0, "duration_s": 2.0, "batch_size": 2,
                             **changes})


def test_starts_are_seeded_and_inside_the_margin():
    cfg = short(trials_per_map=200)
    starts = start_poses(flat(), cfg, map_seed=5)
    np.testing.assert_array_equal(starts, start_poses(flat(), cfg, map_seed=5))
    assert not np.array_equal(starts, start_poses(flat(), cfg, map_seed=6))
    assert starts[:, :2].min() >= 1.0 and starts[:, :2].max() <= 5.0
    assert -np.pi <= starts[:, 2].min() and starts[:, 2].max() < np.pi


def test_end_reasons():
    cfg = short()
    pose = np.array([
        [3.0, 3.0, 0.48, 0.0, 0.0, 0.0],         # walking
        [0.3, 3.0, 0.48, 0.0, 0.0, 0.0],         # near the edge
        [3.0, 3.0, 0.15, 0.0, 0.0, 0.0],         # body on the ground
        [3.0, 3.0, 0.15, 0.0, 0.0, 0.0],         # as low, but clear of the ground (crouched)
        [3.0, 3.0, 0.48, 1.2, 0.0, 0.0],         # rolled over
        [3.0, 3.0, np.nan, 0.0, 0.0, 0.0],       # blew up
    ])
    velocity = np.zeros((6, 4))
    body_contact = np.array([False, False, True, False, False, False])
    reasons = [END_REASONS[r] if r >= 0 else None
               for r in end_reasons(pose, velocity, body_contact, flat(), cfg)]
    assert reasons == [None, "left_map", "fell", None, "fell", "unstable"]


def bar_under_the_belly(height: float) -> Heightmap:
    """A 6 m map with a 0.1 m wide bar of ``height`` across x = 3 m, between the feet of a
    robot standing at (3, 3) facing +x."""
    hm = flat(resolution=0.05)
    xs = np.arange(hm.shape[1]) * hm.resolution
    heights = hm.heights.copy()
    heights[:, np.abs(xs - 3.0) <= 0.05] = height
    return Heightmap(heights, hm.resolution, {"name": f"bar{height:g}"})


def stand_over(robot: RobotConfig, hm: Heightmap, seconds: float = 2.0) -> list[int]:
    """End reasons, tick by tick, of a robot standing still over the middle of ``hm``."""
    batch = RobotBatch(robot, [build_model(robot, hm.heights, hm.resolution)])
    batch.place(np.array([[3.0, 3.0, 0.0]]))
    reasons = []
    for _ in range(int(round(seconds / robot.control_dt))):
        batch.step(0.0, 0.0)
        state = batch.state()
        reasons.append(int(end_reasons(base_pose(state), base_velocity(state),
                                       state.body_contact, hm, short())[0]))
    return reasons


def test_a_bar_under_the_belly_is_not_a_fall(robot):
    """The base centre is 0.18 m above a 0.30 m bar (a base-height rule would call that a
    fall), but the body clears it: the robot stands on, no fall."""
    hm = bar_under_the_belly(0.30)
    reasons = stand_over(robot, hm)
    assert set(reasons) == {-1}
    batch = RobotBatch(robot, [build_model(robot, hm.heights, hm.resolution)])
    batch.place(np.array([[3.0, 3.0, 0.0]]))
    assert batch.state().base_pos[0, 2] - 0.30 < 0.22


def test_the_body_on_the_terrain_is_a_fall(robot):
    """A block under the belly higher than the body's underside: the body rests on it."""
    reasons = stand_over(robot, bar_under_the_belly(0.45), seconds=0.5)
    assert END_REASONS[reasons[0]] == "fell"


def test_same_seed_same_trajectory(robot):
    a = walk_terrain(flat(), robot, short(), map_seed=1)
    b = walk_terrain(flat(), robot, short(), map_seed=1)
    for key, value in a.arrays().items():
        np.testing.assert_array_equal(value, b.arrays()[key], err_msg=key)
    c = walk_terrain(flat(), robot, short(seed=9), map_seed=1)
    assert not np.array_equal(a.pose, c.pose)


def test_a_trial_does_not_depend_on_its_batch(robot):
    alone = walk_terrain(flat(), robot, short(batch_size=1), map_seed=1)
    batched = walk_terrain(flat(), robot, short(batch_size=3), map_seed=1)
    np.testing.assert_array_equal(alone.pose, batched.pose)
    # the stance QPs are counted per trial kept, so their count is the batch's business neither
    assert alone.meta["mpc_solves"] == batched.meta["mpc_solves"]
    assert alone.meta["mpc_failures"] == batched.meta["mpc_failures"]


def test_counts_one_stance_qp_per_robot_at_the_planning_rate(robot):
    rollouts = walk_terrain(flat(), robot, short(), map_seed=1)
    ticks = np.round(rollouts.end_time / robot.control_dt)  # each trial acts on ticks 0..T
    expected = int(np.sum(np.ceil((ticks + 1) / robot.mpc.decimation)))
    assert rollouts.meta["mpc_solves"] == expected
    assert rollouts.meta["mpc_failures"] == 0  # flat ground: every QP has a solution


def test_records_at_the_record_rate_with_command(robot):
    rollouts = walk_terrain(flat(), robot, short(duration_s=2.0, trials_per_map=1), map_seed=1)
    rows = rollouts.samples_of(0)
    t = rollouts.t[rows]
    np.testing.assert_allclose(np.diff(t), 0.05, atol=1e-6)
    assert rollouts.end_reason[0] == END_REASONS.index("timeout")
    assert rollouts.end_time[0] == pytest.approx(2.0)
    assert t[-1] == pytest.approx(2.0)
    np.testing.assert_allclose(rollouts.command[rows], [[0.45, 0.0]] * len(t))
    heading = rollouts.pose[rows][-1, 5]
    advance = np.dot(rollouts.pose[rows][-1, :2] - rollouts.pose[rows][0, :2],
                     [np.cos(heading), np.sin(heading)])
    assert advance > 0.4  # it walks forward (start-up included)


def test_leaving_the_map_ends_the_trial(robot):
    cfg = short(trials_per_map=4, duration_s=20.0, batch_size=4)
    rollouts = walk_terrain(flat(size_m=4.0), robot, cfg, map_seed=3)
    assert set(rollouts.end_reason) == {END_REASONS.index("left_map")}
    assert (rollouts.end_time < 20.0).all()


def test_more_trials_keep_the_earlier_starts():
    few = start_poses(flat(), short(trials_per_map=5), map_seed=2)
    many = start_poses(flat(), short(trials_per_map=9), map_seed=2)
    np.testing.assert_array_equal(many[:5], few)


def test_trials_needed_prefix_rule():

    cfg = RolloutsConfig(trials_per_map=2, simulated_s_per_map=10.0, max_trials_per_map=6)
    assert trials_needed(np.array([4.0, 4.0, 4.0, 4.0]), cfg) == 3   # 12 s >= 10 s
    assert trials_needed(np.array([20.0, 1.0, 1.0]), cfg) == 2        # the minimum
    assert trials_needed(np.array([1.0] * 9), cfg) == 6               # the cap


def test_budget_gives_hard_maps_more_trials_and_is_batch_independent(robot):
    rng = np.random.default_rng(0)
    pit = Heightmap(rng.uniform(-0.25, 0.25, size=(61, 61)), 0.1)  # +-0.25 m rubble: falls
    cfg = short(trials_per_map=2, simulated_s_per_map=12.0, duration_s=6.0, batch_size=2)
    cfg = RolloutsConfig(**{**cfg.__dict__, "max_trials_per_map": 50})
    easy = walk_terrain(flat(size_m=12.0), robot, cfg, map_seed=1)
    hard = walk_terrain(pit, robot, cfg, map_seed=1)
    assert easy.end_time.sum() >= 12.0 and hard.end_time.sum() >= 12.0
    assert hard.n_trials > easy.n_trials
    wide = walk_terrain(pit, robot, RolloutsConfig(**{**cfg.__dict__, "batch_size": 7}), 1)
    np.testing.assert_array_equal(wide.pose, hard.pose)
    np.testing.assert_array_equal(wide.end_time, hard.end_time)


def test_repeats_walk_one_start_jittered_at_their_own_gait_phase(robot):
    cfg = short(repeats=3, trials_per_map=6, max_trials_per_map=6)
    poses, phases, groups = trial_starts(flat(), cfg, map_seed=1, n_trials=6)
    np.testing.assert_array_equal(groups, [0, 0, 0, 1, 1, 1])
    seeded = start_poses(flat(), short(trials_per_map=2), map_seed=1)
    offset = poses - seeded[groups]
    assert np.abs(offset[:, :2]).max() <= 0.02 + 1e-6
    assert np.degrees(np.abs(offset[:, 2])).max() <= 2.0 + 1e-4
    assert np.abs(offset[:, :2]).max() > 0.0  # jittered
    assert len(set(phases.round(6))) == 6 and (0 <= phases).all() and (phases < 1).all()
    rollouts = walk_terrain(flat(), robot, cfg, map_seed=1)
    np.testing.assert_array_equal(rollouts.group, groups)
    np.testing.assert_allclose(rollouts.phase, phases)


def test_trials_come_in_whole_groups_of_repeats():
    cfg = short(repeats=3, trials_per_map=4, max_trials_per_map=12, simulated_s_per_map=10.0)
    assert trials_needed(np.full(12, 1.0), cfg) == 12  # 10 trials needed -> 12
    assert trials_needed(np.full(12, 5.0), cfg) == 6  # the minimum of 4 -> 6
    odd = short(repeats=3, trials_per_map=4, max_trials_per_map=10, simulated_s_per_map=100.0)
    assert trials_needed(np.full(10, 1.0), odd) == 9  # never past the maximum


def test_a_started_group_of_repeats_is_walked_whole(robot):
    """A budget met in the middle of a group (5 trials of 3 repeats) still walks the group
    to its end: 6 trials, two whole groups."""
    cfg = short(repeats=3, trials_per_map=5, max_trials_per_map=9, simulated_s_per_map=1.0,
                batch_size=2)
    rollouts = walk_terrain(flat(), robot, cfg, map_seed=3)
    assert rollouts.n_trials == 6
    np.testing.assert_array_equal(rollouts.group, [0, 0, 0, 1, 1, 1])


def test_a_sets_share_scales_the_budget_in_whole_groups_and_the_largest_share_wins():
    cfg = RolloutsConfig(trials_per_map=24, simulated_s_per_map=480.0, repeats=3,
                         set_budget={"train60": 0.5, "train12": 0.25})
    half = budget_for(cfg, ["train60", "train12"])  # a map in both: the larger share
    assert (half.trials_per_map, half.simulated_s_per_map, half.set_budget) == (12, 240.0, {})
    assert budget_for(cfg, ["train12"]).trials_per_map == 6
    assert budget_for(cfg, ["val"]) == RolloutsConfig(**{**cfg.__dict__, "set_budget": {}})
    assert budget_for(cfg, ["train12"]).trials_per_map % cfg.repeats == 0
    tiny = RolloutsConfig(trials_per_map=3, repeats=3, set_budget={"val": 0.01})
    assert budget_for(tiny, ["val"]).trials_per_map == 3  # at least one group
