"""`quadtrav plan`: one route on any heightmap, planned by the DWA and walked by the
simulated robot; reached on open ground, not through a wall; bad points refused."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from quadtrav.atomic import write_json
from quadtrav.evaluate.geometric import GeometricClassifier
from quadtrav.heightmap import Heightmap
from tests.conftest import ROOT, assert_one_line_error, run_module


@pytest.fixture
def project(tmp_path: Path) -> Path:
    """Params with short episode limits, the geometric baseline's fit, and two 6 x 4 m
    heightmaps at 0.05 m: flat, and flat with a 0.5 m wall across it at x = 3 m."""
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["navigate"].update(timeout_s=25.0, stuck_window_s=6.0)
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    write_json(tmp_path / "data" / "evaluation" / "geometric.json",
               GeometricClassifier().to_dict())
    flat = np.zeros((81, 121))
    Heightmap(flat, 0.05, {"name": "flat"}).save(tmp_path / "flat.npz")
    walled = flat.copy()
    walled[:, 58:63] = 0.5
    Heightmap(walled, 0.05, {"name": "walled"}).save(tmp_path / "walled.npz")
    return tmp_path


def plan(project: Path, name: str, *args: str):
    return run_module("quadtrav.cli", "plan", str(project / f"{name}.npz"), "--out",
                      str(project / "out"), "--params", str(project / "params.yaml"), *args,
                      cwd=project)


def test_on_open_ground_the_route_reaches_its_goal(project):
    result = plan(project, "flat", "--start", "1.2,2", "--goal", "4.8,2.2", "--source",
                  "geometric", "--gif")
    assert result.returncode == 0, result.stderr
    walked = json.loads((project / "out" / "flat.json").read_text())
    assert walked["outcome"] == "success" and walked["reached"]
    assert walked["source"] == "geometric" and walked["calibration"].startswith("raw")
    tolerance = yaml.safe_load((project / "params.yaml").read_text())["dwa"]["goal_tolerance"]
    end = np.array(walked["trajectory"][-1])
    assert np.hypot(*(end - [4.8, 2.2])) <= tolerance + 1e-3  # it walked there
    assert walked["path_m"] >= walked["straight_m"] - tolerance
    for suffix, magic in ((".png", b"\x89PNG"), (".gif", b"GIF8")):
        assert (project / "out" / f"flat{suffix}").read_bytes()[:4] == magic
    assert result.stdout.startswith("flat: success after ")


def test_a_wall_across_the_way_stops_the_route(project):
    result = plan(project, "walled", "--start", "1.2,2", "--goal", "4.8,2", "--source", "none")
    assert result.returncode == 0, result.stderr
    walked = json.loads((project / "out" / "walled.json").read_text())
    assert not walked["reached"] and walked["outcome"] in {"stuck", "fell", "timeout"}
    assert walked["crosses"] and walked["geodesic_m"] is None  # no free way round
    assert max(x for x, _ in walked["trajectory"]) < 3.0  # never past the wall
    assert (project / "out" / "walled.png").is_file()


@pytest.mark.parametrize(("args", "fragments"), [
    (["--start", "0.2,2", "--goal", "4.8,2"], ("--start", "off the map")),
    (["--start", "1.2,2", "--goal", "9,2"], ("--goal", "off the map")),
    (["--start", "3,2", "--goal", "4.8,2"], ("--start", "obstacle")),
    (["--start", "1.2", "--goal", "4.8,2"], ("--start", "is not X,Y")),
    (["--start", "1.2,2", "--goal", "4.8,2", "--source", "missing.ckpt"],
     ("missing.ckpt", "no such checkpoint")),
])
def test_bad_points_or_sources_are_one_error_line_and_exit_2(project, args, fragments):
    result = plan(project, "walled", *args)
    assert result.returncode == 2
    assert_one_line_error(result, *fragments)
    assert not (project / "out").exists()
