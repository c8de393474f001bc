"""Traversability maps: a classifier's P(traversable) over a region of poses, per heading.

A map holds, for each of K headings ``yaw_k = 2 pi k / K`` (counter-clockwise from +x), a
2-D array of P on that heading's own sampling of the plane: element (k, r, c) is the
classifier's P for a robot standing at

    origin[k] + c * axes[k, 0] + r * axes[k, 1]        (world metres)

heading ``yaw_k``. Two layouts share the format:

- a *lattice* map (what :func:`quadtrav.maps.compute.traversability_maps` makes): heading
  k's samples are its own lattice, rotated by ``yaw_k`` (``axes[k, 0]`` a step along the
  heading, ``axes[k, 1]`` a step to its left; :mod:`quadtrav.maps.lattice`), so every
  stored P is the classifier's P of a patch exactly as the dataset cuts it; elements of a
  heading's bounding box that the region does not need are NaN;
- a *grid* map (:meth:`TraversabilityMap.grid`): every heading on one axis-aligned grid of
  cells ``x``, ``y`` (what :meth:`TraversabilityMap.to_grid` resamples a lattice map to, for
  figures, a planner's global graph, or users who want one array).

:meth:`TraversabilityMap.lookup` gives P at any pose inside ``region``: bilinear on each
of the two nearest headings' samples, linear between them (periodic over 2 pi); outside the
region (or not finite) P is 0, not traversable.

On disk a map is one deterministic ``.npz`` (readable with ``numpy.load``):

- ``prob``: float32 (K, nb, na), P(traversable), NaN where not computed;
- ``origin``: float64 (K, 2), world (x, y) of element (k, 0, 0);
- ``axes``: float64 (K, 2, 2), world (x, y) step of a column (``axes[k, 0]``) and a row;
- ``yaw``: float64 (K,), the headings in radians;
- ``region``: float64 (4,), ``x0, x1, y0, y1``: the rectangle of positions the map covers;
- ``meta``: JSON: classifier name, heightmap name and resolution, stride, patch geometry.

A map is checked whenever one is made or loaded: real numbers of consistent shapes, the
headings 2 pi k / K, each heading's axes invertible, P within [0, 1] wherever it is
finite, and finite at every element that an interpolation inside the region can reach. A
file that fails is one :class:`QuadtravError` naming it and the fault.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from quadtrav.atomic import write_bytes
from quadtrav.errors import QuadtravError
from quadtrav.npz import load_npz, npz_bytes

TRAVERSABLE = 0.5
"""A pose counts as traversable when its probability reaches this."""

_ARRAYS = ("prob", "origin", "axes", "yaw", "region")
_EDGE = 1e-9
"""Tolerance (in samples) for a queried point on the region's border to count as inside."""
_FAST_YAW = 1e6
"""|yaw| (rad) up to which a lookup finds headings without wrapping first."""
LOOKUP_BLOCK = 4096
"""Poses :meth:`TraversabilityMap.lookup` computes at a time."""
GRID_TOLERANCE = 1e-4
"""Share of a cell (of a heading step) by which a grid's coordinates (headings) may differ
from exactly even spacing: float rounding, float32 files included."""


