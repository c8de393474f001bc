"""Mirror augmentation: a mirrored patch is the patch of the mirrored terrain at the mirrored
pose; training batches mirror about half their patches, keep every label, and are seeded."""

import numpy as np
import torch

from quadtrav.dataset.config import PatchConfig
from quadtrav.dataset.patches import extract
from quadtrav.heightmap import Heightmap
from quadtrav.train.data import PatchDataModule
from quadtrav.train.patches import PatchBatches, mirrored, patch_tensors

from .conftest import synthetic_set


def test_a_mirrored_patch_is_the_patch_of_the_mirrored_terrain_and_pose():
    rng = np.random.default_rng(0)
    heights = rng.normal(0.0, 0.1, (81, 101))  # an asymmetric map, rows along y
    heightmap = Heightmap(heights, 0.05)
    flipped = Heightmap(heights[::-1].copy(), 0.05)  # the terrain mirrored across y = mid
    span_y = (heights.shape[0] - 1) * 0.05
    x, y = np.array([2.0, 3.1]), np.array([1.7, 2.2])
    yaw = np.array([0.4, -1.1])
    cfg = PatchConfig(size=20, side_m=1.0, ahead_m=0.3)
    patch = torch.from_numpy(extract(heightmap, x, y, yaw, cfg))
    # the mirrored robot: the same x, the mirrored y, the heading reflected (yaw -> -yaw)
    mirror_patch = torch.from_numpy(extract(flipped, x, span_y - y, -yaw, cfg))
    torch.testing.assert_close(mirrored(patch), mirror_patch, atol=1e-6, rtol=0)
    # rows are the lateral axis: the heading axis (columns) is untouched
    assert not torch.allclose(mirrored(patch), patch)
    torch.testing.assert_close(mirrored(mirrored(patch)), patch)


def test_training_batches_mirror_about_half_and_keep_their_labels():
    data = patch_tensors(synthetic_set(2000, seed=3), "synthetic.npz")
    plain = PatchBatches(data)
    indices = list(range(2000))
    flip = PatchBatches(data, mirror=torch.Generator().manual_seed(7))
    patches, labels = flip[indices]
    plain_patches, plain_labels = plain[indices]
    assert torch.equal(labels, plain_labels)
    same = (patches == plain_patches).flatten(1).all(1)
    mirror = (patches == mirrored(plain_patches)).flatten(1).all(1)
    assert bool((same | mirror).all())
    assert 0.45 < float(mirror.float().mean()) < 0.55
    again, _ = PatchBatches(data, mirror=torch.Generator().manual_seed(7))[indices]
    assert torch.equal(again, patches)  # seeded


def test_mirroring_leaves_the_shuffle_and_validation_alone():
    train = patch_tensors(synthetic_set(500, seed=1), "train.npz")
    val = patch_tensors(synthetic_set(200, seed=2), "val.npz")
    batches = {}
    for mirror in (False, True):
        dm = PatchDataModule(train, val, batch_size=64, seed=0, mirror=mirror)
        dm.setup()
        batches[mirror] = (list(dm.train_dataloader()), list(dm.val_dataloader()))
    for (p0, l0), (p1, l1) in zip(batches[False][0], batches[True][0], strict=True):
        assert torch.equal(l0, l1)  # the same samples in the same order
        same = (p0 == p1).flatten(1).all(1) | (mirrored(p0) == p1).flatten(1).all(1)
        assert bool(same.all())
    assert any(not torch.equal(a[0], b[0])
               for a, b in zip(batches[False][0], batches[True][0], strict=True))
    for (p0, _), (p1, _) in zip(batches[False][1], batches[True][1], strict=True):
        assert torch.equal(p0, p1)  # validation is never mirrored
