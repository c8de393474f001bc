"""Any heightmap, end to end: rollouts, labels, patches, metrics and maps of one terrain.

    quadtrav evaluate-heightmap FILE... [--out reports/heightmaps] [--model NAME ...]
                                        [--set key=value ...]

Each FILE is a quadtrav heightmap (``quadtrav import-heightmap`` makes one from a PNG or an
array; a generated terrain, ``data/terrains/<set>/<map>.npz``, works as well). It goes
through the same steps as a test terrain in the pipeline, with the same code and config:

1. rollouts (:func:`quadtrav.rollouts.trials.walk_terrain`) with the ``robot`` and
   ``rollouts`` sections. The map seed is the heightmap's ``meta["seed"]`` when it has one
   (generated terrains), else 0: the rollouts stage's own rule, so a pipeline terrain gets
   exactly the trajectories the stage gave it. Seeded, so reruns give the same bytes; a
   ``rollouts.npz`` already made with the same heightmap bytes, robot, rollout config and
   code (the rollouts stage's config hash, over every module this command imports) is
   kept, not simulated again.
2. labels (:func:`quadtrav.dataset.labels.label_samples`) with ``dataset.label`` and the
   flat-ground advancement of ``reports/dataset.json`` (what the dataset stage labeled
   with), unless that report is missing, was made for another commanded speed or label
   window, or an override changes what the calibration depends on (robot, rollout speed,
   yaw rate, record rate, end conditions or seed, label window or warm-up, calibration
   settings): then the calibration (:func:`quadtrav.dataset.calibrate.flat_advancement`)
   runs once here. Patches (:func:`quadtrav.dataset.patches.extract`) with
   ``dataset.patch``, stored as float16 as the dataset stage stores its sets. They are
   evaluated on, so, like the stage's val and test sets, they keep their natural class
   balance: ``dataset.balance`` undersamples training sets only.
3. every classifier: the geometric baseline as the evaluate stage fitted it
   (``data/evaluation/geometric.json``) and each model of ``evaluate.models`` (or
   ``--model``), ``data/models/<model>/best.ckpt``; the metrics of
   :func:`quadtrav.evaluate.stage.evaluate`, the evaluate stage's own function. Its
   interval is a bootstrap over terrains, which on one terrain has zero width; so
   ``ci95`` here is a bootstrap over this terrain's STARTS instead (same resamples, level
   and seed): each seeded start is independent of the others, while the patches of one
   start's walks (its ``rollouts.repeats`` repeats, 20 samples a second along nearly one
   path) are strongly correlated (a bootstrap over patches, or over the repeats of one
   start, would give intervals far too narrow). With one labeled start it has zero width
   too. The labels are the dataset stage's: the majority of the walks on each patch
   (:func:`quadtrav.dataset.repeats.patch_labels`).
4. the traversability map of each classifier at ``evaluate.maps`` headings and stride (in
   heightmap samples, as the maps stage uses it), and the maps figure with the labeled
   samples drawn as ground truth.

Outputs, under ``<out>/<name>/`` (name: the heightmap's ``meta["name"]``, else the file
stem), each written atomically: ``rollouts.npz`` (a :class:`TerrainRollouts`),
``patches.npz`` (a :class:`PatchSet` of one terrain), ``metrics.json`` (per classifier,
under ``classifiers``), ``<classifier>_confusion.png``, ``maps/<classifier>.npz`` and
``maps.png``. Terrains are walked one after another in this process (``rollouts.workers``
does not apply). Every input is checked, and every classifier loaded, before the first
simulation.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf
from tqdm import tqdm

from quadtrav.atomic import write_json
from quadtrav.config import load_params, section
from quadtrav.dataset.calibrate import flat_advancement
from quadtrav.dataset.config import DatasetConfig
from quadtrav.dataset.labels import label_samples
from quadtrav.dataset.patches import extract
from quadtrav.dataset.records import PatchSet
from quadtrav.dataset.repeats import patch_labels
from quadtrav.dataset.stage import METRICS_FILE as DATASET_REPORT
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.classifiers import classifier_files, load_classifier
from quadtrav.evaluate.config import EvaluateConfig, evaluate_config
from quadtrav.evaluate.metrics import bootstrap_intervals, confusion
from quadtrav.evaluate.stage import EVAL_DIR, HEADLINE, MODELS_DIR, _round, evaluate
from quadtrav.heightmap import Heightmap
from quadtrav.progress import GrowingBar
from quadtrav.robot import RobotConfig
from quadtrav.rollouts.config import RolloutsConfig, budget_for
from quadtrav.rollouts.records import TerrainRollouts
from quadtrav.rollouts.stage import code_hash, config_hash, is_done, robot_config
from quadtrav.rollouts.trials import walk_terrain

OUT_DIR = Path("reports/heightmaps")
SET_NAME = "heightmap"
"""The ``set`` recorded in each ``patches.npz``."""
CALIBRATION_INPUTS = (
    "robot", "dataset.calibration", "dataset.label.window_s", "dataset.label.warmup_s",
    "rollouts.seed", "rollouts.speed_mps", "rollouts.yaw_rate", "rollouts.record_hz",
    "rollouts.end",
)
"""Config keys the flat-ground calibration depends on: overriding one (or a key below it)
means the dataset stage's stored calibration no longer applies."""
IMPORT_HINT = "make a heightmap with `quadtrav import-heightmap`"


