"""The ``navigate`` stage: closed-loop navigation on the test terrains, per cost source.

    python -m quadtrav.navigate [--params params.yaml] [key=value ...]

For every terrain of ``data/terrains/<navigate.terrain_set>/``, seeded start-goal pairs
drawn from its geometry alone (:mod:`quadtrav.navigate.episodes`, the same pairs for every
source), walked by the MuJoCo quadruped following the DWA planner
(:mod:`quadtrav.navigate.closed_loop`) once per cost source: ``none`` (the goal alone) or
the ``maps`` stage's ``data/maps/<source>/<terrain>.npz``, loaded once per terrain, its P
calibrated by the ``calibrate`` stage's ``data/calibration/calibration.json`` (fitted on
val), so ``dwa.reject_below`` and the costs mean the same for every source. All of a
terrain's episodes of all sources run in one robot batch; terrains run in parallel.

First, the planner's ``reject_below`` and ``risk_gain`` are chosen on the episodes of
``navigate.tune.set`` (val), never on test: every combination of ``navigate.tune``'s
candidates walks them with every map source, and the one with the highest success rate over
the map sources (then SPL, then the first listed) is used for every test episode (the
episodes of that search: ``data/navigation/tuning.csv``; the table: the report's last
section).

Writes ``data/navigation/episodes.csv`` (one row per episode and source: terrain, episode,
start, goal, outcome, time, path length, straight and geodesic distance, SPL and the
guide's improvisations), ``reports/navigation.json`` (DVC metrics, per source: episodes,
success rate with its Wilson interval, falls, stuck, timeouts, left_map, mean time to goal
and path / straight-line ratio over the successes, SPL, guide fallbacks; and the paired
comparisons of :mod:`quadtrav.navigate.statistics`: every source against goal-only, the
improved CNN against the geometric map and against the baseline CNN, each p also
Holm-adjusted over the comparisons; ``terrains`` counts the terrains that hold episodes),
``reports/navigation.md`` (the tables) and ``reports/navigation/<terrain>.png`` (per
source, its calibrated P map, and each episode's start, goal and path ending in a mark for
its outcome). SPL (Anderson et al. 2018) is the
mean over episodes of ``success x shortest / max(path, shortest)`` with ``shortest`` the
geodesic over the geometric free grid of :mod:`~quadtrav.navigate.episodes` (never
shorter than the straight line).
"""

from __future__ import annotations

import time
from contextlib import nullcontext
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from quadtrav import tracking
from quadtrav.atomic import write_csv, write_json, write_text
from quadtrav.config import flatten, load_params, run_stage, section
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.calibration import CALIBRATION_FILE, Calibration, load_calibrations
from quadtrav.heightmap import SUFFIX, Heightmap
from quadtrav.maps.format import TraversabilityMap
from quadtrav.navigate.closed_loop import OUTCOMES, Limits, navigate_terrain
from quadtrav.navigate.config import NONE, NavigateConfig, navigate_config
from quadtrav.navigate.dwa_config import DWAConfig, dwa_config
from quadtrav.navigate.episodes import occupancy, sample_episodes
from quadtrav.navigate.statistics import (
    HOLM_LEVEL,
    adjust_comparisons,
    compare,
    pairs_to_compare,
    source_metrics,
    spl,
)
from quadtrav.parallel import worker_pool
from quadtrav.robot import RobotConfig
from quadtrav.rollouts.config import RolloutsConfig

TERRAINS_DIR = Path("data/terrains")
MAPS_DIR = Path("data/maps")
EPISODES_FILE = Path("data/navigation/episodes.csv")
SUMMARY_FILE = Path("reports/navigation.json")
TABLE_FILE = Path("reports/navigation.md")
FIGURES_DIR = Path("reports/navigation")
LOOKAHEAD_M = 1.5
"""The global guide's lookahead (closed_loop.Guide)."""
BOOTSTRAP_RESAMPLES = 2000
"""Terrain resamples of the paired SPL bootstrap."""
CSV_COLUMNS = ("source", "terrain", "episode", "start_x", "start_y", "start_yaw", "goal_x",
               "goal_y", "outcome", "time_s", "path_m", "straight_m", "geodesic_m", "spl",
               "final_distance_m", "goal_snapped", "snapped_periods", "fallback_periods")
