"""The approach probe's walks: R walks toward each sampled pose, each labeled where it gets there.

For a target pose (x, y, heading) of a labeled sample, each walk starts ``approach_m`` behind
it along the heading, from a seeded jitter of the start (``rollouts.jitter_m``,
``jitter_deg``) and a seeded gait phase, commanded as in the rollouts. A walk *reaches* the
target when a recorded sample's base lies within the same-patch tolerance of it
(``dataset.same_patch``); of its samples within the tolerance, the one nearest the target
(base distance) is the walk's sample there, and the walk goes on one label window past it
before it stops. It is labeled by the pipeline's own rule
(:func:`quadtrav.dataset.labels.label_samples`, with the dataset's label settings and
flat-ground calibration) at that sample. The time-out (``max_duration_s``) bounds the
reaching only: a walk that reaches the target in time always gets its whole label window.
A walk that falls, leaves the map or runs out of time before it reaches the target is
counted apart, never labeled.

The robots are stepped K at a time in lockstep, as in the rollouts (:mod:`quadtrav.robot`
is the model and controller; :mod:`quadtrav.rollouts.trials` decides when a walk ends), and
each trajectory is independent of the others in its batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadtrav.dataset.config import LabelConfig, SamePatch
from quadtrav.dataset.labels import label_samples
from quadtrav.heightmap import Heightmap
from quadtrav.robot import RobotBatch, RobotConfig, build_model
from quadtrav.rollouts.config import RolloutsConfig
from quadtrav.rollouts.records import TerrainRollouts
from quadtrav.rollouts.trials import TIMEOUT, base_pose, base_velocity, end_reasons

NOT_REACHED = -1
"""The label of a walk that never reached its target."""
UNLABELED = -2
"""The label of a walk that reached its target at a sample the rule leaves unlabeled."""


@dataclass
class Approaches:
    """Per walk: its target (index into the targets), where it started, and its outcome."""

    target: np.ndarray
    """int32 (W,)."""
    start: np.ndarray
    """(W, 3) x, y, yaw actually walked."""
    phase: np.ndarray
    label: np.ndarray
    """int8 (W,): 1 traversable, 0 not, :data:`NOT_REACHED` or :data:`UNLABELED`."""
    end_reason: np.ndarray
    """int8 (W,): index into :data:`~quadtrav.rollouts.records.END_REASONS`."""
    reach_time: np.ndarray
    """float32 (W,): seconds from the start to the walk's sample nearest the target, NaN
    where not reached."""
    offset: np.ndarray
    """float32 (W,): metres from that sample's base to the target, NaN where not reached."""
    simulated_s: float


def approach_starts(targets: np.ndarray, repeats: int, approach_m: float, jitter_m: float,
                    jitter_deg: float, seed: int | list[int]) -> tuple[np.ndarray, np.ndarray,
                                                                      np.ndarray]:
    """``repeats`` starts per target (x, y, heading): ``approach_m`` behind it along its
    heading, each jittered by up to ``jitter_m`` and ``jitter_deg``, and a gait phase each.
    Returns (W, 3) starts, (W,) phases and (W,) target indices, W = targets x repeats."""
    rng = np.random.default_rng(seed)
    target = np.repeat(np.arange(len(targets)), repeats)
    x, y, yaw = (targets[target, k].astype(np.float64) for k in range(3))
    unit = rng.uniform(size=(len(target), 4))
    jitter = np.array([jitter_m, jitter_m, np.radians(jitter_deg)])
    start = np.column_stack([x - approach_m * np.cos(yaw), y - approach_m * np.sin(yaw), yaw])
    start += (2.0 * unit[:, :3] - 1.0) * jitter
    start[:, 2] = (start[:, 2] + np.pi) % (2.0 * np.pi) - np.pi
    return start, unit[:, 3], target


def near(pose: np.ndarray, target: np.ndarray, tol: SamePatch) -> np.ndarray:
    """Whether each base pose (..., 6) is on the patch of its target (..., 3)."""
    close = base_distance(pose, target) <= tol.xy_m
    turn = np.abs((pose[..., 5] - target[..., 2] + np.pi) % (2.0 * np.pi) - np.pi)
    return close & (turn <= np.radians(tol.yaw_deg))


