"""Dense traversability maps against the patch-by-patch reference, measured in one run.

    python benchmarks/bench_traversability_map.py [--headings 32] [--reference-headings 2]
        [--checkpoint data/models/improved/best.ckpt] [--threads 2] [--no-stage]
        [--out reports/benchmarks/traversability_map.json]

Two maps of the improved CNN (the trained checkpoint; random weights of params.yaml's
``models.improved`` when there is none), every lattice point (stride 1), ``--headings``
headings, through :func:`quadtrav.maps.compute.traversability_map`:

- ``201``: the first test terrain (201 x 201 samples at 0.05 m, 10 x 10 m), else synthetic
  rough terrain of that size;
- ``1000``: a 20 x 20 m scan at 0.02 m (1000 x 1000 samples): the test terrain tiled and
  interpolated, with 2 cm noise.

For each, the reference in the same run: the patch path (``method="patches"``: every patch
cut by the dataset's function and classified) at ``--reference-headings`` of the headings
(the whole reference would take as long as the old stage), so both paths' poses per second
are measured on the same machine minutes apart; and the largest |P difference| between the
two at every lattice point of those headings. Peak memory (the process's max RSS) is read
after each dense map, both made before any reference.

With the stage part (default; needs ``dvc repro evaluate``: the geometric fit and both
checkpoints), the ``maps`` stage's work on the first test terrain (stride 5, as the stage
runs it) by the former route (every patch cut once and classified by all three
classifiers, ``method="patches"``) and the dense route (``auto``), with the largest |P
difference| between them; and per CNN the dense pass over every window, kept at the stride
afterwards (the stage until 2026-12-24), against the head run at the kept windows only
(``dense_network(net, stride)``), on the same lattices. Everything is printed and written
to ``--out``.
"""

from __future__ import annotations

import argparse
import glob
import resource
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy import ndimage

from quadtrav.atomic import write_json
from quadtrav.config import load_params
from quadtrav.dataset.config import PatchConfig
from quadtrav.evaluate.classifiers import CNNClassifier
from quadtrav.heightmap import Heightmap
from quadtrav.maps.compute import traversability_map, traversability_maps

CHECKPOINT = Path("data/models/improved/best.ckpt")
OUT = Path("reports/benchmarks/traversability_map.json")


def test_terrain() -> Heightmap:
    """The first test terrain if the terrain stage has run, else 201 x 201 rough terrain at
    0.05 m (0.1 m noise smoothed over ~0.15 m, on a gentle hill)."""
    files = sorted(glob.glob("data/terrains/test/*.npz"))
    if files:
        return Heightmap.load(files[0])
    rng = np.random.default_rng(0)
    grid = np.arange(201) * 0.05
    hill = 0.3 * np.sin(grid / 1.7)[None, :] * np.cos(grid / 2.3)[:, None]
    noise = ndimage.gaussian_filter(rng.normal(0.0, 0.1, (201, 201)), 1.5) * 3.0
    return Heightmap(hill + noise, 0.05, {"name": "synthetic-rough"})


def scan(base: Heightmap, samples: int = 1000, resolution: float = 0.02) -> Heightmap:
    """A ``samples`` x ``samples`` scan at ``resolution``: ``base`` mirrored into a 2 x 2
    tiling, interpolated onto the finer grid, plus 2 cm of noise."""
    tiled = np.block([[base.heights, base.heights[:, ::-1]],
                      [base.heights[::-1], base.heights[::-1, ::-1]]])
    coords = np.arange(samples) * resolution / base.resolution
    yy, xx = np.meshgrid(coords, coords, indexing="ij")
    heights = ndimage.map_coordinates(tiled, [yy, xx], order=1, mode="nearest")
    heights += np.random.default_rng(1).normal(0.0, 0.02, heights.shape)
    return Heightmap(heights, resolution, {"name": f"scan-{samples}"})


def improved_classifier(checkpoint: Path | None) -> CNNClassifier:
    path = checkpoint or CHECKPOINT
    if path.is_file():
        return CNNClassifier.from_checkpoint(path)
    if checkpoint is not None:
        raise SystemExit(f"error: {checkpoint}: no such checkpoint")
    from quadtrav.train.config import model_config
    from quadtrav.train.model import build_cnn

    torch.manual_seed(0)
    arch = model_config(load_params("params.yaml"), "improved").architecture()
    return CNNClassifier(build_cnn(arch), name="improved (random weights)")


