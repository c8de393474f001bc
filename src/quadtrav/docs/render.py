"""What each marked block of the docs is made of: one function per block name, each reading
the committed reports (``reports/``) and returning Markdown.

Every figure a stage or a benchmark produces reaches README.md and docs/ through here, so a
page cannot drift from the reports: ``quadtrav docs`` rewrites the blocks after a run, and a
test fails when a committed page differs from what this module makes of the committed
reports.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from quadtrav.errors import QuadtravError
from quadtrav.stage_times import minutes as _minutes

REPORTS_DIR = Path("reports")
PAGES = ("README.md", "docs")
"""The pages the renderer fills: README.md and every Markdown file under docs/."""


def _pct(value: float, digits: int = 1) -> str:
    return f"{100 * value:.{digits}f}%"


def _interval(pair: list[float]) -> str:
    return f"[{_pct(pair[0])}, {_pct(pair[1])}]"


class Reports:
    """The committed reports, read on first use; a missing or broken one is one error
    naming it."""

    def __init__(self, root: Path = REPORTS_DIR):
        self.root = root
        self._read: dict[str, Any] = {}

    def json(self, name: str) -> Any:
        if name not in self._read:
            path = self.root / name
            try:
                self._read[name] = json.loads(path.read_text())
            except FileNotFoundError:
                raise QuadtravError(path, "no such report (run `dvc repro`, or the benchmark "
                                          "that writes it)") from None
            except ValueError as error:
                raise QuadtravError(path, f"not JSON ({error})") from error
        return self._read[name]

    def section(self, name: str, heading: str) -> str:
        """The body of the ``## heading`` section of a generated Markdown report."""
        path = self.root / name
        if not path.is_file():
            raise QuadtravError(path, "no such report (run `dvc repro`)")
        text = path.read_text()
        match = re.search(rf"^## {re.escape(heading)}\n(.*?)(?=^## |\Z)", text,
                          re.DOTALL | re.MULTILINE)
        if match is None:
            raise QuadtravError(path, f"no section '## {heading}'")
        # the report's own relative links, from the repository's root
        body = match.group(1).strip()
        return re.sub(r"\]\((?!https?:|#|/)([^)]+)\)", r"](reports/\1)", body)


# --- README ---------------------------------------------------------------------------

