"""The protocol table's verdict: which protocol puts both of the paper's figures inside
our intervals, computed from the results."""

from __future__ import annotations

from quadtrav.protocols.report import protocols_markdown, verdict


def row(mean: float, low: float, high: float) -> dict:
    return {"mean": {"accuracy": mean, "auc": 0.9, "fpr": 0.2},
            "std": {"accuracy": 0.01, "auc": 0.0, "fpr": 0.0},
            "accuracy_interval": [low, high], "test_samples": 1000, "test_terrains": 4,
            "leakage": 0.5, "per_seed": {"s0": {"accuracy": mean}}}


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
