"""The ``rollouts`` stage: the quadruped walks every terrain of the configured sets.

    python -m quadtrav.rollouts [--params params.yaml] [rollouts.key=value ...]

Reads ``data/terrains`` (from the ``terrain`` stage) and writes one trajectory file per
terrain, ``data/rollouts/<map>.npz`` (see :mod:`quadtrav.rollouts.records`), plus the
summary ``reports/rollouts.json`` (DVC metrics: per set, trials, samples, end reasons,
simulated and wall seconds, and the stance QPs solved and those that found no solution, when
the robot holds its last forces). Terrains are simulated in parallel processes, with a progress
bar in simulated seconds per wall second.

Resuming: each file records the hash of everything its trajectories depend on (the
heightmap's bytes, the robot and the rollout config, every module this command imports,
the MuJoCo and NumPy versions). A file whose hash matches is kept, so a stage that was
interrupted (DVC keeps the output: ``persist: true``) resumes with the terrains it has not
done; files of other configs or of maps no longer in a set are replaced
or removed.
"""

from __future__ import annotations

import json
import signal
import sys
import time
from collections import Counter
from collections.abc import Iterable
from dataclasses import asdict
from pathlib import Path

from tqdm import tqdm

from quadtrav import tracking
from quadtrav.atomic import write_json
from quadtrav.config import flatten, load_params, run_stage, section
from quadtrav.errors import QuadtravError
from quadtrav.figures import save_png
from quadtrav.fingerprint import code_sha256, file_sha256, fingerprint
from quadtrav.heightmap import SUFFIX, Heightmap
from quadtrav.npz import load_npz
from quadtrav.parallel import Interrupted, available_cores, run_jobs, scheduler_address
from quadtrav.robot import RobotConfig
from quadtrav.rollouts.config import RolloutsConfig, budget_for
from quadtrav.rollouts.figure import end_reasons_figure, trajectories_figure
from quadtrav.rollouts.records import END_REASONS, TerrainRollouts
from quadtrav.rollouts.trials import walk_terrain

TERRAIN_DIR = Path("data/terrains")
OUT_DIR = Path("data/rollouts")
SUMMARY_FILE = Path("reports/rollouts.json")
FIGURE_DIR = Path("reports/rollouts")
FIGURE_SET = "test"
"""The set whose terrains get a trajectory figure (every family is in it)."""


STAGE_MODULE = "quadtrav.rollouts.__main__"
"""What ``python -m quadtrav.rollouts`` runs: the root of the code its trajectories hash."""


def code_hash(entry: str = STAGE_MODULE) -> str:
    """Hash of the code trajectories depend on: every module the command ``entry`` imports
    (:mod:`quadtrav.fingerprint`, the rule dvc.yaml's deps follow too), and the MuJoCo and
    NumPy versions, so changed code is never resumed from old files."""
    import mujoco
    import numpy

    return fingerprint({"code": code_sha256(entry), "mujoco": mujoco.__version__,
                        "numpy": numpy.__version__})


def config_hash(heightmap_file: Path, robot: RobotConfig, cfg: RolloutsConfig,
                code: str) -> str:
    """Hash of everything a terrain's trajectories depend on: the heightmap's bytes, the
    robot and the map's own rollout config (:func:`walk_configs`), and ``code``
    (:func:`code_hash`). Not the worker count, the sets, the other sets' budgets or the batch
    size: a trial's trajectory is bitwise the same in any batch (tested)."""
    rollout = asdict(cfg)
    for key in ("workers", "sets", "batch_size", "set_budget"):
        rollout.pop(key)
    return fingerprint({"heightmap": file_sha256(heightmap_file), "robot": robot.to_dict(),
                        "rollouts": rollout, "code": code})


