"""The Dynamic Window Approach local planner (Fox, Burgard & Thrun 1997) with a
traversability cost, vectorised over every (v, w) sample at once.

Conventions: world frame x, y in metres, yaw in radians counter-clockwise from +x; v is the
forward speed along the heading (m/s), w the yaw rate (rad/s, counter-clockwise positive).
The robot is a unicycle: it holds each command for one control period ``dt``.

One planning step (:func:`plan`):

1. the *dynamic window*: the velocities the accelerations reach within one ``dt``,
   intersected with the velocity limits (:func:`dynamic_window`);
2. ``v_samples x w_samples`` pairs evenly spaced over the window (:func:`velocity_samples`),
   each rolled out as a constant-velocity arc over the horizon, exactly (:func:`rollout`);
3. each trajectory scored by four costs, each normalised to [0, 1] and weighted by its
   ``<term>_gain`` (:func:`score`):

   - **heading**: ``|bearing to the goal - heading| / pi`` at the trajectory's end;
   - **progress**: the change of distance to the goal over the trajectory,
     ``0.5 + 0.5 (d_end - d_now) / (v_max horizon_s)`` clipped to [0, 1] (0: as much
     closer as the fastest robot could get, 0.5: no closer, 1: that much farther);
   - **speed**: ``(v_max - v) / (v_max - v_min)``: prefer fast;
   - **traversability**: ``1 - mean`` of P(traversable) at the trajectory's poses, looked
     up at the heading of travel (yaw, or yaw + pi when reversing): the paper's cost;
   - **risk**: ``1 - min`` of the same P: the trajectory's worst pose, so that one bad
     cell is not averaged away by good ones (``risk_gain`` 0 gives the paper's plain
     traversability cost);

   a trajectory that walks through any pose with P(traversable) < ``reject_below``, or
   with P not finite (a fault of the cost source: it counts as 0), is inadmissible, like
   one through a lethal cell of a ROS costmap. Turning on the spot (v = 0) is never
   rejected: the robot already stands there. A trajectory that comes within
   ``goal_tolerance`` of the goal *ends* there: its later poses are not scored (the robot
   will stop there), and its heading cost is 0;
4. the admissible sample of least total cost is commanded (a sample whose cost is not
   finite, e.g. from a state that is not, never is). If there is none, the robot
   brakes (v as near 0 as the window allows) and turns toward the goal's side as fast as
   the window allows, rather than drive on into a lethal region. Within
   ``goal_tolerance`` of the goal it brakes to (0, 0).

The traversability comes from any :class:`CostSource`, e.g. a
:class:`quadtrav.maps.format.TraversabilityMap`, whose ``lookup`` is built for the
planner's many poses (a step of 400 samples x 30 poses takes well under 2 ms on 2 CPU
cores).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from quadtrav.navigate.dwa_config import DWAConfig

State = tuple[float, float, float, float, float]
"""(x, y, yaw, v, w): the current pose (m, m, rad) and the velocity the dynamic window is
reached from (m/s, rad/s): in closed loop the last command, not the measured velocity (a
trot's yaw rate swings by more than the window's half-width within every stride)."""
Goal = tuple[float, float]
"""(x, y), metres."""
Window = tuple[float, float, float, float]
"""(v_lo, v_hi, w_lo, w_hi): the velocities one step may command, m/s and rad/s."""

TERMS = ("heading", "progress", "speed", "traversability", "risk")
"""The cost terms, each in [0, 1], weighted by ``<term>_gain``."""



class CostSource(Protocol):
    """What the planner asks about the terrain, e.g. a
    :class:`quadtrav.maps.format.TraversabilityMap`."""

    def lookup(self, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """P(traversable) in [0, 1] at poses (arrays of one shape; m, m, rad); a value that
        is not finite counts as blocked."""
        ...


@dataclass
class Scores:
    """Every sample's cost terms (each (S,), in [0, 1]), admissibility and total."""

    heading: np.ndarray
    progress: np.ndarray
    speed: np.ndarray
    traversability: np.ndarray
    risk: np.ndarray
    admissible: np.ndarray
    """(S,) bool: walks through no pose with P(traversable) < reject_below or not finite."""
    total: np.ndarray
    """(S,) the weighted sum of the terms (inadmissible samples included)."""


