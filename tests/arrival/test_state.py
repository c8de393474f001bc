"""The robot's state as it arrives at a patch, on a hand-made trial: a walking stretch, a
stuck stretch, a tilt; and the flat-ground rule that sets the thresholds."""

from __future__ import annotations

import numpy as np
import pytest

from quadtrav.arrival.state import STATES, Arrival, arrivals, flat_ground_thresholds, states
from quadtrav.rollouts.records import TerrainRollouts

HZ = 20.0
SPEED = 0.45


def trial() -> TerrainRollouts:
    """One 8 s trial along +x: walking at 0.45 m/s for 4 s, stuck for 2 s, walking again
    for 2 s, the base rolled 20 degrees in its last second."""
    t = np.arange(0, 8.0, 1 / HZ)
    speed = np.where((t >= 4.0) & (t < 6.0), 0.0, SPEED)
    x = np.concatenate([[0.0], np.cumsum(speed[:-1]) / HZ])
    pose = np.zeros((len(t), 6))
    pose[:, 0] = x
    pose[t >= 7.0, 3] = np.radians(20.0)
    n = len(t)
    return TerrainRollouts(trial=np.zeros(n, int), t=t, pose=pose, velocity=np.zeros((n, 4)),
                           command=np.zeros((n, 2)), start=np.zeros((1, 3)),
                           phase=np.zeros(1), group=np.zeros(1, int),
                           end_reason=np.array([0]), end_time=np.array([8.0]))


def at(seconds: float) -> int:
    return int(round(seconds * HZ))


def test_each_stretch_of_a_trial_arrives_in_its_state():
    rollouts = trial()
    rows = np.array([at(s) for s in (1.5, 3.5, 5.5, 6.5, 7.5)])
    arrival = arrivals(rollouts, rows, lookback_s=1.0, warmup_s=1.0, flat_speed_mps=SPEED,
                       record_hz=HZ)
    assert arrival.advance_share[1] == pytest.approx(1.0)    # walking the second before
    assert arrival.advance_share[2] == pytest.approx(0.0)    # stuck since 4 s
    assert arrival.advance_share[3] == pytest.approx(0.5)    # half of that second walked
    assert arrival.roll_deg[4] == pytest.approx(20.0)
    assert arrival.warmup.tolist() == [True, False, False, False, False]
    state = states(arrival, min_advance_share=0.88, max_roll_deg=7.0)
    assert [STATES[k] for k in state] == ["warm-up", "nominal", "slow", "slow", "tilted"]


def test_a_sample_with_no_full_second_before_it_is_not_nominal():
    rollouts = trial()
    arrival = arrivals(rollouts, np.array([at(0.5)]), 1.0, warmup_s=0.0,
                       flat_speed_mps=SPEED, record_hz=HZ)
    assert np.isnan(arrival.advance_share[0]) and arrival.warmup[0]
    assert STATES[states(Arrival(np.array([np.nan]), np.zeros(1), np.zeros(1, bool)),
                         0.5, 7.0)[0]] == "slow"


def test_the_thresholds_are_how_the_robot_walks_on_flat_ground():
    share = np.r_[np.linspace(0.9, 1.1, 95), np.zeros(5)]   # 5 of 100 stumbled
    roll = np.r_[np.linspace(-3.0, 3.0, 99), 30.0]
    out = flat_ground_thresholds(share, roll, advance_quantile=0.05, roll_quantile=0.99)
    assert out["min_advance_share"] == pytest.approx(np.quantile(share, 0.05))
    assert 0.0 < out["min_advance_share"] < 0.9
    assert 3.0 <= out["max_roll_deg"] < 30.0
    assert flat_ground_thresholds(np.array([np.nan]), np.array([1.0]), 0.05, 0.99) == {
        "min_advance_share": None, "max_roll_deg": None}
