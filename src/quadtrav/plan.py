"""One route on any heightmap, planned and walked: ``quadtrav plan``.

The same closed loop as the ``navigate`` stage's episodes (:mod:`quadtrav.navigate.
closed_loop`): the DWA planner at the ``dwa`` section's settings, with ``reject_below`` and
``risk_gain`` as the ``navigate`` stage chose them on val (``reports/navigation.json``'s
``planner``, when there is one), guided by a global path on the map, and the MuJoCo robot
walking what it commands until it reaches the goal, falls, leaves the map, is stuck or
times out (the ``navigate`` section's limits).

The cost source is a trained CNN (a checkpoint), the geometric baseline (``geometric``, the
``evaluate`` stage's fit) or the goal alone (``none``). A map source's traversability map is
computed here on the heightmap at the ``evaluate.maps`` headings and stride, and calibrated
with the ``calibrate`` stage's map for that classifier when there is one (as the stage's
maps are), else used raw (said in the result).

Start and goal must lie on the heightmap, inside its edge margin, on cells the robot can
stand on by the geometry (:func:`quadtrav.navigate.episodes.occupancy`); otherwise one
error line. The result is ``<out>/<stem>.json`` (outcome, time, path length, the straight
and geodesic distances, the source and the planner's settings, the trajectory),
``<out>/<stem>.png`` (the route over the map, the ``navigate`` stage's figure) and, on
request, ``<out>/<stem>.gif`` (the walk, frame by frame).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from quadtrav.atomic import write_bytes, write_json
from quadtrav.config import load_params, section
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.calibration import CALIBRATION_FILE, load_calibrations
from quadtrav.heightmap import Heightmap
from quadtrav.navigate.closed_loop import Limits, navigate_terrain
from quadtrav.navigate.config import NONE, navigate_config
from quadtrav.navigate.dwa_config import dwa_config
from quadtrav.navigate.episodes import Episode, occupancy
from quadtrav.navigate.stage import LOOKAHEAD_M, SUMMARY_FILE, calibrated, figure
from quadtrav.rollouts.config import RolloutsConfig

GEOMETRIC_FILE = Path("data/evaluation/geometric.json")
GIF_FRAMES = 60
RAW = "raw (no calibration for this classifier)"
"""The result's ``calibration`` where the calibrate stage has no map for the classifier."""
"""Frames of the ``--gif`` animation (the trajectory's planning periods, evenly picked)."""


def parse_point(text: str, option: str, with_yaw: bool = False) -> tuple[float, ...]:
    """``X,Y`` (or ``X,Y,YAW_DEG`` where ``with_yaw``) in metres as floats; one error else."""
    parts = text.split(",")
    allowed = (2, 3) if with_yaw else (2,)
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) not in allowed or not all(math.isfinite(v) for v in values):
        form = "X,Y or X,Y,YAW_DEG" if with_yaw else "X,Y"
        raise QuadtravError(option, f"{text!r} is not {form} (metres)")
    return values


def check_point(point: tuple[float, float], option: str, heightmap: Heightmap, grid: Any,
                margin_m: float) -> None:
    """Refuse a start or goal off the map, within its edge margin, or on ground the robot
    cannot stand on."""
    x, y = point
    width, depth = heightmap.extent
    if not (margin_m <= x <= width - margin_m and margin_m <= y <= depth - margin_m):
        raise QuadtravError(option, f"({x:g}, {y:g}) is off the map or within "
                                    f"{margin_m:g} m of its edge (the map spans 0..{width:g} "
                                    f"x 0..{depth:g} m)")
    if not grid.free[grid.cell_of(x, y)]:
        raise QuadtravError(option, f"({x:g}, {y:g}) lies on an obstacle or a slope the robot "
                                    "cannot stand on (navigate.episodes' max_slope_deg and "
                                    "max_step_m)")


def tuned_planner(dwa: Any, report: Path) -> tuple[Any, str]:
    """The DWA settings with the ``navigate`` stage's chosen ``reject_below`` and
    ``risk_gain`` when its report holds them, and where they came from."""
    try:
        chosen = json.loads(report.read_text())["planner"]
        return (replace(dwa, reject_below=float(chosen["reject_below"]),
                        risk_gain=float(chosen["risk_gain"])), str(report))
    except (OSError, ValueError, KeyError, TypeError):
        return dwa, "params (no navigate report)"


def cost_source(source: str, heightmap: Heightmap, cfg: Any, params: Path,
                calibration_file: Path) -> tuple[Any, str, str]:
    """(the planner's cost source, its name, how its P is calibrated) for ``source``: a
    checkpoint path, ``geometric`` or ``none``."""
    if source == NONE:
        return None, NONE, "none (the goal alone)"
    from quadtrav.dataset.config import DatasetConfig
    from quadtrav.evaluate.classifiers import load_classifier
    from quadtrav.evaluate.config import evaluate_config
    from quadtrav.evaluate.stage import GEOMETRIC
    from quadtrav.maps.compute import traversability_map

    patch = section(cfg, "dataset", DatasetConfig, params).patch
    maps = evaluate_config(cfg, params).maps
    if source == GEOMETRIC:
        if not GEOMETRIC_FILE.is_file():
            raise QuadtravError(GEOMETRIC_FILE, "missing (run `dvc repro evaluate`)")
        classifier = load_classifier(GEOMETRIC, GEOMETRIC_FILE, patch)
    else:
        path = Path(source)
        from quadtrav.evaluate.classifiers import CNNClassifier, check_geometry

        classifier = CNNClassifier.from_checkpoint(path)
        check_geometry(classifier, patch, path, f"{params}: dataset.patch")
    try:
        tmap = traversability_map(heightmap, classifier, patch, maps.headings, maps.stride)
    except ValueError as exc:
        raise QuadtravError(heightmap.meta.get("name", "heightmap"), str(exc)) from exc
    name = classifier.name
    calibrations = load_calibrations(calibration_file) if calibration_file.is_file() else {}
    if name in calibrations:
        return calibrated(tmap, calibrations[name]), name, f"{calibration_file} ({name})"
    return tmap, name, RAW


