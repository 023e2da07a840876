"""Training a FaceModel off the GUI thread, and the panel that drives it.

:func:`train` gathers the training data (a project's user landmark sets, i.e. manual and
corrected ones, with their frames; or any ``training_data() -> (images, shapes, names)``
callable), converts the shapes to the chosen scheme and runs :meth:`FaceModel.train`, reporting
progress and honouring cancellation through ``core.media.progress``; :func:`train_job` runs it
as a :class:`workbench.jobs.Job` (``progress``, then exactly one of
``succeeded((model, note))``, ``failed`` or ``cancelled``), never touching the GUI.

A project store connection belongs to the thread that opened it (sqlite3), so the job opens
its own (``project.reopen()``) and closes it when done; the trained model is stored by the GUI
thread (``project.add_model``) on ``succeeded``. :class:`TrainPanel` is the settings / Train /
Cancel / progress strip that drives it, for the Model view
(:class:`workbench.views.model.view.ModelView`) and the Track view's "Retrain && re-track".
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Optional

from PySide6 import QtCore, QtWidgets

from core.media import Reporter
from core.model import FaceModel, ModelError
from core.shape import get_scheme, project_training_data, to_scheme
from workbench.jobs import Job, error_text

__all__ = ["TrainSettings", "train", "train_job", "TrainPanel", "show_error"]

TrainingData = Callable[[], tuple]


@dataclass
class TrainSettings:
    """What to train: ``scheme`` name (``ibug68``/``mouth38``), variance fraction kept by both
    PCAs, optional mode caps (None = no cap)."""

    scheme: str = "ibug68"
    variance: float = 0.95
    max_shape_modes: Optional[int] = None
    max_appearance_modes: Optional[int] = None


def train(settings: TrainSettings, project=None, training_data: Optional[TrainingData] = None,
          source: str | None = "auto", progress=None, cancel=None) -> tuple[FaceModel, str]:
    """Train a FaceModel; returns ``(model, note)`` (note: frames used and skipped).

    Parameters
    ----------
    settings : TrainSettings.
    project : the ``core.store.Project`` to read the user landmark sets from, or None when
        ``training_data`` is given; read through its own connection (``project.reopen()``,
        closed when done) when the project has one, so this may run in any thread.
    training_data : optional callable ``() -> (images, shapes, names)``; shapes in the chosen
        scheme or its source scheme (e.g. iBUG-68 shapes for ``mouth38``).
    source : which talker's frames (``core.shape.project_training_data``).
    progress, cancel : ``core.media.progress`` callbacks.
    """
    rep = Reporter(progress, cancel)
    s = settings
    scheme = get_scheme(s.scheme)
    skipped: dict = {}
    rep.step(0.0, "gathering annotated frames")
    if training_data is not None:
        images, raw, names = training_data()[:3]
        shapes = []
        for i, pts in enumerate(raw):
            conv = to_scheme(pts, None, scheme)
            if conv is None:
                who = names[i] if names is not None and i < len(names) else f"shape {i}"
                raise ModelError(f"{who}: {len(pts)} points do not fit scheme "
                                 f"{scheme.name} ({scheme.n_points} points)")
            shapes.append(conv)
    else:
        if project is None:
            raise ModelError("no project open: training needs its annotated frames")
        own = hasattr(project, "reopen")
        conn = project.reopen() if own else project
        try:
            images, shapes, names, skipped = project_training_data(
                conn, scheme, rep.sub(0.0, 0.3), source=source)
        finally:
            if own:
                conn.close()
    if len(shapes) < 2:
        extra = "".join(f"; {n} skipped ({why})" for why, n in skipped.items())
        raise ModelError(f"{len(shapes)} complete {scheme.name} annotated frame(s){extra}: "
                         "annotate at least 2 frames (more is better) and train again")
    model = FaceModel.train(images, shapes, scheme=scheme, shape_variance=s.variance,
                            appearance_variance=s.variance,
                            max_shape_modes=s.max_shape_modes,
                            max_appearance_modes=s.max_appearance_modes, names=list(names),
                            progress=rep.sub(0.3, 1.0).step, cancel=cancel,
                            provenance={"source": "workbench model view", "skipped": skipped})
    media = sorted({str(n).rsplit(":", 1)[0] for n in names if ":" in str(n)})
    where = ""
    if media:
        shown = ", ".join(media[:4]) + (f" and {len(media) - 4} more" if len(media) > 4 else "")
        talker = f" of talker {source}" if source not in (None, "auto") else ""
        where = f" from {len(media)} media{talker} ({shown})"
    note = f"{len(shapes)} frames{where}" + "".join(f", {n} skipped ({w})"
                                                    for w, n in skipped.items())
    return model, note


def train_job(settings: TrainSettings, project=None, training_data: Optional[TrainingData] = None,
              source: str | None = "auto", parent=None) -> Job:
    """:func:`train` as a background :class:`~workbench.jobs.Job` (not started)."""
    return Job(lambda progress, cancel: train(settings, project, training_data, source,
                                              progress, cancel), parent)


def show_error(widget: QtWidgets.QWidget, session, text: str, dialog: bool = True) -> None:
    """An error for the user: the session's status bar and, unless ``dialog`` is False, a
    non-blocking message box (never a traceback)."""
    session.status.emit(text)
    if dialog:
        box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Icon.Warning, "Model", text,
                                    parent=widget)
        box.setAttribute(QtCore.Qt.WidgetAttribute.WA_DeleteOnClose)
        box.open()


class TrainPanel(QtWidgets.QGroupBox):
    """Training settings, Train / Cancel, a progress bar and a status line.

    On success the model is stored in the session's project (``project.add_model``, under a
    unique name) and made current (``session.set_model(model, row)``). Signals: ``started()``,
    ``progressed(float, str)``, ``finished_model(object)``, ``failed(str)``, ``cancelled()``.
    """

    started = QtCore.Signal()
    progressed = QtCore.Signal(float, str)
    finished_model = QtCore.Signal(object)
    failed = QtCore.Signal(str)
    cancelled = QtCore.Signal()

    def __init__(self, session, training_data: Optional[TrainingData] = None, parent=None):
        super().__init__("Train from the project's placed, corrected and accepted landmarks",
                         parent)
        self.session = session
        self.training_data = training_data
        self.show_dialogs = True
        self.thread: Job | None = None
        self._t0, self._project = 0.0, None
        app = QtWidgets.QApplication.instance()
        if app is not None:
            app.aboutToQuit.connect(self.shutdown)
        self.setSizePolicy(QtWidgets.QSizePolicy.Policy.Preferred,
                           QtWidgets.QSizePolicy.Policy.Maximum)
        h = QtWidgets.QHBoxLayout(self)
        self.scheme_combo = QtWidgets.QComboBox()
        self.scheme_combo.addItems(["ibug68", "mouth38"])
        self.scheme_combo.setToolTip("mouth38 takes the mouth-region subset of iBUG-68 points")
        self.variance_spin = QtWidgets.QDoubleSpinBox(decimals=3, minimum=0.5, maximum=1.0,
                                                      singleStep=0.01, value=0.95)
        self.variance_spin.setToolTip("fraction of the variance kept by each PCA")
        self.max_shape_spin = QtWidgets.QSpinBox(minimum=0, maximum=500, value=0)
        self.max_app_spin = QtWidgets.QSpinBox(minimum=0, maximum=500, value=0)
        for s in (self.max_shape_spin, self.max_app_spin):
            s.setSpecialValueText("no cap")
        self.train_button = QtWidgets.QPushButton("Train")
        self.train_button.clicked.connect(lambda: self.start())
        self.cancel_button = QtWidgets.QPushButton("Cancel")
        self.cancel_button.setEnabled(False)
        self.cancel_button.clicked.connect(self.cancel)
        self.progress_bar = QtWidgets.QProgressBar(minimum=0, maximum=100, value=0)
        self.status = QtWidgets.QLabel("")
        self.status.setWordWrap(True)
        for w in (QtWidgets.QLabel("Scheme"), self.scheme_combo, QtWidgets.QLabel("Variance"),
                  self.variance_spin, QtWidgets.QLabel("Max shape modes"), self.max_shape_spin,
                  QtWidgets.QLabel("Max appearance modes"), self.max_app_spin,
                  self.train_button, self.cancel_button, self.progress_bar):
            h.addWidget(w)
        h.addWidget(self.status, 1)

    def settings(self) -> TrainSettings:
        return TrainSettings(self.scheme_combo.currentText(), self.variance_spin.value(),
                             self.max_shape_spin.value() or None, self.max_app_spin.value() or None)

    def error(self, text: str) -> None:
        self.status.setText(text)
        show_error(self, self.session, text, self.show_dialogs)

    def start(self, settings: TrainSettings | None = None) -> bool:
        """Train in a background thread; False (with a message) if it cannot start."""
        if self.thread is not None:
            return False
        settings = settings or self.settings()
        data = self.training_data or getattr(self.session, "training_data", None)
        project = self.session.project
        if data is None and project is None:
            self.error("Open a project first: training needs its annotated frames")
            return False
        self._project = project
        source = "auto"
        media = getattr(self.session, "media", None)
        if (media is not None and hasattr(project, "annotated_frames")
                and len(project.annotated_frames(media.id))):
            from core.shape import media_source

            source = media_source(media)  # the talker on screen, if annotated
        self.thread = train_job(settings, None if data else project, data, source, self)
        self.thread.progress.connect(self._on_progress)
        self.thread.succeeded.connect(lambda result: self._on_trained(*result))
        self.thread.failed.connect(self._on_failed)
        self.thread.cancelled.connect(self._on_cancelled)
        self.thread.finished.connect(self._thread_done)
        self.train_button.setEnabled(False)
        self.cancel_button.setEnabled(True)
        self.progress_bar.setValue(0)
        self.status.setText("training...")
        self._t0 = time.perf_counter()
        self.thread.start()
        self.started.emit()
        return True

    def cancel(self) -> None:
        if self.thread is not None:
            self.thread.cancel()
            self.status.setText("cancelling...")

    def _on_progress(self, fraction: float, message: str) -> None:
        self.progress_bar.setValue(int(round(100 * fraction)))
        self.status.setText(message)
        self.progressed.emit(fraction, message)

    def _on_trained(self, model, note: str) -> None:
        project, row = self.session.project, None
        if project is not self._project:      # the project was closed or changed meanwhile
            project = None
        name = f"{model.metadata.get('scheme')} {time.strftime('%Y-%m-%d %H:%M:%S')}"
        if project is not None:
            taken, base, k = {r.name for r in project.models()}, name, 2
            while name in taken:
                name, k = f"{base} ({k})", k + 1
            try:
                row = project.add_model(model, name)
            except Exception as exc:
                self.error(f"Trained, but could not store the model: {error_text(exc)}")
        s = model.summary()
        text = (f"Trained {name!r} in {time.perf_counter() - self._t0:.1f} s on {note}: "
                f"{s['shape_modes']} shape, {s['appearance_modes']} appearance modes")
        self.progress_bar.setValue(100)
        self.status.setText(text)
        self.session.status.emit(text)
        self.session.set_model(model, row)
        self.finished_model.emit(model)

    def _on_failed(self, message: str) -> None:
        self.error(f"Training failed: {message}")
        self.failed.emit(message)

    def _on_cancelled(self) -> None:
        self.progress_bar.setValue(0)
        self.status.setText("Training cancelled; the model is unchanged")
        self.session.status.emit("Training cancelled")
        self.cancelled.emit()

    def _thread_done(self) -> None:
        if self.thread is not None:
            self.thread.wait()
            self.thread.deleteLater()
        self.thread = None
        self.train_button.setEnabled(True)
        self.cancel_button.setEnabled(False)

    def shutdown(self, timeout_ms: int = 10000) -> None:
        """Cancel a running job and wait for its thread."""
        if self.thread is not None:
            self.thread.cancel()
            self.thread.wait(timeout_ms)
