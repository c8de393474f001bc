"""The protocol comparison as a table (``reports/comparison.md``), a figure and a summary."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

LABELS = {
    "terrains": "held-out terrains (ours)",
    "trajectories": "held-out trajectories (IDSIA's code)",
    "patches": "random patch split",
    "patches_test_as_val": "patch split, test as validation (IDSIA's code)",
}
MEANING = {
    "terrains": "what a user should expect on terrain the model has never seen",
    "trajectories": "new walks on maps it trained on: the maps' layout is known, and other "
                    "walks crossed the same patches",
    "patches": "near-copies of training patches are scored: it measures memory of the maps",
    "patches_test_as_val": "as the patch split, and the test set also picks the epoch",
}


def _pct(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.1f}%"


def protocols_markdown(result: dict[str, Any]) -> str:
    """The table: per setup and protocol, mean test accuracy over seeds with its interval,
    seed sd, AUC, FPR, test patches and terrains, and the leakage; the paper's figure."""
    paper = result.get("paper", {})
    lines = ["| setup | protocol | accuracy (mean of seeds) [95% interval] | sd | AUC | FPR "
             "| test patches (terrains) | leakage | paper |",
             "|---|---|---|---|---|---|---|---|---|"]
    for setup, entry in result["setups"].items():
        for protocol, row in entry["protocols"].items():
            low, high = row["accuracy_interval"]
            auc = row["mean"]["auc"]
            lines.append(
                f"| {setup} ({entry['train_set']}) | {LABELS.get(protocol, protocol)} | "
                f"**{_pct(row['mean']['accuracy'])}** [{_pct(low)}, {_pct(high)}] | "
                f"{100 * (row['std']['accuracy'] or 0):.1f} pt | "
                f"{'n/a' if auc is None else f'{auc:.3f}'} | {_pct(row['mean']['fpr'])} | "
                f"{row['test_samples']:,} ({row['test_terrains']}) | "
                f"{_pct(row['leakage'])} | {_pct(paper.get(setup))} |")
    return "\n".join(lines)


def protocols_meaning() -> str:
    """What each protocol's figure means for a user, one line each."""
    return "\n".join(f"- **{LABELS[p]}**: {text}." for p, text in MEANING.items())


def protocols_summary(result: dict[str, Any]) -> str:
    """One console line per setup and protocol."""
    lines = []
    for setup, entry in result["setups"].items():
        for protocol, row in entry["protocols"].items():
            low, high = row["accuracy_interval"]
            lines.append(f"protocols: {setup:9s} {protocol:20s} accuracy "
                         f"{_pct(row['mean']['accuracy'])} [{_pct(low)}, {_pct(high)}], "
                         f"leakage {_pct(row['leakage'])}")
    return "\n".join(lines)


