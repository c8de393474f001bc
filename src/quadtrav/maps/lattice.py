"""Each heading's lattice: the robot poses a map is computed at, and the heights their
patches are cut from.

A patch (:func:`quadtrav.dataset.patches.extract`) samples the heightmap on a P x P grid of
spacing ``s = side_m / size`` in the robot's frame: column c at ``u_c = (c + 0.5 - P/2) s +
ahead_m`` ahead, row r at ``v_r = (r + 0.5 - P/2) s`` to the left. Two robots of the same
heading ``yaw`` whose positions differ by a whole number of steps ``s`` along the heading
and across it therefore share every sample their patches overlap in.

The lattice of heading ``yaw`` is the grid of robot positions

    p(i, j) = R(yaw) (i s, j s)      (i along the heading, j to its left; integers)

through the world origin (at ``yaw = 0`` and ``s`` equal to the heightmap's resolution, the
heightmap's own samples). :class:`HeadingLattice` holds the block of it that a region of
the map needs, and the heights every patch of that block is cut from: one bilinear
resampling of the heightmap (the samples :func:`extract` takes, clamped at the map's edge
the same way), so the patch of lattice point (i, j) is a window of that image less the
ground height under the robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from quadtrav.dataset.config import PatchConfig
from quadtrav.dataset.patches import normalise
from quadtrav.heightmap import Heightmap

NEIGHBOURHOOD = float(np.sqrt(2.0))
"""Lattice steps beyond the region that a block covers: every point of the region then
has the four lattice points of its cell computed, so interpolation never reaches outside."""


@dataclass(frozen=True)
class Region:
    """The rectangle of robot positions a map covers, world metres (x0 <= x1, y0 <= y1)."""

    x0: float
    x1: float
    y0: float
    y1: float

    def corners(self) -> np.ndarray:
        """(4, 2) the rectangle's corners."""
        return np.array([[self.x0, self.y0], [self.x1, self.y0], [self.x1, self.y1],
                         [self.x0, self.y1]])

    def expanded(self, by: float) -> Region:
        return Region(self.x0 - by, self.x1 + by, self.y0 - by, self.y1 + by)

    def contains(self, x: np.ndarray, y: np.ndarray, tolerance: float = 0.0) -> np.ndarray:
        """Whether each point lies inside (within ``tolerance`` metres of) the rectangle."""
        return ((x >= self.x0 - tolerance) & (x <= self.x1 + tolerance)
                & (y >= self.y0 - tolerance) & (y <= self.y1 + tolerance))


def spacing_of(patch: PatchConfig) -> float:
    """The patch's sample spacing in metres: the lattice step."""
    return patch.side_m / patch.size


def patch_origin(patch: PatchConfig) -> tuple[float, float]:
    """(u_0, v_0): the first patch sample's offset from the robot, in lattice steps."""
    s = spacing_of(patch)
    first = 0.5 - patch.size / 2
    return first + patch.ahead_m / s, first


def rotation(yaw: float) -> np.ndarray:
    """(2, 2) the rotation taking lattice (along, left) to world (x, y)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


def to_lattice(x: np.ndarray, y: np.ndarray, yaw: float,
               spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """World points in lattice steps (along the heading, to its left) of heading ``yaw``."""
    c, s = np.cos(yaw), np.sin(yaw)
    return (c * x + s * y) / spacing, (c * y - s * x) / spacing


def to_world(i: np.ndarray, j: np.ndarray, yaw: float,
             spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Lattice coordinates (steps along the heading, to its left) in world metres."""
    c, s = np.cos(yaw), np.sin(yaw)
    return spacing * (c * i - s * j), spacing * (s * i + c * j)


