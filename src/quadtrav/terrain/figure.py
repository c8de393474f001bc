"""The overview figure of a terrain set: every map as shaded relief (the paper's Fig. 1)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LightSource, ListedColormap
from matplotlib.figure import Figure

from quadtrav.heightmap import Heightmap

_LIGHT = LightSource(azdeg=315, altdeg=45)
# matplotlib's "terrain" without its sea blues: low ground green, high ground brown to white.
_LAND = ListedColormap(plt.get_cmap("terrain")(np.linspace(0.25, 1.0, 256)), name="land")


def relief(heightmap: Heightmap) -> np.ndarray:
    """RGB shaded relief of a heightmap, colour by height (per map), shade by slope."""
    h = heightmap.heights.astype(np.float64)
    span = float(h.max() - h.min())
    return _LIGHT.shade(
        h, cmap=_LAND, blend_mode="soft", vert_exag=1.0,
        dx=heightmap.resolution, dy=heightmap.resolution,
        vmin=h.min(), vmax=h.min() + max(span, 0.05),
    )


def set_figure(maps: Sequence[Heightmap], title: str, columns: int = 10) -> Figure:
    """A grid of every map in a set, each titled with its family, difficulty and relief."""
    columns = min(columns, len(maps))
    rows = math.ceil(len(maps) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(1.7 * columns, 1.95 * rows + 0.5),
                             squeeze=False)
    for ax in axes.flat:
        ax.set_axis_off()
    for ax, heightmap in zip(axes.flat, maps, strict=False):
        meta = heightmap.meta
        width, depth = heightmap.extent
        ax.imshow(relief(heightmap), origin="lower", extent=(0, width, 0, depth))
        span = float(heightmap.heights.max() - heightmap.heights.min())
        ax.set_title(
            f"{meta.get('index', '')} {meta.get('family', heightmap.name)}\n"
            f"d={meta.get('difficulty', float('nan')):.2f}  {span:.2f} m",
            fontsize=7,
        )
    extent = maps[0].extent
    fig.suptitle(
        f"{title}: {len(maps)} maps, {extent[0]:g} x {extent[1]:g} m at "
        f"{maps[0].resolution:g} m (d = difficulty, span = height range)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig
