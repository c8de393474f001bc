"""The ceiling, d and expected accuracy from R walks per pose, on hand-made p and by
simulation of the finite-R correction."""

from __future__ import annotations

import numpy as np
import pytest

from quadtrav.ceiling.estimate import (
    bayes_ceiling,
    bootstrap,
    calibration_error,
    expected_accuracy,
    pair_disagreement,
    percentile_interval,
    plug_in_ceiling,
    stratified_ceiling,
    terrain_bootstrap,
)

R = 8


def test_half_everywhere_gives_half_and_certain_poses_give_one():
    n = np.full(200, R)
    assert bayes_ceiling(np.full(200, R // 2), n) == pytest.approx(0.5, abs=0.005)
    certain = np.r_[np.zeros(100), np.full(100, R)]
    assert bayes_ceiling(certain, n) == pytest.approx(1.0, abs=1e-6)
    assert pair_disagreement(certain, n) == 0.0
    assert pair_disagreement(np.full(200, 1), np.full(200, 2)) == 1.0  # every pair differs


def test_expected_accuracy_of_the_bayes_rule_and_its_opposite():
    s = np.array([8, 6, 2, 0])
    n = np.full(4, R)
    p = s / n
    assert expected_accuracy(p > 0.5, s, n) == pytest.approx(np.mean(np.maximum(p, 1 - p)))
    assert expected_accuracy(p <= 0.5, s, n) == pytest.approx(np.mean(np.minimum(p, 1 - p)))
    assert expected_accuracy(np.ones(4, bool), s, n) == pytest.approx(p.mean())
    assert calibration_error(p, s, n) == pytest.approx(0.0)  # says exactly p
    assert calibration_error(np.full(4, 0.95), s, n) == pytest.approx(0.95 - p.mean())


def test_poses_no_walk_reached_count_for_nothing():
    s, n = np.array([3, 0]), np.array([4, 0])
    assert expected_accuracy(np.array([True, False]), s, n) == 0.75
    assert bayes_ceiling(np.zeros(2), np.zeros(2)) != bayes_ceiling(np.zeros(2), np.zeros(2))


@pytest.mark.parametrize("draw", [
    lambda rng, m: np.where(rng.random(m) < 0.6, rng.integers(0, 2, m), rng.random(m)),
    lambda rng, m: rng.beta(0.5, 0.5, m),
    lambda rng, m: np.clip(rng.normal(0.7, 0.1, m), 0, 1),
])
def test_the_finite_r_correction_recovers_the_ceiling_by_simulation(draw):
    """From 8 binomial walks per pose at 600 poses, the corrected estimate lands within 2
    points of the true E[max(p, 1-p)], where the plug-in overshoots; d is unbiased."""
    rng = np.random.default_rng(7)
    truth = draw(rng, 400_000)
    true_ceiling = np.mean(np.maximum(truth, 1 - truth))
    estimates, plug_in, d = [], [], []
    for _ in range(10):
        p = draw(rng, 600)
        s = rng.binomial(R, p)
        n = np.full(600, R)
        estimates.append(bayes_ceiling(s, n))
        plug_in.append(plug_in_ceiling(s, n))
        d.append(pair_disagreement(s, n))
    assert np.mean(estimates) == pytest.approx(true_ceiling, abs=0.02)
    assert abs(np.mean(estimates) - true_ceiling) < abs(np.mean(plug_in) - true_ceiling)
    assert np.mean(d) == pytest.approx(np.mean(2 * truth * (1 - truth)), abs=0.01)


def test_bootstrap_interval_brackets_the_estimate():
    rng = np.random.default_rng(0)
    s = rng.binomial(R, rng.random(300))
    n = np.full(300, R)
    low, high = bootstrap(pair_disagreement, [s, n], resamples=200, seed=0)
    assert low < pair_disagreement(s, n) < high
    assert bootstrap(pair_disagreement, [s, n], 200, seed=0) == [low, high]


def test_where_reach_depends_on_p_the_per_family_correction_recovers_the_ceiling():
    """Hard poses are coin flips that few walks reach (3 of 8); easy ones are near-certain
    and every walk reaches them. Pooled, one distribution of p must explain both, and the
    coin flips' few walks are read as near-certain outcomes: the pooled estimate overshoots
    by about 10 points. Estimated per family it lands within 2.5 points (3 walks tell a
    coin from a near-certain outcome only roughly)."""
    rng = np.random.default_rng(3)
    hard, easy = 3000, 3000
    p = np.r_[np.full(hard, 0.5), np.where(rng.random(easy) < 0.7, 0.97, 0.03)]
    n = np.r_[np.full(hard, 3), np.full(easy, R)]
    family = np.r_[np.zeros(hard, int), np.ones(easy, int)]
    s = rng.binomial(n, p)
    truth = np.mean(np.maximum(p, 1 - p))   # 0.5 and 0.97, half each: 0.735
    assert stratified_ceiling(s, n, family) == pytest.approx(truth, abs=0.025)
    assert bayes_ceiling(s, n) - truth > 0.05
    assert stratified_ceiling(s, n, np.zeros(len(s))) == pytest.approx(bayes_ceiling(s, n))
    nowhere = np.zeros(len(s), int)
    assert np.isnan(stratified_ceiling(s, nowhere, family))


def test_the_terrain_bootstrap_draws_whole_terrains_within_each_family():
    terrain = np.repeat(np.arange(6), 10)            # 6 terrains of 10 poses,
    family = np.repeat([0, 0, 0, 1, 1, 1], 10)       # 3 in each of two families
    value = np.repeat([0.0, 0.0, 0.0, 1.0, 1.0, 1.0], 10)

    def share_and_terrains(v: np.ndarray, f: np.ndarray, t: np.ndarray) -> list[float]:
        return [v.mean(), f.mean(), len(np.unique(t))]

    draws = terrain_bootstrap(share_and_terrains, [value, family, terrain], terrain, family,
                              resamples=50, seed=0)
    assert draws.shape == (50, 3)
    np.testing.assert_allclose(draws[:, 0], 0.5)     # each family keeps its three terrains'
    np.testing.assert_allclose(draws[:, 1], 0.5)     # worth of poses: the mix never moves
    assert draws[:, 2].min() < 6                     # terrains drawn with replacement
    again = terrain_bootstrap(share_and_terrains, [value, family, terrain], terrain, family,
                              resamples=50, seed=0)
    np.testing.assert_array_equal(draws, again)
    assert percentile_interval(np.array([np.nan, np.nan])) == [None, None]
