"""The quadruped's capability envelope: how far the blind trot controller gets in 10 s on
single terrain features of increasing difficulty.

    python benchmarks/robot_envelope.py [override ...] [--seeds 10] [--out DIR]

Every run commands the rollout stage's forward speed (0.45 m/s, no turning) for 10 s from a
start 1.5 m before the feature, in a 5 m wide corridor of heightmap terrain (0.05 m
resolution). The features, one sweep each:

- **step**: a single step up onto a platform that fills the rest of the corridor
  (0.05-0.30 m);
- **slope**: an uphill slope that starts at the feature line and goes on to the end of the
  map (5-35 deg);
- **rough**: rough ground from the feature line on, uniform random heights within
  +-amplitude on a 0.15 m lattice, bilinearly interpolated, as in the terrain stage's
  ``rough`` family (0.02-0.20 m; the noise is drawn anew for each seed);
- **obstacle**: a 0.4 m deep box across the whole corridor (0.05-0.50 m high).

Each seed jitters the start (x by up to +-0.15 m, y by +-0.25 m, yaw by +-0.1 rad). Per run it
records the distance covered along the initial heading, whether the base passed the
feature (crossed a line beyond it: 0.5 m past the step edge or the box, 2 m into the slope
or the rough ground) and whether the robot fell, by the rollout stage's own end criteria
(``quadtrav.rollouts.trials.end_reasons``: the body touches the terrain or tilts too far). A
run stops at a fall; the distance is then the distance at the fall.

Flat ground gives the reference: distance in 10 s and the mean forward speed over the last
5 s as a fraction of the command. Yaw-rate tracking: 10 s at 0.5 rad/s (standing and at
0.45 m/s) and -0.5 rad/s (at 0.45 m/s), mean yaw rate over the last 8 s against the command.
Endurance (``--endurance-minutes``, default 100): 20 robots walk circles of 3 m radius at the
commanded speed on a flat 12 m heightmap until they have walked that many robot-minutes
between them; it reports the falls and the largest roll and pitch.

The robot and rollout parameters are composed from ``conf/`` like the pipeline's. All runs
of one terrain type are stepped together in one :class:`quadtrav.robot.RobotBatch`. Writes
``envelope.json`` (every number) and ``envelope.png`` (distance vs feature size, four panels)
to ``--out`` and prints a summary table and the wall time (about 2 minutes on two cores, plus
the endurance run: 4 minutes; 21 minutes in all when the cores were shared with another job).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf
from scipy import ndimage

from quadtrav.atomic import write_json
from quadtrav.config import compose, section
from quadtrav.figures import plt, save_png
from quadtrav.heightmap import Heightmap
from quadtrav.robot import RobotBatch, RobotConfig, build_model
from quadtrav.rollouts.config import RolloutsConfig
from quadtrav.rollouts.trials import (
    END_REASONS,
    FELL,
    UNSTABLE,
    base_pose,
    base_velocity,
    end_reasons,
)

ROOT = Path(__file__).resolve().parents[1]
RES = 0.05  # m, heightmap resolution
LENGTH, WIDTH = 12.0, 5.0  # m, corridor of the feature sweeps
START_X = 1.5  # m, nominal start
FEATURE_X = 3.0  # m, where every feature begins
DURATION = 10.0  # s
JITTER = np.array([0.15, 0.25, 0.1])  # max |dx| (m), |dy| (m), |dyaw| (rad) of a start
BOX_DEPTH = 0.4  # m, obstacle extent along the path
ROUGH_CELL = 0.15  # m, lattice of the rough-ground noise
ROUGH_RAMP = 0.5  # m, the roughness amplitude grows from 0 over this distance
YAW_RATE = 0.5  # rad/s, yaw-tracking command
YAW_SETTLE = 2.0  # s, excluded from the yaw-rate mean (and from the endurance attitude)
ENDURANCE_RADIUS = 3.0  # m, of the circles walked for the no-fall check on flat ground


@dataclass(frozen=True)
class Sweep:
    kind: str
    title: str
    label: str  # x-axis label with unit
    unit: str
    values: tuple[float, ...]
    pass_x: float  # base x beyond which the feature counts as passed


SWEEPS = (
    Sweep("step", "Single step up onto a platform", "step height (m)", "m",
          (0.05, 0.10, 0.15, 0.20, 0.25, 0.30), FEATURE_X + 0.5),
    Sweep("slope", "Uphill slope", "slope angle (deg)", "deg",
          (5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0), FEATURE_X + 2.0),
    Sweep("rough", "Rough ground (uniform noise)", "roughness amplitude, heights within ±A (m)",
          "m", (0.02, 0.05, 0.08, 0.11, 0.14, 0.17, 0.20), FEATURE_X + 2.0),
    Sweep("obstacle", f"Box across the path ({BOX_DEPTH:g} m deep)", "box height (m)", "m",
          (0.05, 0.10, 0.15, 0.20, 0.25, 0.30, 0.40, 0.50), FEATURE_X + BOX_DEPTH + 0.5),
)


def grid(length: float, width: float) -> tuple[np.ndarray, np.ndarray]:
    nx, ny = int(round(length / RES)) + 1, int(round(width / RES)) + 1
    return np.arange(nx) * RES, np.arange(ny) * RES


def terrain(kind: str, value: float, seed: int, width: float = WIDTH) -> Heightmap:
    """The corridor with one feature of size ``value`` beginning at ``FEATURE_X``."""
    xs, ys = grid(LENGTH, width)
    h = np.zeros((len(ys), len(xs)))
    ahead = np.clip(xs - FEATURE_X, 0.0, None)
    if kind == "step":
        h[:, xs >= FEATURE_X] = value
    elif kind == "slope":
        h[:] = np.tan(np.radians(value)) * ahead
    elif kind == "rough":
        step = ROUGH_CELL / RES
        rng = np.random.default_rng([7, seed])
        coarse = rng.uniform(-1.0, 1.0, (int(np.ceil(len(ys) / step)) + 2,
                                         int(np.ceil(len(xs) / step)) + 2))
        rows, cols = np.mgrid[0:len(ys), 0:len(xs)] / step
        noise = ndimage.map_coordinates(coarse, [rows, cols], order=1, mode="nearest")
        h[:] = value * noise * np.clip(ahead / ROUGH_RAMP, 0.0, 1.0)
    elif kind == "obstacle":
        h[:, (xs >= FEATURE_X) & (xs < FEATURE_X + BOX_DEPTH)] = value
    elif kind != "flat":
        raise ValueError(f"unknown terrain kind {kind!r}")
    return Heightmap(h, RES, {"name": f"{kind}_{value:g}_{seed}"})


def jittered_start(x: float, y: float, seed: int) -> np.ndarray:
    return np.array([x, y, 0.0]) + np.random.default_rng(seed).uniform(-1.0, 1.0, 3) * JITTER


def simulate(robot: RobotConfig, rollouts: RolloutsConfig, maps: list[Heightmap],
             map_of: np.ndarray, starts: np.ndarray, v_cmd: np.ndarray, w_cmd: np.ndarray,
             duration: float = DURATION) -> dict[str, np.ndarray]:
    """Run K robots (robot i on ``maps[map_of[i]]``) for ``duration``; a robot stops when
    its trial would end in the rollout stage. Returns per-tick poses and end data."""
    models = [build_model(robot, m.heights, m.resolution) for m in maps]
    batch = RobotBatch(robot, [models[j] for j in map_of])
    batch.place(starts)
    k, ticks = len(starts), int(round(duration / robot.control_dt))
    running = np.ones(k, bool)
    end_tick = np.full(k, ticks)
    end_reason = np.full(k, -1)
    poses = np.zeros((ticks + 1, k, 6))
    forward_speed = np.zeros((ticks, k))
    for t in range(ticks + 1):
        state = batch.state() if t == ticks else batch.step(v_cmd, w_cmd, active=running)
        pose, velocity = base_pose(state), base_velocity(state)
        poses[t] = np.where(running[:, None], pose, poses[t - 1])
        if t < ticks:
            heading = np.column_stack([np.cos(pose[:, 5]), np.sin(pose[:, 5])])
            forward_speed[t] = np.einsum("ki,ki->k", heading, state.base_linvel[:, :2])
        reason = np.full(k, -1)
        for j in np.unique(map_of):
            rows = map_of == j
            reason[rows] = end_reasons(pose[rows], velocity[rows], state.body_contact[rows],
                                       maps[j], rollouts)
        stop = running & (reason >= 0)
        end_tick[stop], end_reason[stop] = t, reason[stop]
        running &= ~stop
    return {"poses": poses, "end_tick": end_tick, "end_reason": end_reason,
            "forward_speed": forward_speed}


def run_sweep(sweep: Sweep, robot: RobotConfig, rollouts: RolloutsConfig,
              seeds: int) -> list[dict]:
    """All values x seeds of one feature, in one batch."""
    maps, map_of, starts, cases = [], [], [], []
    for value in sweep.values:
        for seed in range(seeds):
            # only the rough ground differs between seeds; the others share one map per value
            if sweep.kind == "rough" or seed == 0:
                maps.append(terrain(sweep.kind, value, seed))
            map_of.append(len(maps) - 1)
            starts.append(jittered_start(START_X, WIDTH / 2, seed))
            cases.append((value, seed))
    starts = np.array(starts)
    k = len(starts)
    out = simulate(robot, rollouts, maps, np.array(map_of), starts,
                   np.full(k, rollouts.speed_mps), np.zeros(k))
    results = []
    for i, (value, seed) in enumerate(cases):
        results.append(run_record(out, i, starts[i], robot, value=value, seed=seed,
                                  pass_x=sweep.pass_x))
    return results


def run_record(out: dict, i: int, start: np.ndarray, robot: RobotConfig,
               pass_x: float | None = None, **extra) -> dict:
    """The numbers of run ``i`` of :func:`simulate`'s output, plus ``extra`` keys."""
    poses = out["poses"][:, i]
    end = int(out["end_tick"][i])
    reason = int(out["end_reason"][i])
    heading = np.array([np.cos(start[2]), np.sin(start[2])])
    final = poses[end]
    record = {
        **extra,
        "start": [round(float(v), 4) for v in start],
        "distance_m": round(float((final[:2] - poses[0, :2]) @ heading), 4),
        "fell": reason in (FELL, UNSTABLE),
        "end": END_REASONS[reason] if reason >= 0 else "completed",
        "end_time_s": round(end * robot.control_dt, 3),
        "max_roll_deg": round(float(np.degrees(np.abs(poses[: end + 1, 3]).max())), 2),
        "max_pitch_deg": round(float(np.degrees(np.abs(poses[: end + 1, 4]).max())), 2),
    }
    if pass_x is not None:
        record["passed"] = bool(poses[: end + 1, 0].max() >= pass_x)
    return record