def glance(reports: Reports) -> str:
    """The result at a glance (``reports/summary.json``): the paper beside ours per model
    and protocol (one budget rule for every protocol), the memorizer, the headline models
    against the label ceiling, and navigation success per map source."""
    summary = reports.json("summary.json")
    budget = summary["protocol_budget"]
    seeds = len(summary["protocol_seeds"])
    lines = ["| model (training maps) | paper | held-out terrains | held-out trajectories | "
             "random patch split | patch split, test as validation | memorizer on the patch "
             "split | passes to the patch split's pick |",
             "|---|---|---|---|---|---|---|---|"]
    for model, entry in summary["models"].items():
        protocols = entry["protocols"]
        lines.append(
            f"| {model} ({entry['train_set']}) | {_pct(entry['paper_accuracy'], 0)} | "
            + " | ".join(f"**{_pct(protocols[p]['accuracy'])}**" if p == "terrains"
                         else _pct(protocols[p]["accuracy"])
                         for p in ("terrains", "trajectories", "patches",
                                   "patches_test_as_val"))
            + f" | {_pct(protocols['patches']['memorizer_accuracy'])} | "
            f"{protocols['patches']['passes']:.1f} |")
    ceiling = summary["label_ceiling"]
    runs = f"the mean of {seeds} seeds, each" if seeds > 1 else "one seed's run,"
    lines += ["", "The protocols are the long curves' [kept profile](#kept-profiles): "
                  f"every figure is {runs} trained to its own validation plateau "
                  "(a check every "
                  f"1/{budget['checks_per_pass']} pass, stopped after "
                  f"{budget['patience_passes']:g} passes without a better one, at most "
                  f"{budget['max_passes']:g}); the memorizer learns nothing: each test patch "
                  "takes the label of its nearest training patch of the same map.", "",
              "| headline model | test accuracy [95%] | AUC | FPR | expected accuracy on the "
              "probe's walks | ceiling minus it [95%] | accuracy, nominal arrivals / the "
              "rest |", "|---|---|---|---|---|---|---|"]
    for model, entry in summary["models"].items():
        probe = entry["probe"]
        low, high = probe["gap_interval"]
        arrival = entry["arrival_accuracy"]
        lines.append(
            f"| {model} ({entry['train_set']}) | **{_pct(entry['test_accuracy'])}** "
            f"{_interval(entry['test_accuracy_interval'])} | {entry['test_auc']:.3f} | "
            f"{_pct(entry['test_fpr'])} | {_pct(probe['expected_accuracy'])} | "
            f"{100 * probe['gap']:+.1f} pt [{100 * low:+.1f}, {100 * high:+.1f}] | "
            f"{_pct(arrival['nominal'])} / {_pct(arrival['rest'])} |")
    nav = summary["navigation"]
    names = {"none": "goal only", "geometric": "geometric filters", "baseline": "baseline CNN",
             "improved": "improved CNN"}
    order = [s for s in names if s in nav["sources"]] + \
        [s for s in nav["sources"] if s not in names]
    rates = ", ".join(f"{names.get(source, source)} "
                      f"**{_pct(nav['sources'][source]['success_rate'], 0)}**"
                      for source in order)
    arrival = summary["arrival"]
    lines += ["", f"Always answering 'traversable' scores {_pct(summary['majority_accuracy'])} "
                  "on the test set. The approach probe's ceiling, "
                  f"{_pct(ceiling['test'])} {_interval(ceiling['test_interval'])}, is the "
                  "best expected accuracy on nominal approaches to the "
                  f"{ceiling['reached_poses']} test poses of {ceiling['poses']} that a walk "
                  "reached (always 'traversable' scores "
                  f"{_pct(ceiling['always_traversable'])} there). Where the robot arrives "
                  f"nominally ({_pct(arrival['nominal_share'], 0)} of test samples) its "
                  f"labels disagree across walks (pose-matched d) {_pct(arrival['nominal_d'])} "
                  f"of the time, against {_pct(arrival['rest_d'])} for the rest. Closed loop, "
                  f"episodes reaching their goal ({nav['episodes_per_source']} per source, on "
                  f"the {nav['terrains']} {nav['terrain_set']} terrains that hold episodes): "
                  f"{rates}."]
    return "\n".join(lines)


def stage_times(reports: Reports) -> str:
    """Each stage's wall time in the measured `dvc repro` (``reports/stage_times.json``,
    written by ``quadtrav stage-times --json``)."""
    from quadtrav.stage_times import from_json, table

    saved = reports.json("stage_times.json")
    rows = from_json(saved)
    note = f" ({saved['note']})" if saved.get("note") else ""
    return (f"Measured at {saved['commit'][:7]}{note}, from the stages' MLflow runs "
            f"(`quadtrav stage-times`):\n\n{table(rows)}")


def stage_times_compared(reports: Reports) -> str:
    """Each stage's wall time before and after (``reports/stage_times_before.json`` and
    ``reports/stage_times_after.json``, each a ``quadtrav stage-times --json`` record), side
    by side, the ablation's former one-stage-per-cell rows as one; with each record's note
    and, where both walked the rollouts, how much slower or faster the second machine was at
    that stage, whose work is the same in both."""
    from quadtrav.stage_times import from_json, span_s

    def by_stage(saved: dict[str, Any]) -> tuple[dict[str, float], float]:
        rows = from_json(saved)
        seconds: dict[str, float] = {}
        for row in rows:
            name = row.stage.partition("@")[0] if row.stage.startswith("ablation@") \
                else row.stage
            seconds[name] = seconds.get(name, 0.0) + row.busy_ms / 1000
        return seconds, span_s(rows)

    before_record = reports.json("stage_times_before.json")
    after_record = reports.json("stage_times_after.json")
    (before, before_span), (after, after_span) = by_stage(before_record), by_stage(after_record)
    names = list(after) + [name for name in before if name not in after]

    def cell(table: dict[str, float], name: str) -> str:
        return _minutes(table[name]) if name in table else "not run"

    partial = any(name not in after for name in before)
    lines = [f"| stage | before ({before_record['commit'][:7]}) | "
             f"after ({after_record['commit'][:7]}) |", "|---|---|---|"]
    lines += [f"| {name} | {cell(before, name)} | {cell(after, name)} |" for name in names]
    lines.append(f"| the stages summed{' (of the stages run)' if partial else ''} | "
                 f"{_minutes(sum(before.values()))} | {_minutes(sum(after.values()))} |")
    lines.append(f"| first start to last end{' (of the stages run)' if partial else ''} | "
                 f"{_minutes(before_span)} | {_minutes(after_span)} |")
    lines += ["", f"Before: {before_record.get('note') or 'no note'}. After: "
                  f"{after_record.get('note') or 'no note'}."]
    if "rollouts" in before and "rollouts" in after:
        lines[-1] += (f" The rollouts, the same work in both, took "
                      f"{after['rollouts'] / before['rollouts']:.2f}x as long after: the "
                      "machines differ by about that much.")
    return "\n".join(lines)


