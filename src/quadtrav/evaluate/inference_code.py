"""The version of the code that turns a checkpoint (or the geometric filters) into
P(traversable), for the caches keyed by what they were computed from (the maps stage's
fingerprints, the compare stage's test results): an edit to any of these files invalidates
them, as DVC reruns a stage whose code changed."""

from __future__ import annotations

import hashlib
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1]
SOURCES = ("train/model.py", "train/checkpoint.py", "evaluate/classifiers.py",
           "evaluate/geometric.py")


def inference_code_sha256(*extra: str) -> str:
    """sha256 over :data:`SOURCES` and ``extra`` (paths inside the package)."""
    digest = hashlib.sha256()
    for name in (*SOURCES, *extra):
        digest.update(name.encode())
        digest.update((PACKAGE / name).read_bytes())
    return digest.hexdigest()
