"""Repeated walks of one start: a patch's success fraction, and how repeatable labels are.

The rollouts stage can walk every seeded start ``rollouts.repeats`` times (a *group* of
trials, each from the start jittered by a few centimetres and degrees, at its own gait
phase). Two samples of two trials of one group are *on the same patch* when they were
recorded at the same time since the start and their base poses lie within ``xy_m`` and
``yaw_deg`` of each other (the patch is cut around the pose, so the inputs are nearly the
same). For every labeled sample this module gives

- ``p``: the success fraction over the walks on its patch, its own included, and
  ``walks``: how many walks that is (1 where every repeat went elsewhere or ended);
- the hard label: ``p > 0.5``; a tie (``p == 0.5``, an even number of walks split evenly)
  takes the sample's own outcome;

and for a set of labeled samples the **pair disagreement** d: of all pairs of samples on the
same patch, from two different walks, the share whose labels differ. If a patch's label is
a coin with bias p(patch), two draws disagree with probability 2p(1-p), and no classifier
of patches can reach more than ``1 - d / 2`` on such labels (an upper bound; ``1 - d`` is
no floor, since repeats of one start share more than the patch: the gait phase, the way
in). The ceiling itself is measured by the approach probe (:mod:`quadtrav.ceiling`).

d is measured on the labels of single walks (``single``: each repeat's own outcome), and,
where a group has four or more repeats, on majorities: the group's first ``R // 2`` repeats
and its next ``R // 2`` each give a hard label from their own walks only, and pairs compare
one half's label with the other's (``halves``), which is what d is for labels that are
majorities of ``R // 2`` walks.

Where single walks disagree is told by :func:`disagreement_by_fall`: the pairs split by how
many of their two walks fall within the label window after the sample (``neither``,
``one``, ``both``). Disagreement among pairs that no fall decides is the terrain-and-gait
part; a pair of which one walk falls is a flipped outcome; a pair of which both fall is
where the fall happened (the samples just before each fall are not traversable, and the
falls lie a little apart).

Same-time pairs exist only while repeats walk in lockstep: walks that part ways drop out,
and those are where labels disagree. :func:`pose_matched` pairs samples by pose alone (any
two trials of the map, at any time, within the same tolerance), so walks that diverged
still pair wherever they cross the same patch; it covers only the samples some other walk
came near, which makes it a diagnostic, not the ceiling.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from quadtrav.dataset.config import SamePatch
from quadtrav.dataset.labels import Labels
from quadtrav.rollouts.records import TerrainRollouts


@dataclass
class Disagreement:
    """Pairs of samples on the same patch and how many of them got different labels."""

    pairs: int = 0
    disagree: int = 0

    def __add__(self, other: Disagreement) -> Disagreement:
        return Disagreement(self.pairs + other.pairs, self.disagree + other.disagree)

    @property
    def d(self) -> float:
        return self.disagree / self.pairs if self.pairs else float("nan")

    def report(self) -> dict:
        """d, its pairs, and the accuracy bound it implies, ``1 - d / 2`` (d and the bound
        are None where there is no pair)."""
        if not self.pairs:
            return {"d": None, "pairs": 0, "bound": None}
        d = self.d
        return {"d": round(d, 4), "pairs": self.pairs, "bound": round(1.0 - d / 2.0, 4)}


FALL_CLASSES = ("neither", "one", "both")
"""How many of a pair's two walks fall within the label window after the sample."""


def groups_of(rollouts: TerrainRollouts) -> Iterator[np.ndarray]:
    """The trial indices of each group (repeats of one start), in walking order."""
    for group in np.unique(rollouts.group):
        yield np.flatnonzero(rollouts.group == group)


def repeat_pairs(rollouts: TerrainRollouts) -> Iterator[tuple[int, int]]:
    """Every pair (a, b), a before b, of two trials of one group."""
    for group in groups_of(rollouts):
        for i, a in enumerate(group):
            for b in group[i + 1:]:
                yield int(a), int(b)


