"""Reading checked numbers out of a work directory's JSON metrics files."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from quadtrav.errors import QuadtravError
from quadtrav.regression.policy import MetricRef


class MetricsReader:
    """Reads each metrics file once; every fault is one error naming the file (and key)."""

    def __init__(self, workdir: Path):
        self.workdir = workdir
        self._files: dict[str, Any] = {}

    def value(self, ref: MetricRef) -> float:
        path = self.workdir / ref.file
        tree = self._load(ref.file, path)
        node: Any = tree
        for part in ref.key.split("."):
            if not isinstance(node, dict) or part not in node:
                raise QuadtravError(f"{path}: {ref.key}", "no such metric in the file")
            node = node[part]
        if isinstance(node, bool) or not isinstance(node, int | float):
            raise QuadtravError(f"{path}: {ref.key}", f"not a number: {node!r}")
        return float(node)

    def _load(self, name: str, path: Path) -> Any:
        if name not in self._files:
            if not path.is_file():
                raise QuadtravError(path, "metrics file not found (did the pipeline run? "
                                          "python -m quadtrav.regression run)")
            try:
                self._files[name] = json.loads(path.read_text())
            except (OSError, ValueError) as exc:
                raise QuadtravError(path, f"cannot read metrics: {exc}") from exc
        return self._files[name]
