"""``reports/summary.png``: the paper beside ours, the label ceiling, navigation success."""

from __future__ import annotations

import textwrap
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from quadtrav.protocols.report import LABELS

COLOURS = {"baseline": "tab:blue", "improved": "tab:orange"}
SOURCES = {"none": "goal only", "geometric": "geometric filters", "baseline": "baseline CNN",
           "improved": "improved CNN"}


def summary_figure(summary: dict[str, Any]) -> Figure:
    """Left: test accuracy per protocol and model (bars: mean of seeds with its 95%
    interval; crosses: the memorizer where it answers), the paper's figure and the approach
    probe's ceiling on test as lines.
    Right: success rate of the closed-loop episodes per map source, with 95% intervals."""
    fig = Figure(figsize=(12, 5.2), layout="constrained")
    left, right = fig.subplots(1, 2, width_ratios=[2.2, 1])
    models = summary["models"]
    protocols = list(next(iter(models.values()))["protocols"])
    width = 0.8 / len(models)
    for i, (model, entry) in enumerate(models.items()):
        x = np.arange(len(protocols)) + (i - (len(models) - 1) / 2) * width
        acc = np.array([entry["protocols"][p]["accuracy"] for p in protocols]) * 100
        low = np.array([entry["protocols"][p]["accuracy_interval"][0] for p in protocols]) * 100
        high = np.array([entry["protocols"][p]["accuracy_interval"][1] for p in protocols]) * 100
        left.bar(x, acc, width * 0.95, color=COLOURS.get(model), alpha=0.75,
                 label=f"{model} ({entry['train_set']})")
        left.errorbar(x, acc, yerr=[acc - low, high - acc], fmt="none", ecolor="black",
                      capsize=3)
        memorized = np.array([np.nan if entry["protocols"][p]["memorizer_coverage"] == 0
                              else entry["protocols"][p]["memorizer_accuracy"]
                              for p in protocols], float) * 100
        left.plot(x, memorized, "kx", ms=8, mew=2,
                  label="memorizer: the nearest training pose's label" if i == 0 else None)
        left.axhline(entry["paper_accuracy"] * 100, color=COLOURS.get(model), ls="--", lw=1.2,
                     label=f"paper, {model}: {entry['paper_accuracy']:.0%}")
    ceiling = summary["label_ceiling"]
    left.axhspan(ceiling["test_interval"][0] * 100, ceiling["test_interval"][1] * 100,
                 color="grey", alpha=0.18)
    left.axhline(ceiling["test"] * 100, color="black", lw=1.2,
                 label="ceiling of nominal approaches to reachable test poses: "
                       f"{ceiling['test']:.1%}")
    left.axhline(summary["majority_accuracy"] * 100, color="grey", ls=":", lw=1.2,
                 label=f"always 'traversable': {summary['majority_accuracy']:.1%}")
    left.set_xticks(np.arange(len(protocols)),
                    [textwrap.fill(LABELS[p], 18) for p in protocols], fontsize=9)
    left.set_ylim(50, 100)
    left.set_ylabel("test accuracy (%)")
    budget = summary["protocol_budget"]
    left.set_title("Paper vs ours, per evaluation protocol (each run to its own plateau, at "
                   f"most {budget['max_passes']:g} passes)", fontsize=11)
    left.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncols=3,
                frameon=False)

    nav = summary["navigation"]
    names = [s for s in SOURCES if s in nav["sources"]]
    rate = np.array([nav["sources"][s]["success_rate"] for s in names]) * 100
    low = np.array([nav["sources"][s]["success_interval"][0] for s in names]) * 100
    high = np.array([nav["sources"][s]["success_interval"][1] for s in names]) * 100
    colours = [COLOURS.get(s, "tab:grey") for s in names]
    right.bar(np.arange(len(names)), rate, 0.7, color=colours, alpha=0.75)
    right.errorbar(np.arange(len(names)), rate, yerr=[rate - low, high - rate], fmt="none",
                   ecolor="black", capsize=3)
    right.set_xticks(np.arange(len(names)), [SOURCES[s] for s in names], fontsize=9,
                     rotation=15)
    right.set_ylim(0, 100)
    right.set_ylabel("episodes reaching the goal (%)")
    right.set_title(f"DWA closed loop ({nav['episodes_per_source']} episodes,\n"
                    f"{nav['terrains']} {nav['terrain_set']} terrains)", fontsize=11)
    return fig