@dataclass
class TraversabilityMap:
    """P(traversable) of one classifier over a region of poses and K headings."""

    prob: np.ndarray
    """float32 (K, nb, na): heading k, row r, column c (NaN: not computed)."""
    origin: np.ndarray
    """(K, 2) world (x, y) of element (k, 0, 0), metres."""
    axes: np.ndarray
    """(K, 2, 2): axes[k, 0] the world step of one column, axes[k, 1] of one row."""
    yaw: np.ndarray
    """(K,) headings, radians: 2 pi k / K."""
    region: np.ndarray
    """(4,) x0, x1, y0, y1: the rectangle of robot positions the map covers."""
    classifier: str = "classifier"
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Convert and check the arrays (see the module docstring); ValueError says what is
        wrong."""
        self.prob = np.ascontiguousarray(_real("prob", self.prob), np.float32)
        self.origin = np.asarray(_real("origin", self.origin), np.float64)
        self.axes = np.asarray(_real("axes", self.axes), np.float64)
        self.yaw = np.asarray(_real("yaw", self.yaw), np.float64)
        self.region = np.asarray(_real("region", self.region), np.float64)
        check_map(self.prob, self.origin, self.axes, self.yaw, self.region)

    @classmethod
    def grid(cls, prob: np.ndarray, x: np.ndarray, y: np.ndarray, yaw: np.ndarray,
             classifier: str = "classifier", meta: dict[str, Any] | None = None
             ) -> TraversabilityMap:
        """A grid map: ``prob`` (K, ny, nx) at cells ``x`` (nx,) and ``y`` (ny,) (increasing
        and evenly spaced, metres) for every heading; the region is the grid's extent."""
        x = np.asarray(_real("x", x), np.float64)
        y = np.asarray(_real("y", y), np.float64)
        yaw = np.asarray(_real("yaw", yaw), np.float64)
        _check_axis("x", x)
        _check_axis("y", y)
        count = max(len(yaw), 1) if yaw.ndim == 1 else 1
        x0, dx = _origin_step(x)
        y0, dy = _origin_step(y)
        origin = np.tile([x0, y0], (count, 1))
        axes = np.tile([[dx, 0.0], [0.0, dy]], (count, 1, 1))
        region = np.array([x[0], x[-1], y[0], y[-1]])
        return cls(prob, origin, axes, yaw, region, classifier, dict(meta or {}))

    @property
    def headings(self) -> int:
        return len(self.yaw)

    @property
    def is_grid(self) -> bool:
        """Whether every heading shares one axis-aligned grid (:meth:`grid`)."""
        return bool(np.all(self.origin == self.origin[0]) and np.all(self.axes == self.axes[0])
                    and self.axes[0, 0, 1] == 0.0 and self.axes[0, 1, 0] == 0.0)

    @property
    def x(self) -> np.ndarray:
        """(nx,) a grid map's cell x coordinates (:meth:`to_grid` for a lattice map)."""
        self._require_grid("x")
        return self.origin[0, 0] + self.axes[0, 0, 0] * np.arange(self.prob.shape[2])

    @property
    def y(self) -> np.ndarray:
        """(ny,) a grid map's cell y coordinates (:meth:`to_grid` for a lattice map)."""
        self._require_grid("y")
        return self.origin[0, 1] + self.axes[0, 1, 1] * np.arange(self.prob.shape[1])

    def _require_grid(self, what: str) -> None:
        if not self.is_grid:
            raise ValueError(f"{what}: a lattice map has no common grid; use to_grid()")

    @property
    def step(self) -> float:
        """The spacing of the map's samples, metres (of heading 0's columns)."""
        return float(np.hypot(*self.axes[0, 0]))

    def to_grid(self, step: float | None = None) -> TraversabilityMap:
        """This map as a grid map: P at every heading looked up on the axis-aligned cells of
        ``step`` metres (default the map's own spacing) covering the region, starting at its
        corner (x0, y0). A grid map at its own step is returned as it is."""
        if self.is_grid and (step is None or step == self.step):
            return self
        step = float(step or self.step)
        x0, x1, y0, y1 = self.region
        x = x0 + step * np.arange(int(np.floor((x1 - x0) / step + _EDGE)) + 1)
        y = y0 + step * np.arange(int(np.floor((y1 - y0) / step + _EDGE)) + 1)
        gy, gx = np.meshgrid(y, x, indexing="ij")
        prob = np.stack([self.lookup(gx, gy, yaw) for yaw in self.yaw])
        return TraversabilityMap.grid(np.clip(prob, 0.0, 1.0), x, y, self.yaw,
                                      self.classifier, dict(self.meta))

    def minimum(self) -> np.ndarray:
        """(ny, nx) the worst heading's probability at each cell of :meth:`to_grid`."""
        return self.to_grid().prob.min(axis=0)

    def traversable_share(self, threshold: float = TRAVERSABLE) -> float:
        """Share of :meth:`to_grid`'s cells traversable in every heading."""
        return float((self.minimum() >= threshold).mean())

    def lookup(self, x: np.ndarray | float, y: np.ndarray | float,
               yaw: np.ndarray | float) -> np.ndarray:
        """float32 P(traversable) at world poses (x, y in metres, yaw in radians; arrays
        broadcast together): bilinear on each of the two nearest headings' samples, linear
        between them and periodic over 2 pi. Poses outside the region (or not finite) are
        0 (not traversable).

        Fast for a planner's many poses: each heading's world-to-sample transform is
        precomputed and ``prob`` is kept as one flat float64 array with heading 0 repeated
        after the last (built on the first lookup, and again whenever ``prob`` is replaced),
        so each of a pose's eight neighbours is one ``take``; poses are computed
        ``LOOKUP_BLOCK`` at a time, so the temporaries stay in cache. Changing ``prob`` in
        place after a lookup is not seen: assign a new array (which is not checked: a
        non-finite P gives non-finite values around it, which the planner treats as
        blocked)."""
        x, y, yaw = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(y, np.float64),
                                        np.asarray(yaw, np.float64))
        table = self._table()
        out = np.empty(x.shape, np.float32)
        flat_out = out.reshape(-1)
        x, y, yaw = x.reshape(-1), y.reshape(-1), yaw.reshape(-1)
        for start in range(0, len(flat_out), LOOKUP_BLOCK):
            part = slice(start, start + LOOKUP_BLOCK)
            flat_out[part] = table.values(x[part], y[part], yaw[part])
        return out

    def _table(self) -> _Table:
        """The lookup's precomputed layout of ``prob`` (rebuilt when ``prob`` is replaced)."""
        table = self.__dict__.get("_table_cache")
        if table is None or table.source is not self.prob:
            table = _Table(self.prob, self.origin, self.axes, self.region)
            self.__dict__["_table_cache"] = table
        return table

    def with_prob(self, prob: np.ndarray, **meta: Any) -> TraversabilityMap:
        """The same map with ``prob`` replaced (e.g. calibrated), ``meta`` added."""
        return TraversabilityMap(prob, self.origin, self.axes, self.yaw, self.region,
                                 self.classifier, {**self.meta, **meta})

    def to_bytes(self) -> bytes:
        """Serialise deterministically: the same map always gives the same bytes."""
        arrays = {"prob": self.prob, "origin": self.origin, "axes": self.axes,
                  "yaw": self.yaw, "region": self.region}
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


