"""The terrain stage as users run it: standalone, and through `dvc repro`."""

import json
from pathlib import Path

import mlflow
import pytest

from quadtrav.config import compose, params_text
from quadtrav.heightmap import Heightmap
from quadtrav.terrain.families import FAMILIES
from quadtrav.terrain.stage import run

from ..conftest import run_dvc


@pytest.fixture
def small_params(tmp_path: Path) -> Path:
    path = tmp_path / "params.yaml"
    path.write_text(params_text(compose(["terrain=small"])))
    return path


def run_small(params: Path, root: Path, *overrides: str) -> dict:
    return run(params, list(overrides), out_dir=root / "data/terrains",
               figure_dir=root / "reports/terrain", metrics_file=root / "reports/terrain.json")


def test_writes_sets_index_figures_metrics_and_mlflow_run(tmp_path: Path, small_params: Path):
    index = run_small(small_params, tmp_path)
    out = tmp_path / "data/terrains"
    assert {p.name for p in out.iterdir()} == {"train60", "train12", "val", "test", "index.json"}
    for set_name, maps in index.items():
        files = sorted((out / set_name).glob("*.npz"))
        assert [f.name for f in files] == sorted(Path(m["file"]).name for m in maps)
        for entry in maps:
            heightmap = Heightmap.load(out / entry["file"])
            assert heightmap.meta["family"] == entry["family"] in FAMILIES
            assert heightmap.shape == (61, 61)  # small: 6 m at 0.1 m
        assert (tmp_path / f"reports/terrain/{set_name}.png").stat().st_size > 10_000
    metrics = json.loads((tmp_path / "reports/terrain.json").read_text())
    assert metrics["test"]["maps"] == 8 and set(metrics["test"]["families"]) == set(FAMILIES)
    runs = mlflow.search_runs(experiment_names=["quadtrav"], output_format="list",
                              filter_string="tags.stage = 'terrain'",
                              order_by=["attributes.start_time DESC"])
    assert runs[0].data.params["terrain.resolution_m"] == "0.1"
    assert {a.path for a in mlflow.MlflowClient().list_artifacts(runs[0].info.run_id,
                                                                  "figures")} == {
        f"figures/{name}.png" for name in index}


def test_rerun_gives_identical_files(tmp_path: Path, small_params: Path):
    run_small(small_params, tmp_path / "a")
    run_small(small_params, tmp_path / "b")
    for path in sorted((tmp_path / "a/data/terrains").rglob("*.*")):
        twin = tmp_path / "b" / path.relative_to(tmp_path / "a")
        assert path.read_bytes() == twin.read_bytes(), path


def test_bad_config_keeps_previous_output(tmp_path: Path, small_params: Path):
    from quadtrav.errors import QuadtravError

    run_small(small_params, tmp_path)
    before = {p: p.read_bytes() for p in (tmp_path / "data").rglob("*.npz")}
    with pytest.raises(QuadtravError, match="unknown terrain family"):
        run_small(small_params, tmp_path, "terrain.families={lava: {}}")
    after = {p: p.read_bytes() for p in (tmp_path / "data").rglob("*.npz")}
    assert before == after
    assert not [p for p in (tmp_path / "data").iterdir() if p.name.startswith(".")]


@pytest.mark.slow
def test_dvc_repro_terrain_then_nothing_to_rerun(repo_copy: Path):
    def dvc(*args: str) -> str:
        return run_dvc(repo_copy, *args)

    first = dvc("repro", "terrain")
    assert "Running stage 'terrain'" in first
    for set_name, count in {"train60": 60, "train12": 12, "val": 16, "test": 24}.items():
        assert len(list((repo_copy / "data/terrains" / set_name).glob("*.npz"))) == count
        assert (repo_copy / f"reports/terrain/{set_name}.png").is_file()
    second = dvc("repro", "terrain")
    assert "Running stage" not in second and "didn't change" in second
