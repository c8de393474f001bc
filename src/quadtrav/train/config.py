"""The config of the ``train`` stage: ``models.<name>`` (architecture, optimizer, training
set) and ``train`` (trainer settings shared by every model).

The values live in ``conf/model/``, ``conf/optimizer/`` and ``conf/train/``; every field
here is required, so those YAML files are the single source of truth. Each section is
validated with :func:`quadtrav.config.section`, so a mistyped or missing key, a wrong type
or a value out of range fails with one line naming the full key, e.g.
``params.yaml: models.improved.optimizer.lrr: unknown key``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from quadtrav.config import check_budget, section
from quadtrav.errors import QuadtravError

PADDINGS = ("valid", "same")
POOLINGS = ("each", "last", "none")
ACCELERATORS = ("auto", "cpu", "gpu", "cuda", "mps")
TARGETS = ("hard", "soft")
SCHEDULES = ("constant", "cosine")


@dataclass
class AdamConfig:
    name: str
    lr: float
    betas: tuple[float, float]
    eps: float
    weight_decay: float


@dataclass
class AdadeltaConfig:
    name: str
    lr: float
    rho: float
    eps: float
    weight_decay: float


@dataclass
class SGDConfig:
    name: str
    lr: float
    momentum: float
    nesterov: bool
    weight_decay: float


OptimizerConfig = AdamConfig | AdadeltaConfig | SGDConfig
OPTIMIZERS: dict[str, type] = {"adam": AdamConfig, "adadelta": AdadeltaConfig, "sgd": SGDConfig}


@dataclass
class ModelConfig:
    """One CNN: ``conf/model/<name>.yaml``, composed to ``models.<name>``."""

    train_set: str
    """Dataset it trains on: ``data/datasets/<train_set>.npz``."""
    patch_size: int
    """Input patches are patch_size x patch_size samples (the dataset's ``patch.size``)."""
    input_scale: float
    """Heights (metres, relative to the ground under the robot) are multiplied by this
    inside the model, so a checkpoint carries its own input normalisation."""
    filters: list[int]
    """Output channels of each conv block."""
    kernel_size: int
    padding: str
    """``valid`` (no padding, Keras' default) or ``same`` (odd kernels only)."""
    batchnorm: bool
    """BatchNorm2d between each conv and its ReLU (the conv then has no bias)."""
    pool: str
    """Max-pooling after ``each`` conv block, only after the ``last``, or ``none``."""
    pool_size: int
    dense: int
    """Width of the hidden dense layer (ReLU) before the 2-way output."""
    dropout: float
    """Dropout after the hidden dense layer (0 = none)."""
    zero_sum_first_layer: bool
    """Each first-layer kernel sums to zero (its mean subtracted in the forward pass): the
    network sees height differences only, and a map can be computed in one shared pass
    (:class:`quadtrav.train.model.ZeroSumConv2d`)."""
    optimizer: Any
    """An optimizer config from ``conf/optimizer/`` (checked by :func:`optimizer_config`)."""

    def architecture(self) -> dict[str, Any]:
        """The fields that shape the network (what a checkpoint must match)."""
        fields = dataclasses.asdict(self)
        for key in ("train_set", "optimizer"):
            fields.pop(key)
        return fields


@dataclass
class TrainConfig:
    """Trainer settings shared by every model: ``conf/train/default.yaml``."""

    seed: int
    max_samples: int
    """Training samples a run sees at most: epochs = min(max_epochs,
    ceil(max_samples / samples per epoch)), the same budget for every dataset."""
    epoch_samples: int
    """Samples per epoch, drawn afresh (without replacement) from the training set each
    epoch; 0 = one full pass. A fixed number makes epochs, and so validation and early
    stopping, equally frequent on a small and a large training set."""
    max_epochs: int
    patience: int
    """Early stopping: epochs without a better validation accuracy before stopping."""
    batch_size: int
    val_set: str
    num_workers: int
    accelerator: str
    deterministic: bool
    num_threads: int
    """Torch CPU threads (0 = leave torch's default)."""
    progress_bar: bool
    target: str = "hard"
    """'hard': cross-entropy on the hard label (the paper's setting); 'soft': on the share
    of the walks over the patch that got through (``rollouts.repeats`` > 1 gives more than
    one walk per patch). Accuracy is measured against the hard label either way."""
    mirror: bool = False
    """Mirror each training patch across the heading axis with probability 1/2 (its rows
    reversed: the robot and its trot are left-right symmetric, so the mirrored patch is a
    valid example with the same label). Validation patches are never mirrored."""
    schedule: str = "constant"
    """The learning rate over the run: 'constant', or 'cosine' (annealed to zero over the
    run's whole budget of optimizer steps, early stopping or not)."""

    def samples_per_epoch(self, train_samples: int) -> int:
        return self.epoch_samples or train_samples

    def epochs_for(self, train_samples: int) -> int:
        per_epoch = max(self.samples_per_epoch(train_samples), 1)
        return max(1, min(self.max_epochs, -(-self.max_samples // per_epoch)))


def model_config(cfg: DictConfig, name: str, where: str | Path = "params.yaml") -> ModelConfig:
    """Validate ``models.<name>`` (its optimizer included)."""
    models = cfg.get("models") if isinstance(cfg, DictConfig) else None
    if not isinstance(models, DictConfig) or name not in models:
        known = ", ".join(models) if isinstance(models, DictConfig) else "none"
        raise QuadtravError(f"{where}: models.{name}", f"no such model (configured: {known})")
    key = f"models.{name}"
    try:  # resolve interpolations (patch_size: ${dataset.patch.size}) against the whole config
        resolved = OmegaConf.to_container(models[name], resolve=True)
    except OmegaConfBaseException as exc:
        raise QuadtravError(f"{where}: {key}", str(exc).strip().splitlines()[0]) from exc
    model = section(OmegaConf.create({key: resolved}), key, ModelConfig, where)
    model.optimizer = optimizer_config(model.optimizer, f"{key}.optimizer", where)
    _check_model(model, key, where)
    return model


def optimizer_config(value: Any, key: str, where: str | Path = "params.yaml") -> OptimizerConfig:
    """Validate one optimizer mapping against the schema its ``name`` selects."""
    if not isinstance(value, dict | DictConfig):
        group_key = key.rsplit(".optimizer", 1)[0]
        raise QuadtravError(
            f"{where}: {key}",
            f"must be an optimizer config, got {value!r}; switch optimizers with the Hydra "
            f"group override 'optimizer@{group_key}.optimizer=<name>', not '{key}=<name>'")
    name = value.get("name")
    if name not in OPTIMIZERS:
        raise QuadtravError(f"{where}: {key}.name",
                            f"unknown optimizer {name!r} (known: {', '.join(OPTIMIZERS)})")
    optimizer = section(OmegaConf.create({key: value}), key, OPTIMIZERS[name], where)
    if not optimizer.lr > 0:
        raise QuadtravError(f"{where}: {key}.lr", "must be positive")
    return optimizer


def train_config(cfg: DictConfig, where: str | Path = "params.yaml") -> TrainConfig:
    train = section(cfg, "train", TrainConfig, where)
    for field_name in ("max_samples", "max_epochs", "patience", "batch_size"):
        if getattr(train, field_name) < 1:
            raise QuadtravError(f"{where}: train.{field_name}", "must be at least 1")
    for field_name in ("epoch_samples", "num_workers", "num_threads"):
        if getattr(train, field_name) < 0:
            raise QuadtravError(f"{where}: train.{field_name}", "must not be negative")
    check_budget(train.max_samples, train.epoch_samples, "train", where)
    if train.target not in TARGETS:
        raise QuadtravError(f"{where}: train.target", f"must be one of {', '.join(TARGETS)}")
    if train.schedule not in SCHEDULES:
        raise QuadtravError(f"{where}: train.schedule",
                            f"must be one of {', '.join(SCHEDULES)}")
    if train.accelerator not in ACCELERATORS:
        raise QuadtravError(f"{where}: train.accelerator",
                            f"must be one of {', '.join(ACCELERATORS)}")
    return train


def _check_model(model: ModelConfig, key: str, where: str | Path) -> None:
    def bad(field_name: str, problem: str) -> QuadtravError:
        return QuadtravError(f"{where}: {key}.{field_name}", problem)

    if not model.filters or any(f < 1 for f in model.filters):
        raise bad("filters", "must be a non-empty list of positive channel counts")
    if model.padding not in PADDINGS:
        raise bad("padding", f"must be one of {', '.join(PADDINGS)}")
    if model.pool not in POOLINGS:
        raise bad("pool", f"must be one of {', '.join(POOLINGS)}")
    if model.kernel_size < 1 or (model.padding == "same" and model.kernel_size % 2 == 0):
        raise bad("kernel_size", "must be positive (and odd with padding 'same')")
    if model.zero_sum_first_layer and model.padding != "valid":
        raise bad("zero_sum_first_layer", "needs padding 'valid' (a zero-padded border "
                                          "breaks the cancellation of a constant offset)")
    if model.pool_size < 1:
        raise bad("pool_size", "must be at least 1")
    if model.dense < 1:
        raise bad("dense", "must be at least 1")
    if not 0.0 <= model.dropout < 1.0:
        raise bad("dropout", "must be in [0, 1)")
    if not model.input_scale > 0:
        raise bad("input_scale", "must be positive")
    from quadtrav.train.model import feature_shape

    channels, height, width = feature_shape(model.architecture())
    if height < 1 or width < 1:
        raise bad("patch_size", f"{model.patch_size} is too small for these layers (the "
                                f"last feature map would be {height} x {width})")
