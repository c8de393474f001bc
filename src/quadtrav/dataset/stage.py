"""The ``dataset`` stage: label the rollouts and cut the heightmap patches they describe.

    python -m quadtrav.dataset [--params params.yaml] [dataset.key=value ...]

Reads ``data/terrains`` and ``data/rollouts``; writes one patch file per terrain set,
``data/datasets/<set>.npz`` (see :mod:`quadtrav.dataset.records`), the class balance per
set and family to ``reports/dataset.json`` (DVC metrics) and example patches of each class
to ``reports/dataset/examples.png``. Splits are the terrain sets: a set's patches come
from its own terrains only, never from shuffling patches between sets.

``dataset.balance=undersample`` undersamples the training sets (``dataset.train_sets``)
only; every other set keeps its natural class balance. Per set, the report gives the
samples and traversable share of the file, ``undersampled`` (true or false) and
``natural``, the samples and traversable share before any undersampling; its overall
``traversable_share`` (every set but train12, a subset of train60) is the natural one too.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf
from tqdm import tqdm

from quadtrav import tracking
from quadtrav.atomic import write_json
from quadtrav.config import flatten, load_params, run_stage, section
from quadtrav.dataset.calibrate import advancement_on, calibration_of, flat_walk
from quadtrav.dataset.config import HEIGHTS, DatasetConfig
from quadtrav.dataset.figure import examples_figure, repeatability_figure, rules_figure
from quadtrav.dataset.labels import REFERENCES, fall_ahead, label_samples
from quadtrav.dataset.patches import extract
from quadtrav.dataset.records import PatchSet
from quadtrav.dataset.repeats import (
    FALL_CLASSES,
    Disagreement,
    disagreement,
    disagreement_by_fall,
    patch_labels,
    pose_matched,
    pose_matched_report,
)
from quadtrav.dataset.rules import Walked, compare_rules, deciding_d
from quadtrav.errors import QuadtravError
from quadtrav.figures import save_png
from quadtrav.heightmap import SUFFIX, Heightmap
from quadtrav.robot import RobotConfig
from quadtrav.rollouts.config import RolloutsConfig, budget_for
from quadtrav.rollouts.records import TerrainRollouts
from quadtrav.rollouts.stage import (
    code_hash,
    config_hash,
    robot_config,
    terrains_of,
    walk_configs,
    walked_with,
)

TERRAIN_DIR = Path("data/terrains")
ROLLOUT_DIR = Path("data/rollouts")
OUT_DIR = Path("data/datasets")
METRICS_FILE = Path("reports/dataset.json")
FIGURE_FILE = Path("reports/dataset/examples.png")


def terrain_patches(name: str, heightmap_file: Path, rollout_dir: Path, cfg: DatasetConfig,
                    flat: float, record_hz: float) -> dict[str, np.ndarray]:
    """Labeled patches of one terrain."""
    heightmap = Heightmap.load(heightmap_file)
    rollouts = TerrainRollouts.load(rollout_dir / f"{name}{SUFFIX}")
    if rollouts.meta.get("map") != name:
        raise QuadtravError(rollout_dir / f"{name}{SUFFIX}",
                            f"holds rollouts of '{rollouts.meta.get('map')}', not '{name}'")
    labels = label_samples(rollouts, cfg.label, flat, record_hz)
    kept = patch_labels(rollouts, labels, cfg.same_patch)
    single, halves = disagreement(rollouts, kept.outcome, cfg.same_patch)
    by_fall = disagreement_by_fall(rollouts, kept.outcome, cfg.same_patch,
                                   fall_ahead(rollouts, cfg.label.window_s))
    matched = pose_matched(rollouts, kept.outcome, cfg.same_patch, labels.rows)
    pose = rollouts.pose[labels.rows].astype(np.float64)
    patches = extract(heightmap, pose[:, 0], pose[:, 1], pose[:, 5], cfg.patch)
    return {
        "patches": patches.astype(np.float16),
        "label": kept.label, "own": kept.own, "p": kept.p, "walks": kept.walks,
        "single": single, "halves": halves, "by_fall": by_fall, "matched": matched,
        "advancement": labels.advancement.astype(np.float32),
        "pose": pose[:, [0, 1, 5]].astype(np.float32),
        "trial": rollouts.trial[labels.rows].astype(np.int32),
        "group": rollouts.group[rollouts.trial[labels.rows]].astype(np.int32),
        "family": str(heightmap.meta.get("family", "unknown")),
        "rollouts": rollouts,  # kept for the label-rule comparison (no second read)
    }


def balanced(rows: np.ndarray, label: np.ndarray, seed: int) -> np.ndarray:
    """Seeded undersampling of the larger class to the size of the smaller."""
    rng = np.random.default_rng(seed)
    positive, negative = rows[label == 1], rows[label == 0]
    keep = min(len(positive), len(negative))
    chosen = np.concatenate([rng.choice(positive, keep, replace=False),
                             rng.choice(negative, keep, replace=False)])
    return np.sort(chosen)


def assemble(set_name: str, names: list[str], per_terrain: dict[str, dict],
             meta: dict) -> PatchSet:
    """Every labeled patch of one set's terrains: the set in its natural class balance."""
    families = sorted({per_terrain[n]["family"] for n in names})
    parts = [per_terrain[n] for n in names]
    terrain = np.concatenate([np.full(len(p["label"]), i) for i, p in enumerate(parts)])
    family = np.concatenate([np.full(len(p["label"]), families.index(p["family"]))
                             for p in parts])
    arrays = {key: np.concatenate([p[key] for p in parts])
              for key in ("patches", "label", "own", "p", "walks", "advancement", "pose",
                          "trial", "group")}
    return PatchSet(**arrays, terrain=terrain, family=family,
                    meta={**meta, "set": set_name, "terrains": names, "families": families,
                          "balance": "none"})


