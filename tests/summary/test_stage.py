"""The summary stage copies each headline figure from the report that holds it."""

import json
import shutil
from pathlib import Path

import pytest

from quadtrav.errors import QuadtravError
from quadtrav.summary.stage import run, summarise

from ..conftest import ROOT

INPUTS = ("metrics/baseline.json", "metrics/improved.json", "protocols_long/protocols.json",
          "ceiling.json", "arrival.json", "navigation.json")


@pytest.fixture
def reports(tmp_path: Path) -> Path:
    """A copy of the committed reports the stage reads."""
    for name in INPUTS:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / "reports" / name, tmp_path / name)
    return tmp_path


def read(reports: Path, name: str) -> dict:
    return json.loads((reports / name).read_text())


def test_every_figure_is_the_one_in_its_report(reports, isolated_mlflow):
    summary = run(reports_dir=reports)
    assert json.loads((reports / "summary.json").read_text()) == summary
    assert (reports / "summary.png").stat().st_size > 10_000
    protocols = read(reports, "protocols_long/protocols.json")  # the long curves' kept report
    ceiling = read(reports, "ceiling.json")
    arrival = read(reports, "arrival.json")["sets"]["test"]["states"]
    for model in ("baseline", "improved"):
        entry, metrics = summary["models"][model], read(reports, f"metrics/{model}.json")
        assert entry["test_accuracy"] == metrics["accuracy"]
        assert entry["paper_accuracy"] == protocols["paper"][model]
        assert entry["protocols"]["terrains"]["accuracy"] == \
            protocols["setups"][model]["protocols"]["terrains"]["mean"]["accuracy"]
        probe = ceiling["sets"]["test"]["classifiers"][model]
        assert entry["probe"]["expected_accuracy"] == probe["expected_accuracy"]
        assert entry["probe"]["gap_interval"] == probe["gap_interval"]
        for state in ("nominal", "rest"):
            assert entry["arrival_accuracy"][state] == \
                arrival[state]["classifiers"][model]["accuracy"]
        patches = protocols["setups"][model]["protocols"]["patches"]
        assert entry["protocols"]["patches"]["passes"] == patches["mean"]["passes"]
        assert entry["protocols"]["patches"]["memorizer_accuracy"] == \
            patches["memorizer"]["pose"]["accuracy"]
    assert summary["label_ceiling"]["test"] == ceiling["sets"]["test"]["ceiling"]
    assert summary["label_ceiling"]["reached_poses"] == ceiling["sets"]["test"]["reached_poses"]
    assert summary["protocol_budget"] == protocols["budget"]
    navigation = read(reports, "navigation.json")
    assert summary["navigation"]["sources"]["none"]["success_rate"] == \
        navigation["sources"]["none"]["success_rate"]


def test_a_missing_report_is_named(reports):
    (reports / "ceiling.json").unlink()
    with pytest.raises(QuadtravError, match=r"ceiling\.json: no such report"):
        summarise(reports)


def test_a_report_without_a_figure_names_the_key(reports):
    protocols = read(reports, "protocols_long/protocols.json")
    del protocols["setups"]["improved"]["protocols"]["trajectories"]
    (reports / "protocols_long/protocols.json").write_text(json.dumps(protocols))
    with pytest.raises(QuadtravError,
                       match=r"protocols\.json: no setups\.improved\.protocols\.trajectories"):
        summarise(reports)
