"""Closed-loop navigation with the MuJoCo quadruped, and the navigate stage.

The obstacle test's cost map comes from the geometric baseline (quadtrav.evaluate.geometric,
critical slope 25 degrees and step 0.20 m: the robot's envelope), not a CNN trained in the
test: training the improved CNN to a usable map took minutes on this machine's 2 busy
cores, far beyond a test's budget. The planner and closed loop treat every map alike.
"""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from omegaconf import OmegaConf

from quadtrav.atomic import write_json
from quadtrav.config import compose, params_text
from quadtrav.dataset.config import PatchConfig
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.geometric import GeometricClassifier
from quadtrav.heightmap import Heightmap
from quadtrav.maps.compute import traversability_map
from quadtrav.maps.format import TraversabilityMap, headings_of
from quadtrav.navigate.closed_loop import Guide, Limits, navigate_terrain
from quadtrav.navigate.dwa_config import dwa_config
from quadtrav.navigate.episodes import Episode
from quadtrav.robot import RobotConfig
from tests.conftest import assert_one_line_error, run_module

RES = 0.05


@pytest.fixture(scope="module")
def composed():
    return compose()


def wall_terrain(size_m: float = 8.0) -> Heightmap:
    """Flat, with a 0.5 m high, 0.3 m thick wall across the line y = 4 at x = 4, 2.4 m
    long: the robot (steps up to 0.20 m) cannot climb it."""
    n = int(round(size_m / RES)) + 1
    x, y = np.meshgrid(np.arange(n) * RES, np.arange(n) * RES)
    heights = np.where((np.abs(x - 4.0) < 0.15) & (np.abs(y - 4.0) < 1.2), 0.5, 0.0)
    return Heightmap(heights, RES, {"name": "wall", "seed": 1})


def geometric_map(heightmap: Heightmap) -> TraversabilityMap:
    classifier = GeometricClassifier(slope_rad=float(np.radians(25.0)), step_m=0.2)
    return traversability_map(heightmap, classifier, PatchConfig(), headings=16, stride=5)


def test_guide_goes_around_a_blocked_band():
    coords = 0.25 * np.arange(33)
    gx, gy = np.meshgrid(coords, coords)
    free = np.where((np.abs(gx - 4.0) < 0.4) & (gy < 6.0), 0.0, 1.0)
    trav = TraversabilityMap.grid(np.broadcast_to(free, (4, 33, 33)), coords, coords,
                             headings_of(4))
    guide = Guide(trav, (7.0, 2.0), 0.5, 1.5)
    x, y = guide.waypoint(1.0, 2.0)
    assert np.hypot(x - 1.0, y - 2.0) == pytest.approx(1.5, abs=0.3)
    assert y > 2.5  # heads up toward the wall's open end, not straight at the goal
    assert guide.waypoint(6.5, 2.0) == (7.0, 2.0)  # within the lookahead: the goal


def test_cost_map_reaches_the_goal_where_goal_only_does_not(composed):
    robot = RobotConfig.from_dict(dict(OmegaConf.to_container(composed.robot)))
    dwa = dwa_config(composed)
    heightmap = wall_terrain()
    trav = geometric_map(heightmap)
    episode = Episode((1.5, 4.0, 0.0), (6.5, 4.0), 5.0, 5.0, True)
    blind, mapped = navigate_terrain(heightmap, robot, dwa, Limits(40.0, 10.0, 0.25),
                                     [episode, episode], [None, trav])
    assert blind.outcome in ("fell", "stuck"), blind
    assert blind.final_distance_m > 2.0
    assert mapped.outcome == "success", mapped
    assert mapped.final_distance_m <= dwa.goal_tolerance
    assert np.abs(mapped.trajectory[:, 1] - 4.0).max() > 1.2  # it went round the wall
    assert mapped.path_m > 5.0 and mapped.time_s < 40.0
    assert 5.0 < mapped.path_m < 12.0


# ---- the stage ----

