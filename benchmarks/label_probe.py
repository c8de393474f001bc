"""How repeatable the labels would be with other robot, rollout, terrain or label settings:
the terrain, rollouts and dataset stages on val and test at a reduced budget, in minutes
instead of a whole ``dvc repro``.

    python benchmarks/label_probe.py NAME [override ...] [--seconds 160]
    python benchmarks/label_probe.py reference
    python benchmarks/label_probe.py slow rollouts.speed_mps=0.3
    python benchmarks/label_probe.py swing robot.gait.swing_height=0.24

Copies ``conf/`` into a scratch project ``build/label_probe/NAME``, composes its
params.yaml from the overrides (plus ``rollouts.sets``/``dataset.sets`` = val and test and
``rollouts.simulated_s_per_map`` = ``--seconds``), runs the three stages there with this
checkout's code, and prints, per set, the labeled samples, the traversable share, the
pair disagreement d of single walks (overall and per family, and split by how many of a
pair's walks fall within the label window) and the share of trials that fell, then d and
the traversable share of every candidate label rule (``dataset.rules``). It writes the same to
``build/label_probe/NAME/probe.json``.

Compare probes made at the same ``--seconds`` only: a smaller budget walks fewer starts, so
d moves with it (about 2 to 5 minutes a probe on 2 cores at 160 s). d rests on pairs from
a few dozen starts per terrain and two or three terrains per family, so a difference of a
point or two between probes is within what another draw of starts would move; compare d at
a matched traversable share (the rule table gives several points of the trade-off).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

from quadtrav.dataset.repeats import FALL_CLASSES

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("quadtrav.terrain", "quadtrav.rollouts", "quadtrav.dataset")
SETS = ("val", "test")


def run(module: str, cwd: Path, log: Path) -> None:
    with log.open("w") as out:
        done = subprocess.run([sys.executable, "-m", module], cwd=cwd, stdout=out,
                              stderr=subprocess.STDOUT, check=False)
    if done.returncode:
        tail = log.read_text().strip().splitlines()[-1:] or [""]
        sys.exit(f"error: {module} failed in {cwd} ({tail[0]}); its output is in {log}")


def summary(report: dict, rollouts: dict) -> dict:
    """Per set: samples, traversable share, d and pairs overall and per family, where d comes
    from (``by_fall``) and the share of trials that fell; per rule: d and share per set."""
    sets = {}
    for name in SETS:
        stats = report["sets"][name]
        rep = stats["repeatability"]
        walked = rollouts["sets"][name]
        sets[name] = {
            "samples": stats["samples"], "traversable": stats["traversable_share"],
            "d": rep["single"]["d"], "pairs": rep["single"]["pairs"],
            "mean_walks": rep["mean_walks"], "by_fall": rep["by_fall"],
            "fell_share": round(walked["end_reasons"]["fell"] / max(walked["trials"], 1), 4),
            "families": {f: {"traversable": stats["families"][f]["traversable_share"],
                             "d": v["single"]["d"], "pairs": v["single"]["pairs"]}
                         for f, v in rep["families"].items()}}
    rules = {rule["name"]: {s: {"d": v["single"]["d"], "traversable": v["traversable_share"]}
                            for s, v in rule["sets"].items()}
             for rule in report["label_rules"]["rules"]}
    return {"sets": sets, "rules": rules}


def percent(value: float | None) -> str:
    return "   –  " if value is None else f"{100 * value:5.1f}%"


def show(name: str, probe: dict) -> None:
    print(f"\nprobe {name}: {' '.join(probe['overrides']) or '(the committed conf/)'}, "
          f"{probe['seconds']:g} simulated s per map, {probe['wall_s']:.0f} s wall")
    for set_name, s in probe["sets"].items():
        print(f"  {set_name}: {s['samples']} labeled, {percent(s['traversable'])} traversable,"
              f" d {percent(s['d'])} ({s['pairs']} pairs, {s['mean_walks']:.2f} walks a patch),"
              f" {percent(s['fell_share'])} of trials fell")
        print("    d by how many of a pair's walks fall within the label window: " + ", ".join(
            f"{cls} {percent(s['by_fall'][cls]['d'])} ({s['by_fall'][cls]['pairs']} pairs)"
            for cls in FALL_CLASSES))
        for family, f in s["families"].items():
            print(f"    {family:8s} {percent(f['traversable'])} traversable, d {percent(f['d'])}"
                  f" ({f['pairs']} pairs)")
    print("  label rules (d, traversable):")
    for rule, per_set in probe["rules"].items():
        cells = "   ".join(f"{s} {percent(v['d'])} {percent(v['traversable'])}"
                           for s, v in per_set.items())
        print(f"    {rule:32s} {cells}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("name", help="the probe's scratch folder under build/label_probe/")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. robot.gait.duty=0.65")
    parser.add_argument("--seconds", type=float, default=160.0,
                        help="simulated seconds walked per terrain (the pipeline walks 480)")
    args = parser.parse_args()
    if args.seconds <= 0:
        parser.error("--seconds must be positive")

    scratch = ROOT / "build" / "label_probe" / args.name
    shutil.rmtree(scratch, ignore_errors=True)
    scratch.mkdir(parents=True)
    shutil.copytree(ROOT / "conf", scratch / "conf")
    for name in ("dvc.yaml", "pyproject.toml"):  # how the stages find their project root
        shutil.copy2(ROOT / name, scratch / name)
    sets = f"[{','.join(SETS)}]"
    compose = [f"rollouts.sets={sets}", f"dataset.sets={sets}",
               f"rollouts.simulated_s_per_map={args.seconds}", *args.overrides]
    started = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "quadtrav.cli", "params", *compose],
                          cwd=scratch, capture_output=True, text=True, check=False)
    if done.returncode:
        sys.exit(f"error: the overrides do not compose: {done.stderr.strip() or done.stdout}")
    for module in STAGES:
        print(f"{args.name}: {module} ...", flush=True)
        run(module, scratch, scratch / f"{module.rsplit('.', 1)[1]}.log")
    report = json.loads((scratch / "reports" / "dataset.json").read_text())
    rollouts = json.loads((scratch / "reports" / "rollouts.json").read_text())
    probe = {"overrides": args.overrides, "seconds": args.seconds,
             "wall_s": round(time.perf_counter() - started, 1), **summary(report, rollouts)}
    (scratch / "probe.json").write_text(json.dumps(probe, indent=2, sort_keys=True) + "\n")
    show(args.name, probe)


if __name__ == "__main__":
    main()
