"""The whole DVC pipeline on a tiny config, in a copy of the repository."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from mlflow.tracking import MlflowClient
from omegaconf import OmegaConf

from quadtrav.config import compose, params_text

from .conftest import ROOT, TINY_SETS, run_dvc

CELLS = {  # a two-cell grid on the tiny train60 (the tiny train12 may hold a single class)
    "baseline-tiny": {"model": "baseline", "train_set": "train60", "optimizer": "adadelta"},
    "improved-tiny": {"model": "improved", "train_set": "train60", "optimizer": "adam"},
}


def tiny_pipeline_params(root: Path) -> str:
    cfg = OmegaConf.load(root / "params.yaml")
    cfg.terrain.size_m, cfg.terrain.resolution_m = 6.0, 0.1
    cfg.terrain.sets = OmegaConf.create(TINY_SETS)
    cfg.rollouts.merge_with({"trials_per_map": 4, "max_trials_per_map": 8,
                             "simulated_s_per_map": 16.0, "duration_s": 4.0,
                             "batch_size": 4})
    cfg.dataset.calibration.merge_with({"robots": 2, "duration_s": 4.0})
    cfg.models.baseline.train_set = "train60"
    cfg.train.merge_with({"max_samples": 3000, "epoch_samples": 1500, "batch_size": 64,
                          "progress_bar": False})
    cfg.ablation.merge_with({"seeds": [0, 1], "max_samples": 1000, "epoch_samples": 500,
                             "patience": 2})
    cfg.ablation.cells = OmegaConf.create(CELLS)
    cfg.evaluate.paper.baseline.cell = "baseline-tiny"
    cfg.evaluate.paper.improved.cell = "improved-tiny"
    cfg.evaluate.bootstrap.resamples = 50
    cfg.evaluate.maps.merge_with({"headings": 4, "stride": 10})
    cfg.navigate.merge_with({"episodes_per_terrain": 1, "timeout_s": 12.0, "workers": 1})
    cfg.navigate.episodes.merge_with({"min_distance_m": 1.5, "max_distance_m": 3.5})
    # one planner setting: tuning on val is tests/navigate's (six settings per episode here)
    cfg.navigate.tune.merge_with({"reject_below": [0.5], "risk_gain": [0.0]})
    cfg.experiment.merge_with({"max_samples": 1000, "epoch_samples": 500})
    cfg.protocols.setups = OmegaConf.create({"baseline": "baseline-tiny",
                                             "improved": "improved-tiny"})
    cfg.protocols.merge_with({"seeds": [0], "bootstrap": 20, "workers": 1, "train_scored": 200,
                              "budget": {"checks_per_pass": 1, "patience_passes": 1,
                                         "max_passes": 2},
                              "memorizer": {"content_queries": 50}})
    cfg.ceiling.merge_with({"sets": ["test"], "poses": 8, "repeats": 2, "bootstrap": 20,
                            "workers": 1})
    cfg.study.merge_with({"seeds": [0], "max_samples": 1000, "epoch_samples": 500})
    cfg.study.setups.baseline.train_set = "train60"  # as the cells: train12 may be one class
    return params_text(cfg)


@pytest.mark.slow
@pytest.mark.timeout(1800)  # every stage, a profile, a dvc exp queue: ~6 min alone on 2 cores
def test_dvc_repro_runs_every_stage_then_only_what_changed(repo_copy: Path, isolated_mlflow):
    def dvc(*args: str) -> str:
        return run_dvc(repo_copy, *args)

    (repo_copy / "params.yaml").write_text(tiny_pipeline_params(repo_copy))
    first = dvc("repro")
    stages = ("terrain", "rollouts", "dataset", "train@baseline", "train@improved", "experiment",
              "ablation", "evaluate", "calibrate", "maps",
              "protocols", "ceiling", "arrival", "compare", "navigate", "summary", "scaling")
    for stage in stages:
        assert f"Running stage '{stage}'" in first, stage
    for model in ("baseline", "improved"):
        assert (repo_copy / f"data/models/{model}/best.ckpt").is_file()
        metrics = json.loads((repo_copy / f"reports/train/{model}.json").read_text())
        assert 0.0 <= metrics["best_val_acc"] <= 1.0
    shown = json.loads(dvc("metrics", "show", "--json"))
    workspace = next(iter(shown.values()))["data"]
    for name in ("geometric", "baseline", "improved"):
        test = workspace[f"reports/metrics/{name}.json"]["data"]
        assert {"accuracy", "balanced_accuracy", "auc", "fpr"} <= set(test), name
    mapped = sorted(p.stem for name in ("test", "val")  # val: its episodes tune the planner
                    for p in (repo_copy / f"data/terrains/{name}").glob("*.npz"))
    assert sorted(p.stem for p in (repo_copy / "reports/maps").glob("*.png")) == mapped
    report = (repo_copy / "reports/comparison.md").read_text()
    # the paper's setup as configured, then our baseline's, from its checkpoint's record:
    # trained on the tiny train60 (4 terrains), as its row's cell baseline-tiny is
    assert ("| baseline | 12 heightmaps, 5-5-5, Adadelta | 82% | "
            "4 heightmaps (train60), 5-5-5, Adadelta, seed 0 |") in report
    assert "| improved | 60 heightmaps, 32-64-128, Adam | 96% |" in report
    assert all(f"| {cell} |" in report for cell in CELLS)
    assert "## Evaluation protocols" in report and "held-out trajectories" in report
    assert "The approach probe on `test`" in report
    for name in ("protocols", "ceiling", "arrival"):
        assert workspace[f"reports/{name}.json"]["data"], name
    navigation = workspace["reports/navigation.json"]["data"]
    assert set(navigation["sources"]) == {"none", "geometric", "baseline", "improved"}
    summary = workspace["reports/summary.json"]["data"]
    assert summary["models"]["improved"]["test_accuracy"] == \
        workspace["reports/metrics/improved.json"]["data"]["accuracy"]
    assert (repo_copy / "reports/summary.png").is_file()
    assert "Running stage 'profiles/" not in first  # the profiles' stages: not by default
    profile = dvc("repro", "profiles/study/dvc.yaml")
    assert "Running stage 'profiles/study/dvc.yaml:study'" in profile
    assert "Running stage 'train@" not in profile  # upstream is up to date: nothing else
    study = json.loads((repo_copy / "reports/study/study.json").read_text())
    levers = yaml.safe_load((ROOT / "conf/study/default.yaml").read_text())["levers"]
    assert set(study["levers"]) == set(levers)  # every default lever trained and drawn
    for lever in set(levers) - {study["reference"]}:
        assert (repo_copy / f"reports/study/figures/{lever}.png").is_file()
    # read from the file: DVC's metrics view keeps numbers only, not the points' lists
    scaled = json.loads((repo_copy / "reports/scaling.json").read_text())["series"]
    assert [p["cell"] for p in scaled["improved"]["points"]] == ["improved-tiny"]

    # the confusion data renders with DVC's confusion template
    html = repo_copy / "dvc_plots" / "index.html"
    dvc("plots", "show", "data/evaluation/confusion/improved.csv", "-o", str(html.parent))
    assert html.is_file() and "predicted" in html.read_text()

    # a queued dvc exp grid over the experiment stage: only that stage reruns in each, and
    # every experiment lands in the one MLflow store with its DVC name
    as_conf_profile(repo_copy)
    commit(repo_copy, "tiny results")
    queued = dvc("exp", "run", "--queue", "-S", "model=baseline,improved",
                 "-S", "optimizer=sgd")
    assert queued.count("Queued experiment") == 2
    run_queue(repo_copy)
    shown = json.loads(dvc("exp", "show", "--json"))
    experiments = [exp for rev in shown for exp in (rev.get("experiments") or [])]
    assert len(experiments) == 2
    models = set()
    for exp in experiments:
        (run,) = exp["revs"]
        metrics = run["data"]["metrics"]["reports/experiment.json"]["data"]
        assert metrics["optimizer"] == "sgd" and 0.0 <= metrics["test_accuracy"] <= 1.0
        models.add(metrics["model"])
    # an experiment's model is named where it equals a headline model's section, else by its
    # filters (quadtrav.experiment.run): the tiny baseline trains on train60, not train12
    assert models == {"cnn5-5-5", "improved"}
    client = MlflowClient(tracking_uri=isolated_mlflow)
    runs = client.search_runs([client.get_experiment_by_name("quadtrav").experiment_id],
                              "tags.experiment = '1' and tags.optimizer = 'sgd'")
    assert {r.data.tags["dvc_experiment"] for r in runs} == {e["name"] for e in experiments}

    # a change to the improved model makes stale exactly the stages that read its settings
    # (the params each declares), and the ablation retrains that model's cell only
    cfg = OmegaConf.load(repo_copy / "params.yaml")
    cfg.models.improved.dropout = 0.25
    (repo_copy / "params.yaml").write_text(params_text(cfg))
    # (the stages downstream of these rerun when their outputs change: DVC's own rule)
    stale = set(json.loads(dvc("status", "dvc.yaml", "--json")))  # not the profiles
    assert stale == {"train@improved", "ablation", "protocols", "compare"}, stale
    again = dvc("repro", "--single-item", "ablation")
    assert all(f"ablation baseline-tiny: seed {s} done before, kept" in again for s in (0, 1))
    assert "ablation improved-tiny: seed 0 done before" not in again
    assert "ablation" not in json.loads(dvc("status", "dvc.yaml", "--json"))


def commit(repo: Path, message: str) -> None:
    subprocess.run(["git", "add", "-A"], cwd=repo, check=True)
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@example.com", "commit",
                    "-qm", message], cwd=repo, check=True)


def as_conf_profile(repo: Path) -> None:
    """Make the copy's conf/ compose to its (tiny) params.yaml, as `dvc exp run -S` composes
    conf/ with the overrides (DVC's Hydra mode): every section but the experiment's own
    model and optimizer, which the grid selects, becomes a profile in its defaults."""
    params = OmegaConf.load(repo / "params.yaml")
    for key in ("model", "optimizer"):
        params.pop(key)
    # a merge cannot drop the default grid's cells: the tiny grid replaces the group's file
    (repo / "conf/ablation/default.yaml").write_text(OmegaConf.to_yaml(params.pop("ablation")))
    profile = repo / "conf/profile/tiny_test.yaml"
    profile.parent.mkdir(exist_ok=True)
    profile.write_text("# @package _global_\n" + OmegaConf.to_yaml(params))
    config = repo / "conf/config.yaml"
    config.write_text(config.read_text().replace(  # before the overrides, which end the list
        "  - experiment: default\n", "  - experiment: default\n  - profile: tiny_test\n", 1))
    assert params_text(compose(root=repo)) == (repo / "params.yaml").read_text()


def run_queue(repo: Path, timeout_s: float = 600.0) -> None:
    """``dvc queue start`` and wait until no queued experiment is left, or fail."""
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    subprocess.Popen([sys.executable, "-m", "dvc", "queue", "start", "-j", "1"], cwd=repo,
                     env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        status = run_dvc(repo, "queue", "status")
        failed = [line.split()[1] for line in status.splitlines()
                  if line.rstrip().endswith("Failed")]
        if failed:
            logs = run_dvc(repo, "queue", "logs", failed[0])
            pytest.fail(f"a queued experiment failed:\n{status}\n{logs[-3000:]}")
        if "Queued" not in status and "Running" not in status:
            run_dvc(repo, "queue", "stop")
            return
        time.sleep(3)
    pytest.fail(f"queued experiments still running after {timeout_s} s")
