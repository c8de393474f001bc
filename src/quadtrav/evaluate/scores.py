"""Test scores kept with a checkpoint: scored once, read by every stage after.

A stage that trains models side by side (the ablation) scores each one on the test set in
the same worker, right after training, and writes P(traversable) per test patch beside the
checkpoint (``best.ckpt`` -> ``best.test.npz``). A later stage (``compare``) reads them
instead of scoring the checkpoint again, when they were made from the same checkpoint's
bytes, the same test set's bytes and the same scoring code; otherwise it scores anew. The
test set is only scored here, never chosen on: every pick was made on validation first.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from quadtrav.atomic import write_bytes
from quadtrav.fingerprint import code_sha256, file_sha256
from quadtrav.npz import npz_bytes

SCORING_MODULE = "quadtrav.evaluate.scores"
"""The code the scores' key hashes: this module's import closure (the classifier, the
network, the checkpoint reader)."""


def scores_file(checkpoint: Path) -> Path:
    """Where a checkpoint's test scores are kept: ``<stem>.test.npz`` beside it."""
    return checkpoint.with_name(f"{checkpoint.stem}.test.npz")


def scores_key(checkpoint: Path, test_file: Path) -> dict[str, str]:
    """What the scores were made from: the checkpoint's and the test set's bytes, the code."""
    return {"checkpoint": file_sha256(checkpoint), "test": file_sha256(test_file),
            "code": code_sha256(SCORING_MODULE)}


def stored_scores(checkpoint: Path, test_file: Path) -> np.ndarray | None:
    """The kept P(traversable) per test patch, or None when there are none or they were made
    from anything else than these bytes and this code."""
    path = scores_file(checkpoint)
    if not path.is_file():
        return None
    from quadtrav.npz import read_meta

    try:
        with np.load(path) as archive:
            if read_meta(archive).get("key") != scores_key(checkpoint, test_file):
                return None
            return np.asarray(archive["probability"], np.float32)
    except (OSError, ValueError, KeyError):
        return None  # unreadable: scored anew


def score(checkpoint: Path, test: Any) -> np.ndarray:
    """P(traversable) of every patch of a loaded test set (``PatchSet``) by the checkpoint."""
    from quadtrav.evaluate.classifiers import CNNClassifier

    return CNNClassifier.from_checkpoint(checkpoint).predict(test.patches)


def score_and_keep(checkpoint: Path, test_file: Path) -> np.ndarray:
    """Score the checkpoint on the test set at ``test_file`` and keep the scores beside it
    (atomically); kept scores that still match are returned as they are."""
    kept = stored_scores(checkpoint, test_file)
    if kept is not None:
        return kept
    from quadtrav.dataset.records import PatchSet

    probability = score(checkpoint, PatchSet.load(test_file))
    write_bytes(scores_file(checkpoint),
                npz_bytes({"probability": probability},
                          {"key": scores_key(checkpoint, test_file),
                           "test_set": test_file.stem}))
    return probability
