"""How much simulated walking per training map the headline models need, chosen on val.

    python benchmarks/rollout_budget.py [--fractions 1 0.5 0.33] [--out reports/rollout_budget.json]

Run in a project whose rollouts stage has walked every set at the configured budget
(``rollouts.simulated_s_per_map`` seconds and at least ``rollouts.trials_per_map`` trials per
map). A map's trials are kept in index order until both are met
(:func:`quadtrav.rollouts.trials.trials_needed`, a pure function of the trials' durations), so
the rollouts of a smaller budget are exactly a prefix of each map's trials: this script cuts
the training sets' rollout files to that prefix instead of walking them again (it checks the
prefix against a real walk of one map), keeps val and test as walked, builds the datasets and
trains both headline models to their plateau (the train stage's own rule) on each budget, one
torch thread each. The figure of merit is each model's best val accuracy; test is not read.

Each budget runs in ``build/rollout_budget/f<fraction>/`` beside the project (terrains linked,
rollouts cut, its own datasets, models and MLflow store), so the project's data is not touched.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from quadtrav.atomic import write_json
from quadtrav.config import load_params, section
from quadtrav.dataset.stage import robot_config
from quadtrav.heightmap import SUFFIX, Heightmap
from quadtrav.robot import RobotConfig
from quadtrav.rollouts.config import RolloutsConfig, budget_for
from quadtrav.rollouts.records import TerrainRollouts
from quadtrav.rollouts.stage import code_hash, config_hash, terrains_of
from quadtrav.rollouts.trials import trials_needed, walk_terrain

TRAIN_SETS = ("train60", "train12")


def budget_of(cfg: RolloutsConfig, fraction: float) -> RolloutsConfig:
    """The walk config of a training map at ``fraction`` of the budget: the rollouts stage's
    own rule (:func:`~quadtrav.rollouts.config.budget_for`) with that share for the
    training sets, which scales both the simulated seconds and the trial minimum (the
    minimum alone keeps an easy map at 24 x 20 s)."""
    return budget_for(replace(cfg, set_budget={s: fraction for s in TRAIN_SETS}), TRAIN_SETS)


def prefix(rollouts: TerrainRollouts, trials: int) -> TerrainRollouts:
    """The first ``trials`` trials of a map's record."""
    rows = rollouts.trial < trials
    return TerrainRollouts(
        trial=rollouts.trial[rows], t=rollouts.t[rows], pose=rollouts.pose[rows],
        velocity=rollouts.velocity[rows], command=rollouts.command[rows],
        start=rollouts.start[:trials], phase=rollouts.phase[:trials],
        group=rollouts.group[:trials], end_reason=rollouts.end_reason[:trials],
        end_time=rollouts.end_time[:trials], meta=dict(rollouts.meta))


def cut_rollouts(project: Path, work: Path, cut: RolloutsConfig, robot: RobotConfig,
                 full: RolloutsConfig) -> dict:
    """Write ``work``/data/rollouts: train maps cut to the budget ``cut``, val and test as
    walked; every file stamped with the hash the dataset stage expects under ``cut``."""
    members, files = terrains_of(list(full.sets), project / "data" / "terrains")
    train = {name for s in TRAIN_SETS for name in members.get(s, [])}
    out = work / "data" / "rollouts"
    out.mkdir(parents=True, exist_ok=True)
    code = code_hash()
    simulated, kept = 0.0, 0
    for name, heightmap_file in files.items():
        rollouts = TerrainRollouts.load(project / "data" / "rollouts" / f"{name}{SUFFIX}")
        if name in train:
            rollouts = prefix(rollouts, trials_needed(rollouts.end_time.astype(float), cut))
            simulated += float(rollouts.end_time.sum())
            kept += rollouts.n_trials
        rollouts.meta["config_hash"] = config_hash(heightmap_file, robot, cut, code)
        rollouts.save(out / f"{name}{SUFFIX}")
    return {"train_maps": len(train), "train_trials": kept,
            "train_simulated_s": round(simulated, 1)}


def check_prefix(project: Path, name: str, cut: RolloutsConfig, robot: RobotConfig) -> dict:
    """Walk map ``name`` at the budget ``cut``: the walk must keep as many trials as the cut
    record, from the same starts. Trajectories are bitwise repeatable on one machine but
    not across CPUs (BLAS kernels differ), so trials whose durations differ from the
    project's record are counted, not refused."""
    _, files = terrains_of(list(cut.sets), project / "data" / "terrains")
    heightmap = Heightmap.load(files[name])
    full = TerrainRollouts.load(project / "data" / "rollouts" / f"{name}{SUFFIX}")
    walked = walk_terrain(heightmap, robot, cut, int(heightmap.meta.get("seed", 0)))
    cut_record = prefix(full, trials_needed(full.end_time.astype(float), cut))
    if walked.n_trials != cut_record.n_trials or not np.array_equal(
            walked.arrays()["start"], cut_record.arrays()["start"]):
        raise SystemExit(f"{name}: a walk at the cut budget kept {walked.n_trials} trials, the "
                         f"cut record {cut_record.n_trials}: the prefix shortcut does not hold")
    differ = int((walked.arrays()["end_time"] != cut_record.arrays()["end_time"]).sum())
    return {"map": name, "trials": walked.n_trials, "trials_ending_otherwise": differ}


