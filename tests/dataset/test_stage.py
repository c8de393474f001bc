"""The dataset stage on the tiny project: one file per set, splits by terrain, balance."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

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
    assert not held_out & set(sets["train60"].meta["terrains"])
    first12 = sets["train60"].meta["terrains"][:2]
    assert sets["train12"].meta["terrains"] == first12  # tiny: train12 is train60's first 2
    assert 0.3 < report["calibration"]["flat_speed_mps"] <= 0.45
    assert (project / "reports/dataset/examples.png").stat().st_size > 10_000


def test_undersampling_is_explicit_and_equalises(project: Path):
    result = run_module("quadtrav.dataset", "dataset.balance=undersample",
                        "dataset.sets=[train60]", cwd=project)
    assert result.returncode == 0, result.stderr
    for name in ("train60",):
        patch_set = PatchSet.load(project / f"data/datasets/{name}.npz")
        assert patch_set.traversable_share == 0.5
        assert patch_set.meta["balance"] == "undersample"


def test_bad_balance_is_named(project: Path):
    result = run_module("quadtrav.dataset", "dataset.balance=silent", cwd=project)
    assert_one_line_error(result, "dataset.balance", "'none' or 'undersample'")


def test_missing_rollouts_are_named(project: Path):
    victim = next((project / "data/rollouts").glob("*.npz"))
    victim.unlink()
    result = run_module("quadtrav.dataset", cwd=project)
    assert_one_line_error(result, victim.name, "no such rollout file")


def test_balanced_keeps_equal_classes_seeded():
    from quadtrav.dataset.stage import balanced

    label = np.array([1] * 70 + [0] * 30)
    rows = balanced(np.arange(100), label, seed=3)
    assert len(rows) == 60 and label[rows].sum() == 30
    np.testing.assert_array_equal(rows, balanced(np.arange(100), label, seed=3))