def protocols_figure(result: dict[str, Any]) -> Figure:
    """Test accuracy per protocol and setup: each seed a dot, the mean a bar with its
    interval, the paper's figure a dashed line per setup."""
    import matplotlib.pyplot as plt

    setups = list(result["setups"])
    protocols = [p for p in LABELS if any(p in result["setups"][s]["protocols"]
                                          for s in setups)]
    fig, ax = plt.subplots(figsize=(10, 5), constrained_layout=True)
    width = 0.8 / max(len(setups), 1)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, setup in enumerate(setups):
        entry = result["setups"][setup]
        x = np.arange(len(protocols)) + (k - (len(setups) - 1) / 2) * width
        for xi, protocol in zip(x, protocols, strict=True):
            row = entry["protocols"].get(protocol)
            if row is None:
                continue
            mean = row["mean"]["accuracy"]
            low, high = row["accuracy_interval"]
            ax.bar(xi, 100 * mean, width * 0.9, color=colours[k % len(colours)], alpha=0.6,
                   label=f"{setup} ({entry['train_set']})" if protocol == protocols[0] else None)
            ax.errorbar(xi, 100 * mean, yerr=[[100 * (mean - low)], [100 * (high - mean)]],
                        color="k", capsize=3)
            seeds = [100 * s["accuracy"] for s in row["per_seed"].values()]
            ax.plot(np.full(len(seeds), xi), seeds, "k.", ms=4)
        if setup in result.get("paper", {}):
            ax.axhline(100 * result["paper"][setup], color=colours[k % len(colours)], ls="--",
                       lw=1, label=f"paper, {setup}: {100 * result['paper'][setup]:.0f}%")
    ax.set_xticks(np.arange(len(protocols)),
                  [LABELS[p].replace(" (", "\n(") for p in protocols], fontsize=8)
    ax.set_ylabel("test accuracy (%)")
    ax.set_ylim(50, 100)
    ax.set_title("The same two setups scored under four evaluation protocols "
                 "(bars: mean of seeds, 95% interval over test terrains; dots: seeds)",
                 fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    return fig


def verdict(result: dict[str, Any]) -> str:
    """Which protocol, if any, puts both paper figures inside our intervals; else the one
    closest to them (the smallest summed distance of our means from the paper's)."""
    paper = result.get("paper", {})
    setups = [s for s in result["setups"] if s in paper]
    if not setups:
        return "The paper gives no figure for these setups."
    protocols = [p for p in LABELS if all(p in result["setups"][s]["protocols"]
                                          for s in setups)]

    def inside(protocol: str) -> bool:
        rows = [result["setups"][s]["protocols"][protocol] for s in setups]
        return all(row["accuracy_interval"][0] is not None
                   and row["accuracy_interval"][0] <= paper[s] <= row["accuracy_interval"][1]
                   for s, row in zip(setups, rows, strict=True))

    def distance(protocol: str) -> float:
        return sum(abs(result["setups"][s]["protocols"][protocol]["mean"]["accuracy"]
                       - paper[s]) for s in setups)

    figures = " -> ".join(_pct(paper[s]) for s in setups)
    matching = [p for p in protocols if inside(p)]
    if matching:
        return ("Protocols that put both of the paper's figures (" + figures + ") inside our "
                "95% intervals: " + ", ".join(f"**{LABELS[p]}**" for p in matching) + ".")
    closest = min(protocols, key=distance)
    ours = " -> ".join(_pct(result["setups"][s]["protocols"][closest]["mean"]["accuracy"])
                       for s in setups)
    return (f"No protocol reproduces {figures}: none puts both figures inside our 95% "
            f"intervals. The closest is **{LABELS[closest]}**, at {ours}.")


def ceiling_lines(ceiling: dict[str, Any], set_name: str) -> list[str]:
    """The approach probe's ceiling on a set and every classifier's expected accuracy."""
    entry = ceiling.get("sets", {}).get(set_name)
    if not entry:
        return []
    low, high = entry["ceiling_interval"]
    lines = [f"The approach probe on `{set_name}` ({entry['poses']} poses, "
             f"{ceiling['repeats']} walks each, {_pct(entry['reached'])} of walks reached "
             f"their pose): **ceiling {_pct(entry['ceiling'])}** [{_pct(low)}, {_pct(high)}], "
             f"d {_pct(entry['d'])}. Expected accuracy of each classifier on the same poses:",
             ""]
    for name, row in entry["classifiers"].items():
        a, b = row["expected_accuracy_interval"]
        lines.append(f"- {name}: {_pct(row['expected_accuracy'])} [{_pct(a)}, {_pct(b)}]"
                     f" (against the dataset's labels at these poses: "
                     f"{_pct(row['label_accuracy'])})")
    names = list(entry["classifiers"])
    dataset = entry.get("dataset", {})
    lines += ["", "| family | poses | walks reached | ceiling [95%] | d (probe) | d (same time) | "
              + " | ".join(f"{n}: expected accuracy" for n in names) + " |",
              "|---|---|---|---|---|---|" + "---|" * len(names)]
    rows = [*entry["families"].items(), ("all", entry)]
    for family, row in rows:
        a, b = row["ceiling_interval"]
        same = (dataset.get("same_time_d") if family == "all"
                else dataset.get("families", {}).get(family, {}).get("same_time_d"))
        lines.append(f"| {family} | {row['poses']} | {_pct(row['reached'])} | "
                     f"{_pct(row['ceiling'])} [{_pct(a)}, {_pct(b)}] | {_pct(row['d'])} | "
                     f"{_pct(same)} | " + " | ".join(
                         _pct(row["classifiers"][n]["expected_accuracy"]) for n in names)
                     + " |")
    return lines


def protocols_section(result: dict[str, Any] | None,
                      ceiling: dict[str, Any] | None, test_set: str) -> list[str]:
    """The comparison report's section on evaluation protocols and the label ceiling."""
    lines = ["## Evaluation protocols: where a 96% can come from", ""]
    if result is None:
        return lines + ["Not measured yet: run `dvc repro protocols`.", ""]
    lines += [
        "The paper does not say how its test set was drawn. The same two setups (the "
        "ablation cells, the grid's budget, seeds " + ", ".join(map(str, result["seeds"]))
        + ") trained and scored under four protocols, each stopping early on its own "
        "validation data (`dvc repro protocols`, `reports/protocols.json`). Leakage: the "
        "share of test patches with a training patch of the same map within 5 cm and 5 "
        "degrees. Intervals: 95%, bootstrap over the test terrains, mean of the seeds' "
        "bounds.", "", "![protocols](protocols.png)", "", protocols_markdown(result), "",
        verdict(result), "", "What each figure means for a user who runs the model on "
        "terrain it has never seen:", "", protocols_meaning(), ""]
    if ceiling is not None:
        lines += ["## The label ceiling where the test samples are", ""]
        lines += ceiling_lines(ceiling, test_set) + [""]
    return lines
