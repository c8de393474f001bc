"""The DWA local planner: its parts, and closed-loop runs on synthetic traversability maps
with the robot a perfect unicycle that holds each planned (v, w) for dt."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest
from omegaconf import OmegaConf

from quadtrav.config import load_params, section
from quadtrav.errors import QuadtravError
from quadtrav.maps.format import TraversabilityMap, headings_of
from quadtrav.navigate.closed_loop import Guide
from quadtrav.navigate.dwa import (
    Plan,
    Scores,
    _cheapest,
    dynamic_window,
    plan,
    rollout,
    score,
    velocity_samples,
)
from quadtrav.navigate.dwa_config import DWAConfig, check, dwa_config
from tests.conftest import ROOT

CELLS, RESOLUTION, HEADINGS = 41, 0.25, 32  # 10 x 10 m


def load_bench():
    """benchmarks/bench_dwa.py as a module (the plain loop reference lives there)."""
    spec = importlib.util.spec_from_file_location("bench_dwa", ROOT / "benchmarks/bench_dwa.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def cfg() -> DWAConfig:
    conf = OmegaConf.create({"dwa": OmegaConf.load(ROOT / "conf/dwa/default.yaml")})
    return dwa_config(conf, "conf/dwa/default.yaml")


def grid_map(blocked: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> TraversabilityMap:
    """P = 1 everywhere but where ``blocked(x, y)`` (metres), P = 0 there, every heading."""
    coords = RESOLUTION * np.arange(CELLS)
    gx, gy = np.meshgrid(coords, coords)
    free = np.where(blocked(gx, gy), 0.0, 1.0)
    return TraversabilityMap.grid(np.broadcast_to(free, (HEADINGS, CELLS, CELLS)), coords, coords,
                             headings_of(HEADINGS), "synthetic")


FLAT = grid_map(lambda x, y: np.zeros_like(x, bool))


@dataclass
class Run:
    states: list[tuple[float, float, float, float, float]]
    """The state before each plan (and the last one after)."""
    plans: list[Plan]

    @property
    def final(self) -> tuple[float, float, float, float, float]:
        return self.states[-1]


def drive(start: tuple[float, float, float], goal: tuple[float, float], cfg: DWAConfig,
          trav: TraversabilityMap | None, seconds: float) -> Run:
    """Plan, hold the command for dt as a perfect unicycle (exact arc), repeat; stop once
    the planner reports the goal reached and the robot stands still."""
    state = (*start, 0.0, 0.0)
    run = Run([state], [])
    for _ in range(int(round(seconds / cfg.dt))):
        step = plan(state, goal, cfg, trav)
        run.plans.append(step)
        x, y, yaw = (float(value[0, 0]) for value in rollout(*state[:3], step.v, step.w, cfg))
        state = (x, y, yaw, step.v, step.w)
        run.states.append(state)
        if step.reached and step.v == 0.0 and step.w == 0.0:
            break
    return run


def distance(state, goal) -> float:
    return math.hypot(goal[0] - state[0], goal[1] - state[1])


def assert_within_limits(run: Run, cfg: DWAConfig) -> None:
    """Every command within the velocity limits and one dt's acceleration of the last."""
    slack = 1e-9
    for before, step in zip(run.states, run.plans, strict=False):
        assert cfg.v_min - slack <= step.v <= cfg.v_max + slack
        assert abs(step.w) <= cfg.w_max + slack
        assert abs(step.v - before[3]) <= cfg.a_max * cfg.dt + slack
        assert abs(step.w - before[4]) <= cfg.alpha_max * cfg.dt + slack


def assert_never_lethal(run: Run, trav: TraversabilityMap, cfg: DWAConfig) -> None:
    """No visited pose (these maps' P does not depend on heading) below reject_below."""
    x, y, yaw = (np.array([s[i] for s in run.states]) for i in range(3))
    assert trav.lookup(x, y, yaw).min() >= cfg.reject_below


# ---- the parts ----

def test_default_config_is_valid_and_sized(cfg: DWAConfig):
    assert cfg.samples >= 400 and cfg.steps == 30 and cfg.v_max == 0.45
    assert cfg.goal_tolerance == 0.5
    assert dwa_config(load_params(ROOT / "params.yaml")) == cfg  # composed into params.yaml