def terrains_of(sets: list[str], terrain_dir: Path) -> tuple[dict[str, list[str]], dict[str, Path]]:
    """The map names of every set, and each unique map's heightmap file."""
    index_file = terrain_dir / "index.json"
    try:
        index = json.loads(index_file.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise QuadtravError(index_file, f"cannot read the terrain index ({exc}); "
                                        "run the terrain stage first") from exc
    members, files = {}, {}
    for set_name in sets:
        if set_name not in index:
            raise QuadtravError("params.yaml: rollouts.sets", f"no terrain set '{set_name}' in "
                                f"{index_file} (has: {', '.join(index)})")
        members[set_name] = [entry["name"] for entry in index[set_name]]
        for entry in index[set_name]:
            files.setdefault(entry["name"], terrain_dir / entry["file"])
    return members, files


def walk_configs(cfg: RolloutsConfig, members: dict[str, list[str]],
                 where: Path | str = "params.yaml") -> dict[str, RolloutsConfig]:
    """Each map's walk config: :func:`~quadtrav.rollouts.config.budget_for` over the sets
    the map is in. A share of a set that is not walked, or not above 0, is one error."""
    for set_name, share in cfg.set_budget.items():
        if set_name not in members:
            raise QuadtravError(f"{where}: rollouts.set_budget.{set_name}",
                                f"no such set among rollouts.sets ({', '.join(members)})")
        if not share > 0:
            raise QuadtravError(f"{where}: rollouts.set_budget.{set_name}",
                                f"must be above 0, got {share}")
    sets_of: dict[str, list[str]] = {}
    for set_name, names in members.items():
        for name in names:
            sets_of.setdefault(name, []).append(set_name)
    return {name: budget_for(cfg, sets) for name, sets in sets_of.items()}


def heightmap_file_of(meta: dict, terrain_dir: Path = TERRAIN_DIR) -> Path:
    """The heightmap a trajectory file was made on, found through the terrain index."""
    name = meta.get("map")
    index_file = terrain_dir / "index.json"
    try:
        index = json.loads(index_file.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise QuadtravError(index_file, f"cannot read the terrain index ({exc})") from exc
    for entries in index.values():
        for entry in entries:
            if entry["name"] == name:
                return terrain_dir / entry["file"]
    raise QuadtravError(index_file, f"has no map '{name}'")


def _walk(job: tuple[str, Path, Path, dict, dict, str]) -> tuple[str, dict, float]:
    """Worker: walk one terrain and write its file; returns (map, meta, wall seconds)."""
    name, heightmap_file, out_file, robot_dict, cfg_dict, digest = job
    started = time.perf_counter()
    heightmap = Heightmap.load(heightmap_file)
    robot = RobotConfig.from_dict(robot_dict)
    cfg = section_from_dict(cfg_dict)
    rollouts = walk_terrain(heightmap, robot, cfg, int(heightmap.meta.get("seed", 0)))
    rollouts.meta.update({"config_hash": digest, "family": heightmap.meta.get("family")})
    rollouts.save(out_file)
    return name, rollouts.meta, time.perf_counter() - started


def section_from_dict(cfg_dict: dict) -> RolloutsConfig:
    from omegaconf import OmegaConf

    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(RolloutsConfig), cfg_dict))


def walked_with(rollout_file: Path) -> str | None:
    """The :func:`config_hash` a trajectory file was walked with, read from its metadata
    alone (files are written atomically, so a readable one is whole); an unreadable file is
    one :class:`QuadtravError` naming it."""
    _, meta = load_npz(rollout_file, "rollout file", ())
    return meta.get("config_hash")


def is_done(out_file: Path, digest: str) -> bool:
    """Whether ``out_file`` is a trajectory file made with this exact config."""
    try:
        return walked_with(out_file) == digest
    except QuadtravError:
        return False


