"""Traversability maps in the formats planners read: ROS 2 nav2, grid_map, GeoTIFF.

Each writer takes a :class:`~quadtrav.maps.format.TraversabilityMap` (resampled to its
axis-aligned grid, :meth:`~quadtrav.maps.format.TraversabilityMap.to_grid`) and the
:class:`~quadtrav.heightmap.Heightmap` it was made from, and writes, for the worst heading
(the minimum over headings: a cell is as traversable as its hardest direction) and, on
request, for every heading:

- **nav2** (``nav2_map_server``): ``<stem>.pgm`` and ``<stem>.yaml``. Pixel = round(255 P),
  white traversable; with ``negate: 0`` map_server reads occupancy 1 - pixel / 255, and in
  ``mode: scale`` a cell of P below :data:`~quadtrav.maps.format.TRAVERSABLE` (occupancy
  above ``occupied_thresh`` = 0.5) is lethal and the others cost in proportion to 1 - P.
  Cells outside the mapped region are P = 0 (as the map's own lookup treats them). ``origin``
  is the world (x, y, yaw) of the image's lower-left corner; image row 0 is the +y edge.
- **grid_map**: ``<stem>.grid_map.yaml``, the fields of a ROS 2 ``grid_map_msgs/msg/
  GridMap`` message (what ``GridMapRosConverter::toMessage`` writes): layers ``elevation``
  (metres) and ``traversability`` (P in [0, 1], 1 traversable), and ``traversability_<k>``
  per heading on request; NaN where unknown; index (0, 0) at the map's +x, +y corner, rows
  along -x, columns along -y, each layer column-major in a ``Float32MultiArray``.
  ``rosidl_runtime_py.set_message_fields(GridMap(), yaml.safe_load(file))`` makes it a
  message (docs/your-stack.md).
- **GeoTIFF**: ``<stem>.tif``, float32 bands ``traversability`` (the worst heading) and one
  per heading on request, NaN as nodata, north-up; in the heightmap's CRS where it was
  imported from a GeoTIFF (``meta["georeference"]``), else in its local metres.

Every writer is atomic; :func:`read_nav2`, :func:`read_grid_map` and :func:`read_geotiff_map`
read the files back (the tests' round trips).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from quadtrav.atomic import write_bytes, write_text
from quadtrav.heightmap import Heightmap
from quadtrav.maps.format import TRAVERSABLE, TraversabilityMap

FORMATS = ("npz", "nav2", "grid_map", "geotiff")
OCCUPIED_THRESH = 1.0 - TRAVERSABLE
"""nav2's ``occupied_thresh``: occupancy above it, P below the project's threshold, lethal."""
FREE_THRESH = 0.0
"""nav2's ``free_thresh``: in scale mode every other cell costs in proportion to 1 - P."""


@dataclass(frozen=True)
class Grid:
    """A map on its axis-aligned grid: P (K, ny, nx), NaN outside, at cell centres x, y."""

    prob: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray

    @property
    def step(self) -> float:
        return float(self.x[1] - self.x[0]) if len(self.x) > 1 else float(self.y[1] - self.y[0])

    @property
    def worst(self) -> np.ndarray:
        """(ny, nx) the minimum over headings, NaN where any heading is unknown."""
        return self.prob.min(axis=0)


def grid_of(tmap: TraversabilityMap) -> Grid:
    """The map on its own axis-aligned grid."""
    grid = tmap.to_grid()
    return Grid(np.asarray(grid.prob, np.float32), grid.x, grid.y, np.asarray(grid.yaw))


def layers(grid: Grid, per_heading: bool) -> dict[str, np.ndarray]:
    """``traversability`` (the worst heading) and, on request, ``traversability_<k>``."""
    out = {"traversability": grid.worst}
    if per_heading:
        out.update({f"traversability_{k:02d}": grid.prob[k] for k in range(len(grid.yaw))})
    return out


# ----------------------------------------------------------------------------- nav2

