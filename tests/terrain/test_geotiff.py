"""GeoTIFF elevation models in: heights, cell size and georeference read from the file;
non-metric, non-square, rotated or holed files refused with one line and no output."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rasterio
from rasterio.crs import CRS
from rasterio.transform import Affine, from_origin

from quadtrav.heightmap import Heightmap
from quadtrav.terrain.importer import import_heightmap

from ..conftest import assert_one_line_error, run_module

UTM32N = CRS.from_epsg(32632)
WEST, NORTH, CELL = 500_000.0, 5_200_000.0, 0.25


def write_dem(path: Path, heights: np.ndarray, transform: Affine = None, crs=UTM32N,
              nodata: float | None = None, dtype: str = "float32") -> Path:
    """A single-band GeoTIFF of ``heights`` (row 0 the north edge), deflate-compressed."""
    transform = transform or from_origin(WEST, NORTH, CELL, CELL)
    with rasterio.open(path, "w", driver="GTiff", height=heights.shape[0],
                       width=heights.shape[1], count=1, dtype=dtype, crs=crs,
                       transform=transform, nodata=nodata, compress="deflate") as dem:
        dem.write(heights.astype(dtype), 1)
    return path


def test_a_dem_imports_with_its_resolution_and_georeference(tmp_path: Path):
    rng = np.random.default_rng(2)
    heights = 312.0 + np.cumsum(rng.normal(0, 0.02, (30, 40)), axis=0)  # metres above sea
    dem = write_dem(tmp_path / "dem.tif", heights)
    result = run_module("quadtrav.cli", "import-heightmap", str(dem), "--out",
                        str(tmp_path / "dem.npz"), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "40 x 30 samples at 0.25 m" in result.stdout and "EPSG:32632" in result.stdout
    heightmap = Heightmap.load(tmp_path / "dem.npz")
    assert heightmap.resolution == CELL
    np.testing.assert_allclose(heightmap.heights, np.flipud(heights), atol=1e-4)
    where = heightmap.meta["georeference"]
    assert where["epsg"] == 32632 and CRS.from_wkt(where["crs_wkt"]) == UTM32N
    # sample (0, 0) is the south-west cell's centre
    assert (where["origin_x"], where["origin_y"]) == (WEST + CELL / 2,
                                                      NORTH - 30 * CELL + CELL / 2)


def test_a_south_up_file_keeps_its_rows(tmp_path: Path):
    heights = np.arange(12.0).reshape(4, 3)
    dem = write_dem(tmp_path / "up.tif", heights,
                    Affine(CELL, 0, WEST, 0, CELL, NORTH))  # row 0 the south edge
    heightmap = import_heightmap(dem, None)
    np.testing.assert_array_equal(heightmap.heights, heights)
    assert heightmap.meta["georeference"]["origin_y"] == NORTH + CELL / 2


def test_a_resolution_given_beside_the_file_must_agree(tmp_path: Path):
    dem = write_dem(tmp_path / "dem.tif", np.zeros((5, 5)))
    assert import_heightmap(dem, CELL).resolution == CELL
    with pytest.raises(Exception, match=r"--resolution: 0.5 m, but the file's cells are 0.25"):
        import_heightmap(dem, 0.5)


@pytest.mark.parametrize("kind", ["geographic", "feet", "no_crs", "not_square", "rotated",
                                  "nodata", "two_bands"])
def test_a_file_that_is_no_metric_square_grid_is_one_error_line(tmp_path: Path, kind):
    heights = np.full((6, 8), 100.0)
    dem = tmp_path / f"{kind}.tif"
    fragments = {
        "geographic": "is not projected", "feet": "not metres",
        "no_crs": "no coordinate reference system", "not_square": "cells are not square",
        "rotated": "rotated or sheared", "nodata": "2 nodata cell(s)",
        "two_bands": "holds 2 bands"}[kind]
    if kind == "geographic":
        write_dem(dem, heights, from_origin(8.5, 47.3, 1e-5, 1e-5), CRS.from_epsg(4326))
    elif kind == "feet":
        write_dem(dem, heights, crs=CRS.from_epsg(2229))  # California zone 5, US feet
    elif kind == "no_crs":
        write_dem(dem, heights, crs=None)
    elif kind == "not_square":
        write_dem(dem, heights, from_origin(WEST, NORTH, 0.25, 0.5))
    elif kind == "rotated":
        write_dem(dem, heights, Affine(0.2, 0.15, WEST, 0.15, -0.2, NORTH))
    elif kind == "nodata":
        heights[2, 3] = heights[4, 1] = -9999.0
        write_dem(dem, heights, nodata=-9999.0)
    else:
        with rasterio.open(dem, "w", driver="GTiff", height=6, width=8, count=2,
                           dtype="float32", crs=UTM32N,
                           transform=from_origin(WEST, NORTH, CELL, CELL)) as out:
            out.write(np.stack([heights, heights]).astype("float32"))
    result = run_module("quadtrav.cli", "import-heightmap", str(dem), "--out",
                        str(tmp_path / "out.npz"), cwd=tmp_path)
    assert result.returncode == 2
    assert_one_line_error(result, dem.name, fragments)
    assert not (tmp_path / "out.npz").exists()


def test_an_unreadable_tif_is_one_error_line(tmp_path: Path):
    (tmp_path / "notes.tif").write_text("not a tiff")
    result = run_module("quadtrav.cli", "import-heightmap", str(tmp_path / "notes.tif"),
                        "--out", str(tmp_path / "out.npz"), cwd=tmp_path)
    assert_one_line_error(result, "notes.tif", "cannot read GeoTIFF")
