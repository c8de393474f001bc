"""Both model configs compose, validate and build the networks the paper describes."""

import pytest
import torch
from omegaconf import OmegaConf

from quadtrav.config import compose
from quadtrav.errors import QuadtravError
from quadtrav.train.config import (
    AdadeltaConfig,
    AdamConfig,
    SGDConfig,
    model_config,
    train_config,
)
from quadtrav.train.model import build_cnn, parameter_count, traversable_probability


def conv(c_in: int, c_out: int, k: int = 3, bias: bool = True) -> int:
    return c_in * c_out * k * k + (c_out if bias else 0)


def dense(n_in: int, n_out: int) -> int:
    return n_in * n_out + n_out


# By hand, for 32 x 32 patches, 3x3 'valid' convolutions and 2x2 pooling:
# baseline: 32 -> 30 -> 28 -> 26 -> pool 13; 13 * 13 * 5 features.
BASELINE_PARAMS = conv(1, 5) + conv(5, 5) + conv(5, 5) + dense(13 * 13 * 5, 128) + dense(128, 2)
# improved: 32 -> 30 -> pool 15 -> 13 -> pool 6 -> 4 -> pool 2; 2 * 2 * 128 features; convs
# without bias (batchnorm follows), batchnorm has a weight and a bias per channel.
IMPROVED_PARAMS = (conv(1, 32, bias=False) + 2 * 32 + conv(32, 64, bias=False) + 2 * 64
                   + conv(64, 128, bias=False) + 2 * 128 + dense(2 * 2 * 128, 128)
                   + dense(128, 2))


def test_parameter_counts_by_hand():
    assert BASELINE_PARAMS == 109_056
    assert IMPROVED_PARAMS == 158_818


def test_both_models_compose_with_their_paper_settings():
    cfg = compose()
    baseline, improved = model_config(cfg, "baseline"), model_config(cfg, "improved")
    assert (baseline.train_set, improved.train_set) == ("train12", "train60")
    assert baseline.filters == [5, 5, 5] and improved.filters == [32, 64, 128]
    assert not baseline.batchnorm and improved.batchnorm
    assert (baseline.dropout, improved.dropout) == (0.0, 0.5)
    assert baseline.dense == improved.dense == 128
    assert isinstance(baseline.optimizer, AdadeltaConfig)
    assert isinstance(improved.optimizer, AdamConfig)
    assert cfg.models.improved.optimizer.name == "adam"
    assert baseline.patch_size == improved.patch_size == cfg.dataset.patch.size


def test_train_config_validates_and_budgets_epochs():
    train = train_config(compose())
    assert train.val_set == "val" and train.deterministic
    # a check every epoch_samples (88,000) whatever the set, at most max_samples (1.75 M)
    assert train.epochs_for(350_000) == 20  # the improved model on train60
    assert train.epochs_for(70_000) == 20  # the baseline on train12
    assert train.epochs_for(10) == 20  # checks count samples, not passes
    assert train.epoch_samples == 88_000 and train.samples_per_epoch(70_000) == 88_000


def test_fixed_epoch_size_budgets_the_same_epochs_for_every_set():
    train = train_config(compose(["train.epoch_samples=100000", "train.max_samples=200000"]))
    assert train.epochs_for(350_000) == train.epochs_for(70_000) == 2
    with pytest.raises(QuadtravError, match=r"train\.epoch_samples: must not be negative"):
        train_config(compose(["train.epoch_samples=-1"]))


@pytest.mark.parametrize("key", ["train", "ablation", "experiment", "study"])
def test_a_check_larger_than_the_budget_is_refused(key):
    """An epoch of more samples than the budget's cap would train past it (the first epoch
    runs whole): 88,000 samples for a budget of 3,000, as a tiny config once did."""
    from quadtrav.ablation.config import ablation_config
    from quadtrav.experiment.config import experiment_config
    from quadtrav.study.config import study_config

    check = {"train": train_config, "ablation": ablation_config,
             "experiment": experiment_config, "study": study_config}[key]
    def config(epoch_samples: int):  # resolved: the study's budget interpolates the grid's
        return OmegaConf.create(OmegaConf.to_container(compose(
            [f"{key}.max_samples=3000", f"{key}.epoch_samples={epoch_samples}"]), resolve=True))

    check(config(3000))  # a budget of exactly one check is allowed
    cfg = config(88000)
    with pytest.raises(QuadtravError, match=rf"{key}\.epoch_samples: 88,000 is more than "
                                            rf"{key}\.max_samples \(3,000\)"):
        check(cfg)


@pytest.mark.parametrize(("name", "expected_params", "block_shapes"), [
    ("baseline", BASELINE_PARAMS, [(5, 30, 30), (5, 28, 28), (5, 13, 13)]),
    ("improved", IMPROVED_PARAMS, [(32, 15, 15), (64, 6, 6), (128, 2, 2)]),
])
def test_networks_have_the_expected_layers_at_32(name, expected_params, block_shapes):
    cfg = model_config(compose(["dataset.patch.size=32"]), name)
    net = build_cnn(cfg.architecture()).eval()
    assert parameter_count(net) == expected_params
    x = torch.zeros(4, 1, 32, 32)
    shapes = []
    for block in net.features:
        x = block(x)
        shapes.append(tuple(x.shape[1:]))
    assert shapes == block_shapes
    assert any(isinstance(m, torch.nn.BatchNorm2d) for m in net.modules()) == cfg.batchnorm
    assert any(isinstance(m, torch.nn.Dropout) for m in net.modules()) == (cfg.dropout > 0)
    logits = net(torch.randn(4, 32, 32))
    assert logits.shape == (4, 2)
    probability = traversable_probability(logits)
    assert torch.allclose(probability, torch.softmax(logits, 1)[:, 1])


