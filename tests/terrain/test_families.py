"""Every family is deterministic, stays within its configured bounds, and gets harder with
difficulty; difficulty 0 is flat ground and difficulty 1 is beyond a 0.5 m quadruped."""

import numpy as np
import pytest

from quadtrav.config import compose, section
from quadtrav.terrain.families import FAMILIES, lerp
from quadtrav.terrain.generate import TerrainConfig, validate
from quadtrav.terrain.metrics import max_slope_deg, max_step_m

SHAPE = (121, 121)  # 6 x 6 m at 0.05 m: small enough to be quick, big enough for features
RES = 0.05
DIFFICULTIES = [0.0, 0.25, 0.5, 0.75, 1.0]
SEEDS = [0, 1, 2]


@pytest.fixture(scope="module")
def catalog():
    cfg = section(compose(), "terrain", TerrainConfig)
    return validate(cfg, "params.yaml")


def heights(catalog, name, difficulty, seed):
    return FAMILIES[name].generate(SHAPE, RES, difficulty, np.random.default_rng(seed),
                                   catalog[name], catalog)


def severity(name, h):
    """The family's own measure of how hard a map is."""
    if name in ("hills", "slopes"):
        return max_slope_deg(h, RES)
    if name in ("stairs", "rocks", "rails"):
        return max_step_m(h)
    if name == "rough":
        return float(np.abs(h).max())
    if name == "holes":
        return float(-h.min())
    gy, gx = np.gradient(h, RES)
    return float(np.hypot(gx, gy).mean())


def test_every_configured_family_is_registered(catalog):
    assert set(catalog) == set(FAMILIES) == {
        "hills", "slopes", "stairs", "rough", "rocks", "holes", "rails", "mixed"}


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_same_seed_same_heights_other_seed_other_heights(catalog, name):
    a = heights(catalog, name, 0.6, seed=7)
    np.testing.assert_array_equal(a, heights(catalog, name, 0.6, seed=7))
    assert not np.array_equal(a, heights(catalog, name, 0.6, seed=8))


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_difficulty_zero_is_flat(catalog, name):
    for seed in SEEDS:
        assert np.ptp(heights(catalog, name, 0.0, seed)) < 1e-9


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_harder_with_difficulty(catalog, name):
    for seed in SEEDS:
        levels = [severity(name, heights(catalog, name, d, seed)) for d in DIFFICULTIES]
        assert all(b > a for a, b in zip(levels, levels[1:], strict=False)), (seed, levels)


@pytest.mark.parametrize("difficulty", DIFFICULTIES[1:])
@pytest.mark.parametrize("seed", SEEDS)
def test_bounds(catalog, difficulty, seed):
    p = catalog
    h = {name: heights(catalog, name, difficulty, seed) for name in FAMILIES}
    slope = lerp(p["hills"].slope_deg, difficulty)
    assert max_slope_deg(h["hills"], RES) == pytest.approx(slope, abs=0.05)
    ramp = lerp(p["slopes"].slope_deg, difficulty)
    assert max_slope_deg(h["slopes"], RES) <= ramp + 1e-6
    assert max_slope_deg(h["slopes"], RES) == pytest.approx(ramp, abs=0.5)
    step = lerp(p["stairs"].step_m, difficulty)
    assert max_step_m(h["stairs"]) == pytest.approx(step, abs=1e-9)
    assert np.abs(h["rough"]).max() <= lerp(p["rough"].amplitude_m, difficulty) + 1e-12
    top = lerp(p["rocks"].height_m, difficulty)
    assert h["rocks"].min() >= 0.0 and 0.5 * top <= h["rocks"].max() <= top
    depth = lerp(p["holes"].depth_m, difficulty)
    assert -depth <= h["holes"].min() <= -0.5 * depth
    assert h["holes"].max() <= p["holes"].rim_ratio * depth + 1e-12
    bar = lerp(p["rails"].height_m, difficulty)
    assert h["rails"].min() >= 0.0 and 0.7 * bar <= h["rails"].max() <= bar


def test_hardest_maps_are_beyond_a_half_metre_quadruped(catalog):
    h = {name: heights(catalog, name, 1.0, 0) for name in FAMILIES}
    assert max_slope_deg(h["slopes"], RES) >= 35
    assert max_slope_deg(h["hills"], RES) >= 35
    assert max_step_m(h["stairs"]) >= 0.25
    assert np.abs(h["rough"]).max() >= 0.2
    assert h["rocks"].max() >= 0.4
    assert h["holes"].min() <= -0.4
    assert h["rails"].max() >= 0.25
