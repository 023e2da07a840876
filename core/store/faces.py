"""Named target faces (new people animated with the talker's codebook, the paper's future
work): each face's arrays (its mean shape, mean appearance, ...) stored by hash like a
codebook's, with where it came from and its settings. Mixed into
:class:`core.store.project.Project`; the arrays' meaning belongs to :mod:`core.faces`.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from core.store.records import StoreError

__all__ = ["FaceRow", "FaceStore"]


@dataclass(frozen=True)
class FaceRow:
    """A stored face; its arrays are under ``arrays_hash``; ``source`` names the image or
    video it was made from; ``created`` Unix seconds."""

    id: int
    name: str
    arrays_hash: str
    source: str
    settings: dict = field(compare=False)
    created: float = 0.0


def _row(r) -> FaceRow:
    return FaceRow(r[0], r[1], r[2], r[3], json.loads(r[4]), r[5])


class FaceStore:
    """``add_face`` / ``faces`` / ``get_face`` / ``face_arrays`` / ``remove_face`` (needs the
    host's ``_q``, ``_tx``, ``put_arrays``, ``get_arrays`` and ``directory``)."""

    def add_face(self, name: str, arrays: Mapping[str, np.ndarray], *, source: str = "",
                 settings: dict | None = None, replace: bool = False) -> FaceRow:
        """Store a face's arrays under a unique ``name`` (``replace`` overwrites one of the
        same name, in one transaction)."""
        name = str(name).strip()
        if not name:
            raise StoreError(f"{self.directory}: a face needs a name")
        exists = self._q("SELECT 1 FROM faces WHERE name = ?", (name,))
        if exists and not replace:
            raise StoreError(f"{self.directory}: a face named {name!r} already exists "
                             "(remove it first, or replace it)")
        h = self.put_arrays(**arrays)
        with self._tx() as c:
            c.execute("DELETE FROM faces WHERE name = ?", (name,))
            c.execute("INSERT INTO faces (name, arrays_hash, source, settings, created) "
                      "VALUES (?, ?, ?, ?, ?)",
                      (name, h, str(source), json.dumps(settings or {}), time.time()))
        return self.get_face(name)

    def faces(self) -> list[FaceRow]:
        """Every stored face, by name."""
        return [_row(r) for r in self._q("SELECT id, name, arrays_hash, source, settings, "
                                         "created FROM faces ORDER BY name")]

    def get_face(self, name: str) -> FaceRow:
        """The face named ``name``; :class:`StoreError` listing the stored ones if absent."""
        rows = self._q("SELECT id, name, arrays_hash, source, settings, created FROM faces "
                       "WHERE name = ?", (str(name),))
        if not rows:
            have = ", ".join(f.name for f in self.faces()) or "none"
            raise StoreError(f"{self.directory}: no face named {name!r} (stored: {have})")
        return _row(rows[0])

    def face_arrays(self, name: str) -> dict[str, np.ndarray]:
        """The arrays of the face named ``name`` (hash checked)."""
        return self.get_arrays(self.get_face(name).arrays_hash)

    def remove_face(self, name: str) -> None:
        """Delete the face named ``name`` (its arrays stay until ``workbench check --prune``)."""
        self.get_face(name)
        with self._tx() as c:
            c.execute("DELETE FROM faces WHERE name = ?", (str(name),))
