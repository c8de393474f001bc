"""The callback that records each epoch of a training run."""

from __future__ import annotations

import time
from typing import Any

from lightning.pytorch.callbacks import Callback
from tqdm import tqdm


class EpochRecorder(Callback):
    """Per epoch: the metrics row, MLflow metrics (step = epoch), one console line, and a
    CPU copy of the weights whenever validation accuracy improves (strictly)."""

    def __init__(self, max_epochs: int):
        self.max_epochs = max_epochs
        self.rows: list[dict[str, float]] = []
        self.best: dict[str, Any] | None = None
        self.train_samples = 0
        self.train_seconds = 0.0
        self.wall_s = 0.0
        self._started = self._epoch_started = self._last_batch_end = 0.0

    @property
    def train_samples_per_s(self) -> float:
        return self.train_samples / self.train_seconds if self.train_seconds else 0.0

    def on_train_start(self, trainer, pl_module) -> None:
        self._started = time.perf_counter()

    def on_train_epoch_start(self, trainer, pl_module) -> None:
        self._epoch_started = self._last_batch_end = time.perf_counter()

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        self.train_samples += len(batch[1])
        self._last_batch_end = time.perf_counter()

    def on_train_epoch_end(self, trainer, pl_module) -> None:
        epoch = trainer.current_epoch + 1
        # training time of the epoch: its batches, not the validation run that follows them
        self.train_seconds += self._last_batch_end - self._epoch_started
        metrics = pl_module.epoch_metrics()
        if "val_acc" not in metrics:
            return
        self.wall_s = time.perf_counter() - self._started
        self.rows.append({"epoch": epoch, **metrics})
        if self.best is None or metrics["val_acc"] > self.best["val_acc"]:
            state = {k: v.detach().cpu().clone() for k, v in pl_module.net.state_dict().items()}
            self.best = {"epoch": epoch, "val_acc": metrics["val_acc"],
                         "val_loss": metrics["val_loss"], "wall_s": self.wall_s,
                         "state_dict": state}
        if trainer.logger is not None:
            trainer.logger.log_metrics(metrics, step=epoch)
        tqdm.write(
            f"epoch {epoch}/{self.max_epochs}: train loss {metrics['train_loss']:.4f} "
            f"acc {metrics['train_acc']:.4f} | val loss {metrics['val_loss']:.4f} "
            f"acc {metrics['val_acc']:.4f} | best {self.best['val_acc']:.4f} "
            f"@ {self.best['epoch']} | {self.train_samples_per_s:.0f} samples/s, "
            f"{self.wall_s:.0f} s")

    def on_train_end(self, trainer, pl_module) -> None:
        self.wall_s = time.perf_counter() - self._started


class SetScorer(Callback):
    """After each validation pass: P(traversable) of another set's patches, kept per epoch
    (``probs[epoch]``), so a run can be scored at whichever epoch a rule picks without
    keeping a checkpoint per epoch (:mod:`quadtrav.protocols`)."""

    def __init__(self, patches: Any, chunk: int = 4096):
        self.patches = patches
        """float16 (N, P, P) torch tensor."""
        self.chunk = chunk
        self.probs: dict[int, Any] = {}

    def on_validation_epoch_end(self, trainer, pl_module) -> None:
        if trainer.sanity_checking:
            return
        import torch

        from quadtrav.train.model import traversable_probability

        out = []
        with torch.inference_mode():  # Lightning has the network in eval mode here
            for start in range(0, len(self.patches), self.chunk):
                block = self.patches[start:start + self.chunk].to(pl_module.device,
                                                                    torch.float32)
                out.append(traversable_probability(pl_module.net(block)).cpu())
        self.probs[trainer.current_epoch + 1] = torch.cat(out).numpy()
