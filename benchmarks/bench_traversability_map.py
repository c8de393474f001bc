"""Time of a full traversability map against bare CNN inference on as many patches.

    python benchmarks/bench_traversability_map.py [--cells 201] [--stride 1] [--headings 32]
        [--checkpoint data/models/improved/best.ckpt] [--threads 2] [--stage]

The map: :func:`quadtrav.evaluate.maps.traversability_map` over a 201 x 201 heightmap at
0.05 m (the first of ``data/terrains/test/*.npz`` if present, else synthetic rough terrain;
``--cells N`` keeps its first N x N samples), every ``--stride``-th cell, ``--headings``
headings, with the improved CNN (the trained checkpoint if present, else random weights
built from params.yaml's ``models.improved``). The reference, measured in the same run: the
same model's bare batched inference (:meth:`CNNClassifier.predict`, same chunk size) on
as many random float32 patches held in memory. Printed: both times, patches/s and their
ratio (map / reference; 1.0 = patch extraction and bookkeeping cost nothing).

With ``--stage`` (needs ``dvc repro evaluate``: the geometric fit and both checkpoints), the
``maps`` stage's work on that terrain before and after its two speed-ups, in the same run:
before, one :func:`traversability_map` per classifier (geometric, baseline, improved), each
cutting its own patches, with the CNNs' weights in torch's default NCHW layout; after,
:func:`traversability_maps` cutting them once for all three, with the channels-last weights
the model is built with. Printed: both times, the speed-up and the largest difference in P.
"""

from __future__ import annotations

import argparse
import copy
import glob
import time
from pathlib import Path

import numpy as np
import torch

from quadtrav.config import load_params
from quadtrav.dataset.config import PatchConfig
from quadtrav.evaluate.classifiers import CNNClassifier
from quadtrav.evaluate.maps import traversability_map, traversability_maps
from quadtrav.heightmap import Heightmap
from quadtrav.train.config import model_config
from quadtrav.train.model import build_cnn

CHECKPOINT = Path("data/models/improved/best.ckpt")


def benchmark_heightmap(cells: int, seed: int = 0) -> Heightmap:
    """A test terrain if the terrain stage has run, else 201 x 201 rough terrain at 0.05 m
    (0.1 m noise smoothed over ~0.15 m, on a gentle hill); cropped to cells x cells."""
    files = sorted(glob.glob("data/terrains/test/*.npz"))
    if files:
        heightmap = Heightmap.load(files[0])
    else:
        from scipy import ndimage

        rng = np.random.default_rng(seed)
        grid = np.arange(201) * 0.05
        hill = 0.3 * np.sin(grid / 1.7)[None, :] * np.cos(grid / 2.3)[:, None]
        noise = ndimage.gaussian_filter(rng.normal(0.0, 0.1, (201, 201)), 1.5) * 3.0
        heightmap = Heightmap(hill + noise, 0.05, {"name": "synthetic-rough"})
    return Heightmap(heightmap.heights[:cells, :cells], heightmap.resolution, heightmap.meta)


def improved_classifier(checkpoint: Path | None) -> CNNClassifier:
    path = checkpoint or CHECKPOINT
    if path.is_file():
        return CNNClassifier.from_checkpoint(path)
    if checkpoint is not None:
        raise SystemExit(f"error: {checkpoint}: no such checkpoint")
    torch.manual_seed(0)
    arch = model_config(load_params("params.yaml"), "improved").architecture()
    return CNNClassifier(build_cnn(arch), name="improved (random weights)")


def bare_inference_s(classifier: CNNClassifier, count: int, size: int,
                     pool: int = 8192) -> float:
    """Seconds to classify ``count`` random patches already in memory (a pool of ``pool``
    float32 patches, reused, so a full map's 1.3 M patches need not fit in memory)."""
    rng = np.random.default_rng(0)
    patches = rng.normal(0.0, 0.05, (min(pool, count), size, size)).astype(np.float32)
    started = time.perf_counter()
    for start in range(0, count, len(patches)):
        classifier.predict(patches[:count - start])
    return time.perf_counter() - started


