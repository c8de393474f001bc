"""The patch dataset file of one terrain set: ``data/datasets/<set>.npz``.

Readable with ``numpy.load``:

- ``patches``: float16 (N, P, P), heights in metres relative to the ground under the robot,
  rotated so the robot's heading runs along +x (columns, increasing index = ahead) and
  +y to its left (rows);
- ``label``: int8 (N,), 1 = traversable, 0 = not: the majority of the walks on the patch
  (``p > 0.5``; a tie keeps ``own``), see :mod:`quadtrav.dataset.repeats`;
- ``own``: int8 (N,), the outcome of the sample's own walk;
- ``p``: float32 (N,), the success fraction over the walks on the patch (its own included);
- ``walks``: int16 (N,), how many walks that is (1 without repeats);
- ``advancement``: float32 (N,), metres advanced along the heading over the label window;
- ``terrain``: int16 (N,), index into ``meta["terrains"]``;
- ``family``: int16 (N,), index into ``meta["families"]``;
- ``pose``: float32 (N, 3), x, y, yaw of the robot when the patch was taken;
- ``trial``: int32 (N,), the trial of the terrain's rollouts the sample was recorded in,
  and ``group``: int32 (N,), that trial's seeded start (its repeats share it); -1 where a
  set was built without rollouts to point to. Protocols that hold out whole trajectories
  split by them (:mod:`quadtrav.protocols.splits`);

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

_DTYPES = {"patches": np.float16, "label": np.int8, "own": np.int8, "p": np.float32,
           "walks": np.int16, "advancement": np.float32, "terrain": np.int16,
           "family": np.int16, "pose": np.float32, "trial": np.int32, "group": np.int32}
_ARRAYS = tuple(_DTYPES)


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
    own: np.ndarray | None = None
    """Default: ``label`` (one walk per patch), as are ``p`` and ``walks = 1``."""
    p: np.ndarray | None = None
    walks: np.ndarray | None = None
    trial: np.ndarray | None = None
    """Default: -1 (unknown), as is ``group``."""
    group: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.own is None:
            self.own = np.asarray(self.label).copy()
        if self.p is None:
            self.p = np.asarray(self.label, np.float32).copy()
        if self.walks is None:
            self.walks = np.ones(len(self.label), np.int16)
        if self.trial is None:
            self.trial = np.full(len(self.label), -1, np.int32)
        if self.group is None:
            self.group = np.full(len(self.label), -1, np.int32)

    def __len__(self) -> int:
        return len(self.label)

    @property
    def traversable_share(self) -> float:
        return float(self.label.mean()) if len(self) else float("nan")

    def arrays(self) -> dict[str, np.ndarray]:
        return {key: getattr(self, key).astype(dtype, copy=False)
                for key, dtype in _DTYPES.items()}

    def subset(self, rows: np.ndarray, **meta: Any) -> PatchSet:
        """The samples at ``rows`` (indices or a mask), ``meta`` updated with ``meta``."""
        arrays = self.arrays()
        return PatchSet(**{key: arrays[key][rows] for key in _ARRAYS},
                        meta={**self.meta, **meta})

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
        for key in ("label", "own"):
            if not np.isin(arrays[key], (0, 1)).all():
                raise QuadtravError(path, f"'{key}' must be 0 or 1")
        if not ((arrays["p"] >= 0) & (arrays["p"] <= 1)).all():
            raise QuadtravError(path, "'p' must lie in [0, 1]")
        return cls(**arrays, meta=meta)
