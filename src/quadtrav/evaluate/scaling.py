"""The ``scaling`` stage: test accuracy and AUC against the number of training maps.

    python -m quadtrav.evaluate.scaling [--params params.yaml] [key=value ...]

A series is one of ``protocols.setups`` (the paper's two: the shallow CNN with Adadelta, the
deep one with Adam): every ablation cell of that cell's model and optimizer, whatever its
training set, is a point at that set's number of maps (``terrain.sets``). The figures per
cell are the compare stage's (``reports/comparison.json``: mean and sd over the seeds on the
test set, and the best validation accuracy). The default grid has train12 and train60;
``conf/profile/scaling.yaml`` adds train30, train120 and train240 (``quadtrav params
+profile=scaling && dvc repro``).

Writes ``reports/scaling.json`` (DVC metrics: per series, the points in order of maps) and
``reports/scaling.png`` (accuracy and AUC on a log axis of maps, the paper's two accuracies
marked).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from quadtrav.ablation.config import ablation_config
from quadtrav.atomic import write_json
from quadtrav.config import load_params, run_stage
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.config import evaluate_config

COMPARISON = Path("reports/comparison.json")
REPORT = Path("reports/scaling.json")
FIGURE = Path("reports/scaling.png")
KEYS = ("accuracy", "auc", "fpr", "best_val_acc")


def scaling(cfg: Any, comparison: dict[str, Any], where: str | Path = "params.yaml",
            source: str | Path = COMPARISON) -> dict[str, Any]:
    """Per series (a key of ``protocols.setups``): its model and optimizer and, for every
    cell of them, the training set, its maps and the cell's mean and sd of :data:`KEYS`."""
    ablation = ablation_config(cfg, where)
    sets = cfg.terrain.sets
    series: dict[str, Any] = {}
    for name, cell_name in cfg.protocols.setups.items():
        if cell_name not in ablation.cells:
            raise QuadtravError(f"{where}: protocols.setups.{name}",
                                f"no ablation cell {cell_name!r}")
        setup = ablation.cells[cell_name]
        points = []
        for cell, spec in ablation.cells.items():
            if (spec.model, spec.optimizer) != (setup.model, setup.optimizer):
                continue
            if cell not in comparison.get("cells", {}):
                raise QuadtravError(source, f"has no cell {cell!r} (run `dvc repro compare`)")
            if spec.train_set not in sets:
                raise QuadtravError(f"{where}: ablation.cells.{cell}.train_set",
                                    f"no terrain set {spec.train_set!r}")
            figures = comparison["cells"][cell]
            points.append({"cell": cell, "train_set": spec.train_set,
                           "maps": int(sets[spec.train_set].maps), "seeds": figures["seeds"],
                           **{key: {"mean": figures["mean"][key], "std": figures["std"][key]}
                              for key in KEYS}})
        series[name] = {"model": setup.model, "optimizer": setup.optimizer,
                        "points": sorted(points, key=lambda point: point["maps"])}
    return {"series": series}


def scaling_figure(report: dict[str, Any], paper: dict[str, tuple[int, float]]) -> Figure:
    """Test accuracy and AUC (mean ± sd over seeds) against maps, log axis; ``paper``: a
    series' claimed accuracy at its number of maps."""
    from quadtrav.figures import plt

    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.6), layout="constrained")
    for (name, entry), color in zip(report["series"].items(), ("tab:orange", "tab:blue"),
                                    strict=False):
        maps = [point["maps"] for point in entry["points"]]
        for ax, key in zip(axes, ("accuracy", "auc"), strict=True):
            ax.errorbar(maps, [point[key]["mean"] for point in entry["points"]],
                        yerr=[point[key]["std"] for point in entry["points"]], marker="o",
                        capsize=3, color=color,
                        label=f"{name} ({entry['model']}, {entry['optimizer']})")
        if name in paper:
            at, accuracy = paper[name]
            axes[0].plot([at], [accuracy], "*", ms=12, color=color,
                         label=f"paper's {name}: {accuracy:.0%}")
    for ax, label in zip(axes, ("test accuracy", "test AUC"), strict=True):
        ax.set_xscale("log")
        ticks = sorted({p["maps"] for e in report["series"].values() for p in e["points"]})
        ax.set_xticks(ticks, [str(t) for t in ticks])
        ax.minorticks_off()
        ax.set_xlabel("training maps")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("More training maps: test figures of the ablation cells (mean ± sd over seeds)")
    return fig


def run(params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        comparison: Path = COMPARISON, report_file: Path = REPORT,
        figure_file: Path = FIGURE) -> dict[str, Any]:
    from quadtrav.figures import save_png

    cfg = load_params(params, list(overrides or []))
    try:
        compared = json.loads(comparison.read_text())
    except (OSError, ValueError) as exc:
        raise QuadtravError(comparison, f"cannot read it ({exc}); run `dvc repro compare`") \
            from exc
    report = scaling(cfg, compared, params, comparison)
    write_json(report_file, report)
    paper = {}
    evaluate = evaluate_config(cfg, params)
    ablation = ablation_config(cfg, params)
    for name, row in evaluate.paper.items():
        cell = ablation.cells.get(row.cell)
        if name in report["series"] and cell is not None:
            paper[name] = (int(cfg.terrain.sets[cell.train_set].maps), float(row.accuracy))
    save_png(scaling_figure(report, paper), figure_file)
    for name, entry in report["series"].items():
        points = ", ".join(f"{p['maps']} maps {p['accuracy']['mean']:.1%}"
                           for p in entry["points"])
        print(f"scaling {name}: {points}")
    print(f"scaling: -> {report_file}, {figure_file}")
    return report


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.evaluate.scaling", __doc__,
              "protocols.setups.baseline=baseline-train12-adam", run, argv)


if __name__ == "__main__":
    main()

