"""The ``maps`` stage: every classifier's traversability map of every terrain of the test
set and of the set whose navigation episodes choose the planner's settings
(``navigate.tune.set``, val by default).

    python -m quadtrav.maps [--params params.yaml] [key=value ...]

For each heightmap of ``data/terrains/<set>/`` and each classifier (the
geometric baseline as the ``evaluate`` stage fitted it, ``data/evaluation/geometric.json``,
and every model of ``evaluate.models``), P(traversable) at every ``evaluate.maps.stride``-th
point of each of ``evaluate.maps.headings`` headings' lattices
(:func:`quadtrav.maps.compute.traversability_maps`: each heading resampled once per
terrain for every classifier, one dense pass per zero-sum CNN). Writes
``data/maps/<classifier>/<terrain>.npz`` (what the ``navigate`` stage plans on) and
``reports/maps/<terrain>.png``: the terrain beside each classifier's minimum over headings,
with the set's labeled rollout samples on top.

Each map records a fingerprint of what it was computed from (the heightmap's and the
classifier file's bytes, patch geometry, map settings, every module this command imports);
a map whose fingerprint matches is
kept, so an interrupted stage (``data/maps`` persists) resumes where it stopped.

Terrains are mapped one after another in this process (torch's threads use every core), or,
with a Dask scheduler configured (:func:`quadtrav.parallel.scheduler_address`), one job per
terrain on that cluster's workers.
"""

from __future__ import annotations

import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from quadtrav import tracking
from quadtrav.config import as_dict, flatten, load_params, run_stage, section
from quadtrav.dataset.config import DatasetConfig, PatchConfig
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.classifiers import classifier_files, load_classifier
from quadtrav.evaluate.config import MapsConfig, evaluate_config
from quadtrav.evaluate.stage import (
    DATA_DIR,
    EVAL_DIR,
    MODELS_DIR,
    load_set,
)
from quadtrav.fingerprint import code_sha256, file_sha256, fingerprint
from quadtrav.heightmap import SUFFIX, Heightmap
from quadtrav.maps.compute import traversability_maps
from quadtrav.maps.format import TraversabilityMap
from quadtrav.parallel import Interrupted, run_jobs, scheduler_address

STAGE_MODULE = "quadtrav.maps.stage"
"""The stage's command: every module it imports is in each map's fingerprint."""
TERRAINS_DIR = Path("data/terrains")
MAPS_DIR = Path("data/maps")
FIGURES_DIR = Path("reports/maps")


def mapped_sets(loaded: Any, test_set: str, where: Path | str) -> list[str]:
    """The test set, then ``navigate.tune.set`` where one is configured and differs (read
    from the composed config as it stands, so this stage's code does not import the
    navigate stage's)."""
    tune = loaded.get("navigate", {}).get("tune", {}).get("set")
    if tune is None:
        return [test_set]
    if not isinstance(tune, str) or not tune:
        raise QuadtravError(f"{where}: navigate.tune.set", f"must be a set name, got {tune!r}")
    return [test_set] if tune == test_set else [test_set, tune]


def map_fingerprint(heightmap_file: Path, classifier_file: Path, patch: PatchConfig,
                    maps: MapsConfig, code_sha: str) -> str:
    """What one map is computed from: the heightmap's and the classifier file's bytes, the
    patch geometry, the map settings and ``code_sha`` (this stage's code,
    :func:`quadtrav.fingerprint.code_sha256` of :data:`STAGE_MODULE`)."""
    return fingerprint({"heightmap": file_sha256(heightmap_file),
                        "classifier": file_sha256(classifier_file), "patch": as_dict(patch),
                        "headings": maps.headings, "stride": maps.stride, "code": code_sha})


def _kept(path: Path, wanted: str) -> TraversabilityMap | None:
    if not path.is_file():
        return None
    try:
        tmap = TraversabilityMap.load(path)
    except QuadtravError:
        return None
    return tmap if tmap.meta.get("fingerprint") == wanted else None


