"""Deterministic ``.npz`` archives: the same arrays always give the same bytes.

``numpy.savez`` stamps each member with the current time; here every member gets a fixed
timestamp and JSON metadata is stored as a sorted string, so files can be compared byte by
byte (determinism tests, DVC hashes) and read back with plain ``numpy.load``.
"""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from quadtrav.errors import QuadtravError

_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)


def npz_bytes(arrays: Mapping[str, Any], meta: Mapping[str, Any] | None = None) -> bytes:
    """Serialise ``arrays`` (and ``meta`` as a JSON string member ``meta``) deterministically."""
    members = dict(arrays)
    if meta is not None:
        members["meta"] = np.array(json.dumps(meta, sort_keys=True))
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for key, value in members.items():
            info = zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_EPOCH)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)
            archive.writestr(info, member.getvalue())
    return buffer.getvalue()


def read_meta(archive: Any) -> dict[str, Any]:
    """The JSON metadata of an open ``numpy.load`` archive ({} if it has none)."""
    if "meta" not in archive.files:
        return {}
    meta = json.loads(str(archive["meta"]))
    if not isinstance(meta, dict):
        raise ValueError("metadata must be a JSON object")
    return meta


def load_npz(path: str | Path, what: str, required: Sequence[str],
             optional: Sequence[str] = (), missing_hint: str = "") -> tuple[
                 dict[str, np.ndarray], dict[str, Any]]:
    """The arrays and metadata of a quadtrav ``.npz`` file holding a ``what``.

    Each fault is one :class:`QuadtravError` naming the file: ``no such <what>``, ``not a
    <what>: missing array(s) [...]`` or ``cannot read <what> (<reason>)``.
    """
    path = Path(path)
    if not path.is_file():
        raise QuadtravError(path, f"no such {what}{missing_hint}")
    try:
        with np.load(path, allow_pickle=False) as archive:
            missing = [key for key in required if key not in archive.files]
            if missing:
                raise QuadtravError(path, f"not a {what}: missing array(s) {missing}")
            keys = [*required, *(key for key in optional if key in archive.files)]
            arrays = {key: np.asarray(archive[key]) for key in keys}
            meta = read_meta(archive)
    except QuadtravError:
        raise
    except Exception as exc:  # zipfile, numpy format, JSON and OS errors alike
        raise QuadtravError(path, f"cannot read {what} ({exc})") from exc
    return arrays, meta
