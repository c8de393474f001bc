"""Patches are rotated into the robot's frame and relative to the ground under it."""

import numpy as np
import pytest

from quadtrav.dataset.config import PatchConfig
from quadtrav.dataset.patches import STD_FLOOR_M, extract, normalise, patch_offsets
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


def test_mean_heights_are_relative_to_the_patch_mean():
    cfg = PatchConfig(size=32, side_m=1.6, ahead_m=0.3, heights="mean")
    patch = extract(ramp(), np.array([2.5]), np.array([2.5]), np.array([0.0]), cfg)[0]
    u, _ = patch_offsets(cfg)
    np.testing.assert_allclose(patch, 0.2 * (u - u.mean()), atol=1e-6)


def test_standard_heights_lose_the_scale_and_keep_the_shape():
    cfg = PatchConfig(size=32, side_m=1.6, ahead_m=0.3, heights="standard")
    at = (np.array([2.5]), np.array([2.5]), np.array([0.0]))
    gentle = extract(ramp((0.2, 0.0)), *at, cfg)[0]
    steep = extract(ramp((0.6, 0.0)), *at, cfg)[0]
    u, _ = patch_offsets(cfg)
    np.testing.assert_allclose(gentle, (u - u.mean()) / u.std(), atol=1e-5)
    np.testing.assert_allclose(steep, gentle, atol=1e-5)  # a 3x steeper ramp looks the same
    assert gentle.mean() == pytest.approx(0.0, abs=1e-9)
    assert gentle.std() == pytest.approx(1.0)


def test_standard_heights_do_not_blow_up_a_millimetre_ripple():
    ripple = 0.001 * np.sin(np.arange(32 * 32).reshape(1, 32, 32))
    out = normalise(ripple, "standard")
    np.testing.assert_allclose(out, (ripple - ripple.mean()) / STD_FLOOR_M)
    assert np.abs(out).max() < 0.2  # under a fifth of a unit, not unit relief
    np.testing.assert_array_equal(normalise(np.zeros((2, 4, 4)), "standard"), 0.0)


def test_base_heights_are_the_patches_unchanged_and_other_names_are_refused():
    patches = np.random.default_rng(0).normal(size=(3, 8, 8))
    assert normalise(patches, "base") is patches
    with pytest.raises(ValueError, match="heights must be one of base, mean, standard"):
        normalise(patches, "scaled")
