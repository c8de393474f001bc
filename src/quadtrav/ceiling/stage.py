"""The ``ceiling`` stage: the approach probe, the label ceiling where the samples are.

    python -m quadtrav.ceiling [--params params.yaml] [key=value ...]

Same-time repeats (the dataset stage's d) pair walks only while they stay in lockstep, so
the hard ground, where walks part ways, barely counts. The probe measures the ceiling where
the samples are instead: for each set of ``ceiling.sets`` it draws ``ceiling.poses`` of the
set's labeled poses (seeded, split evenly over the families; poses whose approach would
start within ``rollouts.start_margin_m`` of the map's edge are not drawn) and walks the
robot ``ceiling.repeats`` times toward each (:mod:`quadtrav.ceiling.walks`). Per pose the
walks that reached it give its success fraction p.

What it measures is the ceiling of **nominal approaches to reachable poses**: a walk is
labeled only where it arrives on the pose's patch after a straight 1.5 m approach at the
commanded speed, and a pose no walk reached has no p. The dataset's labels come from another
process (robots one second after a spawn, robots already stumbling, every pose a walk
crossed), so the CNNs, trained on those, are scored here against the probe's.

Writes ``reports/ceiling.json`` (DVC metrics): per set and per family, every figure over
the same **reached poses** (those with a labeled walk): the Bayes ceiling E[max(p, 1 - p)]
(finite-R corrected, the distribution of p estimated per family,
:mod:`quadtrav.ceiling.estimate`; the pooled and plug-in values beside it), d =
E[2p(1 - p)], the probe's and the dataset's traversable share, and for every classifier
(the geometric baseline and each of ``evaluate.models``) and for always-traversable its
expected accuracy, E[p if it says traversable else 1 - p], with its ECE against p and its
accuracy against the dataset's labels at the same poses. Set-level intervals, and the gap
of the ceiling over each classifier's expected accuracy, come from a paired bootstrap over
terrains (drawn within each family); family-level ones from a bootstrap over poses. The
poses no walk reached are counted apart, with how their walks ended, and the labeled walks'
distance from their pose. Beside them, the dataset stage's same-time and pose-matched d of
the set (``reports/dataset.json``). And ``reports/ceiling.png``. Each terrain's walks are
kept in ``data/ceiling/<set>/<map>.npz`` under a key of what they were walked from, so an
interrupted stage resumes.
"""

from __future__ import annotations

import json
import time
import zlib
from concurrent.futures import as_completed
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from quadtrav import tracking
from quadtrav.atomic import write_bytes, write_json
from quadtrav.ceiling.config import CeilingConfig, ceiling_config
from quadtrav.ceiling.estimate import (
    bayes_ceiling,
    bootstrap,
    calibration_error,
    expected_accuracy,
    pair_disagreement,
    percentile_interval,
    plug_in_ceiling,
    stratified_ceiling,
    terrain_bootstrap,
)
from quadtrav.config import load_params, run_stage, section
from quadtrav.dataset.config import DatasetConfig, LabelConfig, SamePatch
from quadtrav.dataset.records import PatchSet
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.config import evaluate_config
from quadtrav.evaluate.stage import load_set
from quadtrav.fingerprint import code_sha256, file_sha256, fingerprint
from quadtrav.heightmap import Heightmap
from quadtrav.npz import load_npz, npz_bytes
from quadtrav.parallel import available_cores, worker_pool
from quadtrav.rollouts.config import RolloutsConfig
from quadtrav.rollouts.records import END_REASONS
from quadtrav.rollouts.stage import robot_config, section_from_dict, terrains_of

WALKS_MODULE = "quadtrav.ceiling.walks"
"""The code each terrain's walks depend on (with everything it imports)."""
TERRAIN_DIR = Path("data/terrains")
DATA_DIR = Path("data/datasets")
MODELS_DIR = Path("data/models")
EVAL_DIR = Path("data/evaluation")
OUT_DIR = Path("data/ceiling")
DATASET_REPORT = Path("reports/dataset.json")
REPORT = Path("reports/ceiling.json")
FIGURE = Path("reports/ceiling.png")
_ARRAYS = ("target", "start", "phase", "label", "end_reason", "reach_time", "offset")
ALWAYS = "always traversable"
"""The reference classifier that says traversable everywhere."""


