"""The ``study`` stage: which input and training recipe bring the CNNs closest to the labels.

    python -m quadtrav.study [--params params.yaml] [study.key=value ...]

Every lever of ``study.levers`` (a whole recipe: patch geometry, mirror augmentation, hard or
soft targets, learning-rate schedule, weight decay) trains each architecture of
``study.setups`` (the paper's: the shallow CNN with Adadelta on train12, the deep one with
Adam on train60) once per seed, under one budget (``study.max_samples`` in epochs of
``study.epoch_samples``, early stopping after ``study.patience``), through
:func:`quadtrav.train.stage.train_model`. Patches are cut afresh at the lever's geometry
(:mod:`quadtrav.study.recut`; levers of one geometry are trained one after another, so each
geometry is cut once). Each trained seed is scored on the held-out test set too, but
nothing is chosen there: a lever **wins** for an architecture when its mean best
validation accuracy beats the reference lever's by more than the larger of the two seed
standard deviations, and **loses** when it falls short by as much (:func:`verdict`). The
levers to adopt are those that win for one architecture and lose for none.

Writes, under ``data/study/<lever>/<setup>/`` (kept while the stage runs, so an interrupted
study resumes): each seed's checkpoint, metrics, curves, test figures and, last, its
``.config.json`` (what it was trained from: the recipe, the sha256 of the labels, poses and
heights the patches were cut from, the hash of the code); a seed whose ``.config.json``
matches is not trained again. Then ``reports/study/study.json`` (DVC metrics: per lever and
architecture, the validation and test figures over seeds, the gain and verdict), a figure
per lever (``reports/study/figures/<lever>.png``: its seeds beside the reference's, and the mean
validation curves) and ``reports/study/figures/study.png`` (every lever's validation gain).

Each seed is one MLflow run ``study-<lever>-<setup>-s<seed>`` tagged ``study``, ``lever``,
``setup``; its test figures are logged to it as ``test_*``.
"""

from __future__ import annotations

import copy
import csv
import json
import statistics
from dataclasses import asdict
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from quadtrav import tracking
from quadtrav.atomic import write_json
from quadtrav.config import load_params, run_stage_work, stage_parser
from quadtrav.dataset.config import PatchConfig
from quadtrav.dataset.records import PatchSet
from quadtrav.errors import QuadtravError
from quadtrav.fingerprint import code_sha256
from quadtrav.study.config import StudyConfig, study_config
from quadtrav.study.recut import recut, source_sha256

STAGE_MODULE = "quadtrav.study.__main__"
DATA_DIR = Path("data/datasets")
TERRAIN_DIR = Path("data/terrains")
OUT_DIR = Path("data/study")
REPORT_FILE = Path("reports/study/study.json")
FIGURE_DIR = Path("reports/study/figures")
TEST_KEYS = ("accuracy", "auc", "fpr", "balanced_accuracy")


def seed_config(cfg: Any, study: StudyConfig, lever: str, setup: str, seed: int) -> Any:
    """The whole config one seed of a lever and architecture trains from."""
    cfg = copy.deepcopy(cfg)
    spec, recipe = study.setups[setup], study.levers[lever]
    patch = study.patch_of(lever)
    model = cfg.models[spec.model]
    model.train_set = spec.train_set
    model.patch_size = patch.size
    optimizer = OmegaConf.to_container(cfg.optimizers[spec.optimizer], resolve=True)
    assert isinstance(optimizer, dict)
    model.optimizer = {**optimizer, "weight_decay": recipe.weight_decay}
    cfg.train.merge_with({"seed": seed, "max_samples": study.max_samples,
                          "epoch_samples": study.epoch_samples, "patience": study.patience,
                          "mirror": recipe.mirror, "target": recipe.target,
                          "schedule": recipe.schedule})
    return cfg


class SetCache:
    """The dataset files, read once, and their samples cut at one geometry at a time."""

    def __init__(self, data_dir: Path, terrain_dir: Path):
        self.data_dir, self.terrain_dir = data_dir, terrain_dir
        self._files: dict[str, PatchSet] = {}
        self._sources: dict[str, str] = {}
        self._cut: dict[str, PatchSet] = {}
        self._geometry: PatchConfig | None = None

    def path(self, name: str) -> Path:
        return self.data_dir / f"{name}.npz"

    def file(self, name: str) -> PatchSet:
        if name not in self._files:
            path = self.path(name)
            if not path.is_file():
                raise QuadtravError(path, "no such dataset file (run `dvc repro dataset`)")
            self._files[name] = PatchSet.load(path)
        return self._files[name]

    def source(self, name: str) -> str:
        if name not in self._sources:
            self._sources[name] = source_sha256(self.file(name), self.path(name),
                                                self.terrain_dir)
        return self._sources[name]

    def cut(self, name: str, patch: PatchConfig) -> PatchSet:
        if patch != self._geometry:
            self._cut.clear()
            self._geometry = patch
        if name not in self._cut:
            print(f"study: cutting {name} at {patch.size} x {patch.size} over "
                  f"{patch.side_m:g} m, centre {patch.ahead_m:g} m ahead", flush=True)
            self._cut[name] = recut(self.file(name), self.path(name), patch, self.terrain_dir)
        return self._cut[name]


