"""Navigation statistics on hand-made episode records."""

from __future__ import annotations

import pytest

from quadtrav.navigate.closed_loop import OUTCOMES
from quadtrav.navigate.statistics import (
    adjust_comparisons,
    compare,
    holm,
    mcnemar_clustered,
    mcnemar_exact,
    paired_bootstrap,
    pairs_to_compare,
    source_metrics,
    spl,
)


def record(source: str, terrain: str, episode: int, outcome: str, path_m: float = 5.0,
           geodesic_m: float = 4.0, time_s: float = 12.0) -> dict:
    return {"source": source, "terrain": terrain, "episode": episode, "outcome": outcome,
            "time_s": time_s, "path_m": path_m, "straight_m": 4.0, "geodesic_m": geodesic_m}


def test_spl_weighs_success_by_path_length():
    assert spl(record("a", "t", 0, "success", path_m=5.0, geodesic_m=4.0)) == 0.8
    assert spl(record("a", "t", 0, "success", path_m=3.5, geodesic_m=4.0)) == 1.0  # tolerance
    assert spl(record("a", "t", 0, "fell", path_m=4.0, geodesic_m=4.0)) == 0.0


def test_source_metrics_count_outcomes_and_average_over_successes():
    records = [record("a", "t", 0, "success", path_m=5.0, time_s=10.0),
               record("a", "t", 1, "success", path_m=4.0, time_s=14.0),
               record("a", "t", 2, "stuck"), record("a", "u", 0, "fell")]
    stats = source_metrics(records, OUTCOMES)
    assert stats["episodes"] == 4 and stats["success_rate"] == 0.5
    assert (stats["falls"], stats["stuck"], stats["timeouts"]) == (1, 1, 0)
    assert stats["time_to_goal_s"] == 12.0
    assert stats["path_ratio"] == pytest.approx((5.0 / 4.0 + 1.0) / 2, abs=1e-3)
    assert stats["spl"] == pytest.approx((0.8 + 1.0) / 4)
    assert stats["success_ci95_low"] < 0.5 < stats["success_ci95_high"]


def test_mcnemar_exact_on_a_hand_made_table():
    # 8 episodes only the first source reached, 2 only the second, 5 both, 5 neither:
    # two-sided binomial p of 8 of 10 at 1/2 = 2 x (45 + 10 + 1) / 1024
    first = [True] * 8 + [False] * 2 + [True] * 5 + [False] * 5
    second = [False] * 8 + [True] * 2 + [True] * 5 + [False] * 5
    result = mcnemar_exact(first, second)
    assert (result["only_first"], result["only_second"]) == (8, 2)
    assert result["p"] == pytest.approx(112 / 1024)
    assert mcnemar_exact([True, False], [True, False])["p"] == 1.0


def test_clustered_mcnemar_where_clustering_matters():
    """Ten episodes only the first source reached, all on one of ten terrains: as if
    independent, 10 of 10 discordant pairs is p = 2 / 1024; clustered, one terrain carries
    it all, X^2 = 10^2 / 10^2 = 1, p = 0.317. Spread one per terrain, X^2 = 10^2 / 10 = 10."""
    terrain = [f"t{k}" for k in range(10) for _ in range(10)]
    first = [True] * 10 + [False] * 90
    second = [False] * 100
    assert mcnemar_exact(first, second)["p"] == pytest.approx(2 / 1024)
    lumped = mcnemar_clustered(terrain, first, second)
    assert (lumped["only_first"], lumped["only_second"]) == (10, 0)
    assert lumped["statistic"] == 1.0 and lumped["p"] == pytest.approx(0.3173, abs=1e-4)
    spread = [k % 10 == 0 for k in range(100)]  # one episode of each terrain
    result = mcnemar_clustered(terrain, spread, second)
    assert result["statistic"] == 10.0 and result["p"] == pytest.approx(0.001565, abs=1e-5)
    assert mcnemar_clustered(["a", "b"], [True, False], [True, False])["p"] == 1.0
    with pytest.raises(ValueError, match="one terrain per"):
        mcnemar_clustered(["a"], [True, True], [False, False])


