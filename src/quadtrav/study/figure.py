"""Figures of the classifier study: one per lever, and every lever's gain at a glance."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from quadtrav.figures import plt


def lever_figure(report: dict[str, Any], lever: str, out_dir: Path) -> Figure:
    """Per architecture: each seed's best validation accuracy, the reference's beside the
    lever's (left), and the validation curves averaged over seeds (right)."""
    from quadtrav.study.stage import mean_curve

    reference = report["reference"]
    setups = list(report["setups"])
    entry = report["levers"][lever]
    fig, axes = plt.subplots(len(setups), 2, figsize=(9.0, 3.0 * len(setups)),
                             layout="constrained", squeeze=False)
    for row, setup in enumerate(setups):
        dots, curves = axes[row]
        for x, name in enumerate((reference, lever)):
            values = report["levers"][name]["setups"][setup]["val"]["per_seed"]
            dots.plot(np.full(len(values), x), values, "o", alpha=0.7,
                      color="tab:gray" if name == reference else "tab:blue")
            dots.plot([x - 0.2, x + 0.2], [np.mean(values)] * 2, "k-")
            curve = mean_curve(out_dir / name / setup, report["seeds"])
            curves.plot([e for e, _ in curve], [a for _, a in curve], "o-", label=name,
                        color="tab:gray" if name == reference else "tab:blue")
        gain = entry["setups"][setup]["gain_val"]
        dots.set_xticks([0, 1], [reference, lever])
        dots.set_xlim(-0.6, 1.6)
        dots.set_ylabel("best val accuracy")
        dots.set_title(f"{setup}: {gain['gain'] * 100:+.1f} pts ± {gain['spread'] * 100:.1f} "
                       f"({gain['verdict']})", fontsize=10)
        curves.set_xlabel("epoch")
        curves.set_ylabel("val accuracy (mean over seeds)")
        curves.legend(fontsize=8)
        curves.set_title(f"{setup}: validation curves", fontsize=10)
    fig.suptitle(f"{lever}: {entry['about']} ({len(report['seeds'])} seeds)")
    return fig


def study_figure(report: dict[str, Any]) -> Figure:
    """Every lever's mean validation gain over the reference per architecture, with the
    larger seed standard deviation as its error bar."""
    reference = report["reference"]
    levers = [name for name in report["levers"] if name != reference]
    setups = list(report["setups"])
    fig, ax = plt.subplots(figsize=(1.2 + 1.3 * max(len(levers), 1), 3.6), layout="constrained")
    width = 0.8 / max(len(setups), 1)
    for k, setup in enumerate(setups):
        gains = [report["levers"][name]["setups"][setup]["gain_val"] for name in levers]
        x = np.arange(len(levers)) + (k - (len(setups) - 1) / 2) * width
        ax.bar(x, [g["gain"] * 100 for g in gains], width,
               yerr=[g["spread"] * 100 for g in gains], capsize=3, label=setup)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(np.arange(len(levers)), levers, rotation=20, ha="right")
    ax.set_ylabel(f"val accuracy gain over {reference} (pts)")
    ax.legend(fontsize=8)
    ax.set_title("The classifier study: gain on val, ± the larger seed std", fontsize=10)
    return fig
