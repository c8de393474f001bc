"""A tiny project to run experiments in: separable synthetic train12/val/test sets."""

from __future__ import annotations

from pathlib import Path

import pytest

from quadtrav.config import compose, params_text

from ..train.conftest import PATCH, synthetic_project

# the same settings as Hydra overrides (the sweep app composes conf/) and in params.yaml
TINY = ["model=baseline", f"dataset.patch.size={PATCH}", "experiment.max_samples=2400",
        "experiment.epoch_samples=800", "experiment.patience=3", "train.batch_size=64",
        "train.progress_bar=false"]


def tiny_params(*extra: str) -> str:
    return params_text(compose([*TINY, *extra]))


@pytest.fixture
def exp_project(tmp_path: Path) -> Path:
    return synthetic_project(tmp_path / "project", tiny_params(),
                             {"train12": (600, 1), "val": (300, 2), "test": (400, 3)})


