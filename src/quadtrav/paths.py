"""Where the project is: its root, and the workspace whose MLflow store every run shares."""

from __future__ import annotations

from pathlib import Path

_MARKERS = ("dvc.yaml", "pyproject.toml")
# DVC runs queued experiments in temporary copies at <workspace>/.dvc/tmp/exps/<tmpdir>.
_DVC_EXPERIMENT_DIR = (".dvc", "tmp", "exps")


def project_root(start: Path | None = None) -> Path:
    """The nearest directory at or above ``start`` (default: cwd) holding dvc.yaml or
    pyproject.toml; failing that, the checkout this package was installed from."""
    here = (start or Path.cwd()).resolve()
    for candidate in (here, *here.parents):
        if any((candidate / marker).is_file() for marker in _MARKERS):
            return candidate
    return Path(__file__).resolve().parents[2]


def workspace_root(start: Path | None = None) -> Path:
    """The user's workspace: :func:`project_root`, or, inside a DVC experiment's temporary
    copy, the workspace that queued it (so its runs land in the same MLflow store)."""
    root = project_root(start)
    parts = root.parts
    n = len(_DVC_EXPERIMENT_DIR)
    for i in range(len(parts) - n):
        if parts[i : i + n] == _DVC_EXPERIMENT_DIR:
            return Path(*parts[:i])
    return root
