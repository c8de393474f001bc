"""The approach probe's section of ``reports/comparison.md``: what it measures, and how far
each classifier is from it."""

from __future__ import annotations

from typing import Any

HEADING = "The label ceiling of nominal approaches to reachable poses"
"""The section's heading (``quadtrav docs`` renders the section by it)."""


def _pct(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.1f}%"


def _pt(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:+.1f} pt"


def _interval(pair: list[float | None], points: bool = False) -> str:
    low, high = pair
    show = _pt if points else _pct
    return f"[{show(low)}, {show(high)}]"


def ceiling_lines(ceiling: dict[str, Any], set_name: str) -> list[str]:
    """The probe on one set: what it measures, its ceiling, each classifier's expected
    accuracy and gap with paired intervals, the table per family and the unreached poses."""
    entry = ceiling.get("sets", {}).get(set_name)
    if not entry:
        return []
    unreached = entry["unreached"]
    ends = ", ".join(f"{reason} {count}" for reason, count in
                     unreached["walks_by_end"].items() if count)
    offset = entry["label_offset_m"]["mean"]
    lines = [
        f"The approach probe on `{set_name}` walks the robot {ceiling['repeats']} times "
        f"toward each of {entry['poses']} sampled poses of the set, on a straight "
        f"{ceiling['approach_m']:g} m approach at the commanded speed, and labels a walk by "
        "the dataset's rule at its sample nearest the pose (on average "
        f"{'n/a' if offset is None else f'{100 * offset:.1f} cm'} from it) when it gets "
        "there. So p is the success rate of a **nominal arrival at a reachable pose**, not "
        "of the dataset's label process (which also labels robots one second after a spawn "
        "and robots already stumbling), and every figure below is over the "
        f"**{entry['reached_poses']} reached poses** ({_pct(entry['reached'])} of walks "
        f"reached their pose). {unreached['poses']} poses no walk reached ({ends or 'none'} "
        "among their walks) are counted apart. On the reached poses the probe's walks got "
        f"through {_pct(entry['traversable_share'])} of the time; the dataset labels the "
        f"same poses {_pct(entry['dataset_traversable_share'])} traversable.",
        "",
        f"**Ceiling {_pct(entry['ceiling'])}** {_interval(entry['ceiling_interval'])} "
        "(finite-R corrected, the distribution of p estimated per family; pooled over "
        f"families {_pct(entry['ceiling_pooled'])}, plug-in {_pct(entry['ceiling_plug_in'])}"
        f"), d {_pct(entry['d'])}. Intervals: 95%, a bootstrap of whole terrains drawn "
        f"within each family ({entry['terrains']} terrains), the ceiling and every "
        "classifier on the same draws, so each gap is paired.",
        "",
        "| classifier | expected accuracy on the probe's walks [95%] | ceiling minus it [95%] "
        "| accuracy on the dataset's labels at the same poses |",
        "|---|---|---|---|",
    ]
    for name, row in entry["classifiers"].items():
        lines.append(f"| {name} | {_pct(row['expected_accuracy'])} "
                     f"{_interval(row['expected_accuracy_interval'])} | {_pt(row['gap'])} "
                     f"{_interval(row['gap_interval'], points=True)} | "
                     f"{_pct(row['label_accuracy'])} |")
    names = [n for n in entry["classifiers"] if n != "always traversable"]
    dataset = entry.get("dataset", {})
    lines += ["", "Per family (intervals: a bootstrap over the family's reached poses):", "",
              "| family | poses | reached poses | unreached poses | walks reached | ceiling "
              "[95%] | d (probe) | d (same time) | probe traversable | dataset traversable | "
              + " | ".join(f"{n}: expected accuracy" for n in names) + " |",
              "|---|---|---|---|---|---|---|---|---|---|" + "---|" * len(names)]
    for family, row in entry["families"].items():
        same = dataset.get("families", {}).get(family, {}).get("same_time_d")
        lines.append(
            f"| {family} | {row['poses']} | {row['reached_poses']} | "
            f"{row['unreached']['poses']} | {_pct(row['reached'])} | {_pct(row['ceiling'])} "
            f"{_interval(row['ceiling_interval'])} | {_pct(row['d'])} | {_pct(same)} | "
            f"{_pct(row['traversable_share'])} | {_pct(row['dataset_traversable_share'])} | "
            + " | ".join(_pct(row["classifiers"][n]["expected_accuracy"]) for n in names)
            + " |")
    return lines


def ceiling_section(ceiling: dict[str, Any] | None, test_set: str) -> list[str]:
    """The comparison report's section on the label ceiling (nothing without a report)."""
    if ceiling is None:
        return []
    return [f"## {HEADING}", "", *ceiling_lines(ceiling, test_set), ""]
