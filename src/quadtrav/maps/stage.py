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
"""

from __future__ import annotations

import time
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
    labeled = {name: load_set(data_dir / f"{name}.npz") for name in sets}

    from quadtrav.figures import save_png
    from quadtrav.maps.figure import map_figure, truth_from_dataset

    code_sha = code_sha256(STAGE_MODULE)
    loaded_classifiers: dict[str, Any] = {}
    computed = kept = 0
    started = time.perf_counter()
    summary: dict[str, dict[str, float]] = {}
    for heightmap_file in tqdm(heightmap_files, desc="maps", unit="terrain"):
        heightmap = Heightmap.load(heightmap_file)
        maps: dict[str, TraversabilityMap] = {}
        missing: dict[str, str] = {}  # classifier name -> the fingerprint its map must carry
        for name, classifier_file in files.items():
            wanted = map_fingerprint(heightmap_file, classifier_file, patch, cfg.maps,
                                     code_sha)
            tmap = _kept(maps_dir / name / heightmap_file.name, wanted)
            if tmap is None:
                missing[name] = wanted
            else:
                maps[name] = tmap
        for name in missing:
            if name not in loaded_classifiers:
                loaded_classifiers[name] = load_classifier(name, files[name], patch)
        if missing:  # one pass over the terrain's patches for every classifier it lacks
            made = traversability_maps(heightmap, [loaded_classifiers[n] for n in missing],
                                       patch, cfg.maps.headings, cfg.maps.stride)
            for (name, wanted), tmap in zip(missing.items(), made, strict=True):
                tmap.meta.update({"fingerprint": wanted, "terrain": heightmap_file.stem})
                tmap.save(maps_dir / name / heightmap_file.name)
                maps[name] = tmap
        computed += len(missing)
        kept += len(files) - len(missing)
        maps = {name: maps[name] for name in files}  # the configured order, for the figure
        for name, tmap in maps.items():
            summary.setdefault(name, {})[heightmap_file.stem] = round(
                tmap.traversable_share(cfg.threshold), 4)
        name = set_of[heightmap_file]
        truth = truth_from_dataset(labeled[name], heightmap_file.stem,
                                   data_dir / f"{name}.npz")
        save_png(map_figure(heightmap, list(maps.values()), truth),
                 figures_dir / f"{heightmap_file.stem}.png", dpi=80)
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
    tqdm.write(f"maps: {computed} computed, {kept} kept, {removed} stale removed; "
               f"{len(heightmap_files)} terrains x {len(files)} classifiers in {seconds:.0f} s")
    return summary


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.maps", __doc__, "evaluate.maps.stride=10", run,
              argv)


if __name__ == "__main__":
    main()
