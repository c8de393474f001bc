"""Walk one terrain: N seeded trials at a constant command, stepped K at a time in lockstep.

The robot model and its controller live in :mod:`quadtrav.robot`; this module is the trial
logic around them (where trials start, when they end, what is recorded), in the way
dm_control keeps tasks apart from models. A slot whose trial ends takes the next pending
trial at once, so all K robots stay busy until the last trials run out.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from quadtrav.heightmap import Heightmap
from quadtrav.robot import RobotBatch, RobotConfig, RobotState, build_model
from quadtrav.rollouts.config import RolloutsConfig
from quadtrav.rollouts.records import END_REASONS, TerrainRollouts

TIMEOUT, LEFT_MAP, FELL, UNSTABLE = (END_REASONS.index(r) for r in END_REASONS)
Progress = Callable[[float], None]


def start_poses(heightmap: Heightmap, cfg: RolloutsConfig, map_seed: int) -> np.ndarray:
    """(N, 3) seeded random starts (x, y, yaw), at least ``start_margin_m`` from the edge.

    Trial i's start depends only on the seeds and i, so more trials add starts and keep the
    earlier ones."""
    rng = np.random.default_rng([cfg.seed, map_seed])
    width, depth = heightmap.extent
    m = cfg.start_margin_m
    if width <= 2 * m or depth <= 2 * m:
        raise ValueError(f"map {width:g} x {depth:g} m is too small for start margin {m} m")
    unit = rng.uniform(size=(cfg.trials_per_map, 3))
    low, high = np.array([m, m, -np.pi]), np.array([width - m, depth - m, np.pi])
    return low + unit * (high - low)


def trial_starts(heightmap: Heightmap, cfg: RolloutsConfig, map_seed: int,
                 n_trials: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where and how each of the first ``n_trials`` trials starts: (n, 3) poses (x, y, yaw),
    (n,) initial gait phases and (n,) start indices.

    Trial i walks start ``i // repeats`` of :func:`start_poses`, offset by a seeded jitter
    of at most ``jitter_m`` in x and y and ``jitter_deg`` in heading, from a seeded gait
    phase; each depends only on the seeds and i."""
    groups = np.arange(n_trials) // cfg.repeats
    n_starts = int(groups[-1]) + 1 if n_trials else 0
    starts = start_poses(heightmap, replace(cfg, trials_per_map=n_starts), map_seed)
    jitter = np.array([cfg.jitter_m, cfg.jitter_m, np.radians(cfg.jitter_deg)])
    poses, phases = np.empty((n_trials, 3)), np.empty(n_trials)
    for i in range(n_trials):
        unit = np.random.default_rng([cfg.seed, map_seed, 1, i]).uniform(size=4)
        poses[i] = starts[groups[i]] + (2.0 * unit[:3] - 1.0) * jitter
        phases[i] = unit[3]
    poses[:, 2] = (poses[:, 2] + np.pi) % (2.0 * np.pi) - np.pi
    # at the precision they are stored in, so a trial re-simulated from its file retraces it
    return poses.astype(np.float32).astype(float), phases.astype(np.float32).astype(float), groups


def base_pose(state: RobotState) -> np.ndarray:
    """(K, 6): x, y, z, roll, pitch, yaw (ZYX Euler angles of the base)."""
    w, x, y, z = np.moveaxis(state.base_quat, -1, 0)
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.column_stack([state.base_pos, roll, pitch, yaw])


def base_velocity(state: RobotState) -> np.ndarray:
    """(K, 4): world-frame linear velocity and world yaw rate."""
    w, x, y, z = np.moveaxis(state.base_quat, -1, 0)
    up_row = np.column_stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])
    yaw_rate = np.einsum("ki,ki->k", up_row, state.base_angvel)
    return np.column_stack([state.base_linvel, yaw_rate])


