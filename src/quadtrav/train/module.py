"""The LightningModule: cross-entropy on the CNN's logits, per-epoch loss and accuracy.

The loss is cross-entropy against the hard label (``train.target: hard``, the paper's
setting) or against the soft target (1 - p, p), p the success fraction of the walks over
the patch (``train.target: soft``; batches then carry p as a third tensor). Accuracy is
always against the hard label.

Losses and accuracies are exact means over every sample of an epoch (summed per batch on
the device, read once at the epoch's end), not means of batch means. The epoch's numbers
are in :meth:`TraversabilityModule.epoch_metrics`; ``val_acc`` and ``val_loss`` are also
logged to Lightning (for early stopping and the progress bar).
"""

from __future__ import annotations

from collections.abc import Iterable

import lightning as L
import torch
import torch.nn.functional as F

from quadtrav.train.config import AdadeltaConfig, AdamConfig, OptimizerConfig, SGDConfig
from quadtrav.train.model import TraversabilityCNN, traversable_probability


def make_optimizer(parameters: Iterable[torch.nn.Parameter],
                   cfg: OptimizerConfig) -> torch.optim.Optimizer:
    """The torch optimizer of an optimizer config."""
    if isinstance(cfg, AdamConfig):
        return torch.optim.Adam(parameters, lr=cfg.lr, betas=tuple(cfg.betas), eps=cfg.eps,
                                weight_decay=cfg.weight_decay)
    if isinstance(cfg, AdadeltaConfig):
        return torch.optim.Adadelta(parameters, lr=cfg.lr, rho=cfg.rho, eps=cfg.eps,
                                    weight_decay=cfg.weight_decay)
    if isinstance(cfg, SGDConfig):
        return torch.optim.SGD(parameters, lr=cfg.lr, momentum=cfg.momentum,
                               nesterov=cfg.nesterov, weight_decay=cfg.weight_decay)
    raise TypeError(f"not an optimizer config: {cfg!r}")


class TraversabilityModule(L.LightningModule):
    """``schedule``: the learning rate is ``constant``, or ``cosine``-annealed to zero over
    the trainer's whole budget of optimizer steps (``train.schedule``)."""

    def __init__(self, net: TraversabilityCNN, optimizer: OptimizerConfig,
                 schedule: str = "constant"):
        super().__init__()
        self.net = net
        self.optimizer_cfg, self.schedule = optimizer, schedule
        # per split: [sum of losses, correct predictions, samples]
        self._sums: dict[str, torch.Tensor] = {}

    def forward(self, patches: torch.Tensor) -> torch.Tensor:
        return self.net(patches)

    def predict_step(self, batch, batch_idx: int) -> torch.Tensor:
        """P(traversable) per patch (the softmax output)."""
        patches = batch[0] if isinstance(batch, list | tuple) else batch
        return traversable_probability(self.net(patches))

    def training_step(self, batch, batch_idx: int) -> torch.Tensor:
        loss = self._step("train", batch)
        self.log("loss", loss, prog_bar=True, on_step=True, on_epoch=False, logger=False)
        return loss

    def validation_step(self, batch, batch_idx: int) -> None:
        self._step("val", batch)

    def _step(self, split: str, batch) -> torch.Tensor:
        patches, labels, *soft = batch
        logits = self.net(patches)
        if soft:
            p = soft[0].to(logits.dtype)
            loss = F.cross_entropy(logits, torch.stack([1.0 - p, p], dim=1))
        else:
            loss = F.cross_entropy(logits, labels)
        sums = self._sums.get(split)
        if sums is None:
            dtype = torch.float32 if logits.device.type == "mps" else torch.float64  # no f64
            sums = self._sums[split] = torch.zeros(3, dtype=dtype, device=logits.device)
        n = labels.numel()
        sums[0] += loss.detach().to(sums.dtype) * n
        sums[1] += (logits.argmax(dim=1) == labels).sum()
        sums[2] += n
        return loss

    def on_train_epoch_start(self) -> None:
        self._sums.pop("train", None)

    def on_validation_epoch_start(self) -> None:
        self._sums.pop("val", None)

    def on_validation_epoch_end(self) -> None:
        val = self._means("val")
        if val:
            self.log("val_loss", val[0], prog_bar=True, logger=False)
            self.log("val_acc", val[1], prog_bar=True, logger=False)

    def epoch_metrics(self) -> dict[str, float]:
        """train_loss, train_acc, val_loss, val_acc of the epoch that has just run."""
        metrics: dict[str, float] = {}
        for split in ("train", "val"):
            means = self._means(split)
            if means:
                metrics[f"{split}_loss"], metrics[f"{split}_acc"] = means
        return metrics

    def _means(self, split: str) -> tuple[float, float] | None:
        sums = self._sums.get(split)
        if sums is None:
            return None
        loss_sum, correct, n = sums.tolist()
        return loss_sum / n, correct / n

    def configure_optimizers(self):
        optimizer = make_optimizer(self.parameters(), self.optimizer_cfg)
        if self.schedule == "constant":
            return optimizer
        if self.schedule != "cosine":
            raise ValueError(f"unknown learning-rate schedule {self.schedule!r}")
        steps = max(1, int(self.trainer.estimated_stepping_batches))
        cosine = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=steps)
        return {"optimizer": optimizer,
                "lr_scheduler": {"scheduler": cosine, "interval": "step"}}
