"""The ``terrain`` stage: generate every set's heightmaps, their index and figures.

    python -m quadtrav.terrain [--params params.yaml] [terrain.key=value ...]

Writes ``data/terrains/<set>/<map>.npz`` (one heightmap per file), ``data/terrains/
index.json`` (every map's spec and geometry), ``reports/terrain/<set>.png`` (overview
figures) and ``reports/terrain.json`` (DVC metrics: maps per set and family). The whole
tree is built beside the old one and swapped in at the end, so an interrupted or failed run
leaves the previous output as it was. The config is checked in full before anything is
generated. Parameters, timings and figures are logged to MLflow.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from collections import Counter
from pathlib import Path

from tqdm import tqdm

from quadtrav import tracking
from quadtrav.atomic import write_json
from quadtrav.config import as_dict, flatten, load_params, run_stage, section
from quadtrav.figures import save_png
from quadtrav.heightmap import SUFFIX, Heightmap
from quadtrav.terrain.figure import set_figure
from quadtrav.terrain.generate import MapSpec, TerrainConfig, generate_map, plan, validate
from quadtrav.terrain.metrics import describe

OUT_DIR = Path("data/terrains")
FIGURE_DIR = Path("reports/terrain")
METRICS_FILE = Path("reports/terrain.json")
INDEX_FILE = "index.json"


def run(params: Path, overrides: list[str], out_dir: Path = OUT_DIR,
        figure_dir: Path = FIGURE_DIR, metrics_file: Path = METRICS_FILE) -> dict:
    """Generate all sets; return the index that was written."""
    began = time.time()  # the stage's start, and its MLflow run's
    cfg = section(load_params(params, overrides), "terrain", TerrainConfig, where=params)
    catalog = validate(cfg, str(params))
    sets = plan(cfg)

    started = time.perf_counter()
    unique: dict[str, MapSpec] = {spec.name: spec for specs in sets.values() for spec in specs}
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}."))
    try:
        maps: dict[str, Heightmap] = {}
        for spec in tqdm(unique.values(), desc="terrain", unit="map"):
            maps[spec.name] = generate_map(spec, cfg, catalog)
        index: dict[str, list[dict]] = {}
        for set_name, specs in sets.items():
            index[set_name] = []
            for spec in specs:
                heightmap = maps[spec.name]
                heightmap.save(staging / set_name / f"{spec.name}{SUFFIX}")
                index[set_name].append({
                    "name": spec.name, "family": spec.family, "difficulty": spec.difficulty,
                    "seed": spec.seed, "file": f"{set_name}/{spec.name}{SUFFIX}",
                    **describe(heightmap.heights, heightmap.resolution),
                })
        write_json(staging / INDEX_FILE, index)
        generate_seconds = time.perf_counter() - started
        if out_dir.exists():
            shutil.rmtree(out_dir)
        staging.rename(out_dir)
    finally:
        shutil.rmtree(staging, ignore_errors=True)

    figures = {
        set_name: save_png(set_figure([maps[s.name] for s in specs], set_name),
                           figure_dir / f"{set_name}.png", dpi=80)
        for set_name, specs in sets.items()
    }
    summary = {
        set_name: {
            "maps": len(specs),
            "families": dict(sorted(Counter(s.family for s in specs).items())),
            "mean_difficulty": round(sum(s.difficulty for s in specs) / len(specs), 4),
        }
        for set_name, specs in sets.items()
    }
    write_json(metrics_file, summary)

    with tracking.start_run("terrain", params=flatten({"terrain": as_dict(cfg)}),
                            started=began):
        import mlflow

        mlflow.log_metrics({"generate_seconds": generate_seconds, "unique_maps": len(unique)})
        mlflow.log_metrics({f"{name}.maps": len(specs) for name, specs in sets.items()})
        for path in figures.values():
            mlflow.log_artifact(str(path), artifact_path="figures")
        mlflow.log_artifact(str(out_dir / INDEX_FILE))
    print(f"terrain: {len(unique)} maps in {generate_seconds:.1f} s -> {out_dir}/, "
          f"figures in {figure_dir}/")
    return index


def main(argv: list[str] | None = None) -> None:
    run_stage("python -m quadtrav.terrain", __doc__, "terrain.size_m=8", run, argv)
