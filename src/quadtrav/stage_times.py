"""The wall time of each pipeline stage, read back from MLflow.

Every stage's MLflow run spans the stage's work (:func:`quadtrav.tracking.start_run` takes
the time the stage began), so a run's duration is its stage's wall time. This module groups
the finished runs of one ``dvc repro`` by DVC stage and totals them:

- a run tagged ``stage=train`` is the ``ablation`` stage when tagged ``ablation``, the
  ``protocols`` stage when tagged ``protocol_split``, the ``study`` stage when tagged
  ``study``, the ``experiment`` stage when tagged ``experiment``, else ``train@<model>``;
- every other run is the stage its ``stage`` tag names.

"One ``dvc repro``" is every run that started at or after ``since``; by default the start
of the latest ``terrain`` run (the pipeline's first stage), so after a partial rerun the
stages not rerun drop out. Start-up time before a stage's work began (Python imports, DVC
hashing its dependencies) lies outside every run: the span of the whole table is a little
less than ``dvc repro``'s own wall time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from quadtrav.errors import QuadtravError
from quadtrav.tracking import DEFAULT_EXPERIMENT, tracking_uri

FIRST_STAGE = "terrain"
"""The pipeline's first stage: its latest run marks the start of the latest ``dvc repro``."""


@dataclass(frozen=True)
class StageTime:
    """One DVC stage's runs in one ``dvc repro``."""

    stage: str
    runs: int
    started_ms: int
    ended_ms: int
    busy_ms: int
    """How long at least one of the runs ran (their durations summed when they ran one after
    another; a run inside another counts once)."""

    @property
    def span_s(self) -> float:
        return (self.ended_ms - self.started_ms) / 1000


def dvc_stage(tags: dict[str, str]) -> str | None:
    """The DVC stage a run's tags say it belongs to (None: not a pipeline run)."""
    stage = tags.get("stage")
    if stage != "train":
        return stage
    if tags.get("ablation"):
        return "ablation"
    if tags.get("protocol_split"):
        return "protocols"
    if tags.get("study"):
        return "study"
    if tags.get("experiment"):
        return "experiment"
    return f"train@{tags.get('model', '?')}"


def finished_runs(experiment: str = DEFAULT_EXPERIMENT) -> list[Any]:
    """Every finished run of the MLflow experiment (one clear error when there is none)."""
    from mlflow.tracking import MlflowClient

    uri = tracking_uri()
    client = MlflowClient(uri)
    found = client.get_experiment_by_name(experiment)
    if found is None:
        raise QuadtravError(uri, f"no MLflow experiment {experiment!r} (run `dvc repro`)")
    runs: list[Any] = []
    token = None
    while True:
        page = client.search_runs([found.experiment_id], "attributes.status = 'FINISHED'",
                                  max_results=1000, page_token=token)
        runs += page
        token = page.token
        if not token:
            return runs


def stage_times(runs: list[Any], since_ms: int | None = None) -> list[StageTime]:
    """The stages of the runs started at or after ``since_ms`` (default: the latest
    ``terrain`` run's start), in the order they started."""
    timed = [(dvc_stage(run.data.tags), run.info) for run in runs
             if run.info.end_time is not None]
    timed = [(stage, info) for stage, info in timed if stage]
    if since_ms is None:
        firsts = [info.start_time for stage, info in timed if stage == FIRST_STAGE]
        since_ms = max(firsts) if firsts else 0
    grouped: dict[str, list[Any]] = {}
    for stage, info in timed:
        if info.start_time >= since_ms:
            grouped.setdefault(stage, []).append(info)
    rows = [StageTime(stage, len(infos), min(i.start_time for i in infos),
                      max(i.end_time for i in infos),
                      _covered([(i.start_time, i.end_time) for i in infos]))
            for stage, infos in grouped.items()]
    return sorted(rows, key=lambda row: row.started_ms)


def _covered(spans: list[tuple[int, int]]) -> int:
    """How long at least one of the spans ran: a stage whose run holds its trainings' runs
    (``protocols``) counts that time once."""
    covered, reach = 0, None
    for start, end in sorted(spans):
        if reach is None or start > reach:
            covered += end - start
            reach = end
        elif end > reach:
            covered += end - reach
            reach = end
    return covered


def minutes(seconds: float) -> str:
    """Seconds as the tables print them: seconds under 90 s, else minutes."""
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.1f} min"


def span_s(rows: list[StageTime]) -> float:
    """Seconds from the first row's start to the last row's end."""
    return (max(r.ended_ms for r in rows) - min(r.started_ms for r in rows)) / 1000


def table(rows: list[StageTime], grouped: bool = True) -> str:
    """A Markdown table of the rows; with ``grouped``, the ``ablation@*`` cells are one row
    (their runs summed) placed where the first of them started."""
    if grouped:
        cells = [row for row in rows if row.stage.startswith("ablation@")]
        if cells:
            merged = StageTime(f"ablation@* ({len(cells)} cells)", sum(r.runs for r in cells),
                               min(r.started_ms for r in cells),
                               max(r.ended_ms for r in cells), sum(r.busy_ms for r in cells))
            rows = sorted([row for row in rows if row not in cells] + [merged],
                          key=lambda row: row.started_ms)
    lines = ["| stage | runs | wall time |", "|---|---|---|"]
    lines += [f"| {row.stage} | {row.runs} | {minutes(row.busy_ms / 1000)} |" for row in rows]
    if rows:
        span = span_s(rows)
        busy = sum(r.busy_ms for r in rows) / 1000
        lines.append(f"| all | {sum(r.runs for r in rows)} | {minutes(busy)} in stages, "
                     f"{minutes(span)} first start to last end |")
    return "\n".join(lines)


def to_json(rows: list[StageTime], commit: str, note: str = "") -> dict[str, Any]:
    """The rows as ``reports/stage_times.json`` holds them (what the docs' table is rendered
    from): each stage's runs, start and end (ms since the epoch) and summed duration."""
    return {"commit": commit, "note": note,
            "stages": [{"stage": row.stage, "runs": row.runs, "started_ms": row.started_ms,
                        "ended_ms": row.ended_ms, "busy_ms": row.busy_ms} for row in rows]}


def from_json(saved: dict[str, Any]) -> list[StageTime]:
    """The rows of :func:`to_json`'s output."""
    return [StageTime(**row) for row in saved["stages"]]