def patch_geometry(classifier: CNNClassifier) -> PatchConfig:
    """params.yaml's dataset.patch, at the network's patch size."""
    from omegaconf import OmegaConf

    stored = OmegaConf.to_container(load_params("params.yaml").dataset.patch)
    return PatchConfig(**{**stored, "size": classifier.patch_size})


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def timed(function: Any, *args: Any, **kwargs: Any) -> tuple[Any, float]:
    started = time.perf_counter()
    result = function(*args, **kwargs)
    return result, time.perf_counter() - started


def dense_map(heightmap: Heightmap, classifier: CNNClassifier, patch_cfg: PatchConfig,
              headings: int) -> tuple[Any, float, float]:
    """The dense map at every heading, its seconds and the process's peak RSS after it."""
    tmap, seconds = timed(traversability_map, heightmap, classifier, patch_cfg, headings,
                          progress=True)
    return tmap, seconds, peak_rss_mb()


def map_benchmark(label: str, heightmap: Heightmap, classifier: CNNClassifier,
                  patch_cfg: PatchConfig, dense: tuple[Any, float, float],
                  reference_headings: int) -> dict[str, Any]:
    """The dense map against the patch path at ``reference_headings`` of its headings."""
    tmap, dense_s, rss = dense
    headings = tmap.headings
    poses = int(np.isfinite(tmap.prob).sum())
    step = headings // reference_headings
    chosen = list(range(0, headings, step))[:reference_headings]
    worst = 0.0
    reference_s = reference_poses = 0
    for k in chosen:
        (reference, dense), seconds = timed(reference_heading, tmap, k, heightmap,
                                            classifier, patch_cfg)
        reference_s += seconds
        reference_poses += len(reference)
        worst = max(worst, float(np.abs(reference - dense).max()))
    ny, nx = heightmap.shape
    row = {"heightmap": heightmap.name, "samples": f"{nx} x {ny}",
           "resolution_m": heightmap.resolution, "headings": headings, "poses": poses,
           "dense_s": round(dense_s, 2), "dense_poses_per_s": round(poses / dense_s),
           "reference_headings": chosen, "reference_poses": reference_poses,
           "reference_s": round(reference_s, 2),
           "reference_poses_per_s": round(reference_poses / reference_s),
           "speedup": round((poses / dense_s) / (reference_poses / reference_s), 1),
           "max_abs_p_difference": worst, "peak_rss_mb": round(rss)}
    print(f"{label}: {classifier.name} on {heightmap.name} ({nx} x {ny} at "
          f"{heightmap.resolution:g} m), {headings} headings, {poses:,} poses")
    print(f"  dense      {dense_s:8.2f} s  {poses / dense_s:9.0f} poses/s  "
          f"(peak RSS {rss:.0f} MB)")
    print(f"  patches    {reference_s:8.2f} s  {reference_poses / reference_s:9.0f} poses/s  "
          f"(the reference, headings {chosen})")
    print(f"  speed-up   {row['speedup']:8.1f}x, largest |P difference| {worst:.1e}")
    return row


def reference_heading(tmap: Any, k: int, heightmap: Heightmap, classifier: CNNClassifier,
                      patch_cfg: PatchConfig) -> tuple[np.ndarray, np.ndarray]:
    """Heading k by the patch path: every lattice point's patch cut by the dataset's
    function and classified. Returns it beside the map's own values at those points."""
    from quadtrav.dataset.patches import extract
    from quadtrav.maps.compute import CHUNK
    from quadtrav.maps.lattice import Region, heading_lattice

    lattice = heading_lattice(heightmap, float(tmap.yaw[k]), patch_cfg, Region(*tmap.region))
    rows, cols = np.nonzero(lattice.inside)
    x, y = lattice.positions()
    x, y = x[rows, cols], y[rows, cols]
    reference = np.concatenate([
        classifier.predict(extract(heightmap, x[i:i + CHUNK], y[i:i + CHUNK],
                                   np.full(len(x[i:i + CHUNK]), tmap.yaw[k]), patch_cfg))
        for i in range(0, len(x), CHUNK)])
    return reference, tmap.prob[k][rows, cols]


