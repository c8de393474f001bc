"""The approach probe's figure: per family the ceiling beside each classifier, and d."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure


def ceiling_figure(summary: dict[str, Any]) -> Figure:
    """One row per set: (left) per family and over all reached poses, the Bayes ceiling with
    its interval and each classifier's expected accuracy on the same poses; (right) d from
    the probe beside the dataset stage's same-time and pose-matched d."""
    import matplotlib.pyplot as plt

    sets = list(summary["sets"])
    fig, axes = plt.subplots(len(sets), 2, figsize=(14, 4.2 * len(sets)), squeeze=False,
                             constrained_layout=True)
    for row, set_name in enumerate(sets):
        entry = summary["sets"][set_name]
        families = list(entry["families"]) + ["all"]
        groups = [entry["families"][f] for f in families[:-1]] + [entry]
        x = np.arange(len(families))
        ax = axes[row, 0]
        ceiling = np.array([g["ceiling"] or np.nan for g in groups])
        low = np.array([g["ceiling_interval"][0] or np.nan for g in groups])
        high = np.array([g["ceiling_interval"][1] or np.nan for g in groups])
        ax.bar(x, 100 * ceiling, 0.7, color="0.85", label="ceiling E[max(p, 1-p)]")
        ax.errorbar(x, 100 * ceiling, yerr=[100 * (ceiling - low), 100 * (high - ceiling)],
                    fmt="none", color="0.4", capsize=3)
        markers = "os^Dv"
        names = list(entry["classifiers"])
        for k, name in enumerate(names):
            values = [g["classifiers"][name]["expected_accuracy"] or np.nan for g in groups]
            ax.plot(x + (k - (len(names) - 1) / 2) * 0.15, 100 * np.array(values),
                    markers[k % len(markers)], label=f"{name}: expected accuracy")
        ax.set_xticks(x, families, fontsize=8)
        ax.set_ylim(40, 100)
        ax.set_ylabel("%")
        ax.set_title(f"{set_name}: the ceiling of nominal approaches to the reached poses "
                     f"({summary['repeats']} walks each), and each classifier there",
                     fontsize=10)
        ax.legend(fontsize=7, loc="lower left")
        ax = axes[row, 1]
        dataset = entry.get("dataset", {}).get("families", {})
        columns = {
            "approach probe": [g["d"] for g in groups],
            "same time (dataset)": [dataset.get(f, {}).get("same_time_d") for f in families[:-1]]
            + [entry.get("dataset", {}).get("same_time_d")],
            "pose-matched (dataset)": [dataset.get(f, {}).get("pose_matched_d")
                                       for f in families[:-1]]
            + [entry.get("dataset", {}).get("pose_matched_d")],
        }
        width = 0.8 / len(columns)
        for k, (name, values) in enumerate(columns.items()):
            ax.bar(x + (k - 1) * width, [100 * (v if v is not None else np.nan) for v in values],
                   width, label=name)
        ax.set_xticks(x, families, fontsize=8)
        ax.set_ylabel("pair disagreement d (%)")
        ax.set_title(f"{set_name}: label disagreement, three ways of pairing walks",
                     fontsize=10)
        ax.legend(fontsize=7)
    return fig
