"""The regression work directory: a mirror of this checkout that keeps its own pipeline state.

:func:`sync` copies the checkout's files (tracked, and new ones git does not ignore) into the
work directory and deletes files that left the checkout, but keeps the work directory's own
state (:data:`KEEP`: stage outputs, DVC cache and lock, MLflow store), so a second run
reruns only the stages whose code or params changed. The one kind of file it copies into a
kept folder is a pipeline input: a committed file a stage reads and no stage writes (a kept
profile's report, such as ``reports/protocols_long/protocols.json``, which the summary reads).
:func:`make_repo` makes it a git repository with one commit (DVC wants one),
:func:`write_profile_params` composes its params.yaml, and :func:`repro` runs
``dvc repro`` in it with the output streamed.
"""

from __future__ import annotations

import fnmatch
import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

from quadtrav.atomic import write_text
from quadtrav.config import PARAMS_FILE, compose, params_text
from quadtrav.errors import QuadtravError

WORK_DIR = Path("build/regression")
STORE_FILE = "mlflow.db"
KEEP = (
    "data", "reports",             # stage outputs (reports/ of the checkout are the default
                                   # pipeline's; DVC would see them as changed outputs)
    "dvc.lock", PARAMS_FILE,       # the work directory's own lock; params composed for it
    ".dvc/cache", ".dvc/tmp",      # DVC's cache of outputs and its run state
    STORE_FILE, "mlruns", "mlartifacts",  # its own MLflow store and artifacts
    "regression.md", "regression.json",   # the check's outputs
    ".git",                        # made afresh by make_repo
)
"""Work-directory paths that sync never overwrites from the checkout nor deletes."""


@dataclass
class SyncStats:
    copied: int
    unchanged: int
    removed: int


def is_kept(relative: str) -> bool:
    return any(relative == keep or relative.startswith(f"{keep}/") for keep in KEEP)


def checkout_files(root: Path) -> list[str]:
    """The checkout's files: tracked (still present) and new ones git does not ignore."""
    listed = _git(root, "ls-files", "-z", "--cached", "--others", "--exclude-standard").stdout
    names = sorted({name for name in listed.decode().split("\0") if name})
    return [name for name in names if (root / name).is_file()]


def sync(root: Path, workdir: Path) -> SyncStats:
    """Mirror ``root``'s checkout files into ``workdir``, keeping :data:`KEEP`."""
    root, workdir = root.resolve(), workdir.resolve()
    if workdir == root or root.is_relative_to(workdir):
        raise QuadtravError(workdir, "the work directory must not be the checkout or above it")
    if workdir.is_relative_to(root) and _git(root, "check-ignore", "-q", str(workdir),
                                             check=False).returncode != 0:
        raise QuadtravError(workdir, "a work directory inside the checkout must be git-ignored "
                                     "(build/ is)")
    listed = checkout_files(root)
    inputs = pipeline_inputs(root, [name for name in listed if is_kept(name)])
    files = [name for name in listed if not is_kept(name)] + inputs
    copied = unchanged = 0
    for name in files:
        source, dest = root / name, workdir / name
        if _same(source, dest):
            unchanged += 1
            continue
        dest.parent.mkdir(parents=True, exist_ok=True)
        if dest.is_symlink() or dest.is_file():
            dest.unlink()
        shutil.copy2(source, dest)
        copied += 1
    wanted = set(files)
    removed = 0
    folders = []
    for folder, dirnames, filenames in os.walk(workdir):
        here = Path(folder)
        prefix = here.relative_to(workdir).as_posix()
        prefix = "" if prefix == "." else f"{prefix}/"
        dirnames[:] = [d for d in dirnames if not is_kept(prefix + d)]  # never walk into KEEP
        folders += [here / d for d in dirnames]
        for filename in filenames:
            relative = prefix + filename
            if not is_kept(relative) and relative not in wanted:
                (here / filename).unlink()
                removed += 1
    for folder in sorted(folders, key=lambda f: len(f.parts), reverse=True):
        if not folder.is_symlink() and not any(folder.iterdir()):
            folder.rmdir()  # emptied: every file in it left the checkout
    return SyncStats(copied, unchanged, removed)


