"""``quadtrav evaluate-heightmap``: an imported heightmap through rollouts, labels, metrics
and maps, in a tiny project folder (short rollouts, a random-weight CNN, a default
geometric baseline)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from omegaconf import OmegaConf
from tqdm import TqdmWarning
from typer.testing import CliRunner

from quadtrav.atomic import write_json
from quadtrav.cli import app
from quadtrav.config import compose
from quadtrav.dataset.records import PatchSet
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.geometric import GeometricClassifier
from quadtrav.evaluate.heightmap_eval import evaluate_heightmaps, load_setup, stored_calibration
from quadtrav.maps.format import TraversabilityMap
from quadtrav.rollouts.records import TerrainRollouts
from quadtrav.terrain.importer import import_to
from quadtrav.train.checkpoint import save_checkpoint
from quadtrav.train.config import model_config
from quadtrav.train.model import build_cnn
from tests.conftest import assert_one_line_error, run_module, tiny_params

ROLLOUTS = {"trials_per_map": 8, "max_trials_per_map": 8, "simulated_s_per_map": 0.0, "repeats": 1,
            "duration_s": 4.0, "batch_size": 8}
"""Eight 4 s trials, one walk each: labeled samples of both classes on the map below."""
WINDOW_S = float(compose().dataset.label.window_s)
CALIBRATION = {"flat_advancement_m": round(0.4382 * WINDOW_S, 4), "flat_speed_mps": 0.4382,
               "commanded_speed_mps": 0.45, "window_s": WINDOW_S}
"""The dataset stage's calibration report, for the configured label window."""
FAST = ["--set", "evaluate.maps.headings=4", "--model", "baseline", "--no-progress"]


@pytest.fixture
def project(tmp_path: Path) -> Path:
    """A project folder: params, the dataset stage's calibration report, a geometric
    baseline file, a random-weight ``baseline`` checkpoint and an imported heightmap."""
    root = tmp_path / "project"
    root.mkdir()
    text = tiny_params(**ROLLOUTS)
    (root / "params.yaml").write_text(text)
    write_json(root / "reports" / "dataset.json", {"calibration": CALIBRATION})
    write_json(root / "data" / "evaluation" / "geometric.json", GeometricClassifier().to_dict())
    cfg = OmegaConf.create(yaml.safe_load(text))
    arch = model_config(cfg, "baseline").architecture()
    assert arch["patch_size"] == cfg.dataset.patch.size
    torch.manual_seed(0)
    net = build_cnn(arch)
    save_checkpoint(root / "data" / "models" / "baseline" / "best.ckpt", net, net.state_dict(),
                    {"model": "baseline"})
    heights = np.zeros((41, 41))  # 4 x 4 m at 0.1 m: flat, and a 0.2 m box across it
    heights[:, 23:26] = 0.2
    np.save(root / "box.npy", heights)
    import_to(root / "box.npy", root / "box.npz", resolution=0.1)
    return root


def invoke(project: Path, *args: str):
    return CliRunner().invoke(app, ["evaluate-heightmap", str(project / "box.npz"),
                                    "--out", str(project / "out"), *args])


def test_end_to_end_writes_every_output_deterministically(project, monkeypatch):
    monkeypatch.chdir(project)
    result = invoke(project, *FAST)
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert len(lines) == 2 and lines[0].startswith("box: geometric: accuracy ")
    assert lines[1].startswith("box: baseline: accuracy ") and "samples" in lines[1]

    folder = project / "out" / "box"
    names = ["rollouts.npz", "patches.npz", "metrics.json", "maps.png",
             "geometric_confusion.png", "baseline_confusion.png", "maps/geometric.npz",
             "maps/baseline.npz"]
    assert all((folder / name).is_file() for name in names)
    report = json.loads((folder / "metrics.json").read_text())
    assert report["calibration_source"] == "reports/dataset.json"
    assert report["flat_advancement_m"] == CALIBRATION["flat_advancement_m"]
    assert report["ci95_bootstrap"]["over"] == "starts"
    assert set(report["classifiers"]) == {"geometric", "baseline"}
    patches = PatchSet.load(folder / "patches.npz")
    assert report["samples"] == len(patches) > 0
    assert 0 < patches.label.sum() < len(patches)  # both classes: the AUC is defined
    for row in report["classifiers"].values():
        assert row["samples"] == len(patches)
        assert 0 <= row["accuracy"] <= 1 and 0 <= row["fpr"] <= 1 and 0 <= row["auc"] <= 1
        assert row["ci95"]["accuracy"]["low"] <= row["accuracy"] <= \
            row["ci95"]["accuracy"]["high"]
    tmap = TraversabilityMap.load(folder / "maps" / "baseline.npz")
    assert tmap.headings == 4 and tmap.meta["terrain"] == "box"
    assert tmap.meta["method"] == "dense"  # the random-weight baseline: zero-sum kernels
    assert tmap.to_grid().prob.shape[1:] == (17, 17)  # 4 m at 0.25 m (stride 5 x 0.05 m)
    rollouts = TerrainRollouts.load(folder / "rollouts.npz")
    assert rollouts.n_trials == ROLLOUTS["trials_per_map"] and rollouts.meta["map"] == "box"

    first = {name: (folder / name).read_bytes() for name in names[:3]}
    rerun = invoke(project, *FAST[:-1])  # with progress: the rollouts file is kept
    assert rerun.exit_code == 0, rerun.output
    assert "rollouts kept" in rerun.stderr
    assert (folder / "rollouts.npz").read_bytes() == first["rollouts.npz"]
    for path in folder.rglob("*"):
        if path.is_file():
            path.unlink()
    again = invoke(project, *FAST)  # simulated afresh: the same bytes
    assert again.exit_code == 0, again.output
    assert {name: (folder / name).read_bytes() for name in names[:3]} == first