def fingerprint(cfg: Any, study: StudyConfig, lever: str, setup: str,
                sets: SetCache) -> dict[str, Any]:
    """What one seed's result depends on (its ``.config.json``)."""
    spec = study.setups[setup]
    names = (spec.train_set, cfg.train.val_set, study.test_set)
    return {"lever": {**asdict(study.levers[lever]), "patch": asdict(study.patch_of(lever))},
            "model": OmegaConf.to_container(cfg.models[spec.model], resolve=True),
            "train": OmegaConf.to_container(cfg.train, resolve=True),
            "threshold": study.threshold,
            "data": {name: sets.source(name) for name in names},
            "code": code_sha256(STAGE_MODULE)}


def train_seed(cfg: Any, study: StudyConfig, lever: str, setup: str, seed: int,
               params: Path, sets: SetCache, out: Path) -> None:
    """Train one seed, score it on the test set and mark it complete (``.config.json``)."""
    from quadtrav.evaluate.classifiers import CNNClassifier
    from quadtrav.evaluate.metrics import classification_metrics
    from quadtrav.train.checkpoint import load_checkpoint
    from quadtrav.train.patches import patch_tensors
    from quadtrav.train.stage import TrainingData, train_model

    spec, patch = study.setups[setup], study.patch_of(lever)
    config_file = out / f"s{seed}.config.json"
    config_file.unlink(missing_ok=True)
    wanted = fingerprint(cfg, study, lever, setup, sets)
    train_name, val_name = spec.train_set, cfg.train.val_set
    data = TrainingData(
        patch_tensors(sets.cut(train_name, patch), sets.path(train_name), patch.size),
        patch_tensors(sets.cut(val_name, patch), sets.path(val_name), patch.size),
        {"train": sets.source(train_name), "val": sets.source(val_name)})
    train_model(cfg, spec.model, params, str(params), name=f"s{seed}",
                run_label=f"study-{lever}-{setup}-s{seed}",
                extra_tags={"study": "1", "lever": lever, "setup": setup},
                models_dir=out, reports_dir=out, data=data)
    test = sets.cut(study.test_set, patch)
    classifier = CNNClassifier(net=load_checkpoint(out / f"s{seed}" / "best.ckpt"),
                               name=f"{lever}-{setup}")
    metrics = classification_metrics(test.label, classifier.predict(test.patches),
                                      study.threshold)
    scored = {key: round(metrics[key], 6) for key in TEST_KEYS}
    write_json(out / f"s{seed}.test.json", {**scored, "samples": len(test)})
    with tracking.resume_run(out / f"s{seed}" / "run.json", extend=True) as run:
        if run is not None:
            import mlflow

            mlflow.log_metrics({f"test_{key}": value for key, value in scored.items()})
    write_json(config_file, wanted)


def _done(out: Path, seed: int, wanted: dict[str, Any]) -> bool:
    files = [out / f"s{seed}{suffix}" for suffix in (".config.json", ".json", ".test.json")]
    if not all(file.is_file() for file in files):
        return False
    try:
        return json.loads(files[0].read_text()) == wanted
    except (OSError, ValueError):
        return False


