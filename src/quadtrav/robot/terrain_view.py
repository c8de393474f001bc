"""What a perceptive robot sees: the heightmap each robot of a batch walks on, read back from
its MuJoCo model's hfield (the exact map; an optional height noise stands for an imperfect
one), with the per-cell foothold cost precomputed once per map.

Heights are bilinear in the hfield's vertices, as MuJoCo's own surface is between them; a
point off the map takes the nearest edge's height. A model without a heightfield (the flat
plane of :func:`quadtrav.robot.model.build_model`) is ground at height 0.

The foothold cost of a cell (lower is better) adds, each with its weight:

- ``slope``: the surface's gradient magnitude (rise per metre) at the cell;
- ``edge``: 1 where a height discontinuity larger than ``edge_step_m`` lies within
  ``edge_radius_m`` of the cell (the local max minus min over that disc), else 0, so a foot
  is kept off step edges, box corners and rock rims;
- ``rough``: the standard deviation of the heights over the same disc, in metres.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy import ndimage


@dataclass(frozen=True)
class FootholdCost:
    edge_step_m: float
    edge_radius_m: float
    slope_weight: float
    edge_weight: float
    rough_weight: float


class TerrainView:
    """Heights and foothold costs under the robots of a batch (one map per distinct model)."""

    def __init__(self, models: Sequence[mujoco.MjModel], cost: FootholdCost,
                 noise_m: float = 0.0, seed: int = 0):
        unique: dict[int, int] = {}
        maps: list[np.ndarray] = []
        self.index = np.empty(len(models), np.int64)
        resolution = None
        for k, model in enumerate(models):
            if id(model) not in unique:
                heights, res = _hfield(model)
                if noise_m > 0:
                    heights = heights + np.random.default_rng(seed + len(maps)).normal(
                        0.0, noise_m, heights.shape)
                if maps and heights.shape != maps[0].shape or (
                        resolution is not None and res != resolution):
                    raise ValueError("the robots' terrains must share one hfield shape and "
                                     "resolution")
                unique[id(model)] = len(maps)
                maps.append(heights)
                resolution = res
            self.index[k] = unique[id(model)]
        self.heights = np.stack(maps)
        self.resolution = float(resolution)
        self.cost = np.stack([foothold_cost(h, self.resolution, cost) for h in maps])
        gradients = [np.gradient(h, self.resolution) for h in maps]  # (d/dy, d/dx) each
        self.gradient_x = np.stack([gx for _, gx in gradients])
        self.gradient_y = np.stack([gy for gy, _ in gradients])

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Terrain height under world points (x, y) of shape (K, ...), robot k's map for
        row k."""
        return self._bilinear(self.heights, x, y)

    def normal(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Unit surface normals (K, ..., 3) in world coordinates under (x, y), from the map's
        gradient (central differences at the vertices, bilinear between them)."""
        gx = self._bilinear(self.gradient_x, x, y)
        gy = self._bilinear(self.gradient_y, x, y)
        n = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def foothold_cost(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The cell cost (see the module docstring) under (x, y), (K, ...) as :meth:`height`."""
        return self._bilinear(self.cost, x, y)

    def _bilinear(self, grids: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        _, ny, nx = grids.shape
        fx = np.clip(np.asarray(x) / self.resolution, 0.0, nx - 1.0)
        fy = np.clip(np.asarray(y) / self.resolution, 0.0, ny - 1.0)
        ix = np.minimum(fx.astype(np.int64), max(nx - 2, 0))
        iy = np.minimum(fy.astype(np.int64), max(ny - 2, 0))
        tx, ty = fx - ix, fy - iy
        which = self.index.reshape((-1,) + (1,) * (fx.ndim - 1))
        which = np.broadcast_to(which, fx.shape)
        if nx == 1 or ny == 1:
            return grids[which, iy, ix]
        g00 = grids[which, iy, ix]
        g01 = grids[which, iy, ix + 1]
        g10 = grids[which, iy + 1, ix]
        g11 = grids[which, iy + 1, ix + 1]
        return (1 - ty) * ((1 - tx) * g00 + tx * g01) + ty * ((1 - tx) * g10 + tx * g11)


def foothold_cost(heights: np.ndarray, resolution: float, cost: FootholdCost) -> np.ndarray:
    """Per-cell foothold cost of a heightmap (see the module docstring)."""
    gy, gx = np.gradient(heights, resolution)
    slope = np.hypot(gx, gy)
    radius = max(1, int(round(cost.edge_radius_m / resolution)))
    offsets = np.arange(-radius, radius + 1)
    disc = (offsets[:, None] ** 2 + offsets[None, :] ** 2) <= radius ** 2
    spread = (ndimage.maximum_filter(heights, footprint=disc, mode="nearest")
              - ndimage.minimum_filter(heights, footprint=disc, mode="nearest"))
    edge = (spread > cost.edge_step_m).astype(float)
    weights = disc / disc.sum()
    mean = ndimage.correlate(heights, weights, mode="nearest")
    rough = np.sqrt(np.maximum(ndimage.correlate(heights ** 2, weights, mode="nearest")
                               - mean ** 2, 0.0))
    return cost.slope_weight * slope + cost.edge_weight * edge + cost.rough_weight * rough


def _hfield(model: mujoco.MjModel) -> tuple[np.ndarray, float]:
    """(heights (nrow, ncol) in world metres, vertex spacing) of ``model``'s terrain."""
    if model.nhfield == 0:
        return np.zeros((2, 2)), 1.0e3  # the plane: flat ground everywhere
    nrow, ncol = int(model.hfield_nrow[0]), int(model.hfield_ncol[0])
    size = model.hfield_size[0]
    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "terrain")
    heights = (model.hfield_data[:nrow * ncol].reshape(nrow, ncol).astype(np.float64)
               * float(size[2]) + float(model.geom_pos[gid, 2]))
    return heights, 2.0 * float(size[0]) / (ncol - 1)
