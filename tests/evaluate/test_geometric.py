"""The geometric baseline: its features on known shapes, its rule, and its fitting."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import ndimage

from quadtrav.errors import QuadtravError
from quadtrav.evaluate.classifiers import Classifier
from quadtrav.evaluate.geometric import (
    GeometricClassifier,
    fit_geometric,
    fit_thresholds,
    geometric_features,
)

P, SPACING = 32, 0.05
CENTRES = (np.arange(P) - (P - 1) / 2) * SPACING
V, U = np.meshgrid(CENTRES, CENTRES, indexing="ij")  # U ahead (columns), V left (rows)


def plane(slope_deg: float, azimuth: float = 0.0) -> np.ndarray:
    """(P, P) heights of a plane rising ``slope_deg`` along heading ``azimuth`` (rad)."""
    grade = np.tan(np.radians(slope_deg))
    return grade * (np.cos(azimuth) * U + np.sin(azimuth) * V)


def wall(height: float) -> np.ndarray:
    """(P, P) heights: flat, then a vertical wall ``height`` high halfway ahead."""
    return np.where(U > 0, height, 0.0)


def synthetic_set(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Noisy slopes (0-35 deg) with walls (0-0.4 m) on half of them, labelled traversable
    iff slope < 20 deg and wall < 0.15 m."""
    rng = np.random.default_rng(seed)
    slope = rng.uniform(0, 35, n)
    height = np.where(rng.random(n) < 0.5, rng.uniform(0, 0.4, n), 0.0)
    azimuth = rng.uniform(-np.pi, np.pi, n)
    patches = np.stack([plane(s, a) + wall(h) for s, a, h in zip(slope, azimuth, height,
                                                                  strict=True)])
    patches += rng.normal(0, 0.005, patches.shape)
    return patches, ((slope < 20) & (height < 0.15)).astype(int)


def test_features_match_a_direct_computation() -> None:
    """Against lstsq plane fits and scipy's max/min filters (edge windows clipped)."""
    rng = np.random.default_rng(4)
    patches = rng.normal(0, 0.05, (7, P, P)) + plane(12.0, 1.0)
    patches[3, :, 20:] += 0.3
    design = np.stack([U.ravel(), V.ravel(), np.ones(P * P)], axis=1)
    for window in (2, 3, 5):
        got = geometric_features(patches, SPACING, step_window=window, chunk=3)
        for patch, row in zip(patches, got, strict=True):
            coef = np.linalg.lstsq(design, patch.ravel(), rcond=None)[0]
            residual = (patch.ravel() - design @ coef).reshape(P, P)
            local = (ndimage.maximum_filter(residual, window, mode="nearest")
                     - ndimage.minimum_filter(residual, window, mode="nearest"))
            expected = [np.arctan(np.hypot(*coef[:2])), residual.std(), local.max()]
            np.testing.assert_allclose(row, expected, rtol=1e-4, atol=1e-6)


def test_plane_slope_and_flat_ground() -> None:
    features = geometric_features(np.stack([plane(10.0, 0.7), plane(0.0)]), SPACING)
    assert np.degrees(features[0, 0]) == pytest.approx(10.0, abs=0.01)
    assert features[0, 1:] == pytest.approx(0.0, abs=1e-5)  # a plane: no roughness, no step
    assert features[1] == pytest.approx(0.0, abs=1e-6)


def test_roughness_is_noise_std() -> None:
    rng = np.random.default_rng(0)
    noisy = plane(5.0) + rng.normal(0, 0.03, (20, P, P))
    features = geometric_features(noisy, SPACING)
    assert features[:, 1].mean() == pytest.approx(0.03, rel=0.02)
    assert np.degrees(features[:, 0]).mean() == pytest.approx(5.0, abs=0.1)


def test_wall_gives_a_step() -> None:
    step = geometric_features(wall(0.5)[None], SPACING)[0, 2]
    assert 0.4 < step < 0.5  # the wall minus the fitted plane's rise over the window


