"""The ``evaluate`` section of the config (``conf/evaluate/default.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig

from quadtrav.config import section
from quadtrav.errors import QuadtravError


@dataclass
class GeometricFitConfig:
    fit_set: str
    """The set whose patches fit the geometric baseline's critical values (training only)."""


@dataclass
class BootstrapConfig:
    resamples: int
    level: float
    seed: int


@dataclass
class MapsConfig:
    headings: int
    stride: int
    """Keep every stride-th point of each heading's lattice, along and across the heading
    (1: every point, at the patch's sample spacing; :mod:`quadtrav.maps.compute`)."""


@dataclass
class PaperRow:
    """One row of the paper's results table."""

    accuracy: float
    cell: str
    """The ablation cell with the same model, training set and optimizer."""
    setup: str


@dataclass
class EvaluateConfig:
    test_set: str
    models: list[str]
    threshold: float
    geometric: GeometricFitConfig
    bootstrap: BootstrapConfig
    maps: MapsConfig
    paper: dict[str, PaperRow]


def evaluate_config(cfg: DictConfig, where: str | Path = "params.yaml") -> EvaluateConfig:
    evaluate = section(cfg, "evaluate", EvaluateConfig, where)
    models = cfg.get("models", {})
    for name in evaluate.models:
        if name not in models:
            raise QuadtravError(f"{where}: evaluate.models", f"no such model {name!r} "
                                f"(configured: {', '.join(models)})")
    if "geometric" in evaluate.models:
        raise QuadtravError(f"{where}: evaluate.models", "'geometric' is the geometric "
                                                         "baseline's name, not a model's")
    if not 0.0 < evaluate.threshold < 1.0:
        raise QuadtravError(f"{where}: evaluate.threshold", "must be in (0, 1)")
    if evaluate.bootstrap.resamples < 1 or not 0.0 < evaluate.bootstrap.level < 1.0:
        raise QuadtravError(f"{where}: evaluate.bootstrap",
                            "needs resamples >= 1 and 0 < level < 1")
    for name in ("headings", "stride"):
        if getattr(evaluate.maps, name) < 1:
            raise QuadtravError(f"{where}: evaluate.maps.{name}", "must be at least 1")
    return evaluate
