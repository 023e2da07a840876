"""The Avatar view (paper Section 6): the talker's synthesis on a generic 3D face mesh.

When the session's project opens, its codebook and model are loaded in the background
(:func:`core.synthesis.synthesis_inputs`; without a codebook the session's model still shows,
posable, but cannot speak) and the mesh is adapted to the model (:class:`core.avatar.Avatar`:
p(0), Eq. 7, texture coordinates). Then:

* **Speak** (typed text, Festival) or **Play sentence** (a sentence of the codebook, its own
  timing, itself excluded) synthesises the parameters in a background job
  (:func:`core.avatar.video.avatar_utterance`); **Play original** shows a recording's tracked
  (else annotated) frames projected on the model (:func:`core.avatar.video.tracked_utterance`,
  with the recording's sound); either plays with its audio (the Synthesis view's
  :class:`Playback` clock: the frame follows the sound; silent on a timer without a device);
* the head turns with the yaw / pitch / roll sliders or by dragging the face (1 degree per
  2 px), and moves with the x / y / z sliders (world pixels); switches draw the texture, the wireframe, the constrained vertices, simple lighting,
  and choose a perspective or orthographic camera;
* **Export mp4** renders the utterance along a yaw path (``0:-30,END:30``: seconds:degrees,
  ``END`` the utterance's end; pitch, roll and translation from the sliders) with its audio, in a background
  job with progress and Cancel (its own OpenGL context);
* the **Correspondence** tab edits which mesh vertex each landmark belongs to
  (:mod:`workbench.views.avatar.editor`).

Frames are drawn by moderngl offscreen (EGL) and shown as images; every failure (no OpenGL,
no codebook, Festival missing) is a message in the view.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtWidgets

from workbench.jobs import Job, JobBar, error_text
from workbench.views.avatar.canvas import AvatarCanvas
from workbench.views.avatar.controls import DisplayPanel, ExportPanel, PosePanel, SpeakPanel
from workbench.views.avatar.export import export_work, resolve_yaw_path, utterance_work
from workbench.views.synthesis.playback import Playback

__all__ = ["AvatarView"]

NO_PROJECT = "Open a project with a trained model (and its codebook, to speak)."
DEGREES_PER_PX = 0.5


class AvatarView(QtWidgets.QWidget):
    """The "Avatar" tab.

    Signals
    -------
    talkerReady(object model) ; utteranceReady(object AvatarUtterance) ; frameShown(int) ;
    exportFinished(str path) ; failed(str message).
    """

    talkerReady = QtCore.Signal(object)
    utteranceReady = QtCore.Signal(object)
    frameShown = QtCore.Signal(int)
    exportFinished = QtCore.Signal(str)
    failed = QtCore.Signal(str)

    SIZE = (512, 512)

    def __init__(self, session, parent=None, *, audio: bool = True):
        super().__init__(parent)
        self.session = session
        self.directory: Path | None = None
        self.model = None
        self.avatar = None
        self.utterance = None
        self.frame = 0
        self.image: np.ndarray | None = None
        self._pose = (0.0, 0.0, 0.0)
        self._shift = (0.0, 0.0, 0.0)          # head translation (tx, ty, tz), world px
        self._counter = 0
        self._tmp = tempfile.TemporaryDirectory(prefix="tfw-avatar-")
        self.playback = Playback(self, audio=audio)
        self.ask_export_path = self._ask_export_path
        self._build()
        self.playback.frameChanged.connect(self.show_frame)
        self.playback.playingChanged.connect(
            lambda on: self.play_button.setText("Pause" if on else "Play"))
        session.projectChanged.connect(self._project_changed)
        session.modelChanged.connect(self._model_changed)
        session.dataChanged.connect(self._data_changed)

    # --- layout -------------------------------------------------------------------------
    def _build(self) -> None:
        self.message = QtWidgets.QLabel(NO_PROJECT)
        self.message.setWordWrap(True)
        self.canvas = AvatarCanvas()
        self.speak_panel = SpeakPanel()
        self.pose_panel = PosePanel()
        self.display = DisplayPanel()
        self.export_panel = ExportPanel()
        self.jobs = JobBar()
        self.play_button = QtWidgets.QPushButton("Play")
        self.slider = QtWidgets.QSlider(QtCore.Qt.Orientation.Horizontal)
        self.slider.setRange(0, 0)
        self.frame_label = QtWidgets.QLabel("frame 0/0")
        transport = QtWidgets.QHBoxLayout()
        transport.addWidget(self.play_button)
        transport.addWidget(self.slider, 1)
        transport.addWidget(self.frame_label)
        left = QtWidgets.QVBoxLayout()
        left.addWidget(self.canvas, 1)
        left.addLayout(transport)
        side = QtWidgets.QVBoxLayout()
        for w in (self.speak_panel, self.pose_panel, self.display, self.export_panel):
            side.addWidget(w)
        side.addStretch(1)
        side.addWidget(self.jobs)
        main = QtWidgets.QHBoxLayout()
        main.addLayout(left, 3)
        main.addLayout(side, 2)
        self.tabs = QtWidgets.QTabWidget()
        page = QtWidgets.QWidget()
        page.setLayout(main)
        self.tabs.addTab(page, "Avatar")
        from workbench.views.avatar.editor import CorrespondenceEditor

        self.editor = CorrespondenceEditor()
        self.tabs.addTab(self.editor, "Correspondence")
        self.editor.applied.connect(self._apply_correspondence)
        outer = QtWidgets.QVBoxLayout(self)
        outer.addWidget(self.message)
        outer.addWidget(self.tabs, 1)
        self.speak_panel.speak.connect(self.speak)
        self.pose_panel.poseChanged.connect(self._pose_changed)
        self.pose_panel.shiftChanged.connect(self._shift_changed)
        self.display.changed.connect(self._options_changed)
        self.export_panel.export.connect(self.export)
        self.canvas.dragged.connect(self._dragged)
        self.play_button.clicked.connect(self.toggle_play)
        self.slider.valueChanged.connect(self._slider_moved)
        self._set_enabled()

    def _set_enabled(self) -> None:
        has = self.avatar is not None
        ready = has and self.directory is not None
        self.speak_panel.set_ready(bool(ready and self._can_speak), bool(ready))
        for w in (self.play_button, self.slider, self.export_panel):
            w.setEnabled(self.utterance is not None)

    _can_speak = False

    def say(self, text: str) -> None:
        self.message.setText(text)

    # --- talker -------------------------------------------------------------------------
    def _project_changed(self) -> None:
        self.playback.stop()
        self.utterance = None
        p = self.session.project
        self.directory = None if p is None else Path(p.directory)
        if p is None:
            self.say(NO_PROJECT)
            self._set_enabled()
            return
        self._load_inputs()

    def _data_changed(self, kinds) -> None:
        """A codebook built (or a model trained) since: load them again, so Speak enables
        without a restart; the shown utterance stays."""
        if self.directory is None or not ({"codebook", "model"} & set(kinds)):
            return
        if self._loading:
            self._reload_pending = True
            return
        if self.jobs.busy():                 # speaking or exporting: look again soon
            QtCore.QTimer.singleShot(500, lambda: self._data_changed(kinds))
            return
        self._load_inputs()

    _reload_pending = False

    def _load_inputs(self) -> None:
        """The codebook and its model, read in the background (:meth:`_loaded`)."""
        directory = self.directory
        self._loading = True
        self._reload_pending = False

        def load(progress, cancel):
            from core.synthesis import synthesis_inputs

            progress(0.1, "loading the codebook and model")
            try:
                inp = synthesis_inputs(directory)
            except ValueError as exc:
                progress(1.0, "no codebook")
                return None, [], str(exc)
            progress(1.0, "loaded")
            cb = inp.codebook
            held = [sid for sid, sp in zip(cb.sentences, cb.splits)
                    if sp == "test" and sid in cb.alignments]
            return inp.model, held or sorted(cb.alignments), ""

        job = Job(load, self)
        job.succeeded.connect(self._loaded)
        job.failed.connect(self._failed)
        self.jobs.run(job)

    def _loaded(self, result) -> None:
        self._loading = False
        if self._shut:                     # the window closed (and its project) meanwhile
            return
        if self._reload_pending:           # changed again while loading: once more
            QtCore.QTimer.singleShot(0, self._load_inputs)
        model, sentences, why = result
        self._can_speak = model is not None
        note = ""
        if model is None:
            model = self.session.model
            if model is None:
                self.say(f"No model to animate: {why}")
                self._set_enabled()
                return
            note = f"The project's model, posable but silent: {why.rstrip('.')}. "
        self.speak_panel.set_sentences(sentences)
        self._list_media()
        self.set_talker(model, note=note)

    def _list_media(self) -> None:
        p = self.session.project
        names = []
        if p is not None:
            names = [m.name for m in p.media()
                     if len(p.annotated_frames(m.id, "predicted"))
                     or len(p.annotated_frames(m.id))]
        self.speak_panel.set_media(names)

    _loading = False

    def _model_changed(self, model) -> None:
        if model is not None and self.model is None and not self._loading:
            self.set_talker(model)

    def _apply_correspondence(self, corr) -> None:
        if self.model is not None:
            pose = self.editor.pose
            self.set_talker(self.model, correspondence=corr)
            self.editor.pose = pose
            self.say(self.message.text() + " Edited correspondence applied.")

    def set_talker(self, model, sentences=None, correspondence=None, note: str = "") -> bool:
        """Adapt the mesh to ``model`` and show its mean face; False (and a message) if the
        avatar cannot be made (no OpenGL, no correspondence for the scheme...)."""
        from core.avatar import Avatar

        if sentences is not None:
            self.speak_panel.set_sentences(sentences)
        self._release()
        try:
            self.avatar = Avatar(model, size=self.SIZE, kind=self.display.options()["camera"],
                                 correspondence=correspondence)
        except Exception as exc:            # no GL, no correspondence: a message
            self.avatar = None
            self.say(f"No avatar: {error_text(exc)}")
            self.failed.emit(error_text(exc))
            self._set_enabled()
            return False
        self.model = model
        m = self.avatar.mesh
        self.say(f"{note}Mesh: MediaPipe's canonical face (468 vertices, Apache 2.0) adapted to "
                 f"the "
                 f"model's mean shape (pitch {m.pitch:.1f} deg, similarity residual "
                 f"{m.residual:.1f} px); {self.avatar.renderer.name}.")
        if self.editor is not None:
            self.editor.set_avatar(self.avatar)
        self._set_enabled()
        self.talkerReady.emit(model)
        self.show_frame(0)
        return True

    # --- utterances ---------------------------------------------------------------------
    def speak(self, request: dict) -> None:
        """Synthesise ``{"text": ...}`` or ``{"sentence": ...}``, or read ``{"media": ...}``'s
        tracked frames, in the background."""
        if self.directory is None or self.jobs.busy():
            return
        self._counter += 1
        work = Path(self._tmp.name) / f"u{self._counter}"
        job = Job(utterance_work(self.directory, request, work, self.model), self)
        job.succeeded.connect(self.set_utterance)
        job.failed.connect(self._failed)
        self.jobs.run(job)

    def set_utterance(self, utt) -> None:
        """Show ``utt`` (a :class:`core.avatar.video.AvatarUtterance`) from its first frame."""
        self.utterance = utt
        n = len(utt.params)
        self.playback.load(n, utt.fps, utt.audio)
        self.slider.blockSignals(True)
        self.slider.setRange(0, max(n - 1, 0))
        self.slider.setValue(0)
        self.slider.blockSignals(False)
        self._set_enabled()
        frames = f"{n} frame{'' if n == 1 else 's'}"
        self.say(f"{utt.label!r}: {frames} at {utt.fps:g} fps ({utt.source}). "
                 + self.playback.note)
        self.utteranceReady.emit(utt)
        self.show_frame(0)

    def toggle_play(self) -> None:
        if self.utterance is not None:
            self.playback.toggle()

    def _slider_moved(self, i: int) -> None:
        self.playback.seek(i)
        self.show_frame(i)

    # --- drawing ------------------------------------------------------------------------
    def _pose_changed(self, yaw, pitch, roll) -> None:
        self._pose = (yaw, pitch, roll)
        self.editor.pose = self._pose
        if self.tabs.currentWidget() is self.editor:
            self.editor.refresh()
        self.show_frame(self.frame)

    def _shift_changed(self, tx, ty, tz) -> None:
        self._shift = (tx, ty, tz)
        self.show_frame(self.frame)

    def _dragged(self, dx: float, dy: float) -> None:
        self.pose_panel.turn(dx * DEGREES_PER_PX, -dy * DEGREES_PER_PX)

    def _options_changed(self, opts: dict) -> None:
        if self.avatar is not None and self.avatar.camera.kind != opts["camera"]:
            self.avatar.set_camera(kind=opts["camera"])
        self.show_frame(self.frame)

    def show_frame(self, i: int) -> None:
        """Draw frame ``i`` of the utterance (the mean face without one) at the current pose."""
        if self.avatar is None:
            return
        row = None
        if self.utterance is not None:
            i = int(np.clip(i, 0, len(self.utterance.params) - 1))
            row = self.utterance.params[i]
            self.slider.blockSignals(True)
            self.slider.setValue(i)
            self.slider.blockSignals(False)
            self.frame_label.setText(f"frame {i + 1}/{len(self.utterance.params)}")
        self.frame = int(i)
        o = self.display.options()
        try:
            self.image = self.avatar.frame(row, (*self._pose, *self._shift),
                                           textured=o["textured"],
                                           wireframe=o["wireframe"], lighting=o["lighting"],
                                           points=self.avatar.mesh.constrained if o["points"]
                                           else None)
        except Exception as exc:             # a GL failure is a message, not a traceback
            self.say(f"Drawing failed: {error_text(exc)}")
            return
        self.canvas.set_image(self.image)
        self.frameShown.emit(self.frame)

    # --- export -------------------------------------------------------------------------
    def _ask_export_path(self) -> Path | None:
        got, _ = QtWidgets.QFileDialog.getSaveFileName(self, "Export the avatar", "avatar.mp4",
                                                       "MP4 video (*.mp4)")
        return Path(got) if got else None

    def export(self, yaw_spec: str) -> None:
        """Render the utterance along the yaw path (pitch, roll and translation from the
        sliders) to an mp4 with its audio, in a background job with its own OpenGL context."""
        if self.utterance is None or self.jobs.busy():
            return
        path = self.ask_export_path()
        if path is None:
            return
        path = path if path.suffix.lower() == ".mp4" else path.with_suffix(".mp4")
        utt, model, o = self.utterance, self.model, self.display.options()
        _, pitch, roll = self._pose
        spec = resolve_yaw_path(yaw_spec, float(utt.times[-1]) if len(utt.times) else 0.0)
        if not spec.strip():
            spec = str(self._pose[0])
        from core.avatar import pose_path

        try:
            poses = pose_path(utt.times, yaw=spec, pitch=str(pitch), roll=str(roll))
        except ValueError as exc:
            self._failed(str(exc))
            return
        poses[:, 3:6] = self._shift              # the head where the sliders put it

        job = Job(export_work(path, utt, model, poses, self.SIZE, o), self)
        job.succeeded.connect(self._exported)
        job.failed.connect(self._failed)
        self.jobs.run(job)

    def _exported(self, path: str) -> None:
        self.say(f"Exported {path}.")
        self.exportFinished.emit(path)

    def _failed(self, message: str) -> None:
        self._loading = False
        self.say(message)
        self.failed.emit(message)

    # --- lifetime -----------------------------------------------------------------------
    def prepare_screenshot(self) -> None:
        """Finish loading the talker (screenshots are taken right after opening) and draw."""
        if self.jobs.busy():
            self.jobs.job.wait(30000)
        for _ in range(3):          # deliver the job's result: _loaded -> set_talker
            QtWidgets.QApplication.processEvents()
        self.show_frame(self.frame)

    def _release(self) -> None:
        if self.avatar is not None:
            self.avatar.release()
            self.avatar = None

    _shut = False

    def shutdown(self) -> None:
        self._shut = True
        self.playback.stop()
        self.jobs.shutdown()
        self._release()
