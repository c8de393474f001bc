"""A tiny project to run experiments in: separable synthetic train12/val/test sets."""

from __future__ import annotations

from pathlib import Path

import pytest

from quadtrav.config import compose, params_text

from ..train.conftest import PATCH, synthetic_set

# the same settings as Hydra overrides (the sweep app composes conf/) and in params.yaml
TINY = ["model=baseline", f"dataset.patch.size={PATCH}", "experiment.max_samples=2400",
        "experiment.epoch_samples=800", "experiment.patience=3", "train.batch_size=64",
        "train.progress_bar=false"]


def tiny_params(*extra: str) -> str:
    return params_text(compose([*TINY, *extra]))


@pytest.fixture
def exp_project(tmp_path: Path) -> Path:
    root = tmp_path / "project"
    data = root / "data" / "datasets"
    data.mkdir(parents=True)
    (root / "params.yaml").write_text(tiny_params())
    synthetic_set(600, seed=1, name="train12").save(data / "train12.npz")
    synthetic_set(300, seed=2, name="val").save(data / "val.npz")
    synthetic_set(400, seed=3, name="test").save(data / "test.npz")
    return root


