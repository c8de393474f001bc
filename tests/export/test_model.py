"""The CNN as ONNX: onnxruntime gives the package's probabilities, the file says how to cut
its patches, and bad input is one line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import onnx
import pytest
import torch

from quadtrav.atomic import write_json
from quadtrav.config import compose
from quadtrav.evaluate.calibration import fit
from quadtrav.evaluate.classifiers import CNNClassifier
from quadtrav.export.model import (
    INPUT,
    METADATA_KEYS,
    OUTPUT,
    PARITY_TOLERANCE,
    export_onnx,
    onnx_probabilities,
    parity_patches,
    read_metadata,
)
from quadtrav.train.checkpoint import save_checkpoint
from quadtrav.train.config import model_config
from quadtrav.train.model import build_cnn
from tests.conftest import assert_one_line_error, run_module

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "onnx_patch.py"
PATCH = {"size": 32, "side_m": 1.6, "ahead_m": 0.3, "heights": "base"}


def checkpoint(folder: Path, model: str = "improved") -> Path:
    """A checkpoint of the configured architecture with seeded weights and batchnorm
    statistics far from their defaults (so eval mode matters to the parity)."""
    arch = model_config(compose(), model).architecture()
    torch.manual_seed(3)
    net = build_cnn(arch)
    for module in net.modules():
        if isinstance(module, torch.nn.BatchNorm2d):
            module.running_mean.uniform_(-0.5, 0.5)
            module.running_var.uniform_(0.5, 2.0)
    return save_checkpoint(folder / model / "best.ckpt", net, net.state_dict(),
                           {"model": model, "optimizer": "adam", "seed": 0,
                            "train_set": "train60", "val_set": "val", "epoch": 3,
                            "val_acc": 0.84, "patch": PATCH})


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory):
    root = tmp_path_factory.mktemp("export")
    ckpt = checkpoint(root)
    score = np.linspace(0, 1, 200)
    label = (np.random.default_rng(0).random(200) < score).astype(np.int64)
    calibration = root / "calibration.json"
    write_json(calibration, {"classifiers": {"improved": fit(score, label).to_dict()}})
    return ckpt, export_onnx(ckpt, root / "improved.onnx", calibration), calibration


def test_onnxruntime_gives_the_packages_probabilities_at_any_batch_size(exported):
    ckpt, result, _ = exported
    package = CNNClassifier.from_checkpoint(ckpt)
    patches = parity_patches(32, n=97, seed=11)  # not the patches the export checked on
    for batch in (patches[:1], patches):
        np.testing.assert_allclose(onnx_probabilities(result.path, batch),
                                   package.predict(batch), atol=PARITY_TOLERANCE, rtol=0)
    assert result.parity_max_abs_diff <= PARITY_TOLERANCE


def test_the_graph_names_its_input_and_output_and_its_batch_axis_is_free(exported):
    model = onnx.load(str(exported[1].path))
    onnx.checker.check_model(model)
    (inp,), (out,) = model.graph.input, model.graph.output
    assert (inp.name, out.name) == (INPUT, OUTPUT)
    dims = inp.type.tensor_type.shape.dim
    assert not dims[0].HasField("dim_value") and [d.dim_value for d in dims[1:]] == [32, 32]
    assert not list(exported[1].path.parent.glob("*.data"))  # one self-contained file


def test_the_metadata_says_how_to_cut_a_patch_and_how_to_calibrate(exported):
    ckpt, result, calibration = exported
    meta = read_metadata(result.path)
    assert set(METADATA_KEYS) <= meta.keys()
    assert (meta["patch_size"], meta["patch_side_m"], meta["patch_ahead_m"]) == ("32", "1.6",
                                                                               "0.3")
    assert meta["heights"].startswith("base: metres above the ground under the robot")
    assert (meta["model"], meta["train_set"]) == ("improved", "train60")
    stored = json.loads(calibration.read_text())["classifiers"]["improved"]
    breakpoints = json.loads(meta["calibration"])
    assert breakpoints["scores"] == pytest.approx(stored["scores"])
    assert float(meta["parity_max_abs_diff"]) == pytest.approx(result.parity_max_abs_diff,
                                                               rel=0.01)


def test_without_a_calibration_for_it_the_export_says_none(tmp_path):
    ckpt = checkpoint(tmp_path, "baseline")
    result = export_onnx(ckpt, tmp_path / "baseline.onnx")
    assert result.metadata["calibration"] == "none" and not result.calibrated


def test_the_command_writes_the_files_metadata_as_json_on_request(tmp_path):
    ckpt = checkpoint(tmp_path, "baseline")
    out, meta = tmp_path / "baseline.onnx", tmp_path / "onnx.json"
    result = run_module("quadtrav.cli", "export-model", str(ckpt), "--out", str(out),
                        "--metadata-json", str(meta), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    written = json.loads(meta.read_text())
    assert written == {"onnx": str(out), "bytes": out.stat().st_size, **read_metadata(out)}
    assert float(written["parity_max_abs_diff"]) <= PARITY_TOLERANCE


def test_a_refused_checkpoint_or_output_is_one_line_and_exit_2(tmp_path):
    notes = tmp_path / "notes.ckpt"
    notes.write_text("not a checkpoint")
    for args, fragments in (
            ([str(notes), "--out", str(tmp_path / "m.onnx")], ("notes.ckpt", "checkpoint")),
            ([str(tmp_path / "missing.ckpt"), "--out", str(tmp_path / "m.onnx")],
             ("missing.ckpt", "no such checkpoint")),
            ([str(checkpoint(tmp_path, "baseline")), "--out", str(tmp_path / "m.pt")],
             ("m.pt", ".onnx"))):
        result = run_module("quadtrav.cli", "export-model", *args, cwd=tmp_path)
        assert result.returncode == 2
        assert_one_line_error(result, *fragments)
    assert not list(tmp_path.glob("*.onnx"))


def test_the_docs_example_cuts_and_scores_a_patch_as_the_package_does(exported, tmp_path):
    """docs/examples/onnx_patch.py (numpy and onnxruntime only) on a rough grid: the
    package's patch, score and calibration, within the export's tolerance."""
    from quadtrav.dataset.config import PatchConfig
    from quadtrav.dataset.patches import extract
    from quadtrav.evaluate.calibration import Calibration
    from quadtrav.heightmap import Heightmap

    ckpt, result, calibration = exported
    rng = np.random.default_rng(5)
    heights = np.cumsum(rng.normal(0, 0.01, (90, 70)), axis=1)  # 3.5 x 4.5 m at 0.05 m
    heights[40:, 30:] += 0.15  # and a step
    heights = heights.astype(np.float32)  # as a Heightmap keeps them
    np.save(tmp_path / "grid.npy", heights)
    pose = (1.7, 2.1, 0.6)
    printed = subprocess.run([sys.executable, str(EXAMPLE), str(result.path),
                              str(tmp_path / "grid.npy"), "0.05", *map(str, pose)],
                             capture_output=True, text=True)
    assert printed.returncode == 0, printed.stderr
    got = float(printed.stdout.split("=")[1])
    cut = extract(Heightmap(heights, 0.05), *(np.array([value]) for value in pose),
                  PatchConfig(**PATCH))
    raw = CNNClassifier.from_checkpoint(ckpt).predict(cut)
    table = json.loads(calibration.read_text())["classifiers"]["improved"]
    assert got == pytest.approx(float(Calibration.from_dict(table).apply(raw)[0]), abs=1e-5)


def test_the_docs_page_shows_the_example_as_it_is_tested():
    page = (EXAMPLE.parents[1] / "your-stack.md").read_text()
    assert EXAMPLE.read_text().rstrip() in page