@pytest.mark.parametrize(("key", "value", "problem"), [
    ("v_max", 0.0, "must be positive"),
    ("v_min", 0.1, "robot must be able to stop"),
    ("horizon_s", 0.25, "whole number"),
    ("v_samples", 1, "at least 2"),
    ("speed_gain", -1.0, "must not be negative"),
    ("risk_gain", -0.5, "must not be negative"),
    ("reject_below", 1.5, "probability"),
])
def test_out_of_range_values_are_named(cfg: DWAConfig, key, value, problem):
    with pytest.raises(QuadtravError, match=rf"dwa\.{key}: .*{problem}"):
        check(dataclasses.replace(cfg, **{key: value}))


def test_every_key_is_required():
    values = OmegaConf.load(ROOT / "conf/dwa/default.yaml")
    del values["reject_below"]
    with pytest.raises(QuadtravError, match=r"dwa.*reject_below"):
        section(OmegaConf.create({"dwa": values}), "dwa", DWAConfig)


def test_dynamic_window_intersects_limits_and_reach(cfg: DWAConfig):
    dv, dw = cfg.a_max * cfg.dt, cfg.alpha_max * cfg.dt
    assert dynamic_window(0.0, 0.0, cfg) == (0.0, dv, -dw, dw)
    v_lo, v_hi, w_lo, w_hi = dynamic_window(cfg.v_max, cfg.w_max, cfg)
    assert (v_lo, v_hi) == pytest.approx((cfg.v_max - dv, cfg.v_max))
    assert (w_lo, w_hi) == pytest.approx((cfg.w_max - dw, cfg.w_max))



def test_samples_cover_the_window_and_hold_zero(cfg: DWAConfig):
    window = dynamic_window(0.02, 0.05, cfg)
    V, W = velocity_samples(window, cfg)
    assert len(V) == cfg.samples
    assert V.min() == window[0] and V.max() == window[1]
    assert W.min() == window[2] and W.max() == window[3]
    assert (V == 0).any() and (W == 0).any()


def test_rollout_is_the_exact_arc(cfg: DWAConfig):
    v = np.array([0.4, 0.4, 0.0, -0.1])
    w = np.array([0.0, 0.5, 0.8, -0.3])
    X, Y, YAW = rollout(1.0, 2.0, 0.3, v, w, cfg)
    assert X.shape == (4, cfg.steps)
    t = cfg.horizon_s
    assert (X[0, -1], Y[0, -1]) == pytest.approx((1 + 0.4 * t * math.cos(0.3),
                                                 2 + 0.4 * t * math.sin(0.3)))
    r = 0.4 / 0.5  # circle of radius v / w
    assert X[1, -1] == pytest.approx(1 + r * (math.sin(0.3 + 0.5 * t) - math.sin(0.3)))
    assert Y[1, -1] == pytest.approx(2 - r * (math.cos(0.3 + 0.5 * t) - math.cos(0.3)))
    assert np.allclose(X[2], 1.0) and np.allclose(Y[2], 2.0)  # turning on the spot
    assert YAW[:, -1] == pytest.approx(0.3 + w * t)
    bench = load_bench()  # the step-by-step reference agrees at every pose
    steps = np.array(bench.predict_trajectory(1.0, 2.0, 0.3, 0.4, 0.5, cfg))
    assert np.allclose(steps, np.stack([X[1], Y[1], YAW[1]], axis=1), atol=1e-12)


def test_map_lookup_equals_the_plain_gather():
    """TraversabilityMap.lookup (flat takes) against the plain fancy-indexing reference."""
    gather_lookup = load_bench().GatherLookup
    rng = np.random.default_rng(3)
    for headings, nx, ny in ((32, 41, 41), (12, 9, 5)):
        coords_x, coords_y = 0.3 + 0.2 * np.arange(nx), -1.0 + 0.25 * np.arange(ny)
        trav_map = TraversabilityMap.grid(rng.random((headings, ny, nx)), coords_x, coords_y,
                                     headings_of(headings))
        x = rng.uniform(coords_x[0] - 1, coords_x[-1] + 1, 5000)
        y = rng.uniform(coords_y[0] - 1, coords_y[-1] + 1, 5000)
        yaw = rng.uniform(-20, 20, 5000)
        x[:4], y[:4] = coords_x[[0, -1, 0, -1]], coords_y[[0, 0, -1, -1]]  # the corners
        yaw[4:8] = [np.nan, np.inf, 1e9, -2 * np.pi]
        x[8] = np.nan
        reference = gather_lookup(trav_map)
        assert np.allclose(trav_map.lookup(x, y, yaw), reference.lookup(x, y, yaw), atol=1e-6)
        shaped = trav_map.lookup(x.reshape(50, 100), y.reshape(50, 100), 0.0)
        assert shaped.shape == (50, 100) and shaped.dtype == np.float32
        trav_map.prob = 1.0 - trav_map.prob  # a new array: the lookup follows it
        assert np.allclose(trav_map.lookup(x, y, yaw), reference.lookup(x, y, yaw), atol=1e-6)


