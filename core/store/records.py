"""The project store's records: the rows it hands out (media, models, tracks, codebooks), the
summary of an import, the error it raises, and the content hash that names array files."""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

__all__ = ["StoreError", "Media", "ModelRow", "TrackRow", "CodebookRow", "ImportSummary",
           "arrays_hash"]


class StoreError(RuntimeError):
    """A project cannot be created, opened or changed; the message names the path and problem."""


@dataclass(frozen=True)
class Media:
    """A video or image folder: ``path`` as stored (relative to the project, or absolute),
    ``fps`` frames/s (None for images), ``width``/``height`` pixels, ``added`` Unix seconds,
    ``attributes`` JSON metadata (the sample's ``split``: 'train' / 'test')."""

    id: int
    name: str
    kind: str
    path: str
    n_frames: int
    fps: float | None
    width: int | None
    height: int | None
    added: float
    attributes: dict = field(default_factory=dict, compare=False)


@dataclass(frozen=True)
class ModelRow:
    """A stored face model; its ``.npz`` is ``arrays/<file_hash>.npz``."""

    id: int
    name: str
    file_hash: str
    created: float
    metadata: dict = field(default_factory=dict, compare=False)


@dataclass(frozen=True)
class TrackRow:
    """A tracking run of a model over a media; its arrays are under ``arrays_hash``."""

    id: int
    media_id: int
    model_id: int | None
    created: float
    settings: dict
    arrays_hash: str


@dataclass(frozen=True)
class CodebookRow:
    """A stored codebook; its arrays are under ``arrays_hash``."""

    id: int
    name: str
    arrays_hash: str
    settings: dict
    created: float


@dataclass(frozen=True)
class ImportSummary:
    """What :func:`core.store.sample_import.import_sample` added (``seconds``: wall time)."""

    media: int
    alignments: int
    user_landmarks: int
    truth_frames: int
    seconds: float


def arrays_hash(arrays: Mapping[str, Any]) -> str:
    """SHA-256 (64 hex) of named arrays: each name, dtype, shape and bytes, in name order."""
    h = hashlib.sha256(b"talking-face-workbench arrays v1\0")
    for name in sorted(arrays):
        a = np.asarray(arrays[name])
        if a.dtype.hasobject:
            raise StoreError(f"array {name!r} holds Python objects: only numeric or text arrays")
        a = a if a.flags.c_contiguous else a.copy(order="C")
        h.update(f"{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.data if a.size else b"")
    return h.hexdigest()
