"""The ``rollouts`` section of the config: how each terrain is walked."""

from __future__ import annotations

from dataclasses import dataclass, field, replace


@dataclass
class EndConfig:
    """When a trial ends before its time is up."""

    edge_margin_m: float = 0.6
    """Leaves the map: the base comes within this distance of the map's edge."""
    max_tilt_deg: float = 50.0
    """Falls: roll or pitch beyond this."""
    max_speed_mps: float = 5.0
    """Unstable: the base moves faster than this (the simulation blew up)."""


@dataclass
class RolloutsConfig:
    seed: int = 0
    """Seed of the start poses (combined with each map's own seed)."""
    sets: list[str] = field(default_factory=lambda: ["train60", "train12", "val", "test"])
    """Terrain sets to walk; a map in several sets is simulated once."""
    trials_per_map: int = 24
    """At least this many trials on every map, each from its own random (x, y, yaw)."""
    simulated_s_per_map: float = 320.0
    """Then more trials until the map's trials add up to this much simulated time, so a map
    where the robot falls within seconds yields about as much data as an easy one."""
    max_trials_per_map: int = 400
    """But never more trials than this on one map."""
    set_budget: dict[str, float] = field(default_factory=dict)
    """A set's share of ``trials_per_map`` and ``simulated_s_per_map`` (1 for a set not
    named): a map walks at the largest share of its sets. A map's trials are kept in index
    order until the budget is met, so a smaller share keeps a prefix of the same trials."""
    repeats: int = 1
    """Each start is walked this many times in a row (trials ``R s .. R s + R - 1`` share
    start ``s``), every time from the start jittered within ``jitter_m`` / ``jitter_deg``
    and at a random initial gait phase, so a patch's label can be the outcome of several
    walks over it (the dataset's success fraction ``p``)."""
    jitter_m: float = 0.02
    """Largest offset in x and in y of a trial's start from its seeded start."""
    jitter_deg: float = 2.0
    """Largest offset of a trial's start heading from its seeded start."""
    duration_s: float = 20.0
    """Time the robot is commanded for, unless the trial ends earlier."""
    speed_mps: float = 0.45
    """Commanded forward velocity, constant."""
    yaw_rate: float = 0.0
    """Commanded yaw rate, constant, rad/s."""
    record_hz: float = 20.0
    """Rate at which the base state is recorded."""
    start_margin_m: float = 1.0
    """Starts are drawn at least this far from the map's edge."""
    batch_size: int = 48
    """Trials stepped in lockstep by one process (one vectorised controller call a tick);
    32 or more amortise the controller's Python overhead."""
    workers: int = 0
    """Processes; 0 means one per available core."""
    end: EndConfig = field(default_factory=EndConfig)


def budget_for(cfg: RolloutsConfig, sets: list[str] | tuple[str, ...] = ()) -> RolloutsConfig:
    """The config a map of ``sets`` is walked with: the largest share of its sets applied
    to the trial minimum (whole groups of repeats, at least one) and to the simulated time,
    and no shares left, so a map's walk and its hash depend only on its own budget."""
    share = max((cfg.set_budget.get(s, 1.0) for s in sets), default=1.0)
    if share == 1.0:
        return replace(cfg, set_budget={})
    groups = max(1, round(cfg.trials_per_map * share / cfg.repeats))
    return replace(cfg, set_budget={}, trials_per_map=groups * cfg.repeats,
                   simulated_s_per_map=round(cfg.simulated_s_per_map * share, 6))