def pipeline_inputs(root: Path, names: Sequence[str]) -> list[str]:
    """Those of ``names`` that a stage of ``root``'s dvc.yaml depends on (the path itself or a
    folder above it) and no stage writes (an output, metric or plot of any stage; a templated
    ``${item}`` matches any name)."""
    dvc_file = root / "dvc.yaml"
    try:
        stages = (yaml.safe_load(dvc_file.read_text()) or {}).get("stages") or {}
    except (OSError, yaml.YAMLError) as exc:
        raise QuadtravError(dvc_file, f"cannot read the pipeline: {exc}") from exc
    deps, outs = set(), set()
    for stage in stages.values():
        stage = stage.get("do", stage)  # a foreach stage's template
        deps.update(_paths(stage.get("deps")))
        for key in ("outs", "metrics", "plots"):
            outs.update(_paths(stage.get(key)))
    return [name for name in names if _under_any(name, deps) and not _under_any(name, outs)]


def _paths(entries) -> list[str]:
    """The paths of a dvc.yaml list (``- path`` or ``- path: {options}``) as patterns, a
    template's ``${...}`` as ``*``."""
    return [re.sub(r"\$\{[^}]*\}", "*", next(iter(entry)) if isinstance(entry, dict)
                   else str(entry)) for entry in entries or ()]


def _under_any(name: str, patterns: set[str]) -> bool:
    return any(fnmatch.fnmatchcase(name, pattern) or fnmatch.fnmatchcase(name, f"{pattern}/*")
               for pattern in patterns)


def make_repo(workdir: Path, message: str) -> None:
    """Make ``workdir`` a git repository holding its files in one commit."""
    shutil.rmtree(workdir / ".git", ignore_errors=True)
    _git(workdir, "init", "-q")
    _git(workdir, "add", "-A")
    _git(workdir, "-c", "user.name=quadtrav regression", "-c", "user.email=regression@localhost",
         "commit", "-q", "--no-verify", "-m", message)


def write_profile_params(workdir: Path, profile: str, overrides: Sequence[str] = ()) -> Path:
    """Compose the work directory's conf/ with ``+profile=<profile>`` (and ``overrides``)
    into its params.yaml."""
    path = workdir / PARAMS_FILE
    write_text(path, profile_params(workdir, profile, overrides))
    return path


def profile_params(root: Path, profile: str, overrides: Sequence[str] = ()) -> str:
    return params_text(compose([f"+profile={profile}", *overrides], root))


def environment(workdir: Path) -> dict[str, str]:
    """Stage commands find this interpreter's ``python`` and ``dvc``, import the work
    directory's own copy of the package (writing no ``__pycache__`` into it: DVC hashes the
    source folders stages depend on, bytecode included), and log to its own MLflow store."""
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    src = str(workdir.resolve() / "src")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, (src, env.get("PYTHONPATH"))))
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env["MLFLOW_TRACKING_URI"] = f"sqlite:///{workdir.resolve() / STORE_FILE}"
    env["DVC_NO_ANALYTICS"] = "1"
    return env


def repro(workdir: Path) -> float:
    """Run ``dvc repro`` in ``workdir``, its output streamed; return the wall seconds."""
    started = time.perf_counter()
    result = subprocess.run([sys.executable, "-m", "dvc", "repro"], cwd=workdir,
                            env=environment(workdir))
    if result.returncode != 0:
        raise QuadtravError(workdir, f"dvc repro failed (exit {result.returncode}); "
                                     f"its output is above")
    return time.perf_counter() - started


def _same(source: Path, dest: Path) -> bool:
    if dest.is_symlink() or not dest.is_file():
        return False
    a, b = source.stat(), dest.stat()
    return a.st_size == b.st_size and a.st_mtime_ns == b.st_mtime_ns


def _git(cwd: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    try:
        return subprocess.run(["git", *args], cwd=cwd, capture_output=True, check=check)
    except subprocess.CalledProcessError as exc:
        problem = exc.stderr.decode(errors="replace").strip().splitlines()
        raise QuadtravError(cwd, f"git {args[0]} failed: "
                                 f"{problem[0] if problem else exc.returncode}") from exc
    except OSError as exc:
        raise QuadtravError(cwd, f"cannot run git: {exc}") from exc
