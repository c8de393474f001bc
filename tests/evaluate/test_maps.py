"""Traversability maps: the dataset's patches at every pose, heading conventions, lookups,
files, the figure and the ``quadtrav traversability-map`` command."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from quadtrav.cli import app
from quadtrav.dataset.config import PatchConfig
from quadtrav.dataset.patches import extract
from quadtrav.errors import QuadtravError
from quadtrav.evaluate import maps
from quadtrav.evaluate.classifiers import Classifier, CNNClassifier
from quadtrav.evaluate.map_figure import map_figure
from quadtrav.evaluate.maps import TraversabilityMap, traversability_map, traversability_maps
from quadtrav.heightmap import Heightmap
from quadtrav.npz import npz_bytes
from quadtrav.train.checkpoint import save_checkpoint
from quadtrav.train.model import build_cnn
from tests.conftest import ROOT, assert_one_line_error

PATCH = PatchConfig(size=32, side_m=1.6, ahead_m=0.3)


def tiny_arch(patch_size: int = 32) -> dict:
    return {"patch_size": patch_size, "input_scale": 10.0, "filters": [4, 4], "kernel_size": 3,
            "padding": "valid", "batchnorm": True, "pool": "each", "pool_size": 2, "dense": 8,
            "dropout": 0.0}


@pytest.fixture
def cnn() -> CNNClassifier:
    torch.manual_seed(0)
    net = build_cnn(tiny_arch())
    with torch.no_grad():  # non-trivial batchnorm statistics, so eval mode matters
        for module in net.modules():
            if isinstance(module, torch.nn.BatchNorm2d):
                module.running_mean.uniform_(-0.5, 0.5)
                module.running_var.uniform_(0.5, 2.0)
    return CNNClassifier(net, name="tiny", chunk=100)


@pytest.fixture
def rough() -> Heightmap:
    rng = np.random.default_rng(1)
    return Heightmap(rng.normal(0.0, 0.1, (41, 41)), 0.05, {"name": "rough"})


@dataclass
class MeanAhead:
    """Scores a patch by the mean height of its front half: uphill ahead -> less likely."""

    name: str = "mean-ahead"

    def predict(self, patches: np.ndarray) -> np.ndarray:
        ahead = patches[:, :, patches.shape[2] // 2:].mean(axis=(1, 2))
        return (1.0 / (1.0 + np.exp(10.0 * ahead))).astype(np.float32)


def test_map_values_are_the_classifier_on_the_dataset_patch_of_that_pose(cnn, rough):
    assert isinstance(cnn, Classifier)
    tmap = traversability_map(rough, cnn, PATCH, headings=5, stride=4, chunk=77)
    assert tmap.prob.shape == (5, 11, 11) and tmap.prob.dtype == np.float32
    np.testing.assert_allclose(tmap.x, np.arange(0, 41, 4) * 0.05)
    np.testing.assert_allclose(tmap.yaw, 2 * np.pi * np.arange(5) / 5)
    k, iy, ix = np.meshgrid(np.arange(5), [0, 3, 10], [0, 5, 10], indexing="ij")
    k, iy, ix = k.ravel(), iy.ravel(), ix.ravel()
    x, y, yaw = ix * 4 * 0.05, iy * 4 * 0.05, 2 * np.pi * k / 5
    expected = cnn.predict(extract(rough, x, y, yaw, PATCH))
    np.testing.assert_allclose(tmap.prob[k, iy, ix], expected, atol=1e-6)
    assert 0.0 < tmap.prob.min() and tmap.prob.max() < 1.0


def test_several_classifiers_share_one_cut_of_the_patches(cnn, rough, monkeypatch):
    alone = [traversability_map(rough, c, PATCH, headings=3, stride=5, chunk=50)
             for c in (cnn, MeanAhead())]
    calls = []

    def counted(*args, **kwargs):
        calls.append(len(args[1]))
        return extract(*args, **kwargs)

    monkeypatch.setattr(maps, "extract", counted)
    both = traversability_maps(rough, [cnn, MeanAhead()], PATCH, headings=3, stride=5,
                               chunk=50)
    assert sum(calls) == 3 * 9 * 9  # every pose cut once, not once per classifier
    assert [m.classifier for m in both] == ["tiny", "mean-ahead"]
    for one, shared in zip(alone, both, strict=True):
        np.testing.assert_array_equal(shared.prob, one.prob)
        assert shared.meta == one.meta


def test_margin_keeps_cells_away_from_the_edge(cnn, rough):
    tmap = traversability_map(rough, cnn, PATCH, headings=1, stride=2, margin_m=0.5)
    assert tmap.x[0] == pytest.approx(0.5) and tmap.x[-1] == pytest.approx(1.5)
    with pytest.raises(ValueError, match="leaves no cells"):
        traversability_map(rough, cnn, PATCH, headings=1, margin_m=1.1)


def test_heading_dependence_on_a_slope():
    """A plane rising along +x: heading 0 looks uphill, pi downhill, pi/2 and 3pi/2 across."""
    n = 81
    heights = np.tile(0.3 * np.arange(n) * 0.05, (n, 1))
    plane = Heightmap(heights, 0.05)
    tmap = traversability_map(plane, MeanAhead(), PATCH, headings=4, stride=20)
    centre = tmap.prob[:, 2, 2]  # x = y = 2 m: every patch lies inside the map
    assert centre[0] < centre[1] < centre[2]
    assert centre[1] == pytest.approx(centre[3], abs=1e-6)
    assert tmap.minimum()[2, 2] == centre[0]


def small_map() -> TraversabilityMap:
    rng = np.random.default_rng(2)
    prob = rng.random((4, 3, 5)).astype(np.float32)
    return TraversabilityMap(prob, x=0.5 + 0.1 * np.arange(5), y=1.0 + 0.2 * np.arange(3),
                             yaw=2 * np.pi * np.arange(4) / 4, classifier="random",
                             meta={"heightmap": "none"})


def test_minimum_is_over_headings():
    tmap = small_map()
    np.testing.assert_array_equal(tmap.minimum(), tmap.prob.min(axis=0))
    assert tmap.minimum().shape == (3, 5)


def test_save_and_load_round_trip_deterministically(tmp_path):
    tmap = small_map()
    path = tmap.save(tmp_path / "map.npz")
    loaded = TraversabilityMap.load(path)
    for key in ("prob", "x", "y", "yaw"):
        np.testing.assert_array_equal(getattr(loaded, key), getattr(tmap, key))
    assert loaded.classifier == "random" and loaded.meta == {"heightmap": "none"}
    assert loaded.save(tmp_path / "again.npz").read_bytes() == path.read_bytes()


def test_lookup_interpolates_within_the_map_and_is_zero_outside():
    tmap = small_map()
    k, iy, ix = (a.ravel() for a in np.meshgrid(range(4), range(3), range(5), indexing="ij"))
    at_grid = tmap.lookup(tmap.x[ix], tmap.y[iy], tmap.yaw[k])
    np.testing.assert_allclose(at_grid, tmap.prob[k, iy, ix], atol=1e-6)
    p = tmap.prob.astype(np.float64)
    x, y = tmap.x[1], tmap.y[2]
    # halfway between headings 1 and 2, and between the last heading and 2 pi = heading 0
    assert tmap.lookup(x, y, 0.75 * np.pi) == pytest.approx((p[1, 2, 1] + p[2, 2, 1]) / 2)
    wrap = (p[3, 2, 1] + p[0, 2, 1]) / 2
    assert tmap.lookup(x, y, 1.75 * np.pi) == pytest.approx(wrap, abs=1e-6)
    assert tmap.lookup(x, y, -0.25 * np.pi) == pytest.approx(wrap, abs=1e-6)
    assert tmap.lookup(x, y, 0.75 * np.pi + 4 * np.pi) == pytest.approx(
        tmap.lookup(x, y, 0.75 * np.pi), abs=1e-6)
    # bilinear between cells: the centre of four cells at heading 0 is their mean
    centre = tmap.lookup((tmap.x[1] + tmap.x[2]) / 2, (tmap.y[0] + tmap.y[1]) / 2, 0.0)
    assert centre == pytest.approx(p[0, 0:2, 1:3].mean(), abs=1e-6)
    # outside (any side) and non-finite poses are not traversable
    outside = tmap.lookup([0.49, 0.91, 0.6, 0.6, np.nan], [1.2, 1.2, 0.99, 1.41, 1.2], 0.0)
    np.testing.assert_array_equal(outside, 0.0)
    assert tmap.lookup(np.full((2, 3), x), y, 0.0).shape == (2, 3)


def map_file(path: Path, **changes) -> Path:
    """:func:`small_map` written to ``path`` with some arrays replaced, as any tool might."""
    tmap = small_map()
    arrays = {"prob": tmap.prob, "x": tmap.x, "y": tmap.y, "yaw": tmap.yaw, **changes}
    path.write_bytes(npz_bytes(arrays, {"classifier": "random"}))
    return path


def with_cell(value: float) -> np.ndarray:
    prob = small_map().prob.copy()
    prob[2, 1, 3] = value
    return prob


BAD_MAPS = {  # what is wrong: (the arrays replaced, what the error says)
    "nan": ({"prob": with_cell(np.nan)}, "prob must be finite, got 1 NaN or infinite "
                                         "value(s), the first nan at [2, 1, 3] (k, iy, ix)"),
    "inf": ({"prob": with_cell(-np.inf)}, "prob must be finite"),
    "above 1": ({"prob": with_cell(1.5)}, "prob must lie within [0, 1], got 1 value(s) "
                                          "outside, the first 1.5 at [2, 1, 3]"),
    "below 0": ({"prob": with_cell(-0.01)}, "prob must lie within [0, 1]"),
    "shape": ({"prob": np.zeros((4, 5, 3), np.float32)}, "prob must be (K, ny, nx) = "
                                                        "(4, 3, 5), got (4, 5, 3)"),
    "headings in degrees": ({"yaw": np.array([0.0, 90.0, 180.0, 270.0])},
                            "yaw must be 2 pi k / 4 for k = 0..3, got 90 at [1]"),
    "headings from -pi": ({"yaw": 2 * np.pi * np.arange(4) / 4 - np.pi}, "yaw must be"),
    "headings unordered": ({"yaw": 2 * np.pi * np.array([0, 2, 1, 3]) / 4}, "yaw must be"),
    "uneven x": ({"x": np.array([0.5, 0.6, 0.7, 0.85, 0.9])},
                 "x must be evenly spaced, got steps from 0.05 to 0.15"),
    "decreasing y": ({"y": np.array([1.4, 1.2, 1.0])}, "y must increase, got 1.4 to 1"),
    "repeated y": ({"y": np.array([1.0, 1.0, 1.0])}, "y must increase"),
    "nan x": ({"x": np.array([0.5, np.nan, 0.7, 0.8, 0.9])}, "x must be finite, got nan at [1]"),
    "2-d x": ({"x": np.zeros((1, 5))}, "x must be a non-empty 1-D array, got shape (1, 5)"),
    "no headings": ({"yaw": np.zeros(0), "prob": np.zeros((0, 3, 5), np.float32)},
                    "yaw must be a non-empty 1-D array"),
    "text": ({"prob": np.full((4, 3, 5), "0.5")}, "prob must hold real numbers, got dtype <U3"),
    "complex": ({"yaw": np.zeros(4, complex)}, "yaw must hold real numbers"),
}


@pytest.mark.parametrize("fault", sorted(BAD_MAPS))
def test_a_bad_map_file_is_one_error_naming_it(tmp_path, fault):
    changes, problem = BAD_MAPS[fault]
    path = map_file(tmp_path / "bad.npz", **changes)
    with pytest.raises(QuadtravError) as caught:
        TraversabilityMap.load(path)
    assert caught.value.where == str(path)
    assert caught.value.problem.startswith("not a traversability map (")
    assert problem in caught.value.problem and "\n" not in str(caught.value)


def test_a_bad_map_is_refused_when_made_too():
    tmap = small_map()
    with pytest.raises(ValueError, match="prob must be finite"):
        TraversabilityMap(with_cell(np.nan), tmap.x, tmap.y, tmap.yaw)


def test_float_rounded_axes_and_headings_still_load(tmp_path):
    """float32 coordinates and headings (another tool's file) are within the tolerance."""
    tmap = small_map()
    rounded = {key: getattr(tmap, key).astype(np.float32) for key in ("x", "y", "yaw")}
    loaded = TraversabilityMap.load(map_file(tmp_path / "f32.npz", **rounded))
    for key, values in rounded.items():
        np.testing.assert_array_equal(getattr(loaded, key), values.astype(np.float64))
    single = map_file(tmp_path / "one.npz", prob=tmap.prob[:1, :1, :1], x=tmap.x[:1],
                      y=tmap.y[:1], yaw=np.zeros(1))
    assert TraversabilityMap.load(single).prob.shape == (1, 1, 1)


def test_figure_draws_terrain_maps_and_truth(cnn, rough, tmp_path):
    from quadtrav.figures import save_png

    tmap = traversability_map(rough, cnn, PATCH, headings=2, stride=8)
    truth = (np.array([0.5, 1.0, 1.5]), np.array([0.5, 1.0, 1.5]), np.array([1, 0, 1]))
    fig = map_figure(rough, [tmap, tmap], truth=truth)
    assert len(fig.axes) == 6  # three panels, three colourbars
    assert save_png(fig, tmp_path / "map.png").stat().st_size > 0


@pytest.fixture
def map_inputs(tmp_path: Path, rough: Heightmap) -> tuple[Path, Path]:
    heightmap = rough.save(tmp_path / "rough.npz")
    torch.manual_seed(0)
    net = build_cnn(tiny_arch())
    checkpoint = save_checkpoint(tmp_path / "models" / "tiny" / "best.ckpt", net,
                                 net.state_dict(), {"model": "tiny"})
    return heightmap, checkpoint


def test_command_writes_the_map_and_its_figure(map_inputs, tmp_path):
    heightmap, checkpoint = map_inputs
    out = tmp_path / "out"
    result = CliRunner().invoke(app, [
        "traversability-map", str(heightmap), "--checkpoint", str(checkpoint),
        "--headings", "4", "--stride", "5", "--out", str(out), "--no-progress",
        "--params", str(ROOT / "params.yaml")])
    assert result.exit_code == 0, result.output
    assert "% of cells traversable" in result.stdout and result.stdout.count("\n") == 1
    tmap = TraversabilityMap.load(out / "rough.npz")
    assert tmap.prob.shape == (4, 9, 9) and tmap.classifier == "tiny"
    assert (out / "rough.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_command_rejects_a_checkpoint_of_another_patch_size(map_inputs, tmp_path):
    heightmap, _ = map_inputs
    net = build_cnn(tiny_arch(patch_size=24))
    checkpoint = save_checkpoint(tmp_path / "p24.ckpt", net, net.state_dict(), {})
    result = CliRunner().invoke(app, [
        "traversability-map", str(heightmap), "--checkpoint", str(checkpoint),
        "--out", str(tmp_path / "out"), "--params", str(ROOT / "params.yaml")])
    assert result.exit_code == 2
    assert "p24.ckpt: takes 24 x 24 patches" in result.stderr
    assert "dataset.patch.size) has 32" in result.stderr


def test_command_with_a_bad_checkpoint_is_one_error_line(map_inputs, tmp_path):
    heightmap, _ = map_inputs
    result = subprocess.run(
        [sys.executable, "-m", "quadtrav.cli", "traversability-map", str(heightmap),
         "--checkpoint", str(tmp_path / "missing.ckpt"), "--out", str(tmp_path / "out")],
        cwd=ROOT, capture_output=True, text=True)
    assert_one_line_error(result, "missing.ckpt", "no such checkpoint")
    assert not (tmp_path / "out").exists()
