"""The ``ceiling`` section of the config (``conf/ceiling/default.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import DictConfig

from quadtrav.config import section
from quadtrav.errors import QuadtravError


@dataclass
class CeilingConfig:
    sets: list[str] = field(default_factory=lambda: ["test", "val"])
    poses: int = 400
    """Poses sampled per set, split evenly over its families."""
    repeats: int = 8
    """Walks toward each pose."""
    approach_m: float = 1.5
    """Each walk starts this far behind its pose along the heading."""
    max_duration_s: float = 10.0
    """A walk that has not reached its pose by then is stopped (counted as not reached)."""
    bootstrap: int = 200
    seed: int = 0
    workers: int = 0
    """Processes; 0 = one per core."""


def ceiling_config(cfg: DictConfig, where: str | Path = "params.yaml") -> CeilingConfig:
    ceiling = section(cfg, "ceiling", CeilingConfig, where)
    for name, low in (("poses", 1), ("repeats", 2), ("bootstrap", 1)):
        if getattr(ceiling, name) < low:
            raise QuadtravError(f"{where}: ceiling.{name}", f"must be at least {low}")
    if ceiling.approach_m <= 0 or ceiling.max_duration_s <= 0:
        raise QuadtravError(f"{where}: ceiling.approach_m", "approach_m and max_duration_s "
                                                            "must be positive")
    if not ceiling.sets:
        raise QuadtravError(f"{where}: ceiling.sets", "no set to probe")
    return ceiling
