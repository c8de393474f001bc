"""Tiny synthetic patch sets and a project folder to train on, for the train tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from quadtrav.config import compose, params_text
from quadtrav.dataset.records import PatchSet

PATCH = 16


def synthetic_set(n: int, seed: int, patch: int = PATCH, traversable_share: float = 0.5,
                  name: str = "synthetic") -> PatchSet:
    """Flat, slightly rough patches (traversable) against patches with a 0.2-0.4 m step
    somewhere ahead of the robot (not traversable): separable by any CNN."""
    rng = np.random.default_rng(seed)
    label = (rng.random(n) < traversable_share).astype(np.int8)
    patches = rng.normal(0.0, 0.01, size=(n, patch, patch))
    for i in np.flatnonzero(label == 0):
        column = rng.integers(patch // 2, patch - 1)
        patches[i, :, column:] += rng.uniform(0.2, 0.4) * rng.choice([-1.0, 1.0])
    return PatchSet(
        patches=patches.astype(np.float16), label=label,
        advancement=np.where(label == 1, 0.6, 0.0).astype(np.float32),
        terrain=np.zeros(n, np.int16), family=np.zeros(n, np.int16),
        pose=np.zeros((n, 3), np.float32),
        meta={"set": name, "terrains": ["synthetic"], "families": ["synthetic"]},
    )


def tiny_params(**train) -> str:
    """The project's config with small patches and a few short epochs."""
    cfg = compose()
    for name in cfg.models:
        cfg.models[name].patch_size = PATCH if name == "baseline" else 24
    cfg.train = OmegaConf.merge(cfg.train, {
        "max_samples": 2400, "max_epochs": 3, "batch_size": 64, "progress_bar": False,
        "epoch_samples": 0,  # an epoch is one pass over these tiny sets
        "num_threads": 1,  # tiny batches; and the machine's cores may be busy elsewhere
        **train,
    })
    return params_text(cfg)


TRAIN_SETS = {"train12": (800, 1), "val": (300, 2)}
"""The train tests' synthetic sets: name -> (patches, seed)."""


def synthetic_project(root: Path, params: str, sets: dict[str, tuple[int, int]]) -> Path:
    """``root`` holding ``params`` as params.yaml and, in data/datasets/, a separable
    synthetic set per ``name: (patches, seed)``."""
    data = root / "data" / "datasets"
    data.mkdir(parents=True)
    (root / "params.yaml").write_text(params)
    for name, (n, seed) in sets.items():
        synthetic_set(n, seed=seed, name=name).save(data / f"{name}.npz")
    return root


@pytest.fixture
def project(tmp_path: Path) -> Path:
    """params.yaml plus separable train12/val sets at 16 x 16."""
    return synthetic_project(tmp_path / "project", tiny_params(), TRAIN_SETS)