def test_optimizer_group_override_switches_one_model():
    cfg = compose(["optimizer@models.improved.optimizer=sgd"])
    assert isinstance(model_config(cfg, "improved").optimizer, SGDConfig)
    assert isinstance(model_config(cfg, "baseline").optimizer, AdadeltaConfig)


def test_dvc_set_param_syntax_switches_the_optimizer(tmp_path):
    """`dvc exp run -S 'optimizer@models.improved.optimizer=sgd'`, as DVC composes it."""
    from dvc.utils.cli_parse import to_path_overrides
    from dvc.utils.hydra import compose_and_dump, get_hydra_sweeps
    from omegaconf import OmegaConf

    from ..conftest import ROOT

    overrides = to_path_overrides(["optimizer@models.improved.optimizer=sgd"])
    assert list(overrides) == ["params.yaml"]
    out = tmp_path / "params.yaml"
    compose_and_dump(out, str(ROOT / "conf"), None, "config", str(ROOT), overrides["params.yaml"])
    cfg = OmegaConf.load(out)
    assert isinstance(model_config(cfg, "improved").optimizer, SGDConfig)
    assert cfg.models.improved.patch_size == cfg.dataset.patch.size  # resolved, as DVC dumps
    sweep = get_hydra_sweeps(to_path_overrides(["optimizer@models.improved.optimizer=sgd,adam"]))
    assert [s["params.yaml"] for s in sweep] == [["optimizer@models.improved.optimizer=sgd"],
                                                 ["optimizer@models.improved.optimizer=adam"]]


def test_value_override_of_the_optimizer_points_to_the_group_syntax():
    cfg = compose(["models.improved.optimizer=sgd"])  # Hydra makes the mapping a string
    with pytest.raises(QuadtravError, match=r"optimizer@models\.improved\.optimizer=<name>"):
        model_config(cfg, "improved")


@pytest.mark.parametrize(("override", "message"), [
    ("+models.improved.filtres=[1]", r"models\.improved\.filtres: unknown key"),
    ("+models.improved.optimizer.momentum=0.9", r"models\.improved\.optimizer\.momentum: unknown"),
    ("models.improved.optimizer.name=rmsprop", r"models\.improved\.optimizer\.name: unknown opt"),
    ("models.improved.dropout=1.5", r"models\.improved\.dropout: must be in"),
    ("models.improved.pool=avg", r"models\.improved\.pool: must be one of"),
    ("models.improved.filters=[a]", r"models\.improved\.filters\[0\]"),
    ("models.improved.patch_size=16", r"models\.improved\.patch_size: 16 is too small"),
    ("~models.improved.dense", r"models\.improved\.dense: .*missing"),
])
def test_bad_model_config_is_one_clear_error(override, message):
    with pytest.raises(QuadtravError, match=message):
        model_config(compose([override]), "improved")


def test_unknown_model_and_bad_train_values_are_named():
    cfg = compose()
    with pytest.raises(QuadtravError, match=r"models\.tiny: no such model .*baseline, improved"):
        model_config(cfg, "tiny")
    with pytest.raises(QuadtravError, match=r"train\.batch_size: must be at least 1"):
        train_config(compose(["train.batch_size=0"]))
    with pytest.raises(QuadtravError, match=r"train\.accelerator"):
        train_config(compose(["train.accelerator=tpu"]))
    with pytest.raises(QuadtravError, match=r"train\.target: must be one of hard, soft"):
        train_config(compose(["train.target=fuzzy"]))


@pytest.mark.parametrize("name", ["baseline", "improved"])
def test_zero_sum_first_layer_ignores_a_constant_offset(name):
    """Both configs' first-layer kernels sum to zero, so adding a constant to a patch (a
    different ground height under the robot) leaves the logits unchanged; without the
    constraint it does not."""
    cfg = compose()
    arch = model_config(cfg, name).architecture()
    assert arch["zero_sum_first_layer"]
    torch.manual_seed(0)
    patches = torch.randn(8, 1, 32, 32) * 0.05
    for zero_sum in (True, False):
        net = build_cnn({**arch, "zero_sum_first_layer": zero_sum}).eval()
        with torch.no_grad():
            for p in net.parameters():  # away from the init, so the test is not about it
                p.add_(torch.randn_like(p) * 0.1)
            shifted = net(patches + 0.7)
            same = torch.allclose(net(patches), shifted, atol=1e-5, rtol=1e-4)
        assert same == zero_sum
    first = net.features[0][0]
    assert type(first) is torch.nn.Conv2d  # the unconstrained net's plain conv
    kernels = build_cnn(arch).features[0][0].effective_weight()
    assert kernels.sum(dim=(1, 2, 3)).abs().max() < 1e-6
