"""The perceptive trot: a swing over what lies on the foot's path, footholds off edges, the
map read back from the model, the blind trot untouched by the switch, walks independent of
the batch."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from quadtrav.heightmap import Heightmap
from quadtrav.robot import RobotBatch, RobotConfig, build_model
from quadtrav.robot.controller import TrotController
from quadtrav.robot.perceptive import PerceptiveTrotController, make_controller
from quadtrav.robot.terrain_view import FootholdCost, TerrainView, foothold_cost

from ..conftest import ROOT
from .test_robot import qpos_of, rough_map, run

RES = 0.05


@pytest.fixture(scope="module")
def blind() -> RobotConfig:
    return RobotConfig.from_yaml(ROOT / "conf" / "robot" / "anymal_like.yaml")


@pytest.fixture(scope="module")
def perceptive(blind: RobotConfig) -> RobotConfig:
    return dataclasses.replace(
        blind, perception=dataclasses.replace(blind.perception, controller="perceptive"))


def step_map(edge_x: float = 1.0, rise: float = 0.2) -> Heightmap:
    heights = np.zeros((41, 61))
    heights[:, int(round(edge_x / RES)):] = rise
    return Heightmap(heights, RES)


def controller(cfg: RobotConfig, heightmap: Heightmap, k: int = 1) -> PerceptiveTrotController:
    model = build_model(cfg, heightmap.heights, heightmap.resolution)
    return make_controller(cfg, [model] * k)


def test_the_view_reads_the_models_heights_back(perceptive):
    heightmap = rough_map(3, 2, 0.1, seed=4)
    view = controller(perceptive, heightmap).view
    iy, ix = np.array([[0, 7, 40]]), np.array([[0, 13, 60]])
    got = view.height(ix * RES, iy * RES)
    np.testing.assert_allclose(got, heightmap.heights[iy, ix], atol=1e-6)  # float32 hfield
    between = view.height(np.array([[0.025]]), np.array([[0.0]]))
    np.testing.assert_allclose(between, heightmap.heights[0, :2].mean(), atol=1e-6)


def test_the_swing_apex_clears_a_box_on_the_path(perceptive):
    heights = np.zeros((41, 61))
    heights[:, 20:23] = 0.25  # a 0.15 m deep box across the path, 0.25 m high
    ctl = controller(perceptive, Heightmap(heights, RES))
    rf, p = perceptive.leg.foot_radius, perceptive.perception
    lo = np.zeros((1, 4, 3))
    td = np.zeros((1, 4, 3))
    lo[..., 0], td[..., 0] = 0.85, 1.25  # lift-off before the box, touch-down after it
    lo[..., 1] = td[..., 1] = 1.0
    lo[..., 2] = td[..., 2] = rf
    apex = ctl._apex(lo, td)
    assert np.all(apex >= 0.25 + rf + p.clearance_m - 1e-9)
    blind = TrotController(perceptive, 1)
    blind.ground[:] = rf
    assert np.all(blind._apex(lo, td) < 0.25 + rf)  # the blind swing would strike it


def test_a_foothold_straddling_a_step_edge_moves_off_it(perceptive):
    ctl = controller(perceptive, step_map(edge_x=1.0))
    p = perceptive.perception
    td = np.zeros((1, 4, 3))
    td[..., 0] = np.array([1.0, 1.02, 0.97, 1.03])  # Raibert points on or by the edge
    td[..., 1] = 1.0
    landed = ctl._touchdown(td.copy())

    def from_ramp(x):  # the surface climbs between the last low and first high sample
        return np.maximum(0.95 - x, 0.0) + np.maximum(x - 1.0, 0.0)

    assert np.all(from_ramp(landed[..., 0]) >= 0.02), landed[..., 0]  # off it, not on it
    assert np.all(from_ramp(landed[..., 0]) > from_ramp(td[..., 0]))
    assert np.all(np.abs(landed[..., :2] - td[..., :2]) <= p.foothold_window_m / 2 + 1e-9)
    top = landed[..., 0] > 1.0
    expected = np.where(top, 0.2, 0.0) + perceptive.leg.foot_radius  # at the map's height
    np.testing.assert_allclose(landed[..., 2], expected, atol=1e-6)


def test_on_flat_ground_the_foothold_is_the_raibert_point(perceptive):
    ctl = controller(perceptive, Heightmap(np.zeros((41, 61)), RES))
    td = np.zeros((2, 4, 3))
    td[..., 0], td[..., 1] = 1.3, 0.9
    landed = ctl._touchdown(td.copy())
    np.testing.assert_allclose(landed[..., :2], td[..., :2])


def test_the_cost_marks_the_edge_and_not_the_flat(perceptive):
    p = perceptive.perception
    cost = foothold_cost(step_map().heights, RES, FootholdCost(
        p.edge_step_m, p.edge_radius_m, 0.0, 1.0, 0.0))
    assert cost[:, 19:21].min() == 1.0 and cost[:, :15].max() == 0.0
    assert cost[:, 26:].max() == 0.0


def test_the_switch_leaves_the_blind_trot_as_it_was(blind):
    """The blind trot ignores every perception setting: its walks are bitwise the same."""
    model = build_model(blind, *(lambda h: (h.heights, h.resolution))(rough_map(6, 6, 0.08, 1)))
    other = dataclasses.replace(blind, perception=dataclasses.replace(
        blind.perception, clearance_m=0.5, foothold_cells=9, edge_weight=100.0))
    walks = []
    for cfg in (blind, other):
        batch = RobotBatch(cfg, [model] * 2)
        assert type(batch.controller) is TrotController
        batch.place(np.array([[2.0, 2.0, 0.4], [3.0, 4.0, -1.0]]))
        run(batch, 0.45, 0.2, 150)
        walks.append(qpos_of(batch))
    np.testing.assert_array_equal(walks[0], walks[1])


def test_perceptive_walks_are_deterministic_and_independent_of_the_batch(perceptive):
    heightmap = rough_map(6, 6, 0.08, seed=2)
    model = build_model(perceptive, heightmap.heights, heightmap.resolution)
    other = build_model(perceptive, *(lambda h: (h.heights, h.resolution))(
        rough_map(6, 6, 0.08, seed=3)))
    pose = np.array([3.0, 3.0, 0.4])
    alone = RobotBatch(perceptive, [model])
    assert isinstance(alone.controller, PerceptiveTrotController)
    alone.place(pose[None])
    run(alone, 0.45, 0.2, 200)
    # slot 1 of 3, beside robots on another terrain and at other poses
    batch = RobotBatch(perceptive, [other, model, other])
    batch.place(np.array([[2.0, 2.0, 0.0], pose, [4.0, 4.0, 1.0]]))
    run(batch, np.array([0.3, 0.45, 0.6]), np.array([0.0, 0.2, -0.2]), 200)
    np.testing.assert_array_equal(qpos_of(batch)[1], qpos_of(alone)[0])


def test_a_bad_perception_setting_is_refused_by_name(blind):
    raw = blind.to_dict()
    for key, value, fragment in (("controller", "seeing", "perception.controller"),
                                 ("foothold_cells", 4, "perception.foothold_cells")):
        bad = {**raw, "perception": {**raw["perception"], key: value}}
        with pytest.raises(ValueError, match=fragment):
            RobotConfig.from_dict(bad)


def test_terrains_of_different_shapes_are_refused(perceptive):
    small = build_model(perceptive, np.zeros((21, 21)), RES)
    large = build_model(perceptive, np.zeros((41, 41)), RES)
    with pytest.raises(ValueError, match="one hfield shape"):
        TerrainView([small, large], FootholdCost(0.04, 0.06, 1, 1, 1))


def test_the_snapshot_covers_the_perceptive_memory(perceptive):
    ctl = controller(perceptive, Heightmap(np.zeros((41, 61)), RES), k=5)
    per_robot = {name for name, value in vars(ctl).items()
                 if isinstance(value, np.ndarray) and value.shape[:1] == (5,)}
    assert per_robot == set(ctl.state_fields)


def test_the_body_heads_up_a_step_with_the_feet(perceptive):
    """Swinging feet bound for a step's top raise the support height the body follows."""
    ctl = controller(perceptive, step_map(edge_x=1.0, rise=0.2), k=1)
    rf = perceptive.leg.foot_radius
    ctl.ground[:] = rf
    ctl.swinging[:] = [[True, False, False, True]]
    td = np.zeros((1, 4, 3))
    td[..., 0], td[..., 1] = 1.2, 1.0  # every Raibert point on the step's top
    ctl._touchdown(td)
    np.testing.assert_allclose(ctl._support(), [[0.2 + rf, rf, rf, 0.2 + rf]], atol=1e-6)
    assert TrotController._support(ctl) is ctl.ground  # the blind trot: the last stance


