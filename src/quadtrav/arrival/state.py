"""The robot's state as it arrives at a labeled patch, from its own trajectory.

Pure functions of a terrain's :class:`~quadtrav.rollouts.records.TerrainRollouts` and the
rows of its labeled samples. A sample's **arrival** is the second before it
(``lookback_s``): how far the base advanced along the heading it had at the start of that
second, as a share of the flat-ground rate (``advance_share``), and the base's roll at the
sample. Each sample is in one state, the first that applies:

- ``warm-up``: the second before it reaches back into the trial's warm-up (the first
  ``warmup_s`` after the spawn, which no label covers): the robot has barely started;
- ``slow``: it advanced less than ``min_advance_share`` of the flat-ground rate (stuck,
  stumbling, pushed back);
- ``tilted``: its roll exceeds ``max_roll_deg``;
- ``nominal``: walking as on open ground.

:func:`flat_ground_thresholds` is the rule by which the two thresholds are read off the
validation set: how the robot walks where the ground is flat (:mod:`quadtrav.arrival.stage`
reports them beside the configured values).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadtrav.rollouts.records import TerrainRollouts

STATES = ("nominal", "warm-up", "slow", "tilted")
"""Every arrival state, ``nominal`` first; a sample is in the first of the others that
applies."""
ROLL = 3
"""The roll's column in a rollout's base pose (x, y, z, roll, pitch, yaw)."""


@dataclass
class Arrival:
    """Per labeled sample: how it arrived."""

    advance_share: np.ndarray
    """float (N,): advancement over the second before it along the heading at its start,
    over what the robot walks on flat ground in that time; NaN where that second is not
    all in the trial."""
    roll_deg: np.ndarray
    """float (N,): the base's roll at the sample, degrees."""
    warmup: np.ndarray
    """bool (N,): the second before it reaches into the trial's warm-up."""


def arrivals(rollouts: TerrainRollouts, rows: np.ndarray, lookback_s: float, warmup_s: float,
             flat_speed_mps: float, record_hz: float) -> Arrival:
    """The arrival of each labeled sample at ``rows`` (rows of ``rollouts``)."""
    steps = int(round(lookback_s * record_hz))
    rows = np.asarray(rows, np.int64)
    trial = rollouts.trial[rows]
    first = np.searchsorted(rollouts.trial, trial)  # each trial's first row
    before = rows - steps
    inside = before >= first
    earlier = np.where(inside, before, rows)
    xy = rollouts.pose[:, :2].astype(np.float64)
    yaw = rollouts.pose[earlier, 5].astype(np.float64)
    heading = np.column_stack([np.cos(yaw), np.sin(yaw)])
    advance = np.einsum("ij,ij->i", xy[rows] - xy[earlier], heading)
    share = np.where(inside, advance / (flat_speed_mps * steps / record_hz), np.nan)
    t = rollouts.t[rows].astype(np.float64)
    return Arrival(advance_share=share,
                   roll_deg=np.degrees(rollouts.pose[rows, ROLL].astype(np.float64)),
                   warmup=(t - lookback_s < warmup_s) | ~inside)


def states(arrival: Arrival, min_advance_share: float, max_roll_deg: float) -> np.ndarray:
    """Each sample's state, an index into :data:`STATES`."""
    out = np.zeros(len(arrival.roll_deg), np.int8)
    tilted = np.abs(arrival.roll_deg) > max_roll_deg
    slow = ~(arrival.advance_share >= min_advance_share)  # NaN (no full second) is slow
    for index, mask in ((3, tilted), (2, slow), (1, arrival.warmup)):  # the first applies
        out[mask] = index
    return out


def flat_ground_thresholds(advance_share: np.ndarray, roll_deg: np.ndarray,
                           advance_quantile: float, roll_quantile: float
                           ) -> dict[str, float | None]:
    """The thresholds of walking as on flat ground, from samples taken there (past the
    warm-up): the ``advance_quantile`` quantile of their advance shares, and the
    ``roll_quantile`` quantile of their |roll|. None without such samples."""
    share = np.asarray(advance_share, np.float64)
    roll = np.abs(np.asarray(roll_deg, np.float64))
    keep = np.isfinite(share) & np.isfinite(roll)
    if not keep.any():
        return {"min_advance_share": None, "max_roll_deg": None}
    return {"min_advance_share": float(np.quantile(share[keep], advance_quantile)),
            "max_roll_deg": float(np.quantile(roll[keep], roll_quantile))}
