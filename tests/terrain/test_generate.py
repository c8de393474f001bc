from pathlib import Path

import pytest

from quadtrav.config import compose, section
from quadtrav.errors import QuadtravError
from quadtrav.terrain.families import FAMILIES
from quadtrav.terrain.generate import (
    SetConfig,
    TerrainConfig,
    generate_map,
    plan,
    validate,
    van_der_corput,
)


@pytest.fixture(scope="module")
def default():
    return section(compose(), "terrain", TerrainConfig)


@pytest.fixture(scope="module")
def sets(default):
    return plan(default)


def test_default_sets(sets):
    assert {name: len(maps) for name, maps in sets.items()} == {
        "train60": 60, "train12": 12, "val": 16, "test": 24}


def test_train12_is_the_first_12_of_train60(sets):
    assert sets["train12"] == sets["train60"][:12]


def test_held_out_sets_share_no_map_or_seed_with_training(sets):
    train = {m.seed for m in sets["train60"]}
    for held_out in ("val", "test"):
        assert not train & {m.seed for m in sets[held_out]}
    assert not {m.seed for m in sets["val"]} & {m.seed for m in sets["test"]}


@pytest.mark.parametrize("name", ["train12", "val", "test"])
def test_every_family_in_every_set(sets, name):
    assert {m.family for m in sets[name]} == set(FAMILIES)


def test_difficulties_cover_the_range_per_family(default, sets):
    lo, hi = default.difficulty
    for family in FAMILIES:
        levels = sorted(m.difficulty for m in sets["train60"] if m.family == family)
        assert lo <= levels[0] < lo + 0.3 * (hi - lo), (family, levels)
        assert hi - 0.3 * (hi - lo) < levels[-1] <= hi, (family, levels)
        gaps = [b - a for a, b in zip(levels, levels[1:], strict=False)]
        assert max(gaps) < 0.35 * (hi - lo), (family, levels)


def test_van_der_corput():
    assert [van_der_corput(n) for n in range(5)] == [0.0, 0.5, 0.25, 0.75, 0.125]


def test_same_config_same_bytes(default):
    catalog = validate(default, "params.yaml")
    spec = plan(default)["test"][7]
    assert generate_map(spec, default, catalog).to_bytes() == \
        generate_map(spec, default, catalog).to_bytes()


def test_map_metadata(default):
    catalog = validate(default, "params.yaml")
    spec = plan(default)["val"][2]
    heightmap = generate_map(spec, default, catalog)
    assert heightmap.shape == (201, 201)
    assert heightmap.extent == pytest.approx((10.0, 10.0))
    assert {k: heightmap.meta[k] for k in ("family", "difficulty", "seed", "resolution_m")} == {
        "family": spec.family, "difficulty": spec.difficulty, "seed": spec.seed,
        "resolution_m": 0.05}


def bad(default, **changes):
    cfg = TerrainConfig(**{**default.__dict__, **changes})
    with pytest.raises(QuadtravError) as error:
        validate(cfg, "params.yaml")
    return str(error.value)


def test_unknown_family_is_named(default):
    families = {**default.families, "lava": {}}
    message = bad(default, families=families)
    assert "terrain.families.lava" in message and "unknown terrain family" in message


def test_mistyped_family_parameter_is_named(default):
    families = {**default.families, "stairs": {"step_hieght_m": [0, 0.2]}}
    assert "terrain.families.stairs.step_hieght_m: unknown key" in bad(default, families=families)


def test_mixed_of_unknown_family_is_named(default):
    families = {**default.families, "mixed": {"base": {"lava": 1.0}}}
    assert "'lava' is not a family" in bad(default, families=families)


@pytest.mark.parametrize(("changes", "key"), [
    ({"resolution_m": 0.0}, "terrain.resolution_m"),
    ({"resolution_m": -0.1}, "terrain.resolution_m"),
    ({"size_m": 10.03}, "terrain.size_m"),
    ({"difficulty": [0.5, 1.5]}, "terrain.difficulty"),
    ({"sets": {"a": SetConfig(maps=3)}}, "terrain.sets.a"),
    ({"sets": {"a": SetConfig(maps=3, subset_of="b")}}, "terrain.sets.a"),
])
def test_bad_config_is_named(default, changes, key):
    assert key in bad(default, **changes)


def test_planning_writes_nothing(default, tmp_path: Path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    plan(default)
    assert list(tmp_path.iterdir()) == []


def test_the_scaling_sets_are_prefixes_of_one_another():
    sets = plan(section(compose(["+profile=scaling"]), "terrain", TerrainConfig))
    sizes = {"train12": 12, "train30": 30, "train60": 60, "train120": 120, "train240": 240}
    assert {name: len(sets[name]) for name in sizes} == sizes
    order = sorted(sizes, key=sizes.get)
    for small, large in zip(order, order[1:], strict=False):
        assert sets[small] == sets[large][: sizes[small]], (small, large)
    # the extension continues train60's sequence: new maps, new seeds, every family dealt
    extra = sets["train240"][60:]
    assert not {m.seed for m in extra} & {m.seed for m in sets["train60"]}
    assert {m.family for m in extra} == {m.family for m in sets["train60"]}
    assert len({m.name for m in sets["train240"]}) == 240
    # the default sets are unchanged by the profile
    assert sets["train60"] == plan(section(compose(), "terrain", TerrainConfig))["train60"]


@pytest.mark.parametrize(("spec", "problem"), [
    (SetConfig(maps=3, seed=1, subset_of="train60"), "exactly one of seed, subset_of"),
    (SetConfig(maps=30, extends="train12"), "not a set with its own seed"),
    (SetConfig(maps=30, extends="train60"), "fewer maps than 'train60'"),
])
def test_a_bad_extension_is_named(default, spec, problem):
    message = bad(default, sets={**default.sets, "extra": spec})
    assert "terrain.sets.extra" in message and problem in message
