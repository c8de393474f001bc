"""The table of a Hydra sweep: one row per job, ``reports/sweeps/<sweep>.{md,csv,png}``.

Hydra calls :class:`SweepSummary` when a sweep ends (``hydra.callbacks`` in
``conf/config.yaml``); for a sweep that was interrupted, or to redraw one:

    python -m quadtrav.experiment.sweep multirun/<sweep> [--reports-dir reports/sweeps]

Rows are the jobs that finished (their ``model.json``), in job order, with their overrides,
validation accuracy (what selects: the best is starred) and test figures.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import yaml
from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from quadtrav.atomic import write_csv, write_text
from quadtrav.errors import QuadtravError, run_main

RESULT_FILE = "model.json"
COLUMNS = ("job", "overrides", "model", "optimizer", "train_set", "best_val_acc",
           "test_accuracy", "test_auc", "test_fpr", "best_epoch", "wall_s", "run_id")


class SweepSummary(Callback):
    """Writes the sweep's table when a multirun ends."""

    def __init__(self, reports_dir: str = "reports/sweeps") -> None:
        self.reports_dir = Path(reports_dir)
        self.sweep_dir: Path | None = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        self.sweep_dir = Path(str(config.hydra.sweep.dir))  # resolved once, as the jobs see it

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = self.sweep_dir or Path(str(config.hydra.sweep.dir))
        try:
            written = write_summary(sweep_dir, self.reports_dir)
        except QuadtravError as error:
            print(f"sweep summary: {error}")
            return
        print(f"sweep summary: {', '.join(str(p) for p in written)}")


def collect(sweep_dir: Path) -> list[dict[str, Any]]:
    """One row per finished job of the sweep in ``sweep_dir``, in job order."""
    if not sweep_dir.is_dir():
        raise QuadtravError(sweep_dir, "no such sweep folder")
    rows = []
    for job_dir in sorted((p for p in sweep_dir.iterdir() if p.is_dir() and p.name.isdigit()),
                          key=lambda p: int(p.name)):
        result_file = job_dir / RESULT_FILE
        if not result_file.is_file():
            continue  # a job that failed or is still running
        try:
            result = json.loads(result_file.read_text())
            overrides = yaml.safe_load((job_dir / ".hydra" / "overrides.yaml").read_text())
            run_id = json.loads((job_dir / "model" / "run.json").read_text())["run_id"]
        except (OSError, ValueError, KeyError, yaml.YAMLError) as exc:
            raise QuadtravError(job_dir, f"unreadable job result: {exc}") from exc
        rows.append({**result, "job": int(job_dir.name), "overrides": overrides or [],
                     "run_id": run_id})
    if not rows:
        raise QuadtravError(sweep_dir, f"no finished job (no */{RESULT_FILE})")
    return rows


def split_overrides(rows: list[dict[str, Any]]) -> list[str]:
    """Turn each row's override list into the text of what sets it apart from the other
    jobs (the swept values); return the overrides every job shares."""
    shared = [o for o in rows[0]["overrides"] if all(o in row["overrides"] for row in rows)]
    for row in rows:
        row["overrides"] = " ".join(o for o in row["overrides"] if o not in shared) or "-"
    return shared


def write_summary(sweep_dir: Path, reports_dir: Path) -> list[Path]:
    rows = collect(sweep_dir)
    shared = split_overrides(rows)
    stem = reports_dir / sweep_dir.name
    paths = [stem.with_suffix(".csv"), stem.with_suffix(".md"), stem.with_suffix(".png")]
    write_csv(paths[0], COLUMNS, ([row.get(column, "") for column in COLUMNS] for row in rows))
    markdown = table_markdown(sweep_dir, rows, shared)
    write_text(paths[1], markdown)
    from quadtrav.figures import save_png

    save_png(figure(sweep_dir.name, rows, shared), paths[2])
    print(markdown)
    return paths


def _pct(value: Any) -> str:
    return f"{100 * value:.1f}%" if isinstance(value, int | float) else "–"


def table_markdown(sweep_dir: Path, rows: list[dict[str, Any]], shared: list[str]) -> str:
    best = max(rows, key=lambda row: row["best_val_acc"])
    lines = [
        f"# Sweep {sweep_dir.name}",
        "",
        f"{len(rows)} finished jobs in `{sweep_dir}`; MLflow experiment "
        f"`sweep-{sweep_dir.name}`. Chosen on validation accuracy (*), then scored on the "
        "test set.",
        "",
        f"Every job: `{' '.join(shared)}`" if shared else "Every job: the defaults.",
        "",
        "| job | overrides | model | optimizer | train set | val acc. | test acc. | AUC "
        "| FPR | best epoch | wall s |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        star = " *" if row is best else ""
        auc = row.get("test_auc")
        lines.append(
            f"| {row['job']} | `{row['overrides']}` | {row['model']} | {row['optimizer']} | "
            f"{row['train_set']} | {_pct(row['best_val_acc'])}{star} | "
            f"{_pct(row.get('test_accuracy'))} | "
            f"{f'{auc:.3f}' if isinstance(auc, int | float) else '–'} | "
            f"{_pct(row.get('test_fpr'))} | {row['best_epoch']} | {row['wall_s']:.0f} |")
    return "\n".join(lines) + "\n"


def figure(title: str, rows: list[dict[str, Any]], shared: list[str]) -> Any:
    import textwrap

    import matplotlib.pyplot as plt
    import numpy as np

    labels = [f"{row['job']}: {row['overrides']}" for row in rows]
    y = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(9, 1.6 + 0.45 * len(rows)), layout="constrained")
    ax.barh(y - 0.2, [100 * row["best_val_acc"] for row in rows], 0.4, label="validation")
    ax.barh(y + 0.2, [100 * row.get("test_accuracy", float("nan")) for row in rows], 0.4,
            label="test")
    ax.set_yticks(y, labels, fontsize=8)
    ax.invert_yaxis()
    values = [100 * v for row in rows
              for v in (row["best_val_acc"], row.get("test_accuracy", float("nan")))
              if np.isfinite(v)]
    ax.set_xlim(max(0.0, min(values) - 3.0), min(100.0, max(values) + 2.0))
    ax.set_xlabel("accuracy (%)")
    common = textwrap.fill(f"every job: {' '.join(shared)}", 110) if shared else ""
    ax.set_title(f"sweep {title}\n{common}".strip(), fontsize=9)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m quadtrav.experiment.sweep",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sweep_dir", type=Path, help="a sweep's folder, multirun/<sweep>")
    parser.add_argument("--reports-dir", type=Path, default=Path("reports/sweeps"))
    args = parser.parse_args(argv)
    run_main(lambda: write_summary(args.sweep_dir, args.reports_dir))


if __name__ == "__main__":
    main()
