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
HELD_OUT_RUNS = ("headline", "trained")
"""Where the terrains rows come from (:attr:`ProtocolsConfig.held_out_runs`)."""


@dataclass
class Budget:
    """How every protocol's run is trained: to its own validation plateau, checked at a
    finer grain than a pass, for at most a cap of passes over its own training part."""

    checks_per_pass: int = 4
    """Validation (and test, and training-sample) checks per pass over the training part."""
    patience_passes: float = 2.0
    """Stop after this many passes without a better validation accuracy."""
    max_passes: float = 30.0
    """The cap, in passes."""

    def patience_checks(self) -> int:
        return max(1, round(self.patience_passes * self.checks_per_pass))

    def max_checks(self) -> int:
        return max(1, round(self.max_passes * self.checks_per_pass))


@dataclass
class Leakage:
    radii_m: list[float] = field(default_factory=lambda: [0.025, 0.05, 0.10])
    """A test patch leaks at radius r when a training patch of the same map lies within r
    of its base and within ``yaw_deg`` of its heading."""
    yaw_deg: float = 5.0
    reference_m: float = 0.05
    """The radius the protocol table quotes (one of ``radii_m``)."""


@dataclass
class Memorizer:
    """The classifier that learns nothing: each test patch takes the label of its nearest
    training patch, by pose on the same map, and by height content."""

    metres_per_degree: float = 0.01
    """Heading scaled into the pose distance: 0.01 m per degree weighs 5 degrees like 5 cm."""
    content_queries: int = 2000
    """Test patches (a seeded subsample) given the label of the nearest training patch by
    height content (L2 over the patch)."""


@dataclass
class ProtocolsConfig:
    setups: dict[str, str] = field(default_factory=dict)
    """Setup name -> ablation cell: its model, training set and optimizer (not its budget
    or seeds: the protocols train by :class:`Budget`, on ``seeds``)."""
    protocols: list[str] = field(default_factory=lambda: list(PROTOCOLS))
    holdout_share: float = 0.2
    """trajectories: the share of each map's starts held out (half val, half test)."""
    fractions: list[float] = field(default_factory=lambda: [0.8, 0.1, 0.1])
    """patches: train, validation and test shares of the training maps' patches."""
    budget: Budget = field(default_factory=Budget)
    seeds: list[int] = field(default_factory=lambda: [0, 1, 2])
    """Every seed of every setup and split trains to its own plateau."""
    train_scored: int = 10000
    """Training patches (a seeded subsample of the training part) scored at every check,
    in evaluation mode: the training accuracy a memorising model reaches."""
    workers: int = 0
    """Trainings side by side, each in its own process on one torch thread; 0 = one per
    core; 1 = one after another in this process, on ``train.num_threads``."""
    leakage: Leakage = field(default_factory=Leakage)
    memorizer: Memorizer = field(default_factory=Memorizer)
    bootstrap: int = 1000
    seed: int = 0
    held_out_runs: str = "headline"
    """Where the terrains rows come from: ``headline``, the train stage's run of each
    setup's model (:mod:`quadtrav.protocols.headline`: that run is this training, so it is
    not trained twice), or ``trained``, trained here by :attr:`budget` like every other
    protocol's run."""


def protocols_config(cfg: DictConfig, where: str | Path = "params.yaml",
                     section_name: str = "protocols"
                     ) -> tuple[ProtocolsConfig, AblationConfig]:
    """Validate ``protocols`` (or another section of the same schema, ``section_name``: the long
    curves' profile reads ``protocols_long``): known protocols, setups that name ablation
    cells, a budget, distinct seeds."""
    protocols = section(cfg, section_name, ProtocolsConfig, where)
    ablation = ablation_config(cfg, where)

    def bad(key: str, problem: str) -> QuadtravError:
        return QuadtravError(f"{where}: {section_name}.{key}", problem)

    unknown = [name for name in protocols.protocols if name not in PROTOCOLS]
    if unknown or not protocols.protocols:
        raise bad("protocols", f"must be a non-empty list of {', '.join(PROTOCOLS)}"
                               + (f" ({', '.join(unknown)} is not one)" if unknown else ""))
    if not protocols.setups:
        raise bad("setups", "no setup to train")
    for name, cell in protocols.setups.items():
        if cell not in ablation.cells:
            raise bad(f"setups.{name}", f"no ablation cell {cell!r} (configured: "
                                        f"{', '.join(ablation.cells)})")
    if not 0.0 < protocols.holdout_share < 1.0:
        raise bad("holdout_share", "must lie in (0, 1)")
    if len(protocols.fractions) != 3 or min(protocols.fractions) <= 0:
        raise bad("fractions", "must be three positive shares: train, validation, test")
    budget = protocols.budget
    if budget.checks_per_pass < 1:
        raise bad("budget.checks_per_pass", "must be at least 1")
    if not 0 < budget.patience_passes <= budget.max_passes:
        raise bad("budget.patience_passes", "must be positive and at most max_passes")
    if not protocols.seeds or len(set(protocols.seeds)) != len(protocols.seeds):
        raise bad("seeds", "must be a non-empty list of distinct seeds")
    leak = protocols.leakage
    if not leak.radii_m or min(leak.radii_m) <= 0 or leak.reference_m not in leak.radii_m:
        raise bad("leakage", "radii_m must be positive radii and reference_m one of them")
    if protocols.memorizer.metres_per_degree < 0 or protocols.memorizer.content_queries < 0:
        raise bad("memorizer", "metres_per_degree and content_queries must not be negative")
    for key in ("train_scored", "workers"):
        if getattr(protocols, key) < 0:
            raise bad(key, "must not be negative")
    if protocols.bootstrap < 1:
        raise bad("bootstrap", "must be at least 1")
    if protocols.held_out_runs not in HELD_OUT_RUNS:
        raise bad("held_out_runs", f"must be one of {', '.join(HELD_OUT_RUNS)}, not "
                                   f"{protocols.held_out_runs!r}")
    return protocols, ablation
