"""The robots compared on val, a kept profile (``profiles/robot_compare/dvc.yaml``).

    python -m quadtrav.robot_compare [--params params.yaml] [key=value ...]

Each controller of ``robot_compare.controllers`` (``robot.perception.controller``: the
blind trot, the perceptive one) walks the terrains of ``robot_compare.set`` (val) under the
pipeline's rollouts settings, and the dataset stage labels its walks by the pipeline's label
rule: the same code as the ``rollouts`` and ``dataset`` stages, in folders of its own:
``data/robot_compare/<controller>/`` (rollouts, the set's patches) and
``reports/robot_compare/<controller>/`` (``rollouts.json``, ``dataset.json`` and their
figures). Each controller's rollouts resume as the stage's do.

``reports/robot_compare/comparison.json`` (and ``.md``, ``.png``) holds, per controller:
falls per trial overall and per family, the label balance, the single-walk and pose-matched
pair disagreement d (label repeatability, :mod:`quadtrav.dataset.repeats`), where the
single-walk disagreements lie (pairs of which neither, one or both walks fell), and the
rollouts' speed; and the choice of the default robot, made on this set by the label rules'
criterion: of the robots whose natural traversable share lies in
``dataset.rules.traversable_range``, the one with the lower single-walk d.
"""

from __future__ import annotations

import time
from collections import Counter
from pathlib import Path
from typing import Any

from quadtrav import tracking
from quadtrav.atomic import write_json, write_text
from quadtrav.config import load_params, run_stage
from quadtrav.dataset import stage as dataset_stage
from quadtrav.dataset.stage import held_out_set
from quadtrav.figures import save_png
from quadtrav.heightmap import SUFFIX, Heightmap
from quadtrav.robot_compare.config import robot_compare_config
from quadtrav.robot_compare.report import comparison_figure, comparison_markdown
from quadtrav.rollouts import stage as rollouts_stage
from quadtrav.rollouts.records import TerrainRollouts

TERRAIN_DIR = Path("data/terrains")
DATA_DIR = Path("data/robot_compare")
REPORTS_DIR = Path("reports/robot_compare")


def overrides_for(controller: str, set_name: str) -> list[str]:
    """The pipeline's config with this controller, walked and labeled on one set only."""
    return [f"robot.perception.controller={controller}", f"rollouts.sets=[{set_name}]",
            f"dataset.sets=[{set_name}]", f"dataset.rules.sets=[{set_name}]"]


def falls_by_family(files: dict[str, Path], rollout_dir: Path) -> dict[str, Any]:
    """Trials and falls per terrain family, and over all of them, for the maps ``files``
    (name: heightmap file) walked into ``rollout_dir``."""
    trials: Counter[str] = Counter()
    fell: Counter[str] = Counter()
    for name, heightmap_file in files.items():
        family = str(Heightmap.load(heightmap_file).meta.get("family", "unknown"))
        walked = TerrainRollouts.load(rollout_dir / f"{name}{SUFFIX}")
        trials[family] += walked.n_trials
        fell[family] += walked.end_counts()["fell"]

    def share(n_fell: int, n_trials: int) -> dict[str, Any]:
        return {"trials": n_trials, "fell": n_fell,
                "fell_share": round(n_fell / n_trials, 4) if n_trials else None}

    return {**share(sum(fell.values()), sum(trials.values())),
            "families": {f: share(fell[f], trials[f]) for f in sorted(trials)}}


