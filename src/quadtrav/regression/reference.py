"""The committed reference metrics (``.ci/reference_metrics.json``): the number each
``no_drop`` check compares with, and where it was measured (profile, git commit, date).
Only ``--update`` writes it, from a run's measured metrics, on purpose."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from quadtrav.atomic import write_json
from quadtrav.errors import QuadtravError

REFERENCE_FILE = Path(".ci/reference_metrics.json")


@dataclass
class References:
    profile: str
    commit: str
    measured_at: str
    metrics: dict[str, float] = field(default_factory=dict)
    """Reference value by check name."""


def load_references(path: Path, profile: str) -> References:
    if not path.is_file():
        raise QuadtravError(path, "no reference metrics (measure them on purpose: "
                                  "make regression-update)")
    try:
        raw = json.loads(path.read_text())
        refs = References(profile=str(raw["profile"]), commit=str(raw["commit"]),
                          measured_at=str(raw["measured_at"]),
                          metrics={str(k): float(v) for k, v in raw["metrics"].items()})
    except (OSError, ValueError, TypeError, AttributeError) as exc:
        raise QuadtravError(path, f"cannot read reference metrics: {exc}") from exc
    except KeyError as exc:
        raise QuadtravError(path, f"reference metrics lack {exc}") from exc
    if refs.profile != profile:
        raise QuadtravError(path, f"measured with profile {refs.profile!r}, but the policy "
                                  f"runs {profile!r} (update the references on purpose)")
    return refs


def write_references(path: Path, refs: References) -> None:
    write_json(path, {"profile": refs.profile, "commit": refs.commit,
                      "measured_at": refs.measured_at, "metrics": refs.metrics})


def now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")
