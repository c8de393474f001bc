"""`quadtrav import-heightmap`: PNG (8/16-bit) and numpy arrays in, quadtrav heightmaps out;
bad input gets one error line and leaves no output behind."""

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from quadtrav.heightmap import Heightmap
from quadtrav.terrain.importer import import_heightmap

from ..conftest import assert_one_line_error, run_module

RNG = np.random.default_rng(3)


def cli(*args: str, cwd: Path):
    return run_module("quadtrav.cli", "import-heightmap", *args, cwd=cwd)


@pytest.mark.parametrize(("dtype", "full_scale"), [(np.uint8, 255), (np.uint16, 65535)])
def test_png_round_trip(tmp_path: Path, dtype, full_scale):
    levels = RNG.integers(0, full_scale + 1, size=(40, 60)).astype(dtype)
    levels[0, 0], levels[-1, -1] = 0, full_scale
    Image.fromarray(levels).save(tmp_path / "map.png")
    result = cli(str(tmp_path / "map.png"), "--resolution", "0.1", "--height-range", "2.5",
                 "--out", str(tmp_path / "map.npz"), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    heightmap = Heightmap.load(tmp_path / "map.npz")
    expected = np.flipud(levels.astype(np.float64) / full_scale * 2.5)  # image top = +y edge
    np.testing.assert_allclose(heightmap.heights, expected, atol=1e-6)
    assert heightmap.resolution == 0.1
    assert heightmap.extent == pytest.approx((5.9, 3.9))
    assert heightmap.meta["source"] == "imported" and heightmap.meta["source_file"] == "map.png"


def test_png_rows_run_along_y(tmp_path: Path):
    image = np.zeros((10, 10), np.uint8)
    image[0, :] = 255  # the top row of the picture is the far (+y) edge of the map
    Image.fromarray(image).save(tmp_path / "top.png")
    heightmap = import_heightmap(tmp_path / "top.png", 0.1, 1.0)
    assert heightmap.heights[-1].min() == 1.0 and heightmap.heights[:-1].max() == 0.0


def test_npy_round_trip_in_metres(tmp_path: Path):
    heights = RNG.normal(size=(30, 20))
    np.save(tmp_path / "map.npy", heights)
    result = cli(str(tmp_path / "map.npy"), "--resolution", "0.05",
                 "--out", str(tmp_path / "out.npz"), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "20 x 30 samples" in result.stdout
    np.testing.assert_allclose(Heightmap.load(tmp_path / "out.npz").heights, heights, rtol=1e-6)


def test_array_rescaled_to_height_range(tmp_path: Path):
    np.savez(tmp_path / "dem.npz", heights=np.array([[100.0, 110.0], [120.0, 140.0]]))
    heightmap = import_heightmap(tmp_path / "dem.npz", 1.0, height_range=2.0)
    np.testing.assert_allclose(heightmap.heights, [[0.0, 0.5], [1.0, 2.0]])


def test_a_quadtrav_heightmap_imports_as_itself(tmp_path: Path):
    original = Heightmap(RNG.normal(size=(8, 9)), 0.05, {"name": "x"}).save(tmp_path / "x.npz")
    again = import_heightmap(original, 0.05)
    np.testing.assert_array_equal(again.heights, Heightmap.load(original).heights)


def write_bad(tmp_path: Path, kind: str) -> tuple[Path, list[str], str]:
    """A bad input, the extra CLI arguments, and a fragment of the expected error."""
    if kind == "nan":
        heights = np.zeros((5, 5))
        heights[1, 2] = np.nan
        np.save(tmp_path / "nan.npy", heights)
        return tmp_path / "nan.npy", [], "NaN or inf"
    if kind == "inf":
        np.save(tmp_path / "inf.npy", np.array([[0.0, np.inf], [1.0, 2.0]]))
        return tmp_path / "inf.npy", [], "NaN or inf"
    if kind == "3d":
        np.save(tmp_path / "cube.npy", np.zeros((4, 4, 4)))
        return tmp_path / "cube.npy", [], "2-D"
    if kind == "resolution":
        np.save(tmp_path / "ok.npy", np.zeros((4, 4)))
        return tmp_path / "ok.npy", ["--resolution", "0"], "--resolution"
    if kind == "unreadable":
        (tmp_path / "junk.png").write_bytes(b"\x89PNG not really")
        return tmp_path / "junk.png", ["--height-range", "1"], "cannot read image"
    if kind == "rgb":
        Image.new("RGB", (8, 8)).save(tmp_path / "colour.png")
        return tmp_path / "colour.png", ["--height-range", "1"], "grayscale"
    if kind == "png_without_range":
        Image.new("L", (8, 8)).save(tmp_path / "gray.png")
        return tmp_path / "gray.png", [], "--height-range"
    if kind == "missing":
        return tmp_path / "absent.npy", [], "no such file"
    if kind == "no_resolution":  # only a GeoTIFF carries its own
        np.save(tmp_path / "plain.npy", np.zeros((4, 4)))
        return tmp_path / "plain.npy", [], "--resolution: required"
    raise AssertionError(kind)


@pytest.mark.parametrize("kind", ["nan", "inf", "3d", "resolution", "unreadable", "rgb",
                                  "png_without_range", "missing", "no_resolution"])
def test_bad_input_one_error_no_output(tmp_path: Path, kind):
    source, extra, problem = write_bad(tmp_path, kind)
    args = [str(source), "--out", str(tmp_path / "out.npz")]
    if "--resolution" not in extra and kind != "no_resolution":
        args += ["--resolution", "0.05"]
    result = cli(*args, *extra, cwd=tmp_path)
    assert_one_line_error(result, source.name, problem)
    assert not (tmp_path / "out.npz").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.npz")]
