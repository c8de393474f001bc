"""The trajectory file of one terrain: every trial's base state at the record rate.

One ``.npz`` per terrain (``data/rollouts/<map>.npz``), readable with ``numpy.load``:

per sample (M rows, all trials one after another):
    ``trial`` (int32), ``t`` (s since the trial's start), ``pose`` (x, y, z, roll, pitch,
    yaw; m and rad, world frame), ``velocity`` (vx, vy, vz world frame m/s, and yaw rate
    rad/s), ``command`` (v m/s, w rad/s);
per trial (N rows):
    ``start`` (x, y, yaw, the jittered start actually walked), ``phase`` (initial gait
    phase), ``group`` (index of the seeded start: the trials of one group are repeats of
    one start, see ``rollouts.repeats``), ``end_reason`` (index into ``END_REASONS``),
    ``end_time`` (s);
and ``meta``: map name, the hash of everything the trajectories depend on, and counts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from quadtrav.atomic import write_bytes
from quadtrav.errors import QuadtravError
from quadtrav.npz import load_npz, npz_bytes

END_REASONS = ("timeout", "left_map", "fell", "unstable")
"""Why a trial ended: its time was up, it left the map, it fell, the simulation blew up."""

_PER_SAMPLE = {"trial": 1, "t": 1, "pose": 6, "velocity": 4, "command": 2}
_PER_TRIAL = {"start": 3, "phase": 1, "group": 1, "end_reason": 1, "end_time": 1}


@dataclass
class TerrainRollouts:
    """All trials on one terrain."""

    trial: np.ndarray
    t: np.ndarray
    pose: np.ndarray
    velocity: np.ndarray
    command: np.ndarray
    start: np.ndarray
    phase: np.ndarray
    group: np.ndarray
    end_reason: np.ndarray
    end_time: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n_trials(self) -> int:
        return len(self.start)

    @property
    def n_samples(self) -> int:
        return len(self.t)

    def samples_of(self, trial: int) -> slice:
        """The rows of one trial (samples are stored trial after trial)."""
        lo, hi = np.searchsorted(self.trial, [trial, trial + 1])
        return slice(int(lo), int(hi))

    def end_counts(self) -> dict[str, int]:
        counts = np.bincount(self.end_reason, minlength=len(END_REASONS))
        return {reason: int(n) for reason, n in zip(END_REASONS, counts, strict=True)}

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "trial": self.trial.astype(np.int32), "t": self.t.astype(np.float32),
            "pose": self.pose.astype(np.float32), "velocity": self.velocity.astype(np.float32),
            "command": self.command.astype(np.float32), "start": self.start.astype(np.float32),
            "phase": self.phase.astype(np.float32), "group": self.group.astype(np.int32),
            "end_reason": self.end_reason.astype(np.int8),
            "end_time": self.end_time.astype(np.float32),
        }

    def save(self, path: str | Path) -> Path:
        write_bytes(path, npz_bytes(self.arrays(), self.meta))
        return Path(path)

    @classmethod
    def load(cls, path: str | Path) -> TerrainRollouts:
        """Read and check a trajectory file; every fault is one :class:`QuadtravError`."""
        path = Path(path)
        arrays, meta = load_npz(path, "rollout file", (*_PER_SAMPLE, *_PER_TRIAL))
        for group in (_PER_SAMPLE, _PER_TRIAL):
            rows = {len(arrays[key]) for key in group}
            if len(rows) != 1:
                raise QuadtravError(path, f"arrays {sorted(group)} differ in length")
            for key, width in group.items():
                if width > 1 and arrays[key].shape[1:] != (width,):
                    raise QuadtravError(path, f"'{key}' must have {width} columns")
        return cls(**arrays, meta=meta)
