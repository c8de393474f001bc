"""The heightmap: the one terrain format every stage reads.

A heightmap is a grid of ground heights in metres, ``heights[iy, ix]``, sampled every
``resolution`` metres: sample ``(ix, iy)`` lies at world ``x = ix * resolution``,
``y = iy * resolution``. Rows therefore run along +y (the way MuJoCo lays out hfield rows),
and a 201 x 201 map at 0.05 m spans exactly 0..10 m in x and y.

On disk it is one ``.npz`` file holding three arrays, readable with plain ``numpy.load``:

- ``heights``: float32, shape (ny, nx), metres;
- ``resolution``: float64 scalar, metres per sample;
- ``meta``: a JSON string (family, difficulty, seed, set, source, ...).

Files are written deterministically (fixed zip timestamps, sorted JSON), so the same
heightmap always gives the same bytes, and atomically, so no reader sees half a file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from quadtrav.atomic import write_bytes
from quadtrav.errors import QuadtravError
from quadtrav.npz import load_npz, npz_bytes

SUFFIX = ".npz"


@dataclass(frozen=True)
class Heightmap:
    """Ground heights in metres on a regular grid, with their provenance."""

    heights: np.ndarray
    resolution: float
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "heights", np.ascontiguousarray(self.heights, np.float32))
        object.__setattr__(self, "resolution", float(self.resolution))

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx): rows along y, columns along x."""
        return self.heights.shape  # type: ignore[return-value]

    @property
    def extent(self) -> tuple[float, float]:
        """Size (x, y) in metres, from the first to the last sample."""
        ny, nx = self.shape
        return ((nx - 1) * self.resolution, (ny - 1) * self.resolution)

    @property
    def name(self) -> str:
        return str(self.meta.get("name", "heightmap"))

    def height_at(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Ground height at world (x, y), bilinearly interpolated, clamped to the map edge."""
        ny, nx = self.shape
        fx = np.clip(np.asarray(x, np.float64) / self.resolution, 0.0, nx - 1.0)
        fy = np.clip(np.asarray(y, np.float64) / self.resolution, 0.0, ny - 1.0)
        ix = np.minimum(fx.astype(np.int64), nx - 2)
        iy = np.minimum(fy.astype(np.int64), ny - 2)
        tx, ty = fx - ix, fy - iy
        h = self.heights
        return ((1 - ty) * ((1 - tx) * h[iy, ix] + tx * h[iy, ix + 1])
                + ty * ((1 - tx) * h[iy + 1, ix] + tx * h[iy + 1, ix + 1]))

    def check(self, where: str | Path) -> Heightmap:
        """Raise :class:`QuadtravError` naming ``where`` if this is not a usable heightmap."""
        check_heights(self.heights, where)
        check_resolution(self.resolution, where)
        return self

    def to_bytes(self) -> bytes:
        """Serialise deterministically: same heightmap, same bytes."""
        arrays = {"heights": self.heights, "resolution": np.float64(self.resolution)}
        return npz_bytes(arrays, self.meta)

    def save(self, path: str | Path) -> Path:
        """Check, then write atomically to ``path``."""
        path = Path(path)
        self.check(path)
        write_bytes(path, self.to_bytes())
        return path

    @classmethod
    def load(cls, path: str | Path) -> Heightmap:
        """Read and check a heightmap file; every fault is one :class:`QuadtravError`."""
        path = Path(path)
        arrays, meta = load_npz(path, "heightmap", ("heights", "resolution"),
                                missing_hint=" file")
        heights, resolution = arrays["heights"], arrays["resolution"]
        if np.ndim(resolution) != 0:
            raise QuadtravError(path, "resolution must be a single number")
        check_heights(heights, path)
        check_resolution(float(resolution), path)
        return cls(heights=heights, resolution=float(resolution), meta=meta)


def check_heights(heights: np.ndarray, where: str | Path) -> None:
    """Raise unless ``heights`` is a finite, real, 2-D grid of at least 2 x 2 samples."""
    if heights.ndim != 2:
        raise QuadtravError(
            where, f"heights must be a 2-D array (rows along y), got {heights.ndim}-D "
            f"with shape {tuple(heights.shape)}"
        )
    if min(heights.shape) < 2:
        raise QuadtravError(where, f"heights must be at least 2 x 2, got {heights.shape}")
    if not np.issubdtype(heights.dtype, np.number) or np.iscomplexobj(heights):
        raise QuadtravError(where, f"heights must be real numbers, got dtype {heights.dtype}")
    bad = ~np.isfinite(heights)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise QuadtravError(
            where, f"heights contain {int(bad.sum())} NaN or inf value(s), "
            f"the first at row {row}, column {col}"
        )


def check_resolution(resolution: float, where: str | Path) -> None:
    """Raise unless ``resolution`` is a positive, finite number of metres per sample."""
    if not np.isfinite(resolution) or resolution <= 0:
        raise QuadtravError(
            where, f"resolution must be a positive number of metres per sample, got {resolution}"
        )
