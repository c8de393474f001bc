"""Seeded start-goal pairs on a heightmap, drawn from its geometry alone.

Episodes never depend on a classifier: every cost source walks the same pairs. From the
heightmap itself (:func:`occupancy`), a grid of cells every ``cell_m`` metres, each *free*
when the square patch of side ``footprint_m`` around it stays inside the robot's envelope:
its least-squares plane no steeper than ``max_slope_deg`` and no local step (the residual
height range within any 3 x 3 window of samples, :func:`quadtrav.evaluate.geometric.
geometric_features`, with fixed limits rather than fitted ones) above ``max_step_m``;
cells within ``edge_margin_m`` of the map's edge are not free. The patch's half side
inflates every obstacle by ``footprint_m / 2``.

:func:`sample_episodes` draws ``candidates`` pairs (start on a free cell, goal on a free cell
of the same 8-connected free component, so a path exists, at a straight-line distance in
``[min_distance_m, max_distance_m]``) and takes first those whose straight line crosses a
non-free cell (something to go around), then the others, in draw order. The robot starts
facing its goal.

Each episode records the **geodesic** start-goal distance: the shortest path over free
cells (16-connected grid: steps to the 8 neighbours and the 8 knight's moves, a move only
between free cells whose in-between cells are free; Dijkstra, scipy.sparse.csgraph), at
least the straight-line distance. It is the "shortest path" of SPL (Anderson et al. 2018).
On a 16-connected grid a straight free path is over-estimated by at most 2.7 %.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from quadtrav.dataset.config import PatchConfig
from quadtrav.dataset.patches import extract
from quadtrav.evaluate.geometric import geometric_features
from quadtrav.heightmap import Heightmap
from quadtrav.navigate.config import EpisodeConfig

_MOVES = [(dy, dx) for dy in (-2, -1, 0, 1, 2) for dx in (-2, -1, 0, 1, 2)
          if (dy, dx) != (0, 0) and max(abs(dy), abs(dx)) <= 2 and abs(dy) + abs(dx) <= 3
          and not (abs(dy) == 2 and dx == 0) and not (abs(dx) == 2 and dy == 0)]
"""The 16 grid moves (dy, dx): 8 neighbours and 8 knight's moves."""


@dataclass(frozen=True)
class Occupancy:
    """Which cells of a grid over a heightmap the robot can cross."""

    free: np.ndarray
    """(ny, nx) bool, cell (iy, ix) at x = ix * cell_m, y = iy * cell_m."""
    cell_m: float
    labels: np.ndarray
    """(ny, nx) int: the 8-connected free component of each cell (0: not free)."""

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """(iy, ix) of the cell nearest (x, y), metres."""
        ny, nx = self.free.shape
        return (int(np.clip(round(y / self.cell_m), 0, ny - 1)),
                int(np.clip(round(x / self.cell_m), 0, nx - 1)))

    def crosses(self, start: tuple[float, float], goal: tuple[float, float]) -> bool:
        """Whether the straight segment passes a non-free cell (sampled every cell / 4)."""
        length = float(np.hypot(goal[0] - start[0], goal[1] - start[1]))
        t = np.linspace(0.0, 1.0, max(int(np.ceil(4 * length / self.cell_m)), 1) + 1)
        ny, nx = self.free.shape
        ix = np.clip(np.round((start[0] + t * (goal[0] - start[0])) / self.cell_m), 0, nx - 1)
        iy = np.clip(np.round((start[1] + t * (goal[1] - start[1])) / self.cell_m), 0, ny - 1)
        return bool((~self.free[iy.astype(int), ix.astype(int)]).any())

    def geodesic(self, start: tuple[float, float], goals: np.ndarray) -> np.ndarray:
        """(G,) shortest free-cell path lengths (m) from ``start`` to each of ``goals``
        (G, 2), 16-connected; inf where not connected."""
        distances = self.distances_from(start).ravel()
        nx = self.free.shape[1]
        targets = [iy * nx + ix for iy, ix in (self.cell_of(float(gx), float(gy))
                                                for gx, gy in goals)]
        return distances[targets]

    def distances_from(self, point: tuple[float, float]) -> np.ndarray:
        """(ny, nx) the shortest free-cell path length (m) between ``point``'s cell and
        every cell, 16-connected (the graph is symmetric); inf where not connected."""
        ny, nx = self.free.shape
        index = np.arange(ny * nx).reshape(ny, nx)
        rows, cols, weights = [], [], []
        for dy, dx in _MOVES:
            ok = _shifted_and(self.free, self.free, dy, dx)
            for my, mx in _between(dy, dx):  # the cells the move passes
                ok &= _shifted_and(np.ones_like(self.free), self.free, my, mx)
            iy, ix = np.nonzero(ok)
            rows.append(index[iy, ix])
            cols.append(index[iy + dy, ix + dx])
            weights.append(np.full(len(iy), self.cell_m * np.hypot(dy, dx)))
        graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows),
                                                      np.concatenate(cols))),
                           shape=(ny * nx, ny * nx)).tocsr()
        return dijkstra(graph, indices=index[self.cell_of(*point)]).reshape(ny, nx)