@dataclass
class Plan:
    """One planning step's decision."""

    v: float
    """m/s, the commanded forward speed."""
    w: float
    """rad/s, the commanded yaw rate."""
    cost: float
    """Total cost of the chosen sample; ``inf`` when none was admissible, 0 at the goal."""
    trajectory: np.ndarray
    """(T + 1, 3) x, y, yaw of the command held over the horizon, from the current pose."""
    admissible: bool
    """Whether any sample was admissible, at a finite cost (False: the robot brakes and
    turns)."""
    reached: bool = False
    """The goal was within ``goal_tolerance``: the robot brakes to (0, 0)."""
    terms: dict[str, float] = field(default_factory=dict)
    """The chosen sample's cost terms (empty when braking)."""


def wrap(angle: np.ndarray | float) -> np.ndarray:
    """Angles wrapped to [-pi, pi), radians."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def dynamic_window(v: float, w: float, cfg: DWAConfig) -> Window:
    """(v_lo, v_hi, w_lo, w_hi): the velocity limits intersected with what the acceleration
    limits reach from (v, w) within one dt. The velocity limits always hold: should (v, w)
    lie so far outside them that the two do not meet (a measured velocity can), that axis's
    window is the limit nearest the reachable values."""
    return (*_window(v, cfg.v_min, cfg.v_max, cfg.a_max * cfg.dt),
            *_window(w, -cfg.w_max, cfg.w_max, cfg.alpha_max * cfg.dt))


def _window(value: float, low: float, high: float, reach: float) -> tuple[float, float]:
    lo, hi = max(low, value - reach), min(high, value + reach)
    if lo > hi:
        lo = hi = low if value < low else high
    return lo, hi


def axis_samples(lo: float, hi: float, count: int) -> np.ndarray:
    """``count`` values evenly spaced over [lo, hi]; the one nearest 0 becomes exactly 0
    when 0 lies in the interval (so stopping and driving straight are always samples)."""
    values = np.linspace(lo, hi, count)
    if lo <= 0.0 <= hi:
        values[np.argmin(np.abs(values))] = 0.0
    return values


def window_axes(window: Window, cfg: DWAConfig) -> tuple[np.ndarray, np.ndarray]:
    """(vs (v_samples,), ws (w_samples,)): the sampled speeds and yaw rates of a window."""
    v_lo, v_hi, w_lo, w_hi = window
    return axis_samples(v_lo, v_hi, cfg.v_samples), axis_samples(w_lo, w_hi, cfg.w_samples)


def velocity_samples(window: Window, cfg: DWAConfig) -> tuple[np.ndarray, np.ndarray]:
    """(V, W), each (v_samples * w_samples,): the grid over the window, v-major (sample
    ``i * w_samples + j`` is the i-th speed with the j-th yaw rate)."""
    vs, ws = window_axes(window, cfg)
    return np.repeat(vs, len(ws)), np.tile(ws, len(vs))


def rollout(x: float, y: float, yaw: float, v: np.ndarray | float, w: np.ndarray | float,
            cfg: DWAConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(X, Y, YAW), each (S, T): the poses at t = dt, 2 dt, ..., horizon_s of each of the S
    commands (v[s], w[s]) held from the pose (x, y, yaw); T = horizon_s / dt. YAW is not
    wrapped.

    Exact unicycle arcs in closed form, no loop: after time t the robot has turned ``w t``
    and moved along the chord of length ``v t sinc(w t / 2)`` at the mean heading
    ``yaw + w t / 2`` (the straight line when w = 0). The chord is v times a function of
    (w, t), so the trigonometry is done once per distinct w (a window's grid has
    ``w_samples`` of them), not once per pose."""
    v, w = np.broadcast_arrays(np.atleast_1d(np.asarray(v, np.float64)),
                               np.atleast_1d(np.asarray(w, np.float64)))
    rates, which = np.unique(w, return_inverse=True)
    unit_x, unit_y, turned = _arcs(yaw, rates, cfg)
    v = v[:, None]
    return (x + v * unit_x.take(which, axis=0), y + v * unit_y.take(which, axis=0),
            turned.take(which, axis=0))


