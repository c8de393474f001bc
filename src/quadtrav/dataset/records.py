"""The patch dataset file of one terrain set: ``data/datasets/<set>.npz``.

Readable with ``numpy.load``:

- ``patches``: float16 (N, P, P), heights in metres relative to the ground under the robot,
  rotated so the robot's heading runs along +x (columns, increasing index = ahead) and
  +y to its left (rows);
- ``label``: int8 (N,), 1 = traversable, 0 = not;
- ``advancement``: float32 (N,), metres advanced along the heading over the label window;
- ``terrain``: int16 (N,), index into ``meta["terrains"]``;
- ``family``: int16 (N,), index into ``meta["families"]``;
- ``pose``: float32 (N, 3), x, y, yaw of the robot when the patch was taken;

and ``meta``: set name, patch geometry, label settings, terrain and family names, and the
hash of the inputs it was built from.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from quadtrav.atomic import write_bytes
from quadtrav.errors import QuadtravError
from quadtrav.npz import load_npz, npz_bytes

_ARRAYS = ("patches", "label", "advancement", "terrain", "family", "pose")


@dataclass
class PatchSet:
    """Every labeled patch of one terrain set."""

    patches: np.ndarray
    label: np.ndarray
    advancement: np.ndarray
    terrain: np.ndarray
    family: np.ndarray
    pose: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.label)

    @property
    def traversable_share(self) -> float:
        return float(self.label.mean()) if len(self) else float("nan")

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "patches": self.patches.astype(np.float16), "label": self.label.astype(np.int8),
            "advancement": self.advancement.astype(np.float32),
            "terrain": self.terrain.astype(np.int16), "family": self.family.astype(np.int16),
            "pose": self.pose.astype(np.float32),
        }

    def save(self, path: str | Path) -> Path:
        write_bytes(path, npz_bytes(self.arrays(), self.meta))
        return Path(path)

    @classmethod
    def load(cls, path: str | Path) -> PatchSet:
        """Read and check a dataset file; every fault is one :class:`QuadtravError`."""
        path = Path(path)
        arrays, meta = load_npz(path, "dataset", _ARRAYS,
                                missing_hint=" file (run the dataset stage first)")
        n = len(arrays["label"])
        if any(len(value) != n for value in arrays.values()):
            raise QuadtravError(path, "arrays differ in length")
        if arrays["patches"].ndim != 3 or arrays["patches"].shape[1] != arrays["patches"].shape[2]:
            raise QuadtravError(path, f"patches must be (N, P, P), got {arrays['patches'].shape}")
        if not np.isin(arrays["label"], (0, 1)).all():
            raise QuadtravError(path, "labels must be 0 or 1")
        return cls(**arrays, meta=meta)