PAUSED = 1.1
"""A measured run whose first-to-last span exceeds its stages' summed time by more than this
factor was paused between stages (a stopped and resumed ``dvc repro``)."""


def repro_time(reports: Reports) -> str:
    """`dvc repro`'s wall time in one sentence (``reports/stage_times.json``): the first
    start to the last end, or, for a run paused between stages, the stages' own times
    summed (``dvc repro`` runs them one after another), with the span beside it."""
    from quadtrav.stage_times import from_json, span_s

    saved = reports.json("stage_times.json")
    rows = from_json(saved)
    span = span_s(rows)
    busy = sum(r.busy_ms for r in rows) / 1000
    probe = sum(r.busy_ms for r in rows if r.stage == "ceiling") / 1000
    day = datetime.fromtimestamp(min(r.started_ms for r in rows) / 1000, UTC).date()
    note = f", {saved['note']}" if saved.get("note") else ""
    untimed = untimed_stages(reports, rows)
    later = (f" That time has none of the stages {', '.join(untimed)} (no run of theirs "
             "in the measurement)." if untimed else "")
    paused = span > PAUSED * busy
    took = (f"`make repro`'s stages took **{_minutes(busy)}** one after another"
            if paused else f"`make repro` took **{_minutes(span)}**")
    return (f"{took} at {saved['commit'][:7]} ({day}{note}), {_minutes(probe)} of it the "
            "label-ceiling probe" + (f" (first start to last end {_minutes(span)}, with "
                                     "the pause)" if paused else "") + f".{later}")


def profiles(reports: Reports) -> str:
    """The kept profiles (no stage of the default ``dvc repro``): for each, the command
    that reproduces it, where its committed outputs are, and its measured cost, read from
    its own reports (training seconds summed over its runs, or its stages' wall time)."""
    long = reports.json("protocols_long/protocols.json")
    study = reports.json("study/study.json")
    study_s = sum(entry["val"]["wall_s"]["mean"] * len(study["seeds"])
                  for lever in study["levers"].values() for entry in lever["setups"].values())
    study_runs = sum(len(lever["setups"]) for lever in study["levers"].values()) \
        * len(study["seeds"])
    from quadtrav.stage_times import from_json, span_s

    scaling = reports.json("scaling_profile/stage_times.json")
    robots = reports.json("robot_compare/comparison.json")
    runs = sum(len(s["training_wall_s"]) for s in long["setups"].values()) * len(long["seeds"])
    lines = ["| profile | command | committed outputs | measured cost on 2 cores |",
             "|---|---|---|---|",
             f"| the long protocol curves (the first table above) | `dvc repro "
             f"profiles/protocols_long/dvc.yaml` | `reports/protocols_long/` | "
             f"{runs} trainings, {_minutes(long['training_wall_s'])} of training, two at "
             "a time |",
             f"| the classifier study | `dvc repro profiles/study/dvc.yaml` | "
             f"`reports/study/` | {study_runs} trainings, "
             f"{_minutes(study_s)} of training |",
             "| the scaling curve, 12 to 240 maps | `quadtrav params +profile=scaling && "
             "dvc repro scaling`, in a second worktree | `reports/scaling_profile/` | "
             f"{_minutes(span_s(from_json(scaling)))} of stages at "
             f"{scaling['commit'][:7]} |",
             "| the robots on val | `dvc repro --single-item "
             "profiles/robot_compare/dvc.yaml` | `reports/robot_compare/` | "
             f"{robots_cost(robots)} |"]
    return "\n".join(lines)