"""The columns of ``episodes.csv``."""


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


def calibrated(trav: TraversabilityMap, calibration: Calibration) -> TraversabilityMap:
    """The map with its P replaced by the calibrated P."""
    return trav.with_prob(calibration.apply(trav.prob), calibrated=True)


def _terrain(job: tuple) -> dict[str, Any]:
    """Worker: every episode of every source on one terrain."""
    heightmap_file, sources, maps, calibrations, nav_dict, dwa_dict, robot_dict, end_dict = job
    nav = section_of(NavigateConfig, nav_dict)
    dwa = section_of(DWAConfig, dwa_dict)
    robot = RobotConfig.from_dict(robot_dict)
    end_cfg = section_of(RolloutsConfig, {"end": end_dict})
    heightmap = Heightmap.load(heightmap_file)
    grid = occupancy(heightmap, nav.episodes)
    episodes = sample_episodes(heightmap, nav.episodes, nav.episodes_per_terrain, nav.seed,
                               int(heightmap.meta.get("seed", 0)), grid=grid)
    loaded = {source: (None if source == NONE else
                       calibrated(TraversabilityMap.load(maps[source]),
                                  Calibration.from_dict(calibrations[source])))
              for source in sources}
    runs = [(source, index, e) for source in sources for index, e in enumerate(episodes)]
    limits = Limits(nav.timeout_s, nav.stuck_window_s, nav.stuck_progress_m)
    outcomes = navigate_terrain(heightmap, robot, dwa, limits, [e for *_, e in runs],
                                [loaded[s] for s, *_ in runs], end_cfg, LOOKAHEAD_M,
                                grid=grid)
    records = []
    grids = {s: m.to_grid() for s, m in loaded.items() if m is not None}  # for the figures
    for (source, index, episode), out in zip(runs, outcomes, strict=True):
        guide = out.guide
        record = {"source": source, "terrain": heightmap_file.stem, "episode": index,
                  **episode.to_dict(), "outcome": out.outcome,
                  "time_s": round(out.time_s, 3), "path_m": round(out.path_m, 4),
                  "final_distance_m": round(out.final_distance_m, 4),
                  "goal_snapped": bool(guide and guide.goal_snapped),
                  "snapped_periods": guide.snapped_periods if guide else 0,
                  "fallback_periods": guide.fallback_periods if guide else 0,
                  "trajectory": out.trajectory.round(3).tolist()}
        record["spl"] = round(spl(record), 4)
        records.append(record)
    return {"terrain": heightmap_file.stem, "file": str(heightmap_file), "episodes": records,
            "maps": {s: g.prob.mean(axis=0) for s, g in grids.items()},
            "extent": {s: (float(g.x[0]), float(g.x[-1]), float(g.y[0]), float(g.y[-1]))
                       for s, g in grids.items()}}


def section_of(schema: type, values: dict) -> Any:
    from omegaconf import OmegaConf

    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(schema), values))


def metrics(records: list[dict]) -> dict[str, float | int | None]:
    """One source's metrics over its episode records, with how often its guide
    improvised (goals moved off a blocked cell, episodes with any fallback)."""
    return {**source_metrics(records, OUTCOMES),
            "goals_snapped": sum(r["goal_snapped"] for r in records),
            "episodes_snapped": sum(r["snapped_periods"] > 0 for r in records),
            "episodes_fallback": sum(r["fallback_periods"] > 0 for r in records)}


