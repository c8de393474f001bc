"""The regression check on synthetic work directories (no pipeline run)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from quadtrav.regression.cli import main

from ..conftest import ROOT, assert_one_line_error, run_module
from .conftest import write_metrics


def check(setup: dict[str, Path], *extra: str) -> int:
    argv = ["check", "--workdir", str(setup["workdir"]), "--policy", str(setup["policy"]),
            "--reference", str(setup["reference"]), *extra]
    try:
        main(argv)
    except SystemExit as exit_:
        return int(exit_.code or 0)
    return 0


@pytest.fixture(autouse=True)
def in_checkout(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)  # the checkout whose conf/ the CI profile composes from


def test_equal_numbers_pass_and_write_the_table(setup, capsys):
    assert check(setup) == 0
    out = capsys.readouterr().out
    assert "| check | metric | reference | measured | change | tolerance | result |" in out
    assert "FAIL" not in out
    table = (setup["workdir"] / "regression.md").read_text()
    assert "all 6 checks passed" in table and "| `improved_accuracy` |" in table
    result = json.loads((setup["workdir"] / "regression.json").read_text())
    assert result["passed"] is True and len(result["checks"]) == 6


def test_a_drop_within_tolerance_passes(setup):
    tolerance = _policy_check(setup, "improved_accuracy")["tolerance"]
    write_metrics(setup["workdir"], improved=0.80 - tolerance / 2)
    assert check(setup) == 0


def test_improved_accuracy_drop_beyond_tolerance_fails(setup, capsys):
    tolerance = _policy_check(setup, "improved_accuracy")["tolerance"]
    write_metrics(setup["workdir"], improved=0.80 - tolerance - 0.005, baseline=0.60, cell=0.80)
    _write_references(setup, baseline_accuracy=0.60)  # only the headline figure falls
    assert check(setup) == 1
    captured = capsys.readouterr()
    failed = [line for line in captured.err.splitlines() if "FAIL" in line]
    assert len(failed) == 1 and "improved_accuracy" in failed[0], captured.err
    drop = f"{100 * (tolerance + 0.005):.2f} points"
    assert "fell" in failed[0] and drop in failed[0], failed[0]
    assert "| `improved_accuracy` |" in captured.out and "**FAIL**" in captured.out
    result = json.loads((setup["workdir"] / "regression.json").read_text())
    assert result["passed"] is False


def test_improved_not_above_baseline_fails(setup, capsys):
    write_metrics(setup["workdir"], improved=0.80, baseline=0.80)
    _write_references(setup, improved_accuracy=0.80, baseline_accuracy=0.80)
    assert check(setup) == 1
    failed = [line for line in capsys.readouterr().err.splitlines() if "FAIL" in line]
    assert len(failed) == 1, failed
    assert failed[0].startswith("regression: FAIL improved_beats_baseline: "), failed[0]
    assert "baseline.accuracy 80.00%" in failed[0] and "+0.00 points" in failed[0]


def test_the_improved_cells_mean_falling_fails(setup, capsys):
    tolerance = _policy_check(setup, "improved_cell_accuracy")["tolerance"]
    write_metrics(setup["workdir"], cell=0.80 - tolerance - 0.005)
    assert check(setup) == 1
    failed = [line for line in capsys.readouterr().err.splitlines() if "FAIL" in line]
    assert len(failed) == 1 and "improved_cell_accuracy" in failed[0], failed


def test_navigation_success_falling_fails(setup, capsys):
    tolerance = _policy_check(setup, "navigation_success_improved")["tolerance"]
    write_metrics(setup["workdir"], success=0.5 - tolerance - 0.0625)
    assert check(setup) == 1
    failed = [line for line in capsys.readouterr().err.splitlines() if "FAIL" in line]
    assert len(failed) == 1 and "navigation_success_improved" in failed[0]


def test_a_missing_metrics_file_is_one_error_naming_it(setup):
    (setup["workdir"] / "reports/metrics/baseline.json").unlink()
    result = run_module("quadtrav.regression", "check", "--workdir", str(setup["workdir"]),
                        "--policy", str(setup["policy"]), "--reference", str(setup["reference"]))
    assert_one_line_error(result, str(setup["workdir"] / "reports/metrics/baseline.json"),
                          "metrics file not found")


def test_a_missing_metric_key_names_file_and_key(setup, capsys):
    (setup["workdir"] / "reports/navigation.json").write_text(json.dumps({"sources": {}}))
    assert check(setup) == 2
    err = capsys.readouterr().err
    assert "error: " in err and "navigation.json: sources.improved.success_rate" in err


def test_a_workdir_of_other_params_is_refused(setup, capsys):
    (setup["workdir"] / "params.yaml").write_text((ROOT / "params.yaml").read_text())
    assert check(setup) == 2
    assert "not this checkout's conf/ +profile=ci" in capsys.readouterr().err


def test_update_rewrites_the_references_and_leaves_the_policy(setup, capsys):
    policy_before = setup["policy"].read_bytes()
    write_metrics(setup["workdir"], improved=0.70, baseline=0.65, geometric=0.6, success=0.25)
    assert check(setup) == 1  # without --update: the drops fail
    capsys.readouterr()
    assert check(setup, "--update") == 0
    out = capsys.readouterr().out
    assert "reference improved_accuracy: 0.8 -> 0.7" in out
    assert "reference navigation_success_improved: 0.5 -> 0.25" in out
    written = json.loads(setup["reference"].read_text())
    assert written["profile"] == "ci" and written["commit"] and written["measured_at"]
    assert written["metrics"] == {"improved_accuracy": 0.70, "baseline_accuracy": 0.65,
                                  "improved_cell_accuracy": 0.70,
                                  "navigation_success_improved": 0.25}
    assert setup["policy"].read_bytes() == policy_before
    assert check(setup) == 0  # the new references hold


def test_the_committed_policy_and_references_agree():
    from quadtrav.regression.policy import load_policy
    from quadtrav.regression.reference import load_references

    policy = load_policy(ROOT / ".ci/regression.yaml")
    refs = load_references(ROOT / ".ci/reference_metrics.json", policy.profile)
    no_drop = {name for name, c in policy.checks.items() if c.kind == "no_drop"}
    assert set(refs.metrics) == no_drop


def test_a_policy_typo_is_one_error_naming_the_key(setup, capsys):
    text = setup["policy"].read_text().replace("tolerance:", "tolerence:", 1)
    setup["policy"].write_text(text)
    assert check(setup) == 2
    assert "tolerence: unknown key" in capsys.readouterr().err


def _policy_check(setup: dict[str, Path], name: str) -> dict:
    import yaml

    return yaml.safe_load(setup["policy"].read_text())["checks"][name]


def _write_references(setup: dict[str, Path], **metrics: float) -> None:
    refs = json.loads(setup["reference"].read_text())
    refs["metrics"].update(metrics)
    setup["reference"].write_text(json.dumps(refs))
