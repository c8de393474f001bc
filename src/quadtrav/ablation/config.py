"""The ``ablation`` section of the config (``conf/ablation/default.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import DictConfig

from quadtrav.config import check_budget, section
from quadtrav.errors import QuadtravError


@dataclass
class CellConfig:
    """One cell of the grid: which model, trained on which set, with which optimizer."""

    model: str
    """A key of ``models`` (its architecture)."""
    train_set: str
    optimizer: str
    """A key of ``optimizers``."""


@dataclass
class AblationConfig:
    seeds: list[int]
    max_samples: int
    epoch_samples: int
    patience: int
    cells: dict[str, CellConfig] = field(default_factory=dict)
    workers: int = 0
    """Seeds trained side by side, in processes of one torch thread each; 0 = one per core.
    Every seed trains on one thread however many run at once, so its weights are the same
    bytes whatever ``workers`` is."""


def ablation_config(cfg: DictConfig, where: str | Path = "params.yaml") -> AblationConfig:
    """Validate ``ablation``; every cell must name a configured model and optimizer."""
    ablation = section(cfg, "ablation", AblationConfig, where)
    if not ablation.seeds or len(set(ablation.seeds)) != len(ablation.seeds):
        raise QuadtravError(f"{where}: ablation.seeds", "must be a non-empty list of "
                                                        "distinct seeds")
    for name in ("max_samples", "epoch_samples", "patience"):
        if getattr(ablation, name) < 1:
            raise QuadtravError(f"{where}: ablation.{name}", "must be at least 1")
    check_budget(ablation.max_samples, ablation.epoch_samples, "ablation", where)
    if ablation.workers < 0:
        raise QuadtravError(f"{where}: ablation.workers", "must not be negative")
    models, optimizers = cfg.get("models", {}), cfg.get("optimizers", {})
    for name, cell in ablation.cells.items():
        if cell.model not in models:
            raise QuadtravError(f"{where}: ablation.cells.{name}.model",
                                f"no such model {cell.model!r} (configured: "
                                f"{', '.join(models)})")
        if cell.optimizer not in optimizers:
            raise QuadtravError(f"{where}: ablation.cells.{name}.optimizer",
                                f"no such optimizer {cell.optimizer!r} (configured: "
                                f"{', '.join(optimizers)})")
    return ablation