def test_the_friction_cones_are_about_the_maps_normal_under_each_foot(perceptive):
    """On a plane rising 15 degrees along x, every foot's cone normal is the plane's normal
    seen from the robot's heading frame; without foot_normals it is the slope estimate's."""
    rise = np.tan(np.radians(15.0))
    xs = np.arange(61) * RES
    heights = np.tile(rise * xs, (41, 1))
    model = build_model(perceptive, heights, RES)
    batch = RobotBatch(perceptive, [model] * 2)
    batch.place(np.array([[1.5, 1.0, 0.0], [1.5, 1.0, 0.6]]))  # headings 0 and 0.6 rad
    run(batch, 0.0, 0.0, 3)
    ctl = batch.controller
    estimated = np.tile([0.0, 0.0, 1.0], (2, 1))
    got = ctl._cone_normals(np.arange(2), estimated)
    plane = np.array([-rise, 0.0, 1.0]) / np.hypot(rise, 1.0)
    for k, yaw in enumerate(np.arctan2(ctl.rz_t[:, 0, 1], ctl.rz_t[:, 0, 0])):
        c, s = np.cos(yaw), np.sin(yaw)
        in_h = np.array([c * plane[0] + s * plane[1], -s * plane[0] + c * plane[1], plane[2]])
        np.testing.assert_allclose(got[k], np.tile(in_h, (4, 1)), atol=1e-6)  # float32 hfield
    np.testing.assert_allclose(ctl._cone_normals(np.array([1]), estimated[1:]),
                               got[1:], atol=1e-12)  # a subset reads its own rows
    off = dataclasses.replace(perceptive, perception=dataclasses.replace(
        perceptive.perception, foot_normals=False))
    blind_cones = RobotBatch(off, [model] * 2).controller
    assert blind_cones._cone_normals(np.arange(2), estimated) is estimated
