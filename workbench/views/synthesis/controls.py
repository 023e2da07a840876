"""Control strips of the Synthesis view: the message bar (:class:`MessageBar`) and
the Synthesise button with the job bar that runs one background job at a time, a synthesis or
an export (:class:`RunBar`).

They own their widgets and emit signals; the state (codebook, model, utterance) lives in
:class:`workbench.views.synthesis.view.SynthView`, which wires them.
"""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from workbench.jobs import Job, JobBar

__all__ = ["MessageBar", "RunBar"]


class MessageBar(QtWidgets.QWidget):
    """Why synthesis cannot start (or a warning), selectable, on a pale red band (no Reload:
    the view follows the project's changes, ``Session.dataChanged``)."""

    def __init__(self, text: str = "", parent=None):
        super().__init__(parent)
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.message = QtWidgets.QLabel(text, wordWrap=True)
        self.message.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
        self.message.setStyleSheet("padding: 6px; background: #fde8e4; color: #7a1a0a;")
        lay.addWidget(self.message, 1)

    def show_message(self, text: str) -> None:
        """Show ``text``; an empty text hides the band."""
        self.message.setText(text)
        self.message.setVisible(bool(text))


class RunBar(QtWidgets.QWidget):
    """Synthesise, and a :class:`~workbench.jobs.JobBar` (progress, Cancel) for the one
    background :class:`~workbench.jobs.Job` that may run at a time; ``kind`` names it
    ("synthesis", "mp4", "png", "csv").

    Signals
    -------
    synthesiseClicked().
    started(str kind) : a job was made (not yet running); :meth:`busy` is True from here...
    progressed(str kind, float, str), succeeded(str kind, object result),
    failed(str kind, str message), cancelled(str kind) : the job's own signals;
    finished(str kind) : ...to here (the job is gone, :meth:`busy` is False).
    """

    synthesiseClicked = QtCore.Signal()
    started = QtCore.Signal(str)
    progressed = QtCore.Signal(str, float, str)
    succeeded = QtCore.Signal(str, object)
    failed = QtCore.Signal(str, str)
    cancelled = QtCore.Signal(str)
    finished = QtCore.Signal(str)

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.synth_button = QtWidgets.QPushButton("Synthesise")
        self.synth_button.setToolTip("Unit selection, smoothing and rendering in the background")
        self.synth_button.clicked.connect(self.synthesiseClicked)
        self.job_bar = JobBar()
        lay.addWidget(self.synth_button)
        lay.addWidget(self.job_bar, 1)
        self.job: Job | None = None
        self.kind = ""

    def busy(self) -> bool:
        return self.job is not None

    def running_kind(self) -> str:
        """The kind of the job running, "" when none is."""
        return self.kind if self.job is not None else ""

    def start(self, kind: str, fn) -> Job:
        """Run ``fn(progress, cancel)`` in the background as a job of ``kind``."""
        self.kind = kind
        job = Job(fn, self)
        job.progress.connect(self._job_progress)
        job.succeeded.connect(self._job_succeeded)
        job.failed.connect(self._job_failed)
        job.cancelled.connect(self._job_cancelled)
        job.finished.connect(self._job_finished)
        self.job = job
        self.started.emit(kind)
        self.job_bar.run(job)
        return job

    def cancel(self) -> None:
        if self.job is not None:
            self.job.cancel()

    def _job_progress(self, fraction: float, message: str) -> None:
        self.progressed.emit(self.kind, fraction, message)

    def _job_succeeded(self, result) -> None:
        self.succeeded.emit(self.kind, result)

    def _job_failed(self, message: str) -> None:
        self.failed.emit(self.kind, message)

    def _job_cancelled(self) -> None:
        self.cancelled.emit(self.kind)

    def _job_finished(self) -> None:
        job, self.job = self.job, None
        if self.job_bar.job is job:
            self.job_bar.job = None     # the bar must not touch the deleted job later
        if job is not None:
            job.wait()
            job.deleteLater()
        self.finished.emit(self.kind)

    def shutdown(self, timeout_ms: int = 15000) -> None:
        """Cancel a running job and wait for it."""
        if self.job is not None:
            self.job.cancel()
            self.job.wait(timeout_ms)
