"""Checkpoints load with weights_only and must fit the model config they are used with."""

import pytest
import torch

from quadtrav.config import compose
from quadtrav.errors import QuadtravError
from quadtrav.train.checkpoint import load_checkpoint, save_checkpoint
from quadtrav.train.config import model_config
from quadtrav.train.model import build_cnn


@pytest.fixture
def configs():
    cfg = compose()
    return model_config(cfg, "baseline"), model_config(cfg, "improved")


def test_round_trip_gives_the_same_network(tmp_path, configs):
    baseline, _ = configs
    net = build_cnn(baseline.architecture())
    path = save_checkpoint(tmp_path / "best.ckpt", net, net.state_dict(), {"epoch": 2})
    loaded = load_checkpoint(path, baseline)
    x = torch.randn(3, 1, baseline.patch_size, baseline.patch_size)
    assert torch.equal(loaded(x), net.eval()(x))
    assert not loaded.training
    assert load_checkpoint(path).arch == net.arch  # from its own stored architecture


def test_checkpoint_of_another_architecture_is_one_error(tmp_path, configs):
    baseline, improved = configs
    net = build_cnn(baseline.architecture())
    path = save_checkpoint(tmp_path / "best.ckpt", net, net.state_dict(), {})
    with pytest.raises(QuadtravError, match=r"best\.ckpt: does not fit the model config: .*"
                                            r"filters is \[5, 5, 5\] in the checkpoint, "
                                            r"\[32, 64, 128\] in the config"):
        load_checkpoint(path, improved)


def test_weights_that_do_not_fit_their_architecture_are_one_error(tmp_path, configs):
    baseline, improved = configs
    wrong = build_cnn(improved.architecture()).state_dict()
    path = save_checkpoint(tmp_path / "best.ckpt", build_cnn(baseline.architecture()), wrong, {})
    with pytest.raises(QuadtravError, match="weights do not fit"):
        load_checkpoint(path, baseline)


def test_unreadable_or_foreign_files_are_one_error(tmp_path):
    with pytest.raises(QuadtravError, match="no such checkpoint"):
        load_checkpoint(tmp_path / "missing.ckpt")
    (tmp_path / "junk.ckpt").write_bytes(b"not a checkpoint")
    with pytest.raises(QuadtravError, match=r"junk\.ckpt: cannot read checkpoint"):
        load_checkpoint(tmp_path / "junk.ckpt")
    torch.save({"state_dict": {}}, tmp_path / "other.ckpt")
    with pytest.raises(QuadtravError, match="not a quadtrav checkpoint"):
        load_checkpoint(tmp_path / "other.ckpt")
