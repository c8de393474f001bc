"""The config of the ``navigate`` stage: the ``navigate`` section
(``conf/navigate/default.yaml``). Every field is required, so the YAML file is the single
source of truth; :func:`navigate_config` validates the section (keys and types through
:func:`quadtrav.config.section`, then ranges), each fault one :class:`QuadtravError` naming
the key."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig

from quadtrav.config import section
from quadtrav.errors import QuadtravError

NONE = "none"
"""The cost source that is no map: the planner sees the goal alone."""


@dataclass
class EpisodeConfig:
    """How start-goal pairs are drawn from a heightmap's geometry (:mod:`.episodes`)."""

    cell_m: float
    """Occupancy grid spacing, metres."""
    footprint_m: float
    """A cell is judged on the square patch of this side (metres) centred on it."""
    max_slope_deg: float
    """Free: the patch's plane is no steeper than this (degrees)."""
    max_step_m: float
    """Free: no local step (residual height range in a 3 x 3 window) above this (m)."""
    edge_margin_m: float
    """Cells nearer the map's edge than this (m) are not free."""
    min_distance_m: float
    """Shortest straight-line start-goal distance, metres."""
    max_distance_m: float
    """Longest straight-line start-goal distance, metres."""
    candidates: int
    """Pairs drawn per terrain; those whose straight line crosses a non-free cell first."""


@dataclass
class TuneConfig:
    """The planner settings chosen on episodes of a set other than test."""

    set: str
    """Terrains of ``data/terrains/<set>/`` (the maps stage maps them too); never test."""
    reject_below: list[float]
    """Candidates for ``dwa.reject_below`` (empty: keep the dwa section's)."""
    risk_gain: list[float]
    """Candidates for ``dwa.risk_gain`` (empty: keep the dwa section's)."""


@dataclass
class NavigateConfig:
    """Closed-loop navigation runs."""

    terrain_set: str
    """Terrains of ``data/terrains/<terrain_set>/`` (the maps stage's test set)."""
    sources: list[str]
    """Cost sources: ``none`` (the goal alone) or a classifier of ``data/maps/<name>/``."""
    episodes_per_terrain: int
    """Start-goal pairs per terrain, the same for every source."""
    seed: int
    """Episode seed, combined with each terrain's own seed."""
    timeout_s: float
    """An episode not at the goal by then ends as a timeout (simulated seconds)."""
    stuck_window_s: float
    """Stuck: the distance to the goal has not dropped by ``stuck_progress_m`` over the
    last ``stuck_window_s`` seconds."""
    stuck_progress_m: float
    """See ``stuck_window_s``."""
    workers: int
    """Processes (one terrain each at a time); 0: one per available core."""
    episodes: EpisodeConfig
    """How the start-goal pairs are drawn."""
    tune: TuneConfig
    """Which planner settings are chosen on ``tune.set`` episodes before the test run."""


def navigate_config(cfg: DictConfig, where: str | Path = "params.yaml") -> NavigateConfig:
    """Validate the ``navigate`` section of a composed config (types, then ranges)."""
    nav = section(cfg, "navigate", NavigateConfig, where)
    check(nav, where)
    return nav


def check(nav: NavigateConfig, where: str | Path = "params.yaml") -> None:
    """Raise one :class:`QuadtravError` for the first value out of range."""
    def bad(name: str, problem: str) -> QuadtravError:
        return QuadtravError(f"{where}: navigate.{name}", problem)

    if not nav.sources:
        raise bad("sources", "must name at least one cost source")
    if len(set(nav.sources)) != len(nav.sources):
        raise bad("sources", "must not repeat a source")
    if nav.episodes_per_terrain < 1:
        raise bad("episodes_per_terrain", "must be at least 1")
    for name in ("timeout_s", "stuck_window_s"):
        if not getattr(nav, name) > 0:
            raise bad(name, f"must be positive, got {getattr(nav, name)}")
    if nav.stuck_progress_m < 0:
        raise bad("stuck_progress_m", "must not be negative")
    if nav.workers < 0:
        raise bad("workers", "must not be negative (0: one per core)")
    if nav.tune.set == nav.terrain_set:
        raise bad("tune.set", f"must not be the terrain set '{nav.terrain_set}': settings "
                              "chosen on the episodes they are scored on")
    if any(not 0.0 <= value <= 1.0 for value in nav.tune.reject_below):
        raise bad("tune.reject_below", "every candidate must be a probability in [0, 1]")
    if any(value < 0 for value in nav.tune.risk_gain):
        raise bad("tune.risk_gain", "every candidate must not be negative")
    ep = nav.episodes
    for name in ("cell_m", "footprint_m", "max_slope_deg", "max_step_m", "min_distance_m"):
        if not getattr(ep, name) > 0:
            raise bad(f"episodes.{name}", f"must be positive, got {getattr(ep, name)}")
    if ep.edge_margin_m < 0:
        raise bad("episodes.edge_margin_m", "must not be negative")
    if ep.max_distance_m < ep.min_distance_m:
        raise bad("episodes.max_distance_m", "must not be below min_distance_m")
    if ep.candidates < 1:
        raise bad("episodes.candidates", "must be at least 1")
