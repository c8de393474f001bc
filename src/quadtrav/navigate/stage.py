"""The ``navigate`` stage: closed-loop navigation on the test terrains, per cost source.

    python -m quadtrav.navigate [--params params.yaml] [key=value ...]

For every terrain of ``data/terrains/<navigate.terrain_set>/``, seeded start-goal pairs
drawn from its geometry alone (:mod:`quadtrav.navigate.episodes`, the same pairs for every
source), walked by the MuJoCo quadruped following the DWA planner
(:mod:`quadtrav.navigate.closed_loop`) once per cost source: ``none`` (the goal alone) or
the ``maps`` stage's ``data/maps/<source>/<terrain>.npz``, loaded once per terrain. All of
a terrain's episodes of all sources run in one robot batch; terrains run in parallel.

Writes ``reports/navigation.json`` (DVC metrics, per source: episodes, success rate, falls,
stuck, timeouts, left_map, mean time to goal and path / straight-line ratio over the
successes, SPL), ``reports/navigation.md`` (the table) and ``reports/navigation/<terrain>.png``
(each source's paths over the heightmap). SPL (Anderson et al. 2018) is the mean over
episodes of ``success x shortest / max(path, shortest)`` with ``shortest`` the geodesic
over the geometric free grid of :mod:`~quadtrav.navigate.episodes` (never shorter than the
straight line).
"""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from quadtrav import tracking
from quadtrav.atomic import write_json, write_text
from quadtrav.config import flatten, load_params, run_stage, section
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.maps import TraversabilityMap
from quadtrav.heightmap import SUFFIX, Heightmap
from quadtrav.navigate.closed_loop import OUTCOMES, Limits, navigate_terrain
from quadtrav.navigate.config import NONE, NavigateConfig, navigate_config
from quadtrav.navigate.dwa_config import DWAConfig, dwa_config
from quadtrav.navigate.episodes import sample_episodes
from quadtrav.parallel import worker_pool
from quadtrav.robot import RobotConfig
from quadtrav.rollouts.config import RolloutsConfig

TERRAINS_DIR = Path("data/terrains")
MAPS_DIR = Path("data/maps")
SUMMARY_FILE = Path("reports/navigation.json")
TABLE_FILE = Path("reports/navigation.md")
FIGURES_DIR = Path("reports/navigation")
LOOKAHEAD_M = 1.5
"""The global guide's lookahead (closed_loop.Guide)."""


def map_files(sources: list[str], heightmap_files: list[Path],
              maps_dir: Path) -> dict[tuple[str, str], Path]:
    """(source, terrain) -> map file, every one checked to exist (one error for the first
    missing)."""
    files = {}
    for source in sources:
        if source == NONE:
            continue
        for heightmap_file in heightmap_files:
            path = maps_dir / source / heightmap_file.name
            if not path.is_file():
                raise QuadtravError(path, f"no traversability map of '{source}' for terrain "
                                          f"{heightmap_file.stem} (run `dvc repro maps`)")
            files[source, heightmap_file.stem] = path
    return files


def _terrain(job: tuple) -> dict[str, Any]:
    """Worker: every episode of every source on one terrain."""
    heightmap_file, sources, maps, nav_dict, dwa_dict, robot_dict, end_dict = job
    nav = section_of(NavigateConfig, nav_dict)
    dwa = section_of(DWAConfig, dwa_dict)
    robot = RobotConfig.from_dict(robot_dict)
    end_cfg = section_of(RolloutsConfig, {"end": end_dict})
    heightmap = Heightmap.load(heightmap_file)
    episodes = sample_episodes(heightmap, nav.episodes, nav.episodes_per_terrain, nav.seed,
                               int(heightmap.meta.get("seed", 0)))
    loaded = {source: (None if source == NONE else TraversabilityMap.load(maps[source]))
              for source in sources}
    runs = [(source, e) for source in sources for e in episodes]
    limits = Limits(nav.timeout_s, nav.stuck_window_s, nav.stuck_progress_m)
    outcomes = navigate_terrain(heightmap, robot, dwa, limits, [e for _, e in runs],
                                [loaded[s] for s, _ in runs], end_cfg, LOOKAHEAD_M)
    records = []
    for (source, episode), out in zip(runs, outcomes, strict=True):
        records.append({"source": source, **episode.to_dict(), "outcome": out.outcome,
                        "time_s": round(out.time_s, 3), "path_m": round(out.path_m, 4),
                        "final_distance_m": round(out.final_distance_m, 4),
                        "trajectory": out.trajectory.round(3).tolist()})
    return {"terrain": heightmap_file.stem, "file": str(heightmap_file), "episodes": records}


