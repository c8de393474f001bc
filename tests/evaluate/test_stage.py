"""The evaluate, maps and compare stages on one tiny trained project: metrics, figures and
confusion files per classifier, MLflow logging, traversability maps kept by fingerprint,
and the comparison report over the ablation grid with its per-seed cache."""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import shutil
import statistics
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mlflow.tracking import MlflowClient
from omegaconf import OmegaConf

from quadtrav import tracking
from quadtrav.dataset.records import PatchSet
from quadtrav.errors import QuadtravError
from quadtrav.evaluate import compare
from quadtrav.evaluate import stage as evaluate_stage
from quadtrav.evaluate.classifiers import CNNClassifier
from quadtrav.evaluate.geometric import GeometricClassifier
from quadtrav.evaluate.metrics import classification_metrics
from quadtrav.heightmap import Heightmap
from quadtrav.maps import stage as map_stage
from quadtrav.maps.format import TraversabilityMap, headings_of
from quadtrav.train.checkpoint import read_checkpoint, save_checkpoint
from quadtrav.train.model import build_cnn
from tests.conftest import assert_one_line_error, run_module
from tests.train.conftest import synthetic_set, tiny_params

PATCH = 24
"""Patch side of the dataset and both models (the improved CNN needs at least 22)."""
TERRAINS = ["hills_000", "steps_001", "steps_002"]
FAMILIES = ["hills", "steps"]
MAPPED = TERRAINS[:2]
"""The test terrains that get a heightmap under data/terrains/test/."""
HEADINGS = 4
CELLS = {
    "baseline-train12-adadelta": {"model": "baseline", "train_set": "train12",
                                  "optimizer": "adadelta"},
    "baseline-train60-adadelta": {"model": "baseline", "train_set": "train60",
                                  "optimizer": "adadelta"},
    "improved-train60-adam": {"model": "improved", "train_set": "train60", "optimizer": "adam"},
    "improved-train60-adadelta": {"model": "improved", "train_set": "train60",
                                  "optimizer": "adadelta"},
}
"""Both of the paper's cells, and one change of each factor."""
SEEDS = [0, 1]
CLASSIFIERS = ["geometric", "baseline", "improved"]
FACTORS = ("model", "train_set", "optimizer")
PAPER_FIRST = {"baseline", "train12", "adadelta"}
"""The paper's starting point of each factor: effects read from it to the other value."""


def params_yaml() -> str:
    cfg = OmegaConf.create(yaml.safe_load(tiny_params(max_samples=1200)))
    cfg.dataset.patch.size = PATCH
    for name in cfg.models:
        cfg.models[name].patch_size = PATCH
    cfg.evaluate.bootstrap.resamples = 50
    cfg.evaluate.maps.merge_with({"headings": HEADINGS, "stride": 10})
    cfg.navigate.tune.set = "test"  # only the test terrains are mapped here
    cfg.ablation = OmegaConf.merge(cfg.ablation, {"seeds": SEEDS, "max_samples": 400,
                                                  "epoch_samples": 200, "patience": 2})
    cfg.ablation.cells = CELLS
    assert {row.cell for row in cfg.evaluate.paper.values()} <= set(CELLS)
    return yaml.safe_dump(OmegaConf.to_container(cfg, resolve=True), sort_keys=False)


