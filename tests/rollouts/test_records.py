from pathlib import Path

import numpy as np
import pytest

from quadtrav.errors import QuadtravError
from quadtrav.rollouts.records import TerrainRollouts


def example() -> TerrainRollouts:
    trial = np.array([0, 0, 0, 1, 1])
    return TerrainRollouts(
        trial=trial, t=np.array([0, 0.05, 0.1, 0, 0.05]), pose=np.arange(30.0).reshape(5, 6),
        velocity=np.ones((5, 4)), command=np.tile([0.45, 0.0], (5, 1)),
        start=np.zeros((2, 3)), phase=np.array([0.0, 0.5]), group=np.array([0, 0]),
        end_reason=np.array([0, 2]), end_time=np.array([0.1, 0.05]),
        meta={"map": "m", "config_hash": "abc"},
    )


def test_round_trip_and_same_bytes(tmp_path: Path):
    path = example().save(tmp_path / "a.npz")
    loaded = TerrainRollouts.load(path)
    for key, value in example().arrays().items():
        np.testing.assert_array_equal(loaded.arrays()[key], value)
    assert loaded.meta == {"map": "m", "config_hash": "abc"}
    assert loaded.samples_of(1) == slice(3, 5)
    assert loaded.end_counts() == {"timeout": 1, "left_map": 0, "fell": 1, "unstable": 0}
    assert example().save(tmp_path / "b.npz").read_bytes() == path.read_bytes()


def test_corrupt_file_is_named(tmp_path: Path):
    path = example().save(tmp_path / "r.npz")
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(QuadtravError, match=r"r\.npz: cannot read rollout file"):
        TerrainRollouts.load(path)


def test_inconsistent_file_is_named(tmp_path: Path):
    arrays = example().arrays()
    arrays["t"] = arrays["t"][:3]
    np.savez(tmp_path / "r.npz", **arrays)
    with pytest.raises(QuadtravError, match="differ in length"):
        TerrainRollouts.load(tmp_path / "r.npz")
