"""The one way every stage talks to MLflow.

By default runs go to an embedded SQLite store in the user's workspace,
``sqlite:///<workspace>/mlflow.db``, an absolute path, so DVC's queued experiments (which
run in temporary copies of the repo) log to the same store. ``MLFLOW_TRACKING_URI``
overrides it, e.g. to point at a shared ``mlflow server``. Open the UI on the default store
with ``mlflow ui --backend-store-uri sqlite:///$PWD/mlflow.db`` (or ``make ui``).
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import urllib.error
import urllib.request
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from quadtrav.errors import QuadtravError
from quadtrav.paths import project_root, workspace_root

ENV_URI = "MLFLOW_TRACKING_URI"
STORE_FILE = "mlflow.db"
DEFAULT_EXPERIMENT = "quadtrav"


def tracking_uri() -> str:
    """``$MLFLOW_TRACKING_URI`` if set, else the workspace's SQLite store."""
    uri = os.environ.get(ENV_URI, "").strip()
    if uri:
        return uri
    return f"sqlite:///{(workspace_root() / STORE_FILE).resolve()}"


REACH_TIMEOUT_S = 3.0
"""How long a stage waits for a tracking server's answer before it gives up, at its start."""


def check_reachable(uri: str | None = None, timeout_s: float = REACH_TIMEOUT_S) -> None:
    """Raise one :class:`QuadtravError` naming the URI unless the tracking store answers.

    A local store (``sqlite:``, a file path) is opened, or created, on first use; a server
    (``http``, ``https``) must answer its ``/health`` endpoint within ``timeout_s``. Every
    stage calls this before its work: MLflow's own client retries an unreachable server for
    minutes and then fails, after the work, which would throw the work away in DVC's eyes.
    """
    uri = uri or tracking_uri()
    if not uri.startswith(("http://", "https://")):
        return
    try:
        with urllib.request.urlopen(f"{uri.rstrip('/')}/health", timeout=timeout_s):
            return
    except urllib.error.HTTPError as error:  # it answered: a server is there
        if error.code < 500:
            return
        reason = f"HTTP {error.code}"
    except (OSError, ValueError) as error:
        reason = str(getattr(error, "reason", error))
    raise QuadtravError(f"{ENV_URI}={uri}", f"no MLflow tracking server answers ({reason}); "
                        f"start it (mlflow server --backend-store-uri ...), or unset {ENV_URI} "
                        "to log to this workspace's local store")


def git_commit(root: Path | None = None) -> str:
    """The checked-out commit (with ``-dirty`` for uncommitted changes), or ``unknown``."""
    root = root or project_root()
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root, capture_output=True, text=True, check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return f"{commit}-dirty" if dirty else commit


def open_store() -> None:
    """Open the store now, in this process, creating a new SQLite store's tables. MLflow
    creates them on first use, and processes that do so at once (the first jobs of a
    parallel sweep on a new workspace) race in its migrations ("duplicate column name")."""
    from mlflow.tracking import MlflowClient

    MlflowClient(tracking_uri()).search_experiments(max_results=1)


def experiment_id_for(name: str) -> str:
    """The id of the MLflow experiment ``name`` on the current store, created if missing.

    Safe when several processes (a parallel sweep's workers) ask at once: the one that loses
    the race to create it reads the winner's. ``mlflow.set_experiment(name)`` is not: on that
    race it returns without making the experiment active, so the loser's run lands in
    whatever experiment ``$MLFLOW_EXPERIMENT_ID`` names (set by any earlier
    ``set_experiment`` in a parent process) or the store's Default.
    """
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    client = MlflowClient()
    found = client.get_experiment_by_name(name)
    if found is not None:
        return found.experiment_id
    try:
        return client.create_experiment(name)
    except MlflowException as error:
        if error.error_code != "RESOURCE_ALREADY_EXISTS":
            raise
    found = client.get_experiment_by_name(name)
    if found is None:
        raise MlflowException(f"MLflow experiment {name!r}: neither created nor found")
    return found.experiment_id


@contextlib.contextmanager
def start_run(
    stage: str,
    run_name: str | None = None,
    params: Mapping[str, Any] | None = None,
    tags: Mapping[str, str] | None = None,
    experiment: str = DEFAULT_EXPERIMENT,
    started: float | None = None,
) -> Iterator[Any]:
    """Open an MLflow run for ``stage`` on the project's store, tagged with the stage, the
    git commit and (inside ``dvc exp run``) the DVC experiment name.

    ``started`` (seconds since the epoch, ``time.time()``) is the run's start time when the
    run is opened after the work it records: a stage that logs once at its end passes the
    time it began, so the run's duration in the MLflow UI is the stage's wall time."""
    import mlflow
    from mlflow.tracking import MlflowClient

    mlflow.set_tracking_uri(tracking_uri())
    experiment_id = experiment_id_for(experiment)
    mlflow.set_experiment(experiment_id=experiment_id)
    all_tags = {"stage": stage, "git_commit": git_commit()}
    if os.environ.get("DVC_EXP_NAME"):
        all_tags["dvc_experiment"] = os.environ["DVC_EXP_NAME"]
    all_tags.update(tags or {})
    if started is None:
        opened = mlflow.start_run(experiment_id=experiment_id, run_name=run_name or stage,
                                  tags=all_tags)
    else:
        created = MlflowClient().create_run(experiment_id, start_time=int(started * 1000),
                                            tags=all_tags, run_name=run_name or stage)
        opened = mlflow.start_run(run_id=created.info.run_id)
    with opened as run:
        if params:
            log_params(params)
        yield run


def log_params(params: Mapping[str, Any]) -> None:
    """Log params in batches (MLflow caps one call at 100), values as strings."""
    import mlflow

    items = [(key, str(value)) for key, value in params.items()]
    for i in range(0, len(items), 100):
        mlflow.log_params(dict(items[i : i + 100]))


@contextlib.contextmanager
def resume_run(run_file: Path | str, extend: bool = False) -> Iterator[Any | None]:
    """Reopen the MLflow run whose id a ``run.json`` holds (what the train stage writes
    beside a checkpoint), to log more to it; yields None (logging nothing) when the file
    is missing or the run is not in this store, e.g. a checkpoint trained elsewhere.

    Closing a reopened run stamps a new end time on it. A later stage (``evaluate`` logging
    test figures to the training run) would so stretch the training run's duration over
    every stage in between; unless ``extend`` (the logging is part of the run's own
    stage's work), the run keeps the end time it had."""
    import json

    import mlflow
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    run_file = Path(run_file)
    try:
        run_id = json.loads(run_file.read_text())["run_id"]
    except (OSError, ValueError, KeyError, TypeError):
        yield None
        return
    mlflow.set_tracking_uri(tracking_uri())
    client = MlflowClient()
    try:
        before = client.get_run(run_id).info
    except MlflowException:
        yield None
        return
    with mlflow.start_run(run_id=run_id) as run:
        yield run
    if not extend and before.end_time is not None:
        client.set_terminated(run_id, status=before.status, end_time=before.end_time)