def undersampled(patch_set: PatchSet, seed: int) -> PatchSet:
    """The set with its larger class undersampled (:func:`balanced`) to its smaller's size."""
    keep = balanced(np.arange(len(patch_set)), patch_set.label, seed)
    return patch_set.subset(keep, balance="undersample")


def class_balance(label: np.ndarray) -> dict:
    """Samples and traversable share of some labels."""
    return {"samples": int(len(label)), "traversable_share": round(float(label.mean()), 4)}


def balance_report(patch_set: PatchSet, natural: PatchSet) -> dict:
    """The class balance of a set as stored, per family, and before any undersampling."""
    families = patch_set.meta["families"]
    per_family = {family: class_balance(patch_set.label[patch_set.family == i])
                  for i, family in enumerate(families)}
    return {**class_balance(patch_set.label), "families": per_family,
            "undersampled": patch_set.meta["balance"] == "undersample",
            "natural": class_balance(natural.label)}


def fall_split_report(parts: list[dict]) -> dict:
    """Where single walks disagree (:func:`~quadtrav.dataset.repeats.disagreement_by_fall`
    summed over ``parts``): per class of pair, its pairs, its own d, and its share of all the
    disagreeing pairs (the shares add up to 1)."""
    split = {name: sum((p["by_fall"][name] for p in parts), Disagreement())
             for name in FALL_CLASSES}
    disagreeing = sum(part.disagree for part in split.values())
    return {name: {"pairs": part.pairs,
                   "d": round(part.d, 4) if part.pairs else None,
                   "share_of_disagreements": round(part.disagree / disagreeing, 4)
                   if disagreeing else None}
            for name, part in split.items()}


def repeatability_report(names: list[str], per_terrain: dict[str, dict]) -> dict:
    """Pair disagreement over some terrains: overall and per family, of single walks and
    (where there are four or more repeats) of half-group majorities, and the single walks'
    split by how many of a pair's walks fall within the label window (``by_fall``); and the
    mean number of walks behind a patch's label."""
    def summed(parts: list[dict], key: str) -> dict | None:
        found = [p[key] for p in parts if p[key] is not None]
        return sum(found, Disagreement()).report() if found else None

    def of_parts(parts: list[dict]) -> dict:
        return {"single": summed(parts, "single"), "halves": summed(parts, "halves"),
                "by_fall": fall_split_report(parts),
                "pose_matched": pose_matched_report([p["matched"] for p in parts],
                                                    [p["own"] for p in parts])}

    parts = [per_terrain[n] for n in names]
    families = sorted({p["family"] for p in parts})
    walks = np.concatenate([p["walks"] for p in parts])
    per_family = {f: of_parts([p for p in parts if p["family"] == f]) for f in families}
    return {**of_parts(parts), "single_by_samples": by_samples(per_family, parts),
            "mean_walks": round(float(walks.mean()), 3) if len(walks) else None,
            "families": per_family}


