"""The ``experiment`` section: the budget every experiment trains under
(``conf/experiment/default.yaml``), and the model it trains (the top-level ``model``, with
the top-level ``optimizer``)."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from quadtrav.config import check_budget, section
from quadtrav.errors import QuadtravError

MODEL_KEY = "experiment"
"""The key the experiment's model is trained under (``models.experiment`` in memory)."""


@dataclass
class ExperimentConfig:
    seed: int
    max_samples: int
    """Training samples the run sees (epochs of ``epoch_samples`` fresh patches)."""
    epoch_samples: int
    patience: int
    num_threads: int
    """Torch CPU threads of one run; 1 lets two queued runs share two cores."""
    eval_set: str
    """The set the chosen model is scored on (``data/datasets/<eval_set>.npz``)."""


def experiment_config(cfg: DictConfig, where: str | Path = "params.yaml") -> ExperimentConfig:
    experiment = section(cfg, "experiment", ExperimentConfig, where)
    for name in ("max_samples", "patience"):
        if getattr(experiment, name) < 1:
            raise QuadtravError(f"{where}: experiment.{name}", "must be at least 1")
    for name in ("epoch_samples", "num_threads"):
        if getattr(experiment, name) < 0:
            raise QuadtravError(f"{where}: experiment.{name}", "must not be negative")
    check_budget(experiment.max_samples, experiment.epoch_samples, "experiment", where)
    if "model" not in cfg or "optimizer" not in cfg:
        missing = "model" if "model" not in cfg else "optimizer"
        raise QuadtravError(f"{where}: {missing}", "section missing (the experiment's "
                                                   "model and optimizer; see conf/config.yaml)")
    return experiment


def training_config(cfg: DictConfig, where: str | Path = "params.yaml"
                    ) -> tuple[DictConfig, ExperimentConfig]:
    """A copy of ``cfg`` that :func:`quadtrav.train.stage.train_model` trains the
    experiment from: the top-level ``model`` (with the top-level ``optimizer``) as
    ``models.experiment``, and ``train`` under the experiment's budget."""
    experiment = experiment_config(cfg, where)
    out = copy.deepcopy(cfg)
    model = OmegaConf.to_container(cfg.model, resolve=False)
    model["optimizer"] = OmegaConf.to_container(cfg.optimizer, resolve=True)
    out.models = OmegaConf.create({MODEL_KEY: model})
    out.train.merge_with({"seed": experiment.seed, "max_samples": experiment.max_samples,
                          "epoch_samples": experiment.epoch_samples,
                          "patience": experiment.patience,
                          "num_threads": experiment.num_threads})
    return out, experiment
