"""The ``arrival`` stage: how much of the label noise is the robot's state, not the terrain.

    python -m quadtrav.arrival [--params params.yaml] [key=value ...]

Every labeled sample of each set of ``arrival.sets`` is put in the state the robot was in as
it reached the patch (:mod:`quadtrav.arrival.state`): ``nominal`` (it advanced at least
``arrival.min_advance_share`` of the flat-ground rate over the second before, its roll
within ``arrival.max_roll_deg``) or one of the rest: ``warm-up`` (that second reaches into
the warm-up after the spawn), ``slow`` (stuck, stumbling), ``tilted``. The two thresholds
are read off the validation set by the rule of ``arrival.choice`` (how the robot walks
where the ground is flat) and written in the config; the report gives the rule's values on
that set beside the configured ones.

Per set, state and family: the share of samples, their traversable share, and the
pose-matched d of the dataset (:func:`quadtrav.dataset.repeats.pose_matched`: the share of
other walks over the same patch whose own outcome differs) with its coverage. On
``evaluate.test_set`` also every classifier's accuracy, AUC and FPR
(``data/evaluation/predictions.npz``) per state, and per family for nominal against the
rest: what a patch classifier can do where the arrival is nominal.

Writes ``reports/arrival.json`` (DVC metrics) and ``reports/arrival.png``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from quadtrav import tracking
from quadtrav.arrival.config import ArrivalConfig, arrival_config
from quadtrav.arrival.state import STATES, arrivals, flat_ground_thresholds, states
from quadtrav.atomic import write_json
from quadtrav.config import load_params, run_stage, section
from quadtrav.dataset.config import DatasetConfig, LabelConfig
from quadtrav.dataset.labels import label_samples
from quadtrav.dataset.records import PatchSet
from quadtrav.dataset.repeats import pose_matched
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.config import evaluate_config
from quadtrav.evaluate.metrics import classification_metrics
from quadtrav.heightmap import SUFFIX
from quadtrav.npz import load_npz
from quadtrav.rollouts.config import RolloutsConfig
from quadtrav.rollouts.records import TerrainRollouts

DATA_DIR = Path("data/datasets")
ROLLOUT_DIR = Path("data/rollouts")
PREDICTIONS = Path("data/evaluation/predictions.npz")
REPORT = Path("reports/arrival.json")
FIGURE = Path("reports/arrival.png")
REST = "rest"
"""Every sample not ``nominal``."""


def set_arrivals(patch_set: PatchSet, set_file: Path, rollout_dir: Path, dataset: DatasetConfig,
                 cfg: ArrivalConfig, record_hz: float) -> dict[str, np.ndarray]:
    """Per sample of a set, in its order: the advance share and roll as it arrived, whether
    that reaches into the warm-up, and the pose-matched neighbours and disagreements of its
    own outcome. The samples are found again by labeling each terrain's rollouts with the
    set's own rule; a set cut from other rollouts is one error."""
    meta = patch_set.meta
    if "label" not in meta or "flat_advancement_m" not in meta.get("calibration", {}):
        raise QuadtravError(set_file, "has no label settings or flat-ground calibration in "
                                      "its meta (rebuild it with the dataset stage)")
    label = LabelConfig(**meta["label"])
    flat_m = float(meta["calibration"]["flat_advancement_m"])
    share, roll, warmup = (np.zeros(len(patch_set)) for _ in range(3))
    neighbours, disagree = (np.zeros(len(patch_set), np.int64) for _ in range(2))
    for t, name in enumerate(meta["terrains"]):
        mine = np.flatnonzero(patch_set.terrain == t)
        rollouts = TerrainRollouts.load(rollout_dir / f"{name}{SUFFIX}")
        labels = label_samples(rollouts, label, flat_m, record_hz)
        pose = rollouts.pose[labels.rows][:, [0, 1, 5]].astype(np.float32)
        if len(labels.rows) != len(mine) or not np.array_equal(pose, patch_set.pose[mine]):
            raise QuadtravError(set_file, f"its samples of {name} are not the labeled samples "
                                          f"of {rollout_dir / (name + SUFFIX)} (rebuilt from "
                                          "other rollouts? run `dvc repro dataset`)")
        outcome = np.full(rollouts.n_samples, -1, np.int8)
        outcome[labels.rows] = labels.label
        arrival = arrivals(rollouts, labels.rows, cfg.lookback_s, label.warmup_s,
                           flat_m / label.window_s, record_hz)
        matched = pose_matched(rollouts, outcome, dataset.same_patch, labels.rows)
        share[mine], roll[mine], warmup[mine] = (arrival.advance_share, arrival.roll_deg,
                                                 arrival.warmup)
        neighbours[mine], disagree[mine] = matched.neighbours, matched.disagree
    return {"advance_share": share, "roll_deg": roll, "warmup": warmup.astype(bool),
            "neighbours": neighbours, "disagree": disagree}


