"""Traversability maps: a classifier's P(traversable) at every grid cell and heading.

For a robot standing at a heightmap sample (``x = ix * resolution``, ``y = iy *
resolution``) and heading ``yaw = 2 pi k / K`` (k = 0..K-1, counter-clockwise from +x), the
map holds the classifier's probability of the patch the dataset would have cut for that
pose (:func:`quadtrav.dataset.patches.extract`, the very function that made the training
patches). A planner queries arbitrary poses with :meth:`TraversabilityMap.lookup`.

On disk a map is one deterministic ``.npz`` (readable with ``numpy.load``):

- ``prob``: float32 (K, ny, nx), P(traversable) at heading k, cell (iy, ix);
- ``x``: float64 (nx,), ``y``: float64 (ny,), the cells' world coordinates in metres;
- ``yaw``: float64 (K,), the headings in radians;
- ``meta``: JSON: classifier name, heightmap name and resolution, stride, patch geometry.

Note that the dataset stores its patches as float16; a map classifies the float64 patches
(as float32), so it differs from the classifier on the stored patch only by that rounding.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from quadtrav.atomic import write_bytes
from quadtrav.dataset.config import PatchConfig
from quadtrav.dataset.patches import extract
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.classifiers import Classifier
from quadtrav.heightmap import Heightmap
from quadtrav.npz import load_npz, npz_bytes

TRAVERSABLE = 0.5
"""A pose counts as traversable when its probability reaches this."""

_ARRAYS = ("prob", "x", "y", "yaw")
_EDGE = 1e-9
"""Tolerance (in cells) for a queried point on the map's border to count as inside."""


@dataclass
class TraversabilityMap:
    """P(traversable) of one classifier over a grid of cells and headings."""

    prob: np.ndarray
    """float32 (K, ny, nx): heading k, cell (iy, ix)."""
    x: np.ndarray
    """(nx,) cell x coordinates, metres, equally spaced and increasing."""
    y: np.ndarray
    """(ny,) cell y coordinates, metres, equally spaced and increasing."""
    yaw: np.ndarray
    """(K,) headings, radians: 2 pi k / K."""
    classifier: str = "classifier"
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.prob = np.ascontiguousarray(self.prob, np.float32)
        self.x = np.asarray(self.x, np.float64)
        self.y = np.asarray(self.y, np.float64)
        self.yaw = np.asarray(self.yaw, np.float64)
        shape = (len(self.yaw), len(self.y), len(self.x))
        if self.prob.shape != shape:
            raise ValueError(f"prob must be (K, ny, nx) = {shape}, got {self.prob.shape}")

    @property
    def headings(self) -> int:
        return len(self.yaw)

    def minimum(self) -> np.ndarray:
        """(ny, nx) the worst heading's probability at each cell."""
        return self.prob.min(axis=0)

    def traversable_share(self, threshold: float = TRAVERSABLE) -> float:
        """Share of cells traversable in every heading (minimum probability >= threshold)."""
        return float((self.minimum() >= threshold).mean())

    def lookup(self, x: np.ndarray | float, y: np.ndarray | float,
               yaw: np.ndarray | float) -> np.ndarray:
        """float32 P(traversable) at world poses (x, y in metres, yaw in radians; arrays
        broadcast together): bilinear in x and y, linear in heading and periodic over
        2 pi. Poses outside the grid of cells are 0 (not traversable)."""
        x, y, yaw = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(y, np.float64),
                                        np.asarray(yaw, np.float64))
        ix, tx, inside_x = _axis(self.x, x)
        iy, ty, inside_y = _axis(self.y, y)
        inside = inside_x & inside_y & np.isfinite(yaw)
        k = self.headings
        fk = np.mod(np.nan_to_num(yaw, nan=0.0, posinf=0.0, neginf=0.0), 2 * np.pi) \
            / (2 * np.pi) * k
        k0 = np.floor(fk).astype(np.int64)
        tk = fk - k0
        k0 %= k
        k1 = (k0 + 1) % k
        ix1 = np.minimum(ix + 1, len(self.x) - 1)
        iy1 = np.minimum(iy + 1, len(self.y) - 1)

        def bilinear(heading: np.ndarray) -> np.ndarray:
            p = self.prob
            return ((1 - ty) * ((1 - tx) * p[heading, iy, ix] + tx * p[heading, iy, ix1])
                    + ty * ((1 - tx) * p[heading, iy1, ix] + tx * p[heading, iy1, ix1]))

        value = (1 - tk) * bilinear(k0) + tk * bilinear(k1)
        return np.where(inside, value, 0.0).astype(np.float32)

    def to_bytes(self) -> bytes:
        """Serialise deterministically: the same map always gives the same bytes."""
        arrays = {"prob": self.prob, "x": self.x, "y": self.y, "yaw": self.yaw}
        return npz_bytes(arrays, {**self.meta, "classifier": self.classifier})

    def save(self, path: str | Path) -> Path:
        """Write atomically to ``path`` (a ``.npz``)."""
        write_bytes(path, self.to_bytes())
        return Path(path)

    @classmethod
    def load(cls, path: str | Path) -> TraversabilityMap:
        """Read a map file; every fault is one :class:`QuadtravError` naming it."""
        path = Path(path)
        arrays, meta = load_npz(path, "traversability map", _ARRAYS)
        classifier = str(meta.pop("classifier", "classifier"))
        try:
            return cls(**arrays, classifier=classifier, meta=meta)
        except ValueError as exc:
            raise QuadtravError(path, f"not a traversability map ({exc})") from exc


