"""A tiny project for the study: heightmaps, and dataset files whose poses point into them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from quadtrav.config import compose, params_text
from quadtrav.dataset.config import PatchConfig
from quadtrav.dataset.patches import extract
from quadtrav.dataset.records import PatchSet
from quadtrav.heightmap import Heightmap

GEOMETRY = PatchConfig(size=16, side_m=0.8, ahead_m=0.15)
"""The tiny project's dataset files are cut at this geometry (0.05 m, as the maps)."""
SETS = {"train12": (600, 1), "train60": (900, 2), "val": (300, 3), "test": (300, 4)}


def step_map(name: str, step_x: float) -> Heightmap:
    """A 4 x 3 m map at 0.05 m, flat but for a 0.3 m step up at ``x = step_x``."""
    x = np.arange(81) * 0.05
    heights = np.where(x >= step_x, 0.3, 0.0)[None, :].repeat(61, axis=0)
    return Heightmap(heights, 0.05, {"name": name, "family": "stairs"})


def write_project(root: Path, study: dict) -> Path:
    """params.yaml (small trainings, ``study`` merged in), data/terrains with an index and
    data/datasets cut at :data:`GEOMETRY`: a pose is traversable when the step is more than
    0.6 m ahead of it (so within reach of the default patch, not of a short one)."""
    cfg = compose()
    for name in cfg.models:
        cfg.models[name].patch_size = GEOMETRY.size
        cfg.models[name].filters = [4, 4]
    cfg.train = OmegaConf.merge(cfg.train, {"batch_size": 64, "progress_bar": False,
                                            "num_threads": 1})
    for key, value in study.items():  # replaced, not merged: the levers are the test's own
        cfg.study[key] = value
    root.mkdir(parents=True)
    (root / "params.yaml").write_text(params_text(cfg))
    index: dict[str, list] = {}
    for set_name, (n, seed) in SETS.items():
        rng = np.random.default_rng(seed)
        names = [f"{set_name}-{k}" for k in range(2)]
        index[set_name] = []
        parts = []
        for k, name in enumerate(names):
            heightmap = step_map(name, 2.5 + 0.2 * k)
            file = root / "data" / "terrains" / set_name / f"{name}.npz"
            heightmap.save(file)
            index[set_name].append({"name": name, "file": f"{set_name}/{name}.npz",
                                    "family": "stairs"})
            m = n // 2
            x, y = rng.uniform(0.8, 2.4, m), rng.uniform(1.0, 2.0, m)
            yaw = rng.uniform(-0.3, 0.3, m)
            label = (2.5 + 0.2 * k - x > 0.6).astype(np.int8)
            parts.append((extract(heightmap, x, y, yaw, GEOMETRY), label,
                          np.stack([x, y, yaw], 1), np.full(m, k)))
        patches, label, pose, terrain = (np.concatenate(a) for a in zip(*parts, strict=True))
        PatchSet(patches=patches.astype(np.float16), label=label,
                 advancement=label.astype(np.float32), terrain=terrain.astype(np.int16),
                 family=np.zeros(len(label), np.int16), pose=pose.astype(np.float32),
                 meta={"set": set_name, "terrains": names, "families": ["stairs"],
                       "patch": {"size": GEOMETRY.size, "side_m": GEOMETRY.side_m,
                                 "ahead_m": GEOMETRY.ahead_m}},
                 ).save(root / "data" / "datasets" / f"{set_name}.npz")
    (root / "data" / "terrains" / "index.json").write_text(json.dumps(index))
    return root


TINY_STUDY = {
    "seeds": [0, 1], "max_samples": 2400, "epoch_samples": 600, "patience": 2,
    "reference": "paper",
    "levers": {
        "paper": {"about": "reference", "patch": {"size": 16, "side_m": 0.8, "ahead_m": 0.15}},
        "mirror": {"about": "mirrored", "mirror": True},
        "short": {"about": "a patch that sees 0.3 m ahead",
                  "patch": {"size": 16, "side_m": 0.4, "ahead_m": 0.0}},
    },
}


@pytest.fixture
def study_project(tmp_path: Path) -> Path:
    return write_project(tmp_path / "project", TINY_STUDY)