def by_samples(per_family: dict[str, dict], parts: list[dict]) -> float | None:
    """Same-time d of single walks with each family weighted by its labeled samples, not by
    its pairs (families whose walks seldom stay in lockstep count as much as their samples);
    None where no family has a pair."""
    samples = {f: sum(len(p["own"]) for p in parts if p["family"] == f) for f in per_family}
    measured = {f: r["single"]["d"] for f, r in per_family.items()
                if r["single"] and r["single"]["d"] is not None}
    total = sum(samples[f] for f in measured)
    return round(sum(samples[f] * d for f, d in measured.items()) / total, 4) if total else None


def check_walked_as_configured(files: dict[str, Path], rollout_dir: Path, robot: RobotConfig,
                               walks: dict[str, RolloutsConfig]) -> None:
    """Every rollout file must have been walked from what params.yaml and src/ give now: its
    heightmap, the robot and rollouts settings, the rollouts code (the hash the rollouts
    stage keys its resume on, :func:`~quadtrav.rollouts.stage.config_hash`, over each map's
    own walk config in ``walks``, :func:`~quadtrav.rollouts.stage.walk_configs`). The flat-ground
    yardstick is walked here from today's settings, so labels of trials walked otherwise
    would compare unlike with unlike."""
    code = code_hash()
    for name, heightmap_file in files.items():
        rollout_file = rollout_dir / f"{name}{SUFFIX}"
        if walked_with(rollout_file) != config_hash(heightmap_file, robot, walks[name], code):
            raise QuadtravError(rollout_file, "walked from another heightmap, robot or "
                                "rollouts settings or code than params.yaml and src/ give now "
                                "(run `dvc repro rollouts`)")


