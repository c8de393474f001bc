"""The protocol comparison as tables (``reports/comparison.md``), figures and a summary."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

LABELS = {
    "terrains": "held-out terrains (ours)",
    "trajectories": "held-out trajectories (IDSIA's code)",
    "patches": "random patch split",
    "patches_test_as_val": "patch split, test as validation (IDSIA's code)",
}
MEANING = {
    "terrains": "what a user should expect on terrain the model has never seen",
    "trajectories": "new walks on maps it trained on: the maps' layout is known, and other "
                    "walks crossed the same patches",
    "patches": "near-copies of training patches are scored: it measures memory of the maps",
    "patches_test_as_val": "as the patch split, and the test set also picks the check",
}
SPLIT_LABELS = {"terrains": "held-out terrains", "trajectories": "held-out trajectories",
                "patches": "random patch split (and test as validation)"}


def _pct(value: float | None, digits: int = 1) -> str:
    return "n/a" if value is None else f"{100 * value:.{digits}f}%"


def _radius(key: str) -> str:
    return f"{100 * float(key):g} cm"


def protocols_markdown(result: dict[str, Any]) -> str:
    """The table: per setup and protocol, mean test accuracy over seeds with its interval,
    seed sd, the passes and training accuracy at the check picked, AUC, FPR, the
    memorizers' accuracy, the leakage at every radius, the paper's figure."""
    radii = _radii(result)
    several = len(result["seeds"]) > 1
    lines = ["| setup | protocol | accuracy" + (" (mean of seeds)" if several else "")
             + " [95% interval] | seed sd | passes at "
             "the pick | train accuracy there | AUC | FPR | memorizer by pose (answers) | "
             "memorizer by content | leakage within " + " / ".join(map(_radius, radii))
             + " | paper |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    paper = result.get("paper", {})
    for setup, entry in result["setups"].items():
        for protocol, row in entry["protocols"].items():
            low, high = row["accuracy_interval"]
            auc = row["mean"]["auc"]
            pose, content = row["memorizer"]["pose"], row["memorizer"]["content"]
            lines.append(
                f"| {setup} ({entry['train_set']}) | {LABELS.get(protocol, protocol)} | "
                f"**{_pct(row['mean']['accuracy'])}** [{_pct(low)}, {_pct(high)}] | "
                + (f"{100 * (row['std']['accuracy'] or 0):.1f} pt" if several else "n/a")
                + f" | {row['mean']['passes']:.1f} | "
                f"{_pct(row['mean']['train_acc'])} | "
                f"{'n/a' if auc is None else f'{auc:.3f}'} | {_pct(row['mean']['fpr'])} | "
                f"{_pct(pose['accuracy'])} ({_pct(pose['coverage'], 0)}) | "
                f"{_pct(content.get('accuracy'))} | "
                + " / ".join(_pct(row["leakage"]["radii_m"][r]) for r in radii)
                + f" | {_pct(paper.get(setup))} |")
    return "\n".join(lines)


def _radii(result: dict[str, Any]) -> list[str]:
    for entry in result["setups"].values():
        for row in entry["protocols"].values():
            return sorted(row["leakage"]["radii_m"], key=float)
    return []


def seeds_markdown(result: dict[str, Any]) -> str:
    """Every run: its seed's test accuracy at the check its protocol picked, that check in
    passes, training and validation accuracy there, and the checks it ran."""
    lines = ["| setup | protocol | seed | test accuracy | pick (passes) | train accuracy | "
             "val accuracy | checks run | minutes |", "|---|---|---|---|---|---|---|---|---|"]
    for setup, entry in result["setups"].items():
        for protocol, row in entry["protocols"].items():
            for seed, run in row["per_seed"].items():
                lines.append(
                    f"| {setup} | {LABELS.get(protocol, protocol)} | {seed} | "
                    f"{_pct(run['accuracy'])} | {run['check']} ({run['passes']:.2f}) | "
                    f"{_pct(run['train_acc'])} | {_pct(run['val_acc'])} | "
                    f"{run['checks_run']}{'' if run['stopped_early'] else ' (cap)'} | "
                    f"{run['wall_s'] / 60:.1f}"
                    + (f" ({run['trained_by']})" if run.get("trained_by", "protocols")
                       != "protocols" else "") + " |")
    return "\n".join(lines)


def protocols_meaning() -> str:
    """What each protocol's figure means for a user, one line each."""
    return "\n".join(f"- **{LABELS[p]}**: {text}." for p, text in MEANING.items())


