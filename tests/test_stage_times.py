"""Stage wall times read back from the MLflow runs of one ``dvc repro``."""

from __future__ import annotations

import time

import pytest
from typer.testing import CliRunner

from quadtrav import tracking
from quadtrav.cli import app
from quadtrav.stage_times import dvc_stage, finished_runs, stage_times, table


def logged(stage: str, began: float, seconds: float, **tags: str) -> None:
    """A finished run of ``stage`` that began at ``began`` and lasted ``seconds``."""
    from mlflow.tracking import MlflowClient

    with tracking.start_run(stage, run_name=f"{stage}-{len(tags)}", tags=tags,
                            experiment="stage-times", started=began) as run:
        pass
    MlflowClient().set_terminated(run.info.run_id, end_time=int((began + seconds) * 1000))


@pytest.fixture(scope="module")
def runs(isolated_mlflow):
    now = time.time()
    logged("terrain", now - 5000, 10)       # an earlier repro: left out
    logged("rollouts", now - 4900, 900)
    logged("terrain", now - 3000, 8)        # the latest repro
    logged("rollouts", now - 2990, 850)
    logged("train", now - 2100, 30, model="baseline")
    logged("train", now - 2050, 300, model="improved")
    logged("train", now - 1700, 120, ablation="1", cell="improved-train60-adam")
    logged("train", now - 1690, 25, ablation="1", cell="baseline-train12-adadelta")  # beside
    logged("train", now - 1550, 5, experiment="1", model="improved")
    logged("maps", now - 1500, 600)
    return finished_runs("stage-times")


def test_runs_map_to_their_dvc_stages():
    assert dvc_stage({"stage": "rollouts"}) == "rollouts"
    assert dvc_stage({"stage": "train", "model": "improved"}) == "train@improved"
    assert dvc_stage({"stage": "train", "ablation": "1", "cell": "c"}) == "ablation"
    assert dvc_stage({"stage": "train", "experiment": "1"}) == "experiment"
    assert dvc_stage({"stage": "train", "protocol_split": "patches"}) == "protocols"
    assert dvc_stage({"stage": "train", "study": "1", "model": "improved"}) == "study"
    assert dvc_stage({}) is None


def test_the_latest_repro_from_its_terrain_run(runs):
    rows = stage_times(runs)
    assert [row.stage for row in rows] == [
        "terrain", "rollouts", "train@baseline", "train@improved", "ablation", "experiment",
        "maps"]
    assert rows[1].busy_ms == 850_000 and rows[1].runs == 1  # not the earlier repro's 900 s
    assert rows[3].span_s == pytest.approx(300)


def test_table_sums_the_grid_and_the_whole_run(runs):
    text = table(stage_times(runs))
    assert "| ablation | 2 | 2.0 min |" in text  # side by side: the 25 s lie inside the 120
    assert "| rollouts | 1 | 14.2 min |" in text
    busy = (8 + 850 + 30 + 300 + 120 + 5 + 600) / 60
    assert f"| all | 8 | {busy:.1f} min in stages, 35.0 min first start to last end |" in text


def test_an_older_record_of_one_stage_per_cell_is_one_row():
    from quadtrav.stage_times import StageTime

    rows = [StageTime("ablation@a", 3, 0, 60_000, 60_000),
            StageTime("ablation@b", 3, 60_000, 150_000, 90_000),
            StageTime("compare", 1, 150_000, 160_000, 10_000)]
    text = table(rows)
    assert "| ablation@* (2 cells) | 6 | 2.5 min |" in text and "| compare | 1 | 10 s |" in text
    assert "| ablation@a | 3 | 60 s |" in table(rows, grouped=False)


def test_since_takes_every_run_from_then(runs):
    rows = stage_times(runs, since_ms=0)
    assert {row.stage: row.runs for row in rows}["rollouts"] == 2


def test_command_prints_the_table_or_one_error(isolated_mlflow, runs):
    result = CliRunner().invoke(app, ["stage-times", "--experiment", "stage-times"])
    assert result.exit_code == 0
    assert result.output.startswith("| stage | runs | wall time |")
    bad = CliRunner().invoke(app, ["stage-times", "--since", "yesterday"])
    assert bad.exit_code != 0 and "not an ISO time" in bad.output
    none = CliRunner().invoke(app, ["stage-times", "--experiment", "never-made"])
    assert none.exit_code != 0 and "no MLflow experiment 'never-made'" in none.output


def test_a_stage_run_holding_its_trainings_runs_counts_their_time_once():
    from types import SimpleNamespace

    def run(start_s: int, end_s: int, **tags: str) -> SimpleNamespace:
        return SimpleNamespace(data=SimpleNamespace(tags=tags), info=SimpleNamespace(
            start_time=start_s * 1000, end_time=end_s * 1000))

    runs = [run(0, 10, stage="terrain"),
            run(100, 700, stage="protocols"),  # the stage's run spans its trainings
            run(110, 300, stage="train", protocol_split="patches"),
            run(300, 650, stage="train", protocol_split="terrains"),
            run(800, 900, stage="protocols")]  # a gap, then more of the stage
    (_, protocols) = stage_times(runs)
    assert protocols.stage == "protocols" and protocols.runs == 4
    assert protocols.busy_ms == 700_000  # 600 s + 100 s, not 600 + 190 + 350 + 100