def run(params: Path, overrides: list[str], terrain_dir: Path = TERRAIN_DIR,
        rollout_dir: Path = ROLLOUT_DIR, out_dir: Path = OUT_DIR,
        metrics_file: Path = METRICS_FILE, figure_file: Path = FIGURE_FILE) -> dict:
    began = time.time()  # the stage's start, and its MLflow run's
    loaded = load_params(params, overrides)
    cfg = section(loaded, "dataset", DatasetConfig, where=params)
    if cfg.balance not in ("none", "undersample"):
        raise QuadtravError(f"{params}: dataset.balance", "must be 'none' or 'undersample'")
    if cfg.patch.heights not in HEIGHTS:
        raise QuadtravError(f"{params}: dataset.patch.heights",
                            f"must be one of {', '.join(HEIGHTS)}, got {cfg.patch.heights!r}")
    check_rules(cfg, params, held_out_set(loaded, params))
    rollouts_cfg = section(loaded, "rollouts", RolloutsConfig, where=params)
    robot = robot_config(loaded, params)
    members, files = terrains_of(cfg.sets, terrain_dir)
    for name in files:  # every input present before the slow work starts
        if not (rollout_dir / f"{name}{SUFFIX}").is_file():
            raise QuadtravError(rollout_dir / f"{name}{SUFFIX}",
                                "no such rollout file (run the rollouts stage first)")
    walked, _ = terrains_of(rollouts_cfg.sets, terrain_dir)
    walks = walk_configs(rollouts_cfg, walked, params)
    check_walked_as_configured(files, rollout_dir, robot,
                               {name: walks.get(name, budget_for(rollouts_cfg)) for name in files})

    started = time.perf_counter()
    walk = flat_walk(robot, rollouts_cfg, cfg.calibration)
    calibration = calibration_of(walk, rollouts_cfg, cfg.label)
    print(f"dataset: flat-ground advancement {calibration['flat_advancement_m']:.3f} m in "
          f"{cfg.label.window_s:g} s ({calibration['flat_speed_mps']:.3f} m/s commanded "
          f"{rollouts_cfg.speed_mps:g}); traversable from "
          f"{cfg.label.threshold_share * calibration['flat_advancement_m']:.3f} m")
    per_terrain = {
        name: terrain_patches(name, path, rollout_dir, cfg, calibration["flat_advancement_m"],
                              rollouts_cfg.record_hz)
        for name, path in tqdm(files.items(), desc="dataset", unit="terrain")
    }
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update((rollout_dir / f"{name}{SUFFIX}").read_bytes())
    meta = {"patch": asdict(cfg.patch), "label": asdict(cfg.label),
            "calibration": calibration, "rollouts_sha256": digest.hexdigest()}

    report: dict = {"calibration": calibration, "sets": {}}
    sets = {}
    total = positives = 0  # natural, over every set but train12 (a subset of train60)
    for set_name, names in members.items():
        natural = assemble(set_name, names, per_terrain, meta)
        if len(natural) == 0:
            raise QuadtravError(f"{params}: dataset.sets", f"set '{set_name}' has no labeled "
                                "samples (trials too short for the label window?)")
        patch_set = undersampled(natural, cfg.seed) if cfg.undersamples(set_name) else natural
        if len(patch_set) == 0:
            raise QuadtravError(f"{params}: dataset.balance", f"set '{set_name}' has samples of "
                                "one class only: undersampling would leave none")
        patch_set.save(out_dir / f"{set_name}{SUFFIX}")
        sets[set_name] = patch_set
        report["sets"][set_name] = {**balance_report(patch_set, natural),
                                    "repeatability": repeatability_report(names, per_terrain)}
        if set_name != "train12":
            total, positives = total + len(natural), positives + int(natural.label.sum())
    report["traversable_share"] = round(positives / max(total, 1), 4)
    held = [n for set_name, names in members.items() if set_name != "train12" for n in names]
    report["repeatability"] = repeatability_report(sorted(set(held)), per_terrain)
    report["label_rules"] = compare_rules(
        cfg.label, cfg.rules,
        {set_name: {name: Walked(per_terrain[name]["rollouts"], per_terrain[name]["family"])
                    for name in members[set_name]}
         for set_name in cfg.rules.sets},
        lambda rule: advancement_on(walk, rule, rollouts_cfg.record_hz)["flat_advancement_m"],
        rollouts_cfg.record_hz, cfg.same_patch)
    print(rules_summary(report["label_rules"]))
    for set_name, stats in report["sets"].items():
        if stats["repeatability"]["single"]["pairs"]:
            print(f"dataset: {set_name} {fall_split_summary(stats['repeatability'])}")
        print(f"dataset: {set_name} {pose_matched_summary(stats['repeatability'])}")
    write_json(metrics_file, report)
    first = next(iter(sets.values()))
    save_png(examples_figure(first, cfg.patch), figure_file)
    save_png(repeatability_figure(report), figure_file.parent / "repeatability.png")
    save_png(rules_figure(report["label_rules"]), figure_file.parent / "label_rules.png")
    seconds = time.perf_counter() - started

    with tracking.start_run("dataset", params=flatten({"dataset": asdict(cfg)}),
                            started=began):
        import mlflow

        mlflow.log_metrics(flatten({"calibration": {k: v for k, v in calibration.items()
                                                    if isinstance(v, (int, float))}}))
        for set_name, stats in report["sets"].items():
            mlflow.log_metrics({f"{set_name}.samples": stats["samples"],
                                f"{set_name}.traversable_share": stats["traversable_share"]})
            if stats["repeatability"]["single"]["d"] is not None:  # label repeatability
                mlflow.log_metric(f"{set_name}.label_d", stats["repeatability"]["single"]["d"])
                mlflow.log_metrics({f"{set_name}.label_d_{name}_fell": part["d"]
                                    for name, part in stats["repeatability"]["by_fall"].items()
                                    if part["d"] is not None})
            matched = stats["repeatability"]["pose_matched"]
            if matched["d"] is not None:
                mlflow.log_metrics({f"{set_name}.label_d_pose_matched": matched["d"],
                                    f"{set_name}.pose_matched_coverage": matched["coverage"]})
        mlflow.log_artifact(str(figure_file.parent / "label_rules.png"), artifact_path="figures")
        mlflow.log_metric("wall_s", seconds)
        mlflow.log_artifact(str(metrics_file))
        mlflow.log_artifact(str(figure_file), artifact_path="figures")
    print("dataset: " + ", ".join(
        f"{name} {set_summary(stats)}" for name, stats in report["sets"].items())
        + f" -> {out_dir}/ in {seconds:.0f} s")
    return report


def held_out_set(loaded, params: Path) -> str:
    """The held-out test set's name (``evaluate.test_set``), which no choice may look at."""
    name = OmegaConf.select(loaded, "evaluate.test_set", default=None)
    if not isinstance(name, str) or not name:
        raise QuadtravError(f"{params}: evaluate.test_set", "missing: the dataset stage must "
                            "know the held-out set to keep it out of the label-rule choice")
    return name


