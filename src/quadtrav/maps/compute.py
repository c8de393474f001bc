"""Computing traversability maps: every classifier's P at every lattice point of a region
of a heightmap, for K headings.

For heading ``yaw_k = 2 pi k / K`` the heightmap is resampled once on that heading's
lattice (:func:`quadtrav.maps.lattice.heading_lattice`); then

- a CNN with zero-sum first-layer kernels runs once over the whole lattice, tile by tile
  (:mod:`quadtrav.maps.dense`): the ``dense`` path;
- any other classifier (the geometric baseline, a CNN trained without the constraint)
  classifies the lattice's patches, cut as windows of the resampled heights: the
  ``lattice`` path;
- ``method="patches"`` cuts every patch with :func:`quadtrav.dataset.patches.extract`, the
  function that made the training patches, and classifies it: the reference the other two
  are tested against (``tests/maps/test_compute.py``, ``benchmarks/bench_traversability_map.py``).

The map keeps every ``stride``-th lattice point along and across each heading (``stride =
1``: every point, at the patch's sample spacing).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict

import numpy as np
from tqdm import tqdm

from quadtrav.dataset.config import PatchConfig
from quadtrav.dataset.patches import extract
from quadtrav.evaluate.classifiers import Classifier, CNNClassifier
from quadtrav.heightmap import Heightmap
from quadtrav.maps.dense import TILE, dense_network, dense_probability, supports_dense
from quadtrav.maps.format import TraversabilityMap, headings_of
from quadtrav.maps.lattice import HeadingLattice, Region, heading_lattice, rotation, to_world

METHODS = ("auto", "patches")
"""``auto``: the dense pass for every CNN that supports it, lattice windows for the rest;
``patches``: the reference, every patch cut by the dataset's own function."""
CHUNK = 8192
"""Patches classified at a time on the lattice and patch paths (memory bound)."""


def map_region(heightmap: Heightmap, margin_m: float = 0.0) -> Region:
    """The rectangle of robot positions at least ``margin_m`` from the heightmap's edge."""
    if margin_m < 0:
        raise ValueError(f"margin_m must not be negative, got {margin_m}")
    width, depth = heightmap.extent
    if 2 * margin_m > min(width, depth):
        ny, nx = heightmap.shape
        raise ValueError(f"a margin of {margin_m:g} m leaves no cells of the "
                         f"{nx} x {ny} heightmap")
    return Region(margin_m, width - margin_m, margin_m, depth - margin_m)


def traversability_map(heightmap: Heightmap, classifier: Classifier, patch_cfg: PatchConfig,
                       headings: int = 32, stride: int = 1, margin_m: float = 0.0,
                       method: str = "auto", progress: bool = False) -> TraversabilityMap:
    """One classifier's map (see :func:`traversability_maps`)."""
    return traversability_maps(heightmap, [classifier], patch_cfg, headings, stride, margin_m,
                               method, progress)[0]


def traversability_maps(heightmap: Heightmap, classifiers: Sequence[Classifier],
                        patch_cfg: PatchConfig, headings: int = 32, stride: int = 1,
                        margin_m: float = 0.0, method: str = "auto",
                        progress: bool = False) -> list[TraversabilityMap]:
    """Each classifier's lattice map of the positions at least ``margin_m`` from the
    heightmap's edge, at ``headings`` headings, every ``stride``-th lattice point (see the
    module docstring). Each heading's lattice is resampled once for every classifier."""
    if headings < 1 or stride < 1:
        raise ValueError(f"headings and stride must be at least 1, got {headings} and {stride}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    region = map_region(heightmap, margin_m)
    dense = {id(c): dense_network(c.net, stride) for c in classifiers
             if method == "auto" and isinstance(c, CNNClassifier)
             and supports_dense(c.net, patch_cfg.heights)}
    yaws = headings_of(headings)
    lattices: list[HeadingLattice] = []
    probs: list[list[np.ndarray]] = [[] for _ in classifiers]
    names = "+".join(classifier.name for classifier in classifiers)
    with tqdm(total=headings * len(classifiers), desc=f"map {names}", unit="heading",
              disable=not progress) as bar:
        for yaw in yaws:
            lattice = heading_lattice(heightmap, float(yaw), patch_cfg, region, stride)
            lattices.append(lattice)
            kept = lattice.inside[::stride, ::stride]
            for classifier, prob in zip(classifiers, probs, strict=True):
                out = np.full(kept.shape, np.nan, np.float32)
                if id(classifier) in dense:  # the kept windows alone
                    dense_p = dense_probability(dense[id(classifier)], lattice.heights,
                                                lattice.patch_size, kept, TILE)
                    out[kept] = dense_p[kept]
                else:
                    out[kept] = _classify(classifier, lattice, kept, heightmap, patch_cfg,
                                          method)
                prob.append(out)
                bar.update()
    spacing = lattices[0].spacing
    origin = np.array([to_world(lat.i0, lat.j0, lat.yaw, spacing) for lat in lattices])
    # rows: a kept column's step along the heading, a kept row's step to its left
    axes = np.array([stride * spacing * rotation(lat.yaw).T for lat in lattices])
    shape = tuple(max(p.shape[i] for p in probs[0]) for i in (0, 1))
    meta = {"heightmap": heightmap.name, "resolution": heightmap.resolution, "stride": stride,
            "margin_m": margin_m, "headings": headings, "patch": asdict(patch_cfg),
            "lattice": {"spacing_m": spacing,
                        "start": [[lat.i0, lat.j0] for lat in lattices]}}
    return [TraversabilityMap(np.stack([_padded(p, shape) for p in prob]), origin, axes, yaws,
                              np.array([region.x0, region.x1, region.y0, region.y1]),
                              classifier.name,
                              {**meta, "method": "dense" if id(classifier) in dense else
                               ("lattice" if method == "auto" else "patches")})
            for classifier, prob in zip(classifiers, probs, strict=True)]


def _classify(classifier: Classifier, lattice: HeadingLattice, kept: np.ndarray,
              heightmap: Heightmap, patch_cfg: PatchConfig, method: str) -> np.ndarray:
    """P of the kept (strided, inside) block points, CHUNK patches at a time: windows of the
    lattice's heights, or (``method="patches"``) patches cut by the dataset's function."""
    rows, cols = np.nonzero(kept)
    rows, cols = rows * lattice.stride, cols * lattice.stride
    x, y = lattice.positions()
    out = np.empty(len(rows), np.float32)
    yaw = np.full(CHUNK, lattice.yaw)
    for start in range(0, len(rows), CHUNK):
        part = slice(start, start + CHUNK)
        if method == "patches":
            r, c = rows[part], cols[part]
            patches = extract(heightmap, x[r, c], y[r, c], yaw[:len(r)], patch_cfg)
        else:
            patches = lattice.patches(rows[part], cols[part])
        out[part] = classifier.predict(patches)
    return out


def _padded(prob: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``prob`` in the top-left corner of a NaN array of ``shape`` (headings' blocks differ
    in size; the file holds them in one array)."""
    out = np.full(shape, np.nan, np.float32)
    out[:prob.shape[0], :prob.shape[1]] = prob
    return out
