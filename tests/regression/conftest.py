"""Synthetic regression work directories: the metrics files a CI run writes, with chosen
numbers, a params.yaml of the CI profile, and a policy and references beside them."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from quadtrav.regression.workdir import profile_params

from ..conftest import ROOT

PROFILE = "ci"


@pytest.fixture(scope="session")
def ci_params() -> str:
    """params.yaml of this checkout's CI profile (composed once: Hydra takes a second)."""
    return profile_params(ROOT, PROFILE)


def write_metrics(workdir: Path, improved: float = 0.80, baseline: float = 0.75,
                  geometric: float = 0.70, success: float = 0.5,
                  cell: float | None = None) -> None:
    """The metrics files the checks read; the improved ablation cell's mean over seeds is
    ``cell`` (default: the improved CNN's accuracy)."""
    for name, accuracy in (("improved", improved), ("baseline", baseline),
                           ("geometric", geometric)):
        path = workdir / "reports/metrics" / f"{name}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"accuracy": accuracy, "fpr": 0.3}))
    sources = {name: {"success_rate": success, "episodes": 16}
               for name in ("none", "geometric", "baseline", "improved")}
    (workdir / "reports/navigation.json").write_text(json.dumps({"sources": sources}))
    cells = {"improved-train60-adam": {"mean": {"accuracy": improved if cell is None else cell}}}
    (workdir / "reports/comparison.json").write_text(json.dumps({"cells": cells}))


@pytest.fixture
def setup(tmp_path: Path, ci_params: str) -> dict[str, Path]:
    """A work directory holding metrics (improved 0.80, baseline 0.75, success 0.5), the
    committed policy copied, and references equal to the metrics."""
    workdir = tmp_path / "work"
    workdir.mkdir()
    (workdir / "params.yaml").write_text(ci_params)
    write_metrics(workdir)
    policy = tmp_path / "regression.yaml"
    shutil.copy(ROOT / ".ci/regression.yaml", policy)
    reference = tmp_path / "reference_metrics.json"
    reference.write_text(json.dumps({
        "profile": PROFILE, "commit": "abc123", "measured_at": "2026-01-01T00:00:00+00:00",
        "metrics": {"improved_accuracy": 0.80, "baseline_accuracy": 0.75,
                    "improved_cell_accuracy": 0.80, "navigation_success_improved": 0.5},
    }))
    return {"workdir": workdir, "policy": policy, "reference": reference}
