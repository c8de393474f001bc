"""Figures of the rollouts: trajectories over their terrain, and how trials ended."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from quadtrav.heightmap import Heightmap
from quadtrav.rollouts.records import END_REASONS, TerrainRollouts
from quadtrav.terrain.figure import relief

END_COLOURS = {"timeout": "tab:blue", "left_map": "tab:green", "fell": "tab:red",
               "unstable": "black"}


def trajectories_figure(maps: Sequence[tuple[Heightmap, TerrainRollouts]],
                        columns: int = 4) -> Figure:
    """Every trial's base path over its terrain, coloured by how the trial ended."""
    rows = int(np.ceil(len(maps) / columns))
    fig, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 3.4 * rows + 0.4),
                             squeeze=False)
    for ax in axes.flat:
        ax.set_axis_off()
    for ax, (heightmap, rollouts) in zip(axes.flat, maps, strict=False):
        width, depth = heightmap.extent
        ax.imshow(relief(heightmap), origin="lower", extent=(0, width, 0, depth))
        for trial in range(rollouts.n_trials):
            path = rollouts.pose[rollouts.samples_of(trial)]
            colour = END_COLOURS[END_REASONS[rollouts.end_reason[trial]]]
            ax.plot(path[:, 0], path[:, 1], color=colour, linewidth=0.9)
            if len(path):
                ax.plot(path[-1, 0], path[-1, 1], marker="x" if colour == "tab:red" else ".",
                        color=colour, markersize=4)
        ends = rollouts.end_counts()
        meta = heightmap.meta
        ax.set_title(f"{heightmap.name} (d={meta.get('difficulty', float('nan')):.2f})\n"
                     f"fell {ends['fell']}, left {ends['left_map']}, "
                     f"timeout {ends['timeout']}", fontsize=8)
    handles = [plt.Line2D([], [], color=c, label=r) for r, c in END_COLOURS.items()]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8)
    fig.suptitle("Rollouts: base paths, coloured by how each trial ended", fontsize=10)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return fig


def end_reasons_figure(per_family: dict[str, dict[str, int]],
                       difficulty_falls: Sequence[tuple[float, float]]) -> Figure:
    """End reasons per terrain family, and the share of falls against map difficulty."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 3.8))
    families = sorted(per_family)
    bottom = np.zeros(len(families))
    for reason, colour in END_COLOURS.items():
        counts = np.array([per_family[f].get(reason, 0) for f in families], float)
        totals = np.array([max(sum(per_family[f].values()), 1) for f in families], float)
        left.bar(families, counts / totals, bottom=bottom, color=colour, label=reason)
        bottom += counts / totals
    left.set_ylabel("share of trials")
    left.set_title("How trials ended, per family (all sets)")
    left.legend(fontsize=8, loc="upper left", ncol=4)
    left.set_ylim(0, 1.15)
    left.tick_params(axis="x", rotation=30)
    d, falls = np.array(difficulty_falls).T if difficulty_falls else ([], [])
    right.scatter(d, falls, s=14, color="tab:red")
    right.set_xlabel("map difficulty")
    right.set_ylabel("share of trials that fell")
    right.set_title("Falls against difficulty (one dot per map)")
    right.set_ylim(-0.05, 1.05)
    right.grid(alpha=0.3)
    fig.tight_layout()
    return fig
