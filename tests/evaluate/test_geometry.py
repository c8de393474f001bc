"""A checkpoint remembers the patch geometry it was trained on; evaluate, the maps and the
traversability-map command refuse another one with one line naming both."""

import pytest

from quadtrav.config import compose
from quadtrav.dataset.config import PatchConfig
from quadtrav.errors import QuadtravError
from quadtrav.evaluate.classifiers import load_classifier
from quadtrav.train.checkpoint import save_checkpoint
from quadtrav.train.config import model_config
from quadtrav.train.model import build_cnn

TRAINED = {"size": 32, "side_m": 1.6, "ahead_m": 0.3}


@pytest.fixture
def checkpoint(tmp_path):
    net = build_cnn(model_config(compose(), "baseline").architecture())
    return save_checkpoint(tmp_path / "best.ckpt", net, net.state_dict(),
                           {"model": "baseline", "patch": TRAINED})


def test_the_geometry_it_was_trained_on_loads(checkpoint):
    classifier = load_classifier("baseline", checkpoint, PatchConfig(**TRAINED))
    assert classifier.info["patch"] == TRAINED


@pytest.mark.parametrize("other", [PatchConfig(32, 2.4, 0.7), PatchConfig(32, 1.6, 0.5)])
def test_another_geometry_of_the_same_size_is_refused(checkpoint, other):
    with pytest.raises(QuadtravError) as error:
        load_classifier("baseline", checkpoint, other)
    message = str(error.value)
    assert "best.ckpt: trained on patches of size 32, side_m 1.6, ahead_m 0.3, heights base, " \
           f"but dataset.patch is size 32, side_m {other.side_m:g}, ahead_m " \
           f"{other.ahead_m:g}, heights base" in message
    assert len(message.splitlines()) == 1


def test_a_checkpoint_without_a_recorded_geometry_is_checked_for_its_size(tmp_path):
    net = build_cnn(model_config(compose(), "baseline").architecture())
    path = save_checkpoint(tmp_path / "old.ckpt", net, net.state_dict(), {"model": "baseline"})
    assert load_classifier("baseline", path, PatchConfig(32, 2.4, 0.7)).patch_size == 32
    with pytest.raises(QuadtravError, match=r"trained on patches of size 32, but "
                                            r"dataset\.patch is size 24"):
        load_classifier("baseline", path, PatchConfig(24, 1.6, 0.3))


def test_a_geometry_recorded_before_heights_was_trained_on_base_heights(checkpoint):
    assert load_classifier("baseline", checkpoint, PatchConfig(**TRAINED, heights="base"))
    with pytest.raises(QuadtravError) as error:
        load_classifier("baseline", checkpoint, PatchConfig(**TRAINED, heights="standard"))
    assert ("trained on patches of size 32, side_m 1.6, ahead_m 0.3, heights base, but "
            "dataset.patch is size 32, side_m 1.6, ahead_m 0.3, heights standard"
            ) in str(error.value)


def test_other_heights_are_refused_with_both_named(tmp_path):
    net = build_cnn(model_config(compose(), "baseline").architecture())
    path = save_checkpoint(tmp_path / "std.ckpt", net, net.state_dict(),
                           {"model": "baseline", "patch": {**TRAINED, "heights": "standard"}})
    assert load_classifier("baseline", path, PatchConfig(**TRAINED, heights="standard"))
    with pytest.raises(QuadtravError) as error:
        load_classifier("baseline", path, PatchConfig(**TRAINED))
    message = str(error.value)
    assert "std.ckpt: trained on patches of size 32, side_m 1.6, ahead_m 0.3, heights " \
           "standard, but dataset.patch is size 32, side_m 1.6, ahead_m 0.3, heights base" \
           in message
    assert len(message.splitlines()) == 1
