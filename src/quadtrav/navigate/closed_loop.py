"""Closed-loop navigation: the MuJoCo quadruped follows the DWA planner.

:func:`navigate_terrain` runs several episodes on one terrain at once, one robot each in
one :class:`quadtrav.robot.RobotBatch` (robots do not interact, so an episode's outcome
does not depend on the others in the batch), each with its own cost source (``None``: the
goal alone, or a :class:`quadtrav.maps.format.TraversabilityMap`). Every planning period
``dwa.dt`` (10 Hz) each robot still running is planned for from its *measured* base pose
(x, y, yaw), with the dynamic window reached from its *last command* (v, w): the trot's
measured yaw rate swings by more than the window's half-width within every stride, so a
window centred on it would often exclude walking straight on. The command is then held for
dt at the control rate (``robot.control_dt``). A robot's episode ends:

- ``success``: its base within ``dwa.goal_tolerance`` of the goal (checked every tick);
- ``fell``, ``left_map``, ``unstable``: :func:`quadtrav.rollouts.trials.end_reasons`, the
  rollouts' own end detection, every tick;
- ``stuck``: its distance to go has not dropped by ``stuck_progress_m`` over the last
  ``stuck_window_s`` seconds (checked every planning period). The distance to go is the
  geodesic to the goal over the heightmap's geometric free grid
  (:class:`quadtrav.navigate.episodes.DistanceToGo`, the same for every source), so a
  detour that follows the way round an obstacle is progress; without a grid it is the
  straight-line distance;
- ``timeout``: ``timeout_s`` of simulated time without any of the above.

**Global guide.** DWA alone stops for good in front of a wall that fills its horizon (a
local minimum: every sample that moves on is lethal or costs more than standing), as
heading-dependent maps make walls look. So, as ROS ``move_base`` pairs a global planner
with its DWA local planner, a map source first gets a global path (:class:`Guide`):
Dijkstra from the goal over the map's cells (8-connected; a cell's P is its mean over
headings, cells below ``dwa.reject_below`` or not finite are blocked, a step costs its
length times ``1 + GUIDE_COST (1 - P)``; cells within ``GUIDE_EDGE_M`` of where the robot
would leave the map are blocked), and every period the planner's goal is the point
``lookahead_m`` along that path from the robot's cell (the goal itself within
``lookahead_m``). A goal on a blocked cell is moved to the nearest passable cell, and a
robot on a cell with no path follows the path from the nearest cell that has one; only
where no cell has a path does the guide fall back to the goal itself. Each of these is
counted (:class:`GuideStats`), since which episodes they hit depends on the map. The
goal-only source plans straight at the goal.

Trajectories are recorded every planning period (and at the end); the path length is the
base's horizontal distance walked, summed every control tick.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from quadtrav.heightmap import Heightmap
from quadtrav.maps.format import TraversabilityMap
from quadtrav.navigate.dwa import CostSource, plan
from quadtrav.navigate.dwa_config import DWAConfig
from quadtrav.navigate.episodes import DistanceToGo, Episode, Occupancy
from quadtrav.robot import RobotBatch, RobotConfig, build_model
from quadtrav.rollouts.config import RolloutsConfig
from quadtrav.rollouts.records import END_REASONS
from quadtrav.rollouts.trials import base_pose, base_velocity, end_reasons

OUTCOMES = ("success", "fell", "stuck", "timeout", "left_map", "unstable")
"""How an episode ends."""
GUIDE_COST = 2.0
"""The global path's step cost: length x (1 + GUIDE_COST (1 - P))."""
GUIDE_EDGE_M = 0.4
"""The global path keeps this much farther from the map's edge than where an episode ends
as ``left_map`` (half the robot's length)."""


@dataclass
class GuideStats:
    """How often a guide had to improvise (per episode)."""

    goal_snapped: bool = False
    """The goal's cell was blocked: the path leads to the nearest passable cell."""
    snapped_periods: int = 0
    """Planning periods where the robot's cell had no path, so the nearest cell with one
    was followed."""
    fallback_periods: int = 0
    """Planning periods with no path from anywhere near: straight at the goal."""


