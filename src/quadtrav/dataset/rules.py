"""The label rule, chosen by measurement: candidate rules compared by label repeatability.

Every candidate (a :class:`~quadtrav.dataset.config.LabelConfig`: window, threshold share,
time or distance reference) labels the same rollouts of the compared sets, each against the
flat-ground advancement in its own window from one calibration walk. For each rule and set
the comparison gives the pair disagreement d among repeats on the same patch
(:mod:`quadtrav.dataset.repeats`: of single walks, and of half-group majorities where groups
have four or more repeats), per family, and the labels' traversable share.

The best rule is the one with the lowest d (of majorities where measured, else of single
walks) on the first compared set (``decided_on``), among the rules whose traversable share
lies in ``traversable_range`` on every compared set (each set's ``in_range``): the class
balance of every set must stay in range (val and train60 by default; never the held-out
test set, which the stage refuses), while d is compared on the first set alone, so no
other set's repeatability or any accuracy takes part in the choice. ``dataset.label`` stays
the rule the dataset uses: the comparison says whether it is the best, it never switches by
itself.

d is of single walks' own outcomes, on the samples that have a repeat on the same patch;
the dataset's labels are majorities of the walks on a patch, less noisy than that, so the
bound ``1 - d / 2`` is a conservative one for them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from quadtrav.dataset.config import LabelConfig, RuleComparison, SamePatch
from quadtrav.dataset.labels import label_samples
from quadtrav.dataset.repeats import Disagreement, disagreement
from quadtrav.rollouts.records import TerrainRollouts


@dataclass
class Walked:
    """One terrain's rollouts and its family."""

    rollouts: TerrainRollouts
    family: str


def rule_name(rule: LabelConfig) -> str:
    """``distance, 1.5 s, 0.6 of flat``: a rule in brief (its warm-up too where it is not
    the default)."""
    name = f"{rule.reference}, {rule.window_s:g} s, {rule.threshold_share:g} of flat"
    if rule.warmup_s != LabelConfig().warmup_s:
        name += f", warm-up {rule.warmup_s:g} s"
    return name


def score_rule(rule: LabelConfig, terrains: dict[str, Walked], flat_m: float,
               record_hz: float, tol: SamePatch) -> dict:
    """How repeatable one rule's labels are over some terrains, and their class balance."""
    single, halves, measured_halves = Disagreement(), Disagreement(), False
    families: dict[str, Disagreement] = {}
    samples = positives = 0
    for walked in terrains.values():
        labels = label_samples(walked.rollouts, rule, flat_m, record_hz)
        outcome = np.full(walked.rollouts.n_samples, -1, np.int8)
        outcome[labels.rows] = labels.label
        one, majority = disagreement(walked.rollouts, outcome, tol)
        single += one
        families[walked.family] = families.get(walked.family, Disagreement()) + one
        if majority is not None:
            halves, measured_halves = halves + majority, True
        samples, positives = samples + len(labels.label), positives + int(labels.label.sum())
    return {"single": single.report(), "halves": halves.report() if measured_halves else None,
            "families": {f: families[f].report() for f in sorted(families)},
            "samples": samples,
            "traversable_share": round(positives / samples, 4) if samples else None}


def deciding_d(score: dict) -> float:
    """The d a rule is judged by: of majorities where measured, else of single walks."""
    chosen = score["halves"] if score["halves"] is not None else score["single"]
    return chosen["d"] if chosen["pairs"] else float("nan")


def in_range(score: dict, low: float, high: float) -> bool:
    """Whether a rule's traversable share on one set lies in [low, high]."""
    share = score["traversable_share"]
    return share is not None and low <= share <= high


def compare_rules(configured: LabelConfig, cfg: RuleComparison,
                  sets: dict[str, dict[str, Walked]], flat_m: Callable[[LabelConfig], float],
                  record_hz: float, tol: SamePatch) -> dict:
    """Score ``configured`` and every candidate on every set of ``sets`` (the first decides);
    name the best qualifying rule and whether it is the configured one."""
    rules = [configured] + [rule for rule in cfg.candidates if rule != configured]
    rules = [rule for i, rule in enumerate(rules) if rule not in rules[:i]]
    low, high = cfg.traversable_range
    deciding = next(iter(sets))
    entries = []
    for rule in rules:
        flat = flat_m(rule)
        scores = {name: score_rule(rule, terrains, flat, record_hz, tol)
                  for name, terrains in sets.items()}
        for score in scores.values():
            score["in_range"] = in_range(score, low, high)
        entries.append({"name": rule_name(rule), "rule": asdict(rule),
                        "configured": rule == configured, "flat_advancement_m": flat,
                        "qualifies": all(score["in_range"] for score in scores.values()),
                        "sets": scores})
    ranked = sorted((e for e in entries if e["qualifies"]
                     and not np.isnan(deciding_d(e["sets"][deciding]))),
                    key=lambda e: deciding_d(e["sets"][deciding]))
    return {"sets": list(sets), "decided_on": deciding,
            "traversable_range": [low, high], "rules": entries,
            "best": ranked[0]["name"] if ranked else None,
            "configured_is_best": bool(ranked) and ranked[0]["configured"]}
