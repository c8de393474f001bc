"""From the terrain config to heightmaps: which maps each set holds, and each map's heights.

A set is a list of :class:`MapSpec` (name, family, difficulty, seed). Families are dealt
round-robin, so every family appears in any set with at least as many maps as families;
each family's difficulties follow a randomly shifted van der Corput sequence, so any prefix
of a set covers the difficulty range evenly. That makes ``train12`` (``subset_of:
train60``) a fair sample of train60, and ``val``/``test`` (their own seeds) draws from the
same families and difficulties as train60 without sharing a single map with it. A set that
``extends`` another continues that set's sequence past its end (``train240`` is train60's
60 maps and 180 more drawn the same way), so train12, train60 and train240, and any subset
of the extension, are prefixes of one another and share their maps' rollouts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from quadtrav.errors import QuadtravError
from quadtrav.heightmap import Heightmap
from quadtrav.terrain.families import FAMILIES, MixedParams


@dataclass
class SetConfig:
    maps: int = 0
    """Number of maps in the set."""
    seed: int | None = None
    """Seed of the set's own maps; leave unset for a subset."""
    subset_of: str | None = None
    """Take the first ``maps`` maps of this other set instead of drawing new ones."""
    extends: str | None = None
    """Continue this other set (one with its own seed) to ``maps`` maps: its maps first,
    then the next ones of its sequence (named after it)."""


@dataclass
class TerrainConfig:
    size_m: float = 10.0
    """Side of the square map, metres."""
    resolution_m: float = 0.05
    """Sample spacing, metres."""
    difficulty: list[float] = field(default_factory=lambda: [0.3, 1.0])
    """Range of difficulties the sets span."""
    sets: dict[str, SetConfig] = field(default_factory=dict)
    families: dict[str, Any] = field(default_factory=dict)
    """Families dealt into the sets (in this order), each with its parameters."""


@dataclass(frozen=True)
class MapSpec:
    name: str
    source_set: str
    index: int
    family: str
    difficulty: float
    seed: int


def family_params(cfg: TerrainConfig, where: str) -> dict[str, Any]:
    """Validate every family's parameters against its dataclass; return them by name."""
    catalog: dict[str, Any] = {}
    for name, params in cfg.families.items():
        if name not in FAMILIES:
            raise QuadtravError(
                f"{where}: terrain.families.{name}",
                f"unknown terrain family (known: {', '.join(FAMILIES)})",
            )
        schema = FAMILIES[name].params
        try:
            merged = OmegaConf.merge(OmegaConf.structured(schema), params or {})
            catalog[name] = OmegaConf.to_object(merged)
        except OmegaConfBaseException as exc:
            key = getattr(exc, "full_key", "") or ""
            raise QuadtravError(
                f"{where}: terrain.families.{name}.{key}".rstrip("."),
                "unknown key" if "not in" in str(exc) else str(exc).splitlines()[0],
            ) from exc
    for name, params in catalog.items():
        if isinstance(params, MixedParams):
            for part in (*params.base, *params.features):
                if part not in FAMILIES or part == name:
                    raise QuadtravError(
                        f"{where}: terrain.families.{name}",
                        f"'{part}' is not a family it can mix (known: {', '.join(FAMILIES)})",
                    )
    return catalog


