"""The train stage against a real ``mlflow server`` (SQLite backend, proxied artifacts), its
run read back through the server's REST API only: what the UI's compare view sees."""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from quadtrav import tracking

from .train.conftest import TRAIN_SETS, synthetic_project
from .train.conftest import tiny_params as tiny_train_params

HTTP_TIMEOUT_S = 30
STARTUP_DEADLINE_S = 120
SEED = 7
RUN_NAME = f"train-baseline-adadelta-s{SEED}"


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def log_tail(path: Path, chars: int = 4000) -> str:
    try:
        return path.read_text(errors="replace")[-chars:]
    except OSError:
        return "(no server log)"


class Server:
    """A running ``mlflow server``: its base URL, its artifacts folder and its log."""

    def __init__(self, url: str, artifacts: Path, log: Path):
        self.url, self.artifacts, self.log = url, artifacts, log

    def request(self, path: str, query: dict[str, Any] | None = None,
                body: dict[str, Any] | None = None) -> bytes:
        """GET ``path`` (or POST ``body`` as JSON); fail the test, with the server's answer,
        on an HTTP error."""
        url = self.url + path + ("?" + urllib.parse.urlencode(query) if query else "")
        data = None if body is None else json.dumps(body).encode()
        headers = {"Content-Type": "application/json"} if data is not None else {}
        req = urllib.request.Request(url, data=data, headers=headers,
                                     method="GET" if data is None else "POST")
        try:
            with urllib.request.urlopen(req, timeout=HTTP_TIMEOUT_S) as response:
                return response.read()
        except urllib.error.HTTPError as error:
            pytest.fail(f"{req.method} {url}: HTTP {error.code}: "
                        f"{error.read().decode(errors='replace')[:2000]}")

    def api(self, path: str, query: dict[str, Any] | None = None,
            body: dict[str, Any] | None = None) -> dict[str, Any]:
        return json.loads(self.request(path, query, body))


@pytest.fixture
def mlflow_server(tmp_path: Path) -> Iterator[Server]:
    """``mlflow server`` on a free localhost port, SQLite backend and artifacts under
    ``tmp_path``, one worker and no job runner (its huey consumers are a handful of extra
    processes, for features this test does not use); stopped with its whole process group."""
    root = tmp_path / "server"
    root.mkdir()
    artifacts = root / "artifacts"
    log = root / "server.log"
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    env = {key: value for key, value in os.environ.items() if not key.startswith("MLFLOW_")}
    env["MLFLOW_SERVER_ENABLE_JOB_EXECUTION"] = "false"
    command = [sys.executable, "-m", "mlflow", "server",
               "--backend-store-uri", f"sqlite:///{root / 'mlflow.db'}",
               "--artifacts-destination", str(artifacts),
               "--host", "127.0.0.1", "--port", str(port), "--workers", "1"]
    proc = spawn(command, root, env, log)
    try:
        wait_for_health(proc, url, log, "mlflow server")
        yield Server(url, artifacts, log)
    finally:
        stop_group(proc)


def spawn(command: list[str], cwd: Path, env: dict[str, str], log: Path) -> subprocess.Popen:
    """Start ``command`` in its own process group, its output to ``log``."""
    with open(log, "wb") as log_file:
        return subprocess.Popen(command, cwd=cwd, env=env, stdin=subprocess.DEVNULL,
                                stdout=log_file, stderr=subprocess.STDOUT,
                                start_new_session=True)


def wait_for_health(proc: subprocess.Popen, url: str, log: Path, what: str) -> None:
    """Return once ``url/health`` answers 200; fail the test, with the log's tail, when the
    process exits first or ``STARTUP_DEADLINE_S`` passes."""
    deadline = time.monotonic() + STARTUP_DEADLINE_S
    while True:
        if proc.poll() is not None:
            pytest.fail(f"{what} exited with code {proc.returncode} before answering "
                        f"/health:\n{log_tail(log)}")
        try:
            with urllib.request.urlopen(url + "/health", timeout=2) as response:
                if response.status == 200:
                    return
        except (OSError, urllib.error.URLError):
            pass
        if time.monotonic() > deadline:
            pytest.fail(f"{what} did not answer {url}/health within {STARTUP_DEADLINE_S} s:"
                        f"\n{log_tail(log)}")
        time.sleep(0.25)