def run_reference(robot: RobotConfig, rollouts: RolloutsConfig, seeds: int) -> dict:
    """Flat-ground walking and yaw-rate tracking, in one batch on one flat map."""
    flat = terrain("flat", 0.0, 0, width=8.0)
    speed = rollouts.speed_mps
    yaw_cases = [(0.0, YAW_RATE), (speed, YAW_RATE), (speed, -YAW_RATE)]
    starts, v_cmd, w_cmd, what = [], [], [], []
    for seed in range(seeds):
        starts.append(jittered_start(START_X, 4.0, seed))
        v_cmd.append(speed)
        w_cmd.append(0.0)
        what.append(("flat", seed))
        for c, (v, w) in enumerate(yaw_cases):
            starts.append(jittered_start(4.5 + 2.5 * c, 4.0, seed))
            v_cmd.append(v)
            w_cmd.append(w)
            what.append(("yaw", seed))
    starts = np.array(starts)
    v_cmd, w_cmd = np.array(v_cmd), np.array(w_cmd)
    out = simulate(robot, rollouts, [flat], np.zeros(len(starts), int), starts, v_cmd, w_cmd)
    dt = robot.control_dt
    half, settle = int(round(DURATION / 2 / dt)), int(round(YAW_SETTLE / dt))
    yaw = np.unwrap(out["poses"][:, :, 5], axis=0)
    walks, turns = [], []
    for i, (kind, seed) in enumerate(what):
        rec = run_record(out, i, starts[i], robot, seed=seed,
                         v_cmd=float(v_cmd[i]), w_cmd=float(w_cmd[i]))
        if kind == "flat":
            fwd = float(out["forward_speed"][half:, i].mean())
            rec["speed_last_5s_mps"] = round(fwd, 4)
            rec["speed_fraction"] = round(fwd / v_cmd[i], 4)
            walks.append(rec)
        else:
            rate = float((yaw[-1, i] - yaw[settle, i]) / (DURATION - YAW_SETTLE))
            rec["yaw_rate_radps"] = round(rate, 4)
            rec["yaw_rate_fraction"] = round(rate / w_cmd[i], 4)
            turns.append(rec)
    return {
        "flat": {"runs": walks,
                 "distance_m": round(float(np.mean([r["distance_m"] for r in walks])), 4),
                 "speed_fraction": round(float(np.mean([r["speed_fraction"] for r in walks])), 4),
                 "fell": sum(r["fell"] for r in walks)},
        "yaw": {"runs": turns,
                "yaw_rate_fraction": round(float(np.mean([r["yaw_rate_fraction"]
                                                          for r in turns])), 4),
                "fell": sum(r["fell"] for r in turns)},
    }


