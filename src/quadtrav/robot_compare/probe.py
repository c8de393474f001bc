"""The approach probe of one compared robot: the ceiling stage's walks toward sampled poses of
the set (:mod:`quadtrav.ceiling`), walked by this robot on its own terrains and scored from
its own labeled patches, with the ceiling stage's estimates.

The poses are drawn as the ceiling stage draws them (``ceiling.poses`` split evenly over the
families, seeded by ``ceiling.seed`` and the set's place in ``ceiling.sets``), and each pose
is walked ``ceiling.repeats`` times from ``ceiling.approach_m`` behind it, so the blind
robot's probe on the pipeline's terrains is the ceiling stage's own for that set. What it
measures is what the ceiling stage measures, the ceiling of **nominal approaches to
reachable poses**, here for each robot; no classifier is scored (the CNNs learn one robot's
labels). Each terrain's walks are kept under the ceiling stage's key, so a rerun resumes.
"""

from __future__ import annotations

import time
import zlib
from concurrent.futures import as_completed
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig
from tqdm import tqdm

from quadtrav.atomic import write_json
from quadtrav.ceiling.config import ceiling_config
from quadtrav.ceiling.stage import (
    WALKS_MODULE,
    _probe,
    gaps_over_terrains,
    group_report,
    kept,
    pose_outcomes,
    sample_poses,
)
from quadtrav.config import section
from quadtrav.dataset.config import DatasetConfig
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.stage import load_set
from quadtrav.fingerprint import code_sha256, file_sha256, fingerprint
from quadtrav.heightmap import Heightmap
from quadtrav.parallel import available_cores, worker_pool
from quadtrav.rollouts.config import RolloutsConfig
from quadtrav.rollouts.stage import robot_config, terrains_of

THRESHOLD = 0.5
"""Only the always-traversable reference is scored, for which any threshold is the same."""


def probe(loaded: DictConfig, params: Path, set_name: str, terrain_dir: Path,
          dataset_dir: Path, out_dir: Path, report_file: Path) -> dict[str, Any]:
    """Walk the probe of ``set_name`` for the robot of ``loaded`` (this robot's config), on
    the terrains of ``terrain_dir`` and the patches of ``dataset_dir``; write its figures to
    ``report_file`` and return them: the ceiling with its terrain-bootstrap interval, the
    probe's d, the poses reached, the probe's traversable share, and per family."""
    began = time.perf_counter()
    cfg = ceiling_config(loaded, params)
    rollouts = section(loaded, "rollouts", RolloutsConfig, where=params)
    robot = robot_config(loaded, params)
    dataset = section(loaded, "dataset", DatasetConfig, where=params)
    _, heightmap_files = terrains_of([set_name], terrain_dir)
    set_file = dataset_dir / f"{set_name}.npz"
    patch_set = load_set(set_file)
    calibration = patch_set.meta.get("calibration", {})
    if "flat_advancement_m" not in calibration or "label" not in patch_set.meta:
        raise QuadtravError(set_file, "has no label settings or flat-ground calibration in its "
                                      "meta (rebuild it with the dataset stage)")
    names = patch_set.meta["terrains"]
    heightmaps = {name: Heightmap.load(heightmap_files[name]) for name in names}
    index = cfg.sets.index(set_name) if set_name in cfg.sets else len(cfg.sets)
    rows = sample_poses(patch_set, heightmaps, cfg, rollouts.start_margin_m, [cfg.seed, index])
    code = code_sha256(WALKS_MODULE)
    jobs, results = [], {}
    for t, name in enumerate(names):
        mine = rows[patch_set.terrain[rows] == t]
        if not len(mine):
            continue
        job = {"set": set_name, "name": name, "heightmap": str(heightmap_files[name]),
               "robot": robot.to_dict(), "rollouts": asdict(rollouts),
               "targets": patch_set.pose[mine].astype(np.float64).tolist(),
               "repeats": cfg.repeats, "approach_m": cfg.approach_m,
               "max_duration_s": cfg.max_duration_s, "label": dict(patch_set.meta["label"]),
               "flat_m": float(calibration["flat_advancement_m"]),
               "same_patch": asdict(dataset.same_patch),
               "seed": [cfg.seed, zlib.crc32(name.encode())],
               "out": str(out_dir / set_name / f"{name}.npz")}
        job["key"] = fingerprint({**{k: v for k, v in job.items() if k != "out"},
                                  "heightmap": file_sha256(heightmap_files[name]),
                                  "code": code})
        arrays = kept(Path(job["out"]), job["key"])
        if arrays is None:
            jobs.append(job)
        else:
            results[name] = arrays
    workers = min(cfg.workers or available_cores(), max(len(jobs), 1))
    print(f"probe: {len(rows)} poses on {len(jobs) + len(results)} terrains of {set_name}, "
          f"{cfg.repeats} walks each; {len(results)} terrains done before, {len(jobs)} to walk "
          f"on {workers} process(es)", flush=True)
    simulated = 0.0
    if jobs:
        with worker_pool(workers) as pool, tqdm(total=len(jobs), unit="terrain",
                                                desc="probe") as bar:
            for future in as_completed([pool.submit(_probe, job) for job in jobs]):
                _, name, arrays, seconds = future.result()
                results[name] = arrays
                simulated += seconds
                bar.update()
    s, n, attempts = (np.zeros(len(rows), np.int64) for _ in range(3))
    for t, name in enumerate(names):
        where = np.flatnonzero(patch_set.terrain[rows] == t)
        if len(where):
            out = pose_outcomes(results[name], len(where))
            s[where], n[where], attempts[where] = out["successes"], out["walks"], out["attempts"]
    labels, family_of = patch_set.label[rows], patch_set.family[rows]
    args = (cfg.repeats, THRESHOLD, cfg.bootstrap, cfg.seed)
    pooled = group_report(s, n, attempts, {}, labels, *args)
    paired = gaps_over_terrains(s, n, family_of, patch_set.terrain[rows], {}, THRESHOLD,
                                cfg.bootstrap, cfg.seed)

    def figures(entry: dict[str, Any]) -> dict[str, Any]:
        return {key: entry[key] for key in ("poses", "reached_poses", "reached", "d",
                                            "d_interval", "traversable_share",
                                            "dataset_traversable_share")}

    families = {}
    for f, family in enumerate(patch_set.meta["families"]):
        mask = family_of == f
        if mask.any():
            part = group_report(s[mask], n[mask], attempts[mask], {}, labels[mask], *args)
            families[family] = {"ceiling": part["ceiling"], **figures(part)}
    report = {"set": set_name, "measures": "the ceiling of nominal approaches to reachable "
                                           "poses", "repeats": cfg.repeats,
              "ceiling": paired["ceiling"], "ceiling_interval": paired["ceiling_interval"],
              **figures(pooled), "families": families, "simulated_s": round(simulated, 1),
              "wall_s": round(time.perf_counter() - began, 1)}
    write_json(report_file, report)
    return report