def write_nav2(tmap: TraversabilityMap, out_dir: Path, stem: str,
               per_heading: bool = False) -> list[Path]:
    """``<stem>.pgm`` + ``<stem>.yaml`` (and ``<stem>_<k>.*`` per heading on request)."""
    grid = grid_of(tmap)
    step = grid.step
    written = []
    for name, prob in layers(grid, per_heading).items():
        suffix = name.removeprefix("traversability")
        base = f"{stem}{suffix}"
        pixels = np.round(255.0 * np.nan_to_num(prob, nan=0.0)).astype(np.uint8)
        image = np.flipud(pixels)  # image row 0 is the +y edge
        header = f"P5\n{image.shape[1]} {image.shape[0]}\n255\n".encode()
        write_bytes(out_dir / f"{base}.pgm", header + image.tobytes())
        spec = {
            "image": f"{base}.pgm", "mode": "scale", "resolution": step,
            "origin": [float(grid.x[0] - step / 2), float(grid.y[0] - step / 2), 0.0],
            "negate": 0, "occupied_thresh": OCCUPIED_THRESH, "free_thresh": FREE_THRESH,
        }
        heading = (f"heading {math.degrees(float(grid.yaw[int(suffix[1:])])):.2f} deg"
                   if suffix else "the worst of its headings")
        write_text(out_dir / f"{base}.yaml",
                   f"# quadtrav traversability of {tmap.classifier}, {heading}: pixel = "
                   f"round(255 P(traversable)); lethal where P < {TRAVERSABLE:g}, cost "
                   "proportional to 1 - P elsewhere; unmapped cells P = 0\n"
                   + yaml.safe_dump(spec, sort_keys=False))
        written += [out_dir / f"{base}.yaml", out_dir / f"{base}.pgm"]
    return written


def read_nav2(yaml_file: Path) -> tuple[np.ndarray, dict[str, Any]]:
    """(P as stored, (ny, nx) rows along +y; the YAML's fields) of a nav2 map."""
    spec = yaml.safe_load(Path(yaml_file).read_text())
    raw = (Path(yaml_file).parent / spec["image"]).read_bytes()
    magic, size, maxval, data = raw.split(b"\n", 3)  # the header as write_nav2 writes it
    if magic != b"P5" or maxval != b"255":
        raise ValueError(f"{spec['image']}: not an 8-bit binary PGM")
    width, height = (int(v) for v in size.split())
    image = np.frombuffer(data, np.uint8).reshape(height, width)
    return np.flipud(image).astype(np.float32) / 255.0, spec


# ----------------------------------------------------------------------------- grid_map

def _column_major(matrix: np.ndarray) -> dict[str, Any]:
    """A (rows, cols) matrix as grid_map's ``Float32MultiArray``: column-major data."""
    rows, cols = matrix.shape
    return {"layout": {"dim": [{"label": "column_index", "size": cols, "stride": rows * cols},
                               {"label": "row_index", "size": rows, "stride": rows}],
                       "data_offset": 0},
            "data": [float(v) for v in np.asarray(matrix, np.float32).ravel(order="F")]}


def to_grid_map_index(values: np.ndarray) -> np.ndarray:
    """(ny, nx) rows along +y, columns along +x -> grid_map's (rows along -x, cols along -y)."""
    return np.asarray(values)[::-1, ::-1].T


def from_grid_map_index(matrix: np.ndarray) -> np.ndarray:
    """The inverse of :func:`to_grid_map_index`."""
    return np.asarray(matrix).T[::-1, ::-1]


