"""A trained CNN as ONNX: the network, its softmax, and what a user must know to feed it.

The exported graph takes one named input, ``heights``: float32 (N, P, P) patches of terrain
heights in metres, N dynamic, and gives one output, ``p_traversable``: float32 (N,), the
softmax's traversable class, exactly what :meth:`quadtrav.evaluate.classifiers.CNNClassifier.
predict` returns. How a patch is cut (its size, side and offset ahead of the robot, its
height reference, its axes and the heading convention), what the model was trained on, and
the ``calibrate`` stage's monotone map from that score to a calibrated probability, when
there is one, are string entries of the file's ``metadata_props`` (:data:`METADATA_KEYS`),
readable with ``onnx`` or ``onnxruntime`` alone (docs/your-stack.md).

The export uses PyTorch's ``torch.export``-based exporter (``torch.onnx.export(...,
dynamo=True)``), writes one self-contained file atomically, then runs it on onnxruntime's CPU
provider against the package on seeded patches and refuses a file whose probabilities differ
by more than :data:`PARITY_TOLERANCE`.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quadtrav import __version__
from quadtrav.atomic import write_bytes
from quadtrav.errors import QuadtravError
from quadtrav.fingerprint import file_sha256

INPUT = "heights"
OUTPUT = "p_traversable"
OPSET = 18
PARITY_TOLERANCE = 1e-5
"""The largest |P_onnx - P_package| an export may show on its check patches."""
PARITY_PATCHES = 256
"""Seeded patches the export checks itself on (heights of a few decimetres, as on terrain)."""
PREFIX = "quadtrav."
METADATA_KEYS = ("model", "train_set", "optimizer", "seed", "val_acc", "epoch",
                 "patch_size", "patch_side_m", "patch_ahead_m", "heights", "layout", "heading",
                 "output", "calibration", "checkpoint_sha256", "parity_max_abs_diff",
                 "package_version")
"""The metadata entries every export carries (each ``quadtrav.<key>``)."""

LAYOUT = ("heights[n, i, j], P x P samples spaced side/P apart: j runs along the heading "
          "(j = 0 behind, P-1 ahead; sample centres at u = ahead - side/2 + (j + 0.5) side/P), "
          "i across it (i = 0 on the robot's right, P-1 on its left; v = -side/2 + (i + 0.5) "
          "side/P); heights bilinear in the elevation map")
HEADING = ("the robot at (x, y) with yaw psi counter-clockwise from the map's +x axis: "
           "sample (i, j) lies at x + cos(psi) u - sin(psi) v, y + sin(psi) u + cos(psi) v")
HEIGHT_REFERENCES = {
    "base": "metres above the ground under the robot's base centre (x, y)",
    "mean": "metres above the patch's mean height",
    "standard": "the heights less the patch's mean, divided by their standard deviation "
                "(floored at 1e-3 m)",
}
OUTPUT_TEXT = ("P(traversable): the softmax's traversable class, uncalibrated; 'calibration' "
               "maps it to a calibrated probability by linear interpolation between its "
               "breakpoints (numpy.interp(p, scores, probabilities))")


@dataclass(frozen=True)
class Exported:
    """What :func:`export_onnx` wrote."""

    path: Path
    metadata: dict[str, str]
    parity_max_abs_diff: float
    calibrated: bool


def _probability_module(net: Any) -> Any:
    """``net`` followed by the softmax's traversable class, as one ``torch.nn.Module``."""
    import torch

    from quadtrav.train.model import traversable_probability

    class Probability(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.net = net

        def forward(self, heights: torch.Tensor) -> torch.Tensor:
            return traversable_probability(self.net(heights))

    return Probability().eval()


def metadata(info: dict[str, Any], arch: dict[str, Any], checkpoint: Path,
             calibration: dict[str, list[float]] | None) -> dict[str, str]:
    """The export's metadata entries (without the parity figure, measured after)."""
    patch = dict(info.get("patch") or {})
    heights = str(patch.get("heights", "base"))
    size = int(patch.get("size", arch["patch_size"]))
    if size != int(arch["patch_size"]):
        raise QuadtravError(checkpoint, f"records patches of {size} samples but its network "
                                        f"takes {arch['patch_size']}")
    if not {"side_m", "ahead_m"} <= patch.keys():
        raise QuadtravError(checkpoint, "records no patch geometry (side_m, ahead_m): "
                                        "retrain it with this version")
    entries = {
        "model": info.get("model"), "train_set": info.get("train_set"),
        "optimizer": info.get("optimizer"), "seed": info.get("seed"),
        "val_acc": info.get("val_acc"), "epoch": info.get("epoch"),
        "patch_size": size, "patch_side_m": float(patch["side_m"]),
        "patch_ahead_m": float(patch["ahead_m"]),
        "heights": f"{heights}: {HEIGHT_REFERENCES.get(heights, heights)}",
        "layout": LAYOUT, "heading": HEADING, "output": OUTPUT_TEXT,
        "calibration": json.dumps(calibration) if calibration else "none",
        "checkpoint_sha256": file_sha256(checkpoint), "package_version": __version__,
    }
    return {PREFIX + key: "unknown" if value is None else str(value)
            for key, value in entries.items()}


def read_metadata(path: str | Path) -> dict[str, str]:
    """The ``quadtrav.*`` metadata entries of an exported file, without the prefix."""
    import onnx

    model = onnx.load(str(path), load_external_data=False)
    return {entry.key[len(PREFIX):]: entry.value for entry in model.metadata_props
            if entry.key.startswith(PREFIX)}


def calibration_for(name: str, calibration_file: Path | None) -> dict[str, list[float]] | None:
    """The ``calibrate`` stage's breakpoints for the classifier ``name``, or None when no
    file is given or it has none for this name."""
    if calibration_file is None:
        return None
    from quadtrav.evaluate.calibration import load_calibrations

    found = load_calibrations(calibration_file).get(name)
    if found is None:
        return None
    return {"scores": [float(s) for s in found.scores],
            "probabilities": [float(p) for p in found.probabilities]}


def parity_patches(size: int, n: int = PARITY_PATCHES, seed: int = 0) -> np.ndarray:
    """Seeded (n, size, size) float32 patches: smooth relief plus steps and noise, heights
    of up to a few decimetres, so both classes' scores are exercised."""
    rng = np.random.default_rng(seed)
    grid = np.linspace(-1.0, 1.0, size)
    u, v = np.meshgrid(grid, grid)
    slope = rng.normal(0, 0.15, (n, 2))
    step = rng.uniform(-0.3, 0.3, n) * (rng.random(n) < 0.5)
    edge = rng.uniform(-0.8, 0.8, n)
    patches = (slope[:, :1, None] * u + slope[:, 1:, None] * v
               + step[:, None, None] * (u[None] > edge[:, None, None])
               + rng.normal(0, 0.02, (n, size, size)))
    return patches.astype(np.float32)


def onnx_probabilities(model: str | Path | bytes, patches: np.ndarray) -> np.ndarray:
    """P(traversable) of (N, P, P) patches by an exported model (a file, or its bytes) on
    onnxruntime's CPU provider."""
    import onnxruntime

    source = model if isinstance(model, bytes) else str(model)
    session = onnxruntime.InferenceSession(source, providers=["CPUExecutionProvider"])
    return session.run([OUTPUT], {INPUT: np.ascontiguousarray(patches, np.float32)})[0]


def export_onnx(checkpoint: str | Path, out: str | Path,
                calibration_file: str | Path | None = None) -> Exported:
    """Export ``checkpoint`` (a ``best.ckpt``) to ``out`` (``.onnx``), its metadata and,
    when ``calibration_file`` holds one for the checkpoint's model, its calibration; check
    it on onnxruntime against the package. Faults are one :class:`QuadtravError`."""
    import onnx
    import torch

    from quadtrav.evaluate.classifiers import CNNClassifier

    checkpoint, out = Path(checkpoint), Path(out)
    if out.suffix != ".onnx":
        raise QuadtravError(out, "an ONNX model is written to a .onnx file")
    classifier = CNNClassifier.from_checkpoint(checkpoint)
    info, arch = dict(classifier.info or {}), dict(classifier.net.arch)
    calibration = calibration_for(classifier.name,
                                  None if calibration_file is None else Path(calibration_file))
    entries = metadata(info, arch, checkpoint, calibration)
    size = int(arch["patch_size"])
    example = torch.from_numpy(parity_patches(size, n=4))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the exporter's notes on its own internals
        program = torch.onnx.export(
            _probability_module(classifier.net), (example,), input_names=[INPUT],
            output_names=[OUTPUT], dynamic_shapes=({0: torch.export.Dim("batch")},),
            opset_version=OPSET, dynamo=True, external_data=False, verbose=False,
            report=False)
    model = program.model_proto
    model.producer_name, model.producer_version = "quadtrav", __version__
    model.doc_string = (f"quadtrav traversability CNN '{classifier.name}': input '{INPUT}' "
                        f"(N, {size}, {size}) float32 heights in metres, output '{OUTPUT}' "
                        "(N,) float32; see the quadtrav.* metadata")
    for key, value in entries.items():
        model.metadata_props.add(key=key, value=value)
    parity = model.metadata_props.add(key=PREFIX + "parity_max_abs_diff", value="unmeasured")
    onnx.checker.check_model(model)
    patches = parity_patches(size)
    diff = float(np.max(np.abs(onnx_probabilities(model.SerializeToString(), patches)
                               - classifier.predict(patches))))
    if not diff <= PARITY_TOLERANCE:
        raise QuadtravError(checkpoint, f"the ONNX export differs from the package by {diff:.3g} "
                                        f"in P(traversable) (tolerance {PARITY_TOLERANCE:g})")
    parity.value = f"{diff:.3g}"
    write_bytes(out, model.SerializeToString())  # atomically: a file there is complete
    return Exported(out, read_metadata(out), diff, calibration is not None)