def headings_of(count: int) -> np.ndarray:
    """K equally spaced headings 2 pi k / K, radians."""
    return 2 * np.pi * np.arange(count) / count


def sample_frames(axes: np.ndarray, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each heading's world-to-sample transform: (K, 2, 2) M and (K, 2) b with
    (column, row) = M (x, y) + b."""
    inverse = np.linalg.inv(np.swapaxes(axes, 1, 2))  # columns: the column and row steps
    return inverse, -np.einsum("kij,kj->ki", inverse, origin)


def check_map(prob: np.ndarray, origin: np.ndarray, axes: np.ndarray, yaw: np.ndarray,
              region: np.ndarray) -> None:
    """Raise ValueError, saying what is wrong, unless the arrays are a map (see the module
    docstring)."""
    if yaw.ndim != 1 or not len(yaw):
        raise ValueError(f"yaw must be a non-empty 1-D array, got shape {yaw.shape}")
    count = len(yaw)
    if prob.ndim != 3 or prob.shape[0] != count or 0 in prob.shape:
        raise ValueError(f"prob must be (K, nb, na) with K = {count} headings, got shape "
                         f"{prob.shape}")
    if origin.shape != (count, 2) or axes.shape != (count, 2, 2) or region.shape != (4,):
        raise ValueError(f"origin, axes and region must be ({count}, 2), ({count}, 2, 2) and "
                         f"(4,), got {origin.shape}, {axes.shape} and {region.shape}")
    for name, values in (("origin", origin), ("axes", axes), ("region", region)):
        if not np.isfinite(values).all():
            raise ValueError(f"{name} must be finite")
    if not (region[0] <= region[1] and region[2] <= region[3]):
        raise ValueError(f"region must be x0 <= x1, y0 <= y1, got {region.tolist()}")
    area = np.abs(np.linalg.det(axes))
    if not (area > 0).all():
        raise ValueError(f"axes of heading {int(np.argmin(area))} are not independent")
    _check_headings(yaw)
    _check_probabilities(prob)
    _check_coverage(prob, origin, axes, region)


def _check_axis(name: str, coords: np.ndarray) -> None:
    """An axis of cell coordinates must be finite, increasing and evenly spaced."""
    if coords.ndim != 1 or not len(coords):
        raise ValueError(f"{name} must be a non-empty 1-D array, got shape {coords.shape}")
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
    """P must lie within [0, 1] wherever it is not NaN (one pass when all do)."""
    inside = (prob >= 0.0) & (prob <= 1.0)  # False for NaN too
    if inside.all():
        return
    bad = ~inside & ~np.isnan(prob)
    if bad.any():
        raise ValueError(f"prob must lie within [0, 1], got {bad.sum()} value(s) outside, "
                         f"the first {_first_value(prob, bad)} (k, r, c)")


def _check_coverage(prob: np.ndarray, origin: np.ndarray, axes: np.ndarray,
                    region: np.ndarray) -> None:
    """Every element an interpolation inside the region can reach must be finite: the
    region's corners must map inside each heading's array, and the elements within one
    sample diagonal of the region must be finite."""
    count, nb, na = prob.shape
    matrix, offset = sample_frames(axes, origin)
    corners = np.array([[region[0], region[2]], [region[1], region[2]],
                        [region[1], region[3]], [region[0], region[3]]])
    at = np.einsum("kij,cj->kci", matrix, corners) + offset[:, None, :]  # (K, 4, col/row)
    lo = at.min(axis=1)
    hi = at.max(axis=1)
    outside = (lo < -_EDGE * 1e3).any(axis=1) | (hi[:, 0] > na - 1 + 1e-6) | (
        hi[:, 1] > nb - 1 + 1e-6)
    if outside.any():
        k = int(np.argmax(outside))
        raise ValueError(f"the region {region.tolist()} reaches outside heading {k}'s "
                         f"{nb} x {na} samples")
    if np.isfinite(prob).all():
        return
    rows, cols = np.meshgrid(np.arange(nb), np.arange(na), indexing="ij")
    for k in range(count):
        finite = np.isfinite(prob[k])
        if finite.all():
            continue
        diagonal = max(float(np.hypot(*(axes[k, 0] + axes[k, 1]))),
                       float(np.hypot(*(axes[k, 0] - axes[k, 1])))) * (1 - 1e-9)
        wx = origin[k, 0] + cols * axes[k, 0, 0] + rows * axes[k, 1, 0]
        wy = origin[k, 1] + cols * axes[k, 0, 1] + rows * axes[k, 1, 1]
        needed = ((wx >= region[0] - diagonal) & (wx <= region[1] + diagonal)
                  & (wy >= region[2] - diagonal) & (wy <= region[3] + diagonal))
        missing = needed & ~finite
        if missing.any():
            r, c = np.unravel_index(int(np.argmax(missing)), missing.shape)
            raise ValueError(f"prob must be finite where the region needs it, got "
                             f"{missing.sum()} NaN or infinite value(s), the first at "
                             f"[{k}, {r}, {c}] (k, r, c)")


def _first_value(values: np.ndarray, mask: np.ndarray) -> str:
    """The first value where ``mask`` holds, and where: ``nan at [0, 2, 5]``."""
    index = np.unravel_index(int(np.argmax(mask)), mask.shape)
    where = ", ".join(str(int(i)) for i in index)
    return f"{values[index]:g} at [{where}]"


def _origin_step(coords: np.ndarray) -> tuple[float, float]:
    """An equally spaced axis's first coordinate and spacing (1 for a single cell)."""
    n = len(coords)
    step = float((coords[-1] - coords[0]) / (n - 1)) if n > 1 else 1.0
    return float(coords[0]), step


class _Table:
    """:meth:`TraversabilityMap.lookup`'s layout: ``prob`` (K, nb, na) as one flat float64
    array with heading 0 repeated after the last, and each heading's world-to-sample
    transform."""

    def __init__(self, prob: np.ndarray, origin: np.ndarray, axes: np.ndarray,
                 region: np.ndarray):
        self.source = prob
        self.headings, self.nb, self.na = prob.shape
        self.flat = np.concatenate([prob, prob[:1]]).astype(np.float64).ravel()
        matrix, offset = sample_frames(axes, origin)
        self.matrix = np.concatenate([matrix, matrix[:1]])
        self.offset = np.concatenate([offset, offset[:1]])
        self.region = region
        span = max(float(region[1] - region[0]), float(region[3] - region[2]), 1.0)
        self.tolerance = _EDGE * span
        self.power_of_two = self.headings & (self.headings - 1) == 0  # k % K as k & (K - 1)

    def values(self, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """float64 values at 1-D poses."""
        x0, x1, y0, y1 = self.region
        tol = self.tolerance
        inside = (x >= x0 - tol) & (x <= x1 + tol) & (y >= y0 - tol) & (y <= y1 + tol)
        if not (np.abs(yaw) <= _FAST_YAW).all():  # huge or not finite: wrap first
            inside &= np.isfinite(yaw)
            yaw = np.mod(np.where(np.isfinite(yaw), yaw, 0.0), 2 * np.pi)
        x = np.where(inside, x, x0)  # keeps every index below in range
        y = np.where(inside, y, y0)
        fk = yaw * (self.headings / (2 * np.pi))
        k = np.floor(fk)
        tk = fk - k
        k = k.astype(np.int64)
        k = k & (self.headings - 1) if self.power_of_two else k % self.headings
        near = self._bilinear(k, x, y)
        far = self._bilinear(k + 1, x, y)  # heading K is heading 0 again
        far -= near
        far *= tk
        far += near
        far *= inside
        return far

    def _bilinear(self, k: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        m = self.matrix[k]
        b = self.offset[k]
        fc = m[:, 0, 0] * x + m[:, 0, 1] * y + b[:, 0]
        fr = m[:, 1, 0] * x + m[:, 1, 1] * y + b[:, 1]
        c, tc = _cell(fc, self.na)
        r, tr = _cell(fr, self.nb)
        base = (k * self.nb + r) * self.na + c
        p00 = self.flat.take(base)
        p01 = self.flat.take(base + int(self.na > 1))
        p10 = self.flat.take(base + self.na * int(self.nb > 1))
        p11 = self.flat.take(base + self.na * int(self.nb > 1) + int(self.na > 1))
        p01 -= p00
        p01 *= tc
        p00 += p01  # lerp along the row
        p11 -= p10
        p11 *= tc
        p10 += p11  # lerp along the next row
        p10 -= p00
        p10 *= tr
        p00 += p10
        return p00


def _cell(f: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Each sample coordinate's lower index (clamped to the array) and its fraction."""
    f = np.fmin(np.fmax(f, 0.0), count - 1.0)  # fmax turns NaN into 0
    i = np.minimum(f.astype(np.int64), max(count - 2, 0))
    return i, f - i
