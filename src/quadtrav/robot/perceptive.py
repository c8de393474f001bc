"""The perceptive trot: the blind trot of :mod:`quadtrav.robot.controller` (same gait clock,
convex MPC stance and constant commanded velocity) with a swing that reads the heightmap the
robot walks on (:class:`~quadtrav.robot.terrain_view.TerrainView`).

- **Footholds off the edges.** Around each swing foot's Raibert point, a square window of
  ``perception.foothold_cells`` x ``foothold_cells`` candidates ``foothold_window_m`` wide is
  scored by the map's foothold cost (slope, a discontinuity within the edge radius,
  roughness) plus ``distance_weight`` per metre from the Raibert point; the foot goes to the
  cheapest (the Raibert point itself on a tie).
- **Touch-down where the ground is.** The foot lands at the map's height at its foothold
  (the blind trot lands at the height it last stood on and searches downwards from there).
- **Swing over what is there.** The apex clears the highest terrain on the straight
  segment from lift-off to touch-down (``swing_samples`` points) by ``clearance_m``, and is
  never lower than the blind trot's.
- **Contacts where they are.** With ``perception.foot_normals``, each foot's friction cone
  in the stance QP is built about the map's surface normal under that foot (where it
  stands, or where a swinging foot will land), not about the one normal of the slope
  estimate from the stance feet.
- **A body that follows the footholds.** The body height, the ground roll and pitch it
  adopts and the MPC's landing feet follow each swinging foot's planned foothold height,
  not the height that foot last stood on, so the body rises onto a step as the feet head
  for it.

Everything is vectorised over the batch and reads only the robot's own row of the map, so a
perceptive walk, like a blind one, is the same whatever the batch.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from .config import RobotConfig
from .controller import STATE_FIELDS, TrotController
from .terrain_view import FootholdCost, TerrainView


class PerceptiveTrotController(TrotController):
    """:class:`TrotController` whose swing reads the terrain (see the module docstring)."""

    state_fields = (*STATE_FIELDS, "landing", "landing_xy")

    def __init__(self, cfg: RobotConfig, n: int, models: Sequence[mujoco.MjModel]):
        super().__init__(cfg, n)
        self.landing = np.zeros((n, 4))  # where each swing foot will land: its map height
        self.landing_xy = np.zeros((n, 4, 2))  # and its world x, y
        p = cfg.perception
        self.view = TerrainView(models, FootholdCost(p.edge_step_m, p.edge_radius_m,
                                                     p.slope_weight, p.edge_weight,
                                                     p.rough_weight), p.noise_m)
        half = 0.5 * p.foothold_window_m
        axis = np.linspace(-half, half, p.foothold_cells) if p.foothold_cells > 1 \
            else np.zeros(1)
        dx, dy = np.meshgrid(axis, axis)
        self.candidates = np.stack([dx.ravel(), dy.ravel()], axis=-1)  # (C, 2), middle = 0
        self.candidate_cost = p.distance_weight * np.hypot(dx.ravel(), dy.ravel())
        self.along = np.linspace(0.0, 1.0, p.swing_samples)

    def _touchdown(self, td: np.ndarray) -> np.ndarray:
        """The cheapest foothold of the window around each Raibert point, at the map's
        height (foot centre = surface + foot radius)."""
        xy = td[..., None, :2] + self.candidates  # (K, 4, C, 2)
        cost = self.view.foothold_cost(xy[..., 0], xy[..., 1]) + self.candidate_cost
        best = np.argmin(cost, axis=-1)  # on equal map cost the distance term favours the middle
        chosen = np.take_along_axis(xy, best[..., None, None], axis=-2)[..., 0, :]
        td[..., :2] = chosen
        td[..., 2] = self.view.height(chosen[..., 0], chosen[..., 1]) + self.cfg.leg.foot_radius
        self.landing = np.where(self.swinging, td[..., 2], self.landing)
        self.landing_xy = np.where(self.swinging[..., None], chosen, self.landing_xy)
        return td

    def reset(self, state, mask=None, phase=None) -> None:
        super().reset(state, mask, phase)
        m = np.ones(self.n, bool) if mask is None else np.asarray(mask, bool)
        self.landing[m] = self.ground[m]
        self.landing_xy[m] = self.p_swing_end[m][..., :2]

    def _cone_normals(self, r: np.ndarray, estimated: np.ndarray) -> np.ndarray:
        """Each foot's map normal (k, 4, 3) in H: under the foot where it stands, under its
        planned foothold while it swings (the blind estimate without ``foot_normals``)."""
        if not self.cfg.perception.foot_normals:
            return estimated
        # every robot's lookup (each row reads its own map), then the rows of ``r``
        xy = np.where(self.swinging[..., None], self.landing_xy, self.feet_w[..., :2])
        world = self.view.normal(xy[..., 0], xy[..., 1])[r]
        return np.einsum("kij,klj->kli", self.rz_t[r], world)

    def _support(self) -> np.ndarray:
        """A swinging foot counts at the height of the foothold it will land on, so the body
        rises (and pitches) as the feet head up a step, before the body reaches it."""
        return np.where(self.swinging, self.landing, self.ground)

    def _apex(self, lo: np.ndarray, td: np.ndarray) -> np.ndarray:
        """The blind apex, raised to ``clearance_m`` over the highest terrain on the
        lift-off to touch-down segment."""
        blind = super()._apex(lo, td)
        t = self.along  # (S,)
        x = lo[..., None, 0] + (td[..., None, 0] - lo[..., None, 0]) * t
        y = lo[..., None, 1] + (td[..., None, 1] - lo[..., None, 1]) * t
        highest = self.view.height(x, y).max(axis=-1)
        over = highest + self.cfg.leg.foot_radius + self.cfg.perception.clearance_m
        return np.maximum(blind, over + self.cfg.gait.stumble_height * self.stumbled)


def make_controller(cfg: RobotConfig, models: Sequence[mujoco.MjModel]) -> TrotController:
    """The controller ``cfg.perception.controller`` names, for one robot per model."""
    if cfg.perception.controller == "perceptive":
        return PerceptiveTrotController(cfg, len(models), models)
    return TrotController(cfg, len(models))
