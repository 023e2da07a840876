"""Shared, typed session state of the workbench: the open project, media, frame and model.

Views never talk to each other: they read the session and redraw on its signals. Edits go
through ``session.undo_stack`` as QUndoCommands (``workbench.commands``), which persist to the
project store at once.
"""
from __future__ import annotations

from typing import Optional

import numpy as np
from PySide6 import QtCore, QtGui

__all__ = ["Session"]


class Session(QtCore.QObject):
    """The state every view shares.

    Signals
    -------
    projectChanged() : a project was opened or closed.
    mediaChanged(object) : the current media (``core.store.Media`` or None).
    frameChanged(int) : the current frame index of the current media.
    modelChanged(object) : the current ``core.model.FaceModel`` (or None).
    landmarksChanged(int, int) : landmarks of (media id, frame) were edited.
    status(str) : a message for the status bar.
    """

    projectChanged = QtCore.Signal()
    mediaChanged = QtCore.Signal(object)
    frameChanged = QtCore.Signal(int)
    modelChanged = QtCore.Signal(object)
    landmarksChanged = QtCore.Signal(int, int)
    status = QtCore.Signal(str)

    def __init__(self, parent: Optional[QtCore.QObject] = None):
        super().__init__(parent)
        self.project = None
        self.media = None
        self.frame = 0
        self.model = None
        self.model_row = None
        self.undo_stack = QtGui.QUndoStack(self)

    # --- project ------------------------------------------------------------------------
    def open_project(self, project) -> None:
        """Make ``project`` (a ``core.store.Project``) current; selects its first media."""
        if self.project is not None and self.project is not project:
            self.project.close()
        self.project = project
        self.undo_stack.clear()
        self.projectChanged.emit()
        media = project.media() if project is not None else []
        self.set_media(media[0] if media else None)
        models = project.models() if project is not None else []
        if models:
            self.set_model(project.load_model(models[-1]), models[-1])
        else:
            self.set_model(None)

    def close_project(self) -> None:
        if self.project is not None:
            self.project.close()
        self.project = None
        self.undo_stack.clear()
        self.projectChanged.emit()
        self.set_media(None)
        self.set_model(None)

    # --- media and frame ----------------------------------------------------------------
    def set_media(self, media) -> None:
        self.media = media
        self.frame = 0
        self.mediaChanged.emit(media)
        self.frameChanged.emit(0)

    def set_frame(self, index: int) -> None:
        if self.media is None:
            return
        index = int(np.clip(index, 0, max(self.media.n_frames - 1, 0)))
        if index != self.frame:
            self.frame = index
            self.frameChanged.emit(index)

    # --- model --------------------------------------------------------------------------
    def set_model(self, model, row=None) -> None:
        self.model = model
        self.model_row = row
        self.modelChanged.emit(model)
