"""The best-checkpoint file ``data/models/<name>/best.ckpt`` and how to load it.

A checkpoint is a plain dict of tensors and primitives, written atomically with
``torch.save`` and read with ``torch.load(weights_only=True)`` (no pickled code runs):

- ``format``: :data:`FORMAT`;
- ``architecture``: the :class:`~quadtrav.train.config.ModelConfig` fields that shape the
  network (``ModelConfig.architecture()``);
- ``state_dict``: the network's weights and batchnorm statistics;
- ``info``: model name, optimizer, seed, training set, best epoch and its validation
  accuracy, and ``patch``: the patch geometry of its training set (``dataset.patch``:
  size, side_m, ahead_m; None if the training set's file did not record it).

:func:`load_checkpoint` rebuilds the CNN and, given a model config, first checks that the
checkpoint was trained with that architecture, so evaluating a checkpoint against a config
it does not fit is one clear error rather than a shape mismatch deep in torch.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from quadtrav.atomic import atomic_open
from quadtrav.errors import QuadtravError
from quadtrav.train.config import ModelConfig
from quadtrav.train.model import TraversabilityCNN, build_cnn

FORMAT = "quadtrav-cnn/1"


def save_checkpoint(path: str | Path, net: TraversabilityCNN, state_dict: Mapping[str, Any],
                    info: Mapping[str, Any]) -> Path:
    """Write a checkpoint of ``net``'s architecture with ``state_dict`` atomically."""
    payload = {
        "format": FORMAT,
        "architecture": dict(net.arch),
        "state_dict": {key: value.detach().cpu() for key, value in state_dict.items()},
        "info": dict(info),
    }
    with atomic_open(path, "wb") as handle:
        torch.save(payload, handle)
    return Path(path)


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """The checkpoint dict, checked for its format; faults are one :class:`QuadtravError`."""
    path = Path(path)
    if not path.is_file():
        raise QuadtravError(path, "no such checkpoint (run the train stage first)")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise QuadtravError(path, f"cannot read checkpoint ({reason})") from exc
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise QuadtravError(path, f"not a quadtrav checkpoint (expected format {FORMAT})")
    for key in ("architecture", "state_dict", "info"):
        if not isinstance(payload.get(key), dict):
            raise QuadtravError(path, f"checkpoint has no '{key}'")
    return payload


def load_checkpoint(path: str | Path, model: ModelConfig | None = None) -> TraversabilityCNN:
    """The trained CNN of a checkpoint, in eval mode, on the CPU.

    With ``model``, the checkpoint must have been trained with exactly that architecture
    (``ModelConfig.architecture()``); otherwise the checkpoint's own architecture is used.
    """
    path = Path(path)
    payload = read_checkpoint(path)
    stored = payload["architecture"]
    if model is not None:
        wanted = model.architecture()
        differs = [key for key in sorted(set(stored) | set(wanted))
                   if _normal(stored.get(key)) != _normal(wanted.get(key))]
        if differs:
            detail = "; ".join(f"{key} is {stored.get(key)!r} in the checkpoint, "
                               f"{wanted.get(key)!r} in the config" for key in differs)
            raise QuadtravError(path, f"does not fit the model config: {detail}")
    try:
        net = build_cnn(stored)
        net.load_state_dict(payload["state_dict"])
    except (TypeError, KeyError, ValueError, RuntimeError) as exc:
        reason = str(exc).strip().splitlines()[0]
        raise QuadtravError(path, f"weights do not fit the stored architecture ({reason})") \
            from exc
    return net.eval()


def _normal(value: Any) -> Any:
    if isinstance(value, list | tuple):
        return [_normal(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int | float):
        return float(value)
    return value