def draw_figures(members: dict[str, list[str]], files: dict[str, Path], out_dir: Path,
                 figure_dir: Path) -> list[Path]:
    """Trajectories over the terrains of one set, and end reasons per family."""
    per_family: dict[str, Counter[str]] = {}
    difficulty_falls = []
    for name, heightmap_file in files.items():
        heightmap = Heightmap.load(heightmap_file)
        rollouts = TerrainRollouts.load(out_dir / f"{name}{SUFFIX}")
        family = str(heightmap.meta.get("family", "imported"))
        per_family.setdefault(family, Counter()).update(rollouts.end_counts())
        ends = rollouts.end_counts()
        difficulty_falls.append((float(heightmap.meta.get("difficulty", 0.0)),
                                 ends["fell"] / max(rollouts.n_trials, 1)))
    shown = members.get(FIGURE_SET) or next(iter(members.values()))
    maps = [(Heightmap.load(files[n]), TerrainRollouts.load(out_dir / f"{n}{SUFFIX}"))
            for n in shown]
    return [
        save_png(trajectories_figure(maps), figure_dir / "trajectories.png", dpi=60),
        save_png(end_reasons_figure({f: dict(c) for f, c in per_family.items()},
                                    difficulty_falls), figure_dir / "end_reasons.png"),
    ]


def run(params: Path, overrides: list[str], terrain_dir: Path = TERRAIN_DIR,
        out_dir: Path = OUT_DIR, summary_file: Path = SUMMARY_FILE,
        figure_dir: Path = FIGURE_DIR) -> dict:
    """Walk every terrain not already done; write the summary; return it."""
    began = time.time()  # the stage's start, and its MLflow run's
    loaded = load_params(params, overrides)
    cfg = section(loaded, "rollouts", RolloutsConfig, where=params)
    robot = robot_config(loaded, params)
    if not 1 <= cfg.repeats <= cfg.max_trials_per_map:
        raise QuadtravError(f"{params}: rollouts.repeats", "must lie between 1 and "
                            f"rollouts.max_trials_per_map ({cfg.max_trials_per_map}), "
                            f"got {cfg.repeats}")
    members, files = terrains_of(cfg.sets, terrain_dir)
    walks = walk_configs(cfg, members, params)
    for heightmap_file in files.values():
        Heightmap.load(heightmap_file)  # fail fast, before any simulation, on a bad map

    out_dir.mkdir(parents=True, exist_ok=True)
    code = code_hash()
    digests = {name: config_hash(path, robot, walks[name], code) for name, path in files.items()}
    for stale in out_dir.glob(f"*{SUFFIX}"):
        if stale.stem not in files:
            stale.unlink()
    for partial in out_dir.glob(".*.tmp"):  # left by a run that was killed mid-write
        partial.unlink()
    todo = [name for name in files if not is_done(out_dir / f"{name}{SUFFIX}", digests[name])]
    workers = cfg.workers or available_cores()
    scheduler = scheduler_address()
    where = scheduler or f"{min(workers, max(len(todo), 1))} local process(es)"
    print(f"rollouts: {len(files)} terrains, {len(files) - len(todo)} already done, "
          f"{len(todo)} to walk on {where}")

    wall: dict[str, float] = {}
    started = time.perf_counter()
    if todo:
        # absolute paths: a cluster's workers run elsewhere (on a filesystem they share)
        jobs = [(name, files[name].resolve(), (out_dir / f"{name}{SUFFIX}").resolve(),
                 robot.to_dict(), asdict(walks[name]), digests[name]) for name in todo]
        simulated = 0.0
        try:
            with tqdm(total=len(jobs), unit="terrain", desc="rollouts") as bar:
                for name, meta, seconds in run_jobs(_walk, jobs, workers, scheduler):
                    wall[name] = seconds
                    simulated += meta["simulated_s"]
                    speed = simulated / (time.perf_counter() - started)
                    bar.set_postfix_str(f"{simulated:.0f} sim-s, {speed:.1f} sim-s per wall-s")
                    bar.update()
        except Interrupted as stop:
            # counted on disk once every worker has stopped: a worker may have finished
            # its file after its result's last report
            kept = sum(is_done(out_dir / f"{name}{SUFFIX}", digests[name]) for name in files)
            print(f"rollouts: stopped by {signal.Signals(stop.signum).name} on {where}: "
                  f"{kept} of {len(files)} terrains done and kept in {out_dir}/; "
                  "`dvc repro` resumes the rest", file=sys.stderr)
            raise SystemExit(128 + stop.signum) from None
    elapsed = time.perf_counter() - started

    summary = summarise(members, out_dir, wall, elapsed)
    write_json(summary_file, summary)
    figures = draw_figures(members, files, out_dir, figure_dir)
    with tracking.start_run("rollouts", params=flatten({"rollouts": asdict(cfg),
                                                         "robot": robot.to_dict()}),
                            started=began):
        import mlflow

        mlflow.log_metrics({k: v for k, v in flatten({k: v for k, v in summary.items()
                                                       if k != "sets"}).items()
                            if v is not None})
        for set_name, stats in summary["sets"].items():
            mlflow.log_metrics({f"{set_name}.{key}": value for key, value in stats.items()
                                if not isinstance(value, dict) and value is not None})
        mlflow.log_artifact(str(summary_file))
        for figure in figures:
            mlflow.log_artifact(str(figure), artifact_path="figures")
    total = summary["simulated_s"]
    print(f"rollouts: {summary['samples']} samples, {total:.0f} sim-s in {elapsed:.0f} s wall "
          f"({total / max(elapsed, 1e-9):.0f}x real time this run) -> {out_dir}/")
    if summary["mpc_solves"]:
        print(f"rollouts: {summary['mpc_solves']} stance QPs, {summary['mpc_failures']} found "
              "no solution (the robot held its last forces)")
    return summary