def same_patch_rows(rollouts: TerrainRollouts, outcome: np.ndarray, a: int, b: int,
                    tol: SamePatch) -> tuple[np.ndarray, np.ndarray]:
    """Rows of trial ``a`` and of trial ``b`` that are labeled (``outcome >= 0``, per sample)
    and on the same patch, sample by sample at the same time of the walk."""
    sa, sb = rollouts.samples_of(a), rollouts.samples_of(b)
    m = min(sa.stop - sa.start, sb.stop - sb.start)
    ia, ib = np.arange(sa.start, sa.start + m), np.arange(sb.start, sb.start + m)
    pa, pb = rollouts.pose[ia].astype(np.float64), rollouts.pose[ib].astype(np.float64)
    near = np.hypot(*(pa[:, :2] - pb[:, :2]).T) <= tol.xy_m
    turn = np.abs((pa[:, 5] - pb[:, 5] + np.pi) % (2.0 * np.pi) - np.pi)
    keep = near & (turn <= np.radians(tol.yaw_deg)) & (outcome[ia] >= 0) & (outcome[ib] >= 0)
    return ia[keep], ib[keep]


def success_fraction(rollouts: TerrainRollouts, outcome: np.ndarray, tol: SamePatch,
                     members: list[np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per sample: the success fraction ``p`` over the walks on its patch and their number.

    ``outcome`` is per sample: 1 traversable, 0 not, -1 not labeled (p is NaN there).
    ``members`` are the sets of trials whose walks are pooled (default: each group)."""
    successes = np.where(outcome >= 0, outcome, 0).astype(np.float64)
    walks = (outcome >= 0).astype(np.int64)
    for trials in members if members is not None else groups_of(rollouts):
        for a in trials:
            for b in trials:
                if a != b:
                    ia, ib = same_patch_rows(rollouts, outcome, a, b, tol)
                    successes[ia] += outcome[ib]
                    walks[ia] += 1
    with np.errstate(invalid="ignore", divide="ignore"):
        p = np.where(walks > 0, successes / np.maximum(walks, 1), np.nan)
    return p, walks


def hard_label(p: np.ndarray, own: np.ndarray) -> np.ndarray:
    """``p > 0.5``; where ``p == 0.5`` exactly (a tie), the sample's own outcome."""
    return np.where(p == 0.5, own == 1, p > 0.5)


def disagreement(rollouts: TerrainRollouts, outcome: np.ndarray,
                 tol: SamePatch) -> tuple[Disagreement, Disagreement | None]:
    """Pair disagreement of single walks, and of half-group majorities (None where no group
    has four repeats), over the groups."""
    single, halves, any_halves = Disagreement(), Disagreement(), False
    for a, b in repeat_pairs(rollouts):
        ia, ib = same_patch_rows(rollouts, outcome, a, b, tol)
        single += Disagreement(len(ia), int((outcome[ia] != outcome[ib]).sum()))
    for group in groups_of(rollouts):
        half = len(group) // 2
        if half < 2:
            continue
        any_halves = True
        first, second = group[:half], group[half: 2 * half]
        p, _ = success_fraction(rollouts, outcome, tol, members=[first, second])
        majority = np.where(outcome >= 0, hard_label(p, outcome), False)
        for a in first:
            for b in second:
                ia, ib = same_patch_rows(rollouts, outcome, a, b, tol)
                halves += Disagreement(len(ia), int((majority[ia] != majority[ib]).sum()))
    return single, (halves if any_halves else None)


def disagreement_by_fall(rollouts: TerrainRollouts, outcome: np.ndarray, tol: SamePatch,
                         fall_ahead: np.ndarray) -> dict[str, Disagreement]:
    """The pair disagreement of single walks split by :data:`FALL_CLASSES`: whether neither,
    one or both of a pair's walks fall within the label window after the sample
    (``fall_ahead``, per sample, from :func:`quadtrav.dataset.labels.fall_ahead`). The three
    add up to :func:`disagreement`'s ``single``."""
    split = {name: Disagreement() for name in FALL_CLASSES}
    for a, b in repeat_pairs(rollouts):
        ia, ib = same_patch_rows(rollouts, outcome, a, b, tol)
        falls = fall_ahead[ia].astype(int) + fall_ahead[ib].astype(int)
        differ = outcome[ia] != outcome[ib]
        for k, name in enumerate(FALL_CLASSES):
            split[name] += Disagreement(int((falls == k).sum()), int(differ[falls == k].sum()))
    return split


@dataclass
class PoseMatched:
    """Per labeled sample: the samples of other trials on the same patch at any time."""

    neighbours: np.ndarray
    """int32: how many there are."""
    disagree: np.ndarray
    """int32: how many of them have another own outcome."""


def pose_matched(rollouts: TerrainRollouts, outcome: np.ndarray, tol: SamePatch,
                 rows: np.ndarray) -> PoseMatched:
    """For each of the labeled samples ``rows`` (``outcome >= 0`` there): the labeled samples
    of *other* trials of the same map whose bases lie within ``tol.xy_m`` and headings within
    ``tol.yaw_deg``, recorded at any time (a KD-tree over positions), and how many of them
    have another own outcome. A trial never pairs with itself."""
    xy = rollouts.pose[rows, :2].astype(np.float64)
    yaw = rollouts.pose[rows, 5].astype(np.float64)
    trial = rollouts.trial[rows]
    i, j = cKDTree(xy).query_pairs(tol.xy_m, output_type="ndarray").T
    turn = np.abs((yaw[i] - yaw[j] + np.pi) % (2.0 * np.pi) - np.pi)
    keep = (trial[i] != trial[j]) & (turn <= np.radians(tol.yaw_deg))
    i, j = i[keep], j[keep]
    differ = (outcome[rows[i]] != outcome[rows[j]]).astype(np.float64)
    n = len(rows)
    neighbours = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    disagree = (np.bincount(i, differ, minlength=n) + np.bincount(j, differ, minlength=n))
    return PoseMatched(neighbours.astype(np.int32), np.rint(disagree).astype(np.int32))


def pose_matched_report(matched: list[PoseMatched], own: list[np.ndarray]) -> dict:
    """Pose-matched d over some terrains' samples: the mean over covered samples (those with
    a pose-matched neighbour) of the share of their neighbours whose outcome differs, so
    every covered sample weighs the same (not every pair); the coverage; and the class
    balance (own outcomes) of the covered and uncovered samples."""
    neighbours = np.concatenate([m.neighbours for m in matched]) if matched else np.zeros(0)
    disagree = np.concatenate([m.disagree for m in matched]) if matched else np.zeros(0)
    outcome = np.concatenate(own) if own else np.zeros(0)
    covered = neighbours > 0

    def balance(mask: np.ndarray) -> dict:
        return {"samples": int(mask.sum()),
                "traversable_share": round(float(outcome[mask].mean()), 4) if mask.any()
                else None}

    d = float(np.mean(disagree[covered] / neighbours[covered])) if covered.any() else None
    return {"d": round(d, 4) if d is not None else None,
            "bound": round(1.0 - d / 2.0, 4) if d is not None else None,
            "samples": int(len(outcome)),
            "coverage": round(float(covered.mean()), 4) if len(outcome) else None,
            "pairs": int(neighbours.sum() // 2), "covered": balance(covered),
            "uncovered": balance(~covered)}


@dataclass
class PatchLabels:
    """The labels of one terrain's labeled samples as the dataset keeps them."""

    own: np.ndarray
    """int8: each sample's own walk's outcome."""
    p: np.ndarray
    """float32: the success fraction over the walks on its patch."""
    walks: np.ndarray
    """int16: how many walks that is."""
    label: np.ndarray
    """int8: the hard label, :func:`hard_label` of ``p``."""
    outcome: np.ndarray
    """int8 per sample of the rollouts: the own outcome, -1 where not labeled."""


def patch_labels(rollouts: TerrainRollouts, labels: Labels, tol: SamePatch) -> PatchLabels:
    """Own outcome, success fraction, walks and hard label of every labeled sample
    (``labels``, from :func:`quadtrav.dataset.labels.label_samples` on ``rollouts``)."""
    outcome = np.full(rollouts.n_samples, -1, np.int8)
    outcome[labels.rows] = labels.label
    p, walks = success_fraction(rollouts, outcome, tol)
    own = labels.label.astype(np.int8)
    return PatchLabels(own=own, p=p[labels.rows].astype(np.float32),
                       walks=walks[labels.rows].astype(np.int16),
                       label=hard_label(p[labels.rows], own).astype(np.int8), outcome=outcome)
