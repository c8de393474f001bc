"""The study stage: every lever trains each architecture and seed, cut at its own geometry,
chosen on val, resumes, and is not changed by the project's default patch."""

import json
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from quadtrav.config import compose
from quadtrav.dataset.config import PatchConfig
from quadtrav.dataset.records import PatchSet
from quadtrav.errors import QuadtravError
from quadtrav.study.config import study_config
from quadtrav.study.recut import recut, source_sha256
from quadtrav.study.stage import run, verdict
from quadtrav.train.checkpoint import read_checkpoint

from .conftest import GEOMETRY, TINY_STUDY, write_project


def test_recut_at_the_files_geometry_gives_its_patches_back(study_project):
    path = study_project / "data/datasets/val.npz"
    patch_set = PatchSet.load(path)
    again = recut(patch_set, path, GEOMETRY, study_project / "data/terrains")
    # float16 patches from float32 poses: equal to the file's to float16 rounding
    np.testing.assert_allclose(again.patches.astype(np.float32),
                               patch_set.patches.astype(np.float32), atol=2e-3)
    wider = recut(patch_set, path, PatchConfig(24, 1.2, 0.3), study_project / "data/terrains")
    assert wider.patches.shape == (len(patch_set), 24, 24)
    assert wider.meta["patch"] == {"size": 24, "side_m": 1.2, "ahead_m": 0.3,
                                   "heights": "base"}
    np.testing.assert_array_equal(wider.label, patch_set.label)


def test_the_source_hash_ignores_the_patches_but_not_the_labels(study_project):
    path = study_project / "data/datasets/val.npz"
    patch_set = PatchSet.load(path)
    terrains = study_project / "data/terrains"
    before = source_sha256(patch_set, path, terrains)
    recut_set = recut(patch_set, path, PatchConfig(24, 1.2, 0.3), terrains)
    assert source_sha256(recut_set, path, terrains) == before
    flipped = recut_set.label.copy()
    flipped[0] = 1 - flipped[0]
    recut_set.label[:] = flipped
    assert source_sha256(recut_set, path, terrains) != before


def test_a_missing_terrain_is_one_error_naming_the_dataset(study_project):
    path = study_project / "data/datasets/val.npz"
    patch_set = PatchSet.load(path)
    patch_set.meta["terrains"] = ["val-0", "nowhere"]
    with pytest.raises(QuadtravError, match=r"val\.npz: terrains nowhere are not in"):
        recut(patch_set, path, GEOMETRY, study_project / "data/terrains")


def test_verdict_needs_more_than_the_seed_spread():
    assert verdict([0.80, 0.82], [0.84, 0.86])[2] == "wins"
    assert verdict([0.80, 0.82], [0.815, 0.83])[2] == "ties"
    gain, spread, word = verdict([0.80, 0.82], [0.75, 0.76])
    assert word == "loses" and gain == pytest.approx(-0.055) and spread > 0
    assert verdict([0.80], [0.90])[2] == "one seed"  # no spread to judge a gain by


@pytest.mark.slow
def test_the_study_trains_every_lever_chooses_on_val_and_resumes(study_project, monkeypatch,
                                                                 isolated_mlflow):
    monkeypatch.chdir(study_project)
    report = run()
    assert set(report["levers"]) == {"paper", "mirror", "short"}
    for lever in report["levers"]:
        for setup in ("baseline", "improved"):
            out = Path("data/study") / lever / setup
            info = read_checkpoint(out / "s1" / "best.ckpt")["info"]
            assert info["train_set"] == {"baseline": "train12", "improved": "train60"}[setup]
            want = {"size": 16, "side_m": 0.4 if lever == "short" else 0.8,
                    "ahead_m": 0.0 if lever == "short" else 0.15, "heights": "base"}
            assert info["patch"] == want  # the lever's own geometry reached the checkpoint
            result = report["levers"][lever]["setups"][setup]
            assert len(result["val"]["per_seed"]) == 2
            assert 0.0 <= result["test"]["accuracy"]["mean"] <= 1.0
    # the short patch cannot see the step that decides the label: it loses on val
    short = report["levers"]["short"]["setups"]
    assert short["improved"]["gain_val"]["verdict"] == "loses"
    assert "short" not in report["adopt"]
    assert json.loads(Path("reports/study/study.json").read_text()) == report
    figures = Path("reports/study/figures")
    assert (figures / "short.png").is_file() and (figures / "study.png").is_file()
    assert not Path("reports/study/figures/paper.png").exists()

    stamps = {p: p.stat().st_mtime_ns for p in Path("data/study").rglob("best.ckpt")}
    # another default patch in the project's config changes nothing the study reads
    text = Path("params.yaml").read_text().replace("side_m: 1.6", "side_m: 2.4")
    Path("params.yaml").write_text(text)
    assert run() == report
    assert {p: p.stat().st_mtime_ns for p in Path("data/study").rglob("best.ckpt")} == stamps
    Path("data/study/mirror/baseline/s0.config.json").unlink()  # as if interrupted there
    run()
    changed = [p for p in stamps if p.stat().st_mtime_ns != stamps[p]]
    assert changed == [Path("data/study/mirror/baseline/s0/best.ckpt")]


def test_a_lever_with_an_unknown_target_is_one_error(tmp_path):
    levers = {**TINY_STUDY["levers"], "bad": {"about": "x", "target": "fuzzy"}}
    project = write_project(tmp_path / "p", {**TINY_STUDY, "levers": levers})
    with pytest.raises(QuadtravError, match=r"study\.levers\.bad\.target: must be one of"):
        run(project / "params.yaml", data_dir=project / "data/datasets")


def test_bad_lever_heights_are_one_error(tmp_path):
    patch = {"size": 16, "side_m": 0.8, "ahead_m": 0.15, "heights": "scaled"}
    levers = {**TINY_STUDY["levers"], "bad": {"about": "x", "patch": patch}}
    project = write_project(tmp_path / "p", {**TINY_STUDY, "levers": levers})
    with pytest.raises(QuadtravError, match=r"study\.levers\.bad\.patch\.heights: must be one "
                                            r"of base, mean, standard"):
        run(project / "params.yaml", data_dir=project / "data/datasets")


def test_levers_train_grouped_by_geometry_in_their_order():
    cfg = OmegaConf.create(OmegaConf.to_container(compose(), resolve=True))
    wide = {"size": 16, "side_m": 1.2, "ahead_m": 0.3}
    cfg.study.reference = "a"
    cfg.study.levers = {"a": {"about": "a", "patch": {"size": 16, "side_m": 0.8, "ahead_m": 0.15}},
                        "w1": {"about": "w1", "patch": wide},
                        "b": {"about": "b", "mirror": True},
                        "w2": {"about": "w2", "patch": wide, "target": "soft"},
                        "c": {"about": "c", "target": "soft"}}
    assert study_config(cfg).by_geometry() == ["a", "b", "c", "w1", "w2"]