def test_default_classifier_blocks_wall_and_passes_flat() -> None:
    model = GeometricClassifier(spacing_m=SPACING)
    assert isinstance(model, Classifier)
    score = model.predict(np.stack([wall(0.5), plane(0.0), plane(10.0), plane(45.0)]))
    assert score.dtype == np.float32
    assert score[0] < 0.5 and score[3] < 0.5
    assert score[1] == pytest.approx(1.0) and 0.5 <= score[2] < score[1]


def test_score_mapping_is_monotone_and_split_at_half() -> None:
    model = GeometricClassifier(slope_rad=1.0, roughness_m=1.0, step_m=1.0)
    features = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.99, 0.99, 0.99],
                         [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 4.0]])
    score = model.score(features)
    np.testing.assert_allclose(score, [1.0, 0.5 + 0.5 * 2.5 / 3, 0.5 + 0.005, 0.25,
                                       0.5 / 3, 0.1], rtol=1e-6)
    assert (score >= 0.5).tolist() == model.traversable(features).tolist()


def test_fit_recovers_a_slope_threshold() -> None:
    rng = np.random.default_rng(1)
    slope = rng.uniform(0, 30, 2000)
    patches = np.stack([plane(s, a) for s, a in zip(slope, rng.uniform(-3, 3, 2000),
                                                    strict=True)])
    patches += rng.normal(0, 0.005, patches.shape)
    model = fit_geometric(patches, slope < 15.0, SPACING)
    assert np.degrees(model.slope_rad) == pytest.approx(15.0, abs=0.1)
    assert model.train_accuracy == 1.0
    accuracy = np.mean((model.predict(patches) >= 0.5) == (slope < 15.0))
    assert accuracy == model.train_accuracy


def test_fitted_classifier_blocks_wall_and_passes_flat() -> None:
    patches, labels = synthetic_set(1500, seed=2)
    model = fit_geometric(patches, labels, SPACING)
    assert model.train_accuracy > 0.95
    assert np.degrees(model.slope_rad) == pytest.approx(20.0, abs=1.5)
    score = model.predict(np.stack([wall(0.5), plane(0.0), plane(10.0)]))
    assert score[0] < 0.5 <= score[2] <= score[1]


def test_fit_thresholds_on_exact_features() -> None:
    rng = np.random.default_rng(3)
    features = rng.random((5000, 3))
    labels = (features[:, 1] < 0.3) & (features[:, 2] < 0.8)
    critical, accuracy = fit_thresholds(features, labels)
    assert accuracy == 1.0
    assert critical[0] > features[:, 0].max()  # the slope filter switched off
    assert critical[1:] == pytest.approx([0.3, 0.8], abs=2e-3)


def test_dict_round_trip() -> None:
    model = GeometricClassifier(slope_rad=0.3, roughness_m=0.02, step_m=0.1,
                                weights=(2.0, 1.0, 1.0), train_accuracy=0.9)
    data = json.loads(json.dumps(model.to_dict()))
    assert GeometricClassifier.from_dict(data) == model
    with pytest.raises(QuadtravError, match="unknown keys"):
        GeometricClassifier.from_dict({**data, "slope_deg": 10})


@pytest.mark.parametrize("patches", [
    np.zeros((4, 32)), np.zeros((4, 32, 31)), np.zeros((2, 2, 2)),
    np.where(np.eye(32, dtype=bool), np.nan, 0.0)[None],
])
def test_bad_patches_raise(patches: np.ndarray) -> None:
    with pytest.raises(QuadtravError):
        geometric_features(patches, SPACING)


def test_bad_parameters_raise() -> None:
    with pytest.raises(QuadtravError):
        GeometricClassifier(step_m=0.0)
    with pytest.raises(QuadtravError):
        GeometricClassifier(weights=(1.0, -1.0, 1.0))
    with pytest.raises(QuadtravError):
        fit_geometric(np.zeros((3, 8, 8)), [0, 1], SPACING)
