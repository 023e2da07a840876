"""Background frame loading: only the latest request counts.

A worker thread opens its own connection to the project (the store is single-threaded per
connection) and decodes the most recently requested frame; stale requests are dropped, so
holding an arrow key never queues up work.
"""
from __future__ import annotations

import threading

from PySide6 import QtCore

__all__ = ["FrameLoader"]


class FrameLoader(QtCore.QObject):
    """Load frames off the GUI thread.

    Signals
    -------
    frameReady(int, int, object) : (media id, frame index, (H, W, 3) uint8 array).
    failed(int, int, str) : the frame could not be read (message names the file).
    """

    frameReady = QtCore.Signal(int, int, object)
    failed = QtCore.Signal(int, int, str)

    def __init__(self, parent=None):
        super().__init__(parent)
        self._cond = threading.Condition()
        self._request = None
        self._directory = None
        self._stop = False
        self._thread = threading.Thread(target=self._run, name="frame-loader", daemon=True)
        self._thread.start()

    def set_project(self, directory) -> None:
        with self._cond:
            self._directory = directory
            self._request = None

    def request(self, media, index: int) -> None:
        """Ask for ``media``'s frame ``index``; replaces any request not started yet."""
        with self._cond:
            self._request = (media, int(index))
            self._cond.notify()

    def stop(self) -> None:
        with self._cond:
            self._stop = True
            self._cond.notify()
        self._thread.join(timeout=2)

    def _run(self) -> None:
        from core.store import Project

        project, opened_for = None, None
        while True:
            with self._cond:
                while self._request is None and not self._stop:
                    self._cond.wait()
                if self._stop:
                    break
                media, index = self._request
                self._request = None
                directory = self._directory
            try:
                if directory is None:
                    continue
                if opened_for != directory:
                    if project is not None:
                        project.close()
                    project, opened_for = Project.open(directory), directory
                img = project.read_frame(media, index)
            except Exception as exc:  # reported to the view, never a traceback in the GUI
                self.failed.emit(media.id, index, str(exc))
                continue
            self.frameReady.emit(media.id, index, img)  # the view drops it if it moved on
        if project is not None:
            project.close()
