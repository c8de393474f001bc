"""Traversability maps in nav2, grid_map and GeoTIFF form: each written, read back, and the
same values within its quantisation, at the same place."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rasterio
from rasterio.crs import CRS
from rasterio.transform import from_origin
from typer.testing import CliRunner

from quadtrav.cli import app
from quadtrav.export.maps import (
    grid_of,
    read_geotiff_map,
    read_grid_map,
    read_nav2,
    to_grid_map_index,
    write_geotiff_map,
    write_grid_map,
    write_nav2,
)
from quadtrav.heightmap import Heightmap
from quadtrav.maps.format import TraversabilityMap
from quadtrav.terrain.importer import import_heightmap
from tests.maps.test_compute import map_inputs, rough  # noqa: F401

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def tmap() -> TraversabilityMap:
    """A 4-heading grid map over 3 x 2 m at 0.1 m: P varying along x and y and by heading."""
    x, y = np.arange(0.5, 3.5, 0.1), np.arange(0.4, 2.4, 0.1)
    yaw = 2 * np.pi * np.arange(4) / 4
    gx, gy = np.meshgrid(x, y)
    prob = np.stack([np.clip(0.3 + 0.2 * gx - 0.1 * gy + 0.05 * k, 0, 1) for k in range(4)])
    return TraversabilityMap.grid(prob.astype(np.float32), x, y, yaw, "improved")


@pytest.fixture
def heightmap() -> Heightmap:
    heights = np.add.outer(np.linspace(0, 0.5, 31), np.linspace(0, 0.3, 41))  # 4 x 3 m
    return Heightmap(heights, 0.1, {"name": "ramp"})


def test_nav2_round_trip_within_one_grey_level(tmap, tmp_path):
    written = write_nav2(tmap, tmp_path, "ramp", per_heading=True)
    assert {p.name for p in written} >= {"ramp.yaml", "ramp.pgm", "ramp_03.yaml"}
    stored, spec = read_nav2(tmp_path / "ramp.yaml")
    assert np.abs(stored - grid_of(tmap).worst).max() <= 0.5 / 255 + 1e-7
    assert spec["resolution"] == pytest.approx(0.1) and spec["mode"] == "scale"
    assert spec["origin"] == pytest.approx([0.45, 0.35, 0.0])  # the lower-left corner
    assert spec["occupied_thresh"] == 0.5 and spec["negate"] == 0
    heading, _ = read_nav2(tmp_path / "ramp_01.yaml")
    assert np.abs(heading - tmap.prob[1]).max() <= 0.5 / 255 + 1e-7


def test_nav2_image_row_zero_is_the_far_y_edge(tmap, tmp_path):
    write_nav2(tmap, tmp_path, "ramp")
    raw = (tmp_path / "ramp.pgm").read_bytes()
    header, body = raw[:raw.index(b"255\n") + 4], raw[raw.index(b"255\n") + 4:]
    assert header == b"P5\n30 20\n255\n" and len(body) == 600
    top_left = body[0]  # row 0 of the image: the largest y, where P is lowest
    assert top_left == round(255 * float(grid_of(tmap).worst[-1, 0]))


def test_grid_map_round_trip_exact_with_its_index_convention(tmap, heightmap, tmp_path):
    (path,) = write_grid_map(tmap, heightmap, tmp_path, "ramp", per_heading=True)
    layers, info = read_grid_map(path)
    assert list(layers)[:2] == ["elevation", "traversability"] and len(layers) == 6
    np.testing.assert_array_equal(layers["traversability"], grid_of(tmap).worst)
    gy, gx = np.meshgrid(tmap.y, tmap.x, indexing="ij")
    np.testing.assert_allclose(layers["elevation"], heightmap.height_at(gx, gy), atol=1e-6)
    assert (info["length_x"], info["length_y"]) == pytest.approx((3.0, 2.0))
    assert (info["pose"]["position"]["x"], info["pose"]["position"]["y"]) == pytest.approx(
        (1.95, 1.35))
    # grid_map's index (0, 0) is the +x, +y corner; rows run along -x, columns along -y
    matrix = to_grid_map_index(layers["traversability"])
    assert matrix.shape == (30, 20)
    assert matrix[0, 0] == grid_of(tmap).worst[-1, -1]
    assert matrix[1, 0] == grid_of(tmap).worst[-1, -2]


def test_geotiff_round_trip_in_the_heightmaps_crs(tmap, heightmap, tmp_path):
    dem = tmp_path / "dem.tif"
    with rasterio.open(dem, "w", driver="GTiff", height=31, width=41, count=1,
                       dtype="float32", crs=CRS.from_epsg(32632),
                       transform=from_origin(500_000.0, 5_200_003.1, 0.1, 0.1)) as out:
        out.write(np.flipud(heightmap.heights), 1)
    placed = import_heightmap(dem, None)
    (path,) = write_geotiff_map(tmap, placed, tmp_path, "ramp", per_heading=True)
    bands, transform, crs = read_geotiff_map(path)
    assert crs == CRS.from_epsg(32632)
    np.testing.assert_array_equal(bands["traversability"], grid_of(tmap).worst)
    np.testing.assert_array_equal(bands["traversability_02"], tmap.prob[2])
    # the map's cell (0, 0), world (0.5, 0.4), lies where that ground lies in the DEM's CRS
    east, north = transform @ (0.5, bands["traversability"].shape[0] - 0.5)
    origin = placed.meta["georeference"]
    assert (east, north) == pytest.approx((origin["origin_x"] + 0.5, origin["origin_y"] + 0.4))


def test_geotiff_of_a_heightmap_without_georeference_is_in_local_metres(tmap, heightmap,
                                                                        tmp_path):
    (path,) = write_geotiff_map(tmap, heightmap, tmp_path, "ramp")
    bands, transform, crs = read_geotiff_map(path)
    assert crs is None and list(bands) == ["traversability"]
    assert transform @ (0, 0) == pytest.approx((0.45, 2.35))  # the north-west corner


@pytest.mark.parametrize("fmt", ["nav2", "grid_map", "geotiff"])
def test_the_command_writes_each_format(map_inputs, tmp_path, fmt):  # noqa: F811
    heightmap, checkpoint = map_inputs
    out = tmp_path / "out"
    result = CliRunner().invoke(app, [
        "traversability-map", str(heightmap), "--checkpoint", str(checkpoint),
        "--headings", "4", "--stride", "5", "--out", str(out), "--no-progress",
        "--params", str(ROOT / "params.yaml"), "--format", fmt])
    assert result.exit_code == 0, result.output
    expected = {"nav2": ["rough.yaml", "rough.pgm"], "grid_map": ["rough.grid_map.yaml"],
                "geotiff": ["rough.tif"]}[fmt]
    assert sorted(p.name for p in out.iterdir()) == sorted([*expected, "rough.png"])


def test_an_unknown_format_is_one_error_line(map_inputs, tmp_path):  # noqa: F811
    heightmap, checkpoint = map_inputs
    result = CliRunner().invoke(app, [
        "traversability-map", str(heightmap), "--checkpoint", str(checkpoint),
        "--out", str(tmp_path / "out"), "--format", "shapefile"])
    assert result.exit_code == 2
    assert "--format: 'shapefile' is none of npz, nav2, grid_map, geotiff" in result.stderr
