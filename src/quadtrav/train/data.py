"""Training and validation batches from PatchSet files (``data/datasets/<set>.npz``).

Each file is loaded once; only its patches and labels are kept. Patches stay float16 in
memory (350k patches of 32 x 32 are 0.7 GB, twice that as float32) and each batch is
gathered and converted to float32 as it is drawn. There is no normalisation here: patches
are already heights in metres relative to the ground under the robot (the dataset stage
subtracts it) and the model scales them by its own ``input_scale``, so a checkpoint
applies the same normalisation wherever it is used.

Training and validation sets come from different terrains (``train12``/``train60`` vs
``val``); nothing here splits a set by patch, since neighbouring patches of one terrain are
near copies. Training batches are shuffled by a generator seeded from the config, so the
same seed gives the same batches.
"""

from __future__ import annotations

from pathlib import Path

import lightning as L
import torch
from torch.utils.data import BatchSampler, DataLoader, RandomSampler, SequentialSampler

from quadtrav.train.patches import PatchBatches, PatchTensors, load_patches

__all__ = ["PatchBatches", "PatchDataModule", "PatchTensors", "load_patches"]


class PatchDataModule(L.LightningDataModule):
    """Shuffled training batches and ordered validation batches over two PatchSet files.

    Each training epoch is a fresh shuffle of the training set, or, with ``epoch_samples``,
    that many samples of it (a new draw each epoch; more than the set repeats it).

    ``train`` and ``val`` are file paths (loaded and checked in :meth:`setup`) or sets
    already loaded with :func:`load_patches`. With ``target="soft"`` batches carry each
    patch's success fraction p as a third tensor (see :mod:`quadtrav.train.module`).
    With ``mirror``, half the training patches, drawn afresh each batch, are mirrored
    across the heading axis (:class:`~quadtrav.train.patches.PatchBatches`).
    """

    def __init__(self, train: str | Path | PatchTensors, val: str | Path | PatchTensors,
                 batch_size: int, seed: int, patch_size: int | None = None,
                 num_workers: int = 0, pin_memory: bool = False,
                 size_key: str = "patch_size", epoch_samples: int = 0,
                 target: str = "hard", mirror: bool = False):
        super().__init__()
        self.epoch_samples, self.mirror = epoch_samples, mirror
        self.soft = target == "soft"
        self._sources = (train, val)
        self.batch_size, self.seed = batch_size, seed
        self.patch_size, self.size_key = patch_size, size_key
        self.num_workers, self.pin_memory = num_workers, pin_memory
        self.train: PatchTensors | None = None
        self.val: PatchTensors | None = None
        self._generator: torch.Generator | None = None
        self._mirror_generator: torch.Generator | None = None

    def setup(self, stage: str | None = None) -> None:
        """Load both sets (once; later calls do nothing)."""
        if self.train is None:
            self.train, self.val = (
                source if isinstance(source, PatchTensors)
                else load_patches(source, self.patch_size, self.size_key)
                for source in self._sources
            )
            self._generator = torch.Generator().manual_seed(self.seed)
            # its own stream: mirroring on or off leaves the shuffle the same
            self._mirror_generator = torch.Generator().manual_seed(self.seed + 1)

    def train_dataloader(self) -> DataLoader:
        assert self.train is not None, "call setup() first"
        sampler = RandomSampler(range(len(self.train)), generator=self._generator,
                                num_samples=self.epoch_samples or None)
        return self._loader(self.train, BatchSampler(sampler, self.batch_size, drop_last=False),
                            self._mirror_generator if self.mirror else None)

    def val_dataloader(self) -> DataLoader:
        assert self.val is not None, "call setup() first"
        sampler = SequentialSampler(range(len(self.val)))
        return self._loader(self.val, BatchSampler(sampler, self.batch_size, drop_last=False))

    def _loader(self, data: PatchTensors, sampler: BatchSampler,
                mirror: torch.Generator | None = None) -> DataLoader:
        # batch_size=None: the sampler yields whole index lists and PatchBatches gathers
        # each batch in one indexing call, instead of collating samples one by one.
        return DataLoader(PatchBatches(data, self.soft, mirror), sampler=sampler,
                          batch_size=None,
                          num_workers=self.num_workers, pin_memory=self.pin_memory,
                          persistent_workers=self.num_workers > 0)