def robot_row(controller: str, set_name: str, rollouts: dict, dataset: dict,
              falls: dict) -> dict[str, Any]:
    """What the comparison shows of one controller, from its stages' reports."""
    stats = dataset["sets"][set_name]
    repeat = stats["repeatability"]
    walked = rollouts["sets"][set_name]
    return {
        "controller": controller,
        "falls": falls,
        "end_reasons": walked["end_reasons"],
        "samples": stats["natural"]["samples"],
        "traversable_share": stats["natural"]["traversable_share"],
        "d_single": repeat["single"]["d"],
        "d_single_pairs": repeat["single"]["pairs"],
        "d_pose_matched": repeat["pose_matched"]["d"],
        "pose_matched_coverage": repeat["pose_matched"]["coverage"],
        "by_fall": repeat["by_fall"],
        "families": {family: {"traversable_share": part["traversable_share"],
                              "d_single": repeat["families"].get(family, {})
                              .get("single", {}).get("d")}
                     for family, part in stats["families"].items()},
        "flat_advancement_m": dataset["calibration"]["flat_advancement_m"],
        "simulated_s": walked["simulated_s"],
        "process_wall_s": walked["wall_s"],
        "sim_s_per_process_wall_s": (round(walked["simulated_s"] / walked["wall_s"], 2)
                                     if walked["wall_s"] else None),
        "terrains_walked_this_run": rollouts["terrains_walked"],
        "stage_wall_s": rollouts["wall_s"],
    }


def choose(rows: list[dict[str, Any]], traversable_range: list[float]) -> dict[str, Any]:
    """The default robot by the label rules' criterion (on the compared set): of those whose
    natural traversable share lies in ``traversable_range``, the lowest single-walk d."""
    low, high = traversable_range
    qualified = [r for r in rows if low <= r["traversable_share"] <= high
                 and r["d_single"] is not None]
    best = min(qualified, key=lambda r: r["d_single"]) if qualified else None
    return {"rule": f"natural traversable share in [{low:g}, {high:g}], then the lowest "
                    "single-walk d",
            "qualified": [r["controller"] for r in qualified],
            "chosen": best["controller"] if best else None}


def run(params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        terrain_dir: Path = TERRAIN_DIR, data_dir: Path = DATA_DIR,
        reports_dir: Path = REPORTS_DIR) -> dict[str, Any]:
    began = time.time()
    overrides = list(overrides or [])
    loaded = load_params(params, overrides)
    cfg = robot_compare_config(loaded, params, held_out=held_out_set(loaded, params))
    traversable_range = list(loaded.dataset.rules.traversable_range)
    rows = []
    for controller in cfg.controllers:
        print(f"robot_compare: {controller} on {cfg.set}", flush=True)
        mine = overrides + overrides_for(controller, cfg.set)
        rollout_dir, out = data_dir / controller / "rollouts", reports_dir / controller
        rollouts = rollouts_stage.run(params, mine, terrain_dir=terrain_dir,
                                      out_dir=rollout_dir, summary_file=out / "rollouts.json",
                                      figure_dir=out / "rollouts")
        dataset = dataset_stage.run(params, mine, terrain_dir=terrain_dir,
                                    rollout_dir=rollout_dir,
                                    out_dir=data_dir / controller / "datasets",
                                    metrics_file=out / "dataset.json",
                                    figure_file=out / "dataset" / "examples.png")
        _, files = rollouts_stage.terrains_of([cfg.set], terrain_dir)
        falls = falls_by_family(files, rollout_dir)
        rows.append(robot_row(controller, cfg.set, rollouts, dataset, falls))
    report = {"set": cfg.set, "robots": rows, "choice": choose(rows, traversable_range),
              "wall_s": round(time.time() - began, 1)}
    write_json(reports_dir / "comparison.json", report)
    write_text(reports_dir / "comparison.md", comparison_markdown(report))
    save_png(comparison_figure(report), reports_dir / "comparison.png")
    with tracking.start_run("robot_compare", started=began,
                            params={"set": cfg.set, "controllers": ",".join(cfg.controllers)}):
        import mlflow

        for row in rows:
            mlflow.log_metrics({f"{row['controller']}.{key}": float(row[key])
                                for key in ("traversable_share", "d_single", "d_pose_matched")
                                if row[key] is not None})
            mlflow.log_metric(f"{row['controller']}.fell_share", row["falls"]["fell_share"])
        mlflow.log_artifact(str(reports_dir / "comparison.md"))
        mlflow.log_artifact(str(reports_dir / "comparison.png"), artifact_path="figures")
    print(f"robot_compare: chosen on {cfg.set}: {report['choice']['chosen']} "
          f"({report['choice']['rule']}) -> {reports_dir}/comparison.md")
    return report


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.robot_compare", __doc__, "robot_compare.set=val", run, argv)
