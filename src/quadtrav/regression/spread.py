"""How far the regression profile's metrics move when nothing but chance changes.

    python -m quadtrav.regression spread [--seeds 0 1 2 3] [--vary train.seed ...]
                                         [--workdir build/spread]

A second machine reproduces the terrains byte for byte but not the rollouts: chaotic
contacts amplify last-bit differences of the CPU and BLAS (0.2% of the samples differed on
one), and training on data that differs at all, or on another BLAS, follows another path of
weights, as another training seed does. So ``--vary train.seed`` (the default) acts like a new
machine; ``--vary train.seed rollouts.seed`` draws new robot starts as well, a new draw of
the data, which moves the metrics more than any machine does. The spread over a few seeds
sizes the tolerances of ``.ci/regression.yaml``.

For each seed it mirrors the checkout into ``<workdir>/seed<k>`` (kept between runs, like the
regression work directory), composes ``+profile=<profile>`` with :func:`seed_overrides`, runs
``dvc repro`` there and reads every checked metric (for an ``above`` check, the lead over the
other metric). The table of values per seed, mean, standard deviation, minimum and maximum
goes to ``<workdir>/spread.md`` and ``spread.json``. Seed 0 is the profile as CI runs it.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from quadtrav.atomic import write_json, write_text
from quadtrav.regression import workdir as work
from quadtrav.regression.metrics import MetricsReader
from quadtrav.regression.policy import Policy

SPREAD_DIR = Path("build/spread")
VARIED = ("train.seed",)
"""The seed a new machine acts like: training's initial weights and batches. Terrains and
navigation episodes are never varied: another machine draws those identically."""


def seed_overrides(seed: int, varied: Sequence[str] = VARIED) -> list[str]:
    """Overrides of the profile for one seed; seed 0 is the profile unchanged."""
    return [] if seed == 0 else [f"{key}={seed}" for key in varied]


def measured(policy: Policy, workdir: Path) -> dict[str, float]:
    """Every check's number in one work directory: the metric, or for ``above`` the lead."""
    reader = MetricsReader(workdir)
    values = {}
    for name, check in policy.checks.items():
        value = reader.value(check.metric)
        if check.kind == "above":
            assert check.than is not None
            value -= reader.value(check.than)
        values[name] = value
    return values


def run_seed(root: Path, workdir: Path, policy: Policy, seed: int,
             varied: Sequence[str] = VARIED) -> dict[str, float]:
    """The pipeline on the profile with one seed's overrides, in ``workdir``; its numbers."""
    from quadtrav.tracking import git_commit

    workdir.mkdir(parents=True, exist_ok=True)
    work.sync(root, workdir)
    work.write_profile_params(workdir, policy.profile, seed_overrides(seed, varied))
    work.make_repo(workdir, f"spread run of {git_commit(root)}, seed {seed}")
    seconds = work.repro(workdir)
    print(f"spread: seed {seed} done in {seconds:.0f} s", flush=True)
    return measured(policy, workdir)


def summarise(policy: Policy, per_seed: dict[int, dict[str, float]],
              varied: Sequence[str] = VARIED) -> dict[str, Any]:
    rows = {}
    for name, check in policy.checks.items():
        values = [per_seed[seed][name] for seed in sorted(per_seed)]
        rows[name] = {
            "kind": check.kind, "description": check.description,
            "per_seed": {str(seed): round(per_seed[seed][name], 6) for seed in sorted(per_seed)},
            "mean": round(statistics.fmean(values), 6),
            "sd": round(statistics.stdev(values), 6) if len(values) > 1 else 0.0,
            "min": round(min(values), 6), "max": round(max(values), 6),
        }
    return {"profile": policy.profile, "varied": list(varied), "seeds": sorted(per_seed),
            "checks": rows}


def markdown(summary: dict[str, Any]) -> str:
    seeds = summary["seeds"]
    head = ["check", *[f"seed {s}" for s in seeds], "mean", "sd", "range"]
    lines = [f"# Spread of the `{summary['profile']}` profile over seeds "
             f"({', '.join(summary['varied'])})", "",
             "Percent; for an `above` check, the lead in points over the other metric.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, row in summary["checks"].items():
        cells = [f"{100 * row['per_seed'][str(s)]:.2f}" for s in seeds]
        lines.append(f"| `{name}` | " + " | ".join(cells) + f" | {100 * row['mean']:.2f} | "
                     f"{100 * row['sd']:.2f} | {100 * (row['max'] - row['min']):.2f} |")
    return "\n".join(lines) + "\n"


def run(root: Path, base: Path, policy: Policy, seeds: list[int],
        varied: Sequence[str] = VARIED) -> dict[str, Any]:
    started = time.perf_counter()
    per_seed = {}
    for seed in seeds:
        overrides = seed_overrides(seed, varied)
        print(f"spread: seed {seed} ({', '.join(overrides) or 'the profile as is'}) "
              f"in {base / f'seed{seed}'}", flush=True)
        per_seed[seed] = run_seed(root, base / f"seed{seed}", policy, seed, varied)
    summary = summarise(policy, per_seed, varied)
    text = markdown(summary)
    write_text(base / "spread.md", text)
    write_json(base / "spread.json", summary)
    print(text, end="")
    print(f"spread: {len(seeds)} seeds in {time.perf_counter() - started:.0f} s; "
          f"{base / 'spread.md'}", flush=True)
    return summary
