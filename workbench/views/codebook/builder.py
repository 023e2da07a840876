"""Building the synthesis codebook in the background for the Codebook view.

:func:`build_job` makes the :class:`~workbench.jobs.Job` that runs
:func:`core.codebook.build_codebook` and saves the result atomically;
:class:`CodebookBuildMixin` holds :class:`~workbench.views.codebook_view.CodebookView`'s
Build / Cancel handling (starting the job, progress, success, failure, cancellation, shutdown).
The mixin defines no state or signals of its own: it uses the view's (``thread``, ``session``,
the buttons, the progress bar, the ``build*`` signals).
"""
from __future__ import annotations

import time
from pathlib import Path

from core.media import Reporter
from workbench.jobs import Job, error_text

__all__ = ["build_job", "CodebookBuildMixin", "CODEBOOK_FILE"]

CODEBOOK_FILE = "codebook.npz"


def build_job(directory, out_name: str = "codebook.npz", build=None, parent=None) -> Job:
    """A :class:`~workbench.jobs.Job` (not started): ``build(directory)`` (default
    ``core.codebook.build_codebook``) then ``save(directory / out_name)`` (atomic); it
    succeeds with ``(codebook, path)``."""
    directory = Path(directory)
    out = directory / out_name

    def work(progress, cancel):
        from core.synthesis import build_codebook

        rep = Reporter(progress, cancel)
        cb = (build or build_codebook)(directory, progress=rep.sub(0.0, 0.97).step, cancel=cancel)
        rep.step(0.97, f"saving {out.name}")
        cb.save(out)
        return cb, str(out)

    return Job(work, parent)


class CodebookBuildMixin:
    """The Build / Cancel methods of :class:`~workbench.views.codebook_view.CodebookView`."""

    def start_build(self) -> bool:
        """Build ``PROJECT/codebook.npz`` in the background; False (with a message) if it
        cannot start. The view shows the new codebook when done."""
        if self.thread is not None:
            return False
        project = self.session.project
        if project is None:
            self._say("Open a project first: the codebook is built from its sample folder")
            return False
        self._build_dir = Path(project.directory)
        self.thread = build_job(self._build_dir, CODEBOOK_FILE, self._build_fn, self)
        self.thread.progress.connect(self._on_progress)
        self.thread.succeeded.connect(lambda result: self._on_built(*result))
        self.thread.failed.connect(self._on_failed)
        self.thread.cancelled.connect(self._on_cancelled)
        self.thread.finished.connect(self._thread_done)
        self.build_button.setEnabled(False)
        self.cancel_button.setEnabled(True)
        self.progress_bar.setValue(0)
        self._t0 = time.perf_counter()
        self._say(f"Building the codebook of {self._build_dir.name}...")
        self.thread.start()
        self.buildStarted.emit()
        return True

    def cancel_build(self) -> None:
        if self.thread is not None:
            self.thread.cancel()
            self._say("Cancelling the codebook build...")

    def is_building(self) -> bool:
        return self.thread is not None

    def _on_progress(self, fraction: float, message: str) -> None:
        self.progress_bar.setValue(int(round(100 * fraction)))
        self.status_label.setText(message)
        self.buildProgress.emit(fraction, message)

    def _on_built(self, codebook, path: str) -> None:
        self.progress_bar.setValue(100)
        project = self.session.project
        here = project is not None and Path(project.directory) == self._build_dir
        s = codebook.summary()
        text = (f"Built {path} in {time.perf_counter() - self._t0:.1f} s: {s['sentences']} "
                f"sentences, {s['observations']} observations, {s['phonemes']} phonemes")
        if here:
            try:
                self.set_codebook(codebook, path=path)
            except Exception as exc:
                self.set_codebook(None, f"Built {path}, but cannot show it: {error_text(exc)}")
        self._say(text)
        self.buildFinished.emit(codebook)

    def _on_failed(self, message: str) -> None:
        self.progress_bar.setValue(0)
        self._say(f"Building the codebook failed: {message}")
        if self.codebook is None:
            self.message.setText(f"Building the codebook failed:\n{message}")
        self.buildFailed.emit(message)

    def _on_cancelled(self) -> None:
        self.progress_bar.setValue(0)
        self._say("Codebook build cancelled; nothing was written")
        self.buildCancelled.emit()

    def _thread_done(self) -> None:
        if self.thread is not None:
            self.thread.wait()
            self.thread.deleteLater()
        self.thread = None
        self.build_button.setEnabled(self.session.project is not None)
        self.cancel_button.setEnabled(False)

    def shutdown(self, timeout_ms: int = 15000) -> None:
        """Cancel a running build and wait for its thread (before the window closes)."""
        if self.thread is not None:
            self.thread.cancel()
            self.thread.wait(timeout_ms)
