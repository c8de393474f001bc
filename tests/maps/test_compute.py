"""Computing maps: each heading's lattice, the dense pass against the patch-by-patch
reference, strides and margins, the figure and the ``quadtrav traversability-map`` command."""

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
from quadtrav.config import compose
from quadtrav.dataset.config import PatchConfig
from quadtrav.dataset.patches import extract
from quadtrav.evaluate.classifiers import Classifier, CNNClassifier
from quadtrav.heightmap import Heightmap
from quadtrav.maps import compute
from quadtrav.maps.compute import traversability_map, traversability_maps
from quadtrav.maps.dense import dense_network, dense_probability
from quadtrav.maps.figure import map_figure
from quadtrav.maps.format import TraversabilityMap
from quadtrav.maps.lattice import Region, heading_lattice
from quadtrav.train.checkpoint import save_checkpoint
from quadtrav.train.config import model_config
from quadtrav.train.model import build_cnn
from tests.conftest import ROOT, assert_one_line_error

PATCH = PatchConfig(size=32, side_m=1.6, ahead_m=0.3)


def tiny_arch(patch_size: int = 32, zero_sum: bool = True) -> dict:
    return {"patch_size": patch_size, "input_scale": 10.0, "filters": [4, 4], "kernel_size": 3,
            "padding": "valid", "batchnorm": True, "pool": "each", "pool_size": 2, "dense": 8,
            "dropout": 0.0, "zero_sum_first_layer": zero_sum}


def randomised(net: torch.nn.Module, seed: int) -> torch.nn.Module:
    """Random weights and batchnorm statistics, output layer scaled so P spans (0, 1)."""
    torch.manual_seed(seed)
    with torch.no_grad():
        for module in net.modules():
            if isinstance(module, torch.nn.BatchNorm2d):
                module.running_mean.uniform_(-0.5, 0.5)
                module.running_var.uniform_(0.5, 2.0)
                module.weight.uniform_(0.5, 1.5)
                module.bias.uniform_(-0.2, 0.2)
        last = [m for m in net.modules() if isinstance(m, torch.nn.Linear)][-1]
        last.weight.mul_(30.0)
    return net.eval()


@pytest.fixture
def cnn() -> CNNClassifier:
    torch.manual_seed(0)
    return CNNClassifier(randomised(build_cnn(tiny_arch()), 0), name="tiny", chunk=100)


@pytest.fixture
def rough() -> Heightmap:
    rng = np.random.default_rng(1)
    return Heightmap(np.cumsum(rng.normal(0.0, 0.03, (41, 47)), axis=0), 0.05,
                     {"name": "rough"})


