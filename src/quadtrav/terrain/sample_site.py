"""A sample site's elevation model, as a surveyor would deliver one: a GeoTIFF in a projected
CRS (UTM zone 32N, metres), north up, 5 cm cells, absolute elevations.

It is generated, not surveyed, so that every command a user runs on their own terrain
(``import-heightmap``, ``traversability-map``, ``plan``) can be tried, and is shown in
docs/your-stack.md, on one file anyone can make (``quadtrav sample-dem``). The site, 10 m
east by 8 m north: a gentle hillside rising to the north-east with rolling relief and 2 cm
roughness; a band of boulders (0.3 to 0.6 m, more than the robot steps over) across it
from south to north with one gap near the north edge; a flight of three 8 cm steps in the
south-east corner. One seed, so the file is the same on every machine.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import ndimage

from quadtrav.atomic import write_bytes

CELL_M, EAST_M, NORTH_M = 0.05, 10.0, 8.0
EPSG = 32632  # WGS 84 / UTM zone 32N
SOUTH_WEST = (500_000.0, 5_200_000.0)
"""Easting and northing of the site's south-west corner."""
BOULDER_BAND_X = (4.4, 5.6)
BOULDER_GAP_Y = (5.0, 6.3)
"""The boulder band's span in x and its gap's span in y, metres from the south-west corner."""
SEED = 7


def site_heights() -> np.ndarray:
    """The site's elevations in metres, row k at y = (k + 0.5) cells north of its southern
    edge, column l at x = (l + 0.5) cells east of its western edge."""
    rng = np.random.default_rng(SEED)
    x, y = np.meshgrid((np.arange(round(EAST_M / CELL_M)) + 0.5) * CELL_M,
                       (np.arange(round(NORTH_M / CELL_M)) + 0.5) * CELL_M)
    z = 412.0 + 0.04 * x + 0.03 * y + 0.12 * np.sin(x / 1.3) * np.cos(y / 1.7)
    rough = ndimage.gaussian_filter(rng.normal(0.0, 1.0, x.shape), sigma=2.5)
    z += 0.02 * rough / rough.std()
    band = slice(round(BOULDER_BAND_X[0] / CELL_M), round(BOULDER_BAND_X[1] / CELL_M))
    boulders = np.zeros_like(z)
    while (boulders[:, band] > 0).mean() < 0.55:
        cx, cy = rng.uniform(*BOULDER_BAND_X), rng.uniform(0.0, NORTH_M)
        if BOULDER_GAP_Y[0] - 0.5 < cy < BOULDER_GAP_Y[1] + 0.5:
            continue  # the gap stays open
        a, b, top = rng.uniform(0.25, 0.5), rng.uniform(0.25, 0.5), rng.uniform(0.3, 0.6)
        cap = top * np.sqrt(np.clip(1 - ((x - cx) / a) ** 2 - ((y - cy) / b) ** 2, 0, None))
        np.maximum(boulders, cap, out=boulders)
    steps = (x > 7.2) & (x < 9.0) & (y < 2.5)
    rise = 0.08 * np.clip(np.floor((x - 7.2) / 0.45) + 1, 0, 3)
    return z + boulders + np.where(steps, rise, 0.0)


def write_sample_site(path: str | Path) -> tuple[int, int]:
    """Write the site as a float32 GeoTIFF at ``path`` (atomically); return (columns, rows)."""
    import rasterio
    from rasterio.io import MemoryFile
    from rasterio.transform import from_origin

    heights = site_heights()
    rows, columns = heights.shape
    transform = from_origin(SOUTH_WEST[0], SOUTH_WEST[1] + NORTH_M, CELL_M, CELL_M)
    with MemoryFile() as memory:
        with memory.open(driver="GTiff", width=columns, height=rows, count=1,
                         dtype="float32", crs=rasterio.crs.CRS.from_epsg(EPSG),
                         transform=transform) as out:
            out.write(heights[::-1].astype(np.float32), 1)  # a GeoTIFF's row 0 is its north
        write_bytes(path, memory.read())
    return columns, rows
