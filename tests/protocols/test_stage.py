"""The protocols stage on a tiny synthetic project: every protocol trained and reported,
the leakage of each split, and a rerun that trains nothing."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from quadtrav.ablation.stage import run as run_ablation
from quadtrav.dataset.records import PatchSet
from quadtrav.errors import QuadtravError
from quadtrav.protocols.config import PROTOCOLS
from quadtrav.protocols.stage import run

from ..train.conftest import synthetic_set, tiny_params
from .test_splits import walked_set

CELL = "baseline-train12-adadelta"
GRID = ["ablation.seeds=[0,1]", "ablation.max_samples=1200", "ablation.epoch_samples=600",
        f"protocols.setups={{baseline: {CELL}}}", "protocols.bootstrap=50"]


def walked_synthetic(name: str, seed: int, starts: int) -> PatchSet:
    """Separable synthetic patches (train.conftest) on walks over two maps."""
    walks = walked_set(maps=2, starts=starts, repeats=2, samples=10, name=name)
    patches = synthetic_set(len(walks), seed, name=name)
    return PatchSet(patches=patches.patches, label=patches.label,
                    advancement=patches.advancement, terrain=walks.terrain,
                    family=walks.family, pose=walks.pose, trial=walks.trial,
                    group=walks.group, meta={**walks.meta, "set": name,
                                             "terrains": [f"{name}-{t}" for t in "ab"]})


@pytest.fixture
def project(tmp_path: Path) -> Path:
    root = tmp_path / "project"
    data = root / "data" / "datasets"
    data.mkdir(parents=True)
    (root / "params.yaml").write_text(tiny_params())
    for name, seed, starts in (("train12", 1, 20), ("val", 2, 5), ("test", 3, 5)):
        walked_synthetic(name, seed, starts).save(data / f"{name}.npz")
    return root


@pytest.mark.slow
def test_every_protocol_is_trained_scored_and_resumed(project, monkeypatch, capsys):
    monkeypatch.chdir(project)
    run_ablation(CELL, overrides=GRID)
    result = run(overrides=GRID)
    report = json.loads(Path("reports/protocols.json").read_text())
    assert report == json.loads(json.dumps(result))
    rows = report["setups"]["baseline"]["protocols"]
    assert set(rows) == set(PROTOCOLS)
    for protocol, row in rows.items():
        assert set(row["per_seed"]) == {"s0", "s1"}
        low, high = row["accuracy_interval"]
        assert 0.0 <= low <= row["mean"]["accuracy"] <= high <= 1.0, protocol
    assert rows["terrains"]["leakage"] == 0.0  # other maps
    assert rows["trajectories"]["leakage"] == 0.0  # starts a metre apart, repeats 1 cm
    assert rows["patches"]["leakage"] > 0.9  # the neighbours of a test patch train
    assert rows["patches"]["test_samples"] == rows["patches_test_as_val"]["test_samples"]
    for seed in ("s0", "s1"):  # test as validation picks the epoch best on test
        assert (rows["patches_test_as_val"]["per_seed"][seed]["accuracy"]
                >= rows["patches"]["per_seed"][seed]["accuracy"])
    assert Path("reports/protocols.png").stat().st_size > 10_000
    capsys.readouterr()
    run(overrides=GRID)  # everything kept: nothing trains again
    out = capsys.readouterr().out
    assert "training" not in out and out.count("done before, kept") == 4


def test_a_setup_that_names_no_cell_is_one_error(project, monkeypatch):
    monkeypatch.chdir(project)
    with pytest.raises(QuadtravError, match="protocols.setups.baseline"):
        run(overrides=["protocols.setups={baseline: nope}"])


def test_an_unknown_protocol_is_one_error(project, monkeypatch):
    monkeypatch.chdir(project)
    with pytest.raises(QuadtravError, match="random is not one"):
        run(overrides=["protocols.protocols=[terrains,random]"])