def chosen_on(patch_set: PatchSet, found: dict[str, np.ndarray], cfg: ArrivalConfig
              ) -> dict[str, Any]:
    """The thresholds the choice rule reads off one set: how the robot walks on its flat
    patches (every height within ``choice.flat_m``), past the warm-up."""
    flat = np.abs(patch_set.patches).reshape(len(patch_set), -1).max(axis=1) \
        <= cfg.choice.flat_m
    flat &= ~found["warmup"]
    values = flat_ground_thresholds(found["advance_share"][flat], found["roll_deg"][flat],
                                    cfg.choice.advance_quantile, cfg.choice.roll_quantile)
    return {**{k: None if v is None else round(v, 3) for k, v in values.items()},
            "flat_samples": int(flat.sum())}


def group_figures(mask: np.ndarray, total: int, label: np.ndarray, found: dict[str, np.ndarray],
                  probs: dict[str, np.ndarray], threshold: float) -> dict[str, Any]:
    """One group's share of the samples, traversable share, pose-matched d and coverage,
    and each classifier's accuracy, AUC and FPR there."""
    covered = mask & (found["neighbours"] > 0)
    d = (found["disagree"][covered] / found["neighbours"][covered]).mean() if covered.any() \
        else np.nan
    out: dict[str, Any] = {
        "samples": int(mask.sum()), "share": _r(mask.sum() / total) if total else None,
        "traversable_share": _r(label[mask].mean()) if mask.any() else None,
        "pose_matched_d": _r(d), "pose_matched_coverage": _r(covered.sum() / mask.sum())
        if mask.any() else None}
    if probs:
        out["classifiers"] = {name: ({k: _r(v) for k, v in classification_metrics(
            label[mask], prob[mask], threshold).items() if k in ("accuracy", "auc", "fpr")}
                                     if mask.any() else None)
                              for name, prob in probs.items()}
    return out


def _r(value: Any, digits: int = 4) -> float | None:
    value = float(value)
    return round(value, digits) if np.isfinite(value) else None


def set_report(patch_set: PatchSet, found: dict[str, np.ndarray], state: np.ndarray,
               probs: dict[str, np.ndarray], threshold: float) -> dict[str, Any]:
    """Per state (and the rest), and per family for each, the group figures."""
    label = patch_set.label.astype(np.int64)
    groups = {name: state == k for k, name in enumerate(STATES)}
    groups = {"nominal": groups["nominal"], REST: ~groups["nominal"],
              **{k: v for k, v in groups.items() if k != "nominal"}}
    total = len(label)
    out: dict[str, Any] = {
        "samples": total,
        "states": {name: group_figures(mask, total, label, found, probs, threshold)
                   for name, mask in groups.items()},
        "all": group_figures(np.ones(total, bool), total, label, found, probs, threshold),
        "families": {}}
    for f, family in enumerate(patch_set.meta["families"]):
        inside = patch_set.family == f
        if inside.any():
            out["families"][family] = {
                name: group_figures(inside & groups[name], int(inside.sum()), label, found,
                                    probs, threshold) for name in ("nominal", REST)}
    return out