def stage_benchmark(heightmap: Heightmap, patch_cfg: PatchConfig, headings: int) -> dict:
    """The maps stage's work on one terrain, the former route against the dense one."""
    from quadtrav.evaluate.classifiers import classifier_files, load_classifier

    files = classifier_files(["baseline", "improved"], Path("data/models"),
                             Path("data/evaluation"))
    classifiers = [load_classifier(name, path, patch_cfg) for name, path in files.items()]
    before, before_s = timed(traversability_maps, heightmap, classifiers, patch_cfg, headings,
                             5, method="patches")
    after, after_s = timed(traversability_maps, heightmap, classifiers, patch_cfg, headings, 5)
    worst = max(float(np.nanmax(np.abs(b.prob - a.prob)))
                for b, a in zip(before, after, strict=True))
    row = {"heightmap": heightmap.name, "stride": 5, "headings": headings,
           "classifiers": [c.name for c in classifiers],
           "methods": [m.meta["method"] for m in after], "patches_s": round(before_s, 2),
           "dense_s": round(after_s, 2), "speedup": round(before_s / after_s, 1),
           "max_abs_p_difference": worst}
    print(f"maps stage on {heightmap.name}, {', '.join(row['classifiers'])}, stride 5, "
          f"{headings} headings:")
    print(f"  patches    {before_s:8.2f} s  (every patch cut and classified)")
    print(f"  dense      {after_s:8.2f} s  ({', '.join(row['methods'])})")
    print(f"  speed-up   {row['speedup']:8.1f}x, largest |P difference| {worst:.1e}")
    row["kept_windows"] = kept_windows_benchmark(heightmap, classifiers, patch_cfg, headings)
    return row


def kept_windows_benchmark(heightmap: Heightmap, classifiers: list, patch_cfg: PatchConfig,
                           headings: int, stride: int = 5) -> dict:
    """Per CNN, the dense pass over every window then kept at the stride (the stage before)
    against the head run at the kept windows only (after), on the same lattices."""
    from quadtrav.maps.compute import map_region
    from quadtrav.maps.dense import dense_network, dense_probability
    from quadtrav.maps.format import headings_of
    from quadtrav.maps.lattice import heading_lattice

    region = map_region(heightmap)
    lattices = [heading_lattice(heightmap, float(yaw), patch_cfg, region, stride)
                for yaw in headings_of(headings)]
    rows = {}
    for classifier in (c for c in classifiers if isinstance(c, CNNClassifier)):
        every, kept = dense_network(classifier.net), dense_network(classifier.net, stride)

        def run(net: Any, step: int) -> list[np.ndarray]:
            return [dense_probability(net, lat.heights, lat.patch_size)[::step, ::step]
                    for lat in lattices]

        before, before_s = timed(run, every, stride)
        after, after_s = timed(run, kept, 1)
        worst = max(float(np.nanmax(np.abs(b - a))) for b, a in zip(before, after, strict=True))
        rows[classifier.name] = {"every_window_s": round(before_s, 2),
                                 "kept_windows_s": round(after_s, 2),
                                 "speedup": round(before_s / after_s, 2),
                                 "max_abs_p_difference": worst}
        print(f"  {classifier.name}: every window {before_s:.2f} s, kept windows only "
              f"{after_s:.2f} s ({before_s / after_s:.2f}x), largest |P difference| {worst:.1e}")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--headings", type=int, default=32)
    parser.add_argument("--reference-headings", type=int, default=2)
    parser.add_argument("--checkpoint", type=Path, default=None)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--no-stage", dest="stage", action="store_false",
                        help="skip the maps stage's work before and after")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    classifier = improved_classifier(args.checkpoint)
    patch_cfg = patch_geometry(classifier)
    terrain = test_terrain()
    result: dict[str, Any] = {"threads": torch.get_num_threads(),
                              "classifier": classifier.name, "maps": {}}
    heightmaps = {"201": terrain, "1000": scan(terrain)}
    # the dense maps first, so the peak RSS after each is the dense path's own
    dense = {label: dense_map(heightmap, classifier, patch_cfg, args.headings)
             for label, heightmap in heightmaps.items()}
    for label, heightmap in heightmaps.items():
        result["maps"][label] = map_benchmark(label, heightmap, classifier, patch_cfg,
                                              dense[label], args.reference_headings)
    if args.stage:
        result["stage"] = stage_benchmark(terrain, patch_cfg, args.headings)
    write_json(args.out, result)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
