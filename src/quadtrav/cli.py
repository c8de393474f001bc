"""The ``quadtrav`` command: user-facing utilities beside the DVC stages."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from quadtrav.errors import QuadtravError, fail

app = typer.Typer(
    help="quadtrav: learned terrain traversability for legged robots.",
    no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False,
)


@app.command()
def params(
    overrides: Annotated[list[str] | None, typer.Argument(
        help="Hydra overrides, e.g. terrain=small or terrain.size_m=8")] = None,
) -> None:
    """Compose conf/ into params.yaml (what `dvc repro` reads).

    Example: quadtrav params terrain=small (then dvc repro)."""
    from quadtrav.config import write_params

    try:
        path = write_params(overrides or [])
    except QuadtravError as error:
        fail(error)
    typer.echo(f"wrote {path}")


@app.command("import-heightmap")
def import_heightmap(
    file: Annotated[Path, typer.Argument(
        help="8/16-bit grayscale PNG, .npy, .npz, or a GeoTIFF elevation model (.tif)")],
    out: Annotated[Path, typer.Option(help="output heightmap, a .npz file")],
    resolution: Annotated[float | None, typer.Option(
        help="metres per pixel (sample spacing); a GeoTIFF gives its own")] = None,
    height_range: Annotated[float | None, typer.Option(
        help="metres from black to white (PNG, required); for arrays, rescale to 0..this")] = None,
    name: Annotated[str | None, typer.Option(help="map name (default: output file stem)")] = None,
) -> None:
    """Turn a grayscale PNG, a numpy array or a GeoTIFF DEM into a quadtrav heightmap.

    Example: quadtrav import-heightmap quarry.png --resolution 0.05 --height-range 2 --out
    data/own/quarry.npz, or quadtrav import-heightmap dem.tif --out data/own/dem.npz"""
    from quadtrav.terrain.importer import import_to

    try:
        heightmap = import_to(file, out, resolution, height_range, name)
    except QuadtravError as error:
        fail(error)
    ny, nx = heightmap.shape
    width, depth = heightmap.extent
    low, high = float(heightmap.heights.min()), float(heightmap.heights.max())
    where = heightmap.meta.get("georeference")
    placed = (f", sample (0, 0) at {where['origin_x']:.2f}, {where['origin_y']:.2f} in "
              f"EPSG:{where['epsg']}" if where and where.get("epsg") else
              ", georeferenced" if where else "")
    typer.echo(f"wrote {out}: {nx} x {ny} samples at {heightmap.resolution:g} m, "
               f"{width:g} x {depth:g} m, heights {low:.3f}..{high:.3f} m{placed}")


@app.command("sample-dem")
def sample_dem(
    out: Annotated[Path, typer.Argument(help="the GeoTIFF to write (.tif)")],
) -> None:
    """Write a sample site's elevation model, a GeoTIFF in UTM 32N at 5 cm, to try the
    commands for your own terrain on (boulders with one gap, low steps, a hillside).

    Example: quadtrav sample-dem data/own/site.tif"""
    from quadtrav.terrain.geotiff import SUFFIXES
    from quadtrav.terrain.sample_site import CELL_M, EPSG, write_sample_site

    if out.suffix.lower() not in SUFFIXES:
        fail(QuadtravError(out, f"a GeoTIFF is written, so the name must end in "
                                f"{' or '.join(SUFFIXES)}"))
    columns, rows = write_sample_site(out)
    typer.echo(f"wrote {out}: {columns} x {rows} cells of {CELL_M:g} m in EPSG:{EPSG}")


@app.command("render-trial")
def render_trial(
    rollout: Annotated[Path, typer.Argument(help="a trajectory file, data/rollouts/<map>.npz")],
    trial: Annotated[int, typer.Option(help="trial index within the file")] = 0,
    out: Annotated[Path, typer.Option(help="an animated .gif, or a folder for PNG frames")] = Path(
        "reports/render/trial.gif"),
    params: Annotated[Path, typer.Option(help="config the rollouts were made with")] = Path(
        "params.yaml"),
    terrains: Annotated[Path, typer.Option(help="terrain stage output")] = Path("data/terrains"),
    width: int = 640,
    height: int = 480,
    every: Annotated[int, typer.Option(help="keep every n-th recorded sample as a frame")] = 2,
) -> None:
    """Re-simulate one recorded trial and render it offscreen (EGL or OSMesa).

    Example: quadtrav render-trial data/rollouts/test-002-stairs.npz --trial 3 --out
    reports/render/stairs.gif"""
    from quadtrav.rollouts.render import select_backend

    try:
        select_backend()  # before anything imports mujoco
    except QuadtravError as error:
        fail(error)

    from quadtrav.config import load_params
    from quadtrav.rollouts.records import TerrainRollouts
    from quadtrav.rollouts.render import render_trial as render
    from quadtrav.rollouts.stage import heightmap_file_of, section_dict

    try:
        cfg = load_params(params)
        heightmap_file = heightmap_file_of(TerrainRollouts.load(rollout).meta, terrains)
        result = render(rollout, heightmap_file, trial, out, section_dict(cfg, "robot", params),
                        section_dict(cfg, "rollouts", params), width, height, every)
    except QuadtravError as error:
        fail(error)
    typer.echo(f"wrote {result.frames} frames to {result.out} (MUJOCO_GL={result.backend}); "
               f"largest deviation from the recorded base path {result.max_deviation_m:.4f} m")


@app.command("traversability-map")
def traversability_map_command(
    heightmap_file: Annotated[Path, typer.Argument(
        metavar="HEIGHTMAP", help="a heightmap .npz, e.g. data/terrains/test/<map>.npz")],
    checkpoint: Annotated[Path, typer.Option(help="a trained CNN, data/models/<name>/best.ckpt")],
    headings: Annotated[int, typer.Option(min=1, help="equally spaced headings per cell")] = 32,
    stride: Annotated[int, typer.Option(
        min=1, help="keep every n-th point of each heading's lattice (1: every point, at the "
                    "patch's sample spacing)")] = 1,
    margin_m: Annotated[float, typer.Option(min=0.0, help="skip poses this close to the edge")
                        ] = 0.0,
    method: Annotated[str, typer.Option(
        help="auto: one dense pass per heading for a zero-sum CNN; patches: the reference, "
             "every patch cut and classified")] = "auto",
    out: Annotated[Path, typer.Option(help="folder for <heightmap stem>.npz and .png")] = Path(
        "reports/traversability"),
    dataset: Annotated[Path | None, typer.Option(
        help="ground truth: a dataset file (data/datasets/<set>.npz) holding this terrain")
                       ] = None,
    rollouts: Annotated[Path | None, typer.Option(
        help="ground truth: this terrain's rollouts (data/rollouts/<map>.npz), labeled with "
             "params' dataset.label")] = None,
    flat_advancement_m: Annotated[float | None, typer.Option(
        help="flat-ground advancement for labeling --rollouts (default: reports/dataset.json)")
                                  ] = None,
    params: Annotated[Path, typer.Option(
        help="config for the patch geometry (dataset.patch) and labels")
                      ] = Path("params.yaml"),
    progress: Annotated[bool, typer.Option(help="show a progress bar")] = True,
    map_format: Annotated[str, typer.Option(
        "--format", help="npz (this package's), nav2 (PGM + YAML), grid_map (a GridMap "
                         "message's YAML) or geotiff")] = "npz",
    per_heading: Annotated[bool, typer.Option(
        help="nav2, grid_map, geotiff: one layer per heading beside the worst heading's")
                           ] = False,
) -> None:
    """Map a CNN's P(traversable) over a heightmap, at every lattice point and heading.

    Example: quadtrav traversability-map data/own/quarry.npz --checkpoint
    data/models/improved/best.ckpt --out reports/quarry --format nav2"""
    import time

    from quadtrav.config import load_params, section
    from quadtrav.dataset.config import DatasetConfig
    from quadtrav.export.maps import FORMATS, write_map
    from quadtrav.figures import save_png
    from quadtrav.heightmap import Heightmap

    try:
        if map_format not in FORMATS:
            raise QuadtravError("--format", f"{map_format!r} is none of {', '.join(FORMATS)}")
        heightmap = Heightmap.load(heightmap_file)
        from quadtrav.evaluate.classifiers import CNNClassifier, check_geometry
        from quadtrav.maps.compute import traversability_map
        from quadtrav.maps.figure import map_figure

        classifier = CNNClassifier.from_checkpoint(checkpoint)
        patch_cfg = section(load_params(params), "dataset", DatasetConfig, params).patch
        check_geometry(classifier, patch_cfg, checkpoint, f"{params}: dataset.patch")
        truth = _map_truth(heightmap, heightmap_file, dataset, rollouts, flat_advancement_m,
                           params)
        started = time.perf_counter()
        try:
            tmap = traversability_map(heightmap, classifier, patch_cfg, headings, stride,
                                      margin_m, method, progress=progress)
        except ValueError as exc:
            raise QuadtravError(heightmap_file, str(exc)) from exc
        seconds = time.perf_counter() - started
        tmap.meta["checkpoint"] = str(checkpoint)
        written = write_map(tmap, heightmap, out, heightmap_file.stem, map_format,
                            per_heading)
        png = save_png(map_figure(heightmap, [tmap], truth), out / f"{heightmap_file.stem}.png")
    except QuadtravError as error:
        fail(error)
    import numpy as np

    poses = int(np.isfinite(tmap.prob).sum())
    files = ", ".join(str(path) for path in written)
    typer.echo(f"wrote {files} and {png}: {classifier.name} at {poses:,} poses ({headings} "
               f"headings, {tmap.meta['method']} path), {100 * tmap.traversable_share():.1f}% "
               f"of the region traversable in every heading (P >= 0.5), mapped in "
               f"{seconds:.1f} s")


def _map_truth(heightmap, heightmap_file: Path, dataset: Path | None, rollouts: Path | None,
               flat_advancement_m: float | None, params: Path):
    """Ground truth for the map figure: this terrain's labeled samples, or None."""
    import json

    from quadtrav.config import load_params, section
    from quadtrav.dataset.config import DatasetConfig
    from quadtrav.dataset.records import PatchSet
    from quadtrav.maps.figure import truth_from_dataset, truth_from_rollouts
    from quadtrav.rollouts.config import RolloutsConfig
    from quadtrav.rollouts.records import TerrainRollouts

    name = str(heightmap.meta.get("name") or heightmap_file.stem)
    if dataset is not None and rollouts is not None:
        raise QuadtravError("--dataset/--rollouts", "give one source of ground truth, not both")
    if dataset is not None:
        return truth_from_dataset(PatchSet.load(dataset), name, dataset)
    if rollouts is None:
        return None
    records = TerrainRollouts.load(rollouts)
    if records.meta.get("map", name) != name:
        raise QuadtravError(rollouts, f"holds rollouts of '{records.meta.get('map')}', "
                            f"not of '{name}'")
    cfg = load_params(params)
    label_cfg = section(cfg, "dataset", DatasetConfig, params).label
    record_hz = section(cfg, "rollouts", RolloutsConfig, params).record_hz
    if flat_advancement_m is None:
        report = Path("reports/dataset.json")
        try:
            flat_advancement_m = float(
                json.loads(report.read_text())["calibration"]["flat_advancement_m"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise QuadtravError(report, "no flat-ground calibration to label --rollouts with "
                                "(run the dataset stage, or give --flat-advancement-m)") from exc
    return truth_from_rollouts(records, label_cfg, flat_advancement_m, record_hz)


@app.command("evaluate-heightmap")
def evaluate_heightmap(
    files: Annotated[list[Path], typer.Argument(
        metavar="FILE...", help="heightmaps (.npz), e.g. made by `quadtrav import-heightmap`")],
    out: Annotated[Path, typer.Option(help="folder for one <heightmap name>/ folder each")
                   ] = Path("reports/heightmaps"),
    params: Annotated[Path, typer.Option(help="config: robot, rollouts, dataset, evaluate")
                      ] = Path("params.yaml"),
    model: Annotated[list[str] | None, typer.Option(
        "--model", help="a model of models.* to evaluate besides the geometric baseline "
                        "(repeat for several; default: evaluate.models)")] = None,
    overrides: Annotated[list[str] | None, typer.Option(
        "--set", metavar="KEY=VALUE", help="config override, repeatable, e.g. "
                                           "--set rollouts.trials_per_map=4")] = None,
    progress: Annotated[bool, typer.Option(help="show progress lines and bars")] = True,
) -> None:
    """Any heightmap, end to end: rollouts, labels, metrics and maps of every classifier.

    Example: quadtrav evaluate-heightmap data/own/quarry.npz --out reports/heightmaps"""
    from quadtrav.evaluate.heightmap_eval import evaluate_heightmaps, summary_lines

    try:
        reports = evaluate_heightmaps(files, out, params, overrides or [], model or None,
                                      progress)
    except QuadtravError as error:
        fail(error)
    for line in summary_lines(reports, out):
        typer.echo(line)


@app.command()
def cluster(
    system: Annotated[str, typer.Argument(help="the batch system: slurm or pbs")],
    jobs: Annotated[int, typer.Option(help="batch jobs to submit")] = 4,
    cores: Annotated[int, typer.Option(help="cores per job: one worker process each")] = 16,
    memory: Annotated[str, typer.Option(help="memory per job")] = "32GB",
    walltime: Annotated[str, typer.Option(help="each job's time limit")] = "04:00:00",
    queue: Annotated[str | None, typer.Option(help="the partition or queue")] = None,
    account: Annotated[str | None, typer.Option(help="the account to charge")] = None,
    show_script: Annotated[bool, typer.Option(
        "--show-script", help="print the job script and submit nothing")] = False,
) -> None:
    """Start Dask workers on SLURM or PBS and print the address for `dvc repro`.

    Example: quadtrav cluster slurm --jobs 10 --queue cpu, then in another shell
    DASK_SCHEDULER_ADDRESS=<address> dvc repro. Ctrl-C ends the jobs."""
    import time

    from quadtrav.cluster import job_queue_cluster

    try:
        batch = job_queue_cluster(system, cores, memory, walltime, queue, account)
    except QuadtravError as error:
        fail(error)
    with batch:
        if show_script:
            typer.echo(batch.job_script())
            return
        batch.scale(jobs=jobs)
        typer.echo(f"submitted {jobs} {system} jobs of {cores} workers; scheduler at "
                   f"{batch.scheduler_address}, dashboard {batch.dashboard_link}")
        typer.echo(f"run the pipeline on it: DASK_SCHEDULER_ADDRESS={batch.scheduler_address} "
                   "dvc repro   (Ctrl-C here ends the jobs)")
        try:
            while True:
                time.sleep(60)
        except KeyboardInterrupt:
            typer.echo("cluster: ending the jobs")


@app.command("export-model")
def export_model(
    checkpoint: Annotated[Path, typer.Argument(
        metavar="CKPT", help="a trained CNN, data/models/<name>/best.ckpt")],
    out: Annotated[Path, typer.Option(help="the ONNX file to write (.onnx)")],
    calibration: Annotated[Path | None, typer.Option(
        help="the calibrate stage's file; its map for this model goes into the metadata "
             "[default: data/calibration/calibration.json when it exists]")] = None,
    metadata_json: Annotated[Path | None, typer.Option(
        help="also write the file's metadata (parity included) as JSON here")] = None,
) -> None:
    """The CNN as ONNX: input 'heights' (N, P, P) metres, output 'p_traversable' (N,), the
    patch geometry, heading convention, training set and calibration as metadata; checked
    against the package on onnxruntime before it is written.

    Example: quadtrav export-model data/models/improved/best.ckpt --out improved.onnx"""
    from quadtrav.evaluate.calibration import CALIBRATION_FILE
    from quadtrav.export.model import export_onnx

    if calibration is None and CALIBRATION_FILE.is_file():
        calibration = CALIBRATION_FILE
    try:
        exported = export_onnx(checkpoint, out, calibration)
    except QuadtravError as error:
        fail(error)
    meta = exported.metadata
    typer.echo(f"wrote {out}: {meta['model']} (trained on {meta['train_set']}), input "
               f"'heights' (N, {meta['patch_size']}, {meta['patch_size']}), "
               f"{'calibrated' if exported.calibrated else 'no calibration'}; onnxruntime "
               f"matches the package within {exported.parity_max_abs_diff:.2g}")
    if metadata_json is not None:
        from quadtrav.atomic import write_json

        write_json(metadata_json, {"onnx": str(out), "bytes": out.stat().st_size, **meta})
        typer.echo(f"wrote {metadata_json}")


@app.command("plan")
def plan_command(
    heightmap_file: Annotated[Path, typer.Argument(
        metavar="HEIGHTMAP", help="a heightmap .npz (quadtrav import-heightmap makes one)")],
    start: Annotated[str, typer.Option(help="X,Y in metres (or X,Y,YAW_DEG; default: facing "
                                            "the goal)")],
    goal: Annotated[str, typer.Option(help="X,Y in metres")],
    source: Annotated[str, typer.Option(
        help="the map the planner reads: a checkpoint, 'geometric' or 'none' (the goal "
             "alone)")] = "data/models/improved/best.ckpt",
    out: Annotated[Path, typer.Option(help="folder for <stem>.json, .png (and .gif)")] = Path(
        "reports/plan"),
    params: Annotated[Path, typer.Option(help="config: robot, dwa, navigate, maps")] = Path(
        "params.yaml"),
    gif: Annotated[bool, typer.Option("--gif", help="also an animation of the walk")] = False,
) -> None:
    """Plan a route on any heightmap and walk it closed loop: the DWA planner on the
    classifier's map, the simulated robot following it.

    Example: quadtrav plan data/own/dem.npz --start 1,1 --goal 6,4 --gif"""
    from quadtrav.plan import parse_point, plan_route

    try:
        result = plan_route(heightmap_file, parse_point(start, "--start", with_yaw=True),
                            parse_point(goal, "--goal"), source, out, params, gif)
    except QuadtravError as error:
        fail(error)
    stem = heightmap_file.stem
    typer.echo(f"{stem}: {result['outcome']} after {result['time_s']:.1f} s and "
               f"{result['path_m']:.2f} m (straight line {result['straight_m']:.2f} m), "
               f"{result['source']} map; wrote {out / stem}.json, .png"
               + (", .gif" if gif else ""))


EXPERIMENT_KIND_TAG = "mlflow.experimentKind"
"""The MLflow UI's experiment type: "custom_model_development" opens an experiment on its
runs table (training curves, Compare), not on the GenAI views."""


@app.command()
def ui(
    port: Annotated[int, typer.Option(help="the port the UI listens on")] = 5000,
    experiment: Annotated[str, typer.Option(help="the experiment to open")] = "quadtrav",
    dry_run: Annotated[bool, typer.Option(
        "--dry-run", help="print the address and the command, start nothing")] = False,
) -> None:
    """The MLflow UI on this workspace's store, opened on the pipeline's runs.

    Example: quadtrav ui (what `make ui` runs), then open the address it prints."""
    import os
    import sys

    import mlflow
    from mlflow.tracking import MlflowClient

    from quadtrav.tracking import experiment_id_for, tracking_uri

    uri = tracking_uri()
    mlflow.set_tracking_uri(uri)
    experiment_id = experiment_id_for(experiment)
    MlflowClient().set_experiment_tag(experiment_id, EXPERIMENT_KIND_TAG,
                                      "custom_model_development")
    # MLflow from this interpreter: the environment need not be activated (on PATH)
    command = [sys.executable, "-m", "mlflow", "ui", "--backend-store-uri", uri,
               "--port", str(port)]
    # the runs table: the experiment's bare address opens MLflow's GenAI landing page
    typer.echo(f"MLflow UI on {uri}: open http://127.0.0.1:{port}/#/experiments/"
               f"{experiment_id}/runs (the {experiment} experiment; tick two runs and press "
               "Compare)")
    sys.stdout.flush()  # before exec replaces this process
    if dry_run:
        typer.echo(" ".join(command))
        return
    os.execv(sys.executable, command)


@app.command()
def docs(
    check: Annotated[bool, typer.Option(
        "--check", help="change nothing; exit 1 naming each page that differs")] = False,
) -> None:
    """Fill README.md's and docs/'s marked blocks from the committed reports.

    Example: quadtrav docs (after dvc repro), or quadtrav docs --check (as the tests do)."""
    from quadtrav.atomic import write_text
    from quadtrav.docs.render import render

    try:
        made = render(Path("."))
    except QuadtravError as error:
        fail(error)
    stale = [page for page, text in made.items() if page.read_text() != text]
    if check:
        for page in stale:
            typer.echo(f"{page}: differs from its reports (run `quadtrav docs`)", err=True)
        raise typer.Exit(1 if stale else 0)
    for page in stale:
        write_text(page, made[page])
    typer.echo(f"docs: {len(made)} pages, {len(stale)} rewritten from reports/")


@app.command("stage-times")
def stage_times(
    since: Annotated[str | None, typer.Option(
        help="count runs started at or after this UTC time, e.g. 2026-12-16T19:40 "
             "(default: the latest terrain run's start)")] = None,
    cells: Annotated[bool, typer.Option(
        help="one row per ablation cell instead of one for the grid")] = False,
    experiment: Annotated[str, typer.Option(help="the MLflow experiment")] = "quadtrav",
    json_out: Annotated[Path | None, typer.Option(
        "--json", help="also write the rows to this file (reports/stage_times.json: what "
                       "the docs' table is rendered from)")] = None,
    note: Annotated[str, typer.Option(
        help="with --json: how the run was made, e.g. 'from scratch, idle machine'")] = "",
    commit: Annotated[str | None, typer.Option(
        help="with --json: the commit the runs ran (default: the checked-out one)")] = None,
) -> None:
    """Each stage's wall time in the latest `dvc repro`, read from the MLflow runs.

    Example: quadtrav stage-times --json reports/stage_times.json --note 'from scratch'
    """
    from datetime import UTC, datetime

    from quadtrav.atomic import write_json
    from quadtrav.stage_times import finished_runs, table, to_json
    from quadtrav.stage_times import stage_times as times
    from quadtrav.tracking import git_commit

    since_ms = None
    if since is not None:
        try:
            moment = datetime.fromisoformat(since)
        except ValueError:
            fail(QuadtravError("--since", f"not an ISO time: {since!r}"))
        if moment.tzinfo is None:
            moment = moment.replace(tzinfo=UTC)
        since_ms = int(moment.timestamp() * 1000)
    try:
        rows = times(finished_runs(experiment), since_ms)
    except QuadtravError as error:
        fail(error)
    typer.echo(table(rows, grouped=not cells))
    if json_out is not None:
        write_json(json_out, to_json(rows, commit or git_commit(), note))
        typer.echo(f"wrote {json_out}")


if __name__ == "__main__":
    app()
