"""The sample site's GeoTIFF: the same file on every run, imported with its cell size and
place, and holding what the docs say (a boulder band with one gap, low steps)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from quadtrav.heightmap import Heightmap
from quadtrav.terrain.sample_site import (
    BOULDER_BAND_X,
    BOULDER_GAP_Y,
    CELL_M,
    EPSG,
    SOUTH_WEST,
    site_heights,
)

from ..conftest import assert_one_line_error, run_module


def test_the_sample_dem_imports_in_place_and_is_the_same_every_time(tmp_path: Path):
    for name in ("a.tif", "b.tif"):
        result = run_module("quadtrav.cli", "sample-dem", str(tmp_path / name), cwd=tmp_path)
        assert result.returncode == 0, result.stderr
    assert (tmp_path / "a.tif").read_bytes() == (tmp_path / "b.tif").read_bytes()
    result = run_module("quadtrav.cli", "import-heightmap", str(tmp_path / "a.tif"), "--out",
                        str(tmp_path / "site.npz"), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    heightmap = Heightmap.load(tmp_path / "site.npz")
    assert heightmap.resolution == CELL_M and heightmap.shape == site_heights().shape
    np.testing.assert_allclose(heightmap.heights, site_heights(), atol=1e-4)  # float32
    where = heightmap.meta["georeference"]
    assert where["epsg"] == EPSG
    assert (where["origin_x"], where["origin_y"]) == (SOUTH_WEST[0] + CELL_M / 2,
                                                      SOUTH_WEST[1] + CELL_M / 2)


def test_the_boulder_band_is_closed_but_for_its_gap():
    heights = site_heights()
    row_y = (np.arange(heights.shape[0]) + 0.5) * CELL_M
    band = slice(round(BOULDER_BAND_X[0] / CELL_M), round(BOULDER_BAND_X[1] / CELL_M))
    step = np.abs(np.diff(heights[:, band], axis=1)).max(axis=1)  # steepest cell to cell, m
    gap = (row_y > BOULDER_GAP_Y[0]) & (row_y < BOULDER_GAP_Y[1])
    assert step[gap].max() < 0.04  # the gap: the rolling hillside and its roughness alone
    assert (step[~gap] > 0.05).mean() > 0.8  # elsewhere a boulder's flank in most rows


def test_a_name_that_is_not_a_geotiff_is_one_line_and_exit_2(tmp_path: Path):
    result = run_module("quadtrav.cli", "sample-dem", str(tmp_path / "site.png"), cwd=tmp_path)
    assert result.returncode == 2
    assert_one_line_error(result, "site.png", ".tif")
    assert not list(tmp_path.iterdir())