def run_endurance(robot: RobotConfig, rollouts: RolloutsConfig, robots: int,
                  minutes: float) -> dict:
    """``robots`` robots walk circles of radius ``ENDURANCE_RADIUS`` on flat ground at the
    commanded speed until they have ``minutes`` robot-minutes between them: falls, and the
    largest roll and pitch after the first ``YAW_SETTLE`` seconds."""
    flat = terrain("flat", 0.0, 0, width=LENGTH)
    seconds = 60.0 * minutes / robots
    centre = np.array([LENGTH / 2, LENGTH / 2 - ENDURANCE_RADIUS, 0.0])
    starts = np.array([jittered_start(*centre[:2], seed) for seed in range(robots)])
    speed = rollouts.speed_mps
    out = simulate(robot, rollouts, [flat], np.zeros(robots, int), starts,
                   np.full(robots, speed), np.full(robots, speed / ENDURANCE_RADIUS), seconds)
    settle = int(round(YAW_SETTLE / robot.control_dt))
    attitude = np.degrees(np.abs(out["poses"][settle:, :, 3:5]))
    fell = [int(r) in (FELL, UNSTABLE) for r in out["end_reason"]]
    left = [int(r) == END_REASONS.index("left_map") for r in out["end_reason"]]
    walked = float(out["end_tick"].sum()) * robot.control_dt  # until each ended, or the end
    return {"robots": robots, "seconds_each": round(seconds, 1),
            "robot_minutes": round(walked / 60.0, 1), "radius_m": ENDURANCE_RADIUS,
            "fell": int(sum(fell)), "left_map": int(sum(left)),
            "max_roll_deg": round(float(attitude[..., 0].max()), 2),
            "max_pitch_deg": round(float(attitude[..., 1].max()), 2)}


