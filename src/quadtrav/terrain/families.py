"""Terrain families: pure functions of (shape, resolution, difficulty, rng, params, catalog).

Each family writes a height array in metres and is registered by name in :data:`FAMILIES`
together with its parameter dataclass. ``difficulty`` in [0, 1] spans easy to impossible
for a quadruped about 0.5 m tall: each family's severity parameter is a ``[easy, hard]``
pair interpolated linearly by difficulty, so a config reads as the range it spans.

Two properties every family keeps, and the tests check:

- **bounded**: the severity parameter bounds the map (hills and slopes never exceed their
  slope, stairs their step, noise its amplitude, obstacles their height);
- **monotone**: the random layout (positions, sizes, headings) is drawn the same way
  whatever the difficulty, and difficulty only scales its severity, so with one seed a
  harder map is the same map, harsher.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage

Shape = tuple[int, int]
Catalog = Mapping[str, Any]
"""The configured parameters of every family, by name (composite families use it)."""
FamilyFn = Callable[[Shape, float, float, np.random.Generator, Any, Catalog], np.ndarray]


@dataclass(frozen=True)
class Family:
    name: str
    params: type
    generate: FamilyFn
    doc: str


FAMILIES: dict[str, Family] = {}


def family(name: str, params: type) -> Callable[[FamilyFn], FamilyFn]:
    """Register ``fn`` as the terrain family ``name`` with parameter dataclass ``params``."""

    def register(fn: FamilyFn) -> FamilyFn:
        FAMILIES[name] = Family(name, params, fn, (fn.__doc__ or "").strip().splitlines()[0])
        return fn

    return register


def lerp(span: list[float] | tuple[float, float], difficulty: float) -> float:
    """Interpolate an ``[easy, hard]`` pair at ``difficulty`` in [0, 1]."""
    easy, hard = span
    return float(easy + (hard - easy) * difficulty)


def _grid(shape: Shape, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    ny, nx = shape
    y, x = np.mgrid[0:ny, 0:nx].astype(np.float64) * resolution
    return x, y


def _local(x: np.ndarray, y: np.ndarray, cx: float, cy: float,
           yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """Grid coordinates in the frame of a feature centred at (cx, cy), turned by ``yaw``."""
    dx, dy = x - cx, y - cy
    return dx * np.cos(yaw) + dy * np.sin(yaw), -dx * np.sin(yaw) + dy * np.cos(yaw)


def _along(shape: Shape, resolution: float, rng: np.random.Generator) -> np.ndarray:
    """Signed distance along a random heading from a random point near the map centre."""
    x, y = _grid(shape, resolution)
    heading = rng.uniform(0.0, np.pi)
    cx, cy = x.max() / 2, y.max() / 2
    ox, oy = rng.uniform(-0.1, 0.1, size=2) * (cx, cy)
    return (x - cx - ox) * np.cos(heading) + (y - cy - oy) * np.sin(heading)


# ---------------------------------------------------------------------------------------
# smooth hills


@dataclass
class HillsParams:
    slope_deg: list[float] = field(default_factory=lambda: [0.0, 40.0])
    """Steepest slope anywhere on the map, [easy, hard], degrees."""
    feature_m: float = 1.5
    """Typical hill radius, metres (the low-pass filter's scale)."""


@family("hills", HillsParams)
def hills(shape: Shape, resolution: float, difficulty: float,
          rng: np.random.Generator, p: HillsParams, catalog: Catalog) -> np.ndarray:
    """Smooth hills: low-pass filtered noise scaled so its steepest slope is the target."""
    noise = rng.standard_normal(shape)
    smooth = ndimage.gaussian_filter(noise, sigma=p.feature_m / resolution / 2, mode="reflect")
    smooth -= smooth.mean()
    gy, gx = np.gradient(smooth, resolution)
    steepest = float(np.hypot(gx, gy).max())
    target = np.tan(np.radians(lerp(p.slope_deg, difficulty)))
    return smooth * (target / steepest if steepest > 0 else 0.0)


# ---------------------------------------------------------------------------------------
# slopes and ramps


@dataclass
class SlopesParams:
    slope_deg: list[float] = field(default_factory=lambda: [0.0, 40.0])
    """Ramp angle, [easy, hard], degrees."""
    run_m: list[float] = field(default_factory=lambda: [2.5, 4.0])
    """Horizontal length of each ramp, drawn uniformly from this range, metres."""
    plateau_m: list[float] = field(default_factory=lambda: [1.0, 3.0])
    """Width of the flat top (or bottom), drawn uniformly from this range, metres."""


@family("slopes", SlopesParams)
def slopes(shape: Shape, resolution: float, difficulty: float,
           rng: np.random.Generator, p: SlopesParams, catalog: Catalog) -> np.ndarray:
    """A ridge or trench across the map: flat, ramp, plateau, ramp, flat, at any heading."""
    s = _along(shape, resolution, rng)
    run = rng.uniform(*p.run_m)
    plateau = rng.uniform(*p.plateau_m)
    sign = rng.choice([-1.0, 1.0])
    from_edge = np.clip(run - np.maximum(np.abs(s) - plateau / 2, 0.0), 0.0, run)
    return sign * np.tan(np.radians(lerp(p.slope_deg, difficulty))) * from_edge


# ---------------------------------------------------------------------------------------
# stairs


@dataclass
class StairsParams:
    step_m: list[float] = field(default_factory=lambda: [0.0, 0.30])
    """Riser height, [easy, hard], metres."""
    tread_m: list[float] = field(default_factory=lambda: [0.25, 0.40])
    """Tread depth, drawn uniformly from this range, metres."""
    steps: list[int] = field(default_factory=lambda: [4, 8])
    """Steps per flight, drawn uniformly from this inclusive range."""
    landing_m: list[float] = field(default_factory=lambda: [1.0, 2.0])
    """Width of the landing between the flights up and down, metres."""


@family("stairs", StairsParams)
def stairs(shape: Shape, resolution: float, difficulty: float,
           rng: np.random.Generator, p: StairsParams, catalog: Catalog) -> np.ndarray:
    """Stairs up to a landing and down again (or down into a pit and up), at any heading."""
    s = _along(shape, resolution, rng)
    tread = max(rng.uniform(*p.tread_m), 2 * resolution)
    n_steps = int(rng.integers(p.steps[0], p.steps[1] + 1))
    landing = rng.uniform(*p.landing_m)
    sign = rng.choice([-1.0, 1.0])
    from_landing = np.maximum(np.abs(s) - landing / 2, 0.0)
    level = np.clip(n_steps - np.ceil(from_landing / tread), 0, n_steps)
    return sign * lerp(p.step_m, difficulty) * level + 0.0


# ---------------------------------------------------------------------------------------
# rough noise


@dataclass
class RoughParams:
    amplitude_m: list[float] = field(default_factory=lambda: [0.0, 0.25])
    """Heights stay within +- this amplitude, [easy, hard], metres."""
    cell_m: float = 0.15
    """Spacing of the random height samples that are bilinearly interpolated, metres."""


@family("rough", RoughParams)
def rough(shape: Shape, resolution: float, difficulty: float,
          rng: np.random.Generator, p: RoughParams, catalog: Catalog) -> np.ndarray:
    """Rough ground: uniform random heights on a coarse lattice, bilinearly interpolated."""
    ny, nx = shape
    step = max(p.cell_m / resolution, 1.0)
    coarse = rng.uniform(-1.0, 1.0, size=(int(np.ceil((ny - 1) / step)) + 2,
                                          int(np.ceil((nx - 1) / step)) + 2))
    rows, cols = np.mgrid[0:ny, 0:nx] / step
    field_ = ndimage.map_coordinates(coarse, [rows, cols], order=1, mode="nearest")
    return lerp(p.amplitude_m, difficulty) * field_


# ---------------------------------------------------------------------------------------
# rocks and box obstacles


@dataclass
class RocksParams:
    height_m: list[float] = field(default_factory=lambda: [0.0, 0.5])
    """Tallest obstacle, [easy, hard], metres; each is 50-100% of it."""
    count: int = 60
    """Obstacles per 100 m^2."""
    size_m: list[float] = field(default_factory=lambda: [0.2, 1.0])
    """Footprint side (box) or diameter (rock), drawn from this range, metres."""
    box_share: float = 0.5
    """Share of obstacles that are boxes; the rest are rounded rocks."""


@family("rocks", RocksParams)
def rocks(shape: Shape, resolution: float, difficulty: float,
          rng: np.random.Generator, p: RocksParams, catalog: Catalog) -> np.ndarray:
    """Rocks (ellipsoidal caps) and boxes at random positions and headings on flat ground."""
    x, y = _grid(shape, resolution)
    area = x.max() * y.max()
    top = lerp(p.height_m, difficulty)
    out = np.zeros(shape)
    for _ in range(int(round(p.count * area / 100.0))):
        cx, cy = rng.uniform(0, x.max()), rng.uniform(0, y.max())
        a, b = rng.uniform(*p.size_m, size=2) / 2
        yaw = rng.uniform(0, np.pi)
        height = top * rng.uniform(0.5, 1.0)
        is_box = rng.uniform() < p.box_share
        u, v = _local(x, y, cx, cy, yaw)
        if is_box:
            bump = np.where((np.abs(u) <= a) & (np.abs(v) <= b), height, 0.0)
        else:
            bump = height * np.sqrt(np.clip(1.0 - (u / a) ** 2 - (v / b) ** 2, 0.0, None))
        np.maximum(out, bump, out=out)
    return out


# ---------------------------------------------------------------------------------------
# holes and craters


@dataclass
class HolesParams:
    depth_m: list[float] = field(default_factory=lambda: [0.0, 0.5])
    """Deepest hole, [easy, hard], metres; each is 50-100% of it."""
    count: int = 30
    """Holes and craters per 100 m^2."""
    size_m: list[float] = field(default_factory=lambda: [0.4, 1.5])
    """Hole side or crater diameter, drawn from this range, metres."""
    crater_share: float = 0.5
    """Share of craters (bowls with a raised rim); the rest are square-edged pits."""
    rim_ratio: float = 0.25
    """Crater rim height as a share of the crater's depth."""


@family("holes", HolesParams)
def holes(shape: Shape, resolution: float, difficulty: float,
          rng: np.random.Generator, p: HolesParams, catalog: Catalog) -> np.ndarray:
    """Square pits and round craters with a low rim, on flat ground."""
    x, y = _grid(shape, resolution)
    area = x.max() * y.max()
    deepest = lerp(p.depth_m, difficulty)
    pits = np.zeros(shape)
    rims = np.zeros(shape)
    for _ in range(int(round(p.count * area / 100.0))):
        cx, cy = rng.uniform(0, x.max()), rng.uniform(0, y.max())
        size = rng.uniform(*p.size_m)
        yaw = rng.uniform(0, np.pi)
        depth = deepest * rng.uniform(0.5, 1.0)
        is_crater = rng.uniform() < p.crater_share
        u, v = _local(x, y, cx, cy, yaw)
        if is_crater:
            r = np.hypot(u, v) / (size / 2)
            np.minimum(pits, np.where(r < 1.0, -depth * (1.0 - r**2), 0.0), out=pits)
            rim = p.rim_ratio * depth * np.clip(1.0 - ((r - 1.15) / 0.25) ** 2, 0.0, None)
            np.maximum(rims, rim, out=rims)
        else:
            inside = (np.abs(u) <= size / 2) & (np.abs(v) <= size / 2)
            np.minimum(pits, np.where(inside, -depth, 0.0), out=pits)
    return np.where(pits < 0.0, pits, rims)


# ---------------------------------------------------------------------------------------
# rails and bars


@dataclass
class RailsParams:
    height_m: list[float] = field(default_factory=lambda: [0.0, 0.3])
    """Tallest bar, [easy, hard], metres; each is 70-100% of it."""
    width_m: list[float] = field(default_factory=lambda: [0.05, 0.2])
    """Bar width, drawn from this range, metres."""
    spacing_m: list[float] = field(default_factory=lambda: [0.6, 1.5])
    """Distance between parallel bars, drawn from this range, metres."""
    crossed_share: float = 0.3
    """Share of maps that get a second, perpendicular set of bars (a grid)."""


@family("rails", RailsParams)
def rails(shape: Shape, resolution: float, difficulty: float,
          rng: np.random.Generator, p: RailsParams, catalog: Catalog) -> np.ndarray:
    """Parallel bars across the map at a random heading, sometimes crossed by a second set."""
    x, y = _grid(shape, resolution)
    top = lerp(p.height_m, difficulty)
    out = np.zeros(shape)
    heading = rng.uniform(0.0, np.pi)
    crossed = rng.uniform() < p.crossed_share
    for angle in (heading, heading + np.pi / 2) if crossed else (heading,):
        s = x * np.cos(angle) + y * np.sin(angle)
        position = s.min() + rng.uniform(0.0, p.spacing_m[1])
        while position < s.max():
            width = rng.uniform(*p.width_m)
            height = top * rng.uniform(0.7, 1.0)
            np.maximum(out, np.where(np.abs(s - position) <= width / 2, height, 0.0), out=out)
            position += rng.uniform(*p.spacing_m)
    return out


# ---------------------------------------------------------------------------------------
# mixed


@dataclass
class MixedParams:
    base: dict[str, float] = field(default_factory=lambda: {"hills": 0.5, "rough": 0.3})
    """Families always present, each at (this share x the map's difficulty)."""
    features: dict[str, float] = field(
        default_factory=lambda: {"rocks": 1.0, "holes": 1.0, "rails": 1.0, "stairs": 1.0}
    )
    """Families to choose features from, each at (this share x the map's difficulty)."""
    features_per_map: int = 2
    """How many of ``features`` each mixed map gets."""


@family("mixed", MixedParams)
def mixed(shape: Shape, resolution: float, difficulty: float,
          rng: np.random.Generator, p: MixedParams, catalog: Catalog) -> np.ndarray:
    """The sum of the base families and a random choice of feature families."""
    names = sorted(p.features)
    chosen = rng.choice(names, size=min(p.features_per_map, len(names)), replace=False)
    parts = [(name, p.base[name]) for name in sorted(p.base)]
    parts += [(str(name), p.features[str(name)]) for name in sorted(chosen)]
    out = np.zeros(shape)
    for name, share in parts:
        component = FAMILIES[name]
        child = np.random.default_rng(rng.integers(2**63))
        params = catalog[name] if name in catalog else component.params()
        out += component.generate(shape, resolution, share * difficulty, child, params, catalog)
    return out
