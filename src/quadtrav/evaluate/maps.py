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

A map is checked whenever one is made or loaded: real numbers of consistent shapes, P finite
and within [0, 1], x and y increasing and evenly spaced, the headings 2 pi k / K for
k = 0..K-1 (each within :data:`GRID_TOLERANCE` of a step, for float rounding); the lookup
relies on all of it. A file that fails is one :class:`QuadtravError` naming it and the fault.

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
_FAST_YAW = 1e6
"""|yaw| (rad) up to which a lookup finds headings without wrapping first."""
LOOKUP_BLOCK = 4096
"""Poses :meth:`TraversabilityMap.lookup` computes at a time."""
GRID_TOLERANCE = 1e-4
"""Share of a cell (of a heading step) by which a map's coordinates (headings) may differ
from exactly even spacing: float rounding, float32 files included."""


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
        """Convert and check the arrays (see the module docstring); ValueError says what is
        wrong."""
        self.prob = np.ascontiguousarray(_real("prob", self.prob), np.float32)
        self.x = np.asarray(_real("x", self.x), np.float64)
        self.y = np.asarray(_real("y", self.y), np.float64)
        self.yaw = np.asarray(_real("yaw", self.yaw), np.float64)
        check_map(self.prob, self.x, self.y, self.yaw)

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
        2 pi. Poses outside the grid of cells (or not finite) are 0 (not traversable).

        Fast for a planner's many poses: the probabilities are kept as one flat float64
        array with heading 0 repeated after the last (built on the first lookup, and again
        whenever ``prob`` is replaced; (K + 1) ny nx 8 bytes, 0.45 MB for 41 x 41 cells x 32
        headings), so each of a pose's eight neighbours is one ``take`` at a fixed offset;
        poses are computed ``LOOKUP_BLOCK`` at a time, so the temporaries stay in cache.
        Changing ``prob`` in place after a lookup is not seen: assign a new array (which is
        not checked: a non-finite P gives non-finite values around it, which the planner
        treats as blocked)."""
        x, y, yaw = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(y, np.float64),
                                        np.asarray(yaw, np.float64))
        grid = self._grid()
        out = np.empty(x.shape, np.float32)
        flat_out = out.reshape(-1)
        x, y, yaw = x.reshape(-1), y.reshape(-1), yaw.reshape(-1)
        for start in range(0, len(flat_out), LOOKUP_BLOCK):
            part = slice(start, start + LOOKUP_BLOCK)
            flat_out[part] = grid.values(x[part], y[part], yaw[part])
        return out

    def _grid(self) -> _Grid:
        """The lookup's precomputed layout of ``prob`` (rebuilt when ``prob`` is replaced)."""
        grid = self.__dict__.get("_grid_cache")
        if grid is None or grid.source is not self.prob:
            grid = _Grid(self.prob, self.x, self.y)
            self.__dict__["_grid_cache"] = grid
        return grid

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


def _real(name: str, values: Any) -> np.ndarray:
    """``values`` as an array, if it holds real numbers (or booleans)."""
    array = np.asarray(values)
    if array.dtype.kind not in "biuf":
        raise ValueError(f"{name} must hold real numbers, got dtype {array.dtype}")
    return array


