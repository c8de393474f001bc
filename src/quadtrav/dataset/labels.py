"""Labels from trajectories: did the robot advance along its heading over the next window?

For a sample at time t of a trial, the advancement is the base's displacement from t to
t + window projected on its heading at t. The threshold is ``threshold_share`` of the
flat-ground advancement in the same window. Two references (``dataset.label.reference``):

- ``time`` (default): traversable when the advancement at the window's end reaches the
  threshold and the robot did not fall within the window;
- ``distance`` (the paper's wording): traversable when the advancement reaches the
  threshold at any sample within the window, before any fall.

Samples are dropped (no label) in the start-up transient, when the window runs past the end
of a trial that did not end in a fall before its outcome was decided (it is unknown), and
in trials whose simulation went unstable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadtrav.dataset.config import LabelConfig
from quadtrav.rollouts.records import END_REASONS, TerrainRollouts

FELL = END_REASONS.index("fell")
UNSTABLE = END_REASONS.index("unstable")
REFERENCES = ("time", "distance")


@dataclass
class Labels:
    rows: np.ndarray
    """Indices of the labeled samples in the rollout arrays."""
    advancement: np.ndarray
    label: np.ndarray


def fall_ahead(rollouts: TerrainRollouts, window_s: float) -> np.ndarray:
    """Per sample (M,): whether its trial ends in a fall within ``window_s`` after it, so
    that the fall decides the sample's label (time reference) or can (distance reference)."""
    trial = rollouts.trial
    return (rollouts.end_reason[trial] == FELL) & (
        rollouts.t.astype(np.float64) + window_s >= rollouts.end_time[trial])


def window_advancement(rollouts: TerrainRollouts, trial: int, steps: int) -> tuple[
        np.ndarray, np.ndarray, np.ndarray]:
    """For one trial: its sample rows, each sample's advancement along its heading over the
    next ``steps`` samples, and whether that window lies within the trial."""
    part = rollouts.samples_of(trial)
    rows = np.arange(part.start, part.stop)
    xy = rollouts.pose[rows, :2].astype(np.float64)
    yaw = rollouts.pose[rows, 5].astype(np.float64)
    later = np.minimum(np.arange(len(rows)) + steps, len(rows) - 1)
    heading = np.column_stack([np.cos(yaw), np.sin(yaw)])
    advancement = np.einsum("ij,ij->i", xy[later] - xy, heading)
    return rows, advancement, np.arange(len(rows)) + steps < len(rows)


def reached_within(xy: np.ndarray, yaw: np.ndarray, steps: int,
                   threshold: float) -> np.ndarray:
    """Per sample of one trial (base positions ``xy``, headings ``yaw``): whether its
    advancement reaches ``threshold`` at some later sample of the trial within ``steps``
    samples (a trial ends where it falls, so this is before any fall)."""
    n = len(xy)
    heading = np.column_stack([np.cos(yaw), np.sin(yaw)])
    reached = np.zeros(n, bool)
    for k in range(1, steps + 1):  # a few dozen shifts, each one vectorised
        later = np.minimum(np.arange(n) + k, n - 1)
        reached |= np.einsum("ij,ij->i", xy[later] - xy, heading) >= threshold
    return reached


def label_samples(rollouts: TerrainRollouts, cfg: LabelConfig, flat_advancement: float,
                  record_hz: float) -> Labels:
    """Label every sample of every trial that can be labeled."""
    if cfg.reference not in REFERENCES:
        raise ValueError(f"dataset.label.reference must be one of {REFERENCES}, "
                         f"not '{cfg.reference}'")
    steps = int(round(cfg.window_s * record_hz))
    threshold = cfg.threshold_share * flat_advancement
    ahead = fall_ahead(rollouts, cfg.window_s)
    rows_out, advance_out, label_out = [], [], []
    for trial in range(rollouts.n_trials):
        reason = rollouts.end_reason[trial]
        if reason == UNSTABLE:
            continue
        rows, advancement, complete = window_advancement(rollouts, trial, steps)
        t = rollouts.t[rows].astype(np.float64)
        falls_in_window = ahead[rows]
        if cfg.reference == "time":
            label = (advancement >= threshold) & ~falls_in_window
            decided = complete | falls_in_window
        else:
            label = reached_within(rollouts.pose[rows, :2].astype(np.float64),
                                   rollouts.pose[rows, 5].astype(np.float64), steps, threshold)
            decided = complete | falls_in_window | label
        keep = (t >= cfg.warmup_s) & decided
        rows_out.append(rows[keep])
        advance_out.append(advancement[keep])
        label_out.append(label[keep])
    if not rows_out:
        empty = np.zeros(0)
        return Labels(empty.astype(np.int64), empty, empty.astype(bool))
    return Labels(np.concatenate(rows_out), np.concatenate(advance_out),
                  np.concatenate(label_out))
