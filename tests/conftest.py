"""Shared fixtures: the project checkout, a throwaway copy of it, an isolated MLflow store."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from quadtrav.config import compose, params_text

ROOT = Path(__file__).resolve().parents[1]


def pytest_configure(config: pytest.Config) -> None:
    """Side by side, each pytest-xdist worker runs on cores of its own (its share of this
    process's CPU affinity), and so does every process its tests start: the stages size
    their pools and torch its threads by the affinity (quadtrav.parallel.available_cores),
    so two workers on two cores run two busy processes, not four that thrash."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")  # gw0, gw1, ... on a worker only
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "0") or 0)
    if not worker.startswith("gw") or count < 2 or not hasattr(os, "sched_setaffinity"):
        return
    cores = sorted(os.sched_getaffinity(0))
    if len(cores) >= count:
        os.sched_setaffinity(0, cores[int(worker[2:]) % count::count])


def declared_timeout(item: pytest.Item) -> float:
    """The time-out a test declares with ``@pytest.mark.timeout(s)``; 0 where it declares none."""
    marker = item.get_closest_marker("timeout")
    return float(marker.args[0]) if marker is not None and marker.args else 0.0


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The test files that declare the longest time-out run first, the rest in their order.
    ``make test`` runs files side by side (pytest-xdist, ``--dist loadfile`` in collection
    order): the end-to-end pipeline test, a third of the suite's time on its own, must not
    start last and run alone at the end."""
    longest: dict[Path, float] = {}
    for item in items:
        longest[item.path] = max(longest.get(item.path, 0.0), declared_timeout(item))
    items.sort(key=lambda item: -longest[item.path])  # stable: each file's tests in order


@pytest.fixture(autouse=True, scope="session")
def isolated_mlflow(tmp_path_factory: pytest.TempPathFactory):
    """Every run of the test session, in-process or in a child process, logs to one private
    SQLite store, never the user's. (One store: creating one takes seconds.) Tests find
    their own runs by name, tag or run id."""
    with pytest.MonkeyPatch.context() as patch:
        store = tmp_path_factory.mktemp("mlflow") / "mlflow.db"
        uri = f"sqlite:///{store}"
        patch.setenv("MLFLOW_TRACKING_URI", uri)
        yield uri


@pytest.fixture(autouse=True)
def mlflow_state_kept():
    """No test leaves MLflow's process state to the tests after it. ``mlflow.set_tracking_uri``
    and ``mlflow.set_experiment`` write ``$MLFLOW_TRACKING_URI`` and ``$MLFLOW_EXPERIMENT_ID``
    (for child processes to inherit): one test pointing MLflow at a store of its own would
    send every later test's stages, and the children they spawn, to that store. After each
    test the ``MLFLOW_*`` variables are as before it and MLflow's URI is read from them."""
    before = {key: value for key, value in os.environ.items() if key.startswith("MLFLOW_")}
    yield
    if "mlflow" in sys.modules:
        import mlflow

        mlflow.set_tracking_uri(None)  # forget the in-process URI (this also unsets the env)
    for key in [key for key in os.environ if key.startswith("MLFLOW_")]:
        del os.environ[key]
    os.environ.update(before)


@pytest.fixture
def repo_copy(tmp_path: Path) -> Path:
    """A git repository holding this checkout's files (tracked and new, not ignored)."""
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT, capture_output=True, check=True,
    ).stdout.split(b"\0")
    dest = tmp_path / "repo"
    for name in filter(None, (item.decode() for item in listed)):
        source = ROOT / name
        if source.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, dest / name)
    for command in (["git", "init", "-q"], ["git", "add", "-A"],
                    ["git", "-c", "user.name=test", "-c", "user.email=test@example.com",
                     "commit", "-q", "-m", "copy"]):
        subprocess.run(command, cwd=dest, check=True)
    return dest


