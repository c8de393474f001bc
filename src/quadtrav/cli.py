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
    """Compose conf/ into params.yaml (what `dvc repro` reads)."""
    from quadtrav.config import write_params

    try:
        path = write_params(overrides or [])
    except QuadtravError as error:
        fail(error)
    typer.echo(f"wrote {path}")


@app.command("import-heightmap")
def import_heightmap(
    file: Annotated[Path, typer.Argument(help="8/16-bit grayscale PNG, .npy or .npz")],
    resolution: Annotated[float, typer.Option(help="metres per pixel (sample spacing)")],
    out: Annotated[Path, typer.Option(help="output heightmap, a .npz file")],
    height_range: Annotated[float | None, typer.Option(
        help="metres from black to white (PNG, required); for arrays, rescale to 0..this")] = None,
    name: Annotated[str | None, typer.Option(help="map name (default: output file stem)")] = None,
) -> None:
    """Turn a grayscale PNG or a numpy array into a quadtrav heightmap."""
    from quadtrav.terrain.importer import import_to

    try:
        heightmap = import_to(file, out, resolution, height_range, name)
    except QuadtravError as error:
        fail(error)
    ny, nx = heightmap.shape
    width, depth = heightmap.extent
    low, high = float(heightmap.heights.min()), float(heightmap.heights.max())
    typer.echo(f"wrote {out}: {nx} x {ny} samples, {width:g} x {depth:g} m, "
               f"heights {low:.3f}..{high:.3f} m")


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
    """Re-simulate one recorded trial and render it offscreen (EGL or OSMesa)."""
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


if __name__ == "__main__":
    app()