@dataclass
class MeanAhead:
    """Scores a patch by the mean height of its front half: uphill ahead -> less likely."""

    name: str = "mean-ahead"

    def predict(self, patches: np.ndarray) -> np.ndarray:
        ahead = patches[:, :, patches.shape[2] // 2:].mean(axis=(1, 2))
        return (1.0 / (1.0 + np.exp(10.0 * ahead))).astype(np.float32)


def stored_poses(tmap: TraversabilityMap, k: int) -> tuple[np.ndarray, ...]:
    """Rows, columns and world x, y of heading k's computed samples."""
    r, c = np.nonzero(np.isfinite(tmap.prob[k]))
    x = tmap.origin[k, 0] + c * tmap.axes[k, 0, 0] + r * tmap.axes[k, 1, 0]
    y = tmap.origin[k, 1] + c * tmap.axes[k, 0, 1] + r * tmap.axes[k, 1, 1]
    return r, c, x, y


def test_lattice_patches_are_the_dataset_patches_of_their_poses(rough):
    region = Region(0.2, 2.0, 0.3, 1.7)
    for yaw in (0.0, 0.4, 2.5, -1.9):
        lattice = heading_lattice(rough, yaw, PATCH, region)
        x, y = lattice.positions()
        rows, cols = np.nonzero(lattice.inside)
        expected = extract(rough, x[rows, cols], y[rows, cols], np.full(len(rows), yaw), PATCH)
        np.testing.assert_allclose(lattice.patches(rows, cols), expected, atol=1e-12)
        assert region.contains(x, y).sum() <= len(rows)  # the region, plus one cell around


def test_heading_zero_lattice_is_the_heightmap_grid(rough):
    lattice = heading_lattice(rough, 0.0, PATCH, Region(0.5, 1.5, 0.5, 1.0))
    x, y = lattice.positions()
    np.testing.assert_allclose(x[0], 0.05 * (lattice.i0 + np.arange(x.shape[1])), atol=1e-12)
    np.testing.assert_allclose(y[:, 0], 0.05 * (lattice.j0 + np.arange(x.shape[0])), atol=1e-12)


@pytest.mark.parametrize("name", ["baseline", "improved"])
def test_dense_pass_equals_the_patch_path_at_every_lattice_point(name, rough):
    """Both configured architectures, random weights, 4 headings: within 1e-4 in P."""
    arch = model_config(compose(), name).architecture()
    cnn = CNNClassifier(randomised(build_cnn(arch), 3), name=name)
    dense, reference = (traversability_map(rough, cnn, PATCH, headings=4, method=method)
                        for method in ("auto", "patches"))
    assert dense.meta["method"] == "dense" and reference.meta["method"] == "patches"
    np.testing.assert_array_equal(np.isnan(dense.prob), np.isnan(reference.prob))
    assert np.nanmax(np.abs(dense.prob - reference.prob)) < 1e-4
    assert np.nanmax(reference.prob) - np.nanmin(reference.prob) > 0.02  # 200x the tolerance


@pytest.mark.parametrize("heights", ["mean", "standard"])
def test_patches_of_other_heights_map_as_the_dataset_cuts_them(cnn, rough, heights):
    """The lattice's windows are referenced as the geometry says; the dense pass, exact for
    heights less a constant of each patch only, is used for 'mean' and not 'standard'."""
    patch = PatchConfig(size=32, side_m=1.6, ahead_m=0.3, heights=heights)
    lattice = heading_lattice(rough, 0.4, patch, Region(0.2, 2.0, 0.3, 1.7))
    x, y = lattice.positions()
    rows, cols = np.nonzero(lattice.inside)
    expected = extract(rough, x[rows, cols], y[rows, cols], np.full(len(rows), 0.4), patch)
    np.testing.assert_allclose(lattice.patches(rows, cols), expected, atol=1e-8)
    fast, reference = (traversability_map(rough, cnn, patch, headings=4, method=method)
                       for method in ("auto", "patches"))
    assert fast.meta["method"] == ("dense" if heights == "mean" else "lattice")
    assert np.nanmax(np.abs(fast.prob - reference.prob)) < 1e-4


def test_dense_network_refuses_a_cnn_without_zero_sum_kernels():
    with pytest.raises(ValueError, match="zero-sum"):
        dense_network(build_cnn(tiny_arch(zero_sum=False)))


def test_tiles_do_not_change_the_dense_result(cnn):
    heights = np.random.default_rng(0).normal(0, 0.1, (50 + 31, 45 + 31))
    dense = dense_network(cnn.net)
    whole = dense_probability(dense, heights, 32, tile=256)
    np.testing.assert_allclose(dense_probability(dense, heights, 32, tile=7), whole, atol=1e-6)


@pytest.mark.parametrize("stride", [2, 3, 5])
def test_a_strided_dense_pass_gives_the_kept_windows_of_the_full_one(cnn, stride):
    """The head run at the kept windows only (every stride-th, tiles of any size) gives
    the logits the full dense pass gives there."""
    heights = np.random.default_rng(1).normal(0, 0.1, (47 + 31, 38 + 31))
    full = dense_probability(dense_network(cnn.net), heights, 32)
    strided = dense_network(cnn.net, stride)
    assert strided.output_stride == stride
    for tile in (256, 7):
        kept = dense_probability(strided, heights, 32, tile=tile)
        assert kept.shape == full[::stride, ::stride].shape
        np.testing.assert_allclose(kept, full[::stride, ::stride], atol=1e-6)
    inside = np.zeros(kept.shape, bool)
    inside[0, 0] = True  # one kept window: the tiles without it are skipped
    partial = dense_probability(strided, heights, 32, inside, tile=2 * stride)
    assert np.isfinite(partial[:2, :2]).all() and np.isnan(partial[2:, 2:]).all()


def test_map_values_are_the_classifier_on_the_dataset_patch_of_that_pose(cnn, rough):
    assert isinstance(cnn, Classifier)
    tmap = traversability_map(rough, cnn, PATCH, headings=5, stride=4)
    assert tmap.prob.dtype == np.float32 and tmap.headings == 5
    np.testing.assert_allclose(tmap.yaw, 2 * np.pi * np.arange(5) / 5)
    for k in range(5):
        _, _, x, y = stored_poses(tmap, k)
        expected = cnn.predict(extract(rough, x, y, np.full(len(x), tmap.yaw[k]), PATCH))
        np.testing.assert_allclose(tmap.prob[k][np.isfinite(tmap.prob[k])], expected,
                                   atol=1e-5)
    np.testing.assert_allclose(np.hypot(*tmap.axes[:, 0].T), 4 * 0.05)  # every 4th point


def test_lookup_at_lattice_points_returns_the_stored_p_exactly(cnn, rough):
    tmap = traversability_map(rough, cnn, PATCH, headings=6)
    for k in range(6):
        r, c, x, y = stored_poses(tmap, k)
        inside = (x >= 0) & (x <= tmap.region[1]) & (y >= 0) & (y <= tmap.region[3])
        got = tmap.lookup(x[inside], y[inside], tmap.yaw[k])
        np.testing.assert_allclose(got, tmap.prob[k][r[inside], c[inside]], rtol=0, atol=1e-6)


def test_several_classifiers_share_one_resampling_per_heading(cnn, rough, monkeypatch):
    alone = [traversability_map(rough, c, PATCH, headings=3, stride=5)
             for c in (cnn, MeanAhead())]
    calls = []
    original = compute.heading_lattice

    def counted(*args, **kwargs):
        calls.append(args[1])
        return original(*args, **kwargs)

    monkeypatch.setattr(compute, "heading_lattice", counted)
    both = traversability_maps(rough, [cnn, MeanAhead()], PATCH, headings=3, stride=5)
    assert len(calls) == 3  # every heading resampled once, not once per classifier
    assert [m.classifier for m in both] == ["tiny", "mean-ahead"]
    assert [m.meta["method"] for m in both] == ["dense", "lattice"]
    for one, shared in zip(alone, both, strict=True):
        np.testing.assert_array_equal(shared.prob, one.prob)
        assert shared.meta == one.meta


def test_margin_keeps_poses_away_from_the_edge(cnn, rough):
    tmap = traversability_map(rough, cnn, PATCH, headings=1, stride=2, margin_m=0.5)
    np.testing.assert_allclose(tmap.region, [0.5, 1.8, 0.5, 1.5])
    assert tmap.lookup(0.45, 1.0, 0.0) == 0.0 and tmap.lookup(0.55, 1.0, 0.0) > 0.0
    with pytest.raises(ValueError, match="leaves no cells"):
        traversability_map(rough, cnn, PATCH, headings=1, margin_m=1.1)


def test_heading_dependence_on_a_slope():
    """A plane rising along +x: heading 0 looks uphill, pi downhill, pi/2 and 3pi/2 across."""
    n = 81
    heights = np.tile(0.3 * np.arange(n) * 0.05, (n, 1))
    plane = Heightmap(heights, 0.05)
    tmap = traversability_map(plane, MeanAhead(), PATCH, headings=4, stride=20)
    centre = tmap.lookup(2.0, 2.0, tmap.yaw)  # every patch lies inside the map
    assert centre[0] < centre[1] < centre[2]
    assert centre[1] == pytest.approx(centre[3], abs=1e-6)
    grid = tmap.to_grid()
    assert grid.is_grid and grid.minimum()[2, 2] == pytest.approx(centre[0], abs=1e-6)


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
    assert "dense path" in result.stdout and result.stdout.count("\n") == 1
    tmap = TraversabilityMap.load(out / "rough.npz")
    assert tmap.headings == 4 and tmap.classifier == "tiny" and tmap.meta["stride"] == 5
    assert (out / "rough.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_command_rejects_a_checkpoint_of_another_patch_size(map_inputs, tmp_path):
    heightmap, _ = map_inputs
    net = build_cnn(tiny_arch(patch_size=24))
    checkpoint = save_checkpoint(tmp_path / "p24.ckpt", net, net.state_dict(), {})
    result = CliRunner().invoke(app, [
        "traversability-map", str(heightmap), "--checkpoint", str(checkpoint),
        "--out", str(tmp_path / "out"), "--params", str(ROOT / "params.yaml")])
    assert result.exit_code == 2
    error = " ".join(result.stderr.split())  # one line, however the terminal wraps it
    assert "p24.ckpt: trained on patches of size 24, but " in error
    assert "params.yaml: dataset.patch is size 32, side_m 1.6, ahead_m 0.3, heights base" \
        in error


def test_command_rejects_a_checkpoint_of_another_patch_geometry(map_inputs, tmp_path):
    heightmap, _ = map_inputs
    net = build_cnn(tiny_arch(patch_size=32))
    geometry = {"size": 32, "side_m": 2.4, "ahead_m": 0.7}
    checkpoint = save_checkpoint(tmp_path / "wide.ckpt", net, net.state_dict(),
                                 {"patch": geometry})
    result = CliRunner().invoke(app, [
        "traversability-map", str(heightmap), "--checkpoint", str(checkpoint),
        "--out", str(tmp_path / "out"), "--params", str(ROOT / "params.yaml")])
    assert result.exit_code == 2
    error = " ".join(result.stderr.split()).replace(f"{ROOT}/", "")
    assert ("wide.ckpt: trained on patches of size 32, side_m 2.4, ahead_m 0.7, heights "
            "base, but params.yaml: dataset.patch is size 32, side_m 1.6, ahead_m 0.3, "
            "heights base") in error
    assert not (tmp_path / "out").exists()


def test_command_with_a_bad_checkpoint_is_one_error_line(map_inputs, tmp_path):
    heightmap, _ = map_inputs
    result = subprocess.run(
        [sys.executable, "-m", "quadtrav.cli", "traversability-map", str(heightmap),
         "--checkpoint", str(tmp_path / "missing.ckpt"), "--out", str(tmp_path / "out")],
        cwd=ROOT, capture_output=True, text=True)
    assert_one_line_error(result, "missing.ckpt", "no such checkpoint")
    assert not (tmp_path / "out").exists()
