"""Rollout throughput, against bare ``mj_step`` on the same model and terrain, in one run.

    python benchmarks/bench_rollouts.py [--robots 40] [--seconds 10] [--terrain NAME]

1. Controller overhead. K robots walk one default terrain (a generated train60 map, built
   in memory) for a few simulated seconds through ``RobotBatch`` (controller + physics),
   and every control command is recorded. Then the same robots are reset to the same
   starts and the recorded commands are replayed through bare ``mj_step``: the same
   motion, the same contacts, no controller. The ratio bare / full is the share of the
   time spent in physics (1.0 = no controller overhead; the aim is 0.8 or more). Within the
   full run, the share of its time in the stance MPC (``ConvexMpc.forces``) and in its QP
   solver's calls, and of the solver's own timers the share in setup (factorising the
   Hessian and forming the dual problem) against its active-set iterations.
2. Stage throughput. ``walk_terrain`` (the rollouts stage's own code: starts, end checks,
   recording) on one terrain per process, in 1 process and in one process per core at
   once: simulated seconds per wall second (the aim is 100x real time on 2 cores).

Printed and written to ``reports/benchmarks/rollouts.json`` (``--out``).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from contextlib import contextmanager
from pathlib import Path

import mujoco
import numpy as np

from quadtrav.config import compose, section
from quadtrav.heightmap import Heightmap
from quadtrav.parallel import worker_pool
from quadtrav.robot import RobotBatch, RobotConfig, build_model, mpc
from quadtrav.rollouts.config import RolloutsConfig
from quadtrav.rollouts.trials import start_poses, walk_terrain
from quadtrav.terrain.generate import TerrainConfig, generate_map, plan, validate

OUT = Path(__file__).resolve().parents[1] / "reports" / "benchmarks" / "rollouts.json"


@contextmanager
def timed_mpc():
    """Time ``ConvexMpc.forces`` and every QP solve inside it (wall time of the call, and the
    solver's own setup and iteration timers) while the block runs."""
    totals = {"mpc_s": 0.0, "qp_s": 0.0, "qp_setup_s": 0.0, "qp_iterate_s": 0.0,
              "qp_solves": 0, "qp_iterations": 0}
    forces, solve = mpc.ConvexMpc.forces, mpc.daqp.solve

    def timed_forces(self, *args, **kwargs):
        started = time.perf_counter()
        try:
            return forces(self, *args, **kwargs)
        finally:
            totals["mpc_s"] += time.perf_counter() - started

    def timed_solve(*args, **kwargs):
        started = time.perf_counter()
        result = solve(*args, **kwargs)
        totals["qp_s"] += time.perf_counter() - started
        info = result[3]
        totals["qp_setup_s"] += info["setup_time"]
        totals["qp_iterate_s"] += info["solve_time"]
        totals["qp_solves"] += 1
        totals["qp_iterations"] += info["iterations"]
        return result

    mpc.ConvexMpc.forces = timed_forces
    mpc.daqp.solve = timed_solve
    try:
        yield totals
    finally:
        mpc.ConvexMpc.forces, mpc.daqp.solve = forces, solve


def default_terrain(name: str) -> Heightmap:
    cfg = compose()
    terrain = section(cfg, "terrain", TerrainConfig)
    catalog = validate(terrain, "conf")
    specs = {spec.name: spec for specs in plan(terrain).values() for spec in specs}
    return generate_map(specs[name], terrain, catalog)


def configs() -> tuple[RobotConfig, RolloutsConfig]:
    cfg = compose()
    return RobotConfig.from_dict(dict(cfg.robot)), section(cfg, "rollouts", RolloutsConfig)


def controller_overhead(heightmap: Heightmap, robots: int, seconds: float) -> dict[str, float]:
    robot, rollouts = configs()
    model = build_model(robot, heightmap.heights, heightmap.resolution)
    starts = start_poses(heightmap, RolloutsConfig(trials_per_map=robots), 0)
    ticks = int(round(seconds / robot.control_dt))
    substeps = robot.sim.control_decimation

    batch = RobotBatch(robot, [model] * robots)
    batch.place(starts)
    initial = [(d.qpos.copy(), d.qvel.copy(), d.act.copy(), d.ctrl.copy()) for d in batch.datas]
    commands = np.zeros((ticks, robots, model.nu))
    with timed_mpc() as inside:
        started = time.perf_counter()
        for tick in range(ticks):
            batch.step(rollouts.speed_mps, rollouts.yaw_rate)
            for i, data in enumerate(batch.datas):
                commands[tick, i] = data.ctrl
        full = time.perf_counter() - started

    datas = [mujoco.MjData(model) for _ in range(robots)]
    for data, (qpos, qvel, act, ctrl) in zip(datas, initial, strict=True):
        data.qpos[:], data.qvel[:], data.act[:], data.ctrl[:] = qpos, qvel, act, ctrl
        mujoco.mj_forward(model, data)
    started = time.perf_counter()
    for tick in range(ticks):
        for i, data in enumerate(datas):
            data.ctrl[:] = commands[tick, i]
            mujoco.mj_step(model, data, substeps)
    bare = time.perf_counter() - started

    final_gap = max(float(np.abs(a.qpos - b.qpos).max()) for a, b in zip(
        batch.datas, datas, strict=True))
    simulated = robots * seconds
    solves = max(inside["qp_solves"], 1)
    return {"full_x_realtime": simulated / full, "bare_x_realtime": simulated / bare,
            "ratio": bare / full, "replay_gap": final_gap,
            "mpc_share": inside["mpc_s"] / full, "qp_share": inside["qp_s"] / full,
            "qp_setup_share": inside["qp_setup_s"] / max(
                inside["qp_setup_s"] + inside["qp_iterate_s"], 1e-12),
            "qp_solves": inside["qp_solves"], "qp_us": 1e6 * inside["qp_s"] / solves,
            "qp_iterations": inside["qp_iterations"] / solves}


def _walk(args: tuple[str, int, float]) -> tuple[float, float]:
    name, trials, seconds = args
    heightmap = default_terrain(name)
    robot, rollouts = configs()
    cfg = RolloutsConfig(**{**rollouts.__dict__, "trials_per_map": trials,
                            "max_trials_per_map": trials, "simulated_s_per_map": 0.0,
                            "duration_s": seconds, "batch_size": trials})
    started = time.perf_counter()
    result = walk_terrain(heightmap, robot, cfg, int(heightmap.meta["seed"]))
    return float(result.end_time.sum()), time.perf_counter() - started


def stage_throughput(names: list[str], trials: int, seconds: float) -> float:
    """Simulated seconds per wall second, one terrain per process, all at once."""
    started = time.perf_counter()
    with worker_pool(len(names)) as pool:
        results = pool.map(_walk, [(name, trials, seconds) for name in names])
    return sum(sim for sim, _ in results) / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robots", type=int, default=40, help="robots stepped in lockstep")
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds each")
    parser.add_argument("--terrain", default="train60-000-hills",
                        help="a map of the default config (generated in memory)")
    parser.add_argument("--out", type=Path, default=OUT, help="where the figures are written")
    args = parser.parse_args()
    cores = len(os.sched_getaffinity(0))

    overhead = controller_overhead(default_terrain(args.terrain), args.robots, args.seconds)
    print(f"controller overhead: {args.robots} robots x {args.seconds:g} s on {args.terrain}")
    print(f"  controller + physics  {overhead['full_x_realtime']:7.1f}x real time (1 process)")
    print(f"  bare mj_step replay   {overhead['bare_x_realtime']:7.1f}x real time (1 process)")
    print(f"  ratio bare / full: {overhead['ratio']:.2f}  (replay reproduces the run to "
          f"{overhead['replay_gap']:.1e} in qpos)")
    print(f"  of the full run: stance MPC {100 * overhead['mpc_share']:.0f}%, its QP solves "
          f"{100 * overhead['qp_share']:.0f}% ({overhead['qp_solves']} solves, "
          f"{overhead['qp_us']:.0f} us and {overhead['qp_iterations']:.1f} iterations each; "
          f"{100 * overhead['qp_setup_share']:.0f}% of the solver's own time in setup)")

    names = [args.terrain, "train60-008-hills", "train60-016-hills", "train60-024-hills"]
    one = stage_throughput(names[:1], args.robots, 20.0)
    many = stage_throughput(names[:cores], args.robots, 20.0)
    print(f"stage throughput (walk_terrain, {args.robots} trials of up to 20 s per terrain):")
    print(f"  1 process            {one:7.1f}x real time")
    print(f"  {cores} processes          {many:7.1f}x real time")
    results = {"terrain": args.terrain, "robots": args.robots, "seconds": args.seconds,
               "cores": cores, "controller_overhead": overhead,
               "stage_x_realtime": {"1": one, str(cores): many}}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
    print(f"-> {args.out}")


if __name__ == "__main__":
    main()
