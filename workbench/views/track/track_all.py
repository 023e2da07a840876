"""Track all...: many recordings tracked in the background with the command line's worker
processes (:func:`core.tracking.run_batch`), progress per clip, Cancel.

The dialog lists the recordings of the current model's talkers with what is true of each
track (:func:`core.store.provenance.track_states`: tracked by the current model, partly,
stale: by an older model, not tracked), checked by a choice (every recording, the stale and
untracked ones, the ones the caller selected) or by hand. Track runs them; each row shows its
clip's progress as its chunks are stored; Cancel stops after the running chunks, keeping every
stored chunk (the next run resumes from them).
"""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from workbench.jobs import Job, JobBar
from workbench.table_fit import fit_columns

__all__ = ["TrackAllDialog", "COLUMNS"]

COLUMNS = ("Recording", "Track", "Progress")
_CHECKED, _UNCHECKED = QtCore.Qt.CheckState.Checked, QtCore.Qt.CheckState.Unchecked


class TrackAllDialog(QtWidgets.QDialog):
    """Track every / every stale / every selected recording of ``session.project``.

    Signals
    -------
    tracked(object) : the :func:`core.tracking.run_batch` summary of a finished run.
    chunk(str, int, int, str) : a chunk ended (media, start, stop, error or ""); emitted from
        the job's thread, delivered in the GUI thread.
    """

    tracked = QtCore.Signal(object)
    chunk = QtCore.Signal(str, int, int, str)

    def __init__(self, session, selected=(), workers: int = 2, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Track all")
        self.resize(720, 480)
        self.session, self.selected = session, [str(n) for n in selected]
        self.states: dict = {}
        self.frames_done: dict[str, int] = {}   # not `done`: QDialog.done is virtual
        lay = QtWidgets.QVBoxLayout(self)
        row = QtWidgets.QHBoxLayout()
        for text, which in (("Every recording", "all"), ("Stale and untracked", "stale"),
                            ("Selected", "selected")):
            b = QtWidgets.QPushButton(text)
            b.clicked.connect(lambda _c=False, w=which: self.choose(w))
            row.addWidget(b)
            setattr(self, f"{which}_button", b)
        row.addStretch(1)
        row.addWidget(QtWidgets.QLabel("Worker processes:"))
        self.workers = QtWidgets.QSpinBox()
        self.workers.setRange(1, 16)
        self.workers.setValue(int(workers))
        row.addWidget(self.workers)
        lay.addLayout(row)
        self.table = QtWidgets.QTableWidget(0, len(COLUMNS))
        self.table.setHorizontalHeaderLabels(COLUMNS)
        self.table.horizontalHeader().setStretchLastSection(True)
        self.table.setEditTriggers(QtWidgets.QAbstractItemView.EditTrigger.NoEditTriggers)
        self.table.setWordWrap(False)           # one line a row; long texts elide, tooltips
        lay.addWidget(self.table, 1)
        self.summary = QtWidgets.QLabel("")
        self.summary.setWordWrap(True)
        lay.addWidget(self.summary)
        self.jobs = JobBar()
        lay.addWidget(self.jobs)
        buttons = QtWidgets.QDialogButtonBox()
        self.track_button = buttons.addButton("Track",
                                              QtWidgets.QDialogButtonBox.ButtonRole.AcceptRole)
        self.close_button = buttons.addButton(QtWidgets.QDialogButtonBox.StandardButton.Close)
        self.track_button.clicked.connect(self.start)
        self.close_button.clicked.connect(self.reject)
        lay.addWidget(buttons)
        self.chunk.connect(self._on_chunk)
        self.refresh()
        self.choose("selected" if self.selected else "stale")

    # --- the list ---------------------------------------------------------------------
    def _model_id(self) -> int | None:
        row = self.session.model_row
        if row is not None:
            return row.id
        p = self.session.project
        models = p.models() if p is not None else []
        return models[-1].id if models else None

    def refresh(self) -> None:
        """The recordings and their track states against the current model."""
        from core.shape.dataset import media_source
        from core.store.provenance import track_states

        p, mid = self.session.project, self._model_id()
        self.table.setRowCount(0)
        if p is None or mid is None:
            self.summary.setText("Tracking needs a model: train one in the Model view.")
            self.track_button.setEnabled(False)
            return
        talkers = {m.attributes.get("source") for m in p.media() if p.annotated_frames(m.id)
                   .size} or None
        media = [m for m in p.media() if talkers is None or media_source(m) in talkers]
        self.states = track_states(p, mid, media)
        self.n_frames = {m.name: m.n_frames for m in media}
        self.table.setRowCount(len(media))
        for i, m in enumerate(media):
            it = QtWidgets.QTableWidgetItem(m.name)
            it.setFlags(it.flags() | QtCore.Qt.ItemFlag.ItemIsUserCheckable)
            it.setCheckState(_UNCHECKED)
            self.table.setItem(i, 0, it)
            state = QtWidgets.QTableWidgetItem(self.states[m.name].describe())
            state.setToolTip(state.text())
            self.table.setItem(i, 1, state)
            self.table.setItem(i, 2, QtWidgets.QTableWidgetItem(""))
        fit_columns(self.table, cap=420)
        stale = sum(s.state != "current" for s in self.states.values())
        self.summary.setText(f"{len(media)} recordings, {stale} not tracked by the current "
                             f"model (id {mid}).")
        self.track_button.setEnabled(bool(media))

    def choose(self, which: str) -> None:
        """Check ``all``, the ``stale`` (stale, partly or not tracked) or the ``selected``."""
        for i in range(self.table.rowCount()):
            name = self.table.item(i, 0).text()
            on = (which == "all" or (which == "stale" and self.states[name].state != "current")
                  or (which == "selected" and name in self.selected))
            self.table.item(i, 0).setCheckState(_CHECKED if on else _UNCHECKED)

    def checked(self) -> list[str]:
        return [self.table.item(i, 0).text() for i in range(self.table.rowCount())
                if self.table.item(i, 0).checkState() == _CHECKED]

    def _row(self, name: str) -> int:
        for i in range(self.table.rowCount()):
            if self.table.item(i, 0).text() == name:
                return i
        return -1

    # --- tracking ---------------------------------------------------------------------
    def start(self) -> Job | None:
        """Track the checked recordings in the background; :attr:`tracked` when done."""
        p, names, mid = self.session.project, self.checked(), self._model_id()
        if p is None or not names or mid is None or self.jobs.busy():
            return None
        from core.tracking import run_batch

        directory, workers = str(p.directory), self.workers.value()
        self.frames_done = {n: 0 for n in names}
        for n in names:
            self.table.item(self._row(n), 2).setText("waiting")
        emit = self.chunk.emit

        def run(progress, cancel):
            return run_batch(directory, media=names, model=mid, workers=workers,
                             force=False, progress=progress, cancel=cancel,
                             on_chunk=lambda m, a, b, e: emit(m, int(a), int(b), e))

        job = Job(run, self)
        job.succeeded.connect(self._finished)
        job.failed.connect(lambda m: self.summary.setText(f"Tracking failed: {m}"))
        job.cancelled.connect(self._cancelled)
        self.track_button.setEnabled(False)
        self.summary.setText(f"Tracking {len(names)} recordings with model id {mid} "
                             f"({workers} worker processes)...")
        return self.jobs.run(job)

    def _on_chunk(self, media: str, start: int, stop: int, error: str) -> None:
        i = self._row(media)
        if i < 0:
            return
        if error:
            self.table.item(i, 2).setText(f"failed: {error}")
            return
        self.frames_done[media] = self.frames_done.get(media, 0) + stop - start
        n = self.n_frames.get(media, 0)
        st = self.states.get(media)
        todo = n - (st.frames if st is not None and st.state == "partial" else 0)
        k = self.frames_done[media]
        self.table.item(i, 2).setText("done" if k >= todo else f"{k} of {todo} frames")

    def _finished(self, summary) -> None:
        t = summary["totals"]
        failed = f", {t['media_failed']} failed" if t["media_failed"] else ""
        self.track_button.setEnabled(True)
        self.refresh_states()
        self.summary.setText(f"Tracked {t['frames']} frames of {t['media_tracked']} recordings "
                             f"in {t['wall_seconds']:.1f} s ({t['media_skipped']} already "
                             f"tracked{failed}).")
        self.tracked.emit(summary)

    def _cancelled(self) -> None:
        self.track_button.setEnabled(True)
        self.refresh_states()
        self.summary.setText("Tracking cancelled: every stored chunk is kept; Track resumes "
                             "from them.")

    def refresh_states(self) -> None:
        """Update the Track column (after a run) without touching the checks or progress."""
        from core.store.provenance import track_states

        p, mid = self.session.project, self._model_id()
        if p is None or mid is None:
            return
        self.states = track_states(p, mid, list(self.states))
        for name, st in self.states.items():
            self.table.item(self._row(name), 1).setText(st.describe())
            self.table.item(self._row(name), 1).setToolTip(st.describe())
        fit_columns(self.table, cap=420)        # the new texts whole, not wrapped and cut

    def done(self, result: int) -> None:
        """Closed while tracking: the run goes on in the background (Cancel stops it) and the
        dialog is deleted only when its thread has ended (deleting a running QThread
        aborts the program)."""
        job = self.jobs.job
        if self.jobs.busy() and self.testAttribute(QtCore.Qt.WidgetAttribute.WA_DeleteOnClose):
            self.setAttribute(QtCore.Qt.WidgetAttribute.WA_DeleteOnClose, False)
            job.finished.connect(self.deleteLater)
        super().done(result)

    def shutdown(self, timeout_ms: int = 10000) -> None:
        self.jobs.shutdown(timeout_ms)