def _arcs(yaw: float, w: np.ndarray, cfg: DWAConfig) -> tuple[np.ndarray, ...]:
    """(U, T) each, for U yaw rates: the displacement in x and in y per unit of v (metres
    per m/s) after t = dt .. horizon_s, and the heading then (rad)."""
    t = cfg.dt * np.arange(1, cfg.steps + 1)
    half = 0.5 * w[:, None] * t
    mid = yaw + half
    length = t * np.sinc(half / np.pi)  # np.sinc(u) = sin(pi u) / (pi u)
    return length * np.cos(mid), length * np.sin(mid), mid + half


def _grid_rollout(x: float, y: float, yaw: float, vs: np.ndarray, ws: np.ndarray,
                  cfg: DWAConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`rollout` of the grid ``vs x ws`` (v-major, like :func:`velocity_samples`)."""
    unit_x, unit_y, turned = _arcs(yaw, ws, cfg)
    v = vs[:, None, None]
    shape = (len(vs) * len(ws), cfg.steps)
    yaws = np.broadcast_to(turned, (len(vs), *turned.shape)).reshape(shape)
    return (x + v * unit_x).reshape(shape), (y + v * unit_y).reshape(shape), yaws


def score(X: np.ndarray, Y: np.ndarray, YAW: np.ndarray, V: np.ndarray, state: State,
          goal: Goal, cfg: DWAConfig, trav: CostSource | None = None) -> Scores:
    """The cost terms of S trajectories (X, Y, YAW (S, T) from :func:`rollout`, V (S,)
    their speeds) from ``state`` toward ``goal``, as the module's docstring defines them.
    ``trav=None`` scores the goal alone (traversability 0, every sample admissible)."""
    samples, steps = X.shape
    gx, gy = goal
    dx, dy = gx - X, gy - Y
    within = dx * dx + dy * dy <= cfg.goal_tolerance ** 2
    reached = within.any(axis=1)
    end = np.where(reached, within.argmax(axis=1), steps - 1)  # each trajectory's last pose
    rows = np.arange(samples)
    end_dx, end_dy = dx[rows, end], dy[rows, end]
    bearing = np.arctan2(end_dy, end_dx)
    heading = np.where(reached, 0.0, np.abs(wrap(bearing - YAW[rows, end])) / np.pi)
    now = np.hypot(gx - state[0], gy - state[1])
    change = (np.hypot(end_dx, end_dy) - now) / (cfg.v_max * cfg.horizon_s)
    progress = np.clip(0.5 + 0.5 * change, 0.0, 1.0)
    speed = (cfg.v_max - V) / (cfg.v_max - cfg.v_min)
    if trav is None:
        traversability, risk = np.zeros(samples), np.zeros(samples)
        admissible = np.ones(samples, bool)
    else:
        traversability, risk, admissible = _traversability(X, Y, YAW, V, end, cfg, trav)
    total = (cfg.heading_gain * heading + cfg.progress_gain * progress
             + cfg.speed_gain * speed + cfg.traversability_gain * traversability
             + cfg.risk_gain * risk)
    return Scores(heading, progress, speed, traversability, risk, admissible, total)


def _traversability(X: np.ndarray, Y: np.ndarray, YAW: np.ndarray, V: np.ndarray,
                    end: np.ndarray, cfg: DWAConfig,
                    trav: CostSource) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(S,) 1 - the mean and (S,) 1 - the least P(traversable) over each trajectory's poses
    up to ``end``, and (S,) admissible: walks through no such pose with P < reject_below
    or P not finite."""
    travel = YAW if V.min() >= 0 else YAW + np.where(V < 0, np.pi, 0.0)[:, None]
    prob, blocked = _blocked(np.asarray(trav.lookup(X, Y, travel)), cfg.reject_below)
    if (end == X.shape[1] - 1).all():  # no trajectory ends early: score every pose
        mean = prob.mean(axis=1, dtype=np.float64)
        least = prob.min(axis=1)
        lethal = blocked.any(axis=1)
    else:
        scored = np.arange(X.shape[1]) <= end[:, None]
        mean = np.where(scored, prob, 0.0).sum(axis=1, dtype=np.float64) / (end + 1)
        least = np.where(scored, prob, np.inf).min(axis=1)
        lethal = (blocked & scored).any(axis=1)
    return 1.0 - mean, 1.0 - least.astype(np.float64), ~(lethal & (V != 0))


def _blocked(prob: np.ndarray, reject_below: float) -> tuple[np.ndarray, np.ndarray]:
    """P with every value that is not finite as 0, and where a pose is lethal: P below
    ``reject_below`` or not finite (so a faulty value can only reject, never be scored)."""
    finite = np.isfinite(prob)
    if finite.all():
        return prob, prob < reject_below
    return np.where(finite, prob, 0.0), ~finite | (prob < reject_below)


def plan(state: State, goal: Goal, cfg: DWAConfig, trav: CostSource | None = None) -> Plan:
    """One DWA step from ``state`` = (x, y, yaw, v, w) toward ``goal`` = (x, y) over the
    traversability ``trav`` (None: the goal alone), as the module's docstring describes."""
    x, y, yaw, v, w = (float(value) for value in state)
    yaw = float(wrap(yaw))
    window = dynamic_window(v, w, cfg)
    if np.hypot(goal[0] - x, goal[1] - y) <= cfg.goal_tolerance:
        return _brake((x, y, yaw), window, 0.0, cfg, admissible=True, reached=True)
    vs, ws = window_axes(window, cfg)
    X, Y, YAW = _grid_rollout(x, y, yaw, vs, ws, cfg)
    V = np.repeat(vs, len(ws))
    scores = score(X, Y, YAW, V, (x, y, yaw, v, w), goal, cfg, trav)
    best = _cheapest(scores)
    if best is None:
        bearing = np.arctan2(goal[1] - y, goal[0] - x)
        turn = float(np.clip(wrap(bearing - yaw) / cfg.dt, -cfg.w_max, cfg.w_max))
        return _brake((x, y, yaw), window, turn, cfg, admissible=False, reached=False)
    trajectory = _with_start((x, y, yaw), X[best], Y[best], YAW[best])
    terms = {name: float(getattr(scores, name)[best]) for name in TERMS}
    return Plan(float(V[best]), float(ws[best % len(ws)]), float(scores.total[best]),
                trajectory, admissible=True, terms=terms)


def _cheapest(scores: Scores) -> int | None:
    """The admissible sample of least finite total cost; None if there is none (np.argmin
    would pick a NaN, so candidates are those with a finite cost only)."""
    candidates = scores.admissible & np.isfinite(scores.total)
    if not candidates.any():
        return None
    return int(np.argmin(np.where(candidates, scores.total, np.inf)))


def _brake(pose: tuple[float, float, float], window: Window, turn: float, cfg: DWAConfig,
           admissible: bool, reached: bool) -> Plan:
    """Command v as near 0 and w as near ``turn`` as the window allows."""
    v_lo, v_hi, w_lo, w_hi = window
    v, w = float(np.clip(0.0, v_lo, v_hi)), float(np.clip(turn, w_lo, w_hi))
    X, Y, YAW = rollout(*pose, v, w, cfg)
    cost = 0.0 if reached else float("inf")
    return Plan(v, w, cost, _with_start(pose, X[0], Y[0], YAW[0]), admissible, reached)


def _with_start(pose: tuple[float, float, float], x: np.ndarray, y: np.ndarray,
                yaw: np.ndarray) -> np.ndarray:
    """(T + 1, 3): the start pose, then the trajectory's."""
    return np.concatenate([np.array([pose]), np.stack([x, y, yaw], axis=1)])