def summarise(sweep: Sweep, runs: list[dict], seeds: int) -> list[dict]:
    rows = []
    for value in sweep.values:
        mine = [r for r in runs if r["value"] == value]
        rows.append({"value": value, "passed": sum(r["passed"] for r in mine),
                     "fell": sum(r["fell"] for r in mine), "seeds": seeds,
                     "distance_m": [r["distance_m"] for r in mine]})
    return rows


def figure(report: dict, path: Path) -> None:
    fig, axes = plt.subplots(2, 2, figsize=(12, 8.5), constrained_layout=True)
    flat_d = report["flat"]["distance_m"]
    seeds = report["config"]["seeds"]
    for ax, sweep in zip(axes.ravel(), SWEEPS, strict=True):
        runs = report["sweeps"][sweep.kind]["runs"]
        values = np.array(sweep.values)
        spacing = np.min(np.diff(values))
        offset = {s: (s - (seeds - 1) / 2) * 0.18 * spacing / max(seeds - 1, 1)
                  for s in range(seeds)}
        for fell, passed, style in [
            (False, True, dict(marker="o", color="tab:blue", label="passed")),
            (False, False, dict(marker="o", mfc="none", color="tab:blue", label="not passed")),
            (True, None, dict(marker="X", color="tab:red", ms=9, label="fell")),
        ]:
            sel = [r for r in runs if r["fell"] == fell and (passed is None or
                                                             r["passed"] == passed)]
            ax.plot([r["value"] + offset[r["seed"]] for r in sel],
                    [r["distance_m"] for r in sel], ls="none", ms=style.pop("ms", 7), **style)
        ax.axhline(flat_d, color="0.4", ls="--", lw=1.2, label=f"flat ground ({flat_d:.2f} m)")
        ax.axhline(sweep.pass_x - START_X, color="tab:green", ls=":", lw=1.2,
                   label=f"pass line ({sweep.pass_x - START_X:.1f} m, nominal)")
        ax.axhline(FEATURE_X - START_X, color="0.7", ls="-", lw=0.8,
                   label=f"feature start ({FEATURE_X - START_X:.1f} m)")
        top = max(flat_d, max(r["distance_m"] for r in runs)) * 1.12 + 0.55
        for row in report["sweeps"][sweep.kind]["summary"]:
            ax.text(row["value"], top - 0.05, f"{row['passed']}/{seeds}", ha="center",
                    va="top", fontsize=9, color="tab:green")
            if row["fell"]:
                ax.text(row["value"], top - 0.33, f"{row['fell']} fell", ha="center",
                        va="top", fontsize=8, color="tab:red")
        ax.set_ylim(min(-0.2, min(r["distance_m"] for r in runs) - 0.2), top)
        ax.set_xticks(values)
        ax.set_xticklabels([f"{v:g}" for v in values])
        ax.set_xlabel(sweep.label)
        ax.set_ylabel(f"distance along heading in {DURATION:g} s (m)")
        ax.set_title(f"{sweep.title}\n(green: runs that passed, of {seeds}; red: runs that "
                     "fell, before or after passing)", fontsize=10)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="lower left", fontsize=8)
    cfg = report["config"]
    fig.suptitle(f"Capability envelope: {cfg['speed_mps']} m/s commanded for {DURATION:g} s, "
                 f"{seeds} seeds (start jitter); flat-ground speed "
                 f"{report['flat']['speed_fraction']:.0%} of command, yaw-rate tracking "
                 f"{report['yaw']['yaw_rate_fraction']:.0%}", fontsize=12)
    save_png(fig, path)


