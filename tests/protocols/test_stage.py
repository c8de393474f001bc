"""The protocols stage on a tiny synthetic project: every protocol trained to its plateau and
reported with its curve, leakage and memorizer; side by side as one at a time; a rerun that
trains nothing."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

from quadtrav.dataset.records import PatchSet
from quadtrav.errors import QuadtravError
from quadtrav.protocols.config import PROTOCOLS
from quadtrav.protocols.runs import pick_checks
from quadtrav.protocols.stage import run
from quadtrav.train.stage import run as train

from ..train.conftest import synthetic_set, tiny_params
from .test_splits import walked_set

CELL = "baseline-train12-adadelta"
GRID = [f"protocols.setups={{baseline: {CELL}}}", "protocols.seeds=[0,1]",
        "protocols.budget={checks_per_pass: 2, patience_passes: 1, max_passes: 3}",
        "protocols.train_scored=100", "protocols.memorizer.content_queries=50",
        "protocols.bootstrap=50", "protocols.held_out_runs=trained"]
HEADLINE = [*GRID[:1], *GRID[3:-1], "protocols.seeds=[0]", "protocols.held_out_runs=headline",
            "protocols.protocols=[terrains]", "protocols.workers=1"]
"""One seed, the trainer's, and the held-out-terrain row from the train stage's run."""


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


def test_each_protocol_picks_its_check_by_its_own_rule():
    rows = [{"check": 1, "val_acc": 0.80, "test_acc": 0.70},
            {"check": 2, "val_acc": 0.85, "test_acc": 0.90},
            {"check": 3, "val_acc": 0.85, "test_acc": 0.95},  # ties the best val: the first
            {"check": 4, "val_acc": 0.84, "test_acc": 0.95}]  # ties the best test: the first
    assert pick_checks(rows, ["patches", "patches_test_as_val", "terrains"]) == {
        "patches": 2, "patches_test_as_val": 3, "terrains": 2}
    with pytest.raises(ValueError, match="no check"):
        pick_checks([], ["patches"])


@pytest.mark.slow
def test_every_protocol_is_trained_to_its_plateau_scored_and_resumed(project, monkeypatch,
                                                                      capsys):
    monkeypatch.chdir(project)
    result = run(overrides=[*GRID, "protocols.workers=1"])
    report = json.loads(Path("reports/protocols.json").read_text())
    assert report == json.loads(json.dumps(result))
    assert report["budget"] == {"checks_per_pass": 2, "patience_passes": 1, "max_passes": 3}
    rows = report["setups"]["baseline"]["protocols"]
    assert set(rows) == set(PROTOCOLS)
    for protocol, row in rows.items():
        assert set(row["per_seed"]) == {"s0", "s1"}
        low, high = row["accuracy_interval"]
        assert 0.0 <= low <= row["mean"]["accuracy"] <= high <= 1.0, protocol
        for seed in row["per_seed"].values():
            assert 1 <= seed["check"] <= seed["checks_run"] <= 6  # 3 passes, 2 checks each
            assert seed["passes"] == pytest.approx(seed["check"] / 2, abs=0.01)
    leak = {p: rows[p]["leakage"]["radii_m"] for p in PROTOCOLS}
    assert leak["terrains"] == {"0.025": 0.0, "0.05": 0.0, "0.1": 0.0}  # other maps
    assert leak["trajectories"]["0.1"] == 0.0  # starts a metre apart, repeats 1 cm
    assert leak["patches"]["0.025"] > 0.9  # the neighbours of a test patch train
    assert rows["terrains"]["memorizer"]["pose"]["coverage"] == 0.0  # no map in common
    assert rows["patches"]["memorizer"]["pose"]["coverage"] == 1.0
    assert rows["patches"]["memorizer"]["content"]["queries"] == 50
    with Path("reports/protocols/curves.csv").open() as handle:
        curve = list(csv.DictReader(handle))
    for split in ("terrains", "trajectories", "patches"):
        for seed in ("0", "1"):
            checks = [r for r in curve if r["split"] == split and r["seed"] == seed]
            assert [int(r["check"]) for r in checks] == list(range(1, len(checks) + 1))
            for protocol in PROTOCOLS:
                if protocol.startswith(split):  # its pick follows its rule on the curve
                    key = "test_acc" if protocol == "patches_test_as_val" else "val_acc"
                    best = max(float(r[key]) for r in checks)
                    first = next(int(r["check"]) for r in checks if float(r[key]) == best)
                    assert rows[protocol]["per_seed"][f"s{seed}"]["check"] == first
    for seed in ("s0", "s1"):  # test as validation picks the check best on test
        assert (rows["patches_test_as_val"]["per_seed"][seed]["accuracy"]
                >= rows["patches"]["per_seed"][seed]["accuracy"])
    for figure in ("protocols.png", "protocols/curves.png", "protocols/leakage.png"):
        assert Path("reports", figure).stat().st_size > 10_000, figure
    capsys.readouterr()
    run(overrides=[*GRID, "protocols.workers=1"])  # everything kept: nothing trains again
    out = capsys.readouterr().out
    assert "training on" not in out and out.count("done before, kept") == 6


@pytest.mark.slow
def test_side_by_side_trains_the_same_runs_as_one_after_another(project, monkeypatch,
                                                                 tmp_path):
    twin = tmp_path / "twin"
    shutil.copytree(project, twin)
    monkeypatch.chdir(project)
    alone = run(overrides=[*GRID, "protocols.workers=1"])
    monkeypatch.chdir(twin)
    together = run(overrides=[*GRID, "protocols.workers=2"])  # one torch thread each, as
    for protocol in PROTOCOLS:                                # tiny_params has it alone
        a = alone["setups"]["baseline"]["protocols"][protocol]["per_seed"]
        b = together["setups"]["baseline"]["protocols"][protocol]["per_seed"]
        assert {s: {k: v for k, v in r.items() if k != "wall_s"} for s, r in a.items()} == \
            {s: {k: v for k, v in r.items() if k != "wall_s"} for s, r in b.items()}
    assert (Path("reports/protocols/curves.csv").read_text()
            == (project / "reports/protocols/curves.csv").read_text())


def test_a_setup_that_names_no_cell_is_one_error(project, monkeypatch):
    monkeypatch.chdir(project)
    with pytest.raises(QuadtravError, match="protocols.setups.baseline"):
        run(overrides=["protocols.setups={baseline: nope}"])


def test_an_unknown_protocol_is_one_error(project, monkeypatch):
    monkeypatch.chdir(project)
    with pytest.raises(QuadtravError, match="random is not one"):
        run(overrides=["protocols.protocols=[terrains,random]"])


def test_a_bad_budget_is_one_error(project, monkeypatch):
    monkeypatch.chdir(project)
    with pytest.raises(QuadtravError, match="protocols.budget.patience_passes"):
        run(overrides=["protocols.budget.patience_passes=40"])


@pytest.mark.slow
def test_the_held_out_terrain_row_is_the_train_stages_run_scored_at_its_best_check(
        project, monkeypatch, capsys):
    monkeypatch.chdir(project)
    trained = train("baseline")
    capsys.readouterr()
    result = run(overrides=HEADLINE)
    out = capsys.readouterr().out
    assert "training on" not in out  # nothing trained by the protocols stage
    row = result["setups"]["baseline"]["protocols"]["terrains"]
    seed = row["per_seed"]["s0"]
    assert seed["trained_by"] == "train@baseline"
    assert seed["check"] == trained["best_epoch"]
    assert seed["checks_run"] == trained["epochs_run"]
    assert seed["val_acc"] == pytest.approx(trained["best_val_acc"], abs=1e-6)
    assert result["training_wall_s"] == 0.0
    assert result["reused_wall_s"] == pytest.approx(trained["wall_s"], abs=0.05)  # 0.1 s
    # the row's test figure is the checkpoint's own on the test set
    from quadtrav.evaluate.classifiers import CNNClassifier
    from quadtrav.evaluate.metrics import classification_metrics

    test = PatchSet.load("data/datasets/test.npz")
    prob = CNNClassifier.from_checkpoint("data/models/baseline/best.ckpt").predict(test.patches)
    expected = classification_metrics(test.label.astype(int), prob, 0.5)["accuracy"]
    assert seed["accuracy"] == pytest.approx(expected, abs=1e-6)
    with Path("reports/protocols/curves.csv").open() as handle:
        curve = list(csv.DictReader(handle))
    assert [int(r["check"]) for r in curve] == list(range(1, trained["epochs_run"] + 1))
    scored = [int(r["check"]) for r in curve if r["test_acc"]]
    assert scored == [seed["check"]]  # test is scored at the pick only
    assert [int(r["check"]) for r in curve if r["train_acc"]] == scored
    assert "train@baseline" in Path("reports/protocols.json").read_text()
    capsys.readouterr()
    run(overrides=HEADLINE)  # kept under its key: nothing scored again
    assert capsys.readouterr().out.count("done before, kept") == 1
    train("baseline", overrides=["train.max_epochs=1"])  # another headline run: rescored
    capsys.readouterr()
    again = run(overrides=HEADLINE)
    assert "done before, kept" not in capsys.readouterr().out
    assert again["setups"]["baseline"]["protocols"]["terrains"]["per_seed"]["s0"][
        "checks_run"] == 1


def test_a_headline_row_needs_the_trainers_seed_alone(project, monkeypatch):
    monkeypatch.chdir(project)
    with pytest.raises(QuadtravError, match=r"seeds \[0, 1\] are not the trainer's \[0\]"):
        run(overrides=[*HEADLINE, "protocols.seeds=[0,1]"])


def test_a_headline_row_needs_the_cell_to_be_its_model(project, monkeypatch):
    monkeypatch.chdir(project)
    with pytest.raises(QuadtravError, match="differs from models.baseline in optimizer"):
        run(overrides=[*HEADLINE, "ablation.cells.baseline-train12-adadelta.optimizer=adam"])


def test_a_headline_row_without_its_training_is_one_error_naming_the_file(project,
                                                                         monkeypatch):
    monkeypatch.chdir(project)
    with pytest.raises(QuadtravError, match=r"best\.ckpt.*dvc repro train@baseline"):
        run(overrides=HEADLINE)


def test_an_unknown_source_of_held_out_rows_is_one_error(project, monkeypatch):
    monkeypatch.chdir(project)
    with pytest.raises(QuadtravError, match="protocols.held_out_runs"):
        run(overrides=["protocols.held_out_runs=borrowed"])
