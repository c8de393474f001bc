"""Label rules compared by repeatability: the rule that labels a near-fall alike wins."""

from __future__ import annotations

import numpy as np
import pytest

from quadtrav.dataset.config import LabelConfig, RuleComparison, SamePatch
from quadtrav.dataset.rules import Walked, compare_rules, rule_name

from .test_labels import FLAT, HZ, brisk, stopped, trials

TIME = LabelConfig(window_s=1.5, threshold_share=0.5, reference="time")
DISTANCE = LabelConfig(window_s=1.5, threshold_share=0.5, reference="distance")


def two_repeats_one_falls() -> dict[str, dict[str, Walked]]:
    """Two repeats of one start on the same patch: one falls at 6 s, one walks on to 8 s.
    The time rule labels the faller's last 1.5 s 0 against the walker's 1; the distance
    rule only its last 0.7 s."""
    rollouts = trials((brisk, 6.0, "fell"), (brisk, 8.0, "timeout"))
    rollouts.group[:] = 0
    return {"val": {"m": Walked(rollouts, "slopes")}}


def compare(configured: LabelConfig, candidates: list[LabelConfig],
            traversable_range=(0.0, 1.0)) -> dict:
    cfg = RuleComparison(sets=["val"], traversable_range=list(traversable_range),
                         candidates=candidates)
    return compare_rules(configured, cfg, two_repeats_one_falls(), lambda rule: FLAT, HZ,
                         SamePatch())


def test_the_rule_with_fewer_disagreements_is_best():
    result = compare(TIME, [TIME, DISTANCE])
    by_name = {e["name"]: e for e in result["rules"]}
    assert list(by_name) == [rule_name(TIME), rule_name(DISTANCE)]  # configured first, once
    time_d = by_name[rule_name(TIME)]["sets"]["val"]["single"]
    distance_d = by_name[rule_name(DISTANCE)]["sets"]["val"]["single"]
    # pairs: the faller's samples from 1 s to 6 s against the walker's at the same times
    assert time_d["pairs"] == distance_d["pairs"] == 101
    assert time_d["d"] == pytest.approx(31 / 101, abs=1e-4)  # 4.5 .. 6.0 s
    assert distance_d["d"] == pytest.approx(14 / 101, abs=1e-4)  # 5.35 .. 6.0 s
    assert by_name[rule_name(DISTANCE)]["sets"]["val"]["families"]["slopes"] == distance_d
    assert result["best"] == rule_name(DISTANCE) and not result["configured_is_best"]
    assert by_name[rule_name(TIME)]["configured"] and not by_name[rule_name(DISTANCE)]["configured"]


def test_a_rule_outside_the_class_balance_range_does_not_qualify():
    shares = {e["name"]: e["sets"]["val"]["traversable_share"]
              for e in compare(TIME, [DISTANCE])["rules"]}
    assert shares[rule_name(DISTANCE)] > shares[rule_name(TIME)]
    cut = (shares[rule_name(TIME)] + shares[rule_name(DISTANCE)]) / 2
    result = compare(TIME, [DISTANCE], traversable_range=(0.0, cut))
    assert [e["qualifies"] for e in result["rules"]] == [True, False]
    assert result["best"] == rule_name(TIME) and result["configured_is_best"]
    assert compare(TIME, [DISTANCE], traversable_range=(0.0, 0.1))["best"] is None


def test_identical_repeats_give_zero_for_every_rule():
    rollouts = trials((brisk, 6.0, "fell"), (brisk, 6.0, "fell"))
    rollouts.group[:] = 0
    cfg = RuleComparison(sets=["val"], candidates=[DISTANCE])
    result = compare_rules(TIME, cfg, {"val": {"m": Walked(rollouts, "stairs")}},
                           lambda rule: FLAT, HZ, SamePatch())
    assert all(e["sets"]["val"]["single"]["d"] == 0.0 for e in result["rules"])
    assert np.isfinite([e["sets"]["val"]["traversable_share"] for e in result["rules"]]).all()


def test_every_sets_balance_counts_but_only_the_first_sets_d():
    """A second set where the robot stalls: every rule labels it 0% traversable. Out of the
    class-balance range there, no rule qualifies; inside it, its d (0 for every rule)
    decides nothing and the first set's d chooses."""
    stalled = trials((stopped, 6.0, "timeout"), (stopped, 6.0, "timeout"))
    stalled.group[:] = 0
    sets = {**two_repeats_one_falls(), "test": {"m": Walked(stalled, "stairs")}}

    def best(low: float) -> dict:
        cfg = RuleComparison(sets=["val", "test"], traversable_range=[low, 1.0],
                             candidates=[DISTANCE])
        return compare_rules(TIME, cfg, sets, lambda rule: FLAT, HZ, SamePatch())

    blocked = best(0.1)
    assert blocked["best"] is None
    assert [e["sets"]["test"]["in_range"] for e in blocked["rules"]] == [False, False]
    assert all(e["sets"]["val"]["in_range"] for e in blocked["rules"])
    open_range = best(0.0)
    assert open_range["decided_on"] == "val" and open_range["best"] == rule_name(DISTANCE)
    assert {e["sets"]["test"]["single"]["d"] for e in open_range["rules"]} == {0.0}


def test_without_repeats_there_is_no_best_rule_and_no_nan():
    rollouts = trials((brisk, 6.0, "fell"), (brisk, 8.0, "timeout"))  # two starts
    cfg = RuleComparison(sets=["val"], candidates=[DISTANCE])
    result = compare_rules(TIME, cfg, {"val": {"m": Walked(rollouts, "hills")}},
                           lambda rule: FLAT, HZ, SamePatch())
    assert result["best"] is None and result["configured_is_best"] is False
    single = result["rules"][0]["sets"]["val"]["single"]
    assert single == {"d": None, "pairs": 0, "bound": None}


def test_a_warmup_other_than_the_default_is_named():
    assert "warm-up 2 s" in rule_name(LabelConfig(warmup_s=2.0))
    assert "warm-up" not in rule_name(LabelConfig())
