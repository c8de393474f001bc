"""The committed check policy (``.ci/regression.yaml``): which metrics are checked, how,
and within which tolerance. ``--update`` never rewrites it; only a person does, on purpose.

Two kinds of check, each on one number of a JSON metrics file of the work directory
(``file``, and ``key``, a dotted path into it):

- ``no_drop``: the measured value may fall at most ``tolerance`` below the committed
  reference (``.ci/reference_metrics.json``); higher always passes.
- ``above``: the measured value must exceed another measured value (``than``) by more than
  ``margin``; no reference is involved.

Every checked metric is a fraction (accuracy, success rate): shown as a percentage, with
tolerances and margins in percentage points.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml
from omegaconf import OmegaConf

from quadtrav.config import section
from quadtrav.errors import QuadtravError

POLICY_FILE = Path(".ci/regression.yaml")
KINDS = ("no_drop", "above")


@dataclass
class MetricRef:
    """One number of a metrics file: ``file`` (relative to the work directory) and ``key``,
    a dotted path into its JSON, e.g. ``sources.improved.success_rate``."""

    file: str
    key: str

    @property
    def label(self) -> str:
        """A short name: the file's stem and the key, e.g. ``baseline.accuracy``."""
        return f"{Path(self.file).stem}.{self.key}"


@dataclass
class Check:
    kind: str
    description: str
    file: str
    key: str
    tolerance: float | None = None
    """``no_drop``: how far (a fraction, 0.01 = 1 point) below the reference may pass."""
    than: MetricRef | None = None
    """``above``: the measured metric this one must exceed."""
    margin: float = 0.0
    """``above``: by more than this."""

    @property
    def metric(self) -> MetricRef:
        return MetricRef(self.file, self.key)


@dataclass
class Policy:
    profile: str
    """The Hydra profile the pipeline runs with: ``+profile=<profile>``."""
    checks: dict[str, Check] = field(default_factory=dict)


def load_policy(path: Path) -> Policy:
    """Read and validate the policy file; each fault is one error naming the key."""
    if not path.is_file():
        raise QuadtravError(path, "policy file not found")
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise QuadtravError(path, f"cannot read the policy: {str(exc).splitlines()[0]}") from exc
    if not isinstance(raw, dict):
        raise QuadtravError(path, "the policy must be a mapping (profile, checks)")
    policy = section(OmegaConf.create({"policy": raw}), "policy", Policy, path)
    if not policy.checks:
        raise QuadtravError(f"{path}: checks", "no checks configured")
    for name, check in policy.checks.items():
        where = f"{path}: checks.{name}"
        if check.kind not in KINDS:
            raise QuadtravError(f"{where}.kind", f"must be one of {', '.join(KINDS)}")
        if check.kind == "no_drop" and (check.tolerance is None or check.tolerance < 0):
            raise QuadtravError(f"{where}.tolerance", "no_drop needs a tolerance >= 0")
        if check.kind == "above" and check.than is None:
            raise QuadtravError(f"{where}.than", "above needs the metric it must exceed")
    return policy
