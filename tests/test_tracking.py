import os
from pathlib import Path

import pytest

from quadtrav import tracking
from quadtrav.paths import project_root, workspace_root
from tests.conftest import ROOT


def test_default_store_is_absolute_sqlite_in_workspace(tmp_path: Path, monkeypatch):
    (tmp_path / "dvc.yaml").write_text("stages: {}\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    assert tracking.tracking_uri() == f"sqlite:///{tmp_path.resolve()}/mlflow.db"


def test_environment_overrides_store(monkeypatch):
    monkeypatch.setenv("MLFLOW_TRACKING_URI", "http://127.0.0.1:5000")
    assert tracking.tracking_uri() == "http://127.0.0.1:5000"


def test_queued_dvc_experiment_logs_to_the_queuing_workspace(tmp_path: Path, monkeypatch):
    workspace = tmp_path / "project"
    copy = workspace / ".dvc" / "tmp" / "exps" / "tmpab12cd"
    copy.mkdir(parents=True)
    for root in (workspace, copy):
        (root / "dvc.yaml").write_text("stages: {}\n")
    assert project_root(copy) == copy.resolve()
    assert workspace_root(copy) == workspace.resolve()
    monkeypatch.chdir(copy)
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    assert tracking.tracking_uri() == f"sqlite:///{workspace.resolve()}/mlflow.db"


def test_run_is_logged_with_stage_and_commit_tags(isolated_mlflow):
    import mlflow

    with tracking.start_run("unit", params={"a.b": 1}) as run:
        mlflow.log_metric("x", 2.0)
    stored = mlflow.get_run(run.info.run_id)
    assert stored.data.tags["stage"] == "unit"
    assert stored.data.tags["git_commit"]
    assert stored.data.params == {"a.b": "1"}
    assert stored.data.metrics == {"x": 2.0}


def test_run_lands_in_its_experiment_when_another_process_creates_it_first(
        isolated_mlflow, monkeypatch):
    """The race of a parallel sweep's workers, made deterministic: between this process's
    lookup and its create, another creates the experiment. mlflow.set_experiment(name) then
    leaves the experiment inactive and the run lands in $MLFLOW_EXPERIMENT_ID's."""
    import mlflow
    from mlflow.tracking import MlflowClient
    from mlflow.tracking._tracking_service.client import TrackingServiceClient

    mlflow.set_tracking_uri(isolated_mlflow)
    elsewhere = MlflowClient().create_experiment("race-elsewhere")
    monkeypatch.setenv("MLFLOW_EXPERIMENT_ID", elsewhere)  # as a parent's set_experiment leaves
    real_lookup = TrackingServiceClient.get_experiment_by_name  # what every lookup calls
    calls = []

    def lookup_after_other_process_created_it(self, name):
        calls.append(name)
        if len(calls) == 1:
            MlflowClient().create_experiment(name)  # the other worker wins the race
            return None
        return real_lookup(self, name)

    monkeypatch.setattr(TrackingServiceClient, "get_experiment_by_name",
                        lookup_after_other_process_created_it)
    with tracking.start_run("unit", experiment="race-target") as run:
        pass
    target = mlflow.get_experiment_by_name("race-target")
    assert run.info.experiment_id == target.experiment_id != elsewhere
    assert calls[0] == "race-target"


def test_a_run_opened_after_the_work_starts_when_the_work_did(isolated_mlflow):
    import time

    import mlflow

    began = time.time() - 120.0  # a stage that worked two minutes before it logged
    with tracking.start_run("unit", run_name="late", tags={"k": "v"}, started=began) as run:
        mlflow.log_metric("x", 1.0)
    stored = mlflow.get_run(run.info.run_id)
    assert abs(stored.info.start_time / 1000 - began) < 0.01
    assert stored.info.end_time / 1000 - began >= 120.0
    assert stored.info.run_name == "late" and stored.info.status == "FINISHED"
    assert stored.data.tags["stage"] == "unit" and stored.data.tags["k"] == "v"
    assert stored.data.metrics == {"x": 1.0}


def test_logging_to_a_finished_run_later_keeps_its_duration(isolated_mlflow, tmp_path: Path):
    import json
    import time

    import mlflow

    with tracking.start_run("unit", run_name="trained", started=time.time() - 60.0) as run:
        mlflow.log_metric("val_acc", 0.8)
    run_file = tmp_path / "run.json"
    run_file.write_text(json.dumps({"run_id": run.info.run_id}))
    ended = mlflow.get_run(run.info.run_id).info.end_time
    time.sleep(0.05)
    with tracking.resume_run(run_file) as resumed:  # a later stage adds its figures
        mlflow.log_metric("test_acc", 0.7)
    stored = mlflow.get_run(resumed.info.run_id)
    assert stored.data.metrics == {"val_acc": 0.8, "test_acc": 0.7}
    assert stored.info.end_time == ended and stored.info.status == "FINISHED"

    with tracking.resume_run(run_file, extend=True):  # the run's own stage goes on
        mlflow.log_metric("scored", 1.0)
    assert mlflow.get_run(run.info.run_id).info.end_time > ended


def test_a_missing_run_file_resumes_nothing(isolated_mlflow, tmp_path: Path):
    with tracking.resume_run(tmp_path / "run.json") as resumed:
        assert resumed is None


def test_a_stage_pointed_at_no_server_fails_fast_before_its_work(tmp_path):
    """Nothing listens on the port: one error line naming the URI, exit 2, no output."""
    import socket
    import subprocess
    import sys

    with socket.socket() as probe:  # a free port, closed again: nothing listens there
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    uri = f"http://127.0.0.1:{port}"
    env = {**os.environ, "MLFLOW_TRACKING_URI": uri}
    result = subprocess.run([sys.executable, "-m", "quadtrav.terrain", "--params",
                             str(ROOT / "params.yaml")], cwd=tmp_path, env=env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: MLFLOW_TRACKING_URI={uri}: ")
    assert "no MLflow tracking server answers" in lines[0] and "unset" in lines[0]
    assert not (tmp_path / "data").exists()  # it stopped before the work


_FOUND_BY_THE_FIRST: dict[str, str] = {}


def test_a_test_pointing_mlflow_elsewhere_leaves_the_next_test_alone_1_points(tmp_path):
    """The first of two (pytest runs a module's tests in order): it notes the ``MLFLOW_*``
    variables it found, then points the process's MLflow at a store of its own, as
    ``mlflow.set_tracking_uri`` does in any in-process logging, which writes
    ``$MLFLOW_TRACKING_URI`` (and ``set_experiment`` ``$MLFLOW_EXPERIMENT_ID``)."""
    import mlflow

    _FOUND_BY_THE_FIRST.update(
        {key: value for key, value in os.environ.items() if key.startswith("MLFLOW_")})
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'elsewhere.db'}")
    mlflow.set_experiment("elsewhere")
    assert os.environ["MLFLOW_TRACKING_URI"].endswith("elsewhere.db")
    assert "MLFLOW_EXPERIMENT_ID" in os.environ


def test_a_test_pointing_mlflow_elsewhere_leaves_the_next_test_alone_2_finds(isolated_mlflow):
    """The second: the ``MLFLOW_*`` variables as the first found them, so the session's
    store again, for this process and the children it spawns (conftest's
    ``mlflow_state_kept``), as the pipeline test's queued experiments need."""
    import mlflow

    if not _FOUND_BY_THE_FIRST:
        pytest.skip("runs after the first of the pair")
    assert {key: value for key, value in os.environ.items()
            if key.startswith("MLFLOW_")} == _FOUND_BY_THE_FIRST
    assert os.environ["MLFLOW_TRACKING_URI"] == isolated_mlflow
    assert mlflow.get_tracking_uri() == isolated_mlflow
    assert tracking.tracking_uri() == isolated_mlflow