def test_paired_bootstrap_resamples_terrains():
    terrain = ["a"] * 4 + ["b"] * 4 + ["c"] * 4
    better = paired_bootstrap(terrain, [1.0] * 12, [0.5] * 12, resamples=500)
    assert better["mean"] == 0.5 and better["ci95_low"] == better["ci95_high"] == 0.5
    assert better["p"] == pytest.approx(2 / 501, abs=1e-4)  # (0 + 1) / (500 + 1), doubled
    # one terrain carries the whole difference: the interval spans 0 or nearly
    mixed = paired_bootstrap(terrain, [1.0] * 4 + [0.5] * 8, [0.5] * 12, resamples=2000)
    assert mixed["ci95_low"] == 0.0 and mixed["ci95_high"] == pytest.approx(0.5)
    assert mixed["p"] > 0.05
    with pytest.raises(ValueError, match="one terrain per"):
        paired_bootstrap(["a"], [1.0, 1.0], [0.0, 0.0])


def test_compare_pairs_episodes_by_terrain_and_index():
    records = [record("none", "t", 0, "fell"), record("none", "t", 1, "success"),
               record("map", "t", 1, "success"), record("map", "t", 0, "success"),
               record("map", "u", 0, "success")]  # only one source walked u/0: not paired
    result = compare(records, "map", "none", resamples=200)
    assert result["episodes"] == 2
    assert (result["success"]["only_first"], result["success"]["only_second"]) == (1, 0)
    assert result["spl"]["mean"] == pytest.approx(0.4)


def test_pairs_to_compare():
    assert pairs_to_compare(["none", "geometric", "baseline", "improved"]) == [
        ("geometric", "none"), ("baseline", "none"), ("improved", "none"),
        ("improved", "geometric"), ("improved", "baseline")]
    assert pairs_to_compare(["geometric"]) == []


def test_holm_on_a_hand_made_list():
    # sorted 0.01, 0.02, 0.03, 0.04 times 4, 3, 2, 1 -> 0.04, 0.06, 0.06, 0.04 -> the running
    # maximum 0.04, 0.06, 0.06, 0.06, returned in the input's order
    assert holm([0.03, 0.01, 0.04, 0.02]) == pytest.approx([0.06, 0.04, 0.06, 0.06])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])      # capped at 1, then monotone
    assert holm([0.2]) == pytest.approx([0.2])                 # one test: unchanged
    assert holm([]) == []
    with pytest.raises(ValueError, match="p-values"):
        holm([0.1, 1.5])


def test_holm_rejects_less_than_each_test_alone():
    # every p below 0.05 alone; after adjustment only the smallest two stay below it
    adjusted = holm([0.001, 0.012, 0.03, 0.04])
    assert [a < 0.05 for a in adjusted] == [True, True, False, False]


def test_adjust_comparisons_marks_what_survives_per_outcome():
    def comparison(first: str, p_success: float, p_spl: float) -> dict:
        return {"first": first, "second": "none",
                "success": {"p": 0.5, "clustered": {"p": p_success}}, "spl": {"p": p_spl}}

    given = [comparison("a", 0.001, 0.2), comparison("b", 0.04, 0.01),
             comparison("c", 0.02, 0.03)]
    out = adjust_comparisons(given)
    assert [c["success"]["clustered"]["p_holm"] for c in out] == pytest.approx(
        [0.003, 0.04, 0.04])
    assert [c["success"]["clustered"]["survives"] for c in out] == [True, True, True]
    assert [c["spl"]["p_holm"] for c in out] == pytest.approx([0.2, 0.03, 0.06])
    assert [c["spl"]["survives"] for c in out] == [False, True, False]
    assert "p_holm" not in given[0]["success"]["clustered"]   # the input is left as it was
