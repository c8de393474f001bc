"""The ablation stage: a cell trains every seed under the grid's budget, and resumes."""

import json
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from quadtrav import fingerprint, tracking
from quadtrav.ablation.stage import run
from quadtrav.dataset.records import PatchSet
from quadtrav.errors import QuadtravError
from quadtrav.train.checkpoint import read_checkpoint

from ..conftest import edited_package
from ..train.conftest import project  # noqa: F401  (the tiny training project fixture)

GRID = ["ablation.seeds=[0,1]", "ablation.max_samples=800", "ablation.epoch_samples=400"]
CELL = "baseline-train12-adam"


def cell_runs(uri: str, cell: str) -> list:
    client = MlflowClient(tracking_uri=uri)
    experiment = client.get_experiment_by_name(tracking.DEFAULT_EXPERIMENT)
    return client.search_runs([experiment.experiment_id], f"tags.cell = '{cell}'")


def test_a_cell_trains_each_seed_with_its_optimizer_and_budget(project, monkeypatch,  # noqa: F811
                                                               isolated_mlflow):
    monkeypatch.chdir(project)
    summary = run([CELL], overrides=GRID)[CELL]
    cell_dir = Path("data/ablation") / CELL
    for seed in (0, 1):
        info = read_checkpoint(cell_dir / f"s{seed}" / "best.ckpt")["info"]
        assert info["optimizer"] == "adam" and info["seed"] == seed  # swapped from adadelta
        assert info["train_set"] == "train12"
        metrics = json.loads((cell_dir / f"s{seed}.json").read_text())
        assert metrics["max_epochs"] == 2  # 800 samples in epochs of 400
        assert summary["per_seed"][f"s{seed}"]["best_val_acc"] == metrics["best_val_acc"]
    accs = [summary["per_seed"][s]["best_val_acc"] for s in ("s0", "s1")]
    assert summary["mean"]["best_val_acc"] == pytest.approx(sum(accs) / 2, abs=1e-6)
    assert summary["std"]["best_val_acc"] == pytest.approx(abs(accs[0] - accs[1]) / 2 ** 0.5,
                                                           abs=1e-6)
    assert json.loads(Path(f"reports/ablation/{CELL}.json").read_text()) == summary
    runs = cell_runs(isolated_mlflow, CELL)
    assert sorted(r.info.run_name for r in runs) == [f"ablation-{CELL}-s0",
                                                     f"ablation-{CELL}-s1"]
    assert {r.data.tags["optimizer"] for r in runs} == {"adam"}


def test_a_cell_resumes_and_retrains_only_what_changed(project, monkeypatch,  # noqa: F811
                                                       isolated_mlflow):
    monkeypatch.chdir(project)
    cell = "baseline-train12-adadelta"
    run([cell], overrides=GRID)
    assert len(cell_runs(isolated_mlflow, cell)) == 2
    run([cell], overrides=GRID)  # everything done: nothing trained again
    assert len(cell_runs(isolated_mlflow, cell)) == 2
    (Path("data/ablation") / cell / "s1.config.json").unlink()  # as if interrupted in seed 1
    run([cell], overrides=GRID)
    assert len(cell_runs(isolated_mlflow, cell)) == 3
    run([cell], overrides=[*GRID, "ablation.max_samples=400"])  # a new budget: both again
    assert len(cell_runs(isolated_mlflow, cell)) == 5