def patch_geometry(classifier: CNNClassifier) -> PatchConfig:
    """params.yaml's dataset.patch, at the network's patch size."""
    from omegaconf import OmegaConf

    stored = OmegaConf.to_container(load_params("params.yaml").dataset.patch)
    return PatchConfig(**{**stored, "size": classifier.patch_size})


def stage_work(heightmap: Heightmap, patch_cfg: PatchConfig, headings: int,
               stride: int) -> None:
    """The maps stage's work on one terrain, before and after (see the module docstring)."""
    from quadtrav.evaluate.map_stage import classifier_files, load_classifier

    files = classifier_files(["baseline", "improved"], Path("data/models"),
                             Path("data/evaluation"))
    after = [load_classifier(name, path, patch_cfg) for name, path in files.items()]
    before = []
    for classifier in after:
        if isinstance(classifier, CNNClassifier):
            net = copy.deepcopy(classifier.net).to(memory_format=torch.contiguous_format)
            classifier = CNNClassifier(net, name=classifier.name, chunk=classifier.chunk)
        before.append(classifier)
    times: dict[str, float] = {}
    made: dict[str, list] = {}
    for _ in range(2):  # interleaved, the better of two kept
        for label in ("before", "after"):
            started = time.perf_counter()
            if label == "before":
                maps = [traversability_map(heightmap, c, patch_cfg, headings, stride)
                        for c in before]
            else:
                maps = traversability_maps(heightmap, after, patch_cfg, headings, stride)
            seconds = time.perf_counter() - started
            times[label] = min(times.get(label, seconds), seconds)
            made[label] = maps
    worst = max(float(np.abs(b.prob - a.prob).max())
                for b, a in zip(made["before"], made["after"], strict=True))
    names = ", ".join(c.name for c in after)
    print(f"maps stage on {heightmap.name}, {names}, stride {stride}, {headings} headings:")
    print(f"  before     {times['before']:8.2f} s  (patches cut per classifier, NCHW weights)")
    print(f"  after      {times['after']:8.2f} s  (patches cut once, channels-last weights)")
    print(f"  speed-up   {times['before'] / times['after']:8.2f}x, largest |P difference| "
          f"{worst:.1e}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cells", type=int, default=201, help="crop the map to N x N samples")
    parser.add_argument("--stride", type=int, default=1)
    parser.add_argument("--headings", type=int, default=32)
    parser.add_argument("--checkpoint", type=Path, default=None)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--stage", action="store_true",
                        help="also time the maps stage's work on the terrain, before and after")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    heightmap = benchmark_heightmap(args.cells)
    classifier = improved_classifier(args.checkpoint)
    patch_cfg = patch_geometry(classifier)
    classifier.predict(np.zeros((64, patch_cfg.size, patch_cfg.size), np.float32))  # warm-up

    started = time.perf_counter()
    tmap = traversability_map(heightmap, classifier, patch_cfg, args.headings, args.stride)
    map_s = time.perf_counter() - started
    poses = tmap.prob.size

    reference_s = bare_inference_s(classifier, poses, patch_cfg.size)

    ny, nx = heightmap.shape
    print(f"{classifier.name} on {heightmap.name} ({nx} x {ny} samples at "
          f"{heightmap.resolution:g} m), stride {args.stride}, {args.headings} headings, "
          f"{torch.get_num_threads()} thread(s): {poses} patches")
    print(f"  map        {map_s:8.2f} s  {poses / map_s:8.0f} patches/s")
    print(f"  reference  {reference_s:8.2f} s  {poses / reference_s:8.0f} patches/s  "
          f"(bare batched inference, chunk {classifier.chunk})")
    print(f"  ratio      {map_s / reference_s:8.2f}  (map / reference)")
    if args.stage:
        stage_work(heightmap, patch_cfg, args.headings, args.stride)


if __name__ == "__main__":
    main()
