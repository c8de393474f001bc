"""Navigation statistics over per-episode records: each source's rates, and paired tests
between sources.

Every source walks the same episodes (terrain, start, goal), so sources are compared
*paired*. Episodes of one terrain share its obstacles, so terrains, not episodes, are the
independent units, and both tests that decide cluster on terrain:

- success: the clustered McNemar test of Durkalski et al. (2003, "Analysis of clustered
  matched-pair data", Statistics in Medicine 22): with b_k and c_k the episodes of terrain k
  that only the first or only the second source reached, X^2 = (sum (b_k - c_k))^2 /
  sum (b_k - c_k)^2 on one degree of freedom; and a paired bootstrap over terrains of the
  success difference. The exact McNemar test (the two-sided binomial test of the discordant
  episodes, as if every episode were independent) stays beside them as the unclustered
  figure;
- SPL: the same paired bootstrap over terrains: resample terrains with replacement, take the
  mean per-episode difference, report its 95% interval and a two-sided p of
  ``min(1, 2 (k + 1) / (B + 1))`` for k of B resamples on the far side of 0 (never 0: B
  resamples cannot show a p below 1 / (B + 1)).

Several comparisons are reported at once, so each test's p is also given adjusted for
multiplicity by Holm's step-down method (Holm 1979, "A simple sequentially rejective
multiple test procedure", Scandinavian Journal of Statistics 6), over the comparisons of one
report and one outcome (success, SPL): :func:`holm`, :func:`adjust_comparisons`. A
comparison *survives* when its adjusted p is below the level (0.05), which holds the chance
of any false claim among them at that level.

A record is a dict with at least ``source``, ``terrain``, ``episode`` (its index on the
terrain), ``outcome`` (:data:`quadtrav.navigate.closed_loop.OUTCOMES`), ``time_s``,
``path_m``, ``straight_m`` and ``geodesic_m``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def spl(record: dict) -> float:
    """Success weighted by path length (Anderson et al. 2018) of one episode:
    ``success x shortest / max(path, shortest)``, shortest the geodesic."""
    if record["outcome"] != "success":
        return 0.0
    return record["geodesic_m"] / max(record["path_m"], record["geodesic_m"])


def wilson(successes: int, n: int) -> tuple[float | None, float | None]:
    """The 95% Wilson score interval of a success rate (None without episodes)."""
    if not n:
        return None, None
    from scipy.stats import binomtest

    interval = binomtest(successes, n).proportion_ci(0.95, method="wilson")
    return round(float(interval.low), 4), round(float(interval.high), 4)


def source_metrics(records: Sequence[dict], outcomes: Sequence[str]) -> dict[str, float | None]:
    """One source's figures over its episode records: episodes, success rate and its Wilson
    interval, the count of each other outcome, mean time to goal and path / straight line
    over the successes, and SPL."""
    n = len(records)
    counts = {reason: sum(r["outcome"] == reason for r in records) for reason in outcomes}
    wins = [r for r in records if r["outcome"] == "success"]
    low, high = wilson(counts["success"], n)
    return {
        "episodes": n,
        "success_rate": round(counts["success"] / n, 4) if n else 0.0,
        "success_ci95_low": low, "success_ci95_high": high,
        "falls": counts["fell"], "stuck": counts["stuck"], "timeouts": counts["timeout"],
        "left_map": counts["left_map"], "unstable": counts["unstable"],
        "time_to_goal_s": round(float(np.mean([r["time_s"] for r in wins])), 2) if wins
        else None,
        "path_ratio": round(float(np.mean([r["path_m"] / r["straight_m"] for r in wins])), 3)
        if wins else None,
        "spl": round(float(np.mean([spl(r) for r in records])), 4) if n else 0.0,
    }


def mcnemar_exact(first: Sequence[bool], second: Sequence[bool]) -> dict[str, float | int]:
    """The exact McNemar test of paired outcomes: ``only_first`` (first succeeded, second
    did not), ``only_second`` and the two-sided p (1 when no pair is discordant)."""
    first = np.asarray(first, bool)
    second = np.asarray(second, bool)
    if first.shape != second.shape:
        raise ValueError("paired outcomes must be of one length")
    b = int(np.sum(first & ~second))
    c = int(np.sum(~first & second))
    if b + c == 0:
        return {"only_first": b, "only_second": c, "p": 1.0}
    from scipy.stats import binomtest

    return {"only_first": b, "only_second": c,
            "p": float(binomtest(b, b + c, 0.5, alternative="two-sided").pvalue)}


def paired_bootstrap(terrain: Sequence[str], first: Sequence[float], second: Sequence[float],
                     resamples: int = 2000, seed: int = 0) -> dict[str, float]:
    """The mean of ``first - second`` over paired episodes, its 95% interval and two-sided
    p from resampling whole terrains with replacement (each resample's mean over all of its
    episodes)."""
    terrain = np.asarray(terrain)
    diff = np.asarray(first, np.float64) - np.asarray(second, np.float64)
    if diff.shape != terrain.shape or not len(diff):
        raise ValueError("need one terrain per paired episode, and at least one episode")
    names, which = np.unique(terrain, return_inverse=True)
    sums = np.bincount(which, diff, minlength=len(names))
    counts = np.bincount(which, minlength=len(names)).astype(np.float64)
    rng = np.random.default_rng(seed)
    picks = rng.integers(len(names), size=(resamples, len(names)))
    means = sums[picks].sum(axis=1) / counts[picks].sum(axis=1)
    low, high = np.quantile(means, [0.025, 0.975])
    mean = float(diff.mean())
    if mean == 0.0 and np.all(means == 0.0):
        p = 1.0
    else:
        far = int(np.sum(means <= 0.0) if mean > 0 else np.sum(means >= 0.0))
        p = min(1.0, 2.0 * (far + 1) / (resamples + 1))
    return {"mean": round(mean, 4), "ci95_low": round(float(low), 4),
            "ci95_high": round(float(high), 4), "p": round(p, 4)}


def mcnemar_clustered(terrain: Sequence[str], first: Sequence[bool],
                      second: Sequence[bool]) -> dict[str, float | int]:
    """Durkalski's clustered McNemar test of paired outcomes, terrains the clusters: the
    discordant counts, the statistic and its p on one degree of freedom (1 when no episode
    is discordant)."""
    terrain = np.asarray(terrain)
    first, second = np.asarray(first, bool), np.asarray(second, bool)
    if not (first.shape == second.shape == terrain.shape):
        raise ValueError("need one terrain per paired episode")
    names, which = np.unique(terrain, return_inverse=True)
    b = np.bincount(which, first & ~second, minlength=len(names))
    c = np.bincount(which, ~first & second, minlength=len(names))
    spread = float(np.sum((b - c) ** 2))
    if spread == 0.0:
        return {"only_first": int(b.sum()), "only_second": int(c.sum()), "statistic": 0.0,
                "p": 1.0}
    from scipy.stats import chi2

    statistic = float((b - c).sum() ** 2 / spread)
    return {"only_first": int(b.sum()), "only_second": int(c.sum()),
            "statistic": round(statistic, 4), "p": float(chi2.sf(statistic, 1))}


def compare(records: Sequence[dict], first: str, second: str, resamples: int = 2000,
            seed: int = 0) -> dict:
    """``first`` against ``second`` on the episodes both walked: on success the exact
    (unclustered) McNemar test, the clustered one and the paired terrain bootstrap; on SPL
    the paired terrain bootstrap."""
    def keyed(source: str) -> dict[tuple[str, int], dict]:
        return {(r["terrain"], r["episode"]): r for r in records if r["source"] == source}

    a, b = keyed(first), keyed(second)
    common = sorted(set(a) & set(b))
    if not common:
        raise ValueError(f"'{first}' and '{second}' share no episodes")
    terrain = [k[0] for k in common]
    success_a = [a[k]["outcome"] == "success" for k in common]
    success_b = [b[k]["outcome"] == "success" for k in common]
    return {"first": first, "second": second, "episodes": len(common),
            "terrains": len(set(terrain)),
            "success": {"first": round(float(np.mean(success_a)), 4),
                        "second": round(float(np.mean(success_b)), 4),
                        **mcnemar_exact(success_a, success_b),
                        "clustered": mcnemar_clustered(terrain, success_a, success_b),
                        "bootstrap": paired_bootstrap(terrain, np.asarray(success_a, float),
                                                      np.asarray(success_b, float),
                                                      resamples, seed)},
            "spl": paired_bootstrap(terrain, [spl(a[k]) for k in common],
                                    [spl(b[k]) for k in common], resamples, seed)}


def pairs_to_compare(sources: Sequence[str], none: str = "none",
                     pairs: Sequence[tuple[str, str]] = (("improved", "geometric"),
                                                         ("improved", "baseline")),
                     ) -> list[tuple[str, str]]:
    """Every source against the goal-only ``none``, then the improved CNN against the
    geometric map and against the baseline CNN, where those sources are configured."""
    out = [(s, none) for s in sources if s != none] if none in sources else []
    return out + [pair for pair in pairs if all(s in sources for s in pair)]


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the input's order: sorted ascending, the k-th
    smallest (k from 0) times ``m - k``, made non-decreasing along the sort and capped at 1.
    Rejecting where the adjusted p is below a level holds the family-wise error at it."""
    p = np.asarray(pvalues, np.float64)
    if p.ndim != 1 or np.any((p < 0) | (p > 1)) or np.isnan(p).any():
        raise ValueError(f"p-values must be a list of numbers in [0, 1], got {list(pvalues)}")
    m = len(p)
    order = np.argsort(p, kind="stable")
    stepped = np.maximum.accumulate(np.minimum(1.0, (m - np.arange(m)) * p[order]))
    adjusted = np.empty(m)
    adjusted[order] = stepped
    return [float(v) for v in adjusted]


HOLM_LEVEL = 0.05
"""The family-wise level a comparison must pass after Holm's adjustment to survive."""


def adjust_comparisons(comparisons: list[dict], level: float = HOLM_LEVEL) -> list[dict]:
    """The comparisons of :func:`compare` with Holm-adjusted p-values added, one family per
    outcome: the clustered McNemar p of success (``success.clustered.p_holm``) and the
    bootstrap p of SPL (``spl.p_holm``), each with ``survives`` (adjusted p below
    ``level``)."""
    out = [{**c, "success": {**c["success"], "clustered": dict(c["success"]["clustered"])},
            "spl": dict(c["spl"])} for c in comparisons]
    if not out:
        return out
    for adjusted, c in zip(holm([c["success"]["clustered"]["p"] for c in out]), out,
                           strict=True):
        c["success"]["clustered"].update(p_holm=round(adjusted, 4),
                                         survives=bool(adjusted < level))
    for adjusted, c in zip(holm([c["spl"]["p"] for c in out]), out, strict=True):
        c["spl"].update(p_holm=round(adjusted, 4), survives=bool(adjusted < level))
    return out