def make_test_set() -> PatchSet:
    """Three terrains of two families (100 patches each), poses inside the heightmaps."""
    parts = [synthetic_set(100, seed=10 + i, patch=PATCH) for i in range(len(TERRAINS))]
    rng = np.random.default_rng(5)
    n = sum(len(p) for p in parts)
    terrain = np.repeat(np.arange(len(TERRAINS)), [len(p) for p in parts])
    pose = np.column_stack([rng.uniform(0.3, 2.7, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    return PatchSet(
        patches=np.concatenate([p.patches for p in parts]),
        label=np.concatenate([p.label for p in parts]),
        advancement=np.concatenate([p.advancement for p in parts]),
        terrain=terrain.astype(np.int16),
        family=np.array([0, 1, 1], np.int16)[terrain],
        pose=pose.astype(np.float32),
        meta={"set": "test", "terrains": TERRAINS, "families": FAMILIES},
    )


def heightmap(name: str, seed: int) -> Heightmap:
    """3 x 3 m at 0.05 m: gentle noise, and a 0.3 m step on the 'steps' terrain."""
    rng = np.random.default_rng(seed)
    heights = rng.normal(0.0, 0.01, (61, 61))
    if name.startswith("steps"):
        heights[:, 30:] += 0.3
    return Heightmap(heights, 0.05, meta={"name": name})


@pytest.fixture
def project(trained: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(trained)
    return trained


def read_json(path: str | Path) -> dict:
    return json.loads(Path(path).read_text())


def sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# --- evaluate ---------------------------------------------------------------------------

def test_evaluate_writes_metrics_of_every_classifier(project):
    test = PatchSet.load("data/datasets/test.npz")
    results = read_json("evaluate_results.json")
    assert list(results) == CLASSIFIERS
    for name in CLASSIFIERS:
        metrics = read_json(f"reports/metrics/{name}.json")
        assert metrics == results[name]
        for key in ("accuracy", "balanced_accuracy", "auc", "fpr", "ci95"):
            assert key in metrics, (name, key)
        ci = metrics["ci95"]["accuracy"]
        assert ci["low"] <= metrics["accuracy"] <= ci["high"], (name, metrics["accuracy"], ci)
        assert sorted(metrics["per_family"]) == sorted(FAMILIES)
        per_terrain = read_json(f"reports/per_terrain/{name}.json")
        assert sorted(per_terrain) == sorted(TERRAINS)
        assert [per_terrain[t]["samples"] for t in TERRAINS] == [100, 100, 100]
        assert sum(row["samples"] for row in metrics["per_family"].values()) == len(test)
        counts = metrics["confusion"]
        assert sorted(counts) == ["fn", "fp", "tn", "tp"]
        assert sum(counts.values()) == len(test)
        assert counts["tp"] + counts["fn"] == int(test.label.sum())
        assert metrics["accuracy"] == pytest.approx((counts["tp"] + counts["tn"]) / len(test),
                                                    abs=1e-6)
        assert Path(f"reports/evaluation/{name}_confusion.png").stat().st_size > 0
    assert Path("reports/evaluation/per_family.png").stat().st_size > 0
    # the synthetic sets are separable (half of each class): far above chance, though the
    # tiny budget leaves it below 0.8 on some CPUs (0.797 on an AMD EPYC, its float sums)
    assert results["improved"]["accuracy"] > 0.75


def test_evaluate_records_what_each_metrics_file_was_made_from(project):
    threshold = yaml.safe_load(Path("params.yaml").read_text())["evaluate"]["threshold"]
    test_sha = sha256("data/datasets/test.npz")
    for name in CLASSIFIERS:
        made = read_json(f"reports/metrics/{name}.json")["provenance"]
        assert made["threshold"] == threshold
        assert made["test_set"] == "test" and made["test_sha256"] == test_sha
        assert len(json.dumps(made)) < 2000, made  # a record, never weights
    geometric = read_json("reports/metrics/geometric.json")["provenance"]
    assert geometric["classifier_sha256"] == sha256("data/evaluation/geometric.json")
    assert geometric["fit_set"] == "train60"
    assert geometric["fit_sha256"] == sha256("data/datasets/train60.npz")
    for model in ("baseline", "improved"):
        made = read_json(f"reports/metrics/{model}.json")["provenance"]
        checkpoint = f"data/models/{model}/best.ckpt"
        assert made["checkpoint_sha256"] == sha256(checkpoint)
        stored = read_checkpoint(checkpoint)
        assert made["info"] == stored["info"] and made["architecture"] == stored["architecture"]
        assert made["info"]["model"] == model
        assert {"train_set", "optimizer", "seed", "epoch"} <= set(made["info"])
    baseline = read_json("reports/metrics/baseline.json")["provenance"]
    assert baseline["info"]["train_set"] == "train12"
    assert baseline["info"]["optimizer"] == "adadelta"
    assert baseline["architecture"]["filters"] == [5, 5, 5]


def test_evaluate_confusion_files_and_predictions_match_the_metrics(project):
    test = PatchSet.load("data/datasets/test.npz")
    predictions = np.load("data/evaluation/predictions.npz")
    np.testing.assert_array_equal(predictions["label"], test.label)
    names = {0: "blocked", 1: "traversable"}
    for name in CLASSIFIERS:
        metrics = read_json(f"reports/metrics/{name}.json")
        prob = predictions[f"prob_{name}"]
        assert prob.shape == (len(test),)
        recomputed = classification_metrics(test.label.astype(np.int64), prob)
        assert recomputed["accuracy"] == pytest.approx(metrics["accuracy"], abs=1e-6)
        assert recomputed["fpr"] == pytest.approx(metrics["fpr"], abs=1e-6)
        with open(f"data/evaluation/confusion/{name}.csv", newline="") as handle:
            rows = list(csv.DictReader(handle))
        assert len(rows) == len(test)
        assert [row["actual"] for row in rows] == [names[int(v)] for v in test.label]
        assert [row["predicted"] for row in rows] == [names[int(p >= 0.5)] for p in prob]
    # the fitted baseline, as the maps stage reloads it, predicts what was evaluated
    geometric = GeometricClassifier.from_dict(read_json("data/evaluation/geometric.json"))
    np.testing.assert_allclose(geometric.predict(test.patches), predictions["prob_geometric"],
                               atol=1e-6)


def test_evaluate_logs_test_metrics_to_each_models_training_run(project, isolated_mlflow):
    client = MlflowClient(tracking_uri=isolated_mlflow)
    for model in ("baseline", "improved"):
        metrics = read_json(f"reports/metrics/{model}.json")
        run = client.get_run(read_json(f"data/models/{model}/run.json")["run_id"])
        assert run.info.run_name.startswith(f"train-{model}-")  # the training run itself
        assert run.data.metrics["test_accuracy"] == pytest.approx(metrics["accuracy"])
        assert run.data.metrics["test_accuracy_ci95_low"] == pytest.approx(
            metrics["ci95"]["accuracy"]["low"])
        assert "best_val_acc" in run.data.metrics  # still its training metrics too
        assert run.data.tags["test_set"] == "test"
        logged = {a.path for a in client.list_artifacts(run.info.run_id, "evaluation")}
        assert f"evaluation/{model}.json" in logged
    experiment = client.get_experiment_by_name(tracking.DEFAULT_EXPERIMENT)
    runs = client.search_runs([experiment.experiment_id],
                              "attributes.run_name = 'evaluate-geometric'")
    geometric = read_json("reports/metrics/geometric.json")
    mine = [r for r in runs
            if r.data.metrics.get("test_accuracy") == pytest.approx(geometric["accuracy"])
            and r.data.metrics.get("test_fpr") == pytest.approx(geometric["fpr"])]
    assert mine, [r.data.metrics for r in runs]
    assert mine[0].data.tags["model"] == "geometric"


def test_evaluate_names_a_missing_checkpoint_and_its_stage(project, tmp_path):
    with pytest.raises(QuadtravError) as caught:
        evaluate_stage.run(models_dir=tmp_path / "models", eval_dir=tmp_path / "eval",
                           metrics_dir=tmp_path / "metrics", figures_dir=tmp_path / "figures",
                           per_terrain_dir=tmp_path / "per_terrain")
    message = str(caught.value)
    assert str(tmp_path / "models" / "baseline" / "best.ckpt") in message
    assert "dvc repro train@baseline" in message
    assert not any(tmp_path.glob("*/*"))  # nothing written


def latest_stage_run(stage: str):
    """The newest MLflow run of ``stage`` in the project's experiment."""
    import mlflow

    runs = mlflow.search_runs(experiment_names=["quadtrav"], output_format="list",
                              filter_string=f"tags.stage = '{stage}'",
                              order_by=["attributes.start_time DESC"], max_results=1)
    assert runs, f"no MLflow run of stage {stage}"
    return runs[0]


def assert_run_spans(run, began: float, ended: float) -> None:
    """The run started when the stage did and lasted as long (seconds since the epoch)."""
    start, end = run.info.start_time / 1000, run.info.end_time / 1000
    assert began - 0.01 <= start <= began + 0.5 and end <= ended + 0.01
    assert end - start >= 0.9 * (ended - began) - 0.05


# --- maps -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def mapped(trained: Path) -> Path:
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(trained)
        map_stage.run()
    return trained


def map_files() -> dict[Path, bytes]:
    return {path: path.read_bytes() for path in sorted(Path("data/maps").glob("*/*.npz"))}


def test_maps_cover_every_terrain_and_classifier(mapped, project):
    for name in CLASSIFIERS:
        for terrain in MAPPED:
            tmap = TraversabilityMap.load(Path("data/maps") / name / f"{terrain}.npz")
            assert tmap.classifier == name
            assert tmap.headings == HEADINGS
            np.testing.assert_allclose(tmap.yaw, headings_of(HEADINGS))
            assert tmap.meta["terrain"] == terrain and tmap.meta["stride"] == 10
            step = 10 * tmap.meta["lattice"]["spacing_m"]  # every 10th lattice point
            assert tmap.step == pytest.approx(step)
            grid = tmap.to_grid()  # the terrain (61 samples) on cells of that step
            cells = int(np.floor(60 * tmap.meta["resolution"] / step + 1e-9)) + 1
            assert grid.prob.shape == (HEADINGS, cells, cells)
            assert np.all((grid.prob >= 0) & (grid.prob <= 1))
    assert sorted(p.stem for p in Path("reports/maps").glob("*.png")) == sorted(MAPPED)
    # the step ahead of the robot on the steps terrain: less traversable than the hills
    flat = TraversabilityMap.load("data/maps/improved/hills_000.npz")
    step = TraversabilityMap.load("data/maps/improved/steps_001.npz")
    assert step.minimum().mean() < flat.minimum().mean()


def test_maps_stage_run_spans_the_stage(mapped, project, isolated_mlflow):
    began = time.time()
    map_stage.run()  # every map kept: the figures are the work
    ended = time.time()
    run = latest_stage_run("maps")
    assert_run_spans(run, began, ended)
    assert run.data.metrics["kept"] == len(CLASSIFIERS) * len(MAPPED)
    assert run.data.metrics["computed"] == 0


def test_maps_are_kept_until_a_setting_changes(mapped, project, monkeypatch, tmp_path):
    before = map_files()
    assert len(before) == len(CLASSIFIERS) * len(MAPPED)

    def fail(*args, **kwargs):
        raise AssertionError("a map whose fingerprint matches was recomputed")

    with monkeypatch.context() as patch:
        patch.setattr(map_stage, "traversability_maps", fail)
        map_stage.run()
    assert map_files() == before

    maps_dir = tmp_path / "maps"  # a copy: the module's maps stay as they were
    shutil.copytree("data/maps", maps_dir)
    map_stage.run(overrides=["evaluate.maps.headings=2"], maps_dir=maps_dir,
                  figures_dir=tmp_path / "figures")
    for path in before:
        tmap = TraversabilityMap.load(maps_dir / path.relative_to("data/maps"))
        assert tmap.headings == 2
    assert map_files() == before


def test_maps_on_a_dask_cluster_equal_the_maps_made_here(mapped, project, tmp_path):
    import dask.config
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, \
            dask.config.set({"scheduler-address": cluster.scheduler_address}):
        shares = map_stage.run(maps_dir=tmp_path / "maps", figures_dir=tmp_path / "figures")
    assert shares == map_stage.run()  # here: every map kept
    for path in map_files():
        here = TraversabilityMap.load(path)
        there = TraversabilityMap.load(tmp_path / "maps" / path.relative_to("data/maps"))
        np.testing.assert_allclose(there.prob, here.prob, rtol=0, atol=1e-6)
        assert there.meta == here.meta
    assert sorted(p.name for p in (tmp_path / "figures").glob("*.png")) == \
        sorted(f"{terrain}.png" for terrain in MAPPED)


# --- compare ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def compared(trained: Path) -> Path:
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(trained)
        result = compare.run()
    (trained / "compare_result.json").write_text(json.dumps(result))
    return trained


def one_factor_pairs() -> list[tuple[str, str, str]]:
    pairs = []
    for a, b in itertools.combinations(CELLS, 2):
        differs = [f for f in FACTORS if CELLS[a][f] != CELLS[b][f]]
        if len(differs) == 1:
            factor = differs[0]
            low, high = sorted((CELLS[a][factor], CELLS[b][factor]),
                               key=lambda value: value not in PAPER_FIRST)
            pairs.append((factor, low, high))
    return pairs


def test_compare_report_has_the_papers_rows_every_cell_and_every_effect(compared, project):
    lines = Path("reports/comparison.md").read_text().splitlines()
    table = [line for line in lines if line.startswith("| ")]
    assert any(line.startswith("| baseline |") and "| 82% |" in line for line in table)
    assert any(line.startswith("| improved |") and "| 96% |" in line for line in table)
    # our setup, from each checkpoint's record: the synthetic sets list one terrain each
    assert any(line.startswith("| baseline | 12 heightmaps, 5-5-5, Adadelta | 82% | "
                               "1 heightmap (train12), 5-5-5, Adadelta, seed 0 | ")
               for line in table), table
    assert any(line.startswith("| improved | 60 heightmaps, 32-64-128, Adam | 96% | "
                               "1 heightmap (train60), 32-64-128, Adam, seed 0 | ")
               for line in table), table
    assert not any("not the paper's setup" in line for line in lines)
    for cell, spec in CELLS.items():
        row = f"| {cell} | {spec['model']} | {spec['train_set']} | {spec['optimizer']} |"
        assert sum(line.startswith(row) for line in lines) == 1, row
    pairs = one_factor_pairs()
    assert len(pairs) == 3  # data, architecture and optimizer, one change each
    start = lines.index("## What each change is worth")
    section = lines[start + 1:next(i for i in range(start + 1, len(lines))
                                   if lines[i].startswith("## "))]
    effect_rows = [line for line in section if line.startswith("| ") and "---" not in line][1:]
    assert len(effect_rows) == len(pairs), effect_rows
    for factor, low, high in pairs:  # in the paper's direction of change
        assert any(line.startswith(f"| {factor} | {low} → {high} |") for line in effect_rows), \
            (factor, low, high, effect_rows)
    assert Path("reports/comparison.png").stat().st_size > 0


def test_compare_stage_run_spans_the_stage_and_holds_each_cell(compared, project,
                                                                isolated_mlflow):
    began = time.time()
    result = compare.run()
    ended = time.time()
    run = latest_stage_run("compare")
    assert_run_spans(run, began, ended)
    for cell in CELLS:
        assert run.data.metrics[f"{cell}.accuracy_mean"] == pytest.approx(
            result["cells"][cell]["mean"]["accuracy"])


def test_compare_summary_is_the_mean_over_the_cached_seeds(compared, project):
    summary = read_json("reports/comparison.json")
    assert summary == read_json("compare_result.json")
    assert sorted(summary["cells"]) == sorted(CELLS)
    assert len(summary["effects"]) == len(one_factor_pairs())
    for cell in CELLS:
        cached = [read_json(f"data/comparison/{cell}-s{seed}.json")["result"] for seed in SEEDS]
        row = summary["cells"][cell]
        assert row["seeds"] == len(SEEDS)
        accuracy = [r["accuracy"] for r in cached]
        assert row["mean"]["accuracy"] == pytest.approx(statistics.fmean(accuracy), abs=1e-6)
        assert row["std"]["accuracy"] == pytest.approx(statistics.stdev(accuracy), abs=1e-6)
        train = read_json(f"data/ablation/{cell}/s0.json")
        assert cached[0]["best_val_acc"] == train["best_val_acc"]
    # a cached figure is the checkpoint's own test accuracy
    test = PatchSet.load("data/datasets/test.npz")
    cell = "improved-train60-adam"
    prob = CNNClassifier.from_checkpoint(f"data/ablation/{cell}/s1/best.ckpt").predict(
        test.patches)
    expected = classification_metrics(test.label.astype(np.int64), prob)["accuracy"]
    assert read_json(f"data/comparison/{cell}-s1.json")["result"]["accuracy"] == \
        pytest.approx(expected, abs=1e-6)


def test_compare_reuses_its_cache_until_the_key_changes(compared, project, monkeypatch,
                                                        tmp_path):
    before = read_json("reports/comparison.json")
    loads = []
    original = CNNClassifier.from_checkpoint.__func__

    def counted(cls, *args, **kwargs):
        loads.append(args[0])
        return original(cls, *args, **kwargs)

    monkeypatch.setattr(CNNClassifier, "from_checkpoint", classmethod(counted))
    out = {"report": tmp_path / "c.md", "figure": tmp_path / "c.png",
           "summary_file": tmp_path / "c.json"}
    assert compare.run(**out) == before
    assert loads == []  # every seed from data/comparison/
    cache_dir = tmp_path / "cache"  # a copy: the module's cache stays as it was
    shutil.copytree("data/comparison", cache_dir)
    metrics_dir = rescored_metrics(tmp_path / "metrics", threshold=0.6)
    at_06 = compare.run(overrides=["evaluate.threshold=0.6"], cache_dir=cache_dir,
                        metrics_dir=metrics_dir, **out)
    # a new threshold: every seed's figures again, from the test scores the ablation kept
    # beside each checkpoint, so no checkpoint is loaded to score the test set again
    assert loads == []
    ablation_dir = tmp_path / "ablation"
    shutil.copytree("data/ablation", ablation_dir)
    for kept in ablation_dir.rglob("best.test.npz"):
        kept.unlink()
    shutil.rmtree(cache_dir)
    again = compare.run(overrides=["evaluate.threshold=0.6"], cache_dir=cache_dir,
                        metrics_dir=metrics_dir, ablation_dir=ablation_dir, **out)
    assert len(loads) == len(CELLS) * len(SEEDS)  # no kept scores: each scored here
    assert again["cells"] == at_06["cells"]  # to the digit: the same scores either way


def test_each_ablation_seed_keeps_its_test_scores_until_its_inputs_change(compared, project,
                                                                         tmp_path):
    from quadtrav.evaluate.scores import scores_file, stored_scores

    test_file = Path("data/datasets/test.npz")
    test = PatchSet.load(test_file)
    for cell in CELLS:
        for seed in SEEDS:
            checkpoint = Path(f"data/ablation/{cell}/s{seed}/best.ckpt")
            assert scores_file(checkpoint).is_file()
            kept = stored_scores(checkpoint, test_file)
            assert kept is not None and kept.shape == (len(test),)
            assert np.array_equal(kept, CNNClassifier.from_checkpoint(checkpoint).predict(
                test.patches))
    checkpoint = Path(f"data/ablation/{next(iter(CELLS))}/s0/best.ckpt")
    other = tmp_path / "test.npz"  # another test set: the kept scores are not its
    flipped = PatchSet.load(test_file)
    flipped.label = 1 - flipped.label
    flipped.save(other)
    assert stored_scores(checkpoint, other) is None
    copy = tmp_path / "s0" / "best.ckpt"  # another checkpoint's bytes: not its either
    copy.parent.mkdir()
    shutil.copy(checkpoint, copy)
    shutil.copy(scores_file(checkpoint), scores_file(copy))
    assert stored_scores(copy, test_file) is not None
    copy.write_bytes(copy.read_bytes() + b"\0")
    assert stored_scores(copy, test_file) is None


def test_compare_names_a_missing_ablation_checkpoint(compared, project, tmp_path):
    ablation_dir = tmp_path / "ablation"
    shutil.copytree("data/ablation", ablation_dir)
    cell = "improved-train60-adadelta"
    (ablation_dir / cell / "s1" / "best.ckpt").unlink()
    with pytest.raises(QuadtravError) as caught:
        compare.run(ablation_dir=ablation_dir, report=tmp_path / "c.md",
                    figure=tmp_path / "c.png", summary_file=tmp_path / "c.json")
    message = str(caught.value)
    assert str(ablation_dir / cell / "s1" / "best.ckpt") in message
    assert "run `dvc repro ablation`" in message
    assert not (tmp_path / "c.md").exists()


def rescored_metrics(metrics_dir: Path, **provenance) -> Path:
    """A copy of reports/metrics/ whose provenance says ``provenance`` (as if evaluate had
    run with it)."""
    shutil.copytree("reports/metrics", metrics_dir)
    for path in metrics_dir.glob("*.json"):
        row = read_json(path)
        row["provenance"].update(provenance)
        path.write_text(json.dumps(row))
    return metrics_dir


def compare_outputs(tmp_path: Path) -> dict[str, Path]:
    return {"report": tmp_path / "c.md", "figure": tmp_path / "c.png",
            "summary_file": tmp_path / "c.json"}


def test_compare_setup_follows_the_checkpoint_record(compared, project, tmp_path):
    """A baseline checkpoint that records another training set: our setup names that set
    (and the number of terrains its dataset file lists), and says plainly that it is not
    the paper's setup of its row; evaluate copies the record into the metrics file."""
    models_dir = tmp_path / "models"
    shutil.copytree("data/models/improved", models_dir / "improved")
    stored = read_checkpoint("data/models/baseline/best.ckpt")
    save_checkpoint(models_dir / "baseline" / "best.ckpt", build_cnn(stored["architecture"]),
                    stored["state_dict"], {**stored["info"], "train_set": "train60"})
    data_dir = tmp_path / "datasets"  # train60 as a set of four terrains
    shutil.copytree("data/datasets", data_dir)
    train60 = PatchSet.load(data_dir / "train60.npz")
    train60.terrain = (np.arange(len(train60)) % 4).astype(np.int16)
    train60.meta["terrains"] = ["t0", "t1", "t2", "t3"]
    train60.save(data_dir / "train60.npz")
    out = {name: tmp_path / name for name in ("eval", "metrics", "figures", "per_terrain")}
    evaluate_stage.run(data_dir=data_dir, models_dir=models_dir, eval_dir=out["eval"],
                       metrics_dir=out["metrics"], figures_dir=out["figures"],
                       per_terrain_dir=out["per_terrain"])
    assert read_json(out["metrics"] / "baseline.json")["provenance"]["info"]["train_set"] \
        == "train60"
    cache_dir = tmp_path / "cache"
    shutil.copytree("data/comparison", cache_dir)
    compare.run(data_dir=data_dir, metrics_dir=out["metrics"], cache_dir=cache_dir,
                **compare_outputs(tmp_path))
    table = [line for line in (tmp_path / "c.md").read_text().splitlines()
             if line.startswith("| ")]
    (baseline,) = [line for line in table if line.startswith("| baseline |")]
    assert baseline.startswith(
        "| baseline | 12 heightmaps, 5-5-5, Adadelta | 82% | 4 heightmaps (train60), 5-5-5, "
        "Adadelta, seed 0; **not the paper's setup** (cell `baseline-train12-adadelta`): "
        "trained on train60, not train12 | "), baseline
    assert "(train12)" not in baseline
    (improved,) = [line for line in table if line.startswith("| improved |")]
    assert "| 4 heightmaps (train60), 32-64-128, Adam, seed 0 | " in improved
    assert "not the paper's setup" not in improved


def test_compare_refuses_figures_at_another_threshold(compared, project, tmp_path):
    with pytest.raises(QuadtravError) as caught:
        compare.run(overrides=["evaluate.threshold=0.6"], **compare_outputs(tmp_path))
    error = caught.value
    assert error.where == str(Path("reports/metrics/geometric.json"))
    assert "threshold 0.5" in error.problem and "evaluate.threshold=0.6" in error.problem
    assert not any(tmp_path.iterdir())  # nothing written
    # and from the command line: one error line, no traceback
    result = run_module("quadtrav.evaluate.compare", "evaluate.threshold=0.6", cwd=project)
    assert_one_line_error(result, "reports/metrics/geometric.json", "threshold 0.5",
                          "evaluate.threshold=0.6")


def test_compare_refuses_figures_on_another_test_file(compared, project, tmp_path):
    data_dir = tmp_path / "datasets"
    shutil.copytree("data/datasets", data_dir)
    test = PatchSet.load(data_dir / "test.npz")
    test.label[0] = 1 - test.label[0]  # one label differs: another test set
    test.save(data_dir / "test.npz")
    with pytest.raises(QuadtravError) as caught:
        compare.run(data_dir=data_dir, **compare_outputs(tmp_path))
    error = caught.value
    assert error.where == str(Path("reports/metrics/geometric.json"))
    assert f"sha256 {sha256('data/datasets/test.npz')[:12]}" in error.problem
    assert f"{data_dir / 'test.npz'} has sha256 {sha256(data_dir / 'test.npz')[:12]}" \
        in error.problem
    assert not (tmp_path / "c.md").exists()


def test_compare_refuses_a_metrics_file_without_provenance(compared, project, tmp_path):
    metrics_dir = tmp_path / "metrics"
    shutil.copytree("reports/metrics", metrics_dir)
    old = read_json(metrics_dir / "improved.json")
    del old["provenance"]
    (metrics_dir / "improved.json").write_text(json.dumps(old))
    with pytest.raises(QuadtravError) as caught:
        compare.run(metrics_dir=metrics_dir, **compare_outputs(tmp_path))
    assert caught.value.where == str(metrics_dir / "improved.json")
    assert "no provenance" in caught.value.problem
    assert "dvc repro evaluate" in caught.value.problem
    assert not (tmp_path / "c.md").exists()