def test_vectorised_plan_chooses_what_the_plain_loop_does(cfg: DWAConfig):
    bench = load_bench()
    trav_map = bench.synthetic_map(seed=1)
    scenes = [((5.0, 5.0, 0.4, 0.3, 0.1), (9.0, 8.0)), ((2.0, 7.0, -2.0, 0.0, 0.0), (8.0, 2.0)),
              ((6.0, 3.0, 2.5, 0.45, -0.5), (5.5, 3.8))]  # the last ends early at the goal
    risky = dataclasses.replace(cfg, risk_gain=3.0, traversability_gain=0.0, v_min=-0.1)
    plain = dataclasses.replace(cfg, risk_gain=0.0)  # the paper's cost
    for scene_cfg in (cfg, risky, plain):
        for state, goal in scenes:
            for trav in (None, trav_map):
                chosen = plan(state, goal, scene_cfg, trav)
                reference = bench.plan_loop(state, goal, scene_cfg, trav)
                assert reference is not None and chosen.admissible
                assert (chosen.v, chosen.w) == reference[:2]
                assert chosen.cost == pytest.approx(reference[2], abs=1e-9)
                if trav is not None:  # the plain gather lookup: the same choice
                    gathered = plan(state, goal, scene_cfg, bench.GatherLookup(trav))
                    assert gathered.cost == pytest.approx(chosen.cost, abs=1e-6)


def test_no_admissible_sample_brakes_and_turns_toward_the_goal(cfg: DWAConfig):
    wall = grid_map(lambda x, y: (x > 4.4) & (x < 5.6))
    state = (4.15, 5.0, 0.0, 0.45, 0.0)  # moving fast, the wall just ahead
    step = plan(state, (8.0, 7.0), cfg, wall)
    assert not step.admissible and step.cost == math.inf
    assert step.v == pytest.approx(0.45 - cfg.a_max * cfg.dt)  # braking as hard as it can
    assert step.w == pytest.approx(cfg.alpha_max * cfg.dt)  # goal on the left


def test_at_the_goal_it_brakes_to_a_stop(cfg: DWAConfig):
    step = plan((5.0, 5.0, 0.0, 0.3, 0.05), (5.2, 5.1), cfg, FLAT)
    assert step.reached and step.v == pytest.approx(0.25) and step.w == 0.0
    still = plan((5.0, 5.0, 0.0, 0.0, 0.0), (5.2, 5.1), cfg, FLAT)
    assert (still.v, still.w, still.reached) == (0.0, 0.0, True)


# ---- a faulty traversability: blocked, never chosen ----

def with_nan_cell(x: float, y: float) -> TraversabilityMap:
    """FLAT but P = NaN at the cell at (x, y), every heading: assigned after the map is made,
    as a caller may (a map file or a new map with NaN is refused)."""
    trav = grid_map(lambda gx, gy: np.zeros_like(gx, bool))
    prob = trav.prob.copy()
    prob[:, round(y / RESOLUTION), round(x / RESOLUTION)] = np.nan
    trav.prob = prob
    return trav


