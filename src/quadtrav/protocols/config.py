"""The ``protocols`` section of the config (``conf/protocols/default.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import DictConfig

from quadtrav.ablation.config import AblationConfig, ablation_config
from quadtrav.config import section
from quadtrav.errors import QuadtravError

PROTOCOLS = ("terrains", "trajectories", "patches", "patches_test_as_val")
"""Every protocol the stage knows, in the order reports list them."""


@dataclass
class Leakage:
    xy_m: float = 0.05
    yaw_deg: float = 5.0


@dataclass
class ProtocolsConfig:
    setups: dict[str, str] = field(default_factory=dict)
    """Setup name -> ablation cell (its model, training set, optimizer, budget, seeds)."""
    protocols: list[str] = field(default_factory=lambda: list(PROTOCOLS))
    holdout_share: float = 0.2
    """trajectories: the share of each map's starts held out (half val, half test)."""
    fractions: list[float] = field(default_factory=lambda: [0.8, 0.1, 0.1])
    """patches: train, validation and test shares of the training maps' patches."""
    leakage: Leakage = field(default_factory=Leakage)
    bootstrap: int = 1000
    seed: int = 0


def protocols_config(cfg: DictConfig, where: str | Path = "params.yaml"
                     ) -> tuple[ProtocolsConfig, AblationConfig]:
    """Validate ``protocols``: known protocols, setups that name ablation cells."""
    protocols = section(cfg, "protocols", ProtocolsConfig, where)
    ablation = ablation_config(cfg, where)
    unknown = [name for name in protocols.protocols if name not in PROTOCOLS]
    if unknown or not protocols.protocols:
        raise QuadtravError(f"{where}: protocols.protocols",
                            f"must be a non-empty list of {', '.join(PROTOCOLS)}"
                            + (f" ({', '.join(unknown)} is not one)" if unknown else ""))
    if not protocols.setups:
        raise QuadtravError(f"{where}: protocols.setups", "no setup to train")
    for name, cell in protocols.setups.items():
        if cell not in ablation.cells:
            raise QuadtravError(f"{where}: protocols.setups.{name}",
                                f"no ablation cell {cell!r} (configured: "
                                f"{', '.join(ablation.cells)})")
    if not 0.0 < protocols.holdout_share < 1.0:
        raise QuadtravError(f"{where}: protocols.holdout_share", "must lie in (0, 1)")
    if len(protocols.fractions) != 3 or min(protocols.fractions) <= 0:
        raise QuadtravError(f"{where}: protocols.fractions",
                            "must be three positive shares: train, validation, test")
    if protocols.bootstrap < 1:
        raise QuadtravError(f"{where}: protocols.bootstrap", "must be at least 1")
    return protocols, ablation
