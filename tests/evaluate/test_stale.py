"""No stale result survives a change: the maps stage's maps, compare's per-checkpoint
scores and evaluate-heightmap's rollouts are kept only while every input file and every
module their command imports are as they were (quadtrav.fingerprint)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from quadtrav import fingerprint
from quadtrav.evaluate import compare
from quadtrav.evaluate.classifiers import CNNClassifier
from quadtrav.heightmap import Heightmap
from quadtrav.maps import stage as map_stage
from tests.conftest import edited_package

from .test_heightmap_eval import FAST, invoke
from .test_heightmap_eval import project as heightmap_project  # noqa: F401
from .test_stage import CELLS, MAPPED, SEEDS, project  # noqa: F401

UNRELATED = "navigate/dwa.py"
"""A module none of these commands imports: editing it must rerun nothing."""


@pytest.fixture
def package_edit(monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    """Hash an edited copy of the package, as if one line of ``relative`` had changed."""
    def edit(relative: str) -> None:
        monkeypatch.setattr(fingerprint, "PACKAGE_DIR",
                            edited_package(tmp_path / relative.replace("/", "_"), relative))
    return edit


def test_maps_follow_their_heightmap_and_their_code(project, monkeypatch, tmp_path,  # noqa: F811
                                                    package_edit):
    maps_dir, figures = tmp_path / "maps", tmp_path / "figures"
    computed: list[str] = []
    original = map_stage.traversability_maps

    def counted(heightmap, classifiers, *args, **kwargs):  # one map per classifier
        computed.extend(f"{heightmap.meta.get('name', '?')}/{c.name}" for c in classifiers)
        return original(heightmap, classifiers, *args, **kwargs)

    monkeypatch.setattr(map_stage, "traversability_maps", counted)

    def run(terrains_dir: Path = Path("data/terrains")) -> int:
        computed.clear()
        map_stage.run(terrains_dir=terrains_dir, maps_dir=maps_dir, figures_dir=figures)
        return len(computed)

    n_maps = run()
    assert n_maps == 3 * len(MAPPED)  # geometric, baseline, improved on every terrain
    package_edit(UNRELATED)
    assert run() == 0
    package_edit("dataset/patches.py")  # the patch geometry the maps are made of
    assert run() == n_maps

    terrains = tmp_path / "terrains"  # one height of one heightmap
    shutil.copytree("data/terrains", terrains)
    victim = terrains / "test" / f"{MAPPED[0]}.npz"
    heightmap = Heightmap.load(victim)
    heightmap.heights[0, 0] += 0.01
    heightmap.save(victim)
    assert run(terrains) == 3


def test_compare_scores_again_what_changed_and_nothing_else(project, monkeypatch,  # noqa: F811
                                                            tmp_path, package_edit):
    """Two keys: a seed's metrics are recomputed when its checkpoint, training record, test
    set or compare's code change; its checkpoint is scored again only when the test scores
    the ablation kept beside it were made from other bytes or other scoring code."""
    ablation_dir, cache_dir = tmp_path / "ablation", tmp_path / "cache"
    shutil.copytree("data/ablation", ablation_dir)
    out = {"report": tmp_path / "c.md", "figure": tmp_path / "c.png",
           "summary_file": tmp_path / "c.json", "ablation_dir": ablation_dir,
           "cache_dir": cache_dir}
    loads: list[str] = []
    computed: list[float] = []
    original = CNNClassifier.from_checkpoint.__func__
    original_metrics = compare.classification_metrics

    def counted(cls, path, *args, **kwargs):
        loads.append(str(path))
        return original(cls, path, *args, **kwargs)

    def counted_metrics(label, prob, threshold):
        computed.append(threshold)
        return original_metrics(label, prob, threshold)

    monkeypatch.setattr(CNNClassifier, "from_checkpoint", classmethod(counted))
    monkeypatch.setattr(compare, "classification_metrics", counted_metrics)

    def run() -> tuple[int, int]:
        """(checkpoints scored, seeds whose metrics were computed)"""
        loads.clear()
        computed.clear()
        compare.run(**out)
        return len(loads), len(computed)

    n_checkpoints = len(CELLS) * len(SEEDS)
    assert run() == (0, n_checkpoints)  # the ablation's kept scores serve
    package_edit(UNRELATED)
    assert run() == (0, 0)
    package_edit("train/model.py")  # how a checkpoint becomes P(traversable)
    assert run() == (n_checkpoints, n_checkpoints)
    assert run() == (0, 0)

    cell = next(iter(CELLS))  # one seed's training record, one byte more
    record = ablation_dir / cell / f"s{SEEDS[0]}.json"
    record.write_text(json.dumps(json.loads(record.read_text()), indent=1) + " ")
    assert run() == (1, 1)  # its kept scores are still from the unedited code


def test_heightmap_rollouts_follow_the_heightmap_and_the_code(heightmap_project,  # noqa: F811
                                                              monkeypatch, package_edit):
    monkeypatch.chdir(heightmap_project)
    rollouts = heightmap_project / "out" / "box" / "rollouts.npz"

    def run() -> str:
        result = invoke(heightmap_project, *FAST[:-1])  # with progress: says what it keeps
        assert result.exit_code == 0, result.output
        return result.stderr

    run()
    first = rollouts.read_bytes()
    package_edit(UNRELATED)
    assert "rollouts kept" in run()
    package_edit("heightmap.py")  # height_at decides falls
    assert "rollouts kept" not in run()
    assert rollouts.read_bytes() != first
    second = rollouts.read_bytes()

    heightmap = Heightmap.load(heightmap_project / "box.npz")
    heightmap.heights[0, 0] += 0.01
    heightmap.save(heightmap_project / "box.npz")
    assert "rollouts kept" not in run()
    assert rollouts.read_bytes() != second
