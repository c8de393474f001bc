"""Traversability classifiers: anything that maps robot-frame patches to P(traversable).

A patch is what :func:`quadtrav.dataset.patches.extract` cuts: (P, P) heights in metres
relative to the ground under the robot, the robot's heading along +x (columns, increasing
index = ahead) and its left along +y (rows). A classifier returns, for each patch, the
probability that the robot can cross it (float32 in [0, 1]).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
import torch

from quadtrav.dataset.config import PatchConfig
from quadtrav.errors import QuadtravError
from quadtrav.train.checkpoint import load_checkpoint, read_checkpoint
from quadtrav.train.model import TraversabilityCNN, traversable_probability

DEFAULT_CHUNK = 4096
"""Patches per forward pass: bounds memory (the improved CNN's first feature map is
32 x 30 x 30 floats, 115 kB per patch) while keeping batches large enough to be fast."""


@runtime_checkable
class Classifier(Protocol):
    """Maps (N, P, P) patches (metres, robot frame) to float32 (N,) P(traversable)."""

    name: str

    def predict(self, patches: np.ndarray) -> np.ndarray: ...


@dataclass
class CNNClassifier:
    """A trained :class:`TraversabilityCNN`, run on the CPU in inference mode."""

    net: TraversabilityCNN
    name: str = "cnn"
    chunk: int = DEFAULT_CHUNK
    info: dict[str, Any] | None = None
    """The checkpoint's ``info`` (model name, training set, ...), when loaded from one."""

    def __post_init__(self) -> None:
        self.net.eval()
        if self.chunk < 1:
            raise ValueError(f"chunk must be at least 1, got {self.chunk}")

    @property
    def patch_size(self) -> int:
        """P: the network takes (P, P) patches."""
        return int(self.net.arch["patch_size"])

    @classmethod
    def from_checkpoint(cls, path: str | Path, name: str | None = None,
                        chunk: int = DEFAULT_CHUNK) -> CNNClassifier:
        """The CNN of a ``best.ckpt``; ``name`` defaults to the checkpoint's model name,
        else its folder's name (``data/models/<name>/best.ckpt``). Faults are one
        :class:`~quadtrav.errors.QuadtravError` naming the file."""
        path = Path(path)
        info = dict(read_checkpoint(path)["info"])
        net = load_checkpoint(path)
        return cls(net=net, name=name or str(info.get("model") or path.parent.name),
                   chunk=chunk, info=info)

    def predict(self, patches: np.ndarray) -> np.ndarray:
        """float32 (N,) P(traversable) of (N, P, P) patches, ``chunk`` patches at a time."""
        patches = np.asarray(patches)
        if patches.ndim != 3 or patches.shape[1:] != (self.patch_size, self.patch_size):
            raise ValueError(f"{self.name} takes (N, {self.patch_size}, {self.patch_size}) "
                             f"patches, got shape {patches.shape}")
        out = np.empty(len(patches), np.float32)
        with torch.inference_mode():
            for start in range(0, len(patches), self.chunk):
                block = np.ascontiguousarray(patches[start:start + self.chunk], np.float32)
                logits = self.net(torch.from_numpy(block))
                out[start:start + len(block)] = traversable_probability(logits).numpy()
        return out


def check_geometry(classifier: CNNClassifier, patch: PatchConfig, path: str | Path,
                   key: str = "dataset.patch") -> None:
    """Refuse a CNN trained on patches of another geometry than ``patch`` (``key`` names
    where that geometry is configured): one error naming both geometries. A checkpoint
    that did not record its training geometry is checked for its input size only; one
    that recorded a geometry without ``heights`` was trained on 'base' heights (they came
    before the setting)."""
    wanted = {"size": patch.size, "side_m": patch.side_m, "ahead_m": patch.ahead_m,
              "heights": patch.heights}
    recorded = (classifier.info or {}).get("patch")
    stored = ({"heights": "base", **recorded} if recorded
              else {"size": classifier.patch_size})

    def same(name: str) -> bool:
        if name == "heights":
            return stored[name] == wanted[name]
        return math.isclose(float(stored[name]), float(wanted[name]), rel_tol=1e-9)

    if any(name in stored and not same(name) for name in wanted):
        def geometry(values: dict[str, Any]) -> str:
            return ", ".join(f"{name} {values[name]:g}" if name != "heights"
                             else f"heights {values[name]}"
                             for name in wanted if name in values)

        raise QuadtravError(path, f"trained on patches of {geometry(stored)}, but {key} is "
                                  f"{geometry(wanted)}: a CNN reads only the patch geometry "
                                  "it was trained on")


def classifier_files(names: list[str], models_dir: Path, eval_dir: Path) -> dict[str, Path]:
    """The file each classifier is loaded from (what its maps depend on)."""
    from quadtrav.evaluate.stage import GEOMETRIC

    files = {GEOMETRIC: eval_dir / "geometric.json",
             **{name: models_dir / name / "best.ckpt" for name in names}}
    for name, path in files.items():
        if not path.is_file():
            stage = "evaluate" if name == GEOMETRIC else f"train@{name}"
            raise QuadtravError(path, f"missing (run `dvc repro {stage}`)")
    return files


def load_classifier(name: str, path: Path, patch: PatchConfig) -> Any:
    """The geometric baseline or a trained model, checked against the patch geometry."""
    from quadtrav.evaluate.stage import GEOMETRIC, load_cnn

    if name != GEOMETRIC:
        return load_cnn(path, name, patch)
    from quadtrav.evaluate.geometric import GeometricClassifier

    classifier = GeometricClassifier.from_dict(json.loads(path.read_text()))
    spacing = patch.side_m / patch.size
    if not math.isclose(classifier.spacing_m, spacing, rel_tol=1e-6):
        raise QuadtravError(path, f"fitted on patches of {classifier.spacing_m:g} m spacing, "
                                  f"the patch geometry has {spacing:g} m (dataset.patch); "
                                  "run `dvc repro evaluate`")
    return classifier
