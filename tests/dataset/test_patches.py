"""Patches are rotated into the robot's frame and relative to the ground under it."""

import numpy as np
import pytest

from quadtrav.dataset.config import PatchConfig
from quadtrav.dataset.patches import extract, patch_offsets
from quadtrav.heightmap import Heightmap

CFG = PatchConfig(size=32, side_m=1.6, ahead_m=0.3)


def ramp(gradient=(0.2, 0.0)) -> Heightmap:
    ys, xs = np.mgrid[0:101, 0:101] * 0.05
    return Heightmap(gradient[0] * xs + gradient[1] * ys, 0.05)


def patch_gradient(patch: np.ndarray) -> np.ndarray:
    """Height change per metre along (u ahead, v left) of a planar patch."""
    spacing = CFG.side_m / CFG.size
    dv, du = np.gradient(patch, spacing)
    return np.array([du.mean(), dv.mean()])


@pytest.mark.parametrize("yaw_deg", [0, 30, 90, -135])
def test_ramp_gradient_rotates_with_heading(yaw_deg):
    yaw = np.radians(yaw_deg)
    patch = extract(ramp(), np.array([2.5]), np.array([2.5]), np.array([yaw]), CFG)[0]
    # uphill is world +x; seen from a robot heading yaw, that is at angle -yaw
    expected = 0.2 * np.array([np.cos(-yaw), np.sin(-yaw)])
    np.testing.assert_allclose(patch_gradient(patch), expected, atol=1e-6)


def test_relative_to_the_ground_under_the_robot():
    patch = extract(ramp(), np.array([2.5]), np.array([2.5]), np.array([0.0]), CFG)[0]
    u, v = patch_offsets(CFG)
    np.testing.assert_allclose(patch, 0.2 * u, atol=1e-6)  # 0 at the robot, not at the map


def test_covers_behind_and_ahead():
    u, v = patch_offsets(CFG)
    assert u.min() == pytest.approx(-0.5 + 0.025) and u.max() == pytest.approx(1.1 - 0.025)
    assert v.min() == pytest.approx(-0.775) and v.max() == pytest.approx(0.775)
    assert (np.diff(u, axis=1) > 0).all() and (np.diff(v, axis=0) > 0).all()


def test_step_ahead_appears_ahead():
    heights = np.zeros((101, 101))
    heights[:, 64:] = 0.2  # a step up at x = 3.2 m: 0.7 m ahead, beyond the 0.5 m behind
    step = Heightmap(heights, 0.05)
    facing = extract(step, np.array([2.5]), np.array([2.5]), np.array([0.0]), CFG)[0]
    away = extract(step, np.array([2.5]), np.array([2.5]), np.array([np.pi]), CFG)[0]
    u, _ = patch_offsets(CFG)
    assert facing[u > 0.75].min() == pytest.approx(0.2) and facing[u < 0.65].max() == 0.0
    assert away.max() == 0.0
