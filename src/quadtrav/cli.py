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


if __name__ == "__main__":
    app()
