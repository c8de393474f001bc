"""The evaluate tests' shared project: trained once a session (a worker's session, side by
side), for test_stage.py and test_stale.py alike. Tests copy what they change."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from quadtrav.ablation import stage as ablation_stage
from quadtrav.evaluate import stage as evaluate_stage
from quadtrav.train import stage as train_stage
from tests.train.conftest import synthetic_set

from .test_stage import CELLS, MAPPED, PATCH, heightmap, make_test_set, params_yaml


@pytest.fixture(scope="session")
def trained(tmp_path_factory: pytest.TempPathFactory, isolated_mlflow: str) -> Path:
    """The tiny project with both headline models and every ablation cell trained, and the
    evaluate stage run once (its results in ``evaluate_results.json``)."""
    root = tmp_path_factory.mktemp("evaluate") / "project"
    data = root / "data" / "datasets"
    data.mkdir(parents=True)
    (root / "params.yaml").write_text(params_yaml())
    for name, n, seed in (("train12", 300, 1), ("train60", 400, 2), ("val", 200, 3)):
        synthetic_set(n, seed=seed, patch=PATCH, name=name).save(data / f"{name}.npz")
    make_test_set().save(data / "test.npz")
    for i, name in enumerate(MAPPED):
        heightmap(name, i).save(root / "data" / "terrains" / "test" / f"{name}.npz")
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(root)
        for model in ("baseline", "improved"):
            train_stage.run(model)
        for cell in CELLS:
            ablation_stage.run([cell])
        results = evaluate_stage.run()
    (root / "evaluate_results.json").write_text(json.dumps(results))
    return root