def test_probabilities(path: Path, patch_set: PatchSet, test_set: str) -> dict[str, np.ndarray]:
    """Each classifier's P(traversable) per test sample, checked to be of this test set."""
    _, meta = load_npz(path, "predictions", ("label",), missing_hint=" (run `dvc repro "
                                                                       "evaluate`)")
    names = list(meta.get("classifiers", []))
    arrays, _ = load_npz(path, "predictions", ("label", *(f"prob_{n}" for n in names)))
    if meta.get("set") != test_set or len(arrays["label"]) != len(patch_set) or \
            not np.array_equal(arrays["label"], patch_set.label):
        raise QuadtravError(path, f"holds predictions of another set than {test_set}'s "
                                  "current samples (run `dvc repro evaluate`)")
    return {name: np.asarray(arrays[f"prob_{name}"], np.float64) for name in names}


def run(params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        data_dir: Path = DATA_DIR, rollout_dir: Path = ROLLOUT_DIR,
        predictions: Path = PREDICTIONS, report: Path = REPORT,
        figure: Path = FIGURE) -> dict[str, Any]:
    began = time.time()
    loaded = load_params(params, list(overrides or []))
    cfg = arrival_config(loaded, params)
    dataset = section(loaded, "dataset", DatasetConfig, where=params)
    record_hz = section(loaded, "rollouts", RolloutsConfig, where=params).record_hz
    evaluate = evaluate_config(loaded, params)
    sets = list(dict.fromkeys([cfg.choice.set, *cfg.sets]))
    result: dict[str, Any] = {
        "lookback_s": cfg.lookback_s,
        "thresholds": {"min_advance_share": cfg.min_advance_share,
                       "max_roll_deg": cfg.max_roll_deg},
        "choice": {"set": cfg.choice.set, "flat_m": cfg.choice.flat_m,
                   "advance_quantile": cfg.choice.advance_quantile,
                   "roll_quantile": cfg.choice.roll_quantile},
        "sets": {}}
    for set_name in sets:
        set_file = data_dir / f"{set_name}.npz"
        patch_set = PatchSet.load(set_file)
        print(f"arrival: {set_name}: {len(patch_set):,} samples on "
              f"{len(patch_set.meta['terrains'])} terrains", flush=True)
        found = set_arrivals(patch_set, set_file, rollout_dir, dataset, cfg, record_hz)
        if set_name == cfg.choice.set:
            result["choice"]["values"] = chosen_on(patch_set, found, cfg)
        if set_name not in cfg.sets:
            continue
        state = states_of(found, cfg)
        probs = test_probabilities(predictions, patch_set, set_name) \
            if set_name == evaluate.test_set else {}
        result["sets"][set_name] = set_report(patch_set, found, state, probs,
                                              evaluate.threshold)
    write_json(report, result)
    from quadtrav.arrival.figure import arrival_figure
    from quadtrav.figures import save_png

    save_png(arrival_figure(result, evaluate.test_set), figure)
    with tracking.start_run("arrival", params={"min_advance_share": cfg.min_advance_share,
                                               "max_roll_deg": cfg.max_roll_deg,
                                               "lookback_s": cfg.lookback_s}, started=began):
        import mlflow

        mlflow.log_metrics({f"{set_name}.{state}.{key}": row[key]
                            for set_name, entry in result["sets"].items()
                            for state, row in entry["states"].items()
                            for key in ("share", "pose_matched_d") if row[key] is not None})
        mlflow.log_artifact(str(report))
        mlflow.log_artifact(str(figure))
    for set_name, entry in result["sets"].items():
        nominal, rest = entry["states"]["nominal"], entry["states"][REST]
        print(f"arrival: {set_name}: nominal {100 * nominal['share']:.0f}% of samples, "
              f"pose-matched d {_pct(nominal['pose_matched_d'])} against "
              f"{_pct(rest['pose_matched_d'])} for the rest")
    print(f"arrival: -> {report}, {figure}")
    return result


def states_of(found: dict[str, np.ndarray], cfg: ArrivalConfig) -> np.ndarray:
    from quadtrav.arrival.state import Arrival

    return states(Arrival(found["advance_share"], found["roll_deg"], found["warmup"]),
                  cfg.min_advance_share, cfg.max_roll_deg)


def _pct(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.1f}%"


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.arrival", __doc__, "arrival.min_advance_share=0.6", run,
              argv)
