"""The ``dataset`` section of the config: how trajectories become labeled patches."""

from __future__ import annotations

from dataclasses import dataclass, field

HEIGHTS = ("base", "mean", "standard")
"""How a patch's heights are referenced (:func:`quadtrav.dataset.patches.normalise`)."""


@dataclass
class LabelConfig:
    window_s: float = 1.5
    """Advancement is measured over this window after each sample (IDSIA: about 1.5 s)."""
    threshold_share: float = 0.5
    """Traversable: advanced at least this share of what the robot achieves on flat ground
    in the same window (calibrated by simulation, see :mod:`quadtrav.dataset.calibrate`)."""
    reference: str = "time"
    """'time': the advancement at the window's end counts, and a fall within the window makes
    the sample not traversable. 'distance' (the paper's wording: "traversed the threshold
    distance"): traversable when the threshold distance is reached at any time within the
    window, even if the robot falls after reaching it."""
    warmup_s: float = 1.0
    """Samples this soon after a trial's start are dropped (the start-up transient)."""


@dataclass
class PatchConfig:
    size: int = 32
    """Patch side in samples (P x P)."""
    side_m: float = 1.6
    """Patch side in metres (so 0.05 m per patch sample by default, the map resolution)."""
    ahead_m: float = 0.3
    """The patch centre lies this far ahead of the robot: it covers 0.5 m behind the base
    centre to 1.1 m ahead, the ground under the robot and where it walks in the window."""
    heights: str = "base"
    """'base': metres above the ground under the robot; 'mean': metres above the patch's
    mean height; 'standard': the heights less their mean, in units of their standard
    deviation (floored at :data:`quadtrav.dataset.patches.STD_FLOOR_M`), the seed paper's
    "each patch was normalized" read literally (it loses the patch's scale)."""


@dataclass
class CalibrationConfig:
    robots: int = 8
    """Robots walked on flat ground to calibrate the flat-ground advancement."""
    duration_s: float = 10.0
    """Their walk, the first ``warmup_s`` of it not counted."""


@dataclass
class SamePatch:
    """When samples of two repeats of one start count as the same patch
    (:mod:`quadtrav.dataset.repeats`)."""

    xy_m: float = 0.10
    """Their bases lie within this distance, recorded at the same time of the walk, ..."""
    yaw_deg: float = 5.0
    """... and their headings within this angle."""


@dataclass
class RuleComparison:
    """Candidate label rules compared by how repeatable their labels are
    (:mod:`quadtrav.dataset.rules`, ``label_rules`` in ``reports/dataset.json``)."""

    sets: list[str] = field(default_factory=lambda: ["val"])
    """The sets the rules are compared on (each must be in ``dataset.sets``); the first one
    decides which rule is best. Not ``test``: the rule is chosen before anything is measured
    on the held-out set."""
    traversable_range: list[float] = field(default_factory=lambda: [0.35, 0.70])
    """A rule qualifies when its labels' traversable share lies in this range on every
    compared set; the best is the qualifying rule with the lowest pair disagreement."""
    candidates: list[LabelConfig] = field(default_factory=list)
    """The rules compared; ``dataset.label`` is always compared too."""


@dataclass
class DatasetConfig:
    sets: list[str] = field(default_factory=lambda: ["train60", "train12", "val", "test"])
    label: LabelConfig = field(default_factory=LabelConfig)
    patch: PatchConfig = field(default_factory=PatchConfig)
    calibration: CalibrationConfig = field(default_factory=CalibrationConfig)
    same_patch: SamePatch = field(default_factory=SamePatch)
    rules: RuleComparison = field(default_factory=RuleComparison)
    balance: str = "none"
    """'none' keeps every labeled sample; 'undersample' drops samples of the larger class at
    random (seeded) until the classes are equal, in each of ``train_sets``. Never applied
    silently, never to a set that is not trained on."""
    train_sets: list[str] = field(default_factory=lambda: ["train60", "train12"])
    """The sets models train on (``models.*.train_set``, ``ablation.cells.*.train_set``),
    the only ones ``balance`` applies to: every other set (``val``, ``test``) keeps its
    natural class balance, so what is measured on it is measured on the terrain as it is."""
    seed: int = 0

    def undersamples(self, set_name: str) -> bool:
        """Whether set ``set_name`` is undersampled: ``balance`` asks, and it is trained on."""
        return self.balance == "undersample" and set_name in self.train_sets
