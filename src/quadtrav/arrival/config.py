"""The ``arrival`` section of the config (``conf/arrival/default.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import DictConfig

from quadtrav.config import section
from quadtrav.errors import QuadtravError


@dataclass
class Choice:
    """How the thresholds are read off the validation set (reported beside the values): as
    the robot walks where the ground is flat."""

    set: str = "val"
    flat_m: float = 0.02
    """Flat ground: every height of the sample's patch within this of the ground under the
    robot."""
    advance_quantile: float = 0.05
    """``min_advance_share``: this quantile of the flat-ground samples' advance shares."""
    roll_quantile: float = 0.99
    """``max_roll_deg``: this quantile of the flat-ground samples' |roll|."""


@dataclass
class ArrivalConfig:
    sets: list[str] = field(default_factory=lambda: ["val", "test"])
    lookback_s: float = 1.0
    """A sample's arrival is the second before it."""
    min_advance_share: float = 0.5
    """Slow: advanced less than this share of the flat-ground rate over the lookback."""
    max_roll_deg: float = 15.0
    """Tilted: the base rolled more than this at the sample."""
    choice: Choice = field(default_factory=Choice)


def arrival_config(cfg: DictConfig, where: str | Path = "params.yaml") -> ArrivalConfig:
    arrival = section(cfg, "arrival", ArrivalConfig, where)
    if not arrival.sets:
        raise QuadtravError(f"{where}: arrival.sets", "no set to split")
    if arrival.lookback_s <= 0 or arrival.max_roll_deg <= 0:
        raise QuadtravError(f"{where}: arrival.lookback_s",
                            "lookback_s and max_roll_deg must be positive")
    for key in ("advance_quantile", "roll_quantile"):
        if not 0 < getattr(arrival.choice, key) < 1:
            raise QuadtravError(f"{where}: arrival.choice.{key}", "must lie in (0, 1)")
    if arrival.choice.flat_m <= 0:
        raise QuadtravError(f"{where}: arrival.choice.flat_m", "must be positive")
    return arrival