def stage(work: Path, module: list[str], overrides: list[str]) -> None:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    started = time.time()
    subprocess.run([sys.executable, "-m", *module, *overrides], cwd=work, check=True, env=env)
    print(f"  {' '.join(module)}: {time.time() - started:.0f} s", flush=True)


def run_budget(project: Path, fraction: float, full: RolloutsConfig, robot: RobotConfig) -> dict:
    cut = budget_of(full, fraction)
    work = project / "build" / "rollout_budget" / f"f{fraction:g}"
    if work.exists():
        shutil.rmtree(work)
    (work / "data").mkdir(parents=True)
    (work / "data" / "terrains").symlink_to((project / "data" / "terrains").resolve())
    for name in ("params.yaml", "conf"):
        source = project / name
        (shutil.copytree if source.is_dir() else shutil.copy)(source, work / name)
    print(f"budget {fraction:g}: {cut.simulated_s_per_map:g} s and at least "
          f"{cut.trials_per_map} trials per training map", flush=True)
    record = {"fraction": fraction, "simulated_s_per_map": cut.simulated_s_per_map,
              "trials_per_map": cut.trials_per_map,
              **cut_rollouts(project, work, cut, robot, full)}
    overrides = [f"rollouts.simulated_s_per_map={cut.simulated_s_per_map}",
                 f"rollouts.trials_per_map={cut.trials_per_map}", "train.num_threads=1",
                 "train.progress_bar=false"]
    stage(work, ["quadtrav.dataset"], overrides)
    shutil.copy(project / "data" / "datasets" / "val.npz", work / "data" / "datasets" / "val.npz")
    for model in ("baseline", "improved"):
        stage(work, ["quadtrav.train.stage", "--model", model], overrides)
        run = json.loads((work / "reports" / "train" / f"{model}.json").read_text())
        record[model] = {key: run[key] for key in (
            "best_val_acc", "best_epoch", "epochs_run", "train_samples", "wall_s")}
    dataset = json.loads((work / "reports" / "dataset.json").read_text())
    record["samples"] = {s: sum(f["samples"] for f in dataset["sets"][s]["families"].values())
                         for s in TRAIN_SETS}
    return record


def held_out_precision(project: Path, checkpoint: Path, set_name: str, fractions: list[float],
                       full: RolloutsConfig, resamples: int = 1000) -> list[dict]:
    """What a smaller budget on a held-out set costs its yardstick: ``checkpoint``'s accuracy
    and terrain-bootstrap 95% interval on the set's patches from the trials a budget keeps
    (each map's prefix), against all of them. Labels are the full walk's (a patch's label
    also counts walks of cut trials that passed near it), so this measures the precision of
    the estimate, not a change of labels."""
    from quadtrav.dataset.records import PatchSet
    from quadtrav.evaluate.metrics import bootstrap_intervals
    from quadtrav.evaluate.scores import score

    patches = PatchSet.load(project / "data" / "datasets" / f"{set_name}.npz")
    probability = score(checkpoint, patches)
    names = patches.meta["terrains"]
    ends = {name: TerrainRollouts.load(project / "data" / "rollouts" / f"{name}{SUFFIX}").end_time
            for name in names}
    rows = []
    for fraction in fractions:
        cut = budget_of(full, fraction)
        kept_trials = np.array([trials_needed(ends[n].astype(float), cut) for n in names])
        keep = patches.trial < kept_trials[patches.terrain]
        label, prob = patches.label[keep], probability[keep]
        low, high = bootstrap_intervals(label, prob, patches.terrain[keep],
                                        n_resamples=resamples)["accuracy"]
        rows.append({"fraction": fraction, "patches": int(keep.sum()),
                     "accuracy": round(float(((prob >= 0.5) == label).mean()), 6),
                     "ci95": [round(low, 6), round(high, 6)],
                     "ci95_width": round(high - low, 6)})
        print(f"{set_name} at {fraction:g}: {rows[-1]}", flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fractions", type=float, nargs="+", default=[1.0, 0.5, 0.33])
    parser.add_argument("--check-map", default=None,
                        help="a training map to walk at the smallest budget and compare")
    parser.add_argument("--out", type=Path, default=Path("reports/rollout_budget.json"))
    parser.add_argument("--held-out", type=Path, default=None, metavar="CHECKPOINT",
                        help="instead of training: the precision of val at each budget, "
                             "scored by this checkpoint")
    args = parser.parse_args()
    project = Path.cwd()
    loaded = load_params(project / "params.yaml")
    full = section(loaded, "rollouts", RolloutsConfig)
    if args.held_out:
        rows = held_out_precision(project, args.held_out, "val", args.fractions, full)
        write_json(args.out, {"checkpoint": str(args.held_out), "set": "val", "budgets": rows})
        return
    robot = robot_config(loaded, project / "params.yaml")
    check = None
    if args.check_map:
        check = check_prefix(project, args.check_map, budget_of(full, min(args.fractions)), robot)
        print(f"prefix check: {check}", flush=True)
    results = [run_budget(project, f, full, robot) for f in args.fractions]
    write_json(args.out, {"note": "best val accuracy of each headline model trained to its "
                                  "plateau on training rollouts cut to a fraction of the budget; "
                                  "val walked at the full budget", "prefix_check": check,
                            "budgets": results})
    for r in results:
        print(f"{r['fraction']:5g}  {r['train_simulated_s']:9.0f} sim-s  baseline "
              f"{r['baseline']['best_val_acc']:.4f}  improved {r['improved']['best_val_acc']:.4f}")


if __name__ == "__main__":
    main()
