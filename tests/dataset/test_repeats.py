"""Repeats of one start: success fraction, hard label and pair disagreement, by hand."""

from __future__ import annotations

import numpy as np
import pytest

from quadtrav.dataset.config import SamePatch
from quadtrav.dataset.labels import fall_ahead
from quadtrav.dataset.repeats import (
    disagreement,
    disagreement_by_fall,
    hard_label,
    pose_matched,
    pose_matched_report,
    success_fraction,
)
from quadtrav.rollouts.records import TerrainRollouts

SAMPLES = 10  # per trial, at the same times


def walks(offsets, groups) -> TerrainRollouts:
    """Trials walking along +x from (1 + dx, 1 + dy), one sample per 0.05 m."""
    n = len(offsets)
    pose = np.zeros((n * SAMPLES, 6))
    for i, (dx, dy) in enumerate(offsets):
        rows = slice(i * SAMPLES, (i + 1) * SAMPLES)
        pose[rows, 0] = 1.0 + dx + 0.05 * np.arange(SAMPLES)
        pose[rows, 1] = 1.0 + dy
    return TerrainRollouts(
        trial=np.repeat(np.arange(n), SAMPLES), t=np.tile(0.05 * np.arange(SAMPLES), n),
        pose=pose, velocity=np.zeros((n * SAMPLES, 4)), command=np.zeros((n * SAMPLES, 2)),
        start=np.zeros((n, 3)), phase=np.zeros(n), group=np.asarray(groups),
        end_reason=np.zeros(n, int), end_time=np.full(n, 0.5))


def outcomes(*per_trial) -> np.ndarray:
    return np.concatenate([np.full(SAMPLES, o, np.int8) for o in per_trial])


TOL = SamePatch()


def test_identical_repeats_agree_everywhere():
    rollouts = walks([(0, 0)] * 3, [0, 0, 0])
    single, halves = disagreement(rollouts, outcomes(1, 1, 1), TOL)
    assert (single.pairs, single.disagree) == (3 * SAMPLES, 0)
    assert single.d == 0.0 and single.report()["bound"] == 1.0
    assert halves is None  # three repeats: no two halves of two


def test_p_and_the_hard_label_of_a_patch_walked_three_times():
    rollouts = walks([(0, 0), (0.02, 0), (0, -0.03)], [0, 0, 0])
    own = outcomes(1, 1, 0)
    p, n = success_fraction(rollouts, own, TOL)
    np.testing.assert_allclose(p, 2 / 3)
    np.testing.assert_array_equal(n, 3)
    np.testing.assert_array_equal(hard_label(p, own), True)  # the third walk is outvoted
    single, _ = disagreement(rollouts, own, TOL)
    assert single.d == pytest.approx(2 / 3)  # pairs (1, 3) and (2, 3) of three disagree


def test_a_tie_keeps_the_samples_own_outcome():
    rollouts = walks([(0, 0), (0, 0)], [0, 0])
    own = outcomes(1, 0)
    p, _ = success_fraction(rollouts, own, TOL)
    np.testing.assert_allclose(p, 0.5)
    np.testing.assert_array_equal(hard_label(p, own), own == 1)


def test_only_pairs_on_the_same_patch_count():
    """A repeat 0.5 m aside walks other patches; another start's trial is not a repeat; an
    unlabeled sample (-1) pairs with nothing."""
    rollouts = walks([(0, 0), (0, 0.5), (0, 0), (0, 0)], [0, 0, 0, 1])
    own = outcomes(1, 0, 1, 0)
    own[2 * SAMPLES] = -1
    single, _ = disagreement(rollouts, own, TOL)
    assert (single.pairs, single.disagree) == (SAMPLES - 1, 0)
    p, n = success_fraction(rollouts, own, TOL)
    np.testing.assert_array_equal(n[SAMPLES: 2 * SAMPLES], 1)  # the one aside: alone
    assert np.isnan(p[2 * SAMPLES])


def test_heading_beyond_the_tolerance_is_another_patch():
    rollouts = walks([(0, 0), (0, 0)], [0, 0])
    rollouts.pose[SAMPLES:, 5] = np.radians(6.0)
    single, _ = disagreement(rollouts, outcomes(1, 0), TOL)
    assert single.pairs == 0 and single.report()["bound"] is None


def test_halves_compare_majorities_of_independent_repeats():
    """Four repeats: halves (1, 2) and (3, 4). Outcomes 1, 1 | 1, 0: the second half ties
    and each sample keeps its own; cross pairs (1,3) (1,4) (2,3) (2,4) disagree 2 of 4."""
    rollouts = walks([(0, 0)] * 4, [0] * 4)
    single, halves = disagreement(rollouts, outcomes(1, 1, 1, 0), TOL)
    assert halves.pairs == 4 * SAMPLES
    assert halves.d == pytest.approx(0.5)
    assert single.d == pytest.approx(3 / 6)


