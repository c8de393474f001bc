"""One PatchSet file as training tensors, checked: :func:`load_patches`, :class:`PatchBatches`.

Only torch is needed here (no Lightning), so a bad dataset file fails within a second or
two of starting the stage. See :mod:`quadtrav.train.data` for how batches are drawn.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from quadtrav.dataset.records import PatchSet
from quadtrav.errors import QuadtravError


@dataclass
class PatchTensors:
    """The patches (float16, N x P x P), hard labels (int64, N) and success fractions p
    (float32, N: the share of the walks over each patch that got through) of one set."""

    patches: torch.Tensor
    labels: torch.Tensor
    path: Path
    p: torch.Tensor | None = None
    geometry: dict | None = None
    """The patch geometry the patches were cut with (the file's ``meta["patch"]``: size,
    side_m, ahead_m), recorded in the checkpoints trained on them."""

    def __len__(self) -> int:
        return len(self.labels)

    @property
    def traversable_share(self) -> float:
        return float(self.labels.float().mean())


def load_patches(path: str | Path, patch_size: int | None = None,
                 size_key: str = "patch_size") -> PatchTensors:
    """Read one PatchSet file for training; every fault is one :class:`QuadtravError`.

    ``patch_size`` (if given) must match the file's patches; ``size_key`` names the config
    key it came from, for the error message.
    """
    path = Path(path)
    return patch_tensors(PatchSet.load(path), path, patch_size, size_key)


def patch_tensors(patch_set: PatchSet, path: str | Path, patch_size: int | None = None,
                  size_key: str = "patch_size", both_classes: bool = True) -> PatchTensors:
    """A PatchSet already in memory (read from ``path``, or cut from it) for training,
    checked as :func:`load_patches` checks a file (``both_classes=False``: a set only
    scored, never trained on, may hold one class)."""
    path = Path(path)
    if len(patch_set) == 0:
        raise QuadtravError(path, "dataset has no patches")
    patches = np.ascontiguousarray(patch_set.patches, dtype=np.float16)
    if patch_size is not None and patches.shape[1] != patch_size:
        raise QuadtravError(path, f"patches are {patches.shape[1]} x {patches.shape[2]} but "
                                  f"{size_key} is {patch_size}")
    chunk = 16_384  # checked in chunks: a whole-set mask would be another N x P x P bytes
    for start in range(0, len(patches), chunk):
        if not np.isfinite(patches[start:start + chunk]).all():
            raise QuadtravError(path, "patches contain NaN or infinite heights")
    labels = patch_set.label.astype(np.int64)
    classes = np.unique(labels)
    if len(classes) < 2 and both_classes:
        kind = "traversable (1)" if classes[0] == 1 else "non-traversable (0)"
        raise QuadtravError(path, f"all {len(labels)} labels are {kind}: a classifier needs "
                                  "both classes")
    p = np.asarray(patch_set.p, dtype=np.float32)  # PatchSet.load checked it is in [0, 1]
    geometry = patch_set.meta.get("patch")
    return PatchTensors(torch.from_numpy(patches), torch.from_numpy(labels), path,
                        torch.from_numpy(p), dict(geometry) if geometry else None)


def mirrored(patches: torch.Tensor) -> torch.Tensor:
    """Patches mirrored across the robot's heading axis: rows are the lateral offset v
    (:mod:`quadtrav.dataset.patches`), so the mirror image reverses them; columns (ahead)
    and the ground height under the robot are unchanged."""
    return torch.flip(patches, dims=(-2,))


class PatchBatches(torch.utils.data.Dataset):
    """Indexed by a list of sample indices (from a BatchSampler): one float32 batch of
    patches and their hard labels, and with ``soft`` their success fractions p too.

    With a ``mirror`` generator, each patch of a batch is :func:`mirrored` with probability
    1/2, drawn from that generator (so a seed gives the same batches); labels and p stay."""

    def __init__(self, data: PatchTensors, soft: bool = False,
                 mirror: torch.Generator | None = None):
        if soft and data.p is None:
            raise ValueError(f"{data.path}: soft targets need the patches' success fractions")
        self.data, self.soft, self.mirror = data, soft, mirror

    def __len__(self) -> int:
        return len(self.data)

    def __getitem__(self, indices: list[int]) -> tuple[torch.Tensor, ...]:
        index = torch.as_tensor(indices)
        patches = self.data.patches[index].to(torch.float32).unsqueeze(1)
        if self.mirror is not None:
            flip = torch.rand(len(index), generator=self.mirror) < 0.5
            patches[flip] = mirrored(patches[flip])
        if self.soft:
            assert self.data.p is not None
            return patches, self.data.labels[index], self.data.p[index]
        return patches, self.data.labels[index]