class DistanceToGo:
    """The distance still to walk to a goal from any point: the geodesic over the free
    grid from the nearest cell connected to the goal, plus the straight line to that cell
    (so a robot off the free cells, where a classifier let it go, still has a distance;
    the straight line to the goal where no cell connects)."""

    def __init__(self, grid: Occupancy, goal: tuple[float, float]):
        self.grid = grid
        self.goal = (float(goal[0]), float(goal[1]))
        field = grid.distances_from(self.goal)
        connected = np.isfinite(field)
        self.field = field
        if connected.any():
            self.nearest = ndimage.distance_transform_edt(
                ~connected, return_distances=False, return_indices=True)
        else:
            self.nearest = None

    def __call__(self, x: float, y: float) -> float:
        if self.nearest is None:
            return float(np.hypot(self.goal[0] - x, self.goal[1] - y))
        iy, ix = self.grid.cell_of(x, y)
        ny_, nx_ = self.nearest[0][iy, ix], self.nearest[1][iy, ix]
        offset = np.hypot(nx_ * self.grid.cell_m - x, ny_ * self.grid.cell_m - y)
        return float(self.field[ny_, nx_] + offset)


def _shifted_and(a: np.ndarray, b: np.ndarray, dy: int, dx: int) -> np.ndarray:
    """(ny, nx) ``a[iy, ix] & b[iy + dy, ix + dx]``, False where the shift leaves the grid."""
    ny, nx = a.shape
    out = np.zeros_like(a, dtype=bool)
    ys, yd = slice(max(0, -dy), min(ny, ny - dy)), slice(max(0, dy), min(ny, ny + dy))
    xs, xd = slice(max(0, -dx), min(nx, nx - dx)), slice(max(0, dx), min(nx, nx + dx))
    out[ys, xs] = a[ys, xs] & b[yd, xd]
    return out