def _axis(coords: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For equally spaced ``coords``: each value's lower cell index, its fraction towards
    the next cell, and whether it lies within the first..last coordinate."""
    n = len(coords)
    step = (coords[-1] - coords[0]) / (n - 1) if n > 1 else 1.0
    f = (values - coords[0]) / step
    inside = (f >= -_EDGE) & (f <= n - 1 + _EDGE)
    f = np.clip(np.nan_to_num(f, nan=0.0), 0.0, n - 1.0)
    i = np.minimum(f.astype(np.int64), max(n - 2, 0))
    return i, f - i, inside


def cell_indices(count: int, resolution: float, stride: int, margin_m: float) -> np.ndarray:
    """Sample indices along one axis of ``count`` samples: every ``stride``-th, starting at
    the first sample at least ``margin_m`` from the map's edge, ending within the margin."""
    extent = (count - 1) * resolution
    first = int(np.ceil(margin_m / resolution - _EDGE))
    last = int(np.floor((extent - margin_m) / resolution + _EDGE))
    return np.arange(max(first, 0), min(last, count - 1) + 1, stride)


def headings_of(count: int) -> np.ndarray:
    """K equally spaced headings 2 pi k / K, radians."""
    return 2 * np.pi * np.arange(count) / count


def traversability_map(heightmap: Heightmap, classifier: Classifier, patch_cfg: PatchConfig,
                       headings: int = 32, stride: int = 1, margin_m: float = 0.0,
                       chunk: int = 8192, progress: bool = False) -> TraversabilityMap:
    """The classifier's P(traversable) at every ``stride``-th heightmap sample (x = ix *
    resolution, y = iy * resolution) at least ``margin_m`` metres from the map's edge, for
    ``headings`` equally spaced headings. Poses are classified ``chunk`` at a time, so memory
    stays bounded (about 60 kB per pose of a 32 x 32 patch while it is extracted)."""
    if headings < 1 or stride < 1 or chunk < 1:
        raise ValueError(f"headings, stride and chunk must be at least 1, got {headings}, "
                         f"{stride} and {chunk}")
    if margin_m < 0:
        raise ValueError(f"margin_m must not be negative, got {margin_m}")
    ny, nx = heightmap.shape
    res = heightmap.resolution
    ix = cell_indices(nx, res, stride, margin_m)
    iy = cell_indices(ny, res, stride, margin_m)
    if not len(ix) or not len(iy):
        raise ValueError(f"a margin of {margin_m:g} m leaves no cells of the "
                         f"{nx} x {ny} heightmap")
    x, y, yaw = ix * res, iy * res, headings_of(headings)
    # Poses in (heading, row, column) order, so the flat result reshapes to (K, ny, nx).
    pose_yaw, pose_y, pose_x = (a.ravel() for a in np.meshgrid(yaw, y, x, indexing="ij"))
    prob = np.empty(len(pose_x), np.float32)
    with tqdm(total=len(prob), desc=f"map {classifier.name}", unit="pose", disable=not progress,
              unit_scale=True) as bar:
        for start in range(0, len(prob), chunk):
            part = slice(start, start + chunk)
            patches = extract(heightmap, pose_x[part], pose_y[part], pose_yaw[part], patch_cfg)
            prob[part] = classifier.predict(patches)
            bar.update(len(patches))
    meta = {"heightmap": heightmap.name, "resolution": res, "stride": stride,
            "margin_m": margin_m, "headings": headings, "patch": asdict(patch_cfg)}
    return TraversabilityMap(prob.reshape(headings, len(y), len(x)), x, y, yaw,
                             classifier.name, meta)
