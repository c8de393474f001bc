"""Heightmap patches in the robot's frame: rotated so travel runs along +x.

Patch sample (row r, column c) lies at ``u`` metres ahead of and ``v`` metres to the left of
the robot, with ``u`` increasing with the column and ``v`` with the row; heights are
bilinearly interpolated (clamped at the map's edge) and the ground height under the robot is
subtracted, so a patch depends on the terrain's shape, not its absolute height. The patch's
``heights`` setting may reference them otherwise (:func:`normalise`).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from quadtrav.dataset.config import HEIGHTS, PatchConfig
from quadtrav.heightmap import Heightmap

STD_FLOOR_M = 0.01
"""'standard' heights divide by the patch's standard deviation, but never by less than
this: flat ground with millimetre ripples stays flat instead of being blown up to unit
relief."""


def patch_offsets(cfg: PatchConfig) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) of each patch sample in the robot frame, each (P, P): u ahead, v left."""
    spacing = cfg.side_m / cfg.size
    centres = (np.arange(cfg.size) + 0.5) * spacing - cfg.side_m / 2
    v, u = np.meshgrid(centres, centres + cfg.ahead_m, indexing="ij")
    return u, v


def extract(heightmap: Heightmap, x: np.ndarray, y: np.ndarray, yaw: np.ndarray,
            cfg: PatchConfig) -> np.ndarray:
    """(N, P, P) patches at poses (x, y, yaw), heights relative to the ground at (x, y)."""
    u, v = patch_offsets(cfg)
    c, s = np.cos(yaw)[:, None, None], np.sin(yaw)[:, None, None]
    wx = x[:, None, None] + c * u - s * v
    wy = y[:, None, None] + s * u + c * v
    coords = np.stack([wy / heightmap.resolution, wx / heightmap.resolution])
    heights = ndimage.map_coordinates(heightmap.heights.astype(np.float64), coords, order=1,
                                      mode="nearest")
    return normalise(heights - heightmap.height_at(x, y)[:, None, None], cfg.heights)


def normalise(patches: np.ndarray, heights: str) -> np.ndarray:
    """(N, P, P) patches of heights above the ground under each robot, referenced as
    ``heights`` says (:data:`quadtrav.dataset.config.HEIGHTS`): unchanged ('base'), less
    each patch's mean ('mean'), or less its mean and divided by its standard deviation,
    floored at :data:`STD_FLOOR_M` ('standard')."""
    if heights not in HEIGHTS:
        raise ValueError(f"heights must be one of {', '.join(HEIGHTS)}, got {heights!r}")
    if heights == "base":
        return patches
    centred = patches - patches.mean(axis=(-2, -1), keepdims=True)
    if heights == "mean":
        return centred
    scale = np.maximum(patches.std(axis=(-2, -1), keepdims=True), STD_FLOOR_M)
    return centred / scale
