"""The map format: grid and lattice maps, lookups, files and their checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from quadtrav.errors import QuadtravError
from quadtrav.maps.format import TraversabilityMap, headings_of
from quadtrav.npz import npz_bytes


def small_map() -> TraversabilityMap:
    rng = np.random.default_rng(2)
    prob = rng.random((4, 3, 5)).astype(np.float32)
    return TraversabilityMap.grid(prob, x=0.5 + 0.1 * np.arange(5), y=1.0 + 0.2 * np.arange(3),
                                  yaw=headings_of(4), classifier="random",
                                  meta={"heightmap": "none"})


def rotated_map() -> TraversabilityMap:
    """Heading k's samples on its own lattice: 0.1 m steps rotated by yaw_k, NaN where the
    region (1 x 1 m at (2, 2)) does not reach."""
    count, step, n = 4, 0.1, 40
    yaw = headings_of(count) + 0.0
    axes = np.array([[[step * np.cos(a), step * np.sin(a)], [-step * np.sin(a), step * np.cos(a)]]
                     for a in yaw])
    origin = np.array([[2.5, 2.5]] * count) - n / 2 * (axes[:, 0] + axes[:, 1])
    rng = np.random.default_rng(3)
    prob = rng.random((count, n, n)).astype(np.float32)
    prob[:, :4] = np.nan  # far from the region: not needed
    return TraversabilityMap(prob, origin, axes, yaw, np.array([2.0, 3.0, 2.0, 3.0]), "lattice")


def test_minimum_is_over_headings():
    tmap = small_map()
    np.testing.assert_array_equal(tmap.minimum(), tmap.prob.min(axis=0))
    assert tmap.minimum().shape == (3, 5) and tmap.is_grid


def test_save_and_load_round_trip_deterministically(tmp_path):
    for tmap in (small_map(), rotated_map()):
        path = tmap.save(tmp_path / "map.npz")
        loaded = TraversabilityMap.load(path)
        for key in ("prob", "origin", "axes", "yaw", "region"):
            np.testing.assert_array_equal(getattr(loaded, key), getattr(tmap, key))
        assert loaded.classifier == tmap.classifier and loaded.meta == tmap.meta
        assert loaded.save(tmp_path / "again.npz").read_bytes() == path.read_bytes()


def test_lookup_interpolates_within_the_map_and_is_zero_outside():
    tmap = small_map()
    k, iy, ix = (a.ravel() for a in np.meshgrid(range(4), range(3), range(5), indexing="ij"))
    at_grid = tmap.lookup(tmap.x[ix], tmap.y[iy], tmap.yaw[k])
    np.testing.assert_allclose(at_grid, tmap.prob[k, iy, ix], atol=1e-6)
    p = tmap.prob.astype(np.float64)
    x, y = tmap.x[1], tmap.y[2]
    # halfway between headings 1 and 2, and between the last heading and 2 pi = heading 0
    assert tmap.lookup(x, y, 0.75 * np.pi) == pytest.approx((p[1, 2, 1] + p[2, 2, 1]) / 2)
    wrap = (p[3, 2, 1] + p[0, 2, 1]) / 2
    assert tmap.lookup(x, y, 1.75 * np.pi) == pytest.approx(wrap, abs=1e-6)
    assert tmap.lookup(x, y, -0.25 * np.pi) == pytest.approx(wrap, abs=1e-6)
    assert tmap.lookup(x, y, 0.75 * np.pi + 4 * np.pi) == pytest.approx(
        tmap.lookup(x, y, 0.75 * np.pi), abs=1e-6)
    # bilinear between cells: the centre of four cells at heading 0 is their mean
    centre = tmap.lookup((tmap.x[1] + tmap.x[2]) / 2, (tmap.y[0] + tmap.y[1]) / 2, 0.0)
    assert centre == pytest.approx(p[0, 0:2, 1:3].mean(), abs=1e-6)
    # outside (any side) and non-finite poses are not traversable
    outside = tmap.lookup([0.49, 0.91, 0.6, 0.6, np.nan], [1.2, 1.2, 0.99, 1.41, 1.2], 0.0)
    np.testing.assert_array_equal(outside, 0.0)
    assert tmap.lookup(np.full((2, 3), x), y, 0.0).shape == (2, 3)


def test_lookup_on_a_rotated_lattice_is_bilinear_in_its_own_frame():
    tmap = rotated_map()
    k = 1  # 90 degrees: columns run along +y, rows along -x
    r, c = 22, 17
    x0, y0 = tmap.origin[k] + c * tmap.axes[k, 0] + r * tmap.axes[k, 1]
    assert tmap.lookup(x0, y0, tmap.yaw[k]) == pytest.approx(tmap.prob[k, r, c], abs=1e-6)
    mid = tmap.origin[k] + (c + 0.5) * tmap.axes[k, 0] + (r + 0.5) * tmap.axes[k, 1]
    expected = tmap.prob[k, r:r + 2, c:c + 2].astype(np.float64).mean()
    assert tmap.lookup(*mid, tmap.yaw[k]) == pytest.approx(expected, abs=1e-6)
    assert tmap.lookup(1.99, 2.5, 0.0) == 0.0 and tmap.lookup(2.01, 2.5, 0.0) > 0.0
    assert not tmap.is_grid
    with pytest.raises(ValueError, match="to_grid"):
        _ = tmap.x
    grid = tmap.to_grid()
    assert grid.is_grid and grid.prob.shape == (4, 11, 11)
    np.testing.assert_allclose(grid.x, 2.0 + 0.1 * np.arange(11))
    np.testing.assert_allclose(grid.prob[2, 3, 4], tmap.lookup(2.4, 2.3, np.pi), atol=1e-6)


def map_file(path: Path, **changes) -> Path:
    """:func:`small_map` written to ``path`` with some arrays replaced, as any tool might."""
    tmap = small_map()
    arrays = {"prob": tmap.prob, "origin": tmap.origin, "axes": tmap.axes, "yaw": tmap.yaw,
              "region": tmap.region, **changes}
    path.write_bytes(npz_bytes(arrays, {"classifier": "random"}))
    return path


def with_cell(value: float) -> np.ndarray:
    prob = small_map().prob.copy()
    prob[2, 1, 3] = value
    return prob


AXES = small_map().axes
BAD_MAPS = {  # what is wrong: (the arrays replaced, what the error says)
    "nan": ({"prob": with_cell(np.nan)}, "prob must be finite where the region needs it, got "
                                         "1 NaN or infinite value(s), the first at [2, 1, 3]"),
    "inf": ({"prob": with_cell(-np.inf)}, "prob must lie within [0, 1]"),
    "above 1": ({"prob": with_cell(1.5)}, "prob must lie within [0, 1], got 1 value(s) "
                                          "outside, the first 1.5 at [2, 1, 3]"),
    "below 0": ({"prob": with_cell(-0.01)}, "prob must lie within [0, 1]"),
    "shape": ({"prob": np.zeros((3, 5, 3), np.float32)}, "prob must be (K, nb, na) with K = 4"),
    "region too large": ({"region": np.array([0.5, 1.0, 1.0, 1.5])},
                         "the region [0.5, 1.0, 1.0, 1.5] reaches outside heading 0's 3 x 5"),
    "region inverted": ({"region": np.array([0.9, 0.5, 1.0, 1.4])}, "region must be x0 <= x1"),
    "axes parallel": ({"axes": np.tile([[0.1, 0.0], [0.2, 0.0]], (4, 1, 1))},
                      "axes of heading 0 are not independent"),
    "axes shape": ({"axes": AXES[:, 0]}, "origin, axes and region must be (4, 2), (4, 2, 2)"),
    "nan origin": ({"origin": np.full((4, 2), np.nan)}, "origin must be finite"),
    "headings in degrees": ({"yaw": np.array([0.0, 90.0, 180.0, 270.0])},
                            "yaw must be 2 pi k / 4 for k = 0..3, got 90 at [1]"),
    "headings from -pi": ({"yaw": headings_of(4) - np.pi}, "yaw must be"),
    "headings unordered": ({"yaw": 2 * np.pi * np.array([0, 2, 1, 3]) / 4}, "yaw must be"),
    "no headings": ({"yaw": np.zeros(0), "prob": np.zeros((0, 3, 5), np.float32)},
                    "yaw must be a non-empty 1-D array"),
    "text": ({"prob": np.full((4, 3, 5), "0.5")}, "prob must hold real numbers, got dtype <U3"),
    "complex": ({"yaw": np.zeros(4, complex)}, "yaw must hold real numbers"),
}


@pytest.mark.parametrize("fault", sorted(BAD_MAPS))
def test_a_bad_map_file_is_one_error_naming_it(tmp_path, fault):
    changes, problem = BAD_MAPS[fault]
    path = map_file(tmp_path / "bad.npz", **changes)
    with pytest.raises(QuadtravError) as caught:
        TraversabilityMap.load(path)
    assert caught.value.where == str(path)
    assert caught.value.problem.startswith("not a traversability map (")
    assert problem in caught.value.problem and "\n" not in str(caught.value)


def test_a_bad_map_is_refused_when_made_too():
    tmap = small_map()
    with pytest.raises(ValueError, match="prob must be finite"):
        TraversabilityMap.grid(with_cell(np.nan), tmap.x, tmap.y, tmap.yaw)
    with pytest.raises(ValueError, match="x must be evenly spaced, got steps from 0.05 to"):
        TraversabilityMap.grid(tmap.prob, [0.5, 0.6, 0.7, 0.85, 0.9], tmap.y, tmap.yaw)
    with pytest.raises(ValueError, match="y must increase"):
        TraversabilityMap.grid(tmap.prob, tmap.x, [1.4, 1.2, 1.0], tmap.yaw)


def test_nan_outside_what_the_region_needs_is_allowed():
    tmap = rotated_map()
    assert np.isnan(tmap.prob).any() and tmap.lookup(2.5, 2.5, 0.3) > 0
    prob = tmap.prob.copy()
    prob[0, 20, 20] = np.nan  # the region's centre at heading 0
    with pytest.raises(ValueError, match="finite where the region needs it"):
        tmap.with_prob(prob)


def test_float_rounded_headings_still_load(tmp_path):
    """float32 headings (another tool's file) are within the tolerance."""
    tmap = small_map()
    loaded = TraversabilityMap.load(map_file(tmp_path / "f32.npz",
                                             yaw=tmap.yaw.astype(np.float32)))
    np.testing.assert_array_equal(loaded.yaw, tmap.yaw.astype(np.float32).astype(np.float64))
    single = TraversabilityMap.grid(tmap.prob[:1, :1, :1], tmap.x[:1], tmap.y[:1], np.zeros(1))
    assert single.prob.shape == (1, 1, 1) and single.lookup(0.5, 1.0, 2.0) == tmap.prob[0, 0, 0]