def tiny_nav_project(root: Path) -> Path:
    """A project with one small test terrain, its maps written directly, short episodes."""
    cfg = compose()
    cfg.navigate.episodes_per_terrain = 1
    cfg.navigate.timeout_s = 6.0
    cfg.navigate.workers = 1
    cfg.navigate.sources = ["none", "geometric"]
    cfg.navigate.episodes.min_distance_m = 2.0
    cfg.navigate.episodes.max_distance_m = 3.0
    cfg.navigate.tune.reject_below = []  # no tuning here: test_stage_tunes_on_val does it
    cfg.navigate.tune.risk_gain = []
    (root / "params.yaml").write_text(params_text(cfg))
    n = int(round(6.0 / RES)) + 1
    heightmap = Heightmap(np.zeros((n, n)), RES, {"name": "test-000-flat", "seed": 2})
    heightmap.save(root / "data/terrains/test/test-000-flat.npz")
    coords = 0.5 * np.arange(13)
    trav = TraversabilityMap.grid(np.ones((4, 13, 13)), coords, coords, headings_of(4), "geometric")
    trav.save(root / "data/maps/geometric/test-000-flat.npz")
    identity = {"scores": [0.0, 1.0], "probabilities": [0.0, 1.0]}
    write_json(root / "data/calibration/calibration.json",
               {"set": "val", "classifiers": {"geometric": identity}})
    return root


@pytest.mark.slow
def test_stage_writes_metrics_per_source(tmp_path: Path):
    root = tiny_nav_project(tmp_path)
    result = run_module("quadtrav.navigate", cwd=root)
    assert result.returncode == 0, result.stderr[-3000:]
    summary = json.loads((root / "reports/navigation.json").read_text())
    assert set(summary["sources"]) == {"none", "geometric"}
    for stats in summary["sources"].values():
        assert stats["episodes"] == 1
        assert 0.0 <= stats["success_rate"] <= 1.0 and 0.0 <= stats["spl"] <= 1.0
        assert stats["success_ci95_low"] <= stats["success_rate"] <= stats["success_ci95_high"]
        assert {"falls", "stuck", "timeouts", "time_to_goal_s", "path_ratio"} <= set(stats)
    assert "| geometric |" in (root / "reports/navigation.md").read_text()
    assert (root / "reports/navigation/test-000-flat.png").is_file()
    assert "| none |" in result.stdout
    rows = list(csv.DictReader((root / "data/navigation/episodes.csv").open()))
    assert [(r["source"], r["terrain"], r["episode"]) for r in rows] == [
        ("none", "test-000-flat", "0"), ("geometric", "test-000-flat", "0")]
    assert rows[0]["start_x"] == rows[1]["start_x"] and rows[0]["goal_y"] == rows[1]["goal_y"]
    (pair,) = summary["comparisons"]
    assert (pair["first"], pair["second"], pair["episodes"]) == ("geometric", "none", 1)
    assert "McNemar" in (root / "reports/navigation.md").read_text()


@pytest.mark.slow
def test_stage_tunes_on_val_and_uses_the_choice_on_test(tmp_path: Path):
    root = tiny_nav_project(tmp_path)
    params = yaml.safe_load((root / "params.yaml").read_text())
    params["navigate"]["tune"] = {"set": "val", "reject_below": [0.5, 0.99],
                                  "risk_gain": [0.0]}
    (root / "params.yaml").write_text(yaml.safe_dump(params))
    (root / "data/terrains/val").mkdir()
    shutil.copy(root / "data/terrains/test/test-000-flat.npz",
                root / "data/terrains/val/val-000-flat.npz")
    shutil.copy(root / "data/maps/geometric/test-000-flat.npz",
                root / "data/maps/geometric/val-000-flat.npz")
    # the val map: P = 0.9 everywhere, so reject_below 0.99 blocks every move
    trav = TraversabilityMap.load(root / "data/maps/geometric/val-000-flat.npz")
    trav.with_prob(np.full_like(trav.prob, 0.9)).save(root / "data/maps/geometric/val-000-flat.npz")
    result = run_module("quadtrav.navigate", cwd=root)
    assert result.returncode == 0, result.stderr[-3000:]
    summary = json.loads((root / "reports/navigation.json").read_text())
    rows = summary["tuning"]["candidates"]
    assert [row["reject_below"] for row in rows] == [0.5, 0.99]
    assert rows[1]["success_rate"] == 0.0  # nothing admissible: it never got there
    assert summary["tuning"]["chosen"] == 0 and summary["planner"]["reject_below"] == 0.5
    tuned = list(csv.DictReader((root / "data/navigation/tuning.csv").open()))
    assert {r["terrain"] for r in tuned} == {"val-000-flat"}
    assert {r["setting"] for r in tuned} == {"0", "1"}
    assert "chosen on `val`" in (root / "reports/navigation.md").read_text()