def remove_stale(maps_dir: Path, files: dict[str, Path], heightmap_files: list[Path]) -> int:
    """Delete maps of classifiers or terrains no longer configured (the folder persists
    between runs, so nothing else would)."""
    wanted = {(name, path.name) for name in files for path in heightmap_files}
    stale = [path for path in maps_dir.glob(f"*/*{SUFFIX}")
             if (path.parent.name, path.name) not in wanted]
    for path in stale:
        path.unlink()
    for folder in maps_dir.glob("*"):
        if folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
    return len(stale)


@dataclass(frozen=True)
class TerrainJob:
    """One terrain's maps, every configured classifier: what :func:`map_terrain` needs,
    with absolute paths (a cluster's workers run elsewhere, on a filesystem they share)."""

    heightmap_file: Path
    dataset_file: Path
    classifiers: tuple[tuple[str, Path], ...]
    patch: PatchConfig
    maps: MapsConfig
    threshold: float
    code_sha: str
    maps_dir: Path
    figure_file: Path


_LOADED: dict[tuple[str, ...], Any] = {}
"""What this process loaded, by what it was loaded from: classifiers and labeled sets are
read once per process, here or in a cluster's long-lived worker."""


def _classifier(name: str, file: Path, patch: PatchConfig) -> Any:
    key = ("classifier", name, file_sha256(file), fingerprint(as_dict(patch)))
    if key not in _LOADED:
        _LOADED[key] = load_classifier(name, file, patch)
    return _LOADED[key]


def labeled_set(dataset_file: Path) -> Any:
    """A set's labeled samples (:func:`quadtrav.evaluate.stage.load_set`: a missing or
    empty file is one error naming it), read once per process."""
    if not dataset_file.is_file():
        return load_set(dataset_file)  # raises, naming the file
    key = ("set", str(dataset_file), file_sha256(dataset_file))
    if key not in _LOADED:
        if len(_LOADED) > 16:  # a long-lived worker of many runs
            _LOADED.clear()
        _LOADED[key] = load_set(dataset_file)
    return _LOADED[key]


def _terrain_done(job: TerrainJob) -> bool:
    """Whether every map of the job's terrain is on disk with the fingerprint it needs."""
    return all(_kept(job.maps_dir / name / job.heightmap_file.name,
                     map_fingerprint(job.heightmap_file, classifier_file, job.patch, job.maps,
                                     job.code_sha)) is not None
               for name, classifier_file in job.classifiers)


def map_terrain(job: TerrainJob) -> tuple[str, int, dict[str, float]]:
    """Write one terrain's missing maps and its figure: the terrain's name, how many maps
    were computed, and each classifier's traversable share. A map whose fingerprint
    matches is kept."""
    heightmap = Heightmap.load(job.heightmap_file)
    maps: dict[str, TraversabilityMap] = {}
    missing: dict[str, str] = {}  # classifier name -> the fingerprint its map must carry
    for name, classifier_file in job.classifiers:
        wanted = map_fingerprint(job.heightmap_file, classifier_file, job.patch, job.maps,
                                 job.code_sha)
        tmap = _kept(job.maps_dir / name / job.heightmap_file.name, wanted)
        if tmap is None:
            missing[name] = wanted
        else:
            maps[name] = tmap
    if missing:  # one pass over the terrain's lattices for every classifier it lacks
        files = dict(job.classifiers)
        classifiers = [_classifier(name, files[name], job.patch) for name in missing]
        made = traversability_maps(heightmap, classifiers, job.patch, job.maps.headings,
                                   job.maps.stride)
        for (name, wanted), tmap in zip(missing.items(), made, strict=True):
            tmap.meta.update({"fingerprint": wanted, "terrain": job.heightmap_file.stem})
            tmap.save(job.maps_dir / name / job.heightmap_file.name)
            maps[name] = tmap
    maps = {name: maps[name] for name, _ in job.classifiers}  # the configured order
    shares = {name: round(tmap.traversable_share(job.threshold), 4)
              for name, tmap in maps.items()}

    from quadtrav.figures import save_png
    from quadtrav.maps.figure import map_figure, truth_from_dataset

    labeled = labeled_set(job.dataset_file)
    truth = truth_from_dataset(labeled, job.heightmap_file.stem, job.dataset_file)
    save_png(map_figure(heightmap, list(maps.values()), truth), job.figure_file, dpi=80)
    return job.heightmap_file.stem, len(missing), shares