def write_grid_map(tmap: TraversabilityMap, heightmap: Heightmap, out_dir: Path, stem: str,
                   per_heading: bool = False, frame_id: str = "map") -> list[Path]:
    """``<stem>.grid_map.yaml``: a ``grid_map_msgs/msg/GridMap`` message's fields."""
    grid = grid_of(tmap)
    step = grid.step
    gy, gx = np.meshgrid(grid.y, grid.x, indexing="ij")
    maps = {"elevation": heightmap.height_at(gx, gy).astype(np.float32),
            **layers(grid, per_heading)}
    nx, ny = len(grid.x), len(grid.y)
    message = {
        "header": {"frame_id": frame_id},
        "info": {"resolution": step, "length_x": nx * step, "length_y": ny * step,
                 "pose": {"position": {"x": float(grid.x[0] + grid.x[-1]) / 2,
                                       "y": float(grid.y[0] + grid.y[-1]) / 2, "z": 0.0},
                          "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}},
        "layers": list(maps), "basic_layers": ["elevation"],
        "data": [_column_major(to_grid_map_index(values)) for values in maps.values()],
        "outer_start_index": 0, "inner_start_index": 0,
    }
    text = yaml.safe_dump(message, sort_keys=False, default_flow_style=None, width=100)
    path = out_dir / f"{stem}.grid_map.yaml"
    write_text(path, f"# grid_map_msgs/msg/GridMap of quadtrav's {tmap.classifier} map "
                     "(.nan: unknown)\n" + text)
    return [path]


def read_grid_map(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """(each layer as (ny, nx) rows along +y, columns along +x; the message's info)."""
    message = yaml.safe_load(Path(path).read_text())
    out = {}
    for name, array in zip(message["layers"], message["data"], strict=True):
        cols, rows = (d["size"] for d in array["layout"]["dim"])
        matrix = np.asarray(array["data"], np.float32).reshape((rows, cols), order="F")
        out[name] = from_grid_map_index(matrix)
    return out, message["info"]


# ----------------------------------------------------------------------------- GeoTIFF

def write_geotiff_map(tmap: TraversabilityMap, heightmap: Heightmap, out_dir: Path,
                      stem: str, per_heading: bool = False) -> list[Path]:
    """``<stem>.tif``: float32 bands of P, north-up, in the heightmap's CRS when it has one."""
    import rasterio
    from rasterio.crs import CRS
    from rasterio.transform import from_origin

    grid = grid_of(tmap)
    step = grid.step
    bands = layers(grid, per_heading)
    where = heightmap.meta.get("georeference") or {}
    east, north = float(where.get("origin_x", 0.0)), float(where.get("origin_y", 0.0))
    transform = from_origin(east + grid.x[0] - step / 2, north + grid.y[-1] + step / 2,
                            step, step)
    crs = CRS.from_wkt(where["crs_wkt"]) if where.get("crs_wkt") else None
    buffer = io.BytesIO()
    profile = {"driver": "GTiff", "height": len(grid.y), "width": len(grid.x),
               "count": len(bands), "dtype": "float32", "crs": crs, "transform": transform,
               "nodata": float("nan"), "compress": "deflate"}
    with rasterio.MemoryFile() as memory:
        with memory.open(**profile) as dataset:
            for index, (name, values) in enumerate(bands.items(), start=1):
                dataset.write(np.flipud(values).astype(np.float32), index)
                dataset.set_band_description(index, name)
            dataset.update_tags(classifier=tmap.classifier,
                                meaning="P(traversable), 1 traversable; NaN unknown")
        buffer.write(memory.read())
    path = out_dir / f"{stem}.tif"
    write_bytes(path, buffer.getvalue())
    return [path]


def read_geotiff_map(path: Path) -> tuple[dict[str, np.ndarray], Any, Any]:
    """(each band by its name as (ny, nx) rows along +y; the transform; the CRS)."""
    import rasterio

    with rasterio.open(path) as dataset:
        bands = {name: np.flipud(dataset.read(index))
                 for index, name in enumerate(dataset.descriptions, start=1)}
        return bands, dataset.transform, dataset.crs


def write_map(tmap: TraversabilityMap, heightmap: Heightmap, out_dir: Path, stem: str,
              fmt: str, per_heading: bool = False) -> list[Path]:
    """Write ``tmap`` in ``fmt`` (one of :data:`FORMATS`, 'npz' the package's own)."""
    if fmt == "npz":
        return [tmap.save(out_dir / f"{stem}.npz")]
    if fmt == "nav2":
        return write_nav2(tmap, out_dir, stem, per_heading)
    if fmt == "grid_map":
        return write_grid_map(tmap, heightmap, out_dir, stem, per_heading)
    if fmt == "geotiff":
        return write_geotiff_map(tmap, heightmap, out_dir, stem, per_heading)
    raise ValueError(f"unknown map format {fmt!r}: one of {', '.join(FORMATS)}")