@dataclass
class Setup:
    """Everything read from the config once, for all heightmaps."""

    params: Path
    robot: RobotConfig
    rollouts: RolloutsConfig
    dataset: DatasetConfig
    evaluate: EvaluateConfig
    code: str
    """The hash of this command's code (:func:`quadtrav.rollouts.stage.code_hash` of this
    module's import closure): what its cached trajectories depend on besides the config."""


@dataclass
class Terrain:
    """One input heightmap, checked, with the name of its output folder."""

    file: Path
    heightmap: Heightmap
    name: str

    @property
    def seed(self) -> int:
        """The map seed of its rollouts: ``meta["seed"]`` if any, else 0 (as the stage)."""
        return int(self.heightmap.meta.get("seed", 0))


# ----------------------------------------------------------------------------- inputs

def load_setup(params: Path, overrides: Sequence[str], models: Sequence[str] | None,
               ) -> Setup:
    """The config sections every step reads; ``models`` replaces ``evaluate.models``."""
    loaded = load_params(params, list(overrides))
    if models is not None:
        OmegaConf.update(loaded, "evaluate.models", list(models), merge=False)
    dataset = section(loaded, "dataset", DatasetConfig, params)
    if dataset.balance not in ("none", "undersample"):
        raise QuadtravError(f"{params}: dataset.balance", "must be 'none' or 'undersample'")
    return Setup(params=params, robot=robot_config(loaded, params),
                 # a heightmap of one's own is in no set: the full budget, no set's share
                 rollouts=budget_for(section(loaded, "rollouts", RolloutsConfig, params)),
                 dataset=dataset, evaluate=evaluate_config(loaded, params),
                 code=code_hash("quadtrav.evaluate.heightmap_eval"))


def load_terrain(path: Path, setup: Setup) -> Terrain:
    """Read a heightmap and check it is large enough for the robot's starts and a patch."""
    path = Path(path)
    try:
        heightmap = Heightmap.load(path)
    except QuadtravError as error:
        raise QuadtravError(error.where, f"{error.problem} ({IMPORT_HINT})") from error
    name = folder_name(heightmap, path)
    width, depth = heightmap.extent
    margin = setup.rollouts.start_margin_m
    if min(width, depth) <= 2 * margin:
        raise QuadtravError(path, f"heightmap is {width:g} x {depth:g} m: too small for the "
                                  f"robot, whose starts keep {margin:g} m from every edge "
                                  "(rollouts.start_margin_m); it needs more than "
                                  f"{2 * margin:g} m each way")
    side = setup.dataset.patch.side_m
    if min(width, depth) < side:
        raise QuadtravError(path, f"heightmap is {width:g} x {depth:g} m: smaller than one "
                                  f"{side:g} m patch (dataset.patch.side_m)")
    return Terrain(path, Heightmap(heightmap.heights, heightmap.resolution,
                                   {**heightmap.meta, "name": name}), name)