def stop_group(proc: subprocess.Popen, grace_s: float = 15.0) -> None:
    """SIGTERM the server's process group (the CLI and its uvicorn child), wait for all of
    it to go, and SIGKILL whatever is left after ``grace_s``."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        end = time.monotonic() + grace_s
        while time.monotonic() < end:
            proc.poll()  # reap the CLI, so a zombie does not keep the group alive
            try:
                os.killpg(proc.pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.1)
        else:
            continue
        break
    proc.wait(timeout=5)


@pytest.fixture
def train_project(tmp_path: Path) -> Path:
    """params.yaml plus separable train12/val sets (as the train tests' ``project``)."""
    return synthetic_project(tmp_path / "project", tiny_train_params(), TRAIN_SETS)


def as_dict(entries: list[dict[str, Any]], value: str = "value") -> dict[str, Any]:
    return {entry["key"]: entry[value] for entry in entries}


# a server start (~10-17 s) plus a training subprocess (~11-15 s): 22-34 s on 2 cores
@pytest.mark.slow
def test_train_run_read_back_through_the_rest_api(mlflow_server: Server, train_project: Path):
    env = {**os.environ, tracking.ENV_URI: mlflow_server.url}
    result = subprocess.run(
        [sys.executable, "-m", "quadtrav.train", "--model", "baseline", f"train.seed={SEED}"],
        cwd=train_project, env=env, capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, (result.stdout[-3000:] + result.stderr[-3000:]
                                    + "\nserver log:\n" + log_tail(mlflow_server.log))
    run_id = json.loads((train_project / "data/models/baseline/run.json").read_text())["run_id"]
    metrics_file = json.loads((train_project / "reports/train/baseline.json").read_text())
    with open(train_project / "reports/train/baseline_curves.csv") as handle:
        curves = list(csv.DictReader(handle))

    # the run: name, status, tags, params, summary metrics
    run = mlflow_server.api("/api/2.0/mlflow/runs/get", {"run_id": run_id})["run"]
    info, data = run["info"], run["data"]
    assert info["run_id"] == run_id
    assert info["run_name"] == RUN_NAME
    assert info["status"] == "FINISHED"
    tags = as_dict(data["tags"])
    expected = {"mlflow.runName": RUN_NAME, "stage": "train", "model": "baseline",
                "optimizer": "adadelta", "seed": str(SEED), "train_set": "train12",
                "val_set": "val"}
    assert {key: tags.get(key) for key in expected} == expected, tags
    assert re.fullmatch(r"[0-9a-f]{64}", tags.get("dataset_hash", "")), tags
    assert re.fullmatch(r"[0-9a-f]{40}(-dirty)?|unknown", tags.get("git_commit", "")), tags
    # the commit the stage sees from where it ran (-dirty may differ: others edit files)
    commit = subprocess.run(
        [sys.executable, "-c", "from quadtrav import tracking; print(tracking.git_commit())"],
        cwd=train_project, env=env, capture_output=True, text=True, check=True, timeout=60,
    ).stdout.strip()
    assert tags["git_commit"].split("-")[0] == commit.split("-")[0]
    params = as_dict(data["params"])
    expected = {"model.filters": "[5, 5, 5]", "models.baseline.filters": "[5, 5, 5]",
                "model.optimizer.name": "adadelta", "model.train_set": "train12",
                "train.seed": str(SEED)}
    assert {key: params.get(key) for key in expected} == expected
    assert params.get("terrain.size_m")  # the whole resolved config
    metrics = as_dict(data["metrics"])
    assert 0.0 <= metrics["best_val_acc"] <= 1.0
    assert metrics["best_val_acc"] == pytest.approx(metrics_file["best_val_acc"], abs=1e-9)
    assert metrics["epochs_run"] == metrics_file["epochs_run"] == len(curves)
    assert metrics["epochs_to_best"] == metrics_file["best_epoch"]

    # per-epoch history, step = epoch, as in the curves file
    for key in ("val_acc", "train_loss"):
        history = mlflow_server.api("/api/2.0/mlflow/metrics/get-history",
                                    {"run_id": run_id, "metric_key": key})["metrics"]
        history.sort(key=lambda m: m["step"])
        assert [m["step"] for m in history] == [int(row["epoch"]) for row in curves], key
        assert [m["value"] for m in history] == pytest.approx(
            [float(row[key]) for row in curves], abs=1e-6), key
    val_acc = mlflow_server.api("/api/2.0/mlflow/metrics/get-history",
                                {"run_id": run_id, "metric_key": "val_acc"})["metrics"]
    assert max(m["value"] for m in val_acc) == pytest.approx(metrics["best_val_acc"], abs=1e-6)

    # the experiment
    experiment = mlflow_server.api("/api/2.0/mlflow/experiments/get",
                                   {"experiment_id": info["experiment_id"]})["experiment"]
    assert experiment["name"] == tracking.DEFAULT_EXPERIMENT
    assert experiment["lifecycle_stage"] == "active"

    # artifacts: proxied by the server into --artifacts-destination
    assert info["artifact_uri"].startswith("mlflow-artifacts:/"), info["artifact_uri"]
    listed = mlflow_server.api("/api/2.0/mlflow/artifacts/list", {"run_id": run_id})
    top = {f["path"]: f for f in listed.get("files", [])}
    assert top.keys() >= {"checkpoint", "baseline_curves.csv", "baseline.json"}, top
    assert top["checkpoint"]["is_dir"]
    listed = mlflow_server.api("/api/2.0/mlflow/artifacts/list",
                               {"run_id": run_id, "path": "checkpoint"})
    local_ckpt = (train_project / "data/models/baseline/best.ckpt").read_bytes()
    assert [(f["path"], int(f["file_size"])) for f in listed["files"]] == \
        [("checkpoint/best.ckpt", len(local_ckpt))]
    relative = info["artifact_uri"].removeprefix("mlflow-artifacts:").lstrip("/")
    proxied = mlflow_server.request(
        f"/api/2.0/mlflow-artifacts/artifacts/{relative}/checkpoint/best.ckpt")
    assert proxied == local_ckpt
    via_ui = mlflow_server.request("/get-artifact",
                                   {"run_uuid": run_id, "path": "checkpoint/best.ckpt"})
    assert via_ui == local_ckpt
    assert (mlflow_server.artifacts / relative / "checkpoint" / "best.ckpt").read_bytes() == \
        local_ckpt
    curves_artifact = mlflow_server.request("/get-artifact",
                                            {"run_uuid": run_id, "path": "baseline_curves.csv"})
    assert curves_artifact == (train_project / "reports/train/baseline_curves.csv").read_bytes()

    # search, as the compare view does: by tag, exactly this run
    found = mlflow_server.api("/api/2.0/mlflow/runs/search", body={
        "experiment_ids": [info["experiment_id"]], "filter": "tags.model = 'baseline'",
    }).get("runs", [])
    assert [r["info"]["run_id"] for r in found] == [run_id]
    none = mlflow_server.api("/api/2.0/mlflow/runs/search", body={
        "experiment_ids": [info["experiment_id"]], "filter": "tags.model = 'improved'",
    })
    assert none.get("runs", []) == []


@pytest.fixture(scope="module")
def quadtrav_ui(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Server, str]]:
    """``.venv/bin/quadtrav ui`` run as installed, the environment not activated (no venv on
    PATH), on a workspace whose store holds one finished run; the server and the address
    the command printed. One server for the tests below: each start is seconds of CPU."""
    from mlflow.tracking import MlflowClient

    root = tmp_path_factory.mktemp("ui")
    workspace = root / "workspace"
    workspace.mkdir()
    (workspace / "dvc.yaml").write_text("stages: {}\n")  # what makes it a workspace
    # a client of its own: the process-wide mlflow.set_tracking_uri would also point every
    # later test's child processes at this store (it writes $MLFLOW_TRACKING_URI)
    client = MlflowClient(f"sqlite:///{workspace / 'mlflow.db'}")
    run = client.create_run(client.create_experiment(tracking.DEFAULT_EXPERIMENT),
                            run_name="browser-check-run")
    client.log_metric(run.info.run_id, "best_val_acc", 0.5)
    client.set_terminated(run.info.run_id)
    log, port = root / "ui.log", free_port()
    url = f"http://127.0.0.1:{port}"
    env = {key: value for key, value in os.environ.items()
           if not key.startswith(("MLFLOW_", "VIRTUAL_ENV"))}
    env.update(PATH="/usr/bin:/bin", MLFLOW_SERVER_ENABLE_JOB_EXECUTION="false")
    command = [str(Path(sys.executable).parent / "quadtrav"), "ui", "--port", str(port)]
    proc = spawn(command, workspace, env, log)
    try:
        wait_for_health(proc, url, log, "quadtrav ui")
        yield Server(url, root, log), re.search(r"open (http://\S+)", log.read_text()).group(1)
    finally:
        stop_group(proc)


def test_quadtrav_ui_serves_the_store_from_its_own_interpreter_without_the_venv_on_path(
        quadtrav_ui: tuple[Server, str]):
    """It starts MLflow from the interpreter it runs on, on this workspace's store (its run
    is there), and prints the experiment's runs table (``.../runs``; the bare experiment
    address opens MLflow's GenAI landing page instead)."""
    server, printed = quadtrav_ui
    found = server.api("/api/2.0/mlflow/experiments/get-by-name",
                       {"experiment_name": tracking.DEFAULT_EXPERIMENT})["experiment"]
    assert printed == f"{server.url}/#/experiments/{found['experiment_id']}/runs"
    runs = server.api("/api/2.0/mlflow/runs/search", body={
        "experiment_ids": [found["experiment_id"]]})["runs"]
    assert [r["info"]["run_name"] for r in runs] == ["browser-check-run"]
    assert b"<html" in server.request("/").lower()


BROWSER = next(filter(None, map(shutil.which, ("chromium", "chromium-browser",
                                                "google-chrome"))), None)


def rendered_dom(url: str, profile: Path) -> str:
    """``url`` as a headless Chromium with a fresh profile renders it (the page's scripts
    run for up to 30 s of virtual time), its DOM as HTML."""
    result = subprocess.run(
        [BROWSER, "--headless=new", "--no-sandbox", "--disable-gpu",
         f"--user-data-dir={profile}", "--virtual-time-budget=30000", "--dump-dom", url],
        capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout


@pytest.mark.skipif(BROWSER is None, reason="no Chromium on PATH (Debian: apt-get install "
                                            "chromium); the address is checked in a real "
                                            "browser only where one is installed")
def test_the_address_quadtrav_ui_prints_opens_the_runs_table_in_a_browser(
        quadtrav_ui: tuple[Server, str], tmp_path: Path):
    """In a real browser (headless Chromium, a fresh profile) the printed address shows the
    experiment's runs table with the store's run, not MLflow's GenAI landing page."""
    _, printed = quadtrav_ui
    page = rendered_dom(printed, tmp_path / "profile")
    assert "Training runs" in page and "browser-check-run" in page, page[-3000:]
    assert "Send your first trace" not in page