def test_missing_calibration_is_one_clear_error(tmp_path: Path):
    root = tiny_nav_project(tmp_path)
    (root / "data/calibration/calibration.json").unlink()
    result = run_module("quadtrav.navigate", cwd=root)
    assert_one_line_error(result, "data/calibration/calibration.json", "dvc repro calibrate")


def test_missing_map_is_one_clear_error(tmp_path: Path):
    root = tiny_nav_project(tmp_path)
    shutil.rmtree(root / "data/maps/geometric")
    result = run_module("quadtrav.navigate", cwd=root)
    assert_one_line_error(result, "data/maps/geometric/test-000-flat.npz", "dvc repro maps")


def test_unknown_key_is_named(tmp_path: Path):
    from quadtrav.navigate.stage import run

    root = tiny_nav_project(tmp_path)
    params = yaml.safe_load((root / "params.yaml").read_text())
    params["navigate"]["episodez"] = 1
    (root / "params.yaml").write_text(yaml.safe_dump(params))
    with pytest.raises(QuadtravError, match=r"navigate\.episodez"):
        run(root / "params.yaml", terrains_dir=root / "data/terrains",
            maps_dir=root / "data/maps")


def pit_map(x: float, y: float, radius: float) -> tuple[TraversabilityMap, np.ndarray]:
    """An 8 x 8 m map at 0.25 m, P = 1 but 0 within ``radius`` of (x, y); and its coords."""
    coords = 0.25 * np.arange(33)
    gx, gy = np.meshgrid(coords, coords)
    free = np.where(np.hypot(gx - x, gy - y) < radius, 0.0, 1.0)
    return TraversabilityMap.grid(np.broadcast_to(free, (4, 33, 33)), coords, coords,
                             headings_of(4)), coords


def test_guide_moves_a_blocked_goal_to_the_nearest_passable_cell():
    trav, coords = pit_map(6.0, 6.0, 0.6)  # the goal sits in a pit
    free = trav.prob[0]
    guide = Guide(trav, (6.0, 6.0), 0.5, 1.5)
    assert guide.stats.goal_snapped
    ny, nx = guide.shape
    cell = guide.goal_cell
    snapped = (coords[cell % nx], coords[cell // nx])
    assert free[cell // nx, cell % nx] == 1.0
    assert np.hypot(snapped[0] - 6.0, snapped[1] - 6.0) < 0.9  # the pit's rim, not far off
    x, y = guide.waypoint(1.0, 1.0)
    assert np.isfinite(guide.cost[guide._cell(x, y)])  # a path exists: no fallback
    assert guide.stats.fallback_periods == 0


def test_guide_follows_the_nearest_cell_with_a_path_from_a_blocked_one():
    trav, _ = pit_map(2.0, 2.0, 0.5)  # the robot stands in a pit
    guide = Guide(trav, (7.0, 7.0), 0.5, 1.5)
    x, y = guide.waypoint(2.0, 2.0)
    assert guide.stats.snapped_periods == 1 and guide.stats.fallback_periods == 0
    assert (x, y) != (7.0, 7.0) and x > 2.0 and y > 2.0  # along the path, toward the goal


def test_closed_loop_windows_start_from_the_last_command(monkeypatch):
    """The planner is asked from the command it gave, never the trot's noisy measured
    velocity (which on flat ground swings by more than the window's half-width)."""
    import quadtrav.navigate.closed_loop as closed_loop

    asked, given = [], []
    real_plan = closed_loop.plan

    def recording_plan(state, target, dwa, trav):
        asked.append(state[3:])
        step = real_plan(state, target, dwa, trav)
        given.append((step.v, step.w))
        return step

    monkeypatch.setattr(closed_loop, "plan", recording_plan)
    cfg = compose()
    n = int(round(6.0 / RES)) + 1
    heightmap = Heightmap(np.zeros((n, n)), RES, {"name": "flat", "seed": 1})
    episode = Episode(start=(1.5, 3.0, 0.0), goal=(4.5, 3.0), straight_m=3.0, geodesic_m=3.0,
                      crosses=False)
    navigate_terrain(heightmap, RobotConfig.from_dict(OmegaConf.to_object(cfg.robot)),
                     dwa_config(cfg), Limits(3.0, 15.0, 0.25), [episode], [None])
    assert len(asked) > 10
    assert asked[0] == (0.0, 0.0)  # standing still at the start
    assert asked[1:] == given[:-1]