def run(params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        data_dir: Path = DATA_DIR, terrain_dir: Path = TERRAIN_DIR, out_dir: Path = OUT_DIR,
        report_file: Path = REPORT_FILE, figure_dir: Path = FIGURE_DIR) -> dict[str, Any]:
    loaded = load_params(params, list(overrides or []))
    study = study_config(loaded, params)
    sets = SetCache(data_dir, terrain_dir)
    jobs = [(lever, setup, seed) for lever in study.by_geometry() for setup in study.setups
            for seed in study.seeds]
    for index, (lever, setup, seed) in enumerate(jobs, 1):
        cfg = seed_config(loaded, study, lever, setup, seed)
        out = out_dir / lever / setup
        where = f"study {lever} {setup}: seed {seed} ({index}/{len(jobs)})"
        if _done(out, seed, fingerprint(cfg, study, lever, setup, sets)):
            print(f"{where} done before, kept", flush=True)
            continue
        print(where, flush=True)
        train_seed(cfg, study, lever, setup, seed, params, sets, out)
    report = summarise(study, out_dir)
    write_json(report_file, report)
    from quadtrav.figures import save_png
    from quadtrav.study.figure import lever_figure, study_figure

    for lever in study.levers:
        if lever != study.reference:
            save_png(lever_figure(report, lever, out_dir), figure_dir / f"{lever}.png")
    save_png(study_figure(report), figure_dir / "study.png")
    adopt = report["adopt"]
    print(f"study: {len(jobs)} trainings -> {report_file}, figures in {figure_dir}/; levers "
          f"that win on val: {', '.join(adopt) if adopt else 'none'}")
    return report


def _spread(values: list[float]) -> float:
    return statistics.stdev(values) if len(values) > 1 else 0.0


def _over_seeds(rows: list[dict[str, float]], keys: tuple[str, ...]) -> dict[str, Any]:
    return {key: {"mean": round(statistics.fmean(row[key] for row in rows), 6),
                  "std": round(_spread([row[key] for row in rows]), 6)} for key in keys}


def verdict(reference: list[float], lever: list[float]) -> tuple[float, float, str]:
    """The lever's mean gain over the reference, the larger of the two seed standard
    deviations, and 'wins' (gain above it), 'loses' (below minus it) or 'ties'; with a
    single seed on either side there is no spread to judge by: 'one seed'."""
    gain = statistics.fmean(lever) - statistics.fmean(reference)
    spread = max(_spread(reference), _spread(lever))
    if min(len(reference), len(lever)) < 2:
        return gain, spread, "one seed"
    word = "wins" if gain > spread else "loses" if gain < -spread else "ties"
    return gain, spread, word


def summarise(study: StudyConfig, out_dir: Path) -> dict[str, Any]:
    """Per lever and architecture: validation and test figures over seeds, and each
    lever's gain over the reference on validation with its verdict."""
    levers: dict[str, Any] = {}
    for lever, recipe in study.levers.items():
        levers[lever] = {"about": recipe.about, "patch": asdict(study.patch_of(lever)),
                         "setups": {}}
        for setup in study.setups:
            out = out_dir / lever / setup
            train = [json.loads((out / f"s{seed}.json").read_text()) for seed in study.seeds]
            test = [json.loads((out / f"s{seed}.test.json").read_text())
                    for seed in study.seeds]
            levers[lever]["setups"][setup] = {
                "val": {"per_seed": [row["best_val_acc"] for row in train],
                        **_over_seeds(train, ("best_val_acc", "best_epoch", "wall_s"))},
                "test": {"per_seed": test, **_over_seeds(test, TEST_KEYS)},
            }
    adopt = []
    for lever, entry in levers.items():
        if lever == study.reference:
            continue
        words = []
        for setup, result in entry["setups"].items():
            reference = levers[study.reference]["setups"][setup]["val"]["per_seed"]
            gain, spread, word = verdict(reference, result["val"]["per_seed"])
            result["gain_val"] = {"gain": round(gain, 6), "spread": round(spread, 6),
                                  "verdict": word}
            words.append(word)
        if "wins" in words and "loses" not in words:
            adopt.append(lever)
    return {"reference": study.reference, "seeds": study.seeds,
            "setups": {name: asdict(spec) for name, spec in study.setups.items()},
            "budget": {"max_samples": study.max_samples, "epoch_samples": study.epoch_samples,
                       "patience": study.patience},
            "test_set": study.test_set, "threshold": study.threshold,
            "levers": levers, "adopt": adopt}


def mean_curve(out: Path, seeds: list[int]) -> list[tuple[int, float]]:
    """The validation accuracy by epoch, averaged over the seeds that reached the epoch."""
    by_epoch: dict[int, list[float]] = {}
    for seed in seeds:
        with (out / f"s{seed}_curves.csv").open(newline="") as handle:
            for row in csv.DictReader(handle):
                by_epoch.setdefault(int(row["epoch"]), []).append(float(row["val_acc"]))
    return [(epoch, statistics.fmean(values)) for epoch, values in sorted(by_epoch.items())]


def main(argv: list[str] | None = None) -> None:
    parser = stage_parser("python -m quadtrav.study", __doc__, "study.seeds=[0]")
    args = parser.parse_args(argv)
    run_stage_work(lambda: run(args.params, args.overrides))
