"""The label function: advancement over the window against the flat-ground threshold."""

import numpy as np
import pytest

from quadtrav.dataset.config import LabelConfig
from quadtrav.dataset.labels import label_samples
from quadtrav.rollouts.records import END_REASONS, TerrainRollouts

HZ = 20.0
CFG = LabelConfig(window_s=1.5, threshold_share=0.5, warmup_s=1.0)
FLAT = 0.66  # metres in 1.5 s on flat ground


def trials(*specs) -> TerrainRollouts:
    """Trials from (speeds per sample along +x as a function of t, duration, end reason)."""
    columns = {k: [] for k in ("trial", "t", "pose")}
    ends, end_times = [], []
    for i, (speed, duration, reason) in enumerate(specs):
        t = np.arange(int(round(duration * HZ)) + 1) / HZ
        x = np.concatenate([[0.0], np.cumsum(speed(t[1:]) / HZ)])
        pose = np.zeros((len(t), 6))
        pose[:, 0] = 1.0 + x
        columns["trial"].append(np.full(len(t), i))
        columns["t"].append(t)
        columns["pose"].append(pose)
        ends.append(END_REASONS.index(reason))
        end_times.append(duration)
    n = sum(len(t) for t in columns["t"])
    return TerrainRollouts(
        trial=np.concatenate(columns["trial"]), t=np.concatenate(columns["t"]),
        pose=np.concatenate(columns["pose"]), velocity=np.zeros((n, 4)),
        command=np.zeros((n, 2)), start=np.zeros((len(specs), 3)),
        phase=np.zeros(len(specs)), group=np.arange(len(specs)),
        end_reason=np.array(ends), end_time=np.array(end_times))


def walking(t):
    return np.full_like(t, 0.44)


def stopped(t):
    return np.zeros_like(t)


def test_walking_is_traversable_and_stalled_is_not():
    result = label_samples(trials((walking, 10.0, "timeout"), (stopped, 10.0, "timeout")),
                           CFG, FLAT, HZ)
    first = result.rows < 201
    assert result.label[first].all()
    assert not result.label[~first].any()
    np.testing.assert_allclose(result.advancement[first], 0.66, atol=1e-9)


def test_threshold_is_a_share_of_flat_ground():
    def slow(t):  # 0.2 m/s: 0.3 m in the window, below half of 0.66
        return np.full_like(t, 0.2)

    def fair(t):  # 0.25 m/s: 0.375 m, above
        return np.full_like(t, 0.25)

    result = label_samples(trials((slow, 5.0, "timeout"), (fair, 5.0, "timeout")), CFG, FLAT,
                           HZ)
    first = result.rows < 101
    assert not result.label[first].any() and result.label[~first].all()


def test_warmup_and_window_past_the_end_are_dropped():
    rollouts = trials((walking, 5.0, "timeout"))
    result = label_samples(rollouts, CFG, FLAT, HZ)
    t = rollouts.t[result.rows]
    assert t.min() == 1.0
    assert t.max() == 5.0 - 1.5  # the last sample whose window ends inside the trial
    assert len(result.rows) == len(np.arange(1.0, 3.5 + 1e-9, 0.05))


def test_fall_within_the_window_is_not_traversable():
    rollouts = trials((walking, 6.0, "fell"))
    result = label_samples(rollouts, CFG, FLAT, HZ)
    t = rollouts.t[result.rows]
    assert (result.label == (t < 6.0 - 1.5)).all()
    assert t.max() == 6.0  # samples up to the fall are labelled, not dropped


def test_left_map_window_past_the_end_is_dropped():
    rollouts = trials((walking, 6.0, "left_map"))
    t = rollouts.t[label_samples(rollouts, CFG, FLAT, HZ).rows]
    assert t.max() == 6.0 - 1.5


def test_unstable_trials_are_dropped_whole():
    result = label_samples(trials((walking, 6.0, "unstable")), CFG, FLAT, HZ)
    assert len(result.rows) == 0


DISTANCE = LabelConfig(window_s=1.5, threshold_share=0.5, warmup_s=1.0, reference="distance")


def brisk(t):  # 0.5 m/s: the threshold, 0.33 m, is passed 0.7 s (14 samples) after a sample
    return np.full_like(t, 0.5)


def test_distance_reference_counts_a_threshold_reached_before_a_fall():
    """Under the distance rule every sample at least 0.7 s before the fall is traversable,
    while the time rule calls every sample whose window holds the fall not traversable."""
    rollouts = trials((brisk, 6.0, "fell"))
    by_distance = label_samples(rollouts, DISTANCE, FLAT, HZ)
    t_distance = rollouts.t[by_distance.rows]
    assert t_distance.max() == 6.0  # samples up to the fall are labeled
    assert (by_distance.label == (t_distance <= 6.0 - 0.7 + 1e-9)).all()
    by_time = label_samples(rollouts, CFG, FLAT, HZ)
    assert (by_time.label == (rollouts.t[by_time.rows] < 6.0 - 1.5)).all()
    assert by_distance.label.sum() > by_time.label.sum()


def test_distance_reference_labels_a_reached_threshold_near_the_end():
    """A trial that ends without a fall: a sample whose window runs past the end is labeled
    when the threshold was reached before the end (its outcome is known), dropped if not."""
    rollouts = trials((brisk, 5.0, "left_map"))
    result = label_samples(rollouts, DISTANCE, FLAT, HZ)
    t = rollouts.t[result.rows]
    assert result.label.all()
    assert t.max() == pytest.approx(5.0 - 0.7)


def test_distance_reference_stalled_is_not_traversable():
    result = label_samples(trials((stopped, 6.0, "timeout")), DISTANCE, FLAT, HZ)
    assert len(result.rows) and not result.label.any()


def test_an_unknown_reference_is_refused():
    with pytest.raises(ValueError, match="reference"):
        label_samples(trials((walking, 6.0, "timeout")),
                      LabelConfig(reference="sideways"), FLAT, HZ)
