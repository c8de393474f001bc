"""The arrival-state figure: per family, nominal arrivals against the rest."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure


def arrival_figure(result: dict[str, Any], test_set: str) -> Figure:
    """Per family of the test set (and over all of it), for nominal arrivals and the rest:
    (left) the share of samples and the pose-matched d; (right) each classifier's
    accuracy."""
    import matplotlib.pyplot as plt

    entry = result["sets"].get(test_set) or next(iter(result["sets"].values()))
    families = list(entry["families"]) + ["all"]
    groups = [entry["families"][f] for f in families[:-1]] + [
        {"nominal": entry["states"]["nominal"], "rest": entry["states"]["rest"]}]
    x = np.arange(len(families))
    fig, axes = plt.subplots(1, 2, figsize=(14, 4.5), constrained_layout=True)

    def values(group: str, key: str) -> np.ndarray:
        return np.array([100 * (g[group][key] if g[group][key] is not None else np.nan)
                         for g in groups])

    ax = axes[0]
    ax.bar(x - 0.2, values("nominal", "pose_matched_d"), 0.4, label="d, nominal arrivals")
    ax.bar(x + 0.2, values("rest", "pose_matched_d"), 0.4, label="d, the rest")
    ax.plot(x, values("rest", "share"), "kD", label="share of samples not nominal")
    ax.set_xticks(x, families, fontsize=8)
    ax.set_ylabel("%")
    ax.set_title("Pose-matched label disagreement d by arrival state", fontsize=10)
    ax.legend(fontsize=8)
    ax = axes[1]
    names = list(entry["states"]["nominal"].get("classifiers", {}))
    width = 0.8 / max(2 * len(names), 1)
    for k, name in enumerate(names):
        for j, group in enumerate(("nominal", "rest")):
            accuracy = [100 * ((g[group].get("classifiers") or {}).get(name) or {}).get(
                "accuracy", np.nan) if g[group].get("classifiers", {}).get(name) else np.nan
                for g in groups]
            ax.bar(x + (2 * k + j - len(names) + 0.5) * width, accuracy, width,
                   label=f"{name}, {group}", alpha=1.0 if group == "nominal" else 0.5)
    ax.set_xticks(x, families, fontsize=8)
    ax.set_ylim(40, 100)
    ax.set_ylabel("test accuracy (%)")
    ax.set_title(f"Each classifier on {test_set}: where the robot arrived nominally, and the "
                 "rest", fontsize=10)
    if names:
        ax.legend(fontsize=7, ncol=2)
    return fig
