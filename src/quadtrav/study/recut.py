"""A dataset file's samples cut again at another patch geometry.

Labels, success fractions and poses come from ``data/datasets/<set>.npz``; the patches are
cut afresh from the set's heightmaps (``data/terrains``) at each sample's pose with
:func:`quadtrav.dataset.patches.extract`, whatever geometry the file itself was cut with.
So a study result depends on the labels, the poses, the heights and the geometry, which
:func:`source_sha256` hashes, and not on the project's default ``dataset.patch``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from quadtrav.dataset.config import PatchConfig
from quadtrav.dataset.patches import extract
from quadtrav.dataset.records import PatchSet
from quadtrav.errors import QuadtravError
from quadtrav.fingerprint import file_sha256
from quadtrav.heightmap import Heightmap
from quadtrav.rollouts.stage import terrains_of

SOURCE_ARRAYS = ("label", "p", "pose", "terrain")
"""What a recut set keeps of its dataset file (and what :func:`source_sha256` hashes)."""


def heightmap_files(patch_set: PatchSet, path: Path, terrain_dir: Path) -> list[Path]:
    """The heightmap of each of the set's terrains (``meta["terrains"]``), in order."""
    names = patch_set.meta.get("terrains")
    set_name = patch_set.meta.get("set")
    if not names or not set_name:
        raise QuadtravError(path, "names no set and terrains in its meta (made by another "
                                  "version of the dataset stage?)")
    _, files = terrains_of([set_name], terrain_dir)
    missing = [name for name in names if name not in files]
    if missing:
        raise QuadtravError(path, f"terrains {', '.join(missing)} are not in "
                                  f"{terrain_dir / 'index.json'}")
    return [files[name] for name in names]


def recut(patch_set: PatchSet, path: Path, patch: PatchConfig, terrain_dir: Path) -> PatchSet:
    """The set with its patches cut again at ``patch`` (float16, as the dataset stage
    stores them) and ``meta["patch"]`` saying so."""
    files = heightmap_files(patch_set, path, terrain_dir)
    out = np.empty((len(patch_set), patch.size, patch.size), np.float16)
    pose = patch_set.pose.astype(np.float64)
    for index, file in enumerate(files):
        rows = np.flatnonzero(patch_set.terrain == index)
        if len(rows):
            heightmap = Heightmap.load(file)
            out[rows] = extract(heightmap, pose[rows, 0], pose[rows, 1], pose[rows, 2], patch)
    return replace(patch_set, patches=out, meta={**patch_set.meta, "patch": asdict(patch)})


def source_sha256(patch_set: PatchSet, path: Path, terrain_dir: Path) -> str:
    """The sha256 of what :func:`recut` makes a set from: its labels, success fractions,
    poses and terrain indices, and the bytes of its heightmaps."""
    digest = hashlib.sha256()
    for key in SOURCE_ARRAYS:
        array = np.ascontiguousarray(getattr(patch_set, key))
        digest.update(f"{key}:{array.dtype}:{array.shape}".encode())
        digest.update(array.tobytes())
    heights = [file_sha256(file) for file in heightmap_files(patch_set, path, terrain_dir)]
    digest.update(json.dumps(heights).encode())
    return digest.hexdigest()
