"""Building the synthesis codebook in the background for the Codebook view.

:func:`build_job` makes the :class:`~workbench.jobs.Job` that runs
:func:`core.synthesis.build_codebook` and saves the result atomically; :class:`CodebookBuilder`
runs one such job at a time and reports it through typed signals, which
:class:`~workbench.views.codebook.view.CodebookView` wires to its controls and its state.
"""
from __future__ import annotations

import time
from pathlib import Path

from PySide6 import QtCore

from core.media import Reporter
from workbench.jobs import Job

__all__ = ["build_job", "CodebookBuilder", "CODEBOOK_FILE"]

CODEBOOK_FILE = "codebook.npz"


def build_job(directory, out_name: str = "codebook.npz", build=None, parent=None,
              talker: str | None = None) -> Job:
    """A :class:`~workbench.jobs.Job` (not started): ``build(directory)`` (default
    ``core.synthesis.build_project_codebook``: a sample's manifest, or ``talker``'s tracked
    recordings in the project store) then ``save(directory / out_name)`` (atomic); it
    succeeds with ``(codebook, path)``."""
    directory = Path(directory)
    out = directory / out_name

    def work(progress, cancel):
        from core.synthesis import build_project_codebook

        rep = Reporter(progress, cancel)
        if build is not None:
            cb = build(directory, progress=rep.sub(0.0, 0.97).step, cancel=cancel)
        else:
            cb = build_project_codebook(directory, talker=talker,
                                        progress=rep.sub(0.0, 0.97).step, cancel=cancel)
        rep.step(0.97, f"saving {out.name}")
        cb.save(out)
        return cb, str(out)

    return Job(work, parent)


class CodebookBuilder(QtCore.QObject):
    """Builds ``DIRECTORY/codebook.npz`` in the background, one build at a time.

    Parameters
    ----------
    build : optional callable ``(directory, progress=, cancel=) -> Codebook`` used instead of
        :func:`core.synthesis.build_codebook` (tests, other settings).

    Signals
    -------
    progress(float, str).
    built(object codebook, str path, str report) : saved; ``report`` says how long it took and
        what is in it.
    failed(str), cancelled() : nothing was written.
    finished() : after one of the three; :meth:`is_running` is False from here.
    """

    progress = QtCore.Signal(float, str)
    built = QtCore.Signal(object, str, str)
    failed = QtCore.Signal(str)
    cancelled = QtCore.Signal()
    finished = QtCore.Signal()

    def __init__(self, parent=None, build=None):
        super().__init__(parent)
        self._build_fn = build
        self.thread: Job | None = None
        self.directory: Path | None = None     # of the running (or last) build
        self._t0 = 0.0

    def is_running(self) -> bool:
        return self.thread is not None

    def start(self, directory, talker: str | None = None) -> bool:
        """Start building ``directory``'s codebook (of ``talker``'s recordings, or the
        sample's); False if a build is running."""
        if self.thread is not None:
            return False
        self.directory = Path(directory)
        self.thread = build_job(self.directory, CODEBOOK_FILE, self._build_fn, self, talker)
        self.thread.progress.connect(self.progress)
        self.thread.succeeded.connect(lambda result: self._on_built(*result))
        self.thread.failed.connect(self.failed)
        self.thread.cancelled.connect(self.cancelled)
        self.thread.finished.connect(self._thread_done)
        self._t0 = time.perf_counter()
        self.thread.start()
        return True

    def cancel(self) -> bool:
        """Ask the running build to stop; False if none is running."""
        if self.thread is None:
            return False
        self.thread.cancel()
        return True

    def _on_built(self, codebook, path: str) -> None:
        s = codebook.summary()
        self.built.emit(codebook, path,
                        f"Built {path} in {time.perf_counter() - self._t0:.1f} s: "
                        f"{s['sentences']} sentences, {s['observations']} observations, "
                        f"{s['phonemes']} phonemes")

    def _thread_done(self) -> None:
        if self.thread is not None:
            self.thread.wait()
            self.thread.deleteLater()
        self.thread = None
        self.finished.emit()

    def shutdown(self, timeout_ms: int = 15000) -> None:
        """Cancel a running build and wait for its thread (before the window closes)."""
        if self.thread is not None:
            self.thread.cancel()
            self.thread.wait(timeout_ms)
