"""The robots compared on val: each controller walks and labels the set in folders of its
own, through the rollouts and dataset stages' code; the choice follows its rule."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from quadtrav.config import load_params, section
from quadtrav.robot_compare.config import robot_compare_config
from quadtrav.robot_compare.stage import choose
from quadtrav.rollouts import stage as rollouts_stage
from quadtrav.rollouts.config import RolloutsConfig
from quadtrav.rollouts.records import TerrainRollouts

from ..conftest import ROOT, assert_one_line_error, run_module


@pytest.fixture
def project(tiny_rollouts: Path, tmp_path: Path) -> Path:
    root = tmp_path / "project"
    shutil.copytree(tiny_rollouts, root)
    return root


SHORT_CALIBRATION = ("dataset.calibration.robots=2", "dataset.calibration.duration_s=4.0",
                     "ceiling.poses=16", "ceiling.repeats=3",
                     "ceiling.approach_m=0.6")  # and a small probe (tiny maps)
# the robots of the default config but one span less (tiny maps: [0.8, 1]; a harder span),
# the harder one with a setting of its own
HARDER = ("robot_compare.robots={blind: {controller: blind}, perceptive: {controller: "
          "perceptive}, perceptive-harder: {controller: perceptive, difficulty: [0.9, 1.0], "
          "settings: [perception.clearance_m=0.12]}}",)


def walked_as(project: Path, robot_dir: str, overrides: list[str]) -> bool:
    """Whether every val file of a compared robot was walked with exactly the pipeline's
    config under ``overrides`` (the rollouts stage's own hash of it)."""
    loaded = load_params(project / "params.yaml", overrides)
    cfg = section(loaded, "rollouts", RolloutsConfig)
    members, files = rollouts_stage.terrains_of(
        ["val"], project / f"data/robot_compare/{robot_dir}/terrains")
    walks = rollouts_stage.walk_configs(cfg, members)
    robot = rollouts_stage.robot_config(loaded, project / "params.yaml")
    code = rollouts_stage.code_hash()
    return all(rollouts_stage.walked_with(
        project / f"data/robot_compare/{robot_dir}/rollouts/{name}.npz")
        == rollouts_stage.config_hash(path, robot, walks[name], code)
        for name, path in files.items())


def test_each_robot_walks_and_labels_val_and_the_blind_one_as_the_pipeline_does(project):
    result = run_module("quadtrav.robot_compare", *SHORT_CALIBRATION, *HARDER, cwd=project)
    assert result.returncode == 0, result.stderr
    report = json.loads((project / "reports/robot_compare/comparison.json").read_text())
    assert report["set"] == "val"
    assert [(r["robot"], r["controller"], r["difficulty"]) for r in report["robots"]] == [
        ("blind", "blind", [0.8, 1.0]), ("perceptive", "perceptive", [0.8, 1.0]),
        ("perceptive-harder", "perceptive, perception.clearance_m=0.12", [0.9, 1.0])]
    val = [entry["name"] for entry in
           json.loads((project / "data/terrains/index.json").read_text())["val"]]
    for row in report["robots"]:
        out = project / "reports/robot_compare" / row["robot"]
        rollouts = json.loads((out / "rollouts.json").read_text())
        assert set(rollouts["sets"]) == {"val"}  # the one set, nothing else walked
        assert row["falls"]["fell"] == rollouts["sets"]["val"]["end_reasons"]["fell"]
        assert row["falls"]["trials"] == rollouts["sets"]["val"]["trials"] == sum(
            f["trials"] for f in row["falls"]["families"].values())
        assert set(json.loads((out / "dataset.json").read_text())["sets"]) == {"val"}
        assert 0.0 <= row["traversable_share"] <= 1.0 and row["samples"] > 0
        assert (project / f"data/robot_compare/{row['robot']}/datasets/val.npz").is_file()
    # the blind robot's walks are the pipeline's own rollouts of val, sample for sample; the
    # perceptive robot's are its own
    for name in val:
        blind, perceptive = (TerrainRollouts.load(
            project / f"data/robot_compare/{c}/rollouts/{name}.npz").arrays()
            for c in ("blind", "perceptive"))
        pipeline = TerrainRollouts.load(project / f"data/rollouts/{name}.npz").arrays()
        for key, array in pipeline.items():
            np.testing.assert_array_equal(blind[key], array, err_msg=key)
        assert not np.array_equal(perceptive["pose"], blind["pose"])
    # a robot with a difficulty of its own walks the set's maps regenerated at it: the same
    # seeds and families, other heights
    own = json.loads((project / "data/robot_compare/perceptive-harder/terrains/index.json")
                     .read_text())["val"]
    pipeline_val = json.loads((project / "data/terrains/index.json").read_text())["val"]
    assert [(m["seed"], m["family"]) for m in own] == [
        (m["seed"], m["family"]) for m in pipeline_val]
    assert all(0.9 <= m["difficulty"] <= 1.0 for m in own)
    # and its settings are those it walked with
    harder = ["robot.perception.controller=perceptive", "terrain.difficulty=[0.9,1.0]"]
    assert walked_as(project, "perceptive-harder", [*harder, "robot.perception.clearance_m=0.12"])
    assert not walked_as(project, "perceptive-harder", harder)
    # each robot walked the approach probe of val, from its own patches
    for row in report["robots"]:
        walked = row["probe"]
        assert walked == json.loads(
            (project / f"reports/robot_compare/{row['robot']}/probe.json").read_text())
        assert walked["set"] == "val" and walked["repeats"] == 3
        assert 0 < walked["reached_poses"] <= walked["poses"] <= 16
        assert 0.5 <= walked["ceiling"] <= 1.0 and 0.0 <= walked["d"] <= 0.5
        assert walked["ceiling_interval"][0] <= walked["ceiling"] <= walked["ceiling_interval"][1]
        assert sum(f["poses"] for f in walked["families"].values()) == walked["poses"]
    choice = report["choice"]
    assert choice == choose(report["robots"], [0.35, 0.70])
    table = (project / "reports/robot_compare/comparison.md").read_text()
    assert "| blind |" in table and "| perceptive |" in table and "Chosen on val" in table
    assert (project / "reports/robot_compare/comparison.png").stat().st_size > 10_000

    # a second run resumes: nothing walked again
    again = run_module("quadtrav.robot_compare", *SHORT_CALIBRATION, *HARDER, cwd=project)
    assert again.returncode == 0, again.stderr
    assert again.stdout.count(f"{len(val)} already done, 0 to walk") == 3, again.stdout
    assert again.stdout.count("terrains done before, 0 to walk") == 3, again.stdout
    resumed = json.loads((project / "reports/robot_compare/comparison.json").read_text())

    def figures(walked: dict) -> dict:
        return {k: v for k, v in walked.items() if k not in ("simulated_s", "wall_s")}

    for first, second in zip(report["robots"], resumed["robots"], strict=True):
        assert figures(second["probe"]) == figures(first["probe"])
        assert second["probe"]["simulated_s"] == 0.0 < first["probe"]["simulated_s"]
    # a resumed run has no wall time for what it did not walk, so it states no speed
    assert all(r["sim_s_per_process_wall_s"] > 0 for r in report["robots"])
    assert [r["sim_s_per_process_wall_s"] for r in resumed["robots"]] == [None] * 3


def test_the_choice_is_the_lowest_d_among_robots_with_a_balance_in_range():
    def row(name, share, d):
        return {"robot": name, "traversable_share": share, "d_single": d}

    rows = [row("blind", 0.60, 0.10), row("perceptive", 0.75, 0.02), row("other", 0.50, 0.05)]
    assert choose(rows, [0.35, 0.70]) == {
        "rule": "natural traversable share in [0.35, 0.7], then the lowest single-walk d",
        "qualified": ["blind", "other"], "chosen": "other"}
    assert choose(rows, [0.80, 0.90])["chosen"] is None


def test_the_robots_given_are_the_robots_compared():
    """A robots mapping that leaves the default config's robots out compares only its own:
    nothing of a default is merged in."""
    cfg = load_params(ROOT / "params.yaml", ["robot_compare.robots={stiff: {controller: "
                                             "perceptive, settings: [gait.kp_height=80]}}"])
    compare = robot_compare_config(cfg)
    assert list(compare.robots) == ["stiff"]
    assert compare.robots["stiff"].settings == ["gait.kp_height=80"]


def test_choosing_on_the_test_set_and_a_robot_no_stage_can_walk_are_refused(project):
    result = run_module("quadtrav.robot_compare", "robot_compare.set=test", cwd=project)
    assert_one_line_error(result, "robot_compare.set", "held-out test set")
    result = run_module("quadtrav.robot_compare", "robot_compare.robots.blind.controller=sighted",
                        cwd=project)
    assert_one_line_error(result, "robot_compare.robots.blind.controller", "sighted")
    result = run_module("quadtrav.robot_compare",
                        "robot_compare.robots.perceptive-harder.difficulty=[0.9,0.5]", cwd=project)
    assert_one_line_error(result, "robot_compare.robots.perceptive-harder.difficulty",
                          "[low, high]")
    result = run_module("quadtrav.robot_compare", "robot_compare.robots={perceptive: "
                        "{controller: perceptive, settings: [perception.noise=0.02]}}",
                        cwd=project)
    assert_one_line_error(result, "robot_compare.robots.perceptive.settings",
                          "perception.noise")
    result = run_module("quadtrav.robot_compare", "robot_compare.robots={perceptive: "
                        "{controller: perceptive, settings: [robot.perception.noise_m]}}",
                        cwd=project)
    assert_one_line_error(result, "robot_compare.robots.perceptive.settings", "key=value")