def base_distance(pose: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Metres from each base pose (..., 6) to its target (..., 3) in the ground plane."""
    return np.hypot(pose[..., 0] - target[..., 0], pose[..., 1] - target[..., 1])


class NearestSample:
    """Per walk, its recorded sample nearest the target among those on the target's patch:
    :meth:`offer` each sample as it is recorded; ``tick`` (-1 until one is on the patch) and
    ``distance`` then hold the nearest so far."""

    def __init__(self, walks: int):
        self.tick = np.full(walks, -1, np.int64)
        self.distance = np.full(walks, np.inf)

    def offer(self, walk: int, tick: int, pose: np.ndarray, target: np.ndarray,
              tol: SamePatch) -> bool:
        """Whether this sample is the nearest on the patch so far (and now kept)."""
        if not near(pose, target, tol):
            return False
        distance = float(base_distance(pose, target))
        if distance >= self.distance[walk]:
            return False
        self.tick[walk], self.distance[walk] = tick, distance
        return True


def walk_approaches(heightmap: Heightmap, robot: RobotConfig, cfg: RolloutsConfig,
                    targets: np.ndarray, starts: np.ndarray, phases: np.ndarray,
                    walk_target: np.ndarray, label: LabelConfig, flat_m: float,
                    tol: SamePatch, max_duration_s: float) -> Approaches:
    """Walk every start toward its target and label each walk where it reaches it."""
    dt = robot.control_dt
    record_every = int(round(1.0 / (cfg.record_hz * dt)))
    window_ticks = int(round(label.window_s / dt)) + record_every
    max_ticks = int(round(max_duration_s / dt))
    n = len(starts)
    k = max(1, min(cfg.batch_size, n))
    batch = RobotBatch(robot, [build_model(robot, heightmap.heights, heightmap.resolution)] * k)
    command = np.tile([cfg.speed_mps, cfg.yaw_rate], (k, 1))
    slot_walk, slot_tick = np.full(k, -1), np.zeros(k, np.int64)
    deadline = np.full(k, max_ticks, np.int64)
    rows: list[list[np.ndarray]] = [[] for _ in range(n)]
    reason = np.full(n, -1, np.int64)
    end_time = np.zeros(n)
    nearest = NearestSample(n)
    pending = iter(range(n))

    def fill(slots: np.ndarray) -> None:
        mask = np.zeros(k, bool)
        poses, phase = np.zeros((k, 3)), np.zeros(k)
        for slot in slots:
            walk = next(pending, -1)
            slot_walk[slot], slot_tick[slot], deadline[slot] = walk, 0, max_ticks
            if walk >= 0:
                poses[slot], phase[slot], mask[slot] = starts[walk], phases[walk], True
        if mask.any():
            batch.place(poses, mask, phase)

    fill(np.arange(k))
    while (slot_walk >= 0).any():
        active = slot_walk >= 0
        state = batch.step(command[:, 0], command[:, 1], active=active)
        pose, velocity = base_pose(state), base_velocity(state)
        ends = end_reasons(pose, velocity, state.body_contact, heightmap, cfg)
        ends[(ends < 0) & (slot_tick >= deadline)] = TIMEOUT
        recording = np.flatnonzero(active & (slot_tick % record_every == 0))
        for slot in recording:
            walk = slot_walk[slot]
            rows[walk].append(np.concatenate([[slot_tick[slot] * dt], pose[slot],
                                              velocity[slot], command[slot]]))
            if nearest.offer(walk, slot_tick[slot], pose[slot], targets[walk_target[walk]],
                             tol):  # one label window past the nearest sample so far
                deadline[slot] = slot_tick[slot] + window_ticks
        finished = np.flatnonzero(active & (ends >= 0))
        for slot in finished:
            walk = slot_walk[slot]
            reason[walk], end_time[walk] = ends[slot], slot_tick[slot] * dt
        slot_tick += 1
        if len(finished):
            fill(finished)

    counts = [len(r) for r in rows]
    table = np.concatenate([np.asarray(r) for r in rows if r]) if sum(counts) else \
        np.zeros((0, 13))
    walked = TerrainRollouts(
        trial=np.repeat(np.arange(n), counts), t=table[:, 0], pose=table[:, 1:7],
        velocity=table[:, 7:11], command=table[:, 11:13], start=starts, phase=phases,
        group=walk_target, end_reason=reason, end_time=end_time)
    reached = nearest.tick >= 0
    return Approaches(target=walk_target.astype(np.int32), start=starts, phase=phases,
                      label=labels_at_targets(walked, nearest.tick, label, flat_m,
                                              cfg.record_hz, dt),
                      end_reason=reason.astype(np.int8),
                      reach_time=np.where(reached, nearest.tick * dt, np.nan
                                          ).astype(np.float32),
                      offset=np.where(reached, nearest.distance, np.nan).astype(np.float32),
                      simulated_s=float(end_time.sum()))


def labels_at_targets(walked: TerrainRollouts, reach_tick: np.ndarray, label: LabelConfig,
                      flat_m: float, record_hz: float, dt: float) -> np.ndarray:
    """Each walk's label at its sample at ``reach_tick`` (its nearest to the target; -1: it
    never reached it): the rule's own label of that sample, :data:`NOT_REACHED` or
    :data:`UNLABELED`."""
    labels = label_samples(walked, label, flat_m, record_hz)
    by_row = np.full(walked.n_samples, UNLABELED, np.int8)
    by_row[labels.rows] = labels.label
    out = np.full(walked.n_trials, NOT_REACHED, np.int8)
    for walk in np.flatnonzero(reach_tick >= 0):
        part = walked.samples_of(walk)
        times = walked.t[part]
        row = part.start + int(np.argmin(np.abs(times - reach_tick[walk] * dt)))
        out[walk] = by_row[row]
    return out
