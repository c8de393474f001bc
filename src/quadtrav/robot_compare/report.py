"""The robots' comparison as a table and a figure."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure


def _pct(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.1f}%"


def comparison_markdown(report: dict[str, Any]) -> str:
    """Per controller, on the compared set: falls, balance, label repeatability, speed; then
    the choice and its rule; then falls and d per family."""
    return f"# The robots on {report['set']}\n\n" + comparison_tables(report)


def comparison_tables(report: dict[str, Any]) -> str:
    """:func:`comparison_markdown` without its title (what the docs show)."""
    rows = report["robots"]
    lines = ["| robot | controller | terrain difficulty | trials | falls per trial | "
             "traversable (natural) | samples | d, single walks (pairs) | "
             "d, pose-matched (coverage) | share of disagreeing pairs with one walk fallen | "
             "probe: ceiling [95%], d (poses reached) | sim-s per process wall-s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        one = r["by_fall"]["one"]["share_of_disagreements"]
        walked = r.get("probe")
        probe = "not walked" if not walked else (
            f"{_pct(walked['ceiling'])} [{_pct(walked['ceiling_interval'][0])}, "
            f"{_pct(walked['ceiling_interval'][1])}], d {_pct(walked['d'])} "
            f"({walked['reached_poses']} of {walked['poses']})")
        lines.append(
            f"| {r['robot']} | {r['controller']} | {r['difficulty'][0]:g}-{r['difficulty'][1]:g} "
            f"| {r['falls']['trials']} | {_pct(r['falls']['fell_share'])} "
            f"| {_pct(r['traversable_share'])} | {r['samples']} "
            f"| {_pct(r['d_single'])} ({r['d_single_pairs']}) "
            f"| {_pct(r['d_pose_matched'])} ({_pct(r['pose_matched_coverage'])}) "
            f"| {_pct(one)} | {probe} | {r['sim_s_per_process_wall_s'] or 'n/a (resumed)'} |")
    choice = report["choice"]
    lines += ["", f"Chosen on {report['set']}: **{choice['chosen'] or 'none'}** "
                  f"({choice['rule']}; qualified: {', '.join(choice['qualified']) or 'none'}).",
              "", "Per family: falls per trial, traversable share, d of single walks:", "",
              "| family | " + " | ".join(r["robot"] for r in rows) + " |",
              "|---|" + "---|" * len(rows)]
    families = sorted({f for r in rows for f in r["falls"]["families"]})
    for family in families:
        cells = []
        for r in rows:
            falls = r["falls"]["families"].get(family, {})
            part = r["families"].get(family, {})
            cells.append(f"{_pct(falls.get('fell_share'))} falls, "
                         f"{_pct(part.get('traversable_share'))} trav., "
                         f"d {_pct(part.get('d_single'))}")
        lines.append(f"| {family} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def comparison_figure(report: dict[str, Any]) -> Figure:
    """Per family, for each robot: (left) falls per trial, (right) single-walk d."""
    import matplotlib.pyplot as plt

    rows = report["robots"]
    families = sorted({f for r in rows for f in r["falls"]["families"]}) + ["all"]
    x = np.arange(len(families))
    width = 0.8 / max(len(rows), 1)
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.2), constrained_layout=True)

    def value(r: dict[str, Any], family: str, which: str) -> float:
        if which == "falls":
            part = r["falls"] if family == "all" else r["falls"]["families"].get(family, {})
            v = part.get("fell_share")
        else:
            v = r["d_single"] if family == "all" else r["families"].get(family, {}).get(
                "d_single")
        return np.nan if v is None else 100 * v

    for ax, which, title in ((axes[0], "falls", "Falls per trial"),
                             (axes[1], "d", "Label disagreement d, single walks")):
        for k, r in enumerate(rows):
            ax.bar(x + (k - (len(rows) - 1) / 2) * width,
                   [value(r, f, which) for f in families], width, label=r["robot"])
        ax.set_xticks(x, families, fontsize=8)
        ax.set_ylabel("%")
        ax.set_title(f"{title} on {report['set']}", fontsize=10)
        ax.legend(fontsize=8)
    return fig
