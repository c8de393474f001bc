"""The spread over seeds: overrides per seed, each check's number per work directory, and
the table (on synthetic work directories; the real measurement runs the pipeline)."""

from __future__ import annotations

import statistics
from pathlib import Path

import pytest

from quadtrav.regression.policy import load_policy
from quadtrav.regression.spread import markdown, measured, seed_overrides, summarise
from quadtrav.regression.workdir import profile_params

from ..conftest import ROOT
from .conftest import write_metrics


def test_seed_zero_is_the_profile_and_others_set_each_varied_seed():
    assert seed_overrides(0) == []
    assert seed_overrides(2) == ["train.seed=2"]
    assert seed_overrides(3, ["train.seed", "rollouts.seed"]) == ["train.seed=3",
                                                                  "rollouts.seed=3"]
    params = profile_params(ROOT, "ci", seed_overrides(2, ["train.seed", "rollouts.seed"]))
    assert "seed: 2" in params and params != profile_params(ROOT, "ci")


def test_every_check_is_read_and_summarised(tmp_path: Path):
    policy = load_policy(ROOT / ".ci/regression.yaml")
    per_seed = {}
    for seed, improved in ((0, 0.80), (1, 0.76), (2, 0.78)):
        workdir = tmp_path / f"seed{seed}"
        workdir.mkdir()
        write_metrics(workdir, improved=improved, baseline=0.70, geometric=0.72, success=0.5)
        per_seed[seed] = measured(policy, workdir)
    assert per_seed[1]["improved_accuracy"] == pytest.approx(0.76)
    assert per_seed[1]["improved_beats_baseline"] == pytest.approx(0.06)  # the lead
    summary = summarise(policy, per_seed)
    row = summary["checks"]["improved_accuracy"]
    assert row["per_seed"] == {"0": 0.8, "1": 0.76, "2": 0.78}
    assert row["mean"] == pytest.approx(0.78) and row["min"] == 0.76 and row["max"] == 0.8
    assert row["sd"] == pytest.approx(statistics.stdev([0.80, 0.76, 0.78]), abs=1e-6)
    assert set(summary["checks"]) == set(policy.checks)
    text = markdown(summary)
    assert "| `improved_accuracy` | 80.00 | 76.00 | 78.00 | 78.00 | 2.00 | 4.00 |" in text