def robot_config(cfg, where: Path) -> RobotConfig:
    """The ``robot`` section as a :class:`RobotConfig`; a missing or unknown key is one error."""
    try:
        return RobotConfig.from_dict(section_dict(cfg, "robot", where))
    except ValueError as exc:
        raise QuadtravError(f"{where}: robot", str(exc)) from exc


def section_dict(cfg, key: str, where: Path) -> dict:
    from omegaconf import OmegaConf

    if key not in cfg:
        raise QuadtravError(f"{where}: {key}", "section missing")
    return OmegaConf.to_container(cfg[key], resolve=True)


def summarise(members: dict[str, list[str]], out_dir: Path, wall: dict[str, float],
              elapsed: float) -> dict:
    """Per set: trials, samples, end reasons, simulated seconds, stance QPs and their
    failures; and this run's wall time."""
    per_map = {}
    for name in {n for names in members.values() for n in names}:
        rollouts = TerrainRollouts.load(out_dir / f"{name}{SUFFIX}")
        per_map[name] = (rollouts.n_trials, rollouts.n_samples, rollouts.end_counts(),
                         float(rollouts.end_time.sum()),
                         (int(rollouts.meta.get("mpc_solves", 0)),
                          int(rollouts.meta.get("mpc_failures", 0))))
    sets = {}
    for set_name, names in members.items():
        ends: Counter[str] = Counter({reason: 0 for reason in END_REASONS})
        for name in names:
            ends.update(per_map[name][2])
        sets[set_name] = {
            "terrains": len(names),
            "trials": sum(per_map[n][0] for n in names),
            "samples": sum(per_map[n][1] for n in names),
            "simulated_s": round(sum(per_map[n][3] for n in names), 1),
            "wall_s": round(sum(wall.get(n, 0.0) for n in names), 1),
            "end_reasons": dict(ends),
            **qp_report(per_map[n][4] for n in names),
        }
    return {
        "sets": sets,
        "samples": sum(v[1] for v in per_map.values()),
        "simulated_s": round(sum(v[3] for v in per_map.values()), 1),
        "wall_s": round(elapsed, 1),
        "terrains_walked": len(wall),
        **qp_report(v[4] for v in per_map.values()),
    }


def qp_report(counts: Iterable[tuple[int, int]]) -> dict:
    """The stance QPs solved over some maps' kept trials, how many found no solution (the
    robot then held its last forces), and that share (None with no QP: a virtual-model
    stance solves none)."""
    pairs = list(counts)
    solves, failures = sum(c[0] for c in pairs), sum(c[1] for c in pairs)
    return {"mpc_solves": solves, "mpc_failures": failures,
            "mpc_failure_share": round(failures / solves, 6) if solves else None}


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.rollouts", __doc__, "rollouts.trials_per_map=4", run, argv)