def plan_route(heightmap_file: Path, start: tuple[float, ...], goal: tuple[float, float],
               source: str, out_dir: Path, params: Path = Path("params.yaml"),
               gif: bool = False, calibration_file: Path = CALIBRATION_FILE,
               navigation_report: Path = SUMMARY_FILE) -> dict[str, Any]:
    """Plan and walk one route; write its JSON, figure (and GIF); return the result."""
    from quadtrav.figures import save_png
    from quadtrav.rollouts.stage import robot_config

    heightmap = Heightmap.load(heightmap_file)
    cfg = load_params(params)
    nav = navigate_config(cfg, params)
    dwa, settings_from = tuned_planner(dwa_config(cfg, params), navigation_report)
    robot = robot_config(cfg, params)
    end = section(cfg, "rollouts", RolloutsConfig, params).end
    grid = occupancy(heightmap, nav.episodes)
    margin = max(nav.episodes.edge_margin_m, end.edge_margin_m)
    check_point(start[:2], "--start", heightmap, grid, margin)
    check_point(goal, "--goal", heightmap, grid, margin)
    straight = float(np.hypot(goal[0] - start[0], goal[1] - start[1]))
    if straight <= dwa.goal_tolerance:
        raise QuadtravError("--goal", f"is within the goal tolerance ({dwa.goal_tolerance:g} m) "
                                      "of the start")
    yaw = (math.radians(start[2]) if len(start) == 3
           else math.atan2(goal[1] - start[1], goal[0] - start[0]))
    geodesic = float(grid.geodesic(start[:2], np.array([goal]))[0])
    episode = Episode((start[0], start[1], yaw), goal, straight, max(geodesic, straight),
                      grid.crosses(start[:2], goal))
    trav, name, calibration = cost_source(source, heightmap, cfg, params, calibration_file)
    limits = Limits(nav.timeout_s, nav.stuck_window_s, nav.stuck_progress_m)
    (walked,) = navigate_terrain(heightmap, robot, dwa, limits, [episode], [trav],
                                 RolloutsConfig(end=end), LOOKAHEAD_M, grid=grid)
    stem = Path(heightmap_file).stem
    result = {
        "heightmap": str(heightmap_file), "source": name, "calibration": calibration,
        "planner": {"reject_below": dwa.reject_below, "risk_gain": dwa.risk_gain,
                    "from": settings_from},
        **episode.to_dict(), "outcome": walked.outcome, "reached": walked.success,
        "time_s": round(walked.time_s, 3), "path_m": round(walked.path_m, 4),
        "final_distance_m": round(walked.final_distance_m, 4),
        "trajectory": walked.trajectory.round(3).tolist(),
    }
    if not math.isfinite(geodesic):
        result["geodesic_m"] = None  # no free path by the geometry
    write_json(out_dir / f"{stem}.json", result)
    record = {**result, "source": name}
    grids = {name: trav.to_grid()} if trav is not None else {}
    maps = {s: g.prob.mean(axis=0) for s, g in grids.items()}
    extents = {s: (float(g.x[0]), float(g.x[-1]), float(g.y[0]), float(g.y[-1]))
               for s, g in grids.items()}
    titles = {name: "calibrated P" if calibration != RAW else "P, uncalibrated"}
    save_png(figure(heightmap, [record], [name], maps, extents, titles), out_dir / f"{stem}.png")
    if gif:
        write_bytes(out_dir / f"{stem}.gif", animation(heightmap, walked.trajectory, goal))
    return result


def animation(heightmap: Heightmap, trajectory: np.ndarray, goal: tuple[float, float]) -> bytes:
    """A GIF of the walk over the heightmap: the path so far and the robot, frame by frame."""
    import io

    from PIL import Image

    from quadtrav.figures import plt

    width, depth = heightmap.extent
    picks = np.unique(np.linspace(1, len(trajectory), min(GIF_FRAMES, len(trajectory)))
                      .round().astype(int))
    frames = []
    fig, ax = plt.subplots(figsize=(4.0, 4.0 * depth / max(width, 1e-9) + 0.4),
                           layout="constrained")
    ax.imshow(heightmap.heights, origin="lower", extent=(0, width, 0, depth), cmap="terrain")
    ax.plot(*goal, "*", color="yellow", mec="black", ms=12)
    (line,) = ax.plot([], [], color="black", lw=1.2)
    (robot,) = ax.plot([], [], "o", color="white", mec="black", ms=7)
    ax.set(xlim=(0, width), ylim=(0, depth), xlabel="x (m)", ylabel="y (m)")
    for n in picks:
        line.set_data(trajectory[:n, 0], trajectory[:n, 1])
        robot.set_data([trajectory[n - 1, 0]], [trajectory[n - 1, 1]])
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=80)
        frames.append(Image.open(io.BytesIO(buffer.getvalue())).convert("P"))
    plt.close(fig)
    out = io.BytesIO()
    frames[0].save(out, format="GIF", save_all=True, append_images=frames[1:], duration=100,
                   loop=0)
    return out.getvalue()