def robots_cost(comparison: dict) -> str:
    """The robot comparison's wall time, and how many robots that run only resumed (their
    walks kept from an earlier run, so the time is not the profile's cost from scratch)."""
    cost = _minutes(comparison["wall_s"])
    resumed = sum(not r["terrains_walked_this_run"] for r in comparison["robots"])
    if resumed:
        cost += f" for {len(comparison['robots']) - resumed} of {len(comparison['robots'])} robots"
    return cost


def untimed_stages(reports: Reports, rows: list[Any]) -> list[str]:
    """The stages of ``dvc.yaml`` (beside ``reports/``) that the measured run has no time
    for, in pipeline order: a ``foreach`` stage counts as timed when any of its items is."""
    import yaml

    dvc_file = reports.root.parent / "dvc.yaml"
    if not dvc_file.is_file():
        return []
    timed = {row.stage.partition("@")[0] for row in rows}
    stages = yaml.safe_load(dvc_file.read_text()).get("stages", {})
    return [name for name in stages if name not in timed]


# --- docs/ ----------------------------------------------------------------------------

def paper_table(reports: Reports) -> str:
    """The paper's Table 1 beside ours (``reports/comparison.md``, the compare stage)."""
    return reports.section("comparison.md", "The paper's table beside ours")


def protocols(reports: Reports) -> str:
    """The evaluation protocols (``reports/comparison.md``)."""
    return reports.section("comparison.md", "Evaluation protocols: where a 96% can come from")


def protocols_long(reports: Reports) -> str:
    """The long protocol curves, a kept profile (``reports/protocols_long/``: its
    ``protocols.json``, figures and curves): how it was run and what it cost, the protocol
    table, the verdict, every run at its pick, and the curves and leakage figures."""
    from quadtrav.protocols.report import protocols_markdown, seeds_markdown, verdict

    result = reports.json("protocols_long/protocols.json")
    budget = result["budget"]
    hours = result["training_wall_s"] / 3600
    seeds = ", ".join(map(str, result["seeds"]))
    return "\n".join([
        "The long curves' profile (`dvc repro profiles/protocols_long/dvc.yaml`, "
        "conf/protocols/long.yaml, `reports/protocols_long/`): every run checks its own "
        f"validation data every 1/{budget['checks_per_pass']} pass over its own training "
        f"part and stops once that has not improved for {budget['patience_passes']:g} "
        f"passes (at most {budget['max_passes']:g}), seed {seeds}; "
        f"{hours:.1f} hours of training on 2 cores, two runs at a time.", "",
        "![protocols](reports/protocols_long/protocols.png)", "",
        protocols_markdown(result), "", verdict(result), "",
        "![accuracy against passes](reports/protocols_long/curves.png)", "",
        "Every run, at the check its protocol picked:", "", seeds_markdown(result), "",
        "![nearest training patch](reports/protocols_long/leakage.png)"])


def ceiling(reports: Reports) -> str:
    """The label ceiling of nominal approaches to reachable poses
    (``reports/comparison.md``)."""
    from quadtrav.ceiling.report import HEADING

    return reports.section("comparison.md", HEADING)


