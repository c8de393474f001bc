"""One DWA planning step, vectorised (quadtrav.navigate.dwa.plan) against a plain
per-trajectory Python loop computing the same costs (:func:`plan_loop`, the shape of the
well-known PythonRobotics dwa: for v: for w: predict the trajectory step by step, score it).

    python benchmarks/bench_dwa.py [--repeats 300] [--loop-repeats 15]

Scene: a synthetic TraversabilityMap of 41 x 41 cells x 32 headings at 0.25 m (10 x 10 m;
random smooth P(traversable) with a few lethal pits, no trained model needed), the robot
moving at 0.3 m/s in the middle toward a goal 5 m away, conf/dwa/default.yaml's planner
(20 x 20 = 400 samples, 3 s horizon at dt 0.1 s: 12,000 poses). Both are timed in this
process, interleaved; printed: the median time per step of each, the vectorised step with
``TraversabilityMap.lookup`` and with :class:`GatherLookup` (the map's former lookup: plain
fancy indexing of the eight neighbours, the same values), and the ratios loop /
vectorised. All must choose the same (v, w); the script checks that.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from quadtrav.config import section
from quadtrav.maps.format import TraversabilityMap, headings_of
from quadtrav.navigate.dwa import CostSource, State, dynamic_window, plan, window_axes
from quadtrav.navigate.dwa_config import DWAConfig, check

ROOT = Path(__file__).resolve().parents[1]


def load_config() -> DWAConfig:
    """conf/dwa/default.yaml, validated as the ``dwa`` section."""
    cfg = OmegaConf.create({"dwa": OmegaConf.load(ROOT / "conf/dwa/default.yaml")})
    dwa = section(cfg, "dwa", DWAConfig, "conf/dwa/default.yaml")
    check(dwa, "conf/dwa/default.yaml")
    return dwa


def synthetic_map(seed: int = 0, cells: int = 41, resolution: float = 0.25,
                  headings: int = 32) -> TraversabilityMap:
    """Smooth random P(traversable) in about [0.5, 1], heading-dependent, with lethal
    discs (P = 0) of 0.5 to 1 m radius at six random places."""
    rng = np.random.default_rng(seed)
    coords = resolution * np.arange(cells)
    gx, gy = np.meshgrid(coords, coords)  # (ny, nx)
    yaw = headings_of(headings)
    prob = np.full((headings, cells, cells), 0.75)
    for _ in range(4):  # a few random plane waves, heading-modulated
        kx, ky = rng.normal(0.0, 1.2, 2)
        phase, amp = rng.uniform(0, 2 * np.pi), rng.uniform(0.05, 0.1)
        wave = np.sin(kx * gx + ky * gy + phase)
        prob += amp * np.cos(yaw - rng.uniform(0, 2 * np.pi))[:, None, None] * wave
    for _ in range(6):
        cx, cy = rng.uniform(0, coords[-1], 2)
        radius = rng.uniform(0.5, 1.0)
        prob[:, np.hypot(gx - cx, gy - cy) < radius] = 0.0
    return TraversabilityMap.grid(np.clip(prob, 0.0, 1.0), coords, coords, yaw, "synthetic")


class GatherLookup:
    """The same values as ``TraversabilityMap.lookup`` (bilinear in x, y, linear and
    periodic in heading, 0 outside the grid), computed the plain way: fancy indexing of
    ``prob`` at the eight neighbours of every pose. The reference for the map's lookup."""

    def __init__(self, trav_map: TraversabilityMap):
        self.map = trav_map

    def lookup(self, x, y, yaw) -> np.ndarray:
        m = self.map
        x, y, yaw = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(y, np.float64),
                                        np.asarray(yaw, np.float64))
        ix, tx, inside_x = _axis(m.x, x)
        iy, ty, inside_y = _axis(m.y, y)
        inside = inside_x & inside_y & np.isfinite(yaw)
        k = m.headings
        fk = np.mod(np.nan_to_num(yaw, nan=0.0, posinf=0.0, neginf=0.0), 2 * np.pi) \
            / (2 * np.pi) * k
        k0 = np.floor(fk).astype(np.int64)
        tk = fk - k0
        k0 %= k
        k1 = (k0 + 1) % k
        ix1 = np.minimum(ix + 1, len(m.x) - 1)
        iy1 = np.minimum(iy + 1, len(m.y) - 1)

        def bilinear(heading: np.ndarray) -> np.ndarray:
            p = m.prob
            return ((1 - ty) * ((1 - tx) * p[heading, iy, ix] + tx * p[heading, iy, ix1])
                    + ty * ((1 - tx) * p[heading, iy1, ix] + tx * p[heading, iy1, ix1]))

        value = (1 - tk) * bilinear(k0) + tk * bilinear(k1)
        return np.where(inside, value, 0.0).astype(np.float32)


def _axis(coords: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each value's lower cell index along an equally spaced axis, its fraction towards the
    next cell, and whether it lies within the first..last coordinate."""
    n = len(coords)
    step = (coords[-1] - coords[0]) / (n - 1) if n > 1 else 1.0
    f = (values - coords[0]) / step
    inside = (f >= -1e-9) & (f <= n - 1 + 1e-9)
    f = np.clip(np.nan_to_num(f, nan=0.0), 0.0, n - 1.0)
    i = np.minimum(f.astype(np.int64), max(n - 2, 0))
    return i, f - i, inside


# ---- the plain reference: one trajectory at a time, one pose at a time ----

def wrap(angle: float) -> float:
    """An angle wrapped to [-pi, pi), radians."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def motion(x: float, y: float, yaw: float, v: float, w: float,
           dt: float) -> tuple[float, float, float]:
    """The unicycle after holding (v, w) for dt: an exact arc (a line when w = 0)."""
    if w == 0.0:
        return x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw), yaw
    radius, turned = v / w, yaw + w * dt
    return (x + radius * (math.sin(turned) - math.sin(yaw)),
            y - radius * (math.cos(turned) - math.cos(yaw)), turned)


