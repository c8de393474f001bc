from pathlib import Path

import pytest
from omegaconf import OmegaConf

from quadtrav.config import compose, load_params, params_text, section
from quadtrav.errors import QuadtravError
from quadtrav.terrain.generate import TerrainConfig

from .conftest import ROOT, assert_one_line_error, run_module


def test_committed_params_match_conf():
    """params.yaml is conf/ composed; regenerate it with `quadtrav params` after edits."""
    committed = OmegaConf.to_container(OmegaConf.load(ROOT / "params.yaml"))
    assert committed == OmegaConf.to_container(compose(), resolve=True)


@pytest.mark.parametrize("option", sorted(p.stem for p in (ROOT / "conf/terrain").glob("*.yaml")))
def test_every_terrain_option_composes_and_validates(option):
    cfg = compose([f"terrain={option}"])
    assert isinstance(section(cfg, "terrain", TerrainConfig), TerrainConfig)


def test_params_text_round_trips(tmp_path: Path):
    cfg = compose(["terrain=small"])
    (tmp_path / "params.yaml").write_text(params_text(cfg))
    assert load_params(tmp_path / "params.yaml") == cfg


def test_mistyped_key_is_named(tmp_path: Path):
    text = (ROOT / "params.yaml").read_text().replace("resolution_m:", "resolutoin_m:")
    (tmp_path / "params.yaml").write_text(text)
    with pytest.raises(QuadtravError, match=r"terrain\.resolutoin_m: unknown key"):
        section(load_params(tmp_path / "params.yaml"), "terrain", TerrainConfig)


def test_wrong_type_is_named(tmp_path: Path):
    text = (ROOT / "params.yaml").read_text().replace("size_m: 10.0", "size_m: ten")
    (tmp_path / "params.yaml").write_text(text)
    with pytest.raises(QuadtravError, match=r"terrain\.size_m"):
        section(load_params(tmp_path / "params.yaml"), "terrain", TerrainConfig)


def test_override_of_unknown_key_is_refused():
    with pytest.raises(QuadtravError, match="terrain.sise_m: unknown key"):
        load_params(ROOT / "params.yaml", ["terrain.sise_m=8"])


def test_hydra_override_typo_is_one_error():
    with pytest.raises(QuadtravError, match="conf"):
        compose(["terrain.sise_m=8"])


def test_stage_reports_typo_in_one_line(tmp_path: Path):
    result = run_module("quadtrav.terrain", "--params", str(ROOT / "params.yaml"),
                        "terrain.resolutoin_m=0.1", cwd=tmp_path)
    assert_one_line_error(result, "terrain.resolutoin_m", "unknown key")
    assert not (tmp_path / "data").exists()


def test_missing_params_file_is_named(tmp_path: Path):
    result = run_module("quadtrav.terrain", cwd=tmp_path)
    assert_one_line_error(result, "params.yaml", "not found")
