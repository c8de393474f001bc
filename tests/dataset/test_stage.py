"""The dataset stage on the tiny project: one file per set, splits by terrain, balance."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from quadtrav.config import compose, section
from quadtrav.dataset.config import DatasetConfig
from quadtrav.dataset.records import PatchSet

from ..conftest import assert_one_line_error, run_module


@pytest.fixture
def project(tiny_rollouts: Path, tmp_path: Path) -> Path:
    root = tmp_path / "project"
    shutil.copytree(tiny_rollouts, root)
    return root


def test_one_file_per_set_split_by_terrain(project: Path):
    result = run_module("quadtrav.dataset", cwd=project)
    assert result.returncode == 0, result.stderr
    index = json.loads((project / "data/terrains/index.json").read_text())
    report = json.loads((project / "reports/dataset.json").read_text())
    sets = {name: PatchSet.load(project / f"data/datasets/{name}.npz") for name in index}
    for name, patch_set in sets.items():
        assert patch_set.meta["terrains"] == [entry["name"] for entry in index[name]]
        assert patch_set.patches.shape[1:] == (32, 32)
        assert patch_set.patches.dtype == np.float16
        assert report["sets"][name]["samples"] == len(patch_set)
        assert report["sets"][name]["traversable_share"] == pytest.approx(
            patch_set.traversable_share, abs=1e-4)
    held_out = {t for name in ("val", "test") for t in sets[name].meta["terrains"]}
    for patch_set in sets.values():  # each sample points to its trial and start
        assert (patch_set.trial >= 0).all() and (patch_set.group >= 0).all()
    assert not held_out & set(sets["train60"].meta["terrains"])
    first12 = sets["train60"].meta["terrains"][:2]
    assert sets["train12"].meta["terrains"] == first12  # tiny: train12 is train60's first 2
    assert 0.3 < report["calibration"]["flat_speed_mps"] <= 0.45
    assert (project / "reports/dataset/examples.png").stat().st_size > 10_000
    # where d comes from: the split by falls in the window covers every pair once
    for repeatability in [report["repeatability"]] + [
            stats["repeatability"] for stats in report["sets"].values()]:
        split, single = repeatability["by_fall"], repeatability["single"]
        assert sum(part["pairs"] for part in split.values()) == single["pairs"]
        if not single["pairs"]:
            continue
        disagreeing = sum(round(part["d"] * part["pairs"]) for part in split.values()
                          if part["pairs"])
        assert disagreeing == round(single["d"] * single["pairs"])
        if disagreeing:
            assert sum(part["share_of_disagreements"] for part in split.values()) == \
                pytest.approx(1.0, abs=1e-3)
    assert report["repeatability"]["single"]["pairs"] > 0  # the tiny project walks repeats
    assert (project / "reports/dataset/repeatability.png").stat().st_size > 10_000


def test_undersampling_equalises_the_training_sets_only(project: Path):
    """``dataset.balance=undersample``: train60 and train12 (``dataset.train_sets``) come
    out 50/50; val and test, evaluated on, keep their natural share, byte for byte."""
    datasets, report_file = project / "data/datasets", project / "reports/dataset.json"
    result = run_module("quadtrav.dataset", cwd=project)
    assert result.returncode == 0, result.stderr
    natural = json.loads(report_file.read_text())
    for stats in natural["sets"].values():
        assert stats["undersampled"] is False
        assert stats["natural"] == {"samples": stats["samples"],
                                    "traversable_share": stats["traversable_share"]}
    held_out = {name: (datasets / f"{name}.npz").read_bytes() for name in ("val", "test")}

    result = run_module("quadtrav.dataset", "dataset.balance=undersample", cwd=project)
    assert result.returncode == 0, result.stderr
    report = json.loads(report_file.read_text())
    for name in ("train60", "train12"):
        patch_set, stats = PatchSet.load(datasets / f"{name}.npz"), report["sets"][name]
        assert patch_set.traversable_share == 0.5
        assert patch_set.meta["balance"] == "undersample"
        assert stats["undersampled"] is True and stats["traversable_share"] == 0.5
        assert stats["samples"] == len(patch_set) < stats["natural"]["samples"]
        assert stats["natural"] == natural["sets"][name]["natural"]
        assert f"{name} {len(patch_set)} (50% traversable, undersampled from " in result.stdout
    for name in ("val", "test"):
        patch_set, stats = PatchSet.load(datasets / f"{name}.npz"), report["sets"][name]
        assert (datasets / f"{name}.npz").read_bytes() == held_out[name]
        assert patch_set.meta["balance"] == "none" and patch_set.traversable_share != 0.5
        assert stats == natural["sets"][name] and stats["undersampled"] is False
    assert report["traversable_share"] == natural["traversable_share"]  # the labels' own


@pytest.mark.parametrize("overrides", [[], ["+profile=ci"]])
def test_every_set_trained_on_is_a_training_set(overrides):
    """What the models, the ablation cells and the experiment train on is undersampled
    when ``dataset.balance`` asks (conf/dataset/default.yaml keeps the list in step)."""
    cfg = compose(overrides)
    trained_on = {model.train_set for model in cfg.models.values()}
    trained_on |= {cell.train_set for cell in cfg.ablation.cells.values()}
    trained_on.add(cfg.model.train_set)
    train_sets = section(cfg, "dataset", DatasetConfig).train_sets
    assert trained_on <= set(train_sets)
    assert not {cfg.train.val_set, cfg.evaluate.test_set} & set(train_sets)


def test_undersamples_only_training_sets_and_only_when_asked():
    cfg = DatasetConfig(balance="undersample", train_sets=["train60"])
    assert cfg.undersamples("train60") and not cfg.undersamples("test")
    assert not DatasetConfig().undersamples("train60")


def test_bad_balance_is_named(project: Path):
    result = run_module("quadtrav.dataset", "dataset.balance=silent", cwd=project)
    assert_one_line_error(result, "dataset.balance", "'none' or 'undersample'")


def test_bad_heights_are_named(project: Path):
    result = run_module("quadtrav.dataset", "dataset.patch.heights=scaled", cwd=project)
    assert_one_line_error(result, "dataset.patch.heights",
                          "must be one of base, mean, standard, got 'scaled'")


def test_label_rules_are_compared_and_reported(project: Path):
    """Every candidate rule, and dataset.label, scored on each compared set; the report
    names the best qualifying rule and the figure is drawn."""
    result = run_module("quadtrav.dataset", "dataset.rules.traversable_range=[0.0,1.0]",
                        cwd=project)
    assert result.returncode == 0, result.stderr
    rules = json.loads((project / "reports/dataset.json").read_text())["label_rules"]
    cfg = section(compose(), "dataset", DatasetConfig)
    assert rules["sets"] == cfg.rules.sets and rules["decided_on"] == cfg.rules.sets[0]
    assert [e["configured"] for e in rules["rules"]].count(True) == 1
    assert len(rules["rules"]) == len({e["name"] for e in rules["rules"]}) >= 2
    for entry in rules["rules"]:
        assert set(entry["sets"]) == set(cfg.rules.sets) and entry["qualifies"]
        assert entry["flat_advancement_m"] > 0
    assert rules["best"] in {e["name"] for e in rules["rules"]}
    assert "best qualifying rule" in result.stdout
    assert (project / "reports/dataset/label_rules.png").stat().st_size > 10_000


@pytest.mark.parametrize(("override", "key", "problem"), [
    ("dataset.label.reference=sideways", "dataset.label.reference", "must be one of time"),
    ("dataset.rules.sets=[train60,nope]", "dataset.rules.sets", "nope is not"),
    ("dataset.rules.sets=[val,test]", "dataset.rules.sets", "held-out set 'test'"),
])
def test_bad_label_rules_are_named(project: Path, override: str, key: str, problem: str):
    result = run_module("quadtrav.dataset", override, cwd=project)
    assert_one_line_error(result, key, problem)


def test_missing_rollouts_are_named(project: Path):
    victim = next((project / "data/rollouts").glob("*.npz"))
    victim.unlink()
    result = run_module("quadtrav.dataset", cwd=project)
    assert_one_line_error(result, victim.name, "no such rollout file")


@pytest.mark.parametrize("override", ["rollouts.speed_mps=0.3", "robot.body.mass=25.0"])
def test_rollouts_walked_otherwise_than_configured_are_named(project: Path, override: str):
    """Labels compare each trial with a flat walk made from today's settings: a rollouts or
    robot setting changed without rerunning the rollouts stage is one error, before the
    slow work, naming the first file and what to run."""
    result = run_module("quadtrav.dataset", override, cwd=project)
    assert_one_line_error(result, "data/rollouts/train60-000-hills.npz: walked from another",
                          "dvc repro rollouts")
    assert not (project / "data/datasets").exists()


def test_balanced_keeps_equal_classes_seeded():
    from quadtrav.dataset.stage import balanced

    label = np.array([1] * 70 + [0] * 30)
    rows = balanced(np.arange(100), label, seed=3)
    assert len(rows) == 60 and label[rows].sum() == 30
    np.testing.assert_array_equal(rows, balanced(np.arange(100), label, seed=3))