def predict_trajectory(x: float, y: float, yaw: float, v: float, w: float,
                       cfg: DWAConfig) -> list[tuple[float, float, float]]:
    """The poses after dt, 2 dt, ..., horizon_s, stepped one control period at a time."""
    trajectory = []
    for _ in range(cfg.steps):
        x, y, yaw = motion(x, y, yaw, v, w, cfg.dt)
        trajectory.append((x, y, yaw))
    return trajectory


def calc_cost(trajectory: list[tuple[float, float, float]], v: float, state: State,
              goal: tuple[float, float], cfg: DWAConfig,
              trav: CostSource | None) -> tuple[float, bool]:
    """(total cost, admissible) of one trajectory: the terms of quadtrav.navigate.dwa."""
    gx, gy = goal
    end, reached = len(trajectory) - 1, False
    for i, (x, y, _) in enumerate(trajectory):
        if (gx - x) ** 2 + (gy - y) ** 2 <= cfg.goal_tolerance ** 2:
            end, reached = i, True
            break
    ex, ey, eyaw = trajectory[end]
    heading = 0.0 if reached else abs(wrap(math.atan2(gy - ey, gx - ex) - eyaw)) / math.pi
    now = math.hypot(gx - state[0], gy - state[1])
    change = (math.hypot(gx - ex, gy - ey) - now) / (cfg.v_max * cfg.horizon_s)
    progress = min(max(0.5 + 0.5 * change, 0.0), 1.0)
    speed = (cfg.v_max - v) / (cfg.v_max - cfg.v_min)
    traversability, risk, admissible = 0.0, 0.0, True
    if trav is not None:
        poses = trajectory[:end + 1]
        back = math.pi if v < 0 else 0.0
        prob = trav.lookup(np.array([p[0] for p in poses]), np.array([p[1] for p in poses]),
                           np.array([p[2] + back for p in poses]))
        values = [float(p) for p in prob]
        traversability = 1.0 - sum(values) / len(values)
        risk = 1.0 - min(values)
        admissible = v == 0.0 or min(values) >= cfg.reject_below
    total = (cfg.heading_gain * heading + cfg.progress_gain * progress
             + cfg.speed_gain * speed + cfg.traversability_gain * traversability
             + cfg.risk_gain * risk)
    return total, admissible


def plan_loop(state: State, goal: tuple[float, float], cfg: DWAConfig,
              trav: CostSource | None = None) -> tuple[float, float, float] | None:
    """(v, w, cost) of the cheapest admissible sample of the dynamic window, or None when
    none is admissible: the sampled search of ``plan``, one trajectory at a time (the goal
    check and the braking fallback are plan's few scalar lines, not repeated here)."""
    x, y, yaw, v, w = state
    yaw = wrap(yaw)
    vs, ws = window_axes(dynamic_window(v, w, cfg), cfg)
    best: tuple[float, float, float] | None = None
    for vi in vs:
        for wi in ws:
            trajectory = predict_trajectory(x, y, yaw, float(vi), float(wi), cfg)
            cost, admissible = calc_cost(trajectory, float(vi), (x, y, yaw, v, w), goal, cfg,
                                         trav)
            if admissible and (best is None or cost < best[2]):
                best = (float(vi), float(wi), cost)
    return best


# ---- timing ----

def median_seconds(step: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        step()
        times.append(time.perf_counter() - started)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=300, help="vectorised steps timed")
    parser.add_argument("--loop-repeats", type=int, default=15, help="loop steps timed")
    args = parser.parse_args()
    cfg = load_config()
    trav_map = synthetic_map()
    gather = GatherLookup(trav_map)
    state, goal = (5.0, 5.0, 0.4, 0.3, 0.1), (9.0, 8.0)
    chosen = plan(state, goal, cfg, trav_map)
    reference = plan_loop(state, goal, cfg, trav_map)
    assert reference is not None and chosen.admissible
    assert (chosen.v, chosen.w) == reference[:2], (chosen, reference)
    gathered = plan(state, goal, cfg, gather)
    assert (gathered.v, gathered.w) == reference[:2], (gathered, reference)
    vectorised, prepared, loop = [], [], []
    for _ in range(3):  # interleaved, so a busy spell of the machine hits all of them
        vectorised.append(median_seconds(lambda: plan(state, goal, cfg, trav_map),
                                         args.repeats))
        prepared.append(median_seconds(lambda: plan(state, goal, cfg, gather), args.repeats))
        loop.append(median_seconds(lambda: plan_loop(state, goal, cfg, trav_map),
                                   args.loop_repeats))
    vec, pre, ref = min(vectorised), min(prepared), min(loop)
    poses = cfg.samples * cfg.steps
    print(f"DWA step: {cfg.v_samples} x {cfg.w_samples} = {cfg.samples} samples x "
          f"{cfg.steps} steps = {poses} poses, 41 x 41 x 32 map, chose v = {chosen.v:.3f} "
          f"m/s, w = {chosen.w:.3f} rad/s (loop agrees); best of 3 medians:")
    print(f"  vectorised, TraversabilityMap.lookup  {vec * 1e3:7.2f} ms   "
          f"loop / vectorised {ref / vec:6.1f}")
    print(f"  vectorised, GatherLookup (former)     {pre * 1e3:7.2f} ms   "
          f"loop / vectorised {ref / pre:6.1f}")
    print(f"  plain per-trajectory loop             {ref * 1e3:7.2f} ms")


if __name__ == "__main__":
    main()