def section_of(schema: type, values: dict) -> Any:
    from omegaconf import OmegaConf

    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(schema), values))


def metrics(records: list[dict]) -> dict[str, float]:
    """One source's metrics over its episode records."""
    n = len(records)
    counts = {reason: sum(r["outcome"] == reason for r in records) for reason in OUTCOMES}
    wins = [r for r in records if r["outcome"] == "success"]
    spl = [(r["outcome"] == "success") * r["geodesic_m"] / max(r["path_m"], r["geodesic_m"])
           for r in records]
    low, high = _wilson(counts["success"], n)
    return {
        "episodes": n,
        "success_rate": round(counts["success"] / n, 4) if n else 0.0,
        "success_ci95_low": low, "success_ci95_high": high,
        "falls": counts["fell"], "stuck": counts["stuck"], "timeouts": counts["timeout"],
        "left_map": counts["left_map"], "unstable": counts["unstable"],
        "time_to_goal_s": round(float(np.mean([r["time_s"] for r in wins])), 2) if wins
        else None,
        "path_ratio": round(float(np.mean([r["path_m"] / r["straight_m"] for r in wins])), 3)
        if wins else None,
        "spl": round(float(np.mean(spl)), 4) if n else 0.0,
    }


def _wilson(successes: int, n: int) -> tuple[float | None, float | None]:
    """The 95% Wilson score interval of a success rate (None without episodes)."""
    if not n:
        return None, None
    from scipy.stats import binomtest

    interval = binomtest(successes, n).proportion_ci(0.95, method="wilson")
    return round(float(interval.low), 4), round(float(interval.high), 4)