def arrival(reports: Reports) -> str:
    """Label noise by arrival state (``reports/arrival.json``): per state on each set, the
    share of samples, their traversable share and pose-matched d; on test each classifier's
    accuracy, AUC and FPR; per family of test, nominal arrivals against the rest."""
    result = reports.json("arrival.json")
    chosen = result["choice"].get("values", {})
    limits = result["thresholds"]
    lines = [f"Nominal: over the {result['lookback_s']:g} s before the sample the robot "
             f"advanced at least {limits['min_advance_share']:g} of the flat-ground rate, "
             f"its roll within {limits['max_roll_deg']:g} degrees; read off "
             f"`{result['choice']['set']}`'s {chosen.get('flat_samples', 0):,} samples on flat "
             f"patches (the rule gives {chosen.get('min_advance_share')} and "
             f"{chosen.get('max_roll_deg')} there). The rest: warm-up (that second reaches "
             "into the first second after the spawn), slow, tilted, the first that applies.",
             ""]
    for set_name, entry in result["sets"].items():
        names = list(entry["states"]["nominal"].get("classifiers", {}))
        head = ["state", "samples", "share", "traversable", "pose-matched d (coverage)",
                *(f"{n}: acc / AUC / FPR" for n in names)]
        lines += [f"`{set_name}` ({entry['samples']:,} samples):", "",
                  "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for state, row in [*entry["states"].items(), ("all", entry["all"])]:
            cells = [state, f"{row['samples']:,}", _maybe(row["share"]),
                     _maybe(row["traversable_share"]),
                     f"{_maybe(row['pose_matched_d'])} ({_maybe(row['pose_matched_coverage'], 0)})"]
            for name in names:
                c = (row.get("classifiers") or {}).get(name)
                cells.append("–" if not c else f"{_maybe(c['accuracy'])} / "
                             f"{'–' if c['auc'] is None else format(c['auc'], '.3f')} / "
                             f"{_maybe(c['fpr'])}")
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
        if names:
            lines += ["| family | nominal share | d: nominal / rest | traversable: nominal / "
                      "rest | " + " | ".join(f"{n} accuracy: nominal / rest" for n in names)
                      + " |", "|---|---|---|---|" + "---|" * len(names)]
            for family, row in entry["families"].items():
                nominal, rest = row["nominal"], row["rest"]
                lines.append(
                    f"| {family} | {_maybe(nominal['share'], 0)} | "
                    f"{_maybe(nominal['pose_matched_d'])} / {_maybe(rest['pose_matched_d'])} | "
                    f"{_maybe(nominal['traversable_share'])} / "
                    f"{_maybe(rest['traversable_share'])} | " + " | ".join(
                        f"{_acc(nominal, n)} / {_acc(rest, n)}" for n in names) + " |")
            lines.append("")
    return "\n".join(lines).rstrip()


def _maybe(value: float | None, digits: int = 1) -> str:
    return "–" if value is None else _pct(value, digits)


def _acc(row: dict[str, Any], name: str) -> str:
    c = (row.get("classifiers") or {}).get(name)
    return "–" if not c else _maybe(c["accuracy"])


def ablation(reports: Reports) -> str:
    """The ablation grid and what each change is worth (``reports/comparison.md``)."""
    return (reports.section("comparison.md", "The ablation grid") + "\n\n"
            + reports.section("comparison.md", "What each change is worth"))


def navigation(reports: Reports) -> str:
    """Closed-loop results per map source (``reports/navigation.md``)."""
    path = reports.root / "navigation.md"
    if not path.is_file():
        raise QuadtravError(path, "no such report (run `dvc repro navigate`)")
    body = path.read_text().split("\n", 1)[1].strip()  # without its title
    return re.sub(r"^## ", "### ", body, flags=re.MULTILINE)


def training(reports: Reports) -> str:
    """The headline models' training (``reports/train/<model>.json``)."""
    lines = ["| model | training patches | best val accuracy | at epoch | epochs run | "
             "samples/s | wall time |", "|---|---|---|---|---|---|---|"]
    for model in ("baseline", "improved"):
        entry = reports.json(f"train/{model}.json")
        lines.append(f"| {model} | {entry['train_samples']:,} | "
                     f"{_pct(entry['best_val_acc'])} | {entry['best_epoch']} | "
                     f"{entry['epochs_run']} | {entry['train_samples_per_s']:,.0f} | "
                     f"{_minutes(entry['wall_s'])} |")
    return "\n".join(lines)


def map_benchmark(reports: Reports) -> str:
    """The traversability-map benchmark (``reports/benchmarks/traversability_map.json``)."""
    bench = reports.json("benchmarks/traversability_map.json")
    lines = ["| heightmap | poses (32 headings) | dense path | speed-up over the patch path | "
             "largest ΔP | peak RSS |", "|---|---|---|---|---|---|"]
    for entry in bench["maps"].values():
        lines.append(f"| {entry['samples']} at {entry['resolution_m']} m | "
                     f"{entry['poses']:,} | **{entry['dense_s']:.1f} s** | "
                     f"{entry['speedup']:.0f}x | {entry['max_abs_p_difference']:.1e} | "
                     f"{entry['peak_rss_mb']} MB |")
    stage = bench["stage"]
    lines += ["", f"The maps stage's work on one terrain ({len(stage['classifiers'])} "
                  f"classifiers, stride {stage['stride']}): {stage['dense_s']:.1f} s, against "
                  f"{stage['patches_s']:.1f} s by the patch path ({bench['threads']} threads, "
                  f"{bench['classifier']} CNN)."]
    return "\n".join(lines)


def dataset(reports: Reports) -> str:
    """Every labeled set's size and class balance (``reports/dataset.json``)."""
    data = reports.json("dataset.json")
    lines = ["| set | patches | traversable | same-time pair disagreement d | its bound "
             "1 - d/2 |", "|---|---|---|---|---|"]
    for name, entry in data["sets"].items():
        single = entry["repeatability"]["single"]
        lines.append(f"| {name} | {entry['samples']:,} | {_pct(entry['traversable_share'])} | "
                     f"{_pct(single['d'])} | {_pct(single['bound'])} |")
    return "\n".join(lines)


def envelope(reports: Reports) -> str:
    """The robot's capability envelope (``reports/robot/envelope.json``, written by
    ``make envelope``): per panel and size, the trials that passed and fell."""
    env = reports.json("robot/envelope.json")
    seeds = env["config"]["seeds"]
    flat, endurance = env["flat"], env["endurance"]
    roll = max(run["max_roll_deg"] for run in flat["runs"])
    pitch = max(run["max_pitch_deg"] for run in flat["runs"])
    lines = [f"| panel | passed of {seeds} at each size (falls) |", "|---|---|",
             f"| flat ground, {env['config']['duration_s']:g} s | "
             f"{_pct(flat['speed_fraction'])} of command, roll up to {roll:.1f} deg, pitch "
             f"{pitch:.1f} deg, {flat['fell']} fell; {endurance['robot_minutes']:g} "
             f"robot-minutes: {endurance['fell']} fell |"]
    for sweep in env["sweeps"].values():
        cells = ", ".join(f"{row['value']:g}: {row['passed']}"
                          + (f" ({row['fell']})" if row["fell"] else "")
                          for row in sweep["summary"])
        lines.append(f"| {sweep['title'].lower()} ({sweep['unit']}) | {cells} |")
    lines.append(f"| yaw-rate tracking (±{env['config']['yaw_rate_radps']:g} rad/s) | "
                 f"{_pct(env['yaw']['yaw_rate_fraction'])} |")
    lines += ["", f"The model's mass: {env['config']['robot_mass_kg']:g} kg."]
    return "\n".join(lines)


def symmetry(reports: Reports) -> str:
    """The left-right symmetry check (``reports/robot/symmetry.json``, written by
    ``benchmarks/robot_symmetry.py``): per sweep and size, the runs passed as walked and
    mirrored and the pairs that ended differently; then those pairs where every seed passed
    both ways, where none did, and at the edge between."""
    report = reports.json("robot/symmetry.json")
    seeds = report["config"]["seeds"]
    lines = [f"| sweep | passed of {seeds} as walked / mirrored at each size "
             "(pairs that ended differently) |", "|---|---|"]
    groups: dict[str, list[dict[str, Any]]] = {"all": [], "none": [], "edge": []}
    for kind, sweep in report["sweeps"].items():
        cells = []
        for row in sweep["rows"]:
            cells.append(f"{row['value']:g}: {row['passed']} / {row['passed_mirrored']}"
                         + (f" ({row['outcomes_differ']})" if row["outcomes_differ"] else ""))
            passed = {row["passed"], row["passed_mirrored"]}
            groups["all" if passed == {row["seeds"]} else
                   "none" if passed == {0} else "edge"].append(row)
        lines.append(f"| {kind} ({sweep['unit']}) | {', '.join(cells)} |")

    def differ(rows: list[dict[str, Any]]) -> str:
        return (f"{sum(r['outcomes_differ'] for r in rows)} of "
                f"{sum(r['seeds'] for r in rows)} pairs ended differently")

    totals, passing = report["totals"], groups["all"]
    spread = max((r["max_distance_difference_m"] for r in passing), default=0.0)
    lines += ["", f"{totals['runs']} pairs: {totals['passed']} runs passed as walked, "
                  f"{totals['passed_mirrored']} mirrored. Where every seed passed both ways "
                  f"({len(passing)} sizes), {differ(passing)}, the distances within "
                  f"{spread:.2f} m; where none passed ({len(groups['none'])} sizes), "
                  f"{differ(groups['none'])} (one fell where the other stopped); at the edge "
                  f"between ({len(groups['edge'])} sizes), {differ(groups['edge'])}."]
    return "\n".join(lines)


def study(reports: Reports) -> str:
    """The classifier study (``reports/study/study.json``): per lever and architecture, the best
    validation accuracy over seeds, its gain over the reference and the verdict, then the
    test figures of the same checkpoints."""
    report = reports.json("study/study.json")
    reference = report["reference"]
    setups = list(report["setups"])
    head = " | ".join(f"{setup}: val (gain, verdict)" for setup in setups)
    lines = [f"| lever | what it changes | {head} |", "|---|---|" + "---|" * len(setups)]
    for name, entry in report["levers"].items():
        cells = []
        for setup in setups:
            result = entry["setups"][setup]
            val = result["val"]["best_val_acc"]
            text = f"{_pct(val['mean'])} ± {100 * val['std']:.1f}"
            if name != reference:
                gain = result["gain_val"]
                text += (f" ({100 * gain['gain']:+.1f} ± {100 * gain['spread']:.1f}, "
                         f"{gain['verdict']})")
            cells.append(text)
        label = f"**{name}**" if name in report["adopt"] else name
        lines.append(f"| {label} | {entry['about']} | {' | '.join(cells)} |")
    head = " | ".join(f"{setup}: accuracy, AUC, FPR" for setup in setups)
    lines += ["", f"On `{report['test_set']}`, the same checkpoints (mean over "
                  f"{len(report['seeds'])} seeds, threshold {report['threshold']:g}):", "",
              f"| lever | {head} |", "|---|" + "---|" * len(setups)]
    for name, entry in report["levers"].items():
        cells = []
        for setup in setups:
            test = entry["setups"][setup]["test"]
            cells.append(f"{_pct(test['accuracy']['mean'])}, {test['auc']['mean']:.3f}, "
                         f"{_pct(test['fpr']['mean'])}")
        lines.append(f"| {name} | {' | '.join(cells)} |")
    adopt = report["adopt"]
    lines += ["", "Levers that win on val (for one architecture, losing for none): "
                  + (", ".join(f"**{name}**" for name in adopt) if adopt else "none") + "."]
    return "\n".join(lines)


def scaling(reports: Reports) -> str:
    """The training-map scaling curve of the default run (``reports/scaling.json``): the
    table, then the deep network's lead at each size."""
    return scaling_curve(reports.json("scaling.json"))


def scaling_profile(reports: Reports) -> str:
    """The scaling profile's run, kept beside the default's (``reports/scaling_profile/``:
    its ``scaling.json`` and the ``quadtrav stage-times`` record of the run): which run made
    it and what its stages took, the table, and the deep network's lead at each size."""
    from quadtrav.stage_times import from_json, span_s

    saved = reports.json("scaling_profile/stage_times.json")
    note = f" ({saved['note']})" if saved.get("note") else ""
    return (f"Run at {saved['commit'][:7]}{note}; its stages took "
            f"{_minutes(span_s(from_json(saved)))} (`quadtrav stage-times`).\n\n"
            f"{scaling_curve(reports.json('scaling_profile/scaling.json'))}")


def scaling_curve(report: dict[str, Any]) -> str:
    """A ``scaling.json`` as the docs show it: the table, then the deep network's lead at
    each size."""
    return f"{scaling_table(report)}\n\n{architecture_gap(report)}"


def scaling_table(report: dict[str, Any]) -> str:
    """Per setup and number of maps: the cell's test accuracy (mean ± sd over seeds), AUC,
    FPR and best val accuracy."""
    lines = ["| setup | maps | cell | test accuracy | test AUC | test FPR | best val |",
             "|---|---|---|---|---|---|---|"]
    for name, entry in report["series"].items():
        for point in entry["points"]:
            lines.append(f"| {name} | {point['maps']} | `{point['cell']}` | "
                         f"{_pct(point['accuracy']['mean'])} ± "
                         f"{100 * point['accuracy']['std']:.1f} | "
                         f"{point['auc']['mean']:.3f} | {_pct(point['fpr']['mean'])} | "
                         f"{_pct(point['best_val_acc']['mean'])} |")
    return "\n".join(lines)


def architecture_gap(report: dict[str, Any]) -> str:
    """The improved series less the baseline's at each number of maps both have: test
    accuracy and AUC, each with its standard error over the seeds (the two cells' sds over
    their seeds, combined), and whether the lead passes two of them."""
    series = report["series"]
    if not {"baseline", "improved"} <= set(series):
        return ""
    by_maps = {name: {p["maps"]: p for p in series[name]["points"]}
               for name in ("baseline", "improved")}
    lines = ["| maps | improved − baseline: test accuracy | test AUC | beyond 2 SE |",
             "|---|---|---|---|"]
    for maps in sorted(set(by_maps["baseline"]) & set(by_maps["improved"])):
        deep, shallow = by_maps["improved"][maps], by_maps["baseline"][maps]
        cells = []
        beyond = []
        for key, scale, digits in (("accuracy", 100, 1), ("auc", 1, 3)):
            lead = deep[key]["mean"] - shallow[key]["mean"]
            se = math.sqrt(deep[key]["std"] ** 2 / deep["seeds"]
                           + shallow[key]["std"] ** 2 / shallow["seeds"])
            cells.append(f"{scale * lead:+.{digits}f} ± {scale * se:.{digits}f}")
            beyond.append(abs(lead) > 2 * se)
        verdict = ", ".join(k for k, b in zip(("accuracy", "AUC"), beyond, strict=True) if b)
        lines.append(f"| {maps} | {cells[0]} | {cells[1]} | {verdict or 'neither'} |")
    return "\n".join(lines)


def robot_compare(reports: Reports) -> str:
    """The robots compared on val (the kept profile ``profiles/robot_compare/``): the
    comparison's tables and figure, and the choice."""
    from quadtrav.robot_compare.report import comparison_tables

    report = reports.json("robot_compare/comparison.json")
    return (comparison_tables(report).rstrip("\n") + "\n\n"
            "![falls and d per family](../reports/robot_compare/comparison.png)")


BLOCKS: dict[str, Callable[[Reports], str]] = {
    "glance": glance, "stage-times": stage_times, "repro-time": repro_time,
    "stage-times-compared": stage_times_compared, "profiles": profiles,
    "paper-table": paper_table, "protocols": protocols, "protocols-long": protocols_long,
    "ceiling": ceiling,
    "arrival": arrival,
    "ablation": ablation, "navigation": navigation, "training": training,
    "map-benchmark": map_benchmark, "dataset": dataset, "envelope": envelope,
    "symmetry": symmetry, "study": study, "scaling": scaling,
    "scaling-profile": scaling_profile, "robot-compare": robot_compare,
}


def pages(root: Path) -> list[Path]:
    """README.md and the Markdown pages under docs/."""
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def render(root: Path = Path(".")) -> dict[Path, str]:
    """Every page as the renderer makes it of ``root/reports``: page -> text."""
    from quadtrav.docs.blocks import render_page

    reports = Reports(root / REPORTS_DIR)
    made: dict[Path, str] = {}
    for page in pages(root):
        def block(name: str, page: Path = page) -> str:
            if name not in BLOCKS:
                raise QuadtravError(page, f"unknown block 'reports:{name}' (known: "
                                          f"{', '.join(BLOCKS)})")
            body = BLOCKS[name](reports)
            up = "../" * len(page.parent.relative_to(root).parts)  # links from the page
            return body.replace("](reports/", f"]({up}reports/")

        made[page] = render_page(page.read_text(), block, page)
    return made
