"""The protocol table's verdict: which protocol puts both of the paper's figures inside
our intervals, computed from the results."""

from __future__ import annotations

from quadtrav.protocols.report import protocols_markdown, seeds_markdown, verdict


def row(mean: float, low: float, high: float) -> dict:
    return {"mean": {"accuracy": mean, "auc": 0.9, "fpr": 0.2, "passes": 6.25,
                     "train_acc": 0.97},
            "std": {"accuracy": 0.01, "auc": 0.0, "fpr": 0.0, "passes": 0.0,
                    "train_acc": 0.0},
            "accuracy_interval": [low, high], "test_samples": 1000, "test_terrains": 4,
            "leakage": {"radii_m": {"0.025": 0.4, "0.05": 0.5, "0.1": 0.6}, "yaw_deg": 5.0,
                        "reference_m": 0.05, "at_reference": 0.5},
            "memorizer": {"pose": {"accuracy": 0.88, "coverage": 1.0},
                          "content": {"accuracy": 0.7}},
            "per_seed": {"s0": {"accuracy": mean, "check": 25, "passes": 6.25,
                                "train_acc": 0.97, "val_acc": 0.9, "checks_run": 33,
                                "stopped_early": True, "wall_s": 120.0}}}


def result(patches_improved: tuple[float, float, float]) -> dict:
    return {"paper": {"baseline": 0.82, "improved": 0.96}, "seeds": [0],
            "setups": {
                "baseline": {"train_set": "train12", "protocols": {
                    "terrains": row(0.76, 0.72, 0.80), "patches": row(0.83, 0.81, 0.85)}},
                "improved": {"train_set": "train60", "protocols": {
                    "terrains": row(0.82, 0.79, 0.85), "patches": row(*patches_improved)}}}}


def test_a_protocol_whose_intervals_hold_both_figures_is_named():
    text = verdict(result((0.95, 0.93, 0.97)))
    assert "random patch split" in text and "held-out terrains" not in text


def test_no_protocol_reproduces_and_the_closest_is_named():
    text = verdict(result((0.90, 0.89, 0.91)))
    assert text.startswith("No protocol reproduces 82.0% -> 96.0%")
    assert "closest is **random patch split**, at 83.0% -> 90.0%" in text


def test_the_table_has_a_row_per_setup_and_protocol():
    table = protocols_markdown(result((0.9, 0.89, 0.91)))
    assert table.count("\n") == 1 + 4  # header rule and four rows
    assert "| baseline (train12) | held-out terrains (ours) | **76.0%** [72.0%, 80.0%]" in table
    assert "| 6.2 | 97.0% | 0.900 | 20.0% | 88.0% (100%) | 70.0% | 40.0% / 50.0% / 60.0% |" \
        in table
    assert "leakage within 2.5 cm / 5 cm / 10 cm" in table


def test_every_run_has_a_row_with_its_pick():
    table = seeds_markdown(result((0.9, 0.89, 0.91)))
    assert table.count("\n") == 1 + 4
    assert "| baseline | held-out terrains (ours) | s0 | 76.0% | 25 (6.25) | 97.0% | 90.0% | " \
        "33 | 2.0 |" in table
