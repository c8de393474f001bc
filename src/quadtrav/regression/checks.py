"""Each check of the policy against a work directory's metrics: a table and a verdict."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from quadtrav.atomic import write_json, write_text
from quadtrav.regression.metrics import MetricsReader
from quadtrav.regression.policy import Policy
from quadtrav.regression.reference import References

TABLE_FILE = "regression.md"
RESULT_FILE = "regression.json"
COLUMNS = ("check", "metric", "reference", "measured", "change", "tolerance", "result")


@dataclass
class Result:
    name: str
    kind: str
    description: str
    measured: float
    reference: float | None
    """``no_drop``: the committed reference; ``above``: the other measured metric."""
    reference_label: str
    limit: float
    """``no_drop``: the allowed drop; ``above``: the margin to exceed."""
    passed: bool
    message: str
    """What fell and by how much (for a failure), else what held."""

    @property
    def change(self) -> float | None:
        return None if self.reference is None else self.measured - self.reference


def evaluate(policy: Policy, references: References, workdir: Path) -> list[Result]:
    reader = MetricsReader(workdir)
    results = []
    for name, check in policy.checks.items():
        measured = reader.value(check.metric)
        if check.kind == "no_drop":
            assert check.tolerance is not None
            reference = references.metrics.get(name)
            if reference is None:
                results.append(Result(name, check.kind, check.description, measured, None,
                                      "none", check.tolerance, False,
                                      "no reference value for this check (measure one on "
                                      "purpose: make regression-update)"))
                continue
            drop = reference - measured
            passed = drop <= check.tolerance + 1e-12
            verb = "fell" if drop > 0 else "rose"
            message = (f"{check.description} {verb} {points(abs(drop))} points "
                       f"({percent(reference)} -> {percent(measured)}; "
                       f"a drop of at most {points(check.tolerance)} is allowed)")
            results.append(Result(name, check.kind, check.description, measured, reference,
                                  "reference", check.tolerance, passed, message))
        else:
            assert check.than is not None
            other = reader.value(check.than)
            lead = measured - other
            passed = lead > check.margin
            message = (f"{check.description}: {percent(measured)} against "
                       f"{check.than.label} {percent(other)}, a lead of {points(lead, True)} "
                       f"points (more than {points(check.margin, True)} needed)")
            results.append(Result(name, check.kind, check.description, measured, other,
                                  check.than.label, check.margin, passed, message))
    return results


def percent(value: float) -> str:
    return f"{100 * value:.2f}%"


def points(value: float, signed: bool = False) -> str:
    return f"{100 * value:+.2f}" if signed else f"{100 * value:.2f}"


def row(result: Result) -> tuple[str, ...]:
    if result.kind == "no_drop":
        reference = "—" if result.reference is None else percent(result.reference)
        tolerance = f"-{points(result.limit)} pt"
    else:
        reference = f"{percent(result.reference or 0.0)} ({result.reference_label})"
        tolerance = f"> {points(result.limit, True)} pt"
    change = "—" if result.change is None else f"{points(result.change, True)} pt"
    return (f"`{result.name}`", result.description, reference, percent(result.measured),
            change, tolerance, "PASS" if result.passed else "**FAIL**")


def table(results: list[Result]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(row(r)) + " |" for r in results]
    return "\n".join(lines) + "\n"


def report(results: list[Result], references: References, profile: str) -> str:
    failed = [r for r in results if not r.passed]
    verdict = (f"**{len(failed)} of {len(results)} checks FAILED**" if failed
               else f"all {len(results)} checks passed")
    return (f"# CI regression check: {verdict}\n\n"
            f"Profile `{profile}`; references measured at commit `{references.commit}` on "
            f"{references.measured_at}. `no_drop`: the measured value may fall at most the "
            f"tolerance below the reference; `above`: it must exceed the other measured "
            f"value by more than the margin. Change and tolerance in percentage points.\n\n"
            + table(results))


def write_outputs(workdir: Path, results: list[Result], references: References,
                  profile: str) -> str:
    """Write ``regression.md`` and ``regression.json`` into the work directory; return the
    Markdown text."""
    text = report(results, references, profile)
    write_text(workdir / TABLE_FILE, text)
    write_json(workdir / RESULT_FILE, {
        "profile": profile, "passed": all(r.passed for r in results),
        "reference_commit": references.commit, "reference_measured_at": references.measured_at,
        "checks": [{**asdict(r), "change": r.change} for r in results],
    })
    return text