def end_reasons(pose: np.ndarray, velocity: np.ndarray, body_contact: np.ndarray,
                heightmap: Heightmap, cfg: RolloutsConfig) -> np.ndarray:
    """(K,) the reason each robot's trial must end now, or -1 to go on.

    A robot falls when its body touches the terrain (``body_contact``, from the simulator's
    contacts) or tilts beyond ``end.max_tilt_deg``; how high the base is above the ground
    under it does not matter, so a bar the belly clears is no fall."""
    end = cfg.end
    reason = np.full(len(pose), -1)
    width, depth = heightmap.extent
    x, y = pose[:, 0], pose[:, 1]
    outside = ((x < end.edge_margin_m) | (x > width - end.edge_margin_m)
               | (y < end.edge_margin_m) | (y > depth - end.edge_margin_m))
    tilt = np.degrees(np.abs(pose[:, 3:5])).max(axis=1)
    fell = np.asarray(body_contact, bool) | (tilt > end.max_tilt_deg)
    unstable = ~np.isfinite(pose).all(axis=1) | ~np.isfinite(velocity).all(axis=1)
    unstable |= np.linalg.norm(np.nan_to_num(velocity[:, :3], nan=np.inf), axis=1) > \
        end.max_speed_mps
    reason[outside] = LEFT_MAP
    reason[fell] = FELL
    reason[unstable] = UNSTABLE
    return reason


