"""The loss of the LightningModule: hard labels or soft success fractions."""

import torch
import torch.nn.functional as F

from quadtrav.train.config import AdamConfig
from quadtrav.train.model import build_cnn
from quadtrav.train.module import TraversabilityModule

from .conftest import PATCH

ARCH = {"patch_size": PATCH, "input_scale": 10.0, "filters": [4], "kernel_size": 3,
        "padding": "same", "pool": "max", "pool_size": 2, "batchnorm": False, "dropout": 0.0,
        "dense": 8}


def module() -> TraversabilityModule:
    torch.manual_seed(0)
    return TraversabilityModule(build_cnn(ARCH), AdamConfig("adam", 1e-3, (0.9, 0.999), 1e-8, 0.0))


def batch(n: int = 32):
    generator = torch.Generator().manual_seed(1)
    patches = torch.randn(n, 1, PATCH, PATCH, generator=generator) * 0.1
    labels = (torch.rand(n, generator=generator) < 0.5).long()
    return patches, labels


def test_soft_targets_of_certain_patches_give_the_hard_loss():
    net, (patches, labels) = module(), batch()
    hard = net._step("train", (patches, labels))
    soft = net._step("val", (patches, labels, labels.float()))
    torch.testing.assert_close(soft, hard)


def test_soft_loss_is_cross_entropy_against_the_success_fraction():
    net, (patches, labels) = module(), batch()
    p = torch.linspace(0.0, 1.0, len(labels))
    loss = net._step("train", (patches, labels, p))
    logits = net.net(patches)
    expected = -(p * F.log_softmax(logits, 1)[:, 1] + (1 - p) * F.log_softmax(logits, 1)[:, 0])
    torch.testing.assert_close(loss, expected.mean())
    accuracy = net.epoch_metrics()["train_acc"]  # against the hard labels, not p
    assert accuracy == (logits.argmax(1) == labels).float().mean().item()


def test_the_cosine_schedule_anneals_the_rate_to_zero_over_the_whole_budget():
    import lightning as L

    from quadtrav.train.data import PatchDataModule
    from quadtrav.train.patches import patch_tensors

    from .conftest import synthetic_set

    torch.manual_seed(0)
    data = patch_tensors(synthetic_set(256, seed=1), "train.npz")
    net = TraversabilityModule(build_cnn(ARCH), AdamConfig("adam", 1e-3, (0.9, 0.999), 1e-8,
                                                           0.0), schedule="cosine")
    rates = []

    class Rates(L.Callback):
        def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
            rates.append(trainer.optimizers[0].param_groups[0]["lr"])

    trainer = L.Trainer(max_epochs=2, logger=False, enable_checkpointing=False,
                        enable_progress_bar=False, enable_model_summary=False,
                        num_sanity_val_steps=0, callbacks=[Rates()])
    trainer.fit(net, datamodule=PatchDataModule(data, data, batch_size=64, seed=0))
    assert len(rates) == 8  # 2 epochs of 4 batches
    assert rates[0] == 1e-3
    assert all(a > b for a, b in zip(rates, rates[1:], strict=False))
    assert trainer.optimizers[0].param_groups[0]["lr"] < 1e-12  # zero after the last step