def check_rules(cfg: DatasetConfig, params: Path, held_out: str) -> None:
    """One clear error for a label rule or a rule comparison the stage cannot run, or one
    that would look at the held-out set ``held_out``."""
    rules = [("dataset.label", cfg.label)] + [
        (f"dataset.rules.candidates[{i}]", rule) for i, rule in enumerate(cfg.rules.candidates)]
    for key, rule in rules:
        if rule.reference not in REFERENCES:
            raise QuadtravError(f"{params}: {key}.reference",
                                f"must be one of {', '.join(REFERENCES)}, not '{rule.reference}'")
    if held_out in cfg.rules.sets:
        raise QuadtravError(f"{params}: dataset.rules.sets",
                            f"lists the held-out set '{held_out}' (evaluate.test_set): label "
                            "rules are compared on training and validation sets only, so the "
                            "test set chooses nothing")
    missing = [name for name in cfg.rules.sets if name not in cfg.sets]
    if missing or not cfg.rules.sets:
        raise QuadtravError(f"{params}: dataset.rules.sets",
                            f"must be a non-empty subset of dataset.sets {cfg.sets}"
                            + (f" ({', '.join(missing)} is not)" if missing else ""))
    if len(cfg.rules.traversable_range) != 2:
        raise QuadtravError(f"{params}: dataset.rules.traversable_range",
                            "must be [low, high]")


def rules_summary(comparison: dict) -> str:
    """The rule comparison in a few lines: each rule's d and balance on the deciding set."""
    deciding = comparison["decided_on"]
    if not any(e["sets"][deciding]["single"]["pairs"] for e in comparison["rules"]):
        return (f"dataset: label rules not compared: no two walks on the same patch in "
                f"{deciding} (rollouts.repeats is 1?)")
    lines = [f"dataset: label rules on {deciding} (pair disagreement d, traversable share):"]
    for entry in comparison["rules"]:
        score = entry["sets"][deciding]
        mark = "*" if entry["configured"] else " "
        lines.append(f"  {mark} {entry['name']:32s} d {100 * deciding_d(score):5.1f}%  "
                     f"{100 * (score['traversable_share'] or 0):3.0f}% traversable"
                     + ("" if entry["qualifies"] else "  (balance out of range)"))
    best = comparison["best"]
    lines.append(f"dataset: best qualifying rule: {best}"
                 + ("" if comparison["configured_is_best"]
                    else f" (dataset.label is {rule_name_of(comparison)})"))
    return "\n".join(lines)


def rule_name_of(comparison: dict) -> str:
    """The name of the configured rule in a comparison."""
    return next(e["name"] for e in comparison["rules"] if e["configured"])


def set_summary(stats: dict) -> str:
    """``1000 (50% traversable, undersampled from 1600, 31%)``: a set's report in brief."""
    line = f"{stats['samples']} ({100 * stats['traversable_share']:.0f}% traversable"
    if stats["undersampled"]:
        natural = stats["natural"]
        line += (f", undersampled from {natural['samples']}, "
                 f"{100 * natural['traversable_share']:.0f}%")
    return line + ")"


def fall_split_summary(repeatability: dict) -> str:
    """``label d 8.5%: no fall in the window 3.3% of 35,258 pairs (29% of disagreements);
    one walk fell ...; both fell ...``: where a set's d comes from, in brief."""
    words = {"neither": "no fall in the window", "one": "one walk fell",
             "both": "both fell"}
    parts = [f"{words[name]} {100 * part['d']:.1f}% of {part['pairs']:,} pairs "
             f"({100 * part['share_of_disagreements']:.0f}% of disagreements)"
             for name, part in repeatability["by_fall"].items()
             if part["d"] is not None and part["share_of_disagreements"] is not None]
    return f"label d {100 * repeatability['single']['d']:.1f}%: " + "; ".join(parts)


def pose_matched_summary(repeatability: dict) -> str:
    """``pose-matched d 12.0% over the 48% of samples another walk came near (68% of them
    traversable, 61% of the rest)``: the pose-matched diagnostic in brief."""
    matched = repeatability["pose_matched"]
    if matched["d"] is None:
        return "pose-matched d: no two walks crossed the same patch"
    covered, uncovered = matched["covered"], matched["uncovered"]
    rest = ("" if uncovered["traversable_share"] is None
            else f", {100 * uncovered['traversable_share']:.0f}% of the rest")
    return (f"pose-matched d {100 * matched['d']:.1f}% over the {100 * matched['coverage']:.0f}% "
            f"of samples another walk came near ({100 * covered['traversable_share']:.0f}% of "
            f"them traversable{rest})")


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.dataset", __doc__, "dataset.label.window_s=2", run, argv)