def block_of(region: Region, yaw: float, spacing: float,
             stride: int = 1) -> tuple[int, int, int, int]:
    """(i0, j0, na, nb): the lattice block covering the points within :data:`NEIGHBOURHOOD`
    strides of ``region`` (their bounding box in lattice coordinates, its corner on a
    multiple of ``stride``): points i0 .. i0 + na - 1 along the heading, j0 .. j0 + nb - 1
    across it."""
    corners = region.expanded(NEIGHBOURHOOD * stride * spacing).corners()
    i, j = to_lattice(corners[:, 0], corners[:, 1], yaw, spacing)
    eps = 1e-9
    i0 = stride * int(np.ceil(i.min() / stride - eps))
    j0 = stride * int(np.ceil(j.min() / stride - eps))
    i1, j1 = int(np.floor(i.max() + eps)), int(np.floor(j.max() + eps))
    return i0, j0, i1 - i0 + 1, j1 - j0 + 1


@dataclass
class HeadingLattice:
    """A block of heading ``yaw``'s lattice and the heights its patches are cut from."""

    yaw: float
    spacing: float
    i0: int
    """Lattice index along the heading of the block's first column."""
    j0: int
    """Lattice index across the heading of the block's first row."""
    heights: np.ndarray
    """float64 (nb + P - 1, na + P - 1): the heightmap resampled at every patch sample of
    the block; the patch of block point (row b, column a) is ``heights[b:b + P, a:a + P]``
    less ``ground[b, a]``."""
    ground: np.ndarray
    """float64 (nb, na): the ground height under the robot at each block point."""
    inside: np.ndarray
    """bool (nb, na): the block points within :data:`NEIGHBOURHOOD` strides of the region;
    the others are padding of the bounding box, not part of the map."""
    patch_size: int
    stride: int = 1
    """A map keeps every ``stride``-th point along and across the heading (rows and columns
    0, stride, 2 stride, ... of the block)."""
    height_reference: str = "base"
    """The patch geometry's ``heights`` (:func:`quadtrav.dataset.patches.normalise`)."""

    @property
    def shape(self) -> tuple[int, int]:
        """(nb, na): block points across and along the heading."""
        return self.ground.shape

    def positions(self) -> tuple[np.ndarray, np.ndarray]:
        """(nb, na) world x and y of every block point."""
        nb, na = self.shape
        j, i = np.meshgrid(self.j0 + np.arange(nb), self.i0 + np.arange(na), indexing="ij")
        return to_world(i.astype(np.float64), j.astype(np.float64), self.yaw, self.spacing)

    def patches(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """(N, P, P) the patches of block points (rows[n], cols[n]): windows of ``heights``
        less the ground under each robot, referenced as the geometry's ``heights`` says
        (what :func:`~quadtrav.dataset.patches.extract` cuts at those poses, up to float
        rounding of the rotation)."""
        size = self.patch_size
        windows = np.lib.stride_tricks.sliding_window_view(self.heights, (size, size))
        return normalise(windows[rows, cols] - self.ground[rows, cols][:, None, None],
                         self.height_reference)


def heading_lattice(heightmap: Heightmap, yaw: float, patch: PatchConfig,
                    region: Region, stride: int = 1) -> HeadingLattice:
    """The block of heading ``yaw``'s lattice that covers ``region`` (with every
    ``stride``-th point kept), resampled once."""
    spacing = spacing_of(patch)
    i0, j0, na, nb = block_of(region, yaw, spacing, stride)
    u0, v0 = patch_origin(patch)
    size = patch.size
    cols = i0 + u0 + np.arange(na + size - 1, dtype=np.float64)
    rows = j0 + v0 + np.arange(nb + size - 1, dtype=np.float64)
    jj, ii = np.meshgrid(rows, cols, indexing="ij")
    wx, wy = to_world(ii, jj, yaw, spacing)
    res = heightmap.resolution
    heights = ndimage.map_coordinates(heightmap.heights.astype(np.float64),
                                      np.stack([wy / res, wx / res]), order=1, mode="nearest")
    lattice = HeadingLattice(yaw, spacing, i0, j0, heights, np.zeros((nb, na)),
                             np.zeros((nb, na), bool), size, stride, patch.heights)
    x, y = lattice.positions()
    lattice.ground = heightmap.height_at(x, y)
    lattice.inside = region.expanded(NEIGHBOURHOOD * stride * spacing).contains(
        x, y, 1e-9 * spacing)
    return lattice