def table(summary: dict) -> str:
    """The markdown table of the per-source metrics."""
    def cell(value: Any) -> str:
        return "–" if value is None else f"{value:g}" if isinstance(value, float) else str(value)

    def success(stats: dict) -> str:
        if stats["success_ci95_low"] is None:
            return "–"
        return (f"{100 * stats['success_rate']:.0f}% [{100 * stats['success_ci95_low']:.0f}, "
                f"{100 * stats['success_ci95_high']:.0f}]")

    head = ["source", "episodes", "success [95% CI]", "SPL", "falls", "stuck", "timeouts",
            "left map", "time to goal (s)", "path / straight"]
    keys = ["spl", "falls", "stuck", "timeouts", "left_map", "time_to_goal_s", "path_ratio"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for source, stats in summary["sources"].items():
        lines.append("| " + " | ".join([source, str(stats["episodes"]), success(stats),
                                        *(cell(stats[k]) for k in keys)]) + " |")
    return "\n".join(lines) + "\n"


def report_text(summary: dict) -> str:
    return (
        "# Closed-loop navigation\n\n"
        f"{summary['episodes_per_source']} episodes per cost source on "
        f"{summary['terrains']} terrains of the `{summary['terrain_set']}` set (start-goal "
        "pairs from the heightmap's geometry alone, the same for every source), the MuJoCo "
        "quadruped following the DWA planner at 10 Hz, guided by a global path on the map "
        "for map sources. Success: within the goal tolerance before the timeout. SPL "
        "(Anderson et al. 2018): mean of success x shortest / max(path, shortest), shortest "
        "the geodesic over the geometric free grid. Time to goal and path / straight-line "
        "distance: means over the successes. Success intervals: Wilson 95%.\n\n"
        + table(summary))


def figure(heightmap: Heightmap, records: list[dict], sources: list[str]):
    from quadtrav.figures import plt  # the headless backend

    width, depth = heightmap.extent
    fig, ax = plt.subplots(figsize=(6.5, 6))
    image = ax.imshow(heightmap.heights, origin="lower", extent=(0, width, 0, depth),
                      cmap="terrain")
    fig.colorbar(image, ax=ax, label="height (m)", shrink=0.8)
    colours = dict(zip(sources, plt.cm.tab10.colors, strict=False))
    for source in sources:
        for i, r in enumerate(rec for rec in records if rec["source"] == source):
            path = np.asarray(r["trajectory"])
            ax.plot(path[:, 0], path[:, 1], color=colours[source], lw=1.5,
                    label=source if i == 0 else None)
            if r["outcome"] == "fell":
                ax.plot(*path[-1], "x", color=colours[source], ms=10, mew=2.5)
    for r in records:
        if r["source"] == sources[0]:
            ax.plot(*r["start"][:2], "o", color="white", mec="black", ms=8)
            ax.plot(*r["goal"], "*", color="yellow", mec="black", ms=14)
    ax.plot([], [], "o", color="white", mec="black", label="start")
    ax.plot([], [], "*", color="yellow", mec="black", label="goal")
    ax.plot([], [], "x", color="black", label="fell")
    ax.set(xlim=(0, width), ylim=(0, depth), xlabel="x (m)", ylabel="y (m)",
           title=heightmap.name)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    fig.tight_layout()
    return fig


def run(params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        terrains_dir: Path = TERRAINS_DIR, maps_dir: Path = MAPS_DIR,
        summary_file: Path = SUMMARY_FILE, table_file: Path = TABLE_FILE,
        figures_dir: Path = FIGURES_DIR) -> dict[str, Any]:
    """Run every episode; write the reports; return the summary."""
    from quadtrav.figures import save_png
    from quadtrav.rollouts.stage import available_cores, robot_config

    loaded = load_params(params, list(overrides or []))
    nav = navigate_config(loaded, params)
    dwa = dwa_config(loaded, params)
    robot = robot_config(loaded, params)
    end = section(loaded, "rollouts", RolloutsConfig, params).end if "rollouts" in loaded \
        else RolloutsConfig().end
    heightmap_files = sorted((terrains_dir / nav.terrain_set).glob(f"*{SUFFIX}"))
    if not heightmap_files:
        raise QuadtravError(terrains_dir / nav.terrain_set,
                            "no heightmaps (run `dvc repro terrain`)")
    files = map_files(nav.sources, heightmap_files, maps_dir)
    jobs = [(f, nav.sources, {s: files[s, f.stem] for s in nav.sources if s != NONE},
             asdict(nav), asdict(dwa), robot.to_dict(), asdict(end)) for f in heightmap_files]
    workers = min(nav.workers or available_cores(), len(jobs))
    started = time.perf_counter()
    results = []
    with tqdm(total=len(jobs), desc="navigate", unit="terrain") as bar:
        if workers <= 1:
            for job in jobs:
                results.append(_terrain(job))
                bar.update()
        else:
            with worker_pool(workers) as pool:
                for result in pool.map(_terrain, jobs):
                    results.append(result)
                    bar.update()
    elapsed = time.perf_counter() - started
    records = [r for result in results for r in result["episodes"]]
    per_source = {s: metrics([r for r in records if r["source"] == s]) for s in nav.sources}
    summary = {"terrain_set": nav.terrain_set, "terrains": len(results),
               "episodes_per_source": per_source[nav.sources[0]]["episodes"],
               "sources": per_source, "wall_s": round(elapsed, 1)}
    write_json(summary_file, summary)
    write_text(table_file, report_text(summary))
    figures = []
    for result in results:
        heightmap = Heightmap.load(result["file"])
        figures.append(save_png(figure(heightmap, result["episodes"], nav.sources),
                                figures_dir / f"{result['terrain']}.png", dpi=80))
    for stale in figures_dir.glob("*.png"):
        if stale not in figures:
            stale.unlink()
    with tracking.start_run("navigate", params=flatten({"navigate": asdict(nav),
                                                         "dwa": asdict(dwa)})):
        import mlflow

        mlflow.log_metrics({f"{source}.{key}": float(value)
                            for source, stats in per_source.items()
                            for key, value in stats.items() if value is not None})
        mlflow.log_metric("wall_s", elapsed)
        mlflow.log_artifact(str(summary_file))
        mlflow.log_artifact(str(table_file))
    print(table(summary), end="")
    print(f"navigate: {len(records)} episodes on {len(results)} terrains in {elapsed:.0f} s "
          f"wall -> {summary_file}")
    return summary


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.navigate", __doc__, "navigate.seed=1", run, argv)
