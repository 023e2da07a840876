"""Long work off the GUI thread: a QThread running ``fn(progress, cancel)``.

``fn`` gets a ``progress(fraction, message)`` callback and a ``cancel()`` predicate (the
``core.media.progress`` convention); raising ``core.media.Cancelled`` ends it quietly. Its result
or a one-line error message comes back through signals, never a traceback in the GUI.
"""
from __future__ import annotations

import threading
from typing import Any, Callable

from PySide6 import QtCore, QtWidgets

from core.media import Cancelled

__all__ = ["Job", "JobBar", "error_text"]


def error_text(exc: BaseException) -> str:
    """A one-line message for the user (no traceback): the message of the errors that carry
    one for people (ValueError, OSError, RuntimeError and their kin), else the type too."""
    if isinstance(exc, (ValueError, OSError, RuntimeError)) and str(exc):
        return str(exc)
    return f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__


class Job(QtCore.QThread):
    progress = QtCore.Signal(float, str)
    succeeded = QtCore.Signal(object)
    failed = QtCore.Signal(str)
    cancelled = QtCore.Signal()

    def __init__(self, fn: Callable[[Callable, Callable], Any], parent=None):
        super().__init__(parent)
        self.fn = fn
        self._cancel = threading.Event()

    def cancel(self) -> None:
        self._cancel.set()

    def run(self) -> None:
        try:
            result = self.fn(lambda f, m="": self.progress.emit(float(f), m), self._cancel.is_set)
        except Cancelled:
            self.cancelled.emit()
        except Exception as exc:  # reported to the user as one line
            self.failed.emit(error_text(exc))
        else:
            if self._cancel.is_set():
                self.cancelled.emit()
            else:
                self.succeeded.emit(result)


class JobBar(QtWidgets.QWidget):
    """A progress bar with a Cancel button for one :class:`Job` at a time."""

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.bar = QtWidgets.QProgressBar()
        self.bar.setRange(0, 1000)
        self.bar.setFormat("idle")
        self.cancel_button = QtWidgets.QPushButton("Cancel")
        self.cancel_button.setEnabled(False)
        lay.addWidget(self.bar, 1)
        lay.addWidget(self.cancel_button)
        self.job: Job | None = None
        self.cancel_button.clicked.connect(self._cancel)   # once: cancels the running job

    def _cancel(self) -> None:
        if self.busy():
            self.job.cancel()

    def run(self, job: Job) -> Job:
        self.job = job
        self.cancel_button.setEnabled(True)
        job.progress.connect(self._on_progress)
        job.finished.connect(self._done)
        self.bar.setValue(0)
        self.bar.setFormat("%p% starting")
        job.start()
        return job

    def busy(self) -> bool:
        return self.job is not None and self.job.isRunning()

    def _on_progress(self, f: float, message: str) -> None:
        self.bar.setValue(int(f * 1000))
        self.bar.setFormat(f"%p% {message}")

    def _done(self) -> None:
        self.cancel_button.setEnabled(False)
        self.bar.setFormat("done" if self.bar.value() >= 1000 else "stopped")

    def shutdown(self, timeout_ms: int = 10000) -> None:
        if self.busy():
            self.job.cancel()
            self.job.wait(timeout_ms)