def trials_needed(durations: np.ndarray, cfg: RolloutsConfig) -> int:
    """How many trials, taken in index order, a map keeps: at least ``trials_per_map``, then
    until their simulated time reaches ``simulated_s_per_map``, at most ``max_trials_per_map``.
    A pure function of the trials' own durations, so it does not depend on the batch."""
    reached = np.flatnonzero(np.cumsum(durations) >= cfg.simulated_s_per_map)
    needed = int(reached[0]) + 1 if len(reached) else len(durations)
    needed = min(max(needed, cfg.trials_per_map), cfg.max_trials_per_map)
    # whole groups of repeats only: rounded up, unless that passes the maximum
    whole = -(-needed // cfg.repeats) * cfg.repeats
    return whole if whole <= cfg.max_trials_per_map else needed // cfg.repeats * cfg.repeats


def walk_terrain(heightmap: Heightmap, robot: RobotConfig, cfg: RolloutsConfig,
                 map_seed: int, progress: Progress | None = None) -> TerrainRollouts:
    """Run the trials of one terrain and return their records.

    Trials start in index order, each from its seeded start, until the map has at least
    ``trials_per_map`` trials and ``simulated_s_per_map`` seconds of them (hard maps, where
    trials end in a fall within seconds, get more trials, so every map contributes about the
    same simulated time). Trials started beyond that point are discarded, which keeps the
    result independent of how many robots are stepped at once.
    """
    dt = robot.control_dt
    record_every = int(round(1.0 / (cfg.record_hz * dt)))
    if record_every < 1 or abs(record_every * dt * cfg.record_hz - 1.0) > 1e-6:
        raise ValueError(f"record rate {cfg.record_hz} Hz is not a divisor of the control rate "
                         f"{1 / dt:g} Hz")
    max_ticks = int(round(cfg.duration_s / dt))
    if cfg.repeats < 1 or cfg.max_trials_per_map < cfg.repeats:
        raise ValueError(f"rollouts.repeats must be between 1 and max_trials_per_map "
                         f"({cfg.max_trials_per_map}), got {cfg.repeats}")
    starts, phases, groups = trial_starts(heightmap, cfg, map_seed, cfg.max_trials_per_map)
    k = min(cfg.batch_size, cfg.max_trials_per_map)
    model = build_model(robot, heightmap.heights, heightmap.resolution)
    batch = RobotBatch(robot, [model] * k)
    command = np.tile([cfg.speed_mps, cfg.yaw_rate], (k, 1))

    slot_trial = np.full(k, -1)
    slot_tick = np.zeros(k, dtype=np.int64)
    rows: list[list[np.ndarray]] = []
    end_reason: list[int] = []
    end_time: list[float] = []
    qp_counts: list[tuple[int, int]] = []  # per trial: the stance QPs solved, and failed

    def wanted() -> bool:
        """Whether to start the next trial: the minimum is not met, or the simulated time of
        the finished trials plus an estimate for the running ones falls short of the budget."""
        started = len(rows)
        if started >= cfg.max_trials_per_map:
            return False
        if started < cfg.trials_per_map or started % cfg.repeats:
            return True  # the minimum, or the rest of a started group of repeats
        done = [t for t in end_time if t >= 0]
        typical = float(np.mean(done)) if done else cfg.duration_s
        running = int((slot_trial >= 0).sum())
        return sum(done) + running * typical < cfg.simulated_s_per_map

    def settled() -> int | None:
        """The number of trials kept, once the finished trials in index order already
        decide it (trials beyond it need not run on), else None."""
        running = [i for i, t in enumerate(end_time) if t < 0]
        prefix = running[0] if running else len(end_time)
        if not running or prefix < cfg.trials_per_map:
            return None
        needed = trials_needed(np.array(end_time[:prefix]), cfg)
        reached = sum(end_time[:needed]) >= cfg.simulated_s_per_map
        return needed if needed <= prefix and (reached or needed == cfg.max_trials_per_map) \
            else None

    def fill(slots: np.ndarray) -> None:
        mask = np.zeros(k, bool)
        poses, phase = np.zeros((k, 3)), np.zeros(k)
        for slot in slots:
            slot_trial[slot] = -1
            if wanted():
                trial = len(rows)
                rows.append([])
                end_reason.append(-1)
                end_time.append(-1.0)
                qp_counts.append((0, 0))
                slot_trial[slot], slot_tick[slot] = trial, 0
                poses[slot], phase[slot] = starts[trial], phases[trial]
                mask[slot] = True
        if mask.any():
            batch.place(poses, mask, phase)

    fill(np.arange(k))
    while True:
        if not (slot_trial >= 0).any():
            enough = len(rows) >= cfg.trials_per_map and sum(end_time) >= cfg.simulated_s_per_map
            if enough or len(rows) >= cfg.max_trials_per_map:
                break
            fill(np.arange(k))  # the estimate stopped too early: start more
            continue
        active = slot_trial >= 0
        state = batch.step(command[:, 0], command[:, 1], active=active)
        pose, velocity = base_pose(state), base_velocity(state)
        reason = end_reasons(pose, velocity, state.body_contact, heightmap, cfg)
        reason[(reason < 0) & (slot_tick >= max_ticks)] = TIMEOUT
        for slot in np.flatnonzero(active & (slot_tick % record_every == 0)):
            rows[slot_trial[slot]].append(np.concatenate([
                [slot_tick[slot] * dt], pose[slot], velocity[slot], command[slot]]))
        finished = np.flatnonzero(active & (reason >= 0))
        for slot in finished:
            trial = slot_trial[slot]
            end_reason[trial] = int(reason[slot])
            end_time[trial] = float(slot_tick[slot] * dt)
            qp_counts[trial] = (int(batch.controller.mpc_solves[slot]),
                                int(batch.controller.mpc_failures[slot]))
            if progress is not None:
                progress(end_time[trial])
        slot_tick += 1
        if len(finished):
            if settled() is not None:
                break  # the trials still running would all be discarded
            fill(finished)

    n_trials = settled() or trials_needed(np.array(end_time), cfg)
    rows = rows[:n_trials]
    counts = [len(r) for r in rows]
    table = np.concatenate([np.asarray(r) for r in rows if r]) if sum(counts) else \
        np.zeros((0, 13))
    durations = np.array(end_time[:n_trials])
    solves, failures = np.array(qp_counts[:n_trials], dtype=np.int64).reshape(-1, 2).sum(axis=0)
    return TerrainRollouts(
        trial=np.repeat(np.arange(n_trials), counts), t=table[:, 0], pose=table[:, 1:7],
        velocity=table[:, 7:11], command=table[:, 11:13], start=starts[:n_trials],
        phase=phases[:n_trials], group=groups[:n_trials],
        end_reason=np.array(end_reason[:n_trials]), end_time=durations,
        meta={"map": heightmap.name, "trials": n_trials, "samples": int(sum(counts)),
              "simulated_s": round(float(durations.sum()), 3),
              "mpc_solves": int(solves), "mpc_failures": int(failures)},
    )
