"""Shared, typed session state of the workbench: the open project, media, frame and model.

Views never talk to each other: they read the session and redraw on its signals. Edits go
through ``session.undo_stack`` as QUndoCommands (``workbench.commands``), which persist to the
project store at once.
"""
from __future__ import annotations

import threading
from typing import Optional

import numpy as np
from PySide6 import QtCore, QtGui

__all__ = ["Session", "POLL_MS"]

#: how often the open project is polled for changes (its own jobs', other processes')
POLL_MS = 1000


class Session(QtCore.QObject):
    """The state every view shares.

    Signals
    -------
    projectChanged() : a project was opened or closed.
    mediaChanged(object) : the current media (``core.store.Media`` or None).
    frameChanged(int) : the current frame index of the current media.
    modelChanged(object) : the current ``core.model.FaceModel`` (or None).
    landmarksChanged(int, int) : landmarks of (media id, frame) were edited.
    dataChanged(frozenset) : the open project's content changed, by this window or another
        process (the command line): the kinds of :data:`core.store.changes.KINDS` that did
        (``model``, ``tracks``, ``codebook``, ``faces``, ``viewing_tests``, ``media``,
        ``landmarks``). Polled every :data:`POLL_MS` ms; :meth:`poll_changes` looks at once.
    status(str) : a message for the status bar.
    """

    projectChanged = QtCore.Signal()
    mediaChanged = QtCore.Signal(object)
    frameChanged = QtCore.Signal(int)
    modelChanged = QtCore.Signal(object)
    landmarksChanged = QtCore.Signal(int, int)
    dataChanged = QtCore.Signal(object)
    status = QtCore.Signal(str)

    def __init__(self, parent: Optional[QtCore.QObject] = None):
        super().__init__(parent)
        self.project = None
        self.media = None
        self.frame = 0
        self.model = None
        self.model_row = None
        self._fitter: tuple | None = None       # (model, AAMFitter) of the current model
        self._fitter_job: tuple | None = None   # (model, thread) building it
        self._fitter_lock = threading.Lock()
        self.undo_stack = QtGui.QUndoStack(self)
        self._watcher = None
        self._timer = QtCore.QTimer(self)
        self._timer.setInterval(POLL_MS)
        self._timer.timeout.connect(self.poll_changes)

    # --- project ------------------------------------------------------------------------
    def open_project(self, project) -> None:
        """Make ``project`` (a ``core.store.Project``) current; selects its first media."""
        if self.project is not None and self.project is not project:
            self.project.close()
        self.project = project
        self.undo_stack.clear()
        self._watch(project)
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
        self._watch(None)
        self.projectChanged.emit()
        self.set_media(None)
        self.set_model(None)

    # --- changes ------------------------------------------------------------------------
    def _watch(self, project) -> None:
        from core.store.changes import ChangeWatcher

        self._timer.stop()
        self._watcher = None
        if project is not None and hasattr(project, "_q"):
            self._watcher = ChangeWatcher(project)
            self._timer.start()

    def poll_changes(self) -> frozenset:
        """Look for changes now; emit :attr:`dataChanged` with the kinds that changed (and
        make a newer stored model current). Returns them."""
        w = self._watcher
        if w is None or self.project is None or w.project is not self.project:
            return frozenset()
        try:
            kinds = w.poll()
        except Exception as exc:                # a locked or vanished store: say so, go on
            self.status.emit(f"Cannot check the project for changes: {exc}")
            return frozenset()
        if not kinds:
            return kinds
        if "model" in kinds:
            self._newer_model()
        self.dataChanged.emit(kinds)
        return kinds

    def _newer_model(self) -> None:
        """A model stored since (by a job or the command line) becomes the current one."""
        models = self.project.models()
        latest = models[-1] if models else None
        current = getattr(self.model_row, "id", None)
        if latest is not None and (current is None or latest.id > current):
            try:
                self.set_model(self.project.load_model(latest), latest)
            except Exception as exc:
                self.status.emit(f"Cannot load the new model {latest.name}: {exc}")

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
        if model is not None:
            self._prepare_fitter(model)
        self.modelChanged.emit(model)

    # --- the interactive fitter ----------------------------------------------------------
    def fitter(self):
        """The current model's default :class:`core.fitting.AAMFitter` (project-out, two
        levels, grey), shared by the views (the Annotate view's F, the Track view's re-fit).
        It is built in a background thread as soon as the model is current, with one fit on a
        blank frame so that its compiled kernels are loaded too: the first F does not wait
        ~0.5 s for either. None without a model."""
        model = self.model
        if model is None:
            return None
        with self._fitter_lock:
            done, job = self._fitter, self._fitter_job
        if done is not None and done[0] is model:
            return done[1]
        if job is not None and job[0] is model:
            job[1].join()
            with self._fitter_lock:
                done = self._fitter
            if done is not None and done[0] is model:
                return done[1]
        fitter = _build_fitter(model)
        with self._fitter_lock:
            self._fitter = (model, fitter)
        return fitter

    def _prepare_fitter(self, model) -> None:
        def build():
            try:
                f = _build_fitter(model, warm=True)
            except Exception:              # noqa: BLE001 -- built again (and raised) on use
                return
            with self._fitter_lock:
                if self._fitter is None or self._fitter[0] is not model:
                    self._fitter = (model, f)

        t = threading.Thread(target=build, name="fitter-warm", daemon=True)
        with self._fitter_lock:
            self._fitter_job = (model, t)
        t.start()

    def wait_for_background(self) -> None:
        """Join the fitter's background build (the window's close waits for it)."""
        with self._fitter_lock:
            job = self._fitter_job
        if job is not None:
            job[1].join()


def _build_fitter(model, warm: bool = False):
    """``AAMFitter(model)``; with ``warm``, one fit of the mean shape on a blank frame (with and
    without a fixed point) loads its compiled kernels from the disk cache."""
    from core.fitting import AAMFitter

    fitter = AAMFitter(model)
    if warm:
        shape = np.asarray(model.reference.apply(model.shape.mean_shape), float)
        shape = shape - shape.min(axis=0) + 8.0          # the mean face, reference size
        h, w = (np.ceil(shape.max(axis=0)) + 9).astype(int)[::-1]
        frame = np.full((h, w, 3), 128, np.uint8)
        fitter.fit(frame, shape, max_iters=2)
        fixed = np.zeros(len(shape), bool)
        fixed[0] = True
        fitter.fit(frame, shape, fixed=(fixed, shape), max_iters=2)
    return fitter
