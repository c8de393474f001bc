"""Bring your own heightmap: grayscale PNG or numpy array -> the quadtrav heightmap format.

- PNG, 8- or 16-bit grayscale: pixel value / full scale x ``height_range`` metres, so
  black is 0 m and white is ``height_range``. Image row 0 is the top (north) edge, so rows
  are flipped to run along +y: the map looks like the image when drawn with y up.
- ``.npy`` / ``.npz``: heights in metres, rows along +y as in quadtrav heightmaps. With
  ``height_range`` the array is rescaled so its lowest point is 0 m and its highest
  ``height_range``. A ``.npz`` must hold a ``heights`` array or exactly one array.
- GeoTIFF (``.tif``, ``.tiff``), a digital elevation model: heights in metres, the
  resolution and the georeference read from the file (:mod:`quadtrav.terrain.geotiff`),
  so no resolution is given; nodata cells are holes.

Holes (NaN, inf, nodata) are refused with one line naming how many and where the first is.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from quadtrav.errors import QuadtravError
from quadtrav.heightmap import SUFFIX, Heightmap, check_heights, check_resolution
from quadtrav.terrain.geotiff import SUFFIXES, read_geotiff

_FULL_SCALE = {"L": 255, "I;16": 65535, "I;16L": 65535, "I;16B": 65535, "I": 65535}


def read_png(path: Path) -> np.ndarray:
    """Grayscale PNG as floats in [0, 1], rows flipped to run along +y."""
    try:
        with Image.open(path) as image:
            image.load()
            mode = image.mode
            pixels = np.asarray(image)
    except (OSError, UnidentifiedImageError) as exc:
        raise QuadtravError(path, f"cannot read image ({exc})") from exc
    if mode not in _FULL_SCALE:
        raise QuadtravError(
            path, f"not an 8- or 16-bit grayscale image (mode {mode}); convert it to grayscale"
        )
    if mode == "I" and pixels.max(initial=0) > 65535:
        raise QuadtravError(path, "pixel values exceed 16 bits")
    return np.flipud(pixels.astype(np.float64) / _FULL_SCALE[mode])


def read_array(path: Path) -> np.ndarray:
    """A height array from .npy, or from .npz (its ``heights`` or its only array)."""
    try:
        loaded = np.load(path, allow_pickle=False)
    except Exception as exc:  # numpy raises ValueError, OSError, zipfile errors, ...
        raise QuadtravError(path, f"cannot read array ({exc})") from exc
    if isinstance(loaded, np.lib.npyio.NpzFile):
        with loaded:
            keys = loaded.files
            if "heights" in keys:
                return np.asarray(loaded["heights"])
            if len(keys) == 1:
                return np.asarray(loaded[keys[0]])
            raise QuadtravError(path, f"holds arrays {keys}: expected 'heights' or just one")
    return np.asarray(loaded)


def rescaled(heights: np.ndarray, height_range: float) -> np.ndarray:
    """``heights`` shifted and scaled to run from 0 m to ``height_range``."""
    span = heights.max() - heights.min()
    scale = height_range / span if span > 0 else 0.0
    return (heights - heights.min()) * scale


def import_heightmap(source: str | Path, resolution: float | None,
                     height_range: float | None = None, name: str | None = None) -> Heightmap:
    """Read ``source`` and return it as a checked :class:`Heightmap`. ``resolution`` (metres
    per sample) is required for images and arrays; a GeoTIFF carries its own, and one given
    beside it must agree with it."""
    source = Path(source)
    suffix = source.suffix.lower()
    if resolution is not None:
        check_resolution(resolution, f"{source}: --resolution")
    if height_range is not None and not (np.isfinite(height_range) and height_range > 0):
        raise QuadtravError(f"{source}: --height-range",
                            f"must be a positive number of metres, got {height_range}")
    if not source.is_file():
        raise QuadtravError(source, "no such file")
    if resolution is None and suffix in (".png", ".npy", ".npz"):
        raise QuadtravError(f"{source}: --resolution", "required for a PNG or an array "
                                                       "(metres per sample)")
    georeference = None
    if suffix == ".png":
        if height_range is None:
            raise QuadtravError(source, "a PNG needs --height-range (metres from black to white)")
        heights = read_png(source) * height_range
    elif suffix in (".npy", ".npz"):
        heights = read_array(source)
        check_heights(heights, source)
        heights = heights.astype(np.float64)
        if height_range is not None:
            heights = rescaled(heights, height_range)
    elif suffix in SUFFIXES:
        heights, cell, georeference = read_geotiff(source)
        if resolution is not None and not np.isclose(resolution, cell, rtol=1e-9, atol=0):
            raise QuadtravError(f"{source}: --resolution", f"{resolution:g} m, but the file's "
                                f"cells are {cell:g} m (leave --resolution out)")
        resolution = cell
        holes = np.isnan(heights)
        if holes.any():
            row, col = np.argwhere(holes)[0]
            raise QuadtravError(source, f"{int(holes.sum())} nodata cell(s), the first at "
                                f"x {georeference['origin_x'] + col * cell:.2f}, y "
                                f"{georeference['origin_y'] + row * cell:.2f} in its CRS; crop "
                                "or fill them first (for example gdal_fillnodata.py)")
        if height_range is not None:
            heights = rescaled(heights, height_range)
    else:
        raise QuadtravError(source, f"unsupported file type '{source.suffix}' (use .png, .npy, "
                                    ".npz, .tif or .tiff)")
    check_heights(heights, source)
    meta = {
        "name": name or source.stem,
        "source": "imported",
        "source_file": source.name,
        "family": "imported",
        "resolution_m": float(resolution),
        "height_range_m": height_range,
    }
    if georeference is not None:
        meta["georeference"] = georeference
    return Heightmap(heights=heights, resolution=resolution, meta=meta)


def import_to(source: str | Path, out: str | Path, resolution: float | None,
              height_range: float | None = None, name: str | None = None) -> Heightmap:
    """Import ``source`` and write it to ``out`` (a ``.npz`` path) atomically."""
    out = Path(out)
    if out.suffix != SUFFIX:
        raise QuadtravError(out, f"output must be a {SUFFIX} file")
    heightmap = import_heightmap(source, resolution, height_range, name or out.stem)
    heightmap.save(out)
    return heightmap