def validate(cfg: TerrainConfig, where: str) -> dict[str, Any]:
    """Check the whole terrain config before anything is written; return the catalog."""
    if not (cfg.resolution_m > 0 and np.isfinite(cfg.resolution_m)):
        raise QuadtravError(f"{where}: terrain.resolution_m", "must be a positive number")
    cells = cfg.size_m / cfg.resolution_m
    if not cfg.size_m > 0 or abs(cells - round(cells)) > 1e-6 or round(cells) < 2:
        raise QuadtravError(
            f"{where}: terrain.size_m",
            f"must be a positive multiple of resolution_m ({cfg.resolution_m}), got {cfg.size_m}",
        )
    lo, hi = cfg.difficulty
    if not 0.0 <= lo <= hi <= 1.0:
        raise QuadtravError(f"{where}: terrain.difficulty", "must be [low, high] within [0, 1]")
    if not cfg.families:
        raise QuadtravError(f"{where}: terrain.families", "no families configured")
    for name, spec in cfg.sets.items():
        key = f"{where}: terrain.sets.{name}"
        if spec.maps < 1:
            raise QuadtravError(key, "maps must be at least 1")
        given = [k for k in ("seed", "subset_of", "extends") if getattr(spec, k) is not None]
        if len(given) != 1:
            raise QuadtravError(key, "needs exactly one of seed, subset_of and extends, got "
                                     f"{', '.join(given) if given else 'none'}")
        if spec.subset_of is not None:
            parent = cfg.sets.get(spec.subset_of)
            if parent is None or parent.subset_of is not None:
                raise QuadtravError(key, f"subset_of '{spec.subset_of}' is not a set with a seed "
                                         "or an extension")
            if spec.maps > parent.maps:
                raise QuadtravError(key, f"has more maps than '{spec.subset_of}' ({parent.maps})")
        if spec.extends is not None:
            parent = cfg.sets.get(spec.extends)
            if parent is None or parent.seed is None:
                raise QuadtravError(key, f"extends '{spec.extends}', which is not a set with "
                                         "its own seed")
            if spec.maps < parent.maps:
                raise QuadtravError(key, f"has fewer maps than '{spec.extends}' "
                                         f"({parent.maps}) that it extends")
    return family_params(cfg, where)


def van_der_corput(n: int) -> float:
    """The n-th term (from n = 0) of the base-2 van der Corput sequence: 0, .5, .25, .75, ..."""
    value, scale = 0.0, 0.5
    while n:
        n, bit = divmod(n, 2)
        value += bit * scale
        scale /= 2
    return value


def plan_set(name: str, spec: SetConfig, families: list[str],
             difficulty: list[float]) -> list[MapSpec]:
    """The maps of a set that has its own seed."""
    assert spec.seed is not None
    rng = np.random.default_rng(spec.seed)
    shift = {family: rng.uniform() for family in families}
    count = {family: 0 for family in families}
    lo, hi = difficulty
    maps = []
    for index in range(spec.maps):
        family = families[index % len(families)]
        unit = (van_der_corput(count[family]) + shift[family]) % 1.0
        count[family] += 1
        seed = int(np.random.SeedSequence([spec.seed, index]).generate_state(1)[0])
        maps.append(MapSpec(
            name=f"{name}-{index:03d}-{family}", source_set=name, index=index, family=family,
            difficulty=round(lo + (hi - lo) * unit, 4), seed=seed,
        ))
    return maps


def plan(cfg: TerrainConfig) -> dict[str, list[MapSpec]]:
    """Every set's maps: a set with a seed draws its own, an extension continues its parent's
    sequence (the parent's maps first), a subset is a prefix of its parent."""
    families = list(cfg.families)
    planned = {
        name: plan_set(name, spec, families, cfg.difficulty)
        for name, spec in cfg.sets.items() if spec.seed is not None
    }
    for name, spec in cfg.sets.items():
        if spec.extends is not None:
            parent = cfg.sets[spec.extends]
            longer = SetConfig(maps=spec.maps, seed=parent.seed)
            planned[name] = plan_set(spec.extends, longer, families, cfg.difficulty)
    return {
        name: planned[spec.subset_of][: spec.maps] if spec.subset_of is not None
        else planned[name]
        for name, spec in cfg.sets.items()
    }


def generate_map(spec: MapSpec, cfg: TerrainConfig, catalog: dict[str, Any]) -> Heightmap:
    """The heightmap of one planned map: a pure function of the spec and the config."""
    n = int(round(cfg.size_m / cfg.resolution_m)) + 1
    params = catalog[spec.family]
    rng = np.random.default_rng(spec.seed)
    heights = FAMILIES[spec.family].generate(
        (n, n), cfg.resolution_m, spec.difficulty, rng, params, catalog
    )
    meta = {
        "name": spec.name,
        "source": "generated",
        "source_set": spec.source_set,
        "index": spec.index,
        "family": spec.family,
        "difficulty": spec.difficulty,
        "seed": spec.seed,
        "resolution_m": cfg.resolution_m,
        "size_m": cfg.size_m,
        "params": OmegaConf.to_container(OmegaConf.structured(params)),
    }
    return Heightmap(heights=heights, resolution=cfg.resolution_m, meta=meta)