def protocols_summary(result: dict[str, Any]) -> str:
    """One console line per setup and protocol."""
    lines = []
    for setup, entry in result["setups"].items():
        for protocol, row in entry["protocols"].items():
            low, high = row["accuracy_interval"]
            lines.append(f"protocols: {setup:9s} {protocol:20s} accuracy "
                         f"{_pct(row['mean']['accuracy'])} [{_pct(low)}, {_pct(high)}] at "
                         f"{row['mean']['passes']:.1f} passes; memorizer "
                         f"{_pct(row['memorizer']['pose']['accuracy'])}; leakage "
                         f"{_pct(row['leakage']['at_reference'])}")
    return "\n".join(lines)


def protocols_figure(result: dict[str, Any]) -> Figure:
    """Test accuracy per protocol and setup: each seed a dot, the mean a bar with its
    interval, the pose memorizer a cross, the paper's figure a dashed line per setup."""
    import matplotlib.pyplot as plt

    setups = list(result["setups"])
    protocols = [p for p in LABELS if any(p in result["setups"][s]["protocols"]
                                          for s in setups)]
    fig, ax = plt.subplots(figsize=(10, 5), constrained_layout=True)
    width = 0.8 / max(len(setups), 1)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, setup in enumerate(setups):
        entry = result["setups"][setup]
        x = np.arange(len(protocols)) + (k - (len(setups) - 1) / 2) * width
        for xi, protocol in zip(x, protocols, strict=True):
            row = entry["protocols"].get(protocol)
            if row is None:
                continue
            mean = row["mean"]["accuracy"]
            low, high = row["accuracy_interval"]
            first = protocol == protocols[0]
            ax.bar(xi, 100 * mean, width * 0.9, color=colours[k % len(colours)], alpha=0.6,
                   label=f"{setup} ({entry['train_set']})" if first else None)
            ax.errorbar(xi, 100 * mean, yerr=[[100 * (mean - low)], [100 * (high - mean)]],
                        color="k", capsize=3)
            seeds = [100 * s["accuracy"] for s in row["per_seed"].values()]
            ax.plot(np.full(len(seeds), xi), seeds, "k.", ms=4)
            memorized = row["memorizer"]["pose"]["accuracy"]
            if memorized is not None:
                ax.plot(xi, 100 * memorized, "kx", ms=8, mew=2,
                        label="memorizer (nearest training pose)" if first and k == 0
                        else None)
        if setup in result.get("paper", {}):
            ax.axhline(100 * result["paper"][setup], color=colours[k % len(colours)], ls="--",
                       lw=1, label=f"paper, {setup}: {100 * result['paper'][setup]:.0f}%")
    ax.set_xticks(np.arange(len(protocols)),
                  [LABELS[p].replace(" (", "\n(") for p in protocols], fontsize=8)
    ax.set_ylabel("test accuracy (%)")
    ax.set_ylim(50, 100)
    ax.set_title("The two setups under four protocols, each trained to its own plateau "
                 "(bars: mean of seeds, 95% interval over test terrains; dots: seeds)",
                 fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    return fig


def curves_figure(result: dict[str, Any], runs: dict[tuple[str, str, int], dict[str, Any]]
                  ) -> Figure:
    """Accuracy against passes, one panel per setup (rows) and split (columns): train
    (evaluation mode, on the training subsample), validation and test of every seed, each
    protocol's pick marked (a circle: by validation; a star: by test)."""
    import matplotlib.pyplot as plt

    setups = list(result["setups"])
    splits = [s for s in SPLIT_LABELS if any(split == s for _, split, _ in runs)]
    fig, axes = plt.subplots(len(setups), len(splits), figsize=(4.2 * len(splits),
                                                                 3.4 * len(setups)),
                             squeeze=False, sharey=True, constrained_layout=True)
    colours = {"train_acc": "tab:green", "val_acc": "tab:blue", "test_acc": "tab:red"}
    names = {"train_acc": "train (eval mode)", "val_acc": "validation", "test_acc": "test"}
    for r, setup in enumerate(setups):
        for c, split in enumerate(splits):
            ax = axes[r][c]
            for (s, sp, seed), run in sorted(runs.items()):
                if (s, sp) != (setup, split):
                    continue
                passes = [row["passes"] for row in run["rows"]]
                for key, colour in colours.items():
                    # a headline row (train stage's run) has test and train at its pick only
                    values = [np.nan if row[key] is None else 100 * row[key]
                              for row in run["rows"]]
                    sparse = sum(np.isfinite(values)) < 2
                    ax.plot(passes, values, color=colour, lw=1, alpha=0.8,
                            marker="s" if sparse else None, ms=4,
                            label=names[key] if seed == result["seeds"][0] else None)
                for protocol, check in run["picks"].items():
                    row = run["rows"][check - 1]
                    by_test = protocol == "patches_test_as_val"
                    ax.plot(row["passes"], 100 * row["test_acc"], "*" if by_test else "o",
                            color="k", ms=8 if by_test else 5, mfc="none" if by_test else "k")
            if setup in result.get("paper", {}):
                ax.axhline(100 * result["paper"][setup], color="grey", ls="--", lw=1,
                           label=f"paper: {100 * result['paper'][setup]:.0f}%")
            ax.set_title(f"{setup} ({result['setups'][setup]['train_set']})\n"
                         f"{SPLIT_LABELS[split]}", fontsize=9)  # two lines: within the panel
            ax.set_xlabel("passes over the training part")
            if c == 0:
                ax.set_ylabel("accuracy (%)")
            ax.grid(alpha=0.3)
            if r == 0 and c == 0:
                ax.legend(fontsize=7, loc="lower right")
    budget = result["budget"]
    reused = any("trained_by" in run for run in runs.values())
    fig.suptitle(f"Each run checked every 1/{budget['checks_per_pass']} pass until its "
                 f"validation accuracy stopped improving for {budget['patience_passes']:g} "
                 f"passes, at most {budget['max_passes']:g} (dot: the check validation "
                 "picks; star: the best test check)"
                 + ("\nheld-out terrains: the train stage's runs, checked by its rule, test "
                    "and train scored at the pick only" if reused else ""), fontsize=10)
    return fig


def leakage_figure(result: dict[str, Any],
                   distances: dict[tuple[str, str], np.ndarray]) -> Figure:
    """Per setup, the share of test patches whose nearest training patch of the same map
    (pose distance, heading scaled in) lies within a distance, one line per split; the
    leakage radii marked."""
    import matplotlib.pyplot as plt

    setups = list(result["setups"])
    fig, axes = plt.subplots(1, len(setups), figsize=(5.5 * len(setups), 4), squeeze=False,
                             sharey=True, constrained_layout=True)
    grid = np.logspace(-3, 1, 200)
    for ax, setup in zip(axes[0], setups, strict=True):
        for (s, split), distance in distances.items():
            if s != setup:
                continue
            share = np.searchsorted(np.sort(distance), grid, side="right") / max(len(distance), 1)
            ax.plot(100 * grid, 100 * share, label=SPLIT_LABELS.get(split, split))
        for radius in _radii(result):
            ax.axvline(100 * float(radius), color="grey", ls=":", lw=1)
        ax.set_xscale("log")
        ax.set_xlabel("nearest training patch of the same map (cm, 1 degree = 1 cm)")
        ax.set_title(f"{setup} ({result['setups'][setup]['train_set']})", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0][0].set_ylabel("test patches within (%)")
    return fig


def verdict(result: dict[str, Any]) -> str:
    """Which protocol, if any, puts both paper figures inside our intervals; else the one
    closest to them (the smallest summed distance of our means from the paper's)."""
    paper = result.get("paper", {})
    setups = [s for s in result["setups"] if s in paper]
    if not setups:
        return "The paper gives no figure for these setups."
    protocols = [p for p in LABELS if all(p in result["setups"][s]["protocols"]
                                          for s in setups)]

    def inside(protocol: str) -> bool:
        rows = [result["setups"][s]["protocols"][protocol] for s in setups]
        return all(row["accuracy_interval"][0] is not None
                   and row["accuracy_interval"][0] <= paper[s] <= row["accuracy_interval"][1]
                   for s, row in zip(setups, rows, strict=True))

    def distance(protocol: str) -> float:
        return sum(abs(result["setups"][s]["protocols"][protocol]["mean"]["accuracy"]
                       - paper[s]) for s in setups)

    figures = " -> ".join(_pct(paper[s]) for s in setups)
    matching = [p for p in protocols if inside(p)]
    if matching:
        return ("Protocols that put both of the paper's figures (" + figures + ") inside our "
                "95% intervals: " + ", ".join(f"**{LABELS[p]}**" for p in matching) + ".")
    closest = min(protocols, key=distance)
    ours = " -> ".join(_pct(result["setups"][s]["protocols"][closest]["mean"]["accuracy"])
                       for s in setups)
    return (f"No protocol reproduces {figures}: none puts both figures inside our 95% "
            f"intervals. The closest is **{LABELS[closest]}**, at {ours}.")


def reused_sentence(result: dict[str, Any]) -> str:
    """Which rows the stage took from the train stage's runs (``protocols.held_out_runs``:
    headline), and by what rule those were trained; empty when it trained every row."""
    reused = sorted({run["trained_by"] for entry in result["setups"].values()
                     for row in entry["protocols"].values()
                     for run in row["per_seed"].values()
                     if run.get("trained_by", "protocols") != "protocols"})
    if not reused:
        return ""
    return (f"The held-out-terrain rows are the headline models themselves ({', '.join(reused)}"
            ": the same training, not run twice), trained by the train stage's rule (a check "
            "every `train.epoch_samples` samples, patience `train.patience` checks, to their "
            "plateau) and scored on test at their best validation check only. ")


def protocols_section(result: dict[str, Any] | None) -> list[str]:
    """The comparison report's section on evaluation protocols."""
    lines = ["## Evaluation protocols: where a 96% can come from", ""]
    if result is None:
        return lines + ["Not measured yet: run `dvc repro protocols`.", ""]
    budget = result["budget"]
    several = len(result["seeds"]) > 1
    some = next(iter(result["setups"].values()))["protocols"]
    leak = next(iter(some.values()))["leakage"]
    lines += [
        "The paper does not say how its test set was drawn. Its two setups trained and "
        "scored under four protocols by one budget rule (`dvc repro protocols`, "
        "`reports/protocols.json`): each run checks its own validation data every "
        f"1/{budget['checks_per_pass']} pass over its own training part and stops once "
        f"that has not improved for {budget['patience_passes']:g} passes (at most "
        f"{budget['max_passes']:g}), "
        + (f"seeds {', '.join(map(str, result['seeds']))}, each" if several
           else f"one seed ({result['seeds'][0]})")
        + " to its own plateau; each protocol picks its check by its own rule (the "
        "best validation check; test as validation: the best test check). "
        + reused_sentence(result) + "The memorizer "
        "learns nothing: each test patch takes the label of its nearest training patch of "
        "the same map by pose (heading scaled in, 1 degree as 1 cm; where the map has no "
        "training patch, the training majority; the share it answers in brackets), or of "
        "its nearest training patch by height content (L2, a seeded subsample of test). "
        "Leakage: the share of test patches with a training patch of the same map within "
        f"each radius and {leak['yaw_deg']:g} degrees. Intervals: 95%, bootstrap over the "
        "test terrains" + (", mean of the seeds' bounds." if several else "."), "",
        "![protocols](protocols.png)", "", protocols_markdown(result), "",
        verdict(result), "", "![accuracy against passes](protocols/curves.png)", "",
        "Every run, at the check its protocol picked:", "", seeds_markdown(result), "",
        "![nearest training patch](protocols/leakage.png)", "",
        "What each figure means for a user who runs the model on terrain it has never "
        "seen:", "", protocols_meaning(), ""]
    return lines
