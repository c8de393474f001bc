"""Is the robot left-right symmetric? The envelope's sweeps walked again in the mirror.

    python benchmarks/robot_symmetry.py [override ...] [--seeds 10] [--out DIR]

Mirror augmentation (``train.mirror``) takes a patch mirrored across the heading axis for a
valid example with the same label. That holds if the robot and its trot are left-right
symmetric, which they are by construction (mirrored legs, one gait for both sides), but a
simulator can still break the symmetry (contact ordering, float sums). This walks every run
of the envelope's four sweeps (:mod:`robot_envelope`: step, slope, rough ground, box) twice
in one batch: as the envelope walks it, and mirrored (the corridor's heights reflected
across its centre line, the start's lateral offset and yaw negated). Per sweep value it
counts the runs passed either way and the pairs whose outcomes differ, and the largest
difference in distance covered between a run and its mirror.

Writes ``symmetry.json`` to ``--out`` (default ``reports/robot``) and prints the table.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

sys.path.insert(0, str(Path(__file__).resolve().parent))

from robot_envelope import (  # noqa: E402
    ROOT,
    START_X,
    SWEEPS,
    WIDTH,
    jittered_start,
    run_record,
    simulate,
    terrain,
)

from quadtrav.atomic import write_json  # noqa: E402
from quadtrav.config import compose, section  # noqa: E402
from quadtrav.heightmap import Heightmap  # noqa: E402
from quadtrav.robot import RobotConfig  # noqa: E402
from quadtrav.rollouts.config import RolloutsConfig  # noqa: E402


def mirrored_map(heightmap: Heightmap) -> Heightmap:
    """The heights reflected across the corridor's centre line (rows are y)."""
    return Heightmap(heightmap.heights[::-1].copy(), heightmap.resolution,
                     {**heightmap.meta, "name": f"{heightmap.name}_mirrored"})


def mirrored_start(start: np.ndarray, width: float = WIDTH) -> np.ndarray:
    x, y, yaw = start
    return np.array([x, width - y, -yaw])


def run_pairs(sweep, robot: RobotConfig, rollouts: RolloutsConfig, seeds: int) -> list[dict]:
    """Every value x seed of one sweep, as walked and mirrored, in one batch."""
    maps, map_of, starts, cases = [], [], [], []
    for value in sweep.values:
        for seed in range(seeds):
            heightmap = terrain(sweep.kind, value, seed)
            start = jittered_start(START_X, WIDTH / 2, seed)
            for mirror in (False, True):
                maps.append(mirrored_map(heightmap) if mirror else heightmap)
                map_of.append(len(maps) - 1)
                starts.append(mirrored_start(start) if mirror else start)
                cases.append((value, seed, mirror))
    starts = np.array(starts)
    k = len(starts)
    out = simulate(robot, rollouts, maps, np.array(map_of), starts,
                   np.full(k, rollouts.speed_mps), np.zeros(k))
    return [run_record(out, i, starts[i], robot, value=value, seed=seed, mirrored=mirror,
                       pass_x=sweep.pass_x) for i, (value, seed, mirror) in enumerate(cases)]


def summarise(sweep, runs: list[dict]) -> list[dict]:
    rows = []
    for value in sweep.values:
        plain = [r for r in runs if r["value"] == value and not r["mirrored"]]
        mirror = [r for r in runs if r["value"] == value and r["mirrored"]]
        pairs = list(zip(plain, mirror, strict=True))
        rows.append({
            "value": value, "seeds": len(plain),
            "passed": sum(r["passed"] for r in plain),
            "passed_mirrored": sum(r["passed"] for r in mirror),
            "outcomes_differ": sum(a["passed"] != b["passed"] or a["fell"] != b["fell"]
                                   for a, b in pairs),
            "max_distance_difference_m": round(max(abs(a["distance_m"] - b["distance_m"])
                                                   for a, b in pairs), 4),
        })
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=10, help="start jitters per case")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of conf/")
    parser.add_argument("--out", type=Path, default=None,
                        help="where symmetry.json goes (default reports/robot, or "
                             "build/envelope with overrides)")
    args = parser.parse_args()
    if args.out is None:
        args.out = ROOT / ("build/envelope" if args.overrides else "reports/robot")
    started = time.perf_counter()
    composed = compose(args.overrides)
    robot = RobotConfig.from_dict(OmegaConf.to_container(composed.robot, resolve=True))
    rollouts = section(composed, "rollouts", RolloutsConfig)
    report: dict = {"config": {"seeds": args.seeds, "overrides": list(args.overrides)},
                    "sweeps": {}}
    print("sweep      value  passed  mirrored  differ  max |Δ distance|")
    for sweep in SWEEPS:
        rows = summarise(sweep, run_pairs(sweep, robot, rollouts, args.seeds))
        report["sweeps"][sweep.kind] = {"unit": sweep.unit, "rows": rows}
        for row in rows:
            print(f"{sweep.kind:9s} {row['value']:>6g}  {row['passed']:>3d}/{row['seeds']:<3d}"
                  f" {row['passed_mirrored']:>3d}/{row['seeds']:<5d} {row['outcomes_differ']:>4d}"
                  f"    {row['max_distance_difference_m']:.3f} m", flush=True)
    every = [row for entry in report["sweeps"].values() for row in entry["rows"]]
    report["totals"] = {
        "runs": sum(row["seeds"] for row in every),
        "passed": sum(row["passed"] for row in every),
        "passed_mirrored": sum(row["passed_mirrored"] for row in every),
        "outcomes_differ": sum(row["outcomes_differ"] for row in every),
    }
    report["wall_time_s"] = round(time.perf_counter() - started, 1)
    args.out.mkdir(parents=True, exist_ok=True)
    write_json(args.out / "symmetry.json", report)
    totals = report["totals"]
    print(f"\n{totals['runs']} runs: {totals['passed']} passed, {totals['passed_mirrored']} "
          f"mirrored; {totals['outcomes_differ']} pairs differ -> {args.out / 'symmetry.json'} "
          f"({report['wall_time_s']:.0f} s)")


if __name__ == "__main__":
    main()
