"""Batches from PatchSet files, and every way a dataset file can be unusable."""

import numpy as np
import pytest
import torch

from quadtrav.errors import QuadtravError
from quadtrav.train.data import PatchDataModule, load_patches

from .conftest import PATCH, synthetic_set


@pytest.fixture
def files(tmp_path):
    train, val = tmp_path / "train.npz", tmp_path / "val.npz"
    synthetic_set(300, seed=1).save(train)
    synthetic_set(100, seed=2).save(val)
    return train, val


def epoch_labels(loader) -> list[torch.Tensor]:
    return [y for _, y in loader]


def test_batches_are_float32_from_float16_memory(files):
    dm = PatchDataModule(*files, batch_size=64, seed=0, patch_size=PATCH)
    dm.setup("fit")
    assert dm.train.patches.dtype == torch.float16  # kept at half size in memory
    x, y = next(iter(dm.train_dataloader()))
    assert x.dtype == torch.float32 and x.shape == (64, 1, PATCH, PATCH)
    assert y.dtype == torch.int64 and y.shape == (64,)
    stored = synthetic_set(300, seed=1)
    assert set(np.unique(x.numpy())) <= set(np.unique(stored.patches.astype(np.float32)))


def test_each_epoch_is_a_seeded_permutation(files):
    def two_epochs(seed):
        dm = PatchDataModule(*files, batch_size=64, seed=seed)
        dm.setup()
        loader = dm.train_dataloader()
        return [torch.cat([x.flatten(1)[:, :4] for x, _ in loader]) for _ in range(2)]

    first, second = two_epochs(0)
    assert len(first) == 300
    assert not torch.equal(first, second)  # reshuffled every epoch
    assert torch.equal(torch.sort(first, 0).values, torch.sort(second, 0).values)
    again = two_epochs(0)
    assert torch.equal(first, again[0]) and torch.equal(second, again[1])
    assert not torch.equal(first, two_epochs(1)[0])


def test_a_fixed_epoch_size_draws_fresh_samples_each_epoch(files):
    dm = PatchDataModule(*files, batch_size=64, seed=0, epoch_samples=100)
    dm.setup()
    loader = dm.train_dataloader()
    first, second = ([x.flatten(1)[:, :4] for x, _ in loader] for _ in range(2))
    first, second = torch.cat(first), torch.cat(second)
    assert len(first) == len(second) == 100  # of 300
    assert len(torch.unique(first, dim=0)) == 100  # without replacement within an epoch
    assert not torch.equal(first, second)
    bigger = PatchDataModule(*files, batch_size=64, seed=0, epoch_samples=450)
    bigger.setup()
    assert sum(len(y) for _, y in bigger.train_dataloader()) == 450  # more than the set


def test_validation_batches_keep_file_order(files):
    dm = PatchDataModule(*files, batch_size=64, seed=0)
    dm.setup()
    labels = torch.cat(epoch_labels(dm.val_dataloader()))
    assert torch.equal(labels, torch.from_numpy(synthetic_set(100, seed=2).label.astype(np.int64)))


def test_missing_file_is_named(tmp_path):
    with pytest.raises(QuadtravError, match=r"nowhere\.npz: no such dataset file"):
        load_patches(tmp_path / "nowhere.npz")


def test_corrupt_file_is_named(tmp_path, files):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(files[0].read_bytes()[:500])
    with pytest.raises(QuadtravError, match=r"bad\.npz: cannot read dataset"):
        load_patches(bad)


@pytest.mark.parametrize("label", [0, 1])
def test_one_class_labels_are_refused(tmp_path, label):
    path = tmp_path / "one.npz"
    synthetic_set(50, seed=3, traversable_share=float(label)).save(path)
    with pytest.raises(QuadtravError, match=r"one\.npz: all 50 labels are .*both classes"):
        load_patches(path)


def test_wrong_patch_size_and_nan_are_refused(tmp_path, files):
    with pytest.raises(QuadtravError, match=r"patches are 16 x 16 but models\.x\.patch_size is 32"):
        load_patches(files[0], 32, "models.x.patch_size")
    patch_set = synthetic_set(50, seed=4)
    patch_set.patches[3, 2, 2] = np.nan
    patch_set.save(tmp_path / "nan.npz")
    with pytest.raises(QuadtravError, match="NaN"):
        load_patches(tmp_path / "nan.npz")


def test_soft_batches_carry_each_patchs_success_fraction(tmp_path):
    patch_set = synthetic_set(200, seed=3)
    patch_set.p = np.where(patch_set.label == 1, 0.75, 0.25).astype(np.float32)
    path = tmp_path / "soft.npz"
    patch_set.save(path)
    dm = PatchDataModule(path, path, batch_size=64, seed=0, target="soft")
    dm.setup("fit")
    for x, y, p in dm.train_dataloader():
        assert p.dtype == torch.float32 and len(p) == len(y) == len(x)
        np.testing.assert_array_equal(p.numpy(), np.where(y.numpy() == 1, 0.75, 0.25))
    hard = PatchDataModule(path, path, batch_size=64, seed=0)
    hard.setup("fit")
    assert all(len(batch) == 2 for batch in hard.train_dataloader())  # patches, labels


def test_success_fractions_outside_0_1_are_refused(tmp_path):
    patch_set = synthetic_set(50, seed=4)
    patch_set.p = np.full(50, 1.5, np.float32)
    patch_set.save(tmp_path / "bad_p.npz")
    with pytest.raises(QuadtravError, match=r"bad_p\.npz: 'p' must lie in \[0, 1\]"):
        load_patches(tmp_path / "bad_p.npz")