def _between(dy: int, dx: int) -> list[tuple[int, int]]:
    """The cells, relative to a move's origin, that a move passes besides its ends: both
    orthogonal neighbours of a diagonal step (no corner cutting), the two cells a knight's
    move crosses."""
    if abs(dy) == 1 and abs(dx) == 1:
        return [(dy, 0), (0, dx)]
    if abs(dy) == 2:
        return [(dy // 2, 0), (dy // 2, dx)]
    if abs(dx) == 2:
        return [(0, dx // 2), (dy, dx // 2)]
    return []


def occupancy(heightmap: Heightmap, cfg: EpisodeConfig) -> Occupancy:
    """The free cells of ``heightmap`` by its geometry (see the module docstring)."""
    width, depth = heightmap.extent
    xs = np.arange(0.0, width + 1e-9, cfg.cell_m)
    ys = np.arange(0.0, depth + 1e-9, cfg.cell_m)
    gx, gy = np.meshgrid(xs, ys)
    size = max(int(round(cfg.footprint_m / heightmap.resolution)), 3)
    patch = PatchConfig(size=size, side_m=size * heightmap.resolution, ahead_m=0.0)
    patches = extract(heightmap, gx.ravel(), gy.ravel(), np.zeros(gx.size), patch)
    features = geometric_features(patches, spacing_m=heightmap.resolution)
    free = ((features[:, 0] <= np.radians(cfg.max_slope_deg))
            & (features[:, 2] <= cfg.max_step_m)).reshape(gx.shape)
    m = cfg.edge_margin_m - 1e-9
    free &= (gx >= m) & (gx <= width - m) & (gy >= m) & (gy <= depth - m)
    labels, _ = ndimage.label(free, structure=np.ones((3, 3), int))
    return Occupancy(free, cfg.cell_m, labels)


@dataclass(frozen=True)
class Episode:
    """One start-goal pair."""

    start: tuple[float, float, float]
    """(x, y, yaw): metres, radians; the robot faces the goal."""
    goal: tuple[float, float]
    straight_m: float
    """Straight-line start-goal distance."""
    geodesic_m: float
    """Shortest path over free cells (>= straight_m): SPL's shortest path."""
    crosses: bool
    """Whether the straight line crosses a non-free cell."""

    def to_dict(self) -> dict:
        return {"start": [round(v, 4) for v in self.start],
                "goal": [round(v, 4) for v in self.goal],
                "straight_m": round(self.straight_m, 4), "geodesic_m": round(self.geodesic_m, 4),
                "crosses": self.crosses}


def sample_episodes(heightmap: Heightmap, cfg: EpisodeConfig, count: int, seed: int,
                    map_seed: int = 0, grid: Occupancy | None = None) -> list[Episode]:
    """Up to ``count`` seeded episodes on ``heightmap`` (fewer only where ``candidates``
    draws find fewer pairs); the same seeds always give the same episodes."""
    grid = grid or occupancy(heightmap, cfg)
    rng = np.random.default_rng([seed, map_seed])
    iy, ix = np.nonzero(grid.free)
    if not len(iy):
        return []
    centres = np.column_stack([ix, iy]) * grid.cell_m  # (F, 2) x, y
    components = grid.labels[iy, ix]
    crossing: list[tuple[int, int]] = []
    clear: list[tuple[int, int]] = []
    seen: set[tuple[int, int]] = set()
    for _ in range(cfg.candidates):
        a = int(rng.integers(len(centres)))
        distance = np.hypot(*(centres - centres[a]).T)
        options = np.flatnonzero((components == components[a])
                                 & (distance >= cfg.min_distance_m)
                                 & (distance <= cfg.max_distance_m))
        if not len(options):
            continue
        b = int(options[rng.integers(len(options))])
        if (a, b) in seen:
            continue
        seen.add((a, b))
        (crossing if grid.crosses(tuple(centres[a]), tuple(centres[b])) else clear).append(
            (a, b))
        if len(crossing) >= count:
            break
    episodes = []
    for a, b in crossing + clear:
        if len(episodes) == count:
            break
        (sx, sy), (gx, gy) = centres[a], centres[b]
        straight = float(np.hypot(gx - sx, gy - sy))
        geodesic = float(grid.geodesic((sx, sy), np.array([[gx, gy]]))[0])
        if not np.isfinite(geodesic):
            # one component by 8-connectivity, but no path without cutting a blocked corner
            continue
        episodes.append(Episode(
            start=(float(sx), float(sy), float(np.arctan2(gy - sy, gx - sx))),
            goal=(float(gx), float(gy)), straight_m=straight,
            geodesic_m=max(geodesic, straight), crosses=(a, b) in set(crossing)))
    return episodes
