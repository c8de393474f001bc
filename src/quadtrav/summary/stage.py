"""The ``summary`` stage: the result at a glance, from the reports the other stages wrote.

    python -m quadtrav.summary [--params params.yaml]

Reads ``reports/metrics/<model>.json`` (the headline models on the test set),
``reports/protocols_long/protocols.json`` (the paper's setups under each evaluation
protocol, every run to its own plateau by the long curves' budget rule, with the memorizer:
the kept report of the profile ``profiles/protocols_long/``, which the default pipeline
reads as committed, never runs), ``reports/ceiling.json`` (the
approach probe's ceiling of nominal approaches to reachable test poses, and each model's
paired gap to it), ``reports/arrival.json`` (label noise by arrival state) and
``reports/navigation.json`` (closed-loop success per map source), and writes
``reports/summary.json`` (DVC metrics: what the README's tables are rendered from,
``quadtrav docs``) and ``reports/summary.png``: the paper's accuracy beside ours per model
and protocol, the memorizer and the label ceiling, and navigation success per source. It
computes nothing new: every figure is copied from the report named beside it.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from quadtrav import tracking
from quadtrav.atomic import write_json
from quadtrav.config import run_stage
from quadtrav.errors import QuadtravError

REPORTS_DIR = Path("reports")
MODELS = ("baseline", "improved")
PROTOCOLS = ("terrains", "trajectories", "patches", "patches_test_as_val")
"""The protocols shown, ours first."""
PROTOCOLS_REPORT = Path("protocols_long/protocols.json")
"""The protocols' verdict: the long curves' kept report (its runs to their plateaus under a
patience of two passes), not the pipeline's short-budget ``protocols.json``."""


def _read(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise QuadtravError(path, "no such report (run `dvc repro` up to the stage that "
                                  "writes it)")
    try:
        return json.loads(path.read_text())
    except ValueError as error:
        raise QuadtravError(path, f"not JSON ({error})") from error


def _need(report: dict[str, Any], path: Path, *keys: str) -> Any:
    value: Any = report
    for depth, key in enumerate(keys):
        if not isinstance(value, dict) or key not in value:
            raise QuadtravError(path, f"no {'.'.join(keys[:depth + 1])} (written by an older "
                                      "stage? run `dvc repro`)")
        value = value[key]
    return value


def summarise(reports_dir: Path = REPORTS_DIR) -> dict[str, Any]:
    """The headline figures, each copied from its report (fractions, not percentages)."""
    protocols_file = reports_dir / PROTOCOLS_REPORT
    ceiling_file = reports_dir / "ceiling.json"
    arrival_file = reports_dir / "arrival.json"
    navigation_file = reports_dir / "navigation.json"
    protocols = _read(protocols_file)
    ceiling = _need(_read(ceiling_file), ceiling_file, "sets", "test")
    arrival = _read(arrival_file)
    navigation = _read(navigation_file)
    test_states = _need(arrival, arrival_file, "sets", "test", "states")
    models: dict[str, Any] = {}
    metrics_of: dict[str, dict[str, Any]] = {}
    for model in MODELS:
        metrics_file = reports_dir / "metrics" / f"{model}.json"
        metrics = metrics_of[model] = _read(metrics_file)
        setup = _need(protocols, protocols_file, "setups", model)
        probe = _need(ceiling, ceiling_file, "classifiers", model)
        models[model] = {
            "paper_accuracy": _need(protocols, protocols_file, "paper", model),
            "train_set": setup["train_set"],
            "test_accuracy": _need(metrics, metrics_file, "accuracy"),
            "test_accuracy_interval": [metrics["ci95"]["accuracy"]["low"],
                                       metrics["ci95"]["accuracy"]["high"]],
            "test_auc": _need(metrics, metrics_file, "auc"),
            "test_fpr": _need(metrics, metrics_file, "fpr"),
            "probe": {key: _need(probe, ceiling_file, key)
                      for key in ("expected_accuracy", "gap", "gap_interval",
                                  "label_accuracy")},
            "arrival_accuracy": {
                state: _need(test_states, arrival_file, state, "classifiers", model,
                             "accuracy") for state in ("nominal", "rest")},
            "protocols": {
                name: {"accuracy": entry["mean"]["accuracy"],
                       "accuracy_interval": entry["accuracy_interval"],
                       "accuracy_sd": entry["std"]["accuracy"],
                       "passes": entry["mean"]["passes"],
                       "train_accuracy": entry["mean"]["train_acc"],
                       "leakage": entry["leakage"]["at_reference"],
                       "memorizer_accuracy": entry["memorizer"]["pose"]["accuracy"],
                       "memorizer_coverage": entry["memorizer"]["pose"]["coverage"]}
                for name in PROTOCOLS
                for entry in [_need(protocols, protocols_file, "setups", model, "protocols",
                                    name)]},
        }
    sources = _need(navigation, navigation_file, "sources")
    return {
        "models": models,
        "protocol_budget": _need(protocols, protocols_file, "budget"),
        "protocol_seeds": protocols["seeds"],
        "majority_accuracy": _need(metrics_of["improved"],
                                   reports_dir / "metrics" / "improved.json",
                                   "traversable_share"),
        "label_ceiling": {"test": ceiling["ceiling"],
                          "test_interval": ceiling["ceiling_interval"],
                          "reached_poses": ceiling["reached_poses"], "poses": ceiling["poses"],
                          "always_traversable": _need(ceiling, ceiling_file, "classifiers",
                                                      "always traversable",
                                                      "expected_accuracy")},
        "arrival": {"nominal_share": test_states["nominal"]["share"],
                    "nominal_d": test_states["nominal"]["pose_matched_d"],
                    "rest_d": test_states["rest"]["pose_matched_d"]},
        "navigation": {
            "terrain_set": navigation["terrain_set"],
            "terrains": navigation["terrains"],
            "episodes_per_source": navigation["episodes_per_source"],
            "sources": {name: {"success_rate": entry["success_rate"],
                               "success_interval": [entry["success_ci95_low"],
                                                    entry["success_ci95_high"]],
                               "spl": entry["spl"]}
                        for name, entry in sources.items()},
        },
    }


def run(params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        reports_dir: Path = REPORTS_DIR) -> dict[str, Any]:
    began = time.time()
    summary = summarise(reports_dir)
    from quadtrav.figures import save_png
    from quadtrav.summary.figure import summary_figure

    write_json(reports_dir / "summary.json", summary)
    save_png(summary_figure(summary), reports_dir / "summary.png", dpi=100)
    with tracking.start_run("summary", started=began):
        import mlflow

        mlflow.log_metrics({f"{model}.{key}": value for model, entry in
                            summary["models"].items()
                            for key, value in (("test_accuracy", entry["test_accuracy"]),
                                               ("probe_expected_accuracy",
                                                entry["probe"]["expected_accuracy"]))})
        mlflow.log_artifact(str(reports_dir / "summary.png"))
    print(f"summary: wrote {reports_dir / 'summary.json'} and {reports_dir / 'summary.png'}")
    return summary


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.summary", __doc__, "", run, argv)


if __name__ == "__main__":
    main()
