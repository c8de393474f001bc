"""Episode sampling: from the heightmap's geometry alone, seeded, connected, in range."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from omegaconf import OmegaConf

from quadtrav.errors import QuadtravError
from quadtrav.heightmap import Heightmap
from quadtrav.navigate.config import EpisodeConfig, NavigateConfig, check, navigate_config
from quadtrav.navigate.episodes import DistanceToGo, occupancy, sample_episodes
from tests.conftest import ROOT

RES = 0.05


@pytest.fixture(scope="module")
def nav() -> NavigateConfig:
    conf = OmegaConf.create({"navigate": OmegaConf.load(ROOT / "conf/navigate/default.yaml")})
    return navigate_config(conf, "conf/navigate/default.yaml")


def walled(size_m: float = 8.0) -> Heightmap:
    """Flat, with a 0.5 m high wall across x = 4 m over y in [1, 6] m."""
    n = int(round(size_m / RES)) + 1
    x, y = np.meshgrid(np.arange(n) * RES, np.arange(n) * RES)
    heights = np.where((np.abs(x - 4.0) < 0.15) & (y > 1.0) & (y < 6.0), 0.5, 0.0)
    return Heightmap(heights, RES, {"name": "walled", "seed": 3})


def split(size_m: float = 8.0) -> Heightmap:
    """A wall across the whole map at x = 4 m: two components."""
    n = int(round(size_m / RES)) + 1
    x, _ = np.meshgrid(np.arange(n) * RES, np.arange(n) * RES)
    return Heightmap(np.where(np.abs(x - 4.0) < 0.15, 0.5, 0.0), RES, {"name": "split"})


def test_config_is_valid_and_composed(nav: NavigateConfig):
    from quadtrav.config import load_params

    assert navigate_config(load_params(ROOT / "params.yaml")) == nav
    assert nav.sources == ["none", "geometric", "baseline", "improved"]
    with pytest.raises(QuadtravError, match=r"navigate\.episodes\.max_distance_m"):
        check(dataclasses.replace(nav, episodes=dataclasses.replace(
            nav.episodes, max_distance_m=1.0)))


def test_occupancy_marks_the_wall_and_the_edge(nav: NavigateConfig):
    grid = occupancy(walled(), nav.episodes)
    assert not grid.free[grid.cell_of(4.0, 3.0)]  # on the wall
    assert not grid.free[grid.cell_of(4.25, 3.0)]  # beside it: the footprint is inflated
    assert grid.free[grid.cell_of(2.0, 3.0)] and grid.free[grid.cell_of(6.0, 3.0)]
    assert not grid.free[grid.cell_of(0.5, 3.0)]  # within the edge margin
    assert grid.labels[grid.cell_of(2.0, 3.0)] == grid.labels[grid.cell_of(6.0, 3.0)]
    slope = Heightmap(np.tile(np.arange(161) * RES * np.tan(np.radians(30)), (161, 1)), RES)
    assert not occupancy(slope, nav.episodes).free.any()  # 30 degrees: too steep


def test_episodes_are_seeded_free_connected_and_in_range(nav: NavigateConfig):
    cfg = nav.episodes
    heightmap = walled()
    episodes = sample_episodes(heightmap, cfg, 6, seed=0, map_seed=3)
    assert len(episodes) == 6
    assert episodes == sample_episodes(heightmap, cfg, 6, seed=0, map_seed=3)
    assert episodes != sample_episodes(heightmap, cfg, 6, seed=1, map_seed=3)
    grid = occupancy(heightmap, cfg)
    for e in episodes:
        start, goal = grid.cell_of(*e.start[:2]), grid.cell_of(*e.goal)
        assert grid.free[start] and grid.free[goal]
        assert grid.labels[start] == grid.labels[goal]
        assert cfg.min_distance_m <= e.straight_m <= cfg.max_distance_m
        assert e.straight_m == pytest.approx(np.hypot(e.goal[0] - e.start[0],
                                                      e.goal[1] - e.start[1]))
        assert e.start[2] == pytest.approx(np.arctan2(e.goal[1] - e.start[1],
                                                      e.goal[0] - e.start[0]))
        assert e.straight_m <= e.geodesic_m < np.inf
        assert e.crosses == grid.crosses(e.start[:2], e.goal)
    assert all(e.crosses for e in episodes)  # pairs with something to go around come first
    assert any(e.geodesic_m > 1.1 * e.straight_m for e in episodes)


def test_no_pair_across_a_wall_that_splits_the_map(nav: NavigateConfig):
    cfg = dataclasses.replace(nav.episodes, min_distance_m=1.0)
    for e in sample_episodes(split(), cfg, 8, seed=0):
        assert (e.start[0] < 4.0) == (e.goal[0] < 4.0)


def test_geodesic_of_a_clear_line_is_nearly_straight(nav: NavigateConfig):
    n = 161
    grid = occupancy(Heightmap(np.zeros((n, n)), RES), nav.episodes)
    distance = grid.geodesic((1.5, 1.5), np.array([[6.5, 2.5], [6.5, 6.5]]))
    assert distance == pytest.approx([np.hypot(5, 1), np.hypot(5, 5)], rel=0.03)


def test_episode_config_schema_is_complete():
    fields = {f.name for f in dataclasses.fields(EpisodeConfig)}
    assert fields == set(OmegaConf.load(ROOT / "conf/navigate/default.yaml").episodes)


def test_distance_to_go_follows_the_way_round_the_wall(nav: NavigateConfig):
    grid = occupancy(walled(), nav.episodes)
    to_go = DistanceToGo(grid, (6.0, 3.0))
    # beside the wall's far end from the goal: the way round is longer than the line
    behind = to_go(2.0, 3.0)
    assert behind > np.hypot(4.0, 0.0) + 1.0
    # walking up along the wall toward its open end is progress though the line grows
    along = to_go(2.0, 6.5)  # farther from the goal in a straight line (5.3 m against 4)
    assert along < behind
    assert to_go(6.0, 3.0) == pytest.approx(0.0, abs=1e-9)
    # off the free cells (on the wall): the nearest connected cell plus the offset
    on_wall = to_go(4.0, 3.0)
    assert np.isfinite(on_wall) and on_wall > 0