def test_new_data_or_code_retrains_and_unrelated_code_does_not(project, monkeypatch,  # noqa: F811
                                                              tmp_path, isolated_mlflow):
    monkeypatch.chdir(project)
    grid = ["ablation.seeds=[0]", "ablation.max_samples=400", "ablation.epoch_samples=400"]
    checkpoint = Path("data/ablation") / CELL / "s0" / "best.ckpt"

    earlier = len(cell_runs(isolated_mlflow, CELL))  # the session's store is shared

    def trained() -> int:
        return len(cell_runs(isolated_mlflow, CELL)) - earlier

    run([CELL], overrides=grid)
    assert trained() == 1
    with monkeypatch.context() as patch:  # a module the stage does not import
        patch.setattr(fingerprint, "PACKAGE_DIR",
                      edited_package(tmp_path / "unrelated", "navigate/dwa.py"))
        run([CELL], overrides=grid)
    assert trained() == 1
    with monkeypatch.context() as patch:  # the stage that asks, not the trainer
        patch.setattr(fingerprint, "PACKAGE_DIR",
                      edited_package(tmp_path / "asking", "ablation/stage.py"))
        run([CELL], overrides=grid)
    assert trained() == 1

    before = checkpoint.read_bytes()
    data = PatchSet.load("data/datasets/train12.npz")  # the label-flip experiment
    data.label = 1 - data.label
    data.save("data/datasets/train12.npz")
    run([CELL], overrides=grid)
    assert trained() == 2
    assert checkpoint.read_bytes() != before

    with monkeypatch.context() as patch:  # one line of the training code
        patch.setattr(fingerprint, "PACKAGE_DIR",
                      edited_package(tmp_path / "edited", "train/model.py"))
        run([CELL], overrides=grid)
    assert trained() == 3
    run([CELL], overrides=[*grid, "train.batch_size=32"])  # the trainer's config
    assert trained() == 4


def test_unknown_cells_models_and_optimizers_are_named(project, monkeypatch):  # noqa: F811
    monkeypatch.chdir(project)
    with pytest.raises(QuadtravError, match=r"ablation\.cells: no cell 'nope'"):
        run(["nope"], overrides=GRID)
    with pytest.raises(QuadtravError, match=r"ablation\.cells\.baseline-train12-adam\."
                                            r"optimizer: no such optimizer 'rmsprop'"):
        run([CELL], overrides=[*GRID, f"ablation.cells.{CELL}.optimizer=rmsprop"])


def test_seeds_on_a_dask_cluster_train_as_they_do_here(project, monkeypatch,  # noqa: F811
                                                       tmp_path, isolated_mlflow):
    import dask.config
    from distributed import LocalCluster

    monkeypatch.chdir(project)
    cell = CELL
    here = run([cell], overrides=GRID, out_dir=tmp_path / "here",
               reports_dir=tmp_path / "r1")[cell]
    earlier = len(cell_runs(isolated_mlflow, cell))  # the session's store is shared
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, \
            dask.config.set({"scheduler-address": cluster.scheduler_address}):
        there = run([cell], overrides=GRID, out_dir=tmp_path / "there",
                    reports_dir=tmp_path / "r2")[cell]
    for seed in ("s0", "s1"):  # the same training: a worker runs one thread, so within float
        assert there["per_seed"][seed]["best_epoch"] == here["per_seed"][seed]["best_epoch"]
        assert there["per_seed"][seed]["best_val_acc"] == pytest.approx(
            here["per_seed"][seed]["best_val_acc"], abs=0.02)
        info = read_checkpoint(tmp_path / "there" / cell / seed / "best.ckpt")["info"]
        assert info["seed"] == int(seed[1:]) and info["train_set"] == "train12"
    # the workers logged to this process's store: two more runs of the cell
    assert len(cell_runs(isolated_mlflow, cell)) == earlier + 2


def test_side_by_side_trains_the_same_weights_as_one_at_a_time(project, monkeypatch,  # noqa: F811
                                                               tmp_path):
    import torch

    monkeypatch.chdir(project)
    cells = [CELL, "baseline-train12-adadelta"]
    alone = run(cells, overrides=[*GRID, "ablation.workers=1"], out_dir=tmp_path / "alone",
                reports_dir=tmp_path / "r1")
    together = run(cells, overrides=[*GRID, "ablation.workers=2"],
                   out_dir=tmp_path / "together", reports_dir=tmp_path / "r2")
    for cell in cells:
        assert together[cell]["per_seed"].keys() == alone[cell]["per_seed"].keys()
        for seed in ("s0", "s1"):
            a = torch.load(tmp_path / "alone" / cell / seed / "best.ckpt", weights_only=False)
            b = torch.load(tmp_path / "together" / cell / seed / "best.ckpt",
                           weights_only=False)
            assert a["state_dict"].keys() == b["state_dict"].keys()
            for name, tensor in a["state_dict"].items():
                assert torch.equal(tensor, b["state_dict"][name]), (cell, seed, name)
            assert (together[cell]["per_seed"][seed]["best_val_acc"]
                    == alone[cell]["per_seed"][seed]["best_val_acc"])