def check_map(prob: np.ndarray, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> None:
    """Raise ValueError, saying what is wrong, unless the arrays are a map: the shapes of
    :class:`TraversabilityMap`, the axes increasing and evenly spaced, the headings
    2 pi k / K, P finite and within [0, 1]."""
    for name, axis in (("x", x), ("y", y), ("yaw", yaw)):
        if axis.ndim != 1 or not len(axis):
            raise ValueError(f"{name} must be a non-empty 1-D array, got shape {axis.shape}")
    shape = (len(yaw), len(y), len(x))
    if prob.shape != shape:
        raise ValueError(f"prob must be (K, ny, nx) = {shape}, got {prob.shape}")
    _check_axis("x", x)
    _check_axis("y", y)
    _check_headings(yaw)
    _check_probabilities(prob)


def _check_axis(name: str, coords: np.ndarray) -> None:
    """An axis of cell coordinates must be finite, increasing and evenly spaced."""
    if not np.isfinite(coords).all():
        raise ValueError(f"{name} must be finite, got {_first_value(coords, ~np.isfinite(coords))}")
    if len(coords) < 2:
        return
    origin, step = _origin_step(coords)
    if not step > 0:
        raise ValueError(f"{name} must increase, got {coords[0]:g} to {coords[-1]:g}")
    off = np.abs(coords - (origin + step * np.arange(len(coords)))) > GRID_TOLERANCE * step
    if off.any():
        steps = np.diff(coords)
        raise ValueError(f"{name} must be evenly spaced, got steps from {steps.min():g} to "
                         f"{steps.max():g} (first off the grid: {_first_value(coords, off)})")


def _check_headings(yaw: np.ndarray) -> None:
    """The headings must be 2 pi k / K, k = 0..K-1, in that order."""
    count = len(yaw)
    off = ~(np.abs(yaw - headings_of(count)) <= GRID_TOLERANCE * 2 * np.pi / count)
    if off.any():
        raise ValueError(f"yaw must be 2 pi k / {count} for k = 0..{count - 1}, got "
                         f"{_first_value(yaw, off)}")


def _check_probabilities(prob: np.ndarray) -> None:
    """P must be finite and within [0, 1] (one pass when it is)."""
    inside = (prob >= 0.0) & (prob <= 1.0)  # False for NaN too
    if inside.all():
        return
    finite = np.isfinite(prob)
    if not finite.all():
        raise ValueError(f"prob must be finite, got {(~finite).sum()} NaN or infinite "
                         f"value(s), the first {_first_value(prob, ~finite)} (k, iy, ix)")
    raise ValueError(f"prob must lie within [0, 1], got {(~inside).sum()} value(s) outside, "
                     f"the first {_first_value(prob, ~inside)} (k, iy, ix)")


def _first_value(values: np.ndarray, mask: np.ndarray) -> str:
    """The first value where ``mask`` holds, and where: ``nan at [0, 2, 5]``."""
    index = np.unravel_index(int(np.argmax(mask)), mask.shape)
    where = ", ".join(str(int(i)) for i in index)
    return f"{values[index]:g} at [{where}]"


class _Grid:
    """:meth:`TraversabilityMap.lookup`'s layout: ``prob`` (K, ny, nx) as one flat float64
    array with heading 0 repeated after the last, and eight views of it shifted by the
    offsets of a pose's eight neighbours (x + 1, y + 1, heading + 1 and their sums)."""

    def __init__(self, prob: np.ndarray, x: np.ndarray, y: np.ndarray):
        self.source = prob
        self.headings, self.ny, self.nx = prob.shape
        flat = np.concatenate([prob, prob[:1]]).astype(np.float64).ravel()
        self.x0, self.x_step = _origin_step(x)
        self.y0, self.y_step = _origin_step(y)
        dx, dy, dk = int(self.nx > 1), self.nx * int(self.ny > 1), self.ny * self.nx
        self.power_of_two = self.headings & (self.headings - 1) == 0  # k % K as k & (K - 1)
        offsets = (0, dx, dy, dx + dy, dk, dk + dx, dk + dy, dk + dx + dy)
        self.shifted = [flat[offset:] for offset in offsets]

    def values(self, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """float64 values at 1-D poses."""
        ix, tx, inside = _cell(x, self.x0, self.x_step, self.nx)
        iy, ty, inside_y = _cell(y, self.y0, self.y_step, self.ny)
        inside &= inside_y
        if not (np.abs(yaw) <= _FAST_YAW).all():  # huge or not finite: wrap first
            inside &= np.isfinite(yaw)
            yaw = np.mod(np.where(np.isfinite(yaw), yaw, 0.0), 2 * np.pi)
        fk = yaw * (self.headings / (2 * np.pi))
        k = np.floor(fk)
        tk = fk - k
        k = k.astype(np.int64)
        k = k & (self.headings - 1) if self.power_of_two else k % self.headings
        k *= self.ny
        k += iy
        k *= self.nx
        k += ix  # the flat index of the pose's lower corner (heading k, cell iy, ix)
        p = [shifted.take(k) for shifted in self.shifted]
        near = _bilinear(p[0], p[1], p[2], p[3], tx, ty)
        far = _bilinear(p[4], p[5], p[6], p[7], tx, ty)
        far -= near
        far *= tk
        far += near
        far *= inside
        return far


def _origin_step(coords: np.ndarray) -> tuple[float, float]:
    """An equally spaced axis's first coordinate and spacing (1 for a single cell)."""
    n = len(coords)
    step = float((coords[-1] - coords[0]) / (n - 1)) if n > 1 else 1.0
    return float(coords[0]), step


def _bilinear(p00: np.ndarray, p01: np.ndarray, p10: np.ndarray, p11: np.ndarray,
              tx: np.ndarray, ty: np.ndarray) -> np.ndarray:
    """Interpolate corners p<y><x> at fractions tx, ty (overwrites p00 and p10)."""
    p01 -= p00
    p01 *= tx
    p00 += p01  # lerp at y0
    p11 -= p10
    p11 *= tx
    p10 += p11  # lerp at y1
    p10 -= p00
    p10 *= ty
    p00 += p10
    return p00


def _cell(values: np.ndarray, origin: float, step: float,
          count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each value's lower cell index along an axis, its fraction toward the next cell, and
    whether it lies on the grid, within first..last coordinate (NaN does not; cell 0)."""
    f = (values - origin) / step
    inside = (f >= -_EDGE) & (f <= count - 1 + _EDGE)
    f = np.fmin(np.fmax(f, 0.0), count - 1.0)  # fmax turns NaN into 0
    i = np.minimum(f.astype(np.int64), max(count - 2, 0))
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
    ``headings`` equally spaced headings (:func:`traversability_maps` for one classifier)."""
    return traversability_maps(heightmap, [classifier], patch_cfg, headings, stride, margin_m,
                               chunk, progress)[0]


def traversability_maps(heightmap: Heightmap, classifiers: list[Classifier],
                        patch_cfg: PatchConfig, headings: int = 32, stride: int = 1,
                        margin_m: float = 0.0, chunk: int = 8192,
                        progress: bool = False) -> list[TraversabilityMap]:
    """Each classifier's map of one heightmap (see :func:`traversability_map`). The patches
    are cut once and every classifier classifies them: cutting costs as much as the
    baseline CNN's inference. Poses are taken ``chunk`` at a time, so memory stays bounded
    (about 60 kB per pose of a 32 x 32 patch while it is extracted)."""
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
    probs = [np.empty(len(pose_x), np.float32) for _ in classifiers]
    names = "+".join(classifier.name for classifier in classifiers)
    with tqdm(total=len(pose_x), desc=f"map {names}", unit="pose", disable=not progress,
              unit_scale=True) as bar:
        for start in range(0, len(pose_x), chunk):
            part = slice(start, start + chunk)
            patches = extract(heightmap, pose_x[part], pose_y[part], pose_yaw[part], patch_cfg)
            for classifier, prob in zip(classifiers, probs, strict=True):
                prob[part] = classifier.predict(patches)
            bar.update(len(patches))
    meta = {"heightmap": heightmap.name, "resolution": res, "stride": stride,
            "margin_m": margin_m, "headings": headings, "patch": asdict(patch_cfg)}
    return [TraversabilityMap(prob.reshape(headings, len(y), len(x)), x, y, yaw,
                              classifier.name, dict(meta))
            for classifier, prob in zip(classifiers, probs, strict=True)]