def test_trajectories_through_a_nan_cell_are_rejected(cfg: DWAConfig):
    trav = with_nan_cell(6.0, 5.0)  # 1 m straight ahead
    state, goal = (5.0, 5.0, 0.0, 0.3, 0.0), (8.0, 5.0)
    V, W = velocity_samples(dynamic_window(0.3, 0.0, cfg), cfg)
    X, Y, YAW = rollout(5.0, 5.0, 0.0, V, W, cfg)
    through = ~np.isfinite(trav.lookup(X, Y, YAW)).all(axis=1)  # NaN interpolated around it
    assert through.any() and not through.all() and (V > 0).all()
    scores = score(X, Y, YAW, V, state, goal, cfg, trav)
    np.testing.assert_array_equal(scores.admissible, ~through)
    assert np.isfinite(scores.total).all()
    step = plan(state, goal, cfg, trav)  # it was straight ahead, at cost NaN
    assert step.admissible and math.isfinite(step.cost) and step.w != 0.0
    assert all(math.isfinite(value) for value in step.terms.values())
    assert np.isfinite(trav.lookup(*step.trajectory.T)).all()


@dataclass
class Constant:
    """A caller's cost source: the same value at every pose."""

    value: float

    def lookup(self, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        return np.full(np.shape(x), self.value)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_a_source_never_finite_leaves_only_turning_on_the_spot(cfg: DWAConfig, value):
    step = plan((5.0, 5.0, 0.0, 0.0, 0.0), (8.0, 6.0), cfg, Constant(value))
    assert step.admissible and step.v == 0.0 and step.w > 0.0  # toward the goal's side
    assert math.isfinite(step.cost) and step.terms["traversability"] == 1.0  # as P = 0


def test_a_nan_total_is_never_the_cheapest():
    nan = math.nan
    scores = Scores(*(np.zeros(4),) * 5, admissible=np.array([True, True, False, True]),
                    total=np.array([nan, 2.0, 1.0, 3.0]))
    assert _cheapest(scores) == 1
    scores.total[1:] = nan
    assert _cheapest(scores) is None  # nothing to choose: the planner brakes


def test_the_global_guide_blocks_cells_not_finite():
    coords = 0.25 * np.arange(33)
    trav = TraversabilityMap.grid(np.ones((4, 33, 33)), coords, coords, headings_of(4))
    prob = trav.prob.copy()
    prob[:, :24, 16] = np.nan  # a band across x = 4, open above y = 6
    prob[0, 30, 5] = np.inf  # one faulty cell elsewhere (a negative step cost, unblocked)
    trav.prob = prob
    guide = Guide(trav, (7.0, 2.0), 0.5, 1.5)
    assert np.isfinite(guide.cost).sum() == 33 * 33 - 24 - 1
    x, y = guide.waypoint(1.0, 2.0)
    assert np.hypot(x - 1.0, y - 2.0) == pytest.approx(1.5, abs=0.3)
    assert y > 2.5  # toward the band's open end, not through it at the goal


# ---- closed loop ----

def test_reaches_a_goal_on_flat_ground(cfg: DWAConfig):
    goal = (8.5, 7.0)
    run = drive((1.0, 1.5, 0.0), goal, cfg, FLAT, seconds=40.0)
    assert distance(run.final, goal) <= cfg.goal_tolerance
    assert run.plans[-1].reached and run.final[3:] == (0.0, 0.0)
    assert len(run.plans) * cfg.dt < 1.5 * distance(run.states[0], goal) / cfg.v_max + 5
    assert_within_limits(run, cfg)
    assert max(s[3] for s in run.states) == pytest.approx(cfg.v_max)


OBSTACLES = {  # each across the straight line from (1.5, 5) to (8.5, 5), P = 0 inside
    "wall": (lambda x, y: (np.abs(x - 5.0) < 0.3) & (y > 3.0),  # its end 2 m off the line
             lambda ys: ys.min() < 3.0),
    "gap": (lambda x, y: (np.abs(x - 5.0) < 0.3) & (np.abs(y - 6.0) > 0.6),  # 1.2 m wide
            lambda ys: ys.max() > 5.4),
    "pit": (lambda x, y: np.hypot(x - 5.0, y - 5.2) < 1.2,  # 2.4 m across
            lambda ys: ys.min() < 4.0),
}


@pytest.mark.parametrize("name", sorted(OBSTACLES))
def test_goes_around_an_obstacle(cfg: DWAConfig, name: str):
    blocked, went_around = OBSTACLES[name]
    trav = grid_map(blocked)
    goal = (8.5, 5.0)
    run = drive((1.5, 5.0, 0.0), goal, cfg, trav, seconds=40.0)
    assert distance(run.final, goal) <= cfg.goal_tolerance, run.final
    assert went_around(np.array([s[1] for s in run.states]))
    assert_never_lethal(run, trav, cfg)
    assert_within_limits(run, cfg)
    assert all(step.admissible for step in run.plans)


def test_stops_rather_than_enter_a_lethal_region(cfg: DWAConfig):
    wall = grid_map(lambda x, y: np.abs(x - 5.0) < 0.3)  # across the whole map
    goal = (8.5, 5.0)
    run = drive((1.5, 5.0, 0.0), goal, cfg, wall, seconds=30.0)
    assert_never_lethal(run, wall, cfg)
    assert_within_limits(run, cfg)
    assert max(s[0] for s in run.states) < 4.7
    assert distance(run.final, goal) > 3.0
    assert run.final[3] == 0.0  # it has come to a halt (at the map's edge, along the wall)


def test_turns_toward_a_goal_behind_it(cfg: DWAConfig):
    goal = (2.0, 5.6)  # behind, a little to the left: turn counter-clockwise
    run = drive((6.0, 5.0, 0.0), goal, cfg, FLAT, seconds=30.0)
    assert all(step.w > 0 for step in run.plans[:10])
    assert distance(run.final, goal) <= cfg.goal_tolerance
    assert_within_limits(run, cfg)


def test_limits_hold_with_reversing_allowed(cfg: DWAConfig):
    reversing = dataclasses.replace(cfg, v_min=-0.1)
    pit = grid_map(lambda x, y: np.hypot(x - 4.0, y - 4.0) < 1.0)
    run = drive((5.0, 5.0, 0.8), (2.0, 2.5), reversing, pit, seconds=30.0)
    assert_within_limits(run, reversing)
    assert_never_lethal(run, pit, reversing)


# ---- the velocity limits always hold ----

def test_window_from_a_velocity_outside_the_limits_stays_inside_them(cfg: DWAConfig):
    # a measured trot velocity can be far outside the limits: v below v_min, w beyond w_max
    v_lo, v_hi, w_lo, w_hi = dynamic_window(-0.4, 3.0, cfg)
    assert v_lo == v_hi == cfg.v_min
    assert w_lo == w_hi == cfg.w_max
    v_lo, v_hi, _, _ = dynamic_window(1.5, 0.0, cfg)
    assert v_lo == v_hi == cfg.v_max


def test_planned_speed_is_never_below_v_min(cfg: DWAConfig):
    rng = np.random.default_rng(3)
    wall = grid_map(lambda x, y: (x > 4.4) & (x < 5.6))
    for _ in range(60):
        state = (float(rng.uniform(1, 9)), float(rng.uniform(1, 9)),
                 float(rng.uniform(-np.pi, np.pi)), float(rng.uniform(-1.0, 1.0)),
                 float(rng.uniform(-3.0, 3.0)))
        for trav in (None, wall):
            step = plan(state, (8.0, 7.0), cfg, trav)
            assert cfg.v_min <= step.v <= cfg.v_max
            assert -cfg.w_max <= step.w <= cfg.w_max


def test_risk_term_avoids_one_bad_cell_the_mean_averages_away(cfg: DWAConfig):
    # one narrow low-P strip straight ahead: its mean over a 30-pose arc is small, its
    # minimum is not; above reject_below, so only the costs decide
    strip = grid_map(lambda x, y: (x > 5.9) & (x < 6.1) & (np.abs(y - 5.0) < 0.6))
    prob = strip.prob.copy()
    prob[prob == 0.0] = 0.55
    trav = TraversabilityMap.grid(prob, strip.x, strip.y, strip.yaw, "synthetic")
    state = (5.0, 5.0, 0.0, 0.3, 0.0)
    plain = plan(state, (9.5, 5.0), dataclasses.replace(cfg, risk_gain=0.0), trav)
    risky = plan(state, (9.5, 5.0), dataclasses.replace(cfg, risk_gain=3.0), trav)
    # the plain cost drives on over the strip (its mean barely counts it); with the risk
    # term the planner keeps its worst pose off it (here by slowing short of it)
    assert plain.terms["risk"] > 0.3 and plain.terms["traversability"] < 0.1
    assert risky.terms["risk"] < plain.terms["risk"]
