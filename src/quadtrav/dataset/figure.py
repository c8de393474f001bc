"""Example patches of each class, as the CNN sees them (robot at left centre, facing right)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from quadtrav.dataset.config import PatchConfig
from quadtrav.dataset.patches import patch_offsets
from quadtrav.dataset.records import PatchSet
from quadtrav.dataset.repeats import FALL_CLASSES


def examples_figure(patch_set: PatchSet, cfg: PatchConfig, per_class: int = 8,
                    seed: int = 0) -> Figure:
    """Random patches of both classes, one row per class, with family and advancement."""
    rng = np.random.default_rng(seed)
    u, v = patch_offsets(cfg)
    extent = (u.min(), u.max(), v.min(), v.max())
    fig, axes = plt.subplots(2, per_class, figsize=(1.6 * per_class, 4.0), squeeze=False)
    for row, (label, title) in enumerate([(1, "traversable"), (0, "not traversable")]):
        chosen = np.flatnonzero(patch_set.label == label)
        chosen = rng.choice(chosen, min(per_class, len(chosen)), replace=False)
        for ax in axes[row]:
            ax.set_axis_off()
        for ax, i in zip(axes[row], chosen, strict=False):
            patch = patch_set.patches[i].astype(np.float32)
            ax.imshow(patch, origin="lower", extent=extent, cmap="terrain",
                      vmin=-0.4, vmax=0.4)
            ax.plot([0], [0], marker=">", color="red", markersize=5)
            family = patch_set.meta["families"][patch_set.family[i]]
            ax.set_title(f"{family}\n{patch_set.advancement[i]:.2f} m", fontsize=7)
        axes[row][0].text(-0.15, 0.5, title, transform=axes[row][0].transAxes, rotation=90,
                          va="center", ha="right", fontsize=9)
    fig.suptitle(f"{patch_set.meta['set']}: example patches ({cfg.side_m:g} m, heights -0.4..0.4 m"
                 f" relative to the robot; red: robot, facing +x)", fontsize=9)
    fig.tight_layout()
    return fig


def repeatability_figure(report: dict) -> Figure:
    """Pair disagreement d per family and set, with the accuracy bound it implies; and
    where d comes from: each family's d split by how many of a pair's two walks fall within
    the label window (over every set but train12, a subset of train60)."""
    sets = [name for name, stats in report["sets"].items() if stats["repeatability"]["single"]
            ["pairs"]]
    families = sorted({f for name in sets for f in report["sets"][name]["repeatability"]
                       ["families"]})
    fig, (ax, split_ax) = plt.subplots(
        2, 1, figsize=(0.6 * len(families) * max(len(sets), 1) / 2 + 6, 8.6),
        constrained_layout=True)
    width = 0.8 / max(len(sets), 1)
    for k, name in enumerate(sets):
        per_family = report["sets"][name]["repeatability"]["families"]
        values = [per_family.get(f, {}).get("single", {}).get("d", np.nan) for f in families]
        overall = report["sets"][name]["repeatability"]["single"]
        ax.bar(np.arange(len(families)) + (k - (len(sets) - 1) / 2) * width,
               100 * np.nan_to_num(np.array(values, float)), width,
               label=f"{name}: d = {100 * overall['d']:.1f}% "
                     f"(accuracy at most {100 * overall['bound']:.0f}%)")
    ax.set_title("Label repeatability: of pairs of walks over the same patch at the same time "
                 "of two repeats,\nthe share with different labels (a classifier's accuracy "
                 "on such labels is at most 1 - d/2)", fontsize=10)
    ax.legend(fontsize=8)

    held = report["repeatability"]
    columns = families + ["all"]
    bottom = np.zeros(len(columns))
    words = {"neither": "no fall in the label window", "one": "one of the two walks fell",
             "both": "both walks fell"}
    colours = {"neither": "0.7", "one": "tab:red", "both": "tab:purple"}
    for cls in FALL_CLASSES:
        share = []
        for column in columns:
            stats = held if column == "all" else held["families"].get(column)
            if not stats or not stats["single"] or not stats["single"]["pairs"]:
                share.append(0.0)
                continue
            part = stats["by_fall"][cls]
            share.append((part["d"] or 0.0) * part["pairs"] / stats["single"]["pairs"])
        split_ax.bar(np.arange(len(columns)), 100 * np.array(share), 0.6, bottom=100 * bottom,
                     color=colours[cls], label=words[cls])
        bottom += np.array(share)
    split_ax.set_xticks(np.arange(len(columns)))
    split_ax.set_xticklabels(columns)
    split_ax.set_title("Where d comes from: the disagreeing pairs by how many of their two "
                       "walks fall\nwithin the label window after the patch (every set but "
                       "train12)", fontsize=10)
    split_ax.legend(fontsize=8)
    for axis in (ax, split_ax):
        axis.set_ylabel("pair disagreement d (%)")
        axis.axhline(3.0, color="0.4", ls=":", lw=1)
        axis.grid(axis="y", alpha=0.3)
    ax.set_xticks(np.arange(len(families)))
    ax.set_xticklabels(families)
    return fig


def rules_figure(comparison: dict) -> Figure:
    """Each candidate label rule's pair disagreement against its traversable share, one
    panel per compared set, the qualifying share range shaded and the best rule marked."""
    from quadtrav.dataset.rules import deciding_d

    sets = comparison["sets"]
    fig, axes = plt.subplots(1, len(sets), figsize=(6.2 * len(sets), 4.6), squeeze=False,
                             constrained_layout=True)
    low, high = comparison["traversable_range"]
    for ax, name in zip(axes[0], sets, strict=True):
        ax.axvspan(100 * low, 100 * high, color="0.92", zorder=0,
                   label="qualifying class balance")
        for entry in comparison["rules"]:
            score = entry["sets"][name]
            if score["traversable_share"] is None:
                continue
            x, y = 100 * score["traversable_share"], 100 * deciding_d(score)
            best = entry["name"] == comparison["best"]
            ax.scatter(x, y, s=70 if best else 30, zorder=3,
                       marker="*" if entry["configured"] else "o",
                       color="C3" if best else ("C0" if entry["rule"]["reference"] == "time"
                                                else "C2"))
            ax.annotate(entry["name"], (x, y), fontsize=7, xytext=(4, 3),
                        textcoords="offset points")
        ax.set_xlabel("traversable share of the labels (%)")
        ax.set_ylabel("pair disagreement d (%)")
        ax.set_title(f"{name}" + (" (decides)" if name == comparison["decided_on"] else ""),
                     fontsize=10)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8, loc="lower left")
    fig.suptitle("Label rules: repeatability against class balance (star: dataset.label; "
                 f"red: best qualifying, {comparison['best']}; blue: time, green: distance)",
                 fontsize=10)
    return fig
