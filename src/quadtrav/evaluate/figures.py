"""Figures of the evaluation: confusion matrices and per-family accuracy."""

from __future__ import annotations

from collections.abc import Collection, Mapping

import numpy as np
from matplotlib.figure import Figure

from quadtrav.figures import plt

CLASS_NAMES = ("blocked", "traversable")
"""Class 0 and class 1, as the figures and the confusion plot data name them."""


def confusion_figure(counts: np.ndarray, title: str) -> Figure:
    """Counts (left) and rates normalised per actual class (right); rows actual, columns
    predicted, class 0 (blocked) first."""
    counts = np.asarray(counts, dtype=np.int64)
    totals = counts.sum(axis=1, keepdims=True)
    rates = np.divide(counts, totals, out=np.zeros(counts.shape), where=totals > 0)
    fig, axes = plt.subplots(1, 2, figsize=(8.4, 3.8), layout="constrained")
    for ax, values, label in ((axes[0], counts, "count"), (axes[1], rates, "share of actual")):
        ax.imshow(rates, cmap="Blues", vmin=0, vmax=1)
        for (row, col), value in np.ndenumerate(values):
            text = f"{value:,}" if values is counts else f"{value:.1%}"
            ax.text(col, row, text, ha="center", va="center",
                    color="white" if rates[row, col] > 0.5 else "black", fontsize=12)
        ax.set_xticks([0, 1], CLASS_NAMES)
        ax.set_yticks([0, 1], CLASS_NAMES)
        ax.set_xlabel("predicted")
        ax.set_ylabel("actual")
        ax.set_title(label)
    fig.suptitle(title)
    return fig


def _number(value) -> float:
    """A metric for plotting: None (not defined, e.g. a family without samples) is NaN."""
    return np.nan if value is None else float(value)


def family_figure(per_family: Mapping[str, Mapping[str, Mapping[str, float]]]) -> Figure:
    """Test accuracy per terrain family, one bar per classifier (``per_family[classifier]
    [family]["accuracy"]``), with each family's traversable share as a reference line."""
    classifiers = list(per_family)
    families = sorted({family for rows in per_family.values() for family in rows})
    width = 0.8 / max(len(classifiers), 1)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.1 * len(families) + 2), 3.8),
                           layout="constrained")
    positions = np.arange(len(families))
    for index, name in enumerate(classifiers):
        values = [_number(per_family[name].get(f, {}).get("accuracy")) for f in families]
        ax.bar(positions + (index - (len(classifiers) - 1) / 2) * width, values, width,
               label=name)
    first = per_family[classifiers[0]] if classifiers else {}
    shares = [_number(first.get(f, {}).get("traversable_share")) for f in families]
    majority = [max(share, 1 - share) for share in shares]
    ax.scatter(positions, majority, marker="_", s=400, color="black", zorder=3,
               label="majority class")
    ax.set_xticks(positions, families)
    ax.set_ylim(0, 1)
    ax.set_ylabel("test accuracy")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), fontsize=8,
              ncols=len(classifiers) + 1, frameon=False)
    ax.set_title("Accuracy per terrain family (held-out test terrains)")
    return fig


def comparison_figure(cells: Mapping[str, object],
                      per_seed: Mapping[str, Mapping[str, Mapping[str, float]]],
                      paper: Mapping[str, object],
                      headline: Mapping[str, Mapping[str, object]],
                      differs: Collection[str] = ()) -> Figure:
    """Test accuracy per ablation cell: each seed a dot, the mean a bar; the paper's figure
    for its two setups (stars), our headline models (diamonds; hollow for those in
    ``differs``, trained otherwise than the row's cell) and the geometric baseline (dashed
    line)."""
    names = list(cells)
    fig, ax = plt.subplots(figsize=(11.0, 0.55 * len(names) + 1.8), layout="constrained")
    rows = np.arange(len(names))[::-1]
    labelled: set[str] = set()
    for row, name in zip(rows, names, strict=True):
        values = [seed["accuracy"] for seed in per_seed[name].values()]
        ax.barh(row, np.mean(values), color="#9ecae1", height=0.6)
        ax.scatter(values, [row] * len(values), color="#08519c", s=14, zorder=3,
                   label="ablation seed" if row == rows[0] else None)
    for model, entry in paper.items():
        row = rows[names.index(entry.cell)]
        ax.scatter(entry.accuracy, row, marker="*", s=180, color="#d62728", zorder=4,
                   label="paper (Table 1)" if model == next(iter(paper)) else None)
        if model in headline:
            matches = model not in differs
            label = ("our headline model (full budget)" if matches
                     else "our headline model, not trained as this cell")
            ax.scatter(headline[model]["accuracy"], row, marker="D", s=50, zorder=4,
                       facecolors="#ff7f0e" if matches else "none", edgecolors="#ff7f0e",
                       label=None if label in labelled else label)
            labelled.add(label)
    if "geometric" in headline:
        ax.axvline(headline["geometric"]["accuracy"], color="gray", linestyle="--",
                   label="geometric baseline")
    ax.set_yticks(rows, names)
    ax.set_xlim(0.5, 1.0)
    ax.set_xlabel("test accuracy (held-out terrains)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.set_title("Test accuracy: paper vs ours, and the ablation grid")
    return fig
