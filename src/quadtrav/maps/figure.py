"""The traversability-map figure: the terrain beside each classifier's worst-heading map.

Panel 1 shows the heightmap (greyscale heights, hill-shaded); each further panel shows one
classifier's minimum-over-headings P(traversable), red (0) to green (1), over the shaded
terrain. Where ground truth is given (the labeled rollout samples of this terrain), it is
drawn on every map panel as small dots: green traversable, black not traversable
(outlined, so each stays visible on either end of the colour scale).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib import colors
from matplotlib.figure import Figure

from quadtrav.dataset.config import LabelConfig
from quadtrav.dataset.labels import label_samples
from quadtrav.dataset.records import PatchSet
from quadtrav.errors import QuadtravError
from quadtrav.figures import plt
from quadtrav.heightmap import Heightmap
from quadtrav.maps.format import TraversabilityMap
from quadtrav.rollouts.records import TerrainRollouts

PANEL_IN = 4.2
"""Side of one panel in inches (420 px at dpi 100)."""


@dataclass
class GroundTruth:
    """Labeled robot positions: x, y in metres (world frame), label 1 = traversable."""

    x: np.ndarray
    y: np.ndarray
    label: np.ndarray

    def __post_init__(self) -> None:
        self.x = np.asarray(self.x, np.float64).ravel()
        self.y = np.asarray(self.y, np.float64).ravel()
        self.label = np.asarray(self.label).ravel().astype(bool)
        if not len(self.x) == len(self.y) == len(self.label):
            raise ValueError("ground truth x, y and label differ in length")


def _extent(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float, float]:
    """imshow extent putting each value's pixel centre on its coordinate."""
    dx = (x[-1] - x[0]) / (len(x) - 1) if len(x) > 1 else 1.0
    dy = (y[-1] - y[0]) / (len(y) - 1) if len(y) > 1 else 1.0
    return (x[0] - dx / 2, x[-1] + dx / 2, y[0] - dy / 2, y[-1] + dy / 2)


def _hillshade(heightmap: Heightmap) -> np.ndarray:
    """(ny, nx) illumination in [0, 1], light from the north-west."""
    light = colors.LightSource(azdeg=315, altdeg=45)
    res = heightmap.resolution
    return light.hillshade(heightmap.heights.astype(np.float64), vert_exag=1.0, dx=res, dy=res)


def _draw_truth(ax, truth: GroundTruth) -> None:
    for label, colour, edge, text in ((True, "lime", "black", "traversable"),
                                      (False, "black", "white", "not traversable")):
        chosen = truth.label == label
        ax.scatter(truth.x[chosen], truth.y[chosen], s=4, c=colour, linewidths=0.2,
                   edgecolors=edge, label=f"{text} ({int(chosen.sum())})", rasterized=True)
    ax.legend(loc="upper right", fontsize=7, markerscale=3, framealpha=0.8)


def map_figure(heightmap: Heightmap, maps: Sequence[TraversabilityMap],
               truth: GroundTruth | tuple | None = None) -> Figure:
    """The heightmap beside each map's minimum over headings (red -> green, 0..1), with the
    ground truth (``GroundTruth`` or a tuple ``(x, y, label)``) drawn on the map panels."""
    if truth is not None and not isinstance(truth, GroundTruth):
        truth = GroundTruth(*truth)
    ny, nx = heightmap.shape
    grid_x = np.arange(nx) * heightmap.resolution
    grid_y = np.arange(ny) * heightmap.resolution
    terrain_extent = _extent(grid_x, grid_y)
    shade = _hillshade(heightmap)

    panels = 1 + len(maps)
    fig, axes = plt.subplots(1, panels, figsize=((PANEL_IN + 1.0) * panels, PANEL_IN + 0.4),
                             squeeze=False, layout="constrained")
    axes = axes[0]
    heights = heightmap.heights
    ax = axes[0]
    image = ax.imshow(heights, origin="lower", extent=terrain_extent, cmap="gray",
                      interpolation="nearest")
    ax.imshow(shade, origin="lower", extent=terrain_extent, cmap="gray", alpha=0.35,
              vmin=0.0, vmax=1.0, interpolation="nearest")
    ax.set_title(f"{heightmap.name}\nheights", fontsize=9)
    fig.colorbar(image, ax=ax, shrink=0.8, label="height (m)")

    for ax, tmap in zip(axes[1:], maps, strict=True):
        grid = tmap.to_grid()  # a lattice map resampled on cells of its own spacing
        ax.imshow(shade, origin="lower", extent=terrain_extent, cmap="gray", vmin=0.0,
                  vmax=1.0, interpolation="nearest")
        minimum = grid.minimum()
        overlay = ax.imshow(minimum, origin="lower", extent=_extent(grid.x, grid.y),
                            cmap="RdYlGn", vmin=0.0, vmax=1.0, alpha=0.8,
                            interpolation="nearest")
        ax.set_title(f"{tmap.classifier}: P(traversable), worst of {tmap.headings} headings\n"
                     f"{100 * (minimum >= 0.5).mean():.0f}% of the region traversable",
                     fontsize=9)
        fig.colorbar(overlay, ax=ax, shrink=0.8, label="P(traversable)")
        if truth is not None and len(truth.x):
            _draw_truth(ax, truth)
    for ax in axes:
        ax.set_xlim(terrain_extent[:2])
        ax.set_ylim(terrain_extent[2:])
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel("y (m)")
    return fig


def truth_from_dataset(patch_set: PatchSet, terrain: str,
                       where: str | Path = "dataset") -> GroundTruth:
    """The labeled samples of one terrain in a :class:`~quadtrav.dataset.records.PatchSet`:
    its robot positions (``pose[:, :2]``) and labels."""
    terrains = list(patch_set.meta.get("terrains", []))
    if terrain not in terrains:
        raise QuadtravError(where, f"holds no samples of terrain '{terrain}' (it has "
                                   f"{', '.join(terrains[:4]) or 'none'}"
                                   f"{', ...' if len(terrains) > 4 else ''})")
    rows = patch_set.terrain == terrains.index(terrain)
    return GroundTruth(patch_set.pose[rows, 0], patch_set.pose[rows, 1], patch_set.label[rows])


def truth_from_rollouts(rollouts: TerrainRollouts, label_cfg: LabelConfig,
                        flat_advancement_m: float, record_hz: float) -> GroundTruth:
    """The rollouts' samples labeled as the dataset stage labels them
    (:func:`quadtrav.dataset.labels.label_samples`), at the robot's positions."""
    labels = label_samples(rollouts, label_cfg, flat_advancement_m, record_hz)
    pose = rollouts.pose[labels.rows]
    return GroundTruth(pose[:, 0], pose[:, 1], labels.label)