def folder_name(heightmap: Heightmap, path: Path) -> str:
    """The heightmap's ``meta["name"]`` if it is a usable folder name, else the file stem."""
    name = str(heightmap.meta.get("name") or "")
    if not name or "/" in name or "\\" in name or name.startswith("."):
        return path.stem
    return name


def load_terrains(files: Sequence[Path], setup: Setup) -> list[Terrain]:
    """Every heightmap, checked, with distinct output folder names."""
    if not files:
        raise QuadtravError("evaluate-heightmap", "no heightmap files given")
    terrains: list[Terrain] = []
    for path in files:
        terrain = load_terrain(Path(path), setup)
        clash = next((t for t in terrains if t.name == terrain.name), None)
        if clash is not None:
            raise QuadtravError(path, f"has the same name '{terrain.name}' as {clash.file}: "
                                      "their outputs would share one folder")
        terrains.append(terrain)
    return terrains


def load_classifiers(setup: Setup, models_dir: Path, eval_dir: Path) -> list[Any]:
    """The geometric baseline and each model, checked against the patch geometry."""
    files = classifier_files(setup.evaluate.models, models_dir, eval_dir)
    return [load_classifier(name, path, setup.dataset.patch) for name, path in files.items()]


# ----------------------------------------------------------------------------- calibration

def stored_calibration(report: Path, setup: Setup, overrides: Sequence[str],
                       ) -> dict[str, Any] | None:
    """The dataset stage's calibration from ``report``, or None where it does not apply:
    no readable report, another commanded speed or label window, or an override of a key
    the calibration depends on (:data:`CALIBRATION_INPUTS`)."""
    keys = [override.partition("=")[0] for override in overrides]
    if any(key == prefix or key.startswith(f"{prefix}.")
           for key in keys for prefix in CALIBRATION_INPUTS):
        return None
    try:
        stored = json.loads(Path(report).read_text())["calibration"]
        float(stored["flat_advancement_m"])
        speed, window = float(stored["commanded_speed_mps"]), float(stored["window_s"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if not (math.isclose(speed, setup.rollouts.speed_mps)
            and math.isclose(window, setup.dataset.label.window_s)):
        return None
    return dict(stored)


def calibration(setup: Setup, report: Path, overrides: Sequence[str],
                progress: bool) -> dict[str, Any]:
    """The flat-ground calibration to label with, and where it came from (``source``)."""
    stored = stored_calibration(report, setup, overrides)
    if stored is not None:
        say(progress, f"flat-ground advancement {stored['flat_advancement_m']:.4f} m "
                      f"(from {report})")
        return {**stored, "source": str(report)}
    say(progress, f"calibrating the flat-ground advancement ({report} missing or made "
                  "for another config)")
    fresh = flat_advancement(setup.robot, setup.rollouts, setup.dataset.label,
                             setup.dataset.calibration)
    say(progress, f"flat-ground advancement {fresh['flat_advancement_m']:.4f} m (calibrated)")
    return {**fresh, "source": "calibrated"}


# ----------------------------------------------------------------------------- steps

def say(progress: bool, line: str) -> None:
    """A progress line on stderr (beside any progress bar), when ``progress``."""
    if progress:
        tqdm.write(f"evaluate-heightmap: {line}", file=sys.stderr)


def rollouts_of(terrain: Terrain, setup: Setup, out_file: Path,
                progress: bool) -> TerrainRollouts:
    """The terrain's trials: kept from ``out_file`` if made with this exact config, else
    walked (seeded) and written there."""
    digest = config_hash(terrain.file, setup.robot, setup.rollouts, setup.code)
    if is_done(out_file, digest):
        say(progress, f"{terrain.name}: rollouts kept ({out_file} has this config)")
        return TerrainRollouts.load(out_file)
    cfg = setup.rollouts
    budget = min(max(cfg.simulated_s_per_map, cfg.trials_per_map * cfg.duration_s),
                 cfg.max_trials_per_map * cfg.duration_s)
    with GrowingBar(total=round(budget, 1), desc=f"rollouts {terrain.name}",
                    disable=not progress, file=sys.stderr,
                    bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim-s [{elapsed}<{remaining}]"
                    ) as bar:
        try:
            rollouts = walk_terrain(terrain.heightmap, setup.robot, cfg, terrain.seed,
                                    progress=lambda seconds: bar.update(round(seconds, 3)))
        except ValueError as exc:  # map too small for the margins, bad record rate
            raise QuadtravError(terrain.file, str(exc)) from exc
        bar.total = bar.n  # fewer seconds than the budget: the bar ends full
    rollouts.meta.update({"config_hash": digest, "map_seed": terrain.seed,
                          "family": terrain.heightmap.meta.get("family", "imported"),
                          "heightmap_file": str(terrain.file)})
    rollouts.save(out_file)
    return rollouts


def labeled_patches(terrain: Terrain, rollouts: TerrainRollouts, setup: Setup,
                    calib: dict[str, Any]) -> tuple[PatchSet, np.ndarray]:
    """The terrain's labeled patches as the dataset stage cuts and stores them, in their
    natural class balance (never undersampled: they are evaluated on), and each patch's
    start, the group of its walk (for the bootstrap)."""
    cfg = setup.dataset
    labels = label_samples(rollouts, cfg.label, float(calib["flat_advancement_m"]),
                           setup.rollouts.record_hz)
    if not len(labels.rows):
        raise QuadtravError(terrain.file, f"no labeled samples in {rollouts.n_trials} trials: "
                                          "each ended (fell, left the map, timed out) before "
                                          "a full label window past the warm-up (map too "
                                          "small, or rollouts.duration_s too short?)")
    kept = patch_labels(rollouts, labels, cfg.same_patch)
    pose = rollouts.pose[labels.rows].astype(np.float64)
    arrays = {
        "patches": extract(terrain.heightmap, pose[:, 0], pose[:, 1], pose[:, 5],
                           cfg.patch).astype(np.float16),
        "label": kept.label, "own": kept.own, "p": kept.p, "walks": kept.walks,
        "advancement": labels.advancement.astype(np.float32),
        "pose": pose[:, [0, 1, 5]].astype(np.float32),
    }
    start = np.asarray(rollouts.group)[rollouts.trial[labels.rows]].astype(np.int64)
    zeros = np.zeros(len(start), np.int16)
    meta = {"set": SET_NAME, "terrains": [terrain.name],
            "families": [str(terrain.heightmap.meta.get("family", "imported"))],
            "patch": asdict(cfg.patch), "label": asdict(cfg.label), "balance": "none",
            "calibration": calib, "heightmap_file": str(terrain.file)}
    return PatchSet(**arrays, terrain=zeros, family=zeros, meta=meta), start


def classifier_metrics(label: np.ndarray, prob: np.ndarray, patches: PatchSet,
                       start: np.ndarray, cfg: EvaluateConfig) -> dict[str, Any]:
    """The evaluate stage's metrics, with ``ci95`` from a bootstrap over starts (see the
    module docstring: the stage's bootstrap over terrains has zero width on one). The
    stage's per-terrain figures are left out: on one terrain they are the headline ones."""
    row, _per_terrain = evaluate(label, prob, patches, cfg)
    boot = cfg.bootstrap
    intervals = bootstrap_intervals(label, prob, start, boot.resamples, boot.level, boot.seed,
                                    cfg.threshold)
    row["ci95"] = {key: {"low": _round(intervals[key][0]), "high": _round(intervals[key][1])}
                   for key in HEADLINE}
    return row


def percent(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.1%}"


def evaluate_terrain(terrain: Terrain, classifiers: list[Any], setup: Setup,
                     calib: dict[str, Any], out_dir: Path, progress: bool) -> dict[str, Any]:
    """Every step for one terrain; writes its folder and returns its ``metrics.json``."""
    from quadtrav.evaluate.figures import confusion_figure
    from quadtrav.figures import save_png
    from quadtrav.maps.compute import traversability_map
    from quadtrav.maps.figure import map_figure, truth_from_dataset

    folder = out_dir / terrain.name
    rollouts = rollouts_of(terrain, setup, folder / "rollouts.npz", progress)
    patches, start = labeled_patches(terrain, rollouts, setup, calib)
    patches.save(folder / "patches.npz")
    say(progress, f"{terrain.name}: {rollouts.n_trials} trials, {len(patches)} labeled "
                  f"patches ({percent(patches.traversable_share)} traversable)")
    cfg = setup.evaluate
    label = patches.label.astype(np.int64)
    results: dict[str, Any] = {}
    maps = []
    for classifier in classifiers:
        prob = np.asarray(classifier.predict(patches.patches), np.float32)
        row = classifier_metrics(label, prob, patches, start, cfg)
        results[classifier.name] = row
        counts = confusion(label, (prob >= cfg.threshold).astype(np.int64))
        save_png(confusion_figure(counts, f"{classifier.name} on {terrain.name}: accuracy "
                                          f"{percent(row['accuracy'])}, FPR "
                                          f"{percent(row['fpr'])}"),
                 folder / f"{classifier.name}_confusion.png")
        tmap = traversability_map(terrain.heightmap, classifier, setup.dataset.patch,
                                  cfg.maps.headings, cfg.maps.stride,
                                  progress=progress)
        tmap.meta.update({"terrain": terrain.name, "heightmap_file": str(terrain.file)})
        tmap.save(folder / "maps" / f"{classifier.name}.npz")
        maps.append(tmap)
        row["map_traversable_share"] = _round(tmap.traversable_share(cfg.threshold))
    truth = truth_from_dataset(patches, terrain.name, folder / "patches.npz")
    save_png(map_figure(terrain.heightmap, maps, truth), folder / "maps.png", dpi=80)
    report = {
        "heightmap": terrain.name, "file": str(terrain.file), "map_seed": terrain.seed,
        "trials": rollouts.n_trials, "rollout_samples": rollouts.n_samples,
        "samples": len(patches), "traversable_share": _round(patches.traversable_share),
        "flat_advancement_m": float(calib["flat_advancement_m"]),
        "calibration_source": calib["source"], "threshold": cfg.threshold,
        "ci95_bootstrap": {"over": "starts", "clusters": int(len(np.unique(start))),
                           "resamples": cfg.bootstrap.resamples,
                           "level": cfg.bootstrap.level, "seed": cfg.bootstrap.seed},
        "classifiers": results,
    }
    write_json(folder / "metrics.json", report)
    return report


def evaluate_heightmaps(files: Sequence[Path], out_dir: Path = OUT_DIR,
                        params: Path = Path("params.yaml"), overrides: Sequence[str] = (),
                        models: Sequence[str] | None = None, progress: bool = True, *,
                        models_dir: Path = MODELS_DIR, eval_dir: Path = EVAL_DIR,
                        dataset_report: Path = DATASET_REPORT) -> dict[str, dict[str, Any]]:
    """Evaluate every classifier on each heightmap of ``files``, end to end (see the module
    docstring); return each heightmap's ``metrics.json`` by its name. ``models`` replaces
    ``evaluate.models``; ``overrides`` are ``key=value`` as for a stage
    (``rollouts.trials_per_map=4``). Bad input is one :class:`QuadtravError`."""
    setup = load_setup(Path(params), overrides, models)
    terrains = load_terrains([Path(f) for f in files], setup)
    classifiers = load_classifiers(setup, Path(models_dir), Path(eval_dir))
    calib = calibration(setup, Path(dataset_report), overrides, progress)
    return {terrain.name: evaluate_terrain(terrain, classifiers, setup, calib, Path(out_dir),
                                           progress)
            for terrain in terrains}


def summary_lines(reports: dict[str, dict[str, Any]], out_dir: Path) -> list[str]:
    """One line per heightmap and classifier: accuracy (interval over starts), FPR, AUC,
    samples."""
    def fmt(value: float | None) -> str:
        return "n/a" if value is None else f"{value:.4f}"

    lines = []
    for name, report in reports.items():
        for classifier, row in report["classifiers"].items():
            ci = row["ci95"]["accuracy"]
            lines.append(f"{name}: {classifier}: accuracy {fmt(row['accuracy'])} "
                         f"[{fmt(ci['low'])}, {fmt(ci['high'])}], FPR {fmt(row['fpr'])}, "
                         f"AUC {fmt(row['auc'])}, {report['samples']} samples "
                         f"({report['trials']} trials) -> {Path(out_dir) / name}/")
    return lines