def run_dvc(repo: Path, *args: str) -> str:
    """Run ``dvc args`` in ``repo`` with this interpreter's environment on PATH (so stage
    commands find ``python``); fail the test on a non-zero exit; return its stdout."""
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    result = subprocess.run([sys.executable, "-m", "dvc", *args], cwd=repo, env=env,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return result.stdout


def run_module(module: str, *args: str, cwd: Path | None = None,
               package: Path | None = None,
               env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """Run ``python -m module args`` with this interpreter; capture text output. With
    ``package`` (a copy of ``src/quadtrav``, see :func:`edited_package`), that copy is the
    code that runs; ``env`` adds environment variables."""
    if package is not None or env:
        env = {**os.environ, **(env or {})}
        if package is not None:
            env["PYTHONPATH"] = os.pathsep.join(
                filter(None, (str(package.parent), os.environ.get("PYTHONPATH"))))
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd or ROOT,
                          capture_output=True, text=True, env=env)


def edited_package(folder: Path, *relatives: str) -> Path:
    """A copy of ``src/quadtrav`` under ``folder`` with one line added to each module
    ``relatives`` (paths inside the package): a change of code, for the tests that a cached
    result follows its code. Point :data:`quadtrav.fingerprint.PACKAGE_DIR` at it to hash
    it in this process, or pass it to :func:`run_module` to run it."""
    copy = folder / "src" / "quadtrav"
    shutil.copytree(ROOT / "src" / "quadtrav", copy,
                    ignore=shutil.ignore_patterns("__pycache__"))
    for relative in relatives:
        module = copy / relative
        module.write_text(module.read_text() + "EDITED_FOR_A_TEST = True\n")
    return copy


def assert_one_line_error(result: subprocess.CompletedProcess, *fragments: str) -> None:
    """A clean failure: non-zero exit, no traceback, one ``error:`` line naming every
    fragment (progress bars may share stderr)."""
    assert result.returncode != 0, result.stdout
    assert "Traceback" not in result.stderr, result.stderr
    lines = [line for line in result.stderr.splitlines() if "error: " in line]
    assert len(lines) == 1, result.stderr
    message = lines[0][lines[0].index("error: "):]
    for fragment in fragments:
        assert fragment in message, (fragment, message)


# --- a tiny project on disk: small terrain sets and short rollouts, for stage tests -------

TINY_SETS = {
    "train60": {"maps": 4, "seed": 60},
    "train12": {"maps": 2, "subset_of": "train60"},
    "val": {"maps": 2, "seed": 16},
    "test": {"maps": 2, "seed": 24},
}


def tiny_params(**rollouts) -> str:
    cfg = compose(["terrain=small"])
    cfg.terrain.sets = OmegaConf.create(TINY_SETS)
    # hard maps only: the MPC trot walks nearly everything of the lower difficulties, and the
    # training sets' two maps (hills, slopes) must hold both classes
    cfg.terrain.difficulty = [0.8, 1.0]
    cfg.rollouts.trials_per_map = 3
    cfg.rollouts.max_trials_per_map = 6
    cfg.rollouts.simulated_s_per_map = 9.0
    cfg.rollouts.duration_s = 3.0
    cfg.rollouts.batch_size = 3
    cfg.rollouts.workers = 1
    for key, value in rollouts.items():
        cfg.rollouts[key] = value
    return params_text(cfg)


@pytest.fixture(scope="session")
def tiny_terrains(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A project folder holding params.yaml and the terrain stage's output for it."""
    root = tmp_path_factory.mktemp("tiny")
    (root / "params.yaml").write_text(tiny_params())
    result = run_module("quadtrav.terrain", cwd=root)
    assert result.returncode == 0, result.stderr
    return root


@pytest.fixture
def tiny_project(tiny_terrains: Path, tmp_path: Path) -> Path:
    """A fresh copy of the tiny project (params and terrains), without rollouts."""
    root = tmp_path / "project"
    shutil.copytree(tiny_terrains, root, ignore=shutil.ignore_patterns("rollouts"))
    return root


@pytest.fixture(scope="session")
def tiny_rollouts(tiny_terrains: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny project with its rollouts done (shared: copy before changing it)."""
    root = tmp_path_factory.mktemp("tiny-rollouts") / "project"
    shutil.copytree(tiny_terrains, root)
    result = run_module("quadtrav.rollouts", cwd=root)
    assert result.returncode == 0, result.stderr
    return root