def test_patch_labels_keep_own_p_walks_and_the_majority():
    """What the dataset stage and evaluate-heightmap store per labeled sample."""
    from quadtrav.dataset.labels import Labels
    from quadtrav.dataset.repeats import patch_labels

    rollouts = walks([(0, 0), (0.02, 0), (0, -0.03)], [0, 0, 0])
    own = outcomes(1, 1, 0)
    rows = np.arange(len(own))
    kept = patch_labels(rollouts, Labels(rows, np.zeros(len(rows)), own == 1), TOL)
    np.testing.assert_array_equal(kept.own, own)
    np.testing.assert_allclose(kept.p, 2 / 3, rtol=1e-6)
    np.testing.assert_array_equal(kept.walks, 3)
    np.testing.assert_array_equal(kept.label, 1)  # the third walk is outvoted
    assert kept.label.dtype == np.int8 and kept.p.dtype == np.float32
    np.testing.assert_array_equal(kept.outcome, own)


def test_disagreement_splits_by_how_many_walks_fall_within_the_window():
    """Three repeats over the same patches, a sample per 0.05 s, a 0.2 s window: walk 1 falls
    at 0.47 s (its fall lies ahead of samples 6-9), walk 2 at 0.42 s (samples 5-9; its last
    sample is not labeled), walk 3 walks on. Walk 1 is labeled 0 at samples 7-9, walk 2 at
    5-8, walk 3 at sample 0 only (a stall no fall decides)."""
    rollouts = walks([(0, 0)] * 3, [0, 0, 0])
    rollouts.end_reason = np.array([2, 2, 1])  # fell, fell, left the map
    rollouts.end_time = np.array([0.47, 0.42, 0.5])
    ahead = fall_ahead(rollouts, 0.2)
    np.testing.assert_array_equal(ahead, np.concatenate(
        [np.arange(SAMPLES) >= 6, np.arange(SAMPLES) >= 5, np.zeros(SAMPLES, bool)]))
    own = outcomes(1, 1, 1)
    own[7:SAMPLES] = 0
    own[SAMPLES + 5: 2 * SAMPLES - 1] = 0
    own[2 * SAMPLES - 1] = -1
    own[2 * SAMPLES] = 0
    split = disagreement_by_fall(rollouts, own, TOL, ahead)
    # pairs (1, 2) at samples 0-8: neither 0-4, one at 5 (differs), both 6-8 (6 differs);
    # (1, 3) at 0-9: neither 0-5 (0 differs), one 6-9 (7-9 differ);
    # (2, 3) at 0-8: neither 0-4 (0 differs), one 5-8 (all differ)
    assert {k: (v.pairs, v.disagree) for k, v in split.items()} == {
        "neither": (5 + 6 + 5, 0 + 1 + 1), "one": (1 + 4 + 4, 1 + 3 + 4), "both": (3, 1)}
    single, _ = disagreement(rollouts, own, TOL)
    assert sum(v.pairs for v in split.values()) == single.pairs == 28
    assert sum(v.disagree for v in split.values()) == single.disagree == 11


def test_pose_matching_pairs_walks_that_cross_one_patch_at_different_times():
    """Two trials of different starts cross (2, 1) heading +x, one 5 samples later than the
    other; a third crosses it heading +y. Same-time pairing finds nothing; pose matching
    pairs the first two where they overlap and never a trial with itself."""
    rollouts = walks([(0, 0), (-0.25, 0)], [0, 1])  # the second starts 5 samples behind
    own = outcomes(1, 0)
    rows = np.flatnonzero(own >= 0)
    single, _ = disagreement(rollouts, own, TOL)
    assert single.pairs == 0  # different groups: no same-time pairs
    matched = pose_matched(rollouts, own, TOL, rows)
    first, second = matched.neighbours[:SAMPLES], matched.neighbours[SAMPLES:]
    # trial 0's samples 0..4 lie where trial 1's samples 5..9 lie; 0.10 m is the edge
    assert (first[:6] > 0).all() and (second[4:] > 0).all()
    assert (first[7:] == 0).all() and (second[:3] == 0).all()
    np.testing.assert_array_equal(matched.disagree, matched.neighbours)  # 1 against 0
    report = pose_matched_report([matched], [own])
    assert report["d"] == 1.0 and report["bound"] == 0.5
    assert report["coverage"] == pytest.approx((matched.neighbours > 0).mean())
    assert report["covered"]["samples"] + report["uncovered"]["samples"] == 2 * SAMPLES


def test_pose_matching_never_pairs_a_trial_with_itself_nor_another_heading():
    turned = walks([(0, 0), (0, 0)], [0, 1])
    turned.pose[SAMPLES:, 5] = np.radians(10)  # the second walk heads 10 degrees off
    own = outcomes(1, 1)
    matched = pose_matched(turned, own, TOL, np.arange(2 * SAMPLES))
    assert (matched.neighbours == 0).all()  # along its own path a walk is not a pair
    report = pose_matched_report([matched], [own])
    assert report["d"] is None and report["coverage"] == 0.0