def run(params: Path = Path("params.yaml"), overrides: list[str] | None = None,
        terrains_dir: Path = TERRAINS_DIR, data_dir: Path = DATA_DIR,
        models_dir: Path = MODELS_DIR, eval_dir: Path = EVAL_DIR, maps_dir: Path = MAPS_DIR,
        figures_dir: Path = FIGURES_DIR) -> dict[str, Any]:
    began = time.time()  # the stage's start, and its MLflow run's
    loaded = load_params(params, list(overrides or []))
    cfg = evaluate_config(loaded, params)
    patch = section(loaded, "dataset", DatasetConfig, params).patch
    heightmap_files, set_of = [], {}
    sets = mapped_sets(loaded, cfg.test_set, params)
    for name in sets:
        found = sorted((terrains_dir / name).glob(f"*{SUFFIX}"))
        if not found:
            raise QuadtravError(terrains_dir / name, "no heightmaps (run `dvc repro terrain`)")
        heightmap_files += found
        set_of.update({path: name for path in found})
    files = classifier_files(cfg.models, models_dir, eval_dir)
    for name in sets:  # a missing or empty set is named before any work
        labeled_set((data_dir / f"{name}.npz").resolve())

    code_sha = code_sha256(STAGE_MODULE)
    classifiers = tuple((name, path.resolve()) for name, path in files.items())
    jobs = [TerrainJob(path.resolve(), (data_dir / f"{set_of[path]}.npz").resolve(),
                       classifiers, patch, cfg.maps, cfg.threshold, code_sha,
                       maps_dir.resolve(), (figures_dir / f"{path.stem}.png").resolve())
            for path in heightmap_files]
    scheduler = scheduler_address()
    # locally in this process: the dense CNN passes use every core through torch's threads
    results = run_jobs(map_terrain, jobs, 1, scheduler) if scheduler else map(map_terrain, jobs)
    computed = 0
    started = time.perf_counter()
    summary: dict[str, dict[str, float]] = {}
    try:
        for terrain, made, shares in tqdm(results, total=len(jobs), desc="maps",
                                          unit="terrain"):
            computed += made
            for name, share in shares.items():
                summary.setdefault(name, {})[terrain] = share
    except Interrupted as stop:
        done = sum(_terrain_done(job) for job in jobs)  # on disk, the workers stopped
        print(f"maps: stopped by {signal.Signals(stop.signum).name} on {scheduler}: "
              f"{done} of {len(jobs)} terrains done and kept in {maps_dir}/; "
              "`dvc repro` resumes the rest", file=sys.stderr)
        raise SystemExit(128 + stop.signum) from None
    kept = len(jobs) * len(files) - computed
    summary = {name: dict(sorted(shares.items())) for name, shares in summary.items()}
    removed = remove_stale(maps_dir, files, heightmap_files)
    seconds = time.perf_counter() - started
    with tracking.start_run("maps", params=flatten({"maps": as_dict(cfg.maps),
                                                    "sets": ",".join(sets)}), started=began):
        import mlflow

        mlflow.log_metrics({"computed": computed, "kept": kept, "removed": removed,
                            "terrains": len(heightmap_files), "map_seconds": seconds})
        mlflow.log_metrics({f"{name}.traversable_share_mean":
                            sum(shares.values()) / len(shares)
                            for name, shares in summary.items()})
    where = f" on {scheduler}" if scheduler else ""
    tqdm.write(f"maps: {computed} computed, {kept} kept, {removed} stale removed; "
               f"{len(heightmap_files)} terrains x {len(files)} classifiers in "
               f"{seconds:.0f} s{where}")
    return summary


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.maps", __doc__, "evaluate.maps.stride=10", run,
              argv)


if __name__ == "__main__":
    main()