def test_undersampling_leaves_the_evaluated_heightmap_as_it_is(project, monkeypatch):
    """``dataset.balance=undersample`` is for training sets: the heightmap's patches, which
    are evaluated on, keep their natural class balance."""
    monkeypatch.chdir(project)
    folder = project / "out" / "box"
    assert invoke(project, *FAST).exit_code == 0
    natural = PatchSet.load(folder / "patches.npz")
    result = invoke(project, *FAST, "--set", "dataset.balance=undersample")
    assert result.exit_code == 0, result.output
    patches = PatchSet.load(folder / "patches.npz")
    np.testing.assert_array_equal(patches.label, natural.label)  # every sample, as it was
    assert patches.meta["balance"] == "none" and patches.traversable_share != 0.5
    assert json.loads((folder / "metrics.json").read_text())["samples"] == len(natural)


def test_a_walk_past_its_simulated_time_budget_finishes_with_its_bar(project, monkeypatch):
    """The rollouts bar counts simulated seconds against a budget that the last trials can
    pass (three 4 s trials are started for a 10 s budget): the bar grows with the work, the
    walk is kept and the run ends cleanly, with progress shown. Every update redraws the bar
    (``TQDM_MININTERVAL=0``) and any warning of tqdm's is an error, so an overshoot fails
    here on every run, not on a slow machine only."""
    monkeypatch.chdir(project)
    monkeypatch.setenv("TQDM_MININTERVAL", "0")
    with warnings.catch_warnings():
        warnings.simplefilter("error", TqdmWarning)
        result = invoke(project, *FAST[:-1], "--set", "rollouts.trials_per_map=2",
                        "--set", "rollouts.simulated_s_per_map=10.0")
    assert result.exit_code == 0, result.output
    walked = TerrainRollouts.load(project / "out" / "box" / "rollouts.npz")
    bars = [line for line in result.stderr.replace("\r", "\n").splitlines()
            if line.startswith("rollouts box:")]
    final = bars[-1].split("|")[-1].split("sim-s")[0].strip()
    n, total = (float(x) for x in final.split("/"))
    assert n == total > 10.0  # the work passed the estimate; the bar says how far
    assert walked.n_trials >= 2


def test_a_file_that_is_no_heightmap_is_one_error_line(project):
    notes = project / "notes.npz"
    notes.write_text("not a heightmap")
    result = run_module("quadtrav.cli", "evaluate-heightmap", str(notes), "--out",
                        str(project / "out"), cwd=project)
    assert_one_line_error(result, "notes.npz", "cannot read heightmap",
                          "quadtrav import-heightmap")
    assert not (project / "out").exists()


def test_a_heightmap_too_small_for_the_robot_is_refused(project, monkeypatch):
    monkeypatch.chdir(project)
    import_to(project / "box.npy", project / "tiny.npz", resolution=0.04)  # 1.6 x 1.6 m
    with pytest.raises(QuadtravError, match=r"tiny.npz: .*too small for the robot.*"
                                            r"rollouts.start_margin_m"):
        evaluate_heightmaps([project / "tiny.npz"], project / "out", models=["baseline"])
    assert not (project / "out").exists()


def test_a_missing_classifier_names_the_stage_that_makes_it(project, monkeypatch):
    monkeypatch.chdir(project)
    with pytest.raises(QuadtravError, match=r"improved/best.ckpt: missing \(run `dvc repro "
                                            r"train@improved`\)"):
        evaluate_heightmaps([project / "box.npz"], project / "out")  # evaluate.models
    (project / "data" / "evaluation" / "geometric.json").unlink()
    with pytest.raises(QuadtravError, match=r"geometric.json: missing \(run `dvc repro "
                                            r"evaluate`\)"):
        evaluate_heightmaps([project / "box.npz"], project / "out", models=["baseline"])
    assert not (project / "out").exists()


def test_the_stored_calibration_is_used_only_where_it_applies(project):
    report = project / "reports" / "dataset.json"
    setup = load_setup(project / "params.yaml", [], None)
    assert stored_calibration(report, setup, [])["flat_advancement_m"] == \
        CALIBRATION["flat_advancement_m"]
    assert stored_calibration(report, setup, ["rollouts.trials_per_map=2"]) is not None
    for override in ("robot.gait.period=0.7", "rollouts.end.max_tilt_deg=45",
                     "dataset.label.window_s=1.5", "dataset.calibration.robots=2"):
        assert stored_calibration(report, setup, [override]) is None, override
    assert stored_calibration(project / "missing.json", setup, []) is None
    slower = load_setup(project / "params.yaml", ["rollouts.speed_mps=0.3"], None)
    assert stored_calibration(report, slower, []) is None
