"""Calibration: isotonic on val, applied to held-out scores; reliability and ECE."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from quadtrav.errors import QuadtravError
from quadtrav.evaluate.calibration import (
    Calibration,
    expected_calibration_error,
    fit,
    load_calibrations,
    reliability,
)


def overconfident(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Scores pushed toward 0 and 1, labels drawn from the true, milder probability."""
    rng = np.random.default_rng(seed)
    truth = rng.uniform(0.1, 0.9, n)
    label = (rng.uniform(size=n) < truth).astype(np.int64)
    score = 1.0 / (1.0 + np.exp(-4.0 * np.log(truth / (1 - truth))))
    return score, label


def test_calibration_is_monotone_and_lowers_ece_on_held_out_data():
    score, label = overconfident(20000, seed=0)
    calibration = fit(score, label)
    grid = np.linspace(0, 1, 501)
    assert np.all(np.diff(calibration.apply(grid)) >= 0)  # never reorders
    held_score, held_label = overconfident(20000, seed=1)
    before = expected_calibration_error(held_score, held_label)
    after = expected_calibration_error(calibration.apply(held_score), held_label)
    assert before > 0.1 and after < 0.03


def test_apply_matches_scikit_learn_and_keeps_faults():
    from sklearn.isotonic import IsotonicRegression

    score, label = overconfident(3000, seed=2)
    model = IsotonicRegression(y_min=0, y_max=1, out_of_bounds="clip").fit(score, label)
    calibration = fit(score, label)
    probe = np.concatenate([np.linspace(-0.5, 1.5, 301), score[:200]])
    assert np.allclose(calibration.apply(probe), model.predict(probe), atol=1e-12)
    out = calibration.apply(np.array([np.nan, 0.5], np.float32))
    assert out.dtype == np.float32 and np.isnan(out[0]) and np.isfinite(out[1])


def test_reliability_bins_and_ece_by_hand():
    prob = np.array([0.05, 0.05, 0.95, 0.95, 1.0])
    label = np.array([0, 1, 1, 1, 1])
    rel = reliability(prob, label, bins=10)
    assert rel.count.tolist() == [2, 0, 0, 0, 0, 0, 0, 0, 0, 3]  # P = 1 in the last bin
    assert rel.fraction[0] == 0.5 and rel.fraction[-1] == 1.0
    # 2/5 x |0.5 - 0.05| + 3/5 x |1 - 0.9667|
    assert rel.ece == pytest.approx(0.4 * 0.45 + 0.6 * (1 - (0.95 + 0.95 + 1.0) / 3))


def test_round_trip_and_bad_files(tmp_path: Path):
    calibration = Calibration((0.0, 0.4, 1.0), (0.1, 0.5, 0.9))
    assert Calibration.from_dict(calibration.to_dict()) == calibration
    with pytest.raises(ValueError, match="non-decreasing"):
        Calibration.from_dict({"scores": [0.0, 1.0], "probabilities": [0.9, 0.1]})
    path = tmp_path / "calibration.json"
    with pytest.raises(QuadtravError, match="dvc repro calibrate"):
        load_calibrations(path)
    path.write_text('{"classifiers": {"geometric": {"scores": [0, 1]}}}')
    with pytest.raises(QuadtravError, match="not a calibration file"):
        load_calibrations(path)
