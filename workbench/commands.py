"""Undoable edits. Each command persists its state to the project store when done or undone,
so every edit is saved at once and a crash loses at most the edit in flight.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PySide6 import QtGui

__all__ = ["LandmarkState", "SetLandmarksCommand", "state_of"]


@dataclass(frozen=True)
class LandmarkState:
    """One frame's user landmarks: points (n, 2) float (NaN = unplaced), flags (n,) uint8."""

    points: np.ndarray
    flags: np.ndarray
    provenance: str = "manual"
    scheme: str = "ibug68"

    def copy(self) -> "LandmarkState":
        return LandmarkState(self.points.copy(), self.flags.copy(), self.provenance, self.scheme)


def state_of(row) -> LandmarkState | None:
    """LandmarkState of a store row (or None)."""
    if row is None:
        return None
    return LandmarkState(np.array(row.points, dtype=float), np.array(row.flags, dtype=np.uint8),
                         row.provenance, row.scheme)


class SetLandmarksCommand(QtGui.QUndoCommand):
    """Replace the user landmarks of (media, frame): ``before`` -> ``after`` (None deletes)."""

    def __init__(self, session, media_id: int, frame: int, before: LandmarkState | None,
                 after: LandmarkState | None, text: str):
        super().__init__(text)
        self.session, self.media_id, self.frame = session, int(media_id), int(frame)
        self.before = None if before is None else before.copy()
        self.after = None if after is None else after.copy()

    def _apply(self, state: LandmarkState | None) -> None:
        project = self.session.project
        if state is None:
            project.delete_landmarks(self.media_id, self.frame, kind="user")
        else:
            project.set_landmarks(self.media_id, self.frame, state.points, flags=state.flags,
                                  provenance=state.provenance, scheme=state.scheme)
        self.session.landmarksChanged.emit(self.media_id, self.frame)

    def redo(self) -> None:
        self._apply(self.after)

    def undo(self) -> None:
        self._apply(self.before)
