"""The CI regression check: run the pipeline on the CI profile, compare with references.

    python -m quadtrav.regression run [--workdir build/regression] [--update]
    python -m quadtrav.regression check [--workdir build/regression] [--update]
    python -m quadtrav.regression spread [--seeds 0 1 2 3] [--workdir build/spread]

``run`` mirrors this checkout into the work directory (keeping its own data/, DVC cache,
dvc.lock and MLflow store, so an unchanged checkout reruns nothing), composes conf/ with
``+profile=<profile>`` (the policy names it) into its params.yaml, runs ``dvc repro``
there and then ``check``. ``check`` compares the work directory's metrics with the
committed references under the policy's tolerances, prints the table, writes it to
``<workdir>/regression.md`` and ``regression.json``, and exits 1 when a check fails.
``--update`` rewrites the references from the measured metrics instead (on purpose,
after a deliberate change; commit the file with a message that says why).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from quadtrav.config import PARAMS_FILE
from quadtrav.errors import QuadtravError, run_main
from quadtrav.paths import project_root
from quadtrav.regression import spread
from quadtrav.regression import workdir as work
from quadtrav.regression.checks import TABLE_FILE, evaluate, write_outputs
from quadtrav.regression.policy import POLICY_FILE, Policy, load_policy
from quadtrav.regression.reference import (
    REFERENCE_FILE,
    References,
    load_references,
    now,
    write_references,
)
from quadtrav.regression.spread import SPREAD_DIR

EXIT_FAILED = 1
PROG = "python -m quadtrav.regression"


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                  formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = top.add_subparsers(dest="command", required=True)
    for name, help_text in (("run", "sync the work directory, dvc repro there, then check"),
                            ("check", "compare the work directory's metrics with the "
                                      "references")):
        sub = commands.add_parser(name, help=help_text, description=help_text)
        sub.add_argument("--workdir", type=Path, default=None,
                         help=f"work directory (default: <checkout>/{work.WORK_DIR})")
        sub.add_argument("--policy", type=Path, default=None,
                         help=f"checks and tolerances (default: <checkout>/{POLICY_FILE})")
        sub.add_argument("--reference", type=Path, default=None,
                         help=f"reference metrics (default: <checkout>/{REFERENCE_FILE})")
        sub.add_argument("--update", action="store_true",
                         help="rewrite the reference metrics from the measured ones, on purpose")
    spread_help = "the profile with several seeds: how far each checked metric moves by chance"
    sub = commands.add_parser("spread", help=spread_help, description=spread_help)
    sub.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3],
                     help="the seeds each --vary key takes in turn (0: the profile as is)")
    sub.add_argument("--vary", nargs="+", default=list(spread.VARIED), metavar="KEY",
                     help="the seed keys set to each seed (default: train.seed, what a new "
                          "machine acts like; add rollouts.seed for a new draw of the data)")
    sub.add_argument("--workdir", type=Path, default=None,
                     help=f"one work directory per seed under it (default: <checkout>/"
                          f"{SPREAD_DIR})")
    sub.add_argument("--policy", type=Path, default=None,
                     help=f"the checks whose metrics are read (default: <checkout>/"
                          f"{POLICY_FILE})")
    return top


def main(argv: list[str] | None = None) -> None:
    args = parser().parse_args(argv)
    root = project_root()
    workdir = args.workdir or root / work.WORK_DIR
    policy_file = args.policy or root / POLICY_FILE
    outcome: list[bool] = []

    if args.command == "spread":
        run_main(lambda: spread.run(root, args.workdir or root / SPREAD_DIR,
                                    load_policy(policy_file), args.seeds, args.vary))
        return
    reference_file = args.reference or root / REFERENCE_FILE

    def go() -> None:
        policy = load_policy(policy_file)
        if args.command == "run":
            run(root, workdir, policy)
        outcome.append(check(root, workdir, policy, reference_file, args.update))

    run_main(go)
    if not outcome[0]:
        raise SystemExit(EXIT_FAILED)


def run(root: Path, workdir: Path, policy: Policy) -> None:
    """Mirror the checkout into ``workdir`` and run the pipeline there on the profile."""
    from quadtrav.tracking import git_commit

    started = time.perf_counter()
    workdir.mkdir(parents=True, exist_ok=True)
    stats = work.sync(root, workdir)
    say(f"synced {workdir}: {stats.copied} files copied, {stats.unchanged} unchanged, "
        f"{stats.removed} removed (data/, DVC cache, dvc.lock and mlflow.db kept)")
    work.write_profile_params(workdir, policy.profile)
    say(f"wrote {workdir / PARAMS_FILE} from conf/ +profile={policy.profile}")
    work.make_repo(workdir, f"regression run of {git_commit(root)}")
    say(f"dvc repro in {workdir} (MLflow store {workdir / work.STORE_FILE})")
    seconds = work.repro(workdir)
    say(f"dvc repro done in {seconds:.0f} s; {time.perf_counter() - started:.0f} s in all")


def check(root: Path, workdir: Path, policy: Policy, reference_file: Path,
          update: bool) -> bool:
    """Compare, print and write the table; with ``update``, rewrite the references first.
    True when every check passes."""
    expected = work.profile_params(root, policy.profile)
    params = workdir / PARAMS_FILE
    if not params.is_file():
        raise QuadtravError(params, f"missing: no pipeline ran here (run `{PROG} run` first)")
    if params.read_text() != expected:
        raise QuadtravError(params, f"not this checkout's conf/ +profile={policy.profile} "
                                    f"(run `{PROG} run` to rerun what changed)")
    if update:
        update_references(root, workdir, policy, reference_file)
    references = load_references(reference_file, policy.profile)
    results = evaluate(policy, references, workdir)
    text = write_outputs(workdir, results, references, policy.profile)
    print(text, end="", flush=True)
    failed = [r for r in results if not r.passed]
    for result in failed:
        print(f"regression: FAIL {result.name}: {result.message}", file=sys.stderr)
    say(f"{len(results) - len(failed)} of {len(results)} checks passed; table in "
        f"{workdir / TABLE_FILE}")
    return not failed


def update_references(root: Path, workdir: Path, policy: Policy, reference_file: Path) -> None:
    """Rewrite the reference of every ``no_drop`` check from the measured value, printing
    old -> new. The policy is left alone."""
    from quadtrav.tracking import git_commit

    try:
        old = load_references(reference_file, policy.profile).metrics
    except QuadtravError:  # none yet, or another profile's: all of it is replaced
        old = {}
    placeholder = References(policy.profile, "", "", {})
    measured: dict[str, float] = {}
    for result in evaluate(policy, placeholder, workdir):
        if result.kind == "no_drop":
            measured[result.name] = result.measured
    for name, value in measured.items():
        before = f"{old[name]:.6g}" if name in old else "(none)"
        say(f"reference {name}: {before} -> {value:.6g}")
    refs = References(policy.profile, git_commit(root), now(), measured)
    write_references(reference_file, refs)
    say(f"wrote {reference_file} (commit it with a message that says why)")


def say(message: str) -> None:
    print(f"regression: {message}", flush=True)