def csv_rows(records: list[dict]) -> list[list[Any]]:
    """The rows of ``episodes.csv``, in :data:`CSV_COLUMNS` order."""
    rows = []
    for r in records:
        flat = {**r, "start_x": r["start"][0], "start_y": r["start"][1],
                "start_yaw": r["start"][2], "goal_x": r["goal"][0], "goal_y": r["goal"][1]}
        rows.append([flat[c] for c in CSV_COLUMNS])
    return rows


def _cell(value: Any) -> str:
    return "–" if value is None else f"{value:g}" if isinstance(value, float) else str(value)


def table(summary: dict) -> str:
    """The markdown table of the per-source metrics."""
    def success(stats: dict) -> str:
        if stats["success_ci95_low"] is None:
            return "–"
        return (f"{100 * stats['success_rate']:.0f}% [{100 * stats['success_ci95_low']:.0f}, "
                f"{100 * stats['success_ci95_high']:.0f}]")

    head = ["source", "episodes", "success [95% CI]", "SPL", "falls", "stuck", "timeouts",
            "left map", "time to goal (s)", "path / straight", "goals moved",
            "guide fallbacks"]
    keys = ["spl", "falls", "stuck", "timeouts", "left_map", "time_to_goal_s", "path_ratio",
            "goals_snapped", "episodes_fallback"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for source, stats in summary["sources"].items():
        lines.append("| " + " | ".join([source, str(stats["episodes"]), success(stats),
                                        *(_cell(stats[k]) for k in keys)]) + " |")
    return "\n".join(lines) + "\n"


def comparison_table(comparisons: list[dict]) -> str:
    """The markdown table of the paired comparisons."""
    head = ["comparison", "episodes (terrains)", "success", "only first / only second",
            "clustered McNemar p", "Holm-adjusted p", "success difference [95% CI], terrain "
            "bootstrap p", "exact McNemar p (unclustered)", "SPL difference [95% CI]",
            "SPL bootstrap p", "SPL Holm-adjusted p"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in comparisons:
        ok, path = c["success"], c["spl"]
        boot = ok["bootstrap"]
        lines.append("| " + " | ".join([
            f"{c['first']} vs {c['second']}", f"{c['episodes']} ({c['terrains']})",
            f"{100 * ok['first']:.0f}% vs {100 * ok['second']:.0f}%",
            f"{ok['only_first']} / {ok['only_second']}", f"{ok['clustered']['p']:.3g}",
            _holm_cell(ok["clustered"]),
            f"{100 * boot['mean']:+.1f} pt [{100 * boot['ci95_low']:+.1f}, "
            f"{100 * boot['ci95_high']:+.1f}], p {boot['p']:.3g}",
            f"{ok['p']:.3g}",
            f"{path['mean']:+.3f} [{path['ci95_low']:+.3f}, {path['ci95_high']:+.3f}]",
            f"{path['p']:.3g}", _holm_cell(path)]) + " |")
    return "\n".join(lines) + "\n"


def _holm_cell(test: dict) -> str:
    """A Holm-adjusted p, in bold where the comparison survives the adjustment."""
    if "p_holm" not in test:
        return "–"
    return f"**{test['p_holm']:.3g}**" if test["survives"] else f"{test['p_holm']:.3g}"


def surviving(comparisons: list[dict]) -> str:
    """Which comparisons pass the level after Holm's adjustment, per outcome, in words."""
    def names(outcome: str) -> str:
        passed = [f"{c['first']} vs {c['second']}" for c in comparisons
                  if (c["success"]["clustered"] if outcome == "success" else c["spl"])
                  .get("survives")]
        return ", ".join(passed) if passed else "none"

    return (f"After Holm's adjustment over the {len(comparisons)} comparisons (family-wise "
            f"level {HOLM_LEVEL:g}, one family per outcome), these survive: on success "
            f"(clustered McNemar), {names('success')}; on SPL, {names('spl')}.")


def _without(summary: dict) -> str:
    """The terrains of the set where no start-goal pair was found, in parentheses."""
    missing = summary.get("terrains_without_episodes") or []
    if not missing:
        return ""
    return (f" ({summary['terrains_in_set']} in the set; no start-goal pair was found on "
            + ", ".join(f"`{name}`" for name in missing) + ")")


def report_text(summary: dict) -> str:
    return (
        "# Closed-loop navigation\n\n"
        f"{summary['episodes_per_source']} episodes per cost source on the "
        f"{summary['terrains']} terrains of the `{summary['terrain_set']}` set that hold "
        f"episodes{_without(summary)} (start-goal "
        "pairs from the heightmap's geometry alone, the same for every source; those whose "
        "straight line crosses an obstacle first), the MuJoCo quadruped following the DWA "
        "planner at 10 Hz, guided by a global path on the map for map sources, on "
        "calibrated P (fitted on val). Success: within the goal tolerance before the "
        "timeout. SPL (Anderson et al. 2018): mean of success x shortest / max(path, "
        "shortest), shortest the geodesic over the geometric free grid. Time to goal and "
        "path / straight-line distance: means over the successes. Success intervals: "
        "Wilson 95%. Goals moved: episodes whose goal lay on a cell the map blocks, so the "
        "guide led to the nearest passable cell; guide fallbacks: episodes where at some "
        "point no cell near the robot had a path (the planner then heads straight at the "
        "goal).\n\n"
        + f"Planner settings: `reject_below` {summary['planner']['reject_below']:g}, "
        f"`risk_gain` {summary['planner']['risk_gain']:g}"
        + (f", chosen on the `{summary['tuning']['set']}` episodes (below).\n\n"
           if summary.get("tuning") else " (dwa config).\n\n")
        + table(summary)
        + "\n## Paired comparisons\n\n"
        "The same episodes walked by two sources. Episodes of one terrain share its "
        "obstacles, so terrains are the independent units. Success: the clustered McNemar "
        "test (Durkalski et al. 2003, terrains the clusters) and the success difference "
        "with its 95% interval and two-sided p from a paired bootstrap over terrains; the "
        "exact McNemar test on the episodes only one of the two succeeded on, which treats "
        "every episode as independent, beside them as the unclustered figure. SPL: mean "
        "per-episode difference (first minus second), its 95% interval and two-sided p "
        f"from the same bootstrap over terrains ({BOOTSTRAP_RESAMPLES} resamples; p is "
        "(k + 1) / (B + 1) for k of B resamples past 0, doubled, so never 0). Several "
        "comparisons are made at once, so each outcome's p-values are also adjusted by "
        "Holm's step-down method over the comparisons below (bold: below 0.05 after "
        "adjustment).\n\n"
        + comparison_table(summary["comparisons"])
        + ("\n" + surviving(summary["comparisons"]) + "\n" if summary["comparisons"] else "")
        + (("\n## Planner settings chosen on `" + summary["tuning"]["set"] + "`\n\n"
            "Every combination of the candidates (`navigate.tune`) walked the "
            f"`{summary['tuning']['set']}` episodes with every map source; the highest "
            "success rate over the map sources (then SPL) was chosen for the test "
            "episodes.\n\n" + tuning_table(summary["tuning"]))
           if summary.get("tuning") else ""))


MARKS = {"success": ("o", "limegreen"), "fell": ("x", "red"), "stuck": ("s", "orange"),
         "timeout": ("D", "orange"), "left_map": ("^", "purple"), "unstable": ("v", "purple")}
"""Where an episode's path ends: a mark and colour per outcome."""


def figure(heightmap: Heightmap, records: list[dict], sources: list[str],
           maps: dict[str, np.ndarray], extents: dict[str, tuple],
           map_titles: dict[str, str] | None = None):
    """Per source, one panel: its calibrated P (mean over headings; the heightmap for
    goal-only; ``map_titles`` names another map, such as a raw P), every episode's start,
    goal and path, the path ending in its outcome's mark."""
    from quadtrav.figures import plt  # the headless backend

    width, depth = heightmap.extent
    n = len(sources)
    entries = len(MARKS) + 2  # the outcomes, start and goal
    columns = min(entries, 4 * n)  # one legend row under four panels or more
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n + 0.8, 3.7 + 0.3 * -(-entries // columns)),
                             layout="constrained", squeeze=False)
    for ax, source in zip(axes[0], sources, strict=True):
        if source in maps:
            image = ax.imshow(maps[source], origin="lower", extent=extents[source],
                              cmap="RdYlGn", vmin=0, vmax=1)
            title = f"{source}: {(map_titles or {}).get(source, 'calibrated P')}"
        else:
            image = ax.imshow(heightmap.heights, origin="lower", extent=(0, width, 0, depth),
                              cmap="terrain")
            title = f"{source}: height (m)"
        fig.colorbar(image, ax=ax, shrink=0.75)
        for r in (rec for rec in records if rec["source"] == source):
            path = np.asarray(r["trajectory"])
            ax.plot(path[:, 0], path[:, 1], color="black", lw=1.0)
            marker, colour = MARKS[r["outcome"]]
            ax.plot(*path[-1], marker, color=colour, mec="black", ms=7, mew=1.2)
            ax.plot(*r["start"][:2], "o", color="white", mec="black", ms=5)
            ax.plot(*r["goal"], "*", color="yellow", mec="black", ms=10)
        wins = sum(rec["outcome"] == "success" for rec in records if rec["source"] == source)
        total = sum(rec["source"] == source for rec in records)
        ax.set(xlim=(0, width), ylim=(0, depth), xlabel="x (m)",
               title=f"{title}\n{wins} of {total} reached")
    axes[0][0].set_ylabel("y (m)")
    handles = [axes[0][0].plot([], [], m, color=c, mec="black", ls="none", label=o)[0]
               for o, (m, c) in MARKS.items()]
    handles += [axes[0][0].plot([], [], "o", color="white", mec="black", ls="none",
                                label="start")[0],
                axes[0][0].plot([], [], "*", color="yellow", mec="black", ls="none",
                                label="goal")[0]]
    fig.legend(handles=handles, loc="outside lower center", ncol=columns, fontsize=8)
    fig.suptitle(heightmap.name)
    return fig


def calibrations_of(sources: list[str], calibration_file: Path) -> dict[str, dict]:
    """Each map source's calibration (as a dict, for the workers), every one checked."""
    if all(source == NONE for source in sources):
        return {}
    found = load_calibrations(calibration_file)
    for source in sources:
        if source != NONE and source not in found:
            raise QuadtravError(calibration_file, f"no calibration of '{source}' (run "
                                                  "`dvc repro calibrate`)")
    return {s: found[s].to_dict() for s in sources if s != NONE}


def terrain_files(terrains_dir: Path, name: str) -> list[Path]:
    files = sorted((terrains_dir / name).glob(f"*{SUFFIX}"))
    if not files:
        raise QuadtravError(terrains_dir / name, "no heightmaps (run `dvc repro terrain`)")
    return files


def walk(heightmap_files: list[Path], sources: list[str], maps_dir: Path,
         calibrations: dict[str, dict], nav: NavigateConfig, settings: list[DWAConfig],
         robot: RobotConfig, end: Any, desc: str) -> list[dict[str, Any]]:
    """Every episode of every source on every terrain, once per planner setting; one
    result per (terrain, setting), each record tagged with its ``setting`` index."""
    from quadtrav.parallel import available_cores

    files = map_files(sources, heightmap_files, maps_dir)
    jobs = [(f, sources, {s: files[s, f.stem] for s in sources if s != NONE},
             calibrations, asdict(nav), asdict(dwa), robot.to_dict(), asdict(end))
            for f in heightmap_files for dwa in settings]
    workers = min(nav.workers or available_cores(), len(jobs))
    results = []
    with (tqdm(total=len(jobs), desc=desc, unit="terrain") as bar,
          worker_pool(workers) if workers > 1 else nullcontext() as pool):
        for result in (pool.map if pool is not None else map)(_terrain, jobs):
            results.append(result)
            bar.update()
    for index, result in enumerate(results):
        for record in result["episodes"]:
            record["setting"] = index % len(settings)
    return results


def candidates(dwa: DWAConfig, nav: NavigateConfig) -> list[DWAConfig]:
    """Every combination of ``navigate.tune``'s candidates (an empty list: dwa's value)."""
    return [replace(dwa, reject_below=float(rb), risk_gain=float(rg))
            for rb in (nav.tune.reject_below or [dwa.reject_below])
            for rg in (nav.tune.risk_gain or [dwa.risk_gain])]


def tune(records: list[dict], settings: list[DWAConfig], sources: list[str]) -> dict:
    """Each setting's success rate and SPL over the map sources, and the chosen one: the
    highest success rate, then SPL, then the first listed."""
    rows = []
    for index, dwa in enumerate(settings):
        mine = [r for r in records if r["setting"] == index]
        per = {s: source_metrics([r for r in mine if r["source"] == s], OUTCOMES)
               for s in sources}
        rows.append({"reject_below": dwa.reject_below, "risk_gain": dwa.risk_gain,
                     "success_rate": round(float(np.mean([per[s]["success_rate"]
                                                          for s in sources])), 4),
                     "spl": round(float(np.mean([per[s]["spl"] for s in sources])), 4),
                     "falls": int(sum(per[s]["falls"] for s in sources)),
                     "per_source": {s: {"success_rate": per[s]["success_rate"],
                                        "spl": per[s]["spl"]} for s in sources}})
    best = max(range(len(rows)), key=lambda i: (rows[i]["success_rate"], rows[i]["spl"], -i))
    return {"candidates": rows, "chosen": best}


def tuning_table(tuning: dict) -> str:
    head = ["reject_below", "risk_gain", "success (mean over map sources)", "SPL", "falls",
            "chosen"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for i, row in enumerate(tuning["candidates"]):
        lines.append("| " + " | ".join([
            f"{row['reject_below']:g}", f"{row['risk_gain']:g}",
            f"{100 * row['success_rate']:.1f}%", f"{row['spl']:.3f}", str(row["falls"]),
            "**yes**" if i == tuning["chosen"] else ""]) + " |")
    return "\n".join(lines) + "\n"


def run(params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        terrains_dir: Path = TERRAINS_DIR, maps_dir: Path = MAPS_DIR,
        summary_file: Path = SUMMARY_FILE, table_file: Path = TABLE_FILE,
        figures_dir: Path = FIGURES_DIR, episodes_file: Path = EPISODES_FILE,
        calibration_file: Path = CALIBRATION_FILE) -> dict[str, Any]:
    """Choose the planner's settings on ``navigate.tune.set``, run every test episode with
    them; write the reports; return the summary."""
    began = time.time()  # the stage's start, and its MLflow run's
    from quadtrav.figures import save_png
    from quadtrav.rollouts.stage import robot_config

    loaded = load_params(params, list(overrides or []))
    nav = navigate_config(loaded, params)
    dwa = dwa_config(loaded, params)
    robot = robot_config(loaded, params)
    end = section(loaded, "rollouts", RolloutsConfig, params).end if "rollouts" in loaded \
        else RolloutsConfig().end
    heightmap_files = terrain_files(terrains_dir, nav.terrain_set)
    calibrations = calibrations_of(nav.sources, calibration_file)
    map_files(nav.sources, heightmap_files, maps_dir)  # every test map, before tuning
    started = time.perf_counter()
    settings = candidates(dwa, nav)
    map_sources = [s for s in nav.sources if s != NONE]
    tuning = None
    if len(settings) > 1 and map_sources:
        tuned = walk(terrain_files(terrains_dir, nav.tune.set), map_sources, maps_dir,
                     calibrations, nav, settings, robot, end, f"tune on {nav.tune.set}")
        tune_records = [r for result in tuned for r in result["episodes"]]
        tuning = {"set": nav.tune.set, **tune(tune_records, settings, map_sources)}
        dwa = settings[tuning["chosen"]]
        write_csv(episodes_file.with_name("tuning.csv"), ("setting", *CSV_COLUMNS),
                  [[r["setting"], *row] for r, row in zip(tune_records,
                                                          csv_rows(tune_records),
                                                          strict=True)])
        print(tuning_table(tuning), end="")
        print(f"navigate: chose reject_below {dwa.reject_below:g}, risk_gain "
              f"{dwa.risk_gain:g} on {len(tune_records)} {nav.tune.set} episodes", flush=True)
    results = walk(heightmap_files, nav.sources, maps_dir, calibrations, nav, [dwa], robot,
                   end, "navigate")
    elapsed = time.perf_counter() - started
    records = [r for result in results for r in result["episodes"]]
    per_source = {s: metrics([r for r in records if r["source"] == s]) for s in nav.sources}
    comparisons = adjust_comparisons([compare(records, a, b, BOOTSTRAP_RESAMPLES, nav.seed)
                                      for a, b in pairs_to_compare(nav.sources, NONE)]
                                     ) if records else []
    walked = sorted({r["terrain"] for r in records})
    summary = {"terrain_set": nav.terrain_set, "terrains": len(walked),
               "terrains_in_set": len(results),
               "terrains_without_episodes": sorted({result["terrain"] for result in results}
                                                   - set(walked)),
               "episodes_per_source": per_source[nav.sources[0]]["episodes"],
               "planner": {"reject_below": dwa.reject_below, "risk_gain": dwa.risk_gain},
               "tuning": tuning, "sources": per_source, "comparisons": comparisons,
               "wall_s": round(elapsed, 1)}
    write_csv(episodes_file, CSV_COLUMNS, csv_rows(records))
    write_json(summary_file, summary)
    write_text(table_file, report_text(summary))
    figures = []
    for result in results:
        heightmap = Heightmap.load(result["file"])
        figures.append(save_png(figure(heightmap, result["episodes"], nav.sources,
                                       result["maps"], result["extent"]),
                                figures_dir / f"{result['terrain']}.png", dpi=80))
    for stale in figures_dir.glob("*.png"):
        if stale not in figures:
            stale.unlink()
    with tracking.start_run("navigate", params=flatten({"navigate": asdict(nav),
                                                         "dwa": asdict(dwa)}),
                            started=began):
        import mlflow

        mlflow.log_metrics({f"{source}.{key}": float(value)
                            for source, stats in per_source.items()
                            for key, value in stats.items() if value is not None})
        mlflow.log_metrics({f"{c['first']}_vs_{c['second']}.{test}_p": c[test]["p"]
                            for c in comparisons for test in ("success", "spl")})
        mlflow.log_metrics({f"{c['first']}_vs_{c['second']}.success_clustered_p":
                            c["success"]["clustered"]["p"] for c in comparisons})
        mlflow.log_metric("wall_s", elapsed)
        mlflow.log_artifact(str(summary_file))
        mlflow.log_artifact(str(table_file))
        mlflow.log_artifact(str(episodes_file))
    print(table(summary), end="")
    print(comparison_table(comparisons), end="")
    print(f"navigate: {len(records)} episodes on {len(walked)} terrains in {elapsed:.0f} s "
          f"wall (tuning included) -> {summary_file}")
    return summary


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.navigate", __doc__, "navigate.seed=1", run, argv)