def sample_poses(patch_set: PatchSet, heightmaps: dict[str, Heightmap], cfg: CeilingConfig,
                 margin_m: float, seed: list[int]) -> np.ndarray:
    """Sorted rows of ``patch_set``: ``cfg.poses`` split evenly over its families, drawn
    (seeded) from the poses whose approach starts at least ``margin_m`` inside the map."""
    names = patch_set.meta["terrains"]
    x, y, yaw = (patch_set.pose[:, k].astype(np.float64) for k in range(3))
    sx, sy = x - cfg.approach_m * np.cos(yaw), y - cfg.approach_m * np.sin(yaw)
    width = np.array([heightmaps[names[t]].extent[0] for t in range(len(names))])
    depth = np.array([heightmaps[names[t]].extent[1] for t in range(len(names))])
    w, d = width[patch_set.terrain], depth[patch_set.terrain]
    eligible = (sx >= margin_m) & (sx <= w - margin_m) & (sy >= margin_m) & (sy <= d - margin_m)
    families = np.unique(patch_set.family)
    quota = np.full(len(families), cfg.poses // len(families))
    quota[: cfg.poses % len(families)] += 1
    rng = np.random.default_rng(seed)
    chosen = []
    for family, want in zip(families, quota, strict=True):
        rows = np.flatnonzero(eligible & (patch_set.family == family))
        chosen.append(rng.choice(rows, min(want, len(rows)), replace=False))
    return np.sort(np.concatenate(chosen)) if chosen else np.zeros(0, np.int64)


def _probe(job: dict[str, Any]) -> tuple[str, str, dict[str, np.ndarray], float]:
    """Worker: walk one terrain's approaches and write their file."""
    from quadtrav.ceiling.walks import approach_starts, walk_approaches
    from quadtrav.robot import RobotConfig

    heightmap = Heightmap.load(job["heightmap"])
    rollouts = section_from_dict(job["rollouts"])
    targets = np.asarray(job["targets"], np.float64)
    starts, phases, target = approach_starts(
        targets, job["repeats"], job["approach_m"], rollouts.jitter_m, rollouts.jitter_deg,
        job["seed"])
    walked = walk_approaches(heightmap, RobotConfig.from_dict(job["robot"]), rollouts, targets,
                             starts, phases, target, LabelConfig(**job["label"]),
                             job["flat_m"], SamePatch(**job["same_patch"]),
                             job["max_duration_s"])
    arrays = {key: getattr(walked, key) for key in _ARRAYS}
    write_bytes(job["out"], npz_bytes(arrays, {"key": job["key"], "map": heightmap.name,
                                               "simulated_s": walked.simulated_s}))
    return job["set"], job["name"], arrays, walked.simulated_s


def kept(path: Path, key: str) -> dict[str, np.ndarray] | None:
    """A terrain's walks from an earlier run, if they were walked from the same ``key``."""
    if not path.is_file():
        return None
    try:
        arrays, meta = load_npz(path, "ceiling walks", _ARRAYS)
    except QuadtravError:
        return None
    return arrays if meta.get("key") == key else None


def pose_outcomes(arrays: dict[str, np.ndarray], n_targets: int) -> dict[str, np.ndarray]:
    """Per target: successes and labeled walks, walks in all, and those not reached."""
    target, label = arrays["target"], arrays["label"]
    labeled = label >= 0
    wins = (label[labeled] == 1).astype(np.float64)
    return {"successes": np.rint(np.bincount(target[labeled], wins, n_targets)).astype(np.int64),
            "walks": np.bincount(target[labeled], minlength=n_targets),
            "attempts": np.bincount(target, minlength=n_targets),
            "not_reached": np.bincount(target[label == -1], minlength=n_targets)}


def _r(value: float | None, digits: int = 4) -> float | None:
    return None if value is None or not np.isfinite(value) else round(float(value), digits)


def group_report(s: np.ndarray, n: np.ndarray, attempts: np.ndarray,
                 probs: dict[str, np.ndarray], labels: np.ndarray, repeats: int,
                 threshold: float, resamples: int, seed: int) -> dict[str, Any]:
    """Ceiling, d and every classifier's expected accuracy over one group's **reached**
    poses (a labeled walk or more), intervals by a bootstrap over those poses; how many
    poses there were and reached."""
    reached = n > 0
    s, n, labels = s[reached], n[reached], labels[reached]
    probs = {name: prob[reached] for name, prob in probs.items()}

    def interval(statistic, *arrays: np.ndarray) -> list[float | None]:
        return [_r(v) for v in bootstrap(statistic, list(arrays), resamples, seed)]

    classifiers = {}
    for name, prob in {ALWAYS: np.ones(len(s)), **probs}.items():
        says = prob >= threshold
        classifiers[name] = {
            "expected_accuracy": _r(expected_accuracy(says, s, n)),
            "expected_accuracy_interval": interval(
                lambda a, b, c: expected_accuracy(a, b, c), says, s, n),
            "ece": _r(calibration_error(prob, s, n)) if name != ALWAYS else None,
            "label_accuracy": _r(float(np.mean(says == (labels == 1)))) if len(labels)
            else None,
        }
    return {"poses": int(len(reached)), "reached_poses": int(reached.sum()),
            "walks": int(attempts.sum()),
            "reached": _r(n.sum() / attempts.sum()) if attempts.sum() else None,
            "poses_under_half_reached": _r(float(np.mean(n < repeats / 2))) if len(n) else None,
            "ceiling": _r(bayes_ceiling(s, n)),
            "ceiling_interval": interval(bayes_ceiling, s, n),
            "ceiling_plug_in": _r(plug_in_ceiling(s, n)),
            "d": _r(pair_disagreement(s, n)),
            "d_interval": interval(pair_disagreement, s, n),
            "traversable_share": _r(float(s.sum() / n.sum())) if len(n) else None,
            "dataset_traversable_share": _r(float(np.mean(labels == 1))) if len(labels)
            else None,
            "classifiers": classifiers}


def gaps_over_terrains(s: np.ndarray, n: np.ndarray, family: np.ndarray,
                       terrain: np.ndarray, probs: dict[str, np.ndarray], threshold: float,
                       resamples: int, seed: int) -> dict[str, Any]:
    """The per-family ceiling and every classifier's expected accuracy (always-traversable
    among them) over the reached poses, and the ceiling's gap over each, with 95% intervals
    from one paired bootstrap of whole terrains drawn within each family."""
    reached = n > 0
    s, n, family, terrain = s[reached], n[reached], family[reached], terrain[reached]
    says = {ALWAYS: np.ones(len(s), bool),
            **{name: prob[reached] >= threshold for name, prob in probs.items()}}
    names = list(says)

    def statistic(s: np.ndarray, n: np.ndarray, family: np.ndarray, *picks: np.ndarray
                  ) -> list[float]:
        return [stratified_ceiling(s, n, family),
                *(expected_accuracy(pick, s, n) for pick in picks)]

    arrays = [s, n, family, *(says[name] for name in names)]
    point = statistic(*arrays)
    draws = terrain_bootstrap(statistic, arrays, terrain, family, resamples, seed)
    out: dict[str, Any] = {"ceiling": _r(point[0]),
                           "ceiling_interval": [_r(v) for v in percentile_interval(draws[:, 0])],
                           "terrains": int(len(np.unique(terrain))), "classifiers": {}}
    for k, name in enumerate(names, 1):
        out["classifiers"][name] = {
            "expected_accuracy": _r(point[k]),
            "expected_accuracy_interval": [_r(v) for v in percentile_interval(draws[:, k])],
            "gap": _r(point[0] - point[k]),
            "gap_interval": [_r(v) for v in percentile_interval(draws[:, 0] - draws[:, k])]}
    return out


def walk_ends(arrays: dict[str, np.ndarray], n_targets: int) -> np.ndarray:
    """Per target (n_targets, len(END_REASONS)): how its walks that never reached it ended."""
    missed = arrays["label"] == -1
    counts = np.zeros((n_targets, len(END_REASONS)), np.int64)
    np.add.at(counts, (arrays["target"][missed], arrays["end_reason"][missed]), 1)
    return counts


def unreached_report(n: np.ndarray, ends: np.ndarray, mask: np.ndarray) -> dict[str, Any]:
    """Of the poses in ``mask``: those no walk reached (``n == 0``), and how their walks
    ended (``ends``: per pose, :func:`walk_ends`)."""
    never = mask & (n == 0)
    return {"poses": int(never.sum()),
            "walks_by_end": {reason: int(c) for reason, c in
                             zip(END_REASONS, ends[never].sum(axis=0), strict=True)}}


def same_patch_d(report_file: Path, set_name: str) -> dict[str, Any]:
    """The dataset stage's same-time and pose-matched d of a set, where it reported them."""
    try:
        stats = json.loads(report_file.read_text())["sets"][set_name]["repeatability"]
    except (OSError, ValueError, KeyError):
        return {}
    matched = stats.get("pose_matched") or {}
    return {"same_time_d": stats.get("single", {}).get("d"),
            "same_time_d_by_samples": stats.get("single_by_samples"),
            "pose_matched_d": matched.get("d"), "pose_matched_coverage": matched.get("coverage"),
            "families": {f: {"same_time_d": (row.get("single") or {}).get("d"),
                             "pose_matched_d": (row.get("pose_matched") or {}).get("d")}
                         for f, row in stats.get("families", {}).items()}}


def run(params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        terrain_dir: Path = TERRAIN_DIR, data_dir: Path = DATA_DIR,
        models_dir: Path = MODELS_DIR, eval_dir: Path = EVAL_DIR, out_dir: Path = OUT_DIR,
        dataset_report: Path = DATASET_REPORT, report: Path = REPORT,
        figure: Path = FIGURE) -> dict[str, Any]:
    began = time.time()
    loaded = load_params(params, list(overrides or []))
    cfg = ceiling_config(loaded, params)
    rollouts = section(loaded, "rollouts", RolloutsConfig, where=params)
    robot = robot_config(loaded, params)
    dataset = section(loaded, "dataset", DatasetConfig, where=params)
    evaluate = evaluate_config(loaded, params)
    from quadtrav.evaluate.classifiers import classifier_files, load_classifier

    files = classifier_files(list(evaluate.models), models_dir, eval_dir)
    classifiers = {name: load_classifier(name, path, dataset.patch)
                   for name, path in files.items()}
    members, heightmap_files = terrains_of(cfg.sets, terrain_dir)
    code = code_sha256(WALKS_MODULE)
    jobs, sampled, results = [], {}, {}
    for index, set_name in enumerate(cfg.sets):
        set_file = data_dir / f"{set_name}.npz"
        patch_set = load_set(set_file)
        calibration = patch_set.meta.get("calibration", {})
        if "flat_advancement_m" not in calibration or "label" not in patch_set.meta:
            raise QuadtravError(set_file, "has no label settings or flat-ground calibration "
                                          "in its meta (rebuild it with the dataset stage)")
        names = patch_set.meta["terrains"]
        heightmaps = {name: Heightmap.load(heightmap_files[name]) for name in names}
        rows = sample_poses(patch_set, heightmaps, cfg, rollouts.start_margin_m,
                            [cfg.seed, index])
        sampled[set_name] = (patch_set, rows)
        for t, name in enumerate(names):
            mine = rows[patch_set.terrain[rows] == t]
            if not len(mine):
                continue
            targets = patch_set.pose[mine].astype(np.float64)
            job = {"set": set_name, "name": name, "heightmap": str(heightmap_files[name]),
                   "robot": robot.to_dict(), "rollouts": asdict(rollouts),
                   "targets": targets.tolist(), "repeats": cfg.repeats,
                   "approach_m": cfg.approach_m, "max_duration_s": cfg.max_duration_s,
                   "label": dict(patch_set.meta["label"]),
                   "flat_m": float(calibration["flat_advancement_m"]),
                   "same_patch": asdict(dataset.same_patch),
                   "seed": [cfg.seed, zlib.crc32(name.encode())],
                   "out": str(out_dir / set_name / f"{name}.npz")}
            job["key"] = fingerprint({**{k: v for k, v in job.items() if k != "out"},
                                      "heightmap": file_sha256(heightmap_files[name]),
                                      "code": code})
            arrays = kept(Path(job["out"]), job["key"])
            if arrays is None:
                jobs.append(job)
            else:
                results[(set_name, name)] = arrays
    workers = min(cfg.workers or available_cores(), max(len(jobs), 1))
    print(f"ceiling: {sum(len(r) for _, r in sampled.values())} poses on "
          f"{len(jobs) + len(results)} terrains of {', '.join(cfg.sets)}, {cfg.repeats} walks "
          f"each; {len(results)} terrains done before, {len(jobs)} to walk on {workers} "
          "process(es)", flush=True)
    started = time.perf_counter()
    simulated = 0.0
    if jobs:
        with worker_pool(workers) as pool, tqdm(total=len(jobs), unit="terrain",
                                                desc="ceiling") as bar:
            for future in as_completed([pool.submit(_probe, job) for job in jobs]):
                set_name, name, arrays, seconds = future.result()
                results[(set_name, name)] = arrays
                simulated += seconds
                bar.set_postfix_str(f"{simulated:.0f} sim-s, "
                                    f"{simulated / (time.perf_counter() - started):.1f} "
                                    "sim-s per wall-s")
                bar.update()
    wall = time.perf_counter() - started

    summary: dict[str, Any] = {"sets": {}, "repeats": cfg.repeats,
                               "approach_m": cfg.approach_m, "threshold": evaluate.threshold,
                               "measures": "the ceiling of nominal approaches to reachable "
                                           "poses", "poses_counted": "reached"}
    for set_name, (patch_set, rows) in sampled.items():
        s, n, attempts = (np.zeros(len(rows), np.int64) for _ in range(3))
        end_counts = np.zeros(len(END_REASONS), np.int64)
        ends = np.zeros((len(rows), len(END_REASONS)), np.int64)
        offsets = []
        for t, name in enumerate(patch_set.meta["terrains"]):
            where = np.flatnonzero(patch_set.terrain[rows] == t)
            if not len(where):
                continue
            arrays = results[(set_name, name)]
            out = pose_outcomes(arrays, len(where))
            s[where], n[where], attempts[where] = out["successes"], out["walks"], out["attempts"]
            not_reached = arrays["label"] == -1
            end_counts += np.bincount(arrays["end_reason"][not_reached],
                                      minlength=len(END_REASONS))
            offsets.append(arrays["offset"][arrays["label"] >= 0])
            ends[where] = walk_ends(arrays, len(where))
        probs = {name: np.asarray(c.predict(patch_set.patches[rows]), np.float64)
                 for name, c in classifiers.items()}
        labels = patch_set.label[rows]
        families = patch_set.meta["families"]
        family_of, terrain_of = patch_set.family[rows], patch_set.terrain[rows]
        args = (cfg.repeats, evaluate.threshold, cfg.bootstrap, cfg.seed)
        entry = group_report(s, n, attempts, probs, labels, *args)
        entry["ceiling_pooled"] = entry["ceiling"]
        entry["ceiling_pooled_interval"] = entry["ceiling_interval"]
        paired = gaps_over_terrains(s, n, family_of, terrain_of, probs, evaluate.threshold,
                                    cfg.bootstrap, cfg.seed)
        for name, row in paired.pop("classifiers").items():
            entry["classifiers"][name].update(row)
        entry.update(paired)  # the per-family ceiling and its terrain interval
        entry["walks_not_reached_by"] = {
            reason: int(c) for reason, c in zip(END_REASONS, end_counts, strict=True)}
        offset = np.concatenate(offsets) if offsets else np.zeros(0)
        entry["label_offset_m"] = {"mean": _r(float(offset.mean())) if len(offset) else None,
                                   "max": _r(float(offset.max())) if len(offset) else None}
        entry["unreached"] = unreached_report(n, ends, np.ones(len(rows), bool))
        entry["families"] = {}
        for f, family in enumerate(families):
            mask = family_of == f
            if mask.any():
                entry["families"][family] = {
                    **group_report(s[mask], n[mask], attempts[mask],
                                   {k: v[mask] for k, v in probs.items()}, labels[mask],
                                   *args),
                    "unreached": unreached_report(n, ends, mask)}
        entry["dataset"] = same_patch_d(dataset_report, set_name)
        summary["sets"][set_name] = entry
        write_bytes(out_dir / f"{set_name}_poses.npz", npz_bytes(
            {"row": rows, "successes": s, "walks": n, "attempts": attempts,
             **{f"prob_{k}": v.astype(np.float32) for k, v in probs.items()}},
            {"set": set_name}))
    summary["wall_s"] = round(wall, 1)
    summary["simulated_s"] = round(simulated, 1)
    write_json(report, summary)
    from quadtrav.ceiling.figure import ceiling_figure
    from quadtrav.figures import save_png

    save_png(ceiling_figure(summary), figure)
    with tracking.start_run("ceiling", params={"sets": ",".join(cfg.sets),
                                               "poses": cfg.poses, "repeats": cfg.repeats},
                            started=began):
        import mlflow

        for set_name, entry in summary["sets"].items():
            mlflow.log_metrics({f"{set_name}.{key}": entry[key]
                                for key in ("ceiling", "d", "reached") if entry[key] is not None})
            mlflow.log_metrics({f"{set_name}.{name}.expected_accuracy": row["expected_accuracy"]
                                for name, row in entry["classifiers"].items()
                                if row["expected_accuracy"] is not None})
        mlflow.log_metric("wall_s", wall)
        mlflow.log_artifact(str(report))
        mlflow.log_artifact(str(figure))
    for set_name, entry in summary["sets"].items():
        low, high = entry["ceiling_interval"]
        accuracies = ", ".join(f"{name} {100 * row['expected_accuracy']:.1f}%"
                               for name, row in entry["classifiers"].items()
                               if row["expected_accuracy"] is not None)
        print(f"ceiling: {set_name}: {entry['poses']} poses, {100 * (entry['reached'] or 0):.0f}% "
              f"of walks reached theirs; ceiling {100 * (entry['ceiling'] or 0):.1f}% "
              f"[{100 * (low or 0):.1f}, {100 * (high or 0):.1f}], d "
              f"{100 * (entry['d'] or 0):.1f}%; expected accuracy: {accuracies}")
    print(f"ceiling: {simulated:.0f} sim-s in {wall:.0f} s -> {report}, {figure}")
    return summary


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.ceiling", __doc__, "ceiling.sets=[val]", run, argv)