class Guide:
    """The global path to one goal over a traversability map: :meth:`waypoint` gives the
    point ``lookahead_m`` along it from any position (see the module docstring)."""

    def __init__(self, trav: TraversabilityMap, goal: tuple[float, float], reject_below: float,
                 lookahead_m: float, bounds: tuple[float, float, float, float] | None = None):
        """``bounds`` (x_lo, x_hi, y_lo, y_hi), metres: cells outside are blocked too. The
        graph's cells are the map's grid (:meth:`TraversabilityMap.to_grid`: a lattice map
        resampled on cells of its own spacing)."""
        trav = trav.to_grid()
        self.goal = (float(goal[0]), float(goal[1]))
        self.x, self.y = trav.x, trav.y
        self.lookahead_m = lookahead_m
        self.stats = GuideStats()
        prob = trav.prob.mean(axis=0, dtype=np.float64)
        ny, nx = prob.shape
        index = np.arange(ny * nx).reshape(ny, nx)
        passable = np.isfinite(prob) & (prob >= reject_below)  # a faulty P: blocked
        if bounds is not None:
            x_lo, x_hi, y_lo, y_hi = bounds
            passable &= ((trav.x >= x_lo) & (trav.x <= x_hi))[None, :]
            passable &= ((trav.y >= y_lo) & (trav.y <= y_hi))[:, None]
        step_x = float(trav.x[1] - trav.x[0]) if nx > 1 else 1.0
        step_y = float(trav.y[1] - trav.y[0]) if ny > 1 else 1.0
        self.shape = (ny, nx)
        self.goal_cell = self._cell(*self.goal)
        if not passable.flat[self.goal_cell] and passable.any():
            self.goal_cell = int(_nearest(passable, (step_y, step_x)).flat[self.goal_cell])
            self.stats.goal_snapped = True
        rows, cols, weights = [], [], []
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if (dy, dx) == (0, 0):
                    continue
                ys = slice(max(0, -dy), ny - max(0, dy))
                xs = slice(max(0, -dx), nx - max(0, dx))
                yd = slice(max(0, dy), ny - max(0, -dy))
                xd = slice(max(0, dx), nx - max(0, -dx))
                ok = passable[ys, xs] & passable[yd, xd]
                length = float(np.hypot(dy * step_y, dx * step_x))
                mean_p = 0.5 * (prob[ys, xs] + prob[yd, xd])
                rows.append(index[ys, xs][ok])
                cols.append(index[yd, xd][ok])
                weights.append((length * (1 + GUIDE_COST * (1 - mean_p)))[ok])
        graph = coo_matrix((np.concatenate(weights),
                            (np.concatenate(rows), np.concatenate(cols))),
                           shape=(ny * nx, ny * nx)).tocsr()
        # the graph is symmetric: distances *from* the goal, predecessors toward it
        self.cost, self.toward = dijkstra(graph, indices=self.goal_cell,
                                          return_predecessors=True)
        reachable = np.isfinite(self.cost).reshape(ny, nx)
        # passable or not, the goal cell is where every path ends
        self._nearest = _nearest(reachable, (step_y, step_x)) if reachable.any() else None

    def _cell(self, x: float, y: float) -> int:
        ix = int(np.argmin(np.abs(self.x - x)))
        iy = int(np.argmin(np.abs(self.y - y)))
        return iy * self.shape[1] + ix

    def waypoint(self, x: float, y: float) -> tuple[float, float]:
        """Where the planner should head from (x, y): ``lookahead_m`` along the path."""
        if np.hypot(self.goal[0] - x, self.goal[1] - y) <= self.lookahead_m:
            return self.goal
        cell = self._cell(x, y)
        if not np.isfinite(self.cost[cell]):
            if self._nearest is None:
                self.stats.fallback_periods += 1
                return self.goal
            cell = int(self._nearest.flat[cell])
            self.stats.snapped_periods += 1
        nx = self.shape[1]
        while cell != self.goal_cell:
            cell = int(self.toward[cell])
            px, py = float(self.x[cell % nx]), float(self.y[cell // nx])
            if np.hypot(px - x, py - y) >= self.lookahead_m:
                return px, py
        return self.goal


def _nearest(mask: np.ndarray, spacing: tuple[float, float]) -> np.ndarray:
    """(ny, nx) the flat index of the nearest cell where ``mask`` holds (itself where it
    does), by Euclidean distance in metres; ``mask`` must hold somewhere."""
    from scipy import ndimage

    iy, ix = ndimage.distance_transform_edt(~mask, sampling=spacing, return_distances=False,
                                            return_indices=True)
    return iy * mask.shape[1] + ix


@dataclass
class Limits:
    """When an episode gives up (the ``navigate`` section's fields)."""

    timeout_s: float
    stuck_window_s: float
    stuck_progress_m: float


@dataclass
class Outcome:
    """One episode's result."""

    outcome: str
    """One of :data:`OUTCOMES`."""
    time_s: float
    """Simulated seconds until it ended."""
    path_m: float
    """Horizontal distance the base walked."""
    final_distance_m: float
    """Distance to the goal at the end."""
    trajectory: np.ndarray
    """(T, 2) base x, y every planning period, and at the end."""
    guide: GuideStats | None = None
    """The global guide's improvisations (None: no guide, the goal-only source)."""

    @property
    def success(self) -> bool:
        return self.outcome == "success"


def navigate_terrain(heightmap: Heightmap, robot: RobotConfig, dwa: DWAConfig,
                     limits: Limits, episodes: Sequence[Episode],
                     sources: Sequence[CostSource | None],
                     end_cfg: RolloutsConfig | None = None, lookahead_m: float = 1.5,
                     progress: Callable[[int], None] | None = None,
                     grid: Occupancy | None = None) -> list[Outcome]:
    """Run episode i with cost source ``sources[i]``, all at once; one :class:`Outcome`
    each, in order. ``end_cfg``'s ``end`` section detects falls (default: the rollouts'
    defaults); map sources are guided by a global path ``lookahead_m`` ahead (0: none);
    ``progress(n)`` is called as n episodes end; ``grid``, the heightmap's geometric free
    grid, measures the distance to go for ``stuck`` (None: the straight line)."""
    if len(episodes) != len(sources):
        raise ValueError(f"{len(episodes)} episodes but {len(sources)} cost sources")
    k = len(episodes)
    if k == 0:
        return []
    end_cfg = end_cfg or RolloutsConfig()
    control_dt = robot.control_dt
    ticks = int(round(dwa.dt / control_dt))
    if ticks < 1 or abs(ticks * control_dt - dwa.dt) > 1e-6:
        raise ValueError(f"dwa.dt = {dwa.dt} s is not a whole number of control periods "
                         f"({control_dt} s)")
    goals = np.array([e.goal for e in episodes], np.float64)
    width, depth = heightmap.extent
    edge = end_cfg.end.edge_margin_m + GUIDE_EDGE_M
    bounds = (edge, width - edge, edge, depth - edge)
    guides = [Guide(src, e.goal, dwa.reject_below, lookahead_m, bounds)
              if lookahead_m > 0 and isinstance(src, TraversabilityMap) else None
              for e, src in zip(episodes, sources, strict=True)]
    to_go = [DistanceToGo(grid, e.goal) if grid is not None else None for e in episodes]
    model = build_model(robot, heightmap.heights, heightmap.resolution)
    batch = RobotBatch(robot, [model] * k)
    batch.place(np.array([e.start for e in episodes], np.float64))
    window = max(int(round(limits.stuck_window_s / dwa.dt)), 1)
    max_periods = int(np.ceil(limits.timeout_s / dwa.dt - 1e-9))

    active = np.ones(k, bool)
    outcome = [""] * k
    end_time = np.zeros(k)
    path = np.zeros(k)
    trajectories: list[list[np.ndarray]] = [[] for _ in range(k)]
    best: list[list[float]] = [[] for _ in range(k)]  # running minimum distance to go
    pose = base_pose(batch.state())
    command = np.zeros((k, 2))
    tick = 0

    def finish(i: int, reason: str) -> None:
        active[i] = False
        outcome[i] = reason
        end_time[i] = tick * control_dt
        trajectories[i].append(pose[i, :2].copy())
        if progress is not None:
            progress(1)

    for period in range(max_periods + 1):
        distance = np.hypot(*(goals - pose[:, :2]).T)
        for i in np.flatnonzero(active):
            trajectories[i].append(pose[i, :2].copy())
            togo = distance[i] if to_go[i] is None else to_go[i](pose[i, 0], pose[i, 1])
            history = best[i]
            history.append(min(togo, history[-1]) if history else togo)
            if period >= window and history[-1 - window] - history[-1] < limits.stuck_progress_m:
                finish(i, "stuck")
                continue
            if period == max_periods:
                finish(i, "timeout")
                continue
            state = (pose[i, 0], pose[i, 1], pose[i, 5], command[i, 0], command[i, 1])
            guide = guides[i]
            target = (guide.waypoint(pose[i, 0], pose[i, 1]) if guide is not None
                      else (goals[i, 0], goals[i, 1]))
            step = plan(state, target, dwa, sources[i])
            command[i] = step.v, step.w
        if not active.any():
            break
        for _ in range(ticks):
            running = active.copy()
            batch.step(command[:, 0], command[:, 1], running)
            tick += 1
            state = batch.state()
            new_pose = base_pose(state)
            moved = np.hypot(*(new_pose[:, :2] - pose[:, :2]).T)
            path[running] += np.nan_to_num(moved[running])
            pose = np.where(running[:, None], new_pose, pose)
            reasons = end_reasons(pose, base_velocity(state), state.body_contact, heightmap,
                                  end_cfg)
            reached = np.hypot(*(goals - pose[:, :2]).T) <= dwa.goal_tolerance
            for i in np.flatnonzero(running):
                if reasons[i] >= 0:
                    finish(i, END_REASONS[reasons[i]])
                elif reached[i]:
                    finish(i, "success")
            if not active.any():
                break
    final = np.hypot(*(goals - pose[:, :2]).T)
    return [Outcome(outcome[i], float(end_time[i]), float(path[i]), float(final[i]),
                    np.array(trajectories[i]),
                    guides[i].stats if guides[i] is not None else None) for i in range(k)]
