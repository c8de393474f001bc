import zipfile
from pathlib import Path

import numpy as np
import pytest

from quadtrav.errors import QuadtravError
from quadtrav.heightmap import Heightmap


def make(heights=None, resolution=0.05, **meta) -> Heightmap:
    rng = np.random.default_rng(0)
    return Heightmap(heights if heights is not None else rng.normal(size=(21, 31)),
                     resolution, {"name": "m", **meta})


def test_round_trip(tmp_path: Path):
    original = make(family="hills", difficulty=0.5)
    loaded = Heightmap.load(original.save(tmp_path / "m.npz"))
    np.testing.assert_array_equal(loaded.heights, original.heights)
    assert loaded.heights.dtype == np.float32
    assert loaded.resolution == 0.05
    assert loaded.meta == original.meta
    assert loaded.shape == (21, 31)
    assert loaded.extent == pytest.approx((1.5, 1.0))


def test_plain_numpy_reads_it(tmp_path: Path):
    path = make().save(tmp_path / "m.npz")
    with np.load(path) as archive:
        assert archive["heights"].shape == (21, 31)
        assert float(archive["resolution"]) == 0.05


def test_same_heightmap_same_bytes(tmp_path: Path):
    a = make().save(tmp_path / "a.npz").read_bytes()
    b = make().save(tmp_path / "b.npz").read_bytes()
    assert a == b


@pytest.mark.parametrize(("heights", "problem"), [
    (np.full((5, 5), np.nan), "NaN or inf"),
    (np.array([[0.0, np.inf], [0.0, 0.0]]), "NaN or inf"),
    (np.zeros((4, 4, 3)), "2-D"),
    (np.zeros(10), "2-D"),
    (np.zeros((1, 9)), "at least 2 x 2"),
])
def test_bad_heights_are_refused_before_writing(tmp_path: Path, heights, problem):
    path = tmp_path / "bad.npz"
    with pytest.raises(QuadtravError, match=problem) as error:
        make(heights=heights).save(path)
    assert str(path) in str(error.value)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("resolution", [0.0, -0.05, float("nan")])
def test_bad_resolution_is_refused(tmp_path: Path, resolution):
    with pytest.raises(QuadtravError, match="resolution must be a positive"):
        make(resolution=resolution).save(tmp_path / "bad.npz")


def test_nan_in_a_file_is_named_on_load(tmp_path: Path):
    path = tmp_path / "nan.npz"
    heights = np.zeros((4, 4), np.float32)
    heights[2, 3] = np.nan
    np.savez(path, heights=heights, resolution=0.1)
    with pytest.raises(QuadtravError, match=r"nan\.npz: heights contain 1 NaN or inf value\(s\), "
                                            r"the first at row 2, column 3"):
        Heightmap.load(path)


def test_corrupt_file_is_named(tmp_path: Path):
    path = tmp_path / "corrupt.npz"
    make().save(path)
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(QuadtravError, match="corrupt.npz: cannot read heightmap"):
        Heightmap.load(path)


def test_foreign_archive_is_named(tmp_path: Path):
    path = tmp_path / "other.npz"
    np.savez(path, elevation=np.zeros((3, 3)))
    with pytest.raises(QuadtravError, match="missing array"):
        Heightmap.load(path)


def test_missing_file_is_named(tmp_path: Path):
    with pytest.raises(QuadtravError, match="nope.npz: no such heightmap file"):
        Heightmap.load(tmp_path / "nope.npz")


def test_archive_timestamps_are_fixed(tmp_path: Path):
    with zipfile.ZipFile(make().save(tmp_path / "m.npz")) as archive:
        assert {info.date_time for info in archive.infolist()} == {(1980, 1, 1, 0, 0, 0)}


def test_height_at_interpolates_a_plane_exactly():
    ys, xs = np.mgrid[0:11, 0:21] * 0.1
    plane = Heightmap(0.5 * xs - 0.25 * ys + 1.0, 0.1)
    x = np.array([0.0, 0.37, 1.234, 2.0])
    y = np.array([0.0, 0.91, 0.5, 1.0])
    np.testing.assert_allclose(plane.height_at(x, y), 0.5 * x - 0.25 * y + 1.0, atol=1e-6)
    assert plane.height_at(-5.0, -5.0) == pytest.approx(1.0)  # clamped to the corner
