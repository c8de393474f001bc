"""Syncing the work directory: the checkout's files in, stale ones out, its own state kept."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from quadtrav.errors import QuadtravError
from quadtrav.regression.workdir import make_repo, sync


def git(cwd: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True,
                          text=True).stdout


@pytest.fixture
def checkout(tmp_path: Path) -> Path:
    root = tmp_path / "checkout"
    pipeline = ("stages:\n  make:\n    cmd: x\n    deps: [reports/kept, src/pkg]\n"
                "    metrics: [reports/metrics/x.json: {cache: false}]\n"
                "  per:\n    foreach: [a, b]\n    do:\n      cmd: y\n"
                "      deps: [reports/metrics]\n      outs: [\"reports/kept/out_${item}.json\"]\n")
    for name, text in {"dvc.yaml": pipeline, "src/pkg/a.py": "a = 1\n",
                       "src/pkg/b.py": "b = 2\n", ".gitignore": "build/\nignored.txt\n",
                       "dvc.lock": "checkout's lock\n", "reports/metrics/x.json": "{}\n",
                       "reports/kept/profile.json": "a kept profile's report\n",
                       "reports/kept/out_a.json": "a stage's output\n"}.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    git(root, "init", "-q")
    git(root, "add", "-A")
    git(root, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "c")
    (root / "new.py").write_text("untracked, not ignored\n")
    (root / "ignored.txt").write_text("ignored\n")
    return root


def test_sync_copies_the_checkout_keeps_state_and_removes_stale_files(checkout: Path):
    workdir = checkout / "build/regression"
    first = sync(checkout, workdir)
    assert (workdir / "src/pkg/a.py").read_text() == "a = 1\n"
    assert (workdir / "new.py").is_file() and not (workdir / "ignored.txt").exists()
    assert not (workdir / "dvc.lock").exists() and not (workdir / "reports/metrics").exists()
    # a pipeline input in a kept folder (read by a stage, written by none) is copied; outputs not
    assert (workdir / "reports/kept/profile.json").read_text() == "a kept profile's report\n"
    assert not (workdir / "reports/kept/out_a.json").exists()
    assert first.copied == 6 and first.removed == 0

    for name, text in {"data/rollouts/m.npz": "state", ".dvc/cache/ab/cd": "cache",
                       "dvc.lock": "own lock", "mlflow.db": "store",
                       "reports/metrics/improved.json": "{}", "src/pkg/stale.py": "old",
                       "src/gone/only.py": "old"}.items():
        (workdir / name).parent.mkdir(parents=True, exist_ok=True)
        (workdir / name).write_text(text)
    (checkout / "src/pkg/b.py").write_text("b = 3  # edited\n")
    (checkout / "src/pkg/a.py").unlink()  # deleted in the checkout (still tracked)

    second = sync(checkout, workdir)
    assert (workdir / "src/pkg/b.py").read_text() == "b = 3  # edited\n"
    assert not (workdir / "src/pkg/a.py").exists()
    assert not (workdir / "src/pkg/stale.py").exists() and not (workdir / "src/gone").exists()
    for name, text in {"data/rollouts/m.npz": "state", ".dvc/cache/ab/cd": "cache",
                       "dvc.lock": "own lock", "mlflow.db": "store",
                       "reports/metrics/improved.json": "{}"}.items():
        assert (workdir / name).read_text() == text, name
    assert (second.copied, second.removed) == (1, 3)
    assert sync(checkout, workdir).copied == 0  # nothing changed: nothing copied

    make_repo(workdir, "one commit")
    assert git(workdir, "rev-list", "--count", "HEAD").strip() == "1"
    make_repo(workdir, "again")
    assert git(workdir, "rev-list", "--count", "HEAD").strip() == "1"


def test_sync_refuses_an_unignored_workdir_inside_the_checkout(checkout: Path):
    with pytest.raises(QuadtravError, match="must be git-ignored"):
        sync(checkout, checkout / "work")
    with pytest.raises(QuadtravError, match="must not be the checkout"):
        sync(checkout, checkout)
