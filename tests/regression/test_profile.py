"""The CI profile composes, and every stage's validation accepts it."""

from __future__ import annotations

from quadtrav.ablation.config import ablation_config
from quadtrav.config import compose, section
from quadtrav.dataset.config import DatasetConfig
from quadtrav.evaluate.config import evaluate_config
from quadtrav.navigate.config import navigate_config
from quadtrav.navigate.dwa_config import dwa_config
from quadtrav.rollouts.config import RolloutsConfig
from quadtrav.rollouts.stage import robot_config
from quadtrav.terrain.generate import TerrainConfig, validate
from quadtrav.train.config import model_config, train_config

WHERE = "conf/profile/ci.yaml"


def test_the_ci_profile_composes_small_and_passes_every_stage_validation():
    cfg = compose(["+profile=ci"])
    terrain = section(cfg, "terrain", TerrainConfig, WHERE)
    validate(terrain, WHERE)
    assert (terrain.size_m, terrain.resolution_m) == (6.0, 0.1)
    assert {name: s.maps for name, s in terrain.sets.items()} == \
        {"train60": 16, "train12": 4, "val": 8, "test": 8}
    rollouts = section(cfg, "rollouts", RolloutsConfig, WHERE)
    robot_config(cfg, WHERE)
    section(cfg, "dataset", DatasetConfig, WHERE)
    for model in ("baseline", "improved"):
        model_config(cfg, model, WHERE)
    train = train_config(cfg, WHERE)
    ablation = ablation_config(cfg, WHERE)
    evaluate = evaluate_config(cfg, WHERE)
    assert {row.cell for row in evaluate.paper.values()} <= set(ablation.cells)
    navigate_config(cfg, WHERE)
    dwa_config(cfg, WHERE)

    default = compose()
    assert rollouts.simulated_s_per_map < default.rollouts.simulated_s_per_map
    assert train.max_samples < default.train.max_samples
    assert len(ablation.cells) == 2
    assert ablation.seeds == list(default.ablation.seeds)  # the default grid's seeds, not picked
    for key in ("terrain.sets.train60.seed", "terrain.sets.val.seed", "terrain.sets.test.seed",
                "rollouts.seed", "dataset.seed", "train.seed", "evaluate.bootstrap.seed",
                "navigate.seed"):  # seeds stay at their defaults: none is picked to pass
        assert _select(cfg, key) == _select(default, key), key


def _select(cfg, key: str):
    from omegaconf import OmegaConf

    return OmegaConf.select(cfg, key)
