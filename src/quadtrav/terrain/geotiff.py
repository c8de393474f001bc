"""Elevation models in GeoTIFF: heights, cell size and georeference read from the file.

A GeoTIFF digital elevation model carries what a grayscale image does not: the size of its
cells and where they lie (an affine transform in a coordinate reference system). quadtrav
reads it with rasterio (GDAL), so every compression, tiling and BigTIFF that GDAL reads is
read. A heightmap is a square grid in metres, so the file is refused, with one line naming
it, where:

- it has no CRS, or a CRS that is not projected (degrees of latitude are no metres), or
  one whose linear unit is not the metre;
- its cells are not square, or the grid is rotated or sheared in the CRS;
- it holds more than one band (a DEM has one) or the band is not real numbers.

Nodata cells (the band's nodata value, or NaN) become holes, which the importer refuses as
it refuses any hole: crop or fill them first (for example ``gdal_fillnodata``).

Rows are flipped where needed to run along +y (north-up files have row 0 at the north
edge), and the georeference goes into the heightmap's ``meta["georeference"]``: the CRS
(WKT and, where it has one, its EPSG code) and the CRS coordinates of sample (0, 0), so
that what is made from the heightmap can be put back in place.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from quadtrav.errors import QuadtravError

SUFFIXES = (".tif", ".tiff")
SQUARE_TOLERANCE = 1e-6
"""Relative difference of the two cell sides above which cells are not square."""


def read_geotiff(path: Path) -> tuple[np.ndarray, float, dict[str, Any]]:
    """(heights in metres, rows along +y with NaN at nodata; the cell size in metres; the
    georeference) of a single-band GeoTIFF DEM. Faults are one :class:`QuadtravError`."""
    import rasterio
    from rasterio.errors import RasterioIOError

    try:
        with rasterio.open(path) as dataset:
            if dataset.count != 1:
                raise QuadtravError(path, f"holds {dataset.count} bands; an elevation model "
                                          "has one")
            crs, transform, nodata = dataset.crs, dataset.transform, dataset.nodata
            units = check_crs(path, crs)
            heights = dataset.read(1, masked=False)
    except RasterioIOError as exc:
        raise QuadtravError(path, f"cannot read GeoTIFF ({exc})") from exc
    if not np.issubdtype(heights.dtype, np.number) or np.iscomplexobj(heights):
        raise QuadtravError(path, f"elevations must be real numbers, got {heights.dtype}")
    a, b, c, d, e, f = (transform.a, transform.b, transform.c, transform.d, transform.e,
                        transform.f)
    if b != 0 or d != 0:
        raise QuadtravError(path, "the grid is rotated or sheared in its CRS; warp it north-"
                                  "up first (for example gdalwarp)")
    dx, dy = abs(a), abs(e)
    if not math.isclose(dx, dy, rel_tol=SQUARE_TOLERANCE):
        raise QuadtravError(path, f"cells are not square ({dx:g} x {dy:g} {units}); resample "
                                  "it to square cells first (for example gdalwarp -tr)")
    heights = heights.astype(np.float64)
    if nodata is not None:
        heights[heights == nodata] = np.nan
    ny, nx = heights.shape
    # sample (row r, column k) of the file is centred at x = c + (k + 0.5) a, y = f + (r + 0.5) e
    x0 = c + 0.5 * a if a > 0 else c + (nx - 0.5) * a
    if e < 0:  # north-up: flip so that rows run along +y
        heights = np.flipud(heights)
        y0 = f + (ny - 0.5) * e
    else:
        y0 = f + 0.5 * e
    if a < 0:
        heights = np.fliplr(heights)
    georeference = {"crs_wkt": crs.to_wkt(), "epsg": crs.to_epsg(), "origin_x": x0,
                    "origin_y": y0, "cell_m": dx,
                    "nodata": None if nodata is None or math.isnan(nodata) else float(nodata)}
    return np.ascontiguousarray(heights), float(dx), georeference


def check_crs(path: Path, crs: Any) -> str:
    """The CRS's linear unit, 'metre', or one error naming what is wrong with it."""
    if crs is None:
        raise QuadtravError(path, "has no coordinate reference system: its cell size in "
                                  "metres is unknown")
    if not crs.is_projected:
        raise QuadtravError(path, f"CRS {crs.to_string()} is not projected (its cells are "
                                  "degrees, not metres); reproject it to a metric CRS first "
                                  "(for example gdalwarp -t_srs EPSG:<UTM zone>)")
    units = (crs.linear_units or "unknown").lower()
    if units not in ("metre", "meter", "m", "metres", "meters"):
        raise QuadtravError(path, f"CRS {crs.to_string()} measures in {units}, not metres; "
                                  "reproject it to a metric CRS first")
    return "m"
