"""The ``study`` section of the config (``conf/study/default.yaml``).

Each lever is a whole training recipe, not a change to the defaults: its patch geometry,
augmentation, target, learning-rate schedule and weight decay are all written out (unset
fields are the paper's setting, the reference lever's patch by default), so adopting a
winner as the project's default changes none of the study's results.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig

from quadtrav.config import check_budget, section
from quadtrav.dataset.config import HEIGHTS, PatchConfig
from quadtrav.errors import QuadtravError
from quadtrav.train.config import SCHEDULES, TARGETS


@dataclass
class SetupConfig:
    """One architecture as the paper trains it: a key of ``models``, its training set and
    a key of ``optimizers``."""

    model: str
    train_set: str
    optimizer: str


@dataclass
class LeverConfig:
    """One setting of the study: a complete recipe."""

    about: str
    """What the setting changes, in a few words (the figures' titles)."""
    patch: PatchConfig | None = None
    """The patch geometry; None = the reference lever's."""
    mirror: bool = False
    target: str = "hard"
    schedule: str = "constant"
    weight_decay: float = 0.0
    """The optimizer's weight decay (L2 on every weight)."""


@dataclass
class StudyConfig:
    seeds: list[int]
    max_samples: int
    epoch_samples: int
    patience: int
    setups: dict[str, SetupConfig]
    reference: str
    """The lever every other lever is compared with (it must give a patch)."""
    levers: dict[str, LeverConfig]
    test_set: str
    threshold: float
    """P(traversable) at or above which a patch is called traversable (test FPR)."""

    def patch_of(self, lever: str) -> PatchConfig:
        own = self.levers[lever].patch
        patch = own if own is not None else self.levers[self.reference].patch
        assert patch is not None  # study_config checked the reference's
        return patch

    def by_geometry(self) -> list[str]:
        """The levers in their configured order, but those of one patch geometry together
        (in the order each geometry first appears), so each geometry is cut once."""
        geometries: list[PatchConfig] = []
        for lever in self.levers:
            if self.patch_of(lever) not in geometries:
                geometries.append(self.patch_of(lever))
        return [lever for geometry in geometries for lever in self.levers
                if self.patch_of(lever) == geometry]


def study_config(cfg: DictConfig, where: str | Path = "params.yaml") -> StudyConfig:
    """Validate ``study``: seeds, budget, setups naming configured models and optimizers,
    levers with known targets and schedules, a reference lever that gives a patch."""
    study = section(cfg, "study", StudyConfig, where)

    def bad(key: str, problem: str) -> QuadtravError:
        return QuadtravError(f"{where}: study.{key}", problem)

    if not study.seeds or len(set(study.seeds)) != len(study.seeds):
        raise bad("seeds", "must be a non-empty list of distinct seeds")
    for name in ("max_samples", "epoch_samples", "patience"):
        if getattr(study, name) < 1:
            raise bad(name, "must be at least 1")
    check_budget(study.max_samples, study.epoch_samples, "study", where)
    models, optimizers = cfg.get("models", {}), cfg.get("optimizers", {})
    if not study.setups:
        raise bad("setups", "needs at least one architecture")
    for name, setup in study.setups.items():
        if setup.model not in models:
            raise bad(f"setups.{name}.model", f"no such model {setup.model!r} (configured: "
                                              f"{', '.join(models)})")
        if setup.optimizer not in optimizers:
            raise bad(f"setups.{name}.optimizer",
                      f"no such optimizer {setup.optimizer!r} (configured: "
                      f"{', '.join(optimizers)})")
    if study.reference not in study.levers:
        raise bad("reference", f"no lever {study.reference!r} (configured: "
                               f"{', '.join(study.levers)})")
    if study.levers[study.reference].patch is None:
        raise bad(f"levers.{study.reference}.patch", "the reference lever must give the patch")
    for name, lever in study.levers.items():
        if lever.target not in TARGETS:
            raise bad(f"levers.{name}.target", f"must be one of {', '.join(TARGETS)}")
        if lever.schedule not in SCHEDULES:
            raise bad(f"levers.{name}.schedule", f"must be one of {', '.join(SCHEDULES)}")
        if lever.weight_decay < 0:
            raise bad(f"levers.{name}.weight_decay", "must not be negative")
        if lever.patch is not None and (lever.patch.size < 1 or lever.patch.side_m <= 0):
            raise bad(f"levers.{name}.patch", "needs a positive size and side_m")
        if lever.patch is not None and lever.patch.heights not in HEIGHTS:
            raise bad(f"levers.{name}.patch.heights", f"must be one of {', '.join(HEIGHTS)}")
    return study