def print_table(report: dict) -> None:
    flat, yaw = report["flat"], report["yaw"]
    print(f"flat ground: {flat['distance_m']:.2f} m in {DURATION:g} s, speed over the last 5 s "
          f"{flat['speed_fraction']:.1%} of {report['config']['speed_mps']} m/s, "
          f"{flat['fell']} fell")
    for r in yaw["runs"]:
        print(f"yaw rate: v={r['v_cmd']:.2f} m/s, w={r['w_cmd']:+.2f} rad/s -> "
              f"{r['yaw_rate_radps']:+.3f} rad/s ({r['yaw_rate_fraction']:.1%}), seed {r['seed']}")
    print(f"yaw-rate tracking, mean: {yaw['yaw_rate_fraction']:.1%} of command")
    print(f"flat ground, largest roll {max(r['max_roll_deg'] for r in flat['runs']):.1f} deg, "
          f"pitch {max(r['max_pitch_deg'] for r in flat['runs']):.1f} deg (whole runs)")
    if "endurance" in report:
        e = report["endurance"]
        print(f"endurance: {e['robot_minutes']:g} robot-minutes on flat ground ({e['robots']} "
              f"robots, circles of {e['radius_m']:g} m; minutes actually walked): {e['fell']} "
              f"fell, {e['left_map']} left the map, largest roll "
              f"{e['max_roll_deg']:.1f} deg, pitch {e['max_pitch_deg']:.1f} deg")
    print()
    print("distance (m) per seed: '+' passed, '-' not passed, 'F' fell")
    print(f"{'feature':9s} {'size':>9s}  {'distances':28s} {'passed':>6s} {'fell':>5s}")
    for sweep in SWEEPS:
        part = report["sweeps"][sweep.kind]
        for row in part["summary"]:
            mine = [r for r in part["runs"] if r["value"] == row["value"]]
            cells = " ".join(f"{r['distance_m']:5.2f}{'F' if r['fell'] else ''}"
                             f"{'+' if r['passed'] else '-'}".ljust(7) for r in mine)
            print(f"{sweep.kind:9s} {row['value']:>5g} {sweep.unit:3s}  {cells:28s} "
                  f"{row['passed']:>3d}/{row['seeds']:<2d} {row['fell']:>2d}/{row['seeds']}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=10, help="start jitters per case")
    parser.add_argument("--endurance-minutes", type=float, default=100.0,
                        help="robot-minutes walked on flat ground for the no-fall check "
                             "(0 skips it)")
    parser.add_argument("overrides", nargs="*",
                        help="Hydra overrides of conf/, e.g. robot.gait.swing_height=0.24")
    parser.add_argument("--out", type=Path, default=None,
                        help="where envelope.{json,png} go (default reports/robot, or "
                             "build/envelope with overrides, so the committed one stays)")
    args = parser.parse_args()
    if args.seeds < 1:
        parser.error("--seeds must be at least 1")
    if args.out is None:
        args.out = ROOT / ("build/envelope" if args.overrides else "reports/robot")

    wall_start = time.perf_counter()
    composed = compose(args.overrides)
    robot = RobotConfig.from_dict(OmegaConf.to_container(composed.robot, resolve=True))
    rollouts = section(composed, "rollouts", RolloutsConfig)

    timings = {}
    start = time.perf_counter()
    report = run_reference(robot, rollouts, args.seeds)
    timings["flat_and_yaw"] = round(time.perf_counter() - start, 2)
    if args.endurance_minutes > 0:
        start = time.perf_counter()
        report["endurance"] = run_endurance(robot, rollouts, 20, args.endurance_minutes)
        timings["endurance"] = round(time.perf_counter() - start, 2)
        print(f"  endurance: {args.endurance_minutes:g} robot-minutes in "
              f"{timings['endurance']:.1f} s", flush=True)
    report["sweeps"] = {}
    for sweep in SWEEPS:
        start = time.perf_counter()
        runs = run_sweep(sweep, robot, rollouts, args.seeds)
        report["sweeps"][sweep.kind] = {
            "title": sweep.title, "unit": sweep.unit, "values": list(sweep.values),
            "pass_x_m": sweep.pass_x, "runs": runs,
            "summary": summarise(sweep, runs, args.seeds)}
        timings[sweep.kind] = round(time.perf_counter() - start, 2)
        print(f"  {sweep.kind}: {len(runs)} runs in {timings[sweep.kind]:.1f} s", flush=True)

    report["config"] = {
        "seeds": args.seeds, "speed_mps": rollouts.speed_mps, "duration_s": DURATION,
        "yaw_rate_radps": YAW_RATE, "yaw_settle_s": YAW_SETTLE, "resolution_m": RES,
        "corridor_m": [LENGTH, WIDTH], "start_x_m": START_X, "feature_x_m": FEATURE_X,
        "start_jitter": {"dx_m": JITTER[0], "dy_m": JITTER[1], "dyaw_rad": JITTER[2]},
        "box_depth_m": BOX_DEPTH, "rough_cell_m": ROUGH_CELL, "rough_ramp_m": ROUGH_RAMP,
        "fall_criteria": {"body_touches_terrain": True,
                          "max_tilt_deg": rollouts.end.max_tilt_deg},
        "robot": robot.name, "robot_mass_kg": round(robot.total_mass, 3),
        "overrides": list(args.overrides),
    }
    report["wall_time_s"] = {**timings, "total": round(time.perf_counter() - wall_start, 2)}
    args.out.mkdir(parents=True, exist_ok=True)
    write_json(args.out / "envelope.json", report)
    figure(report, args.out / "envelope.png")
    print()
    print_table(report)
    print(f"\nwrote {args.out / 'envelope.json'} and {args.out / 'envelope.png'}")
    print(f"wall time: {time.perf_counter() - wall_start:.1f} s")


if __name__ == "__main__":
    main()
