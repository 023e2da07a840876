"""The Synthesis view: unit-selection visual speech synthesis (paper Section 4, Fig. 3).

``PROJECT/codebook.npz`` is loaded when the session's project opens, with the face model it was
built on: ``PROJECT/model.npz`` (the codebook's ``model_file``), else the store's latest model
(``session.model``), whichever has the codebook's parameter counts. Then:

* **input** -- text (Festival gives the phones, durations and the audio; words outside CMUdict
  are refused unless allowed, since Festival only guesses them by letter-to-sound rules), a
  phone file (HTK ``.lab`` / TextGrid / CSV / ``.segs``, optional soundtrack), audio + transcript
  (pocketsphinx forced alignment), or a held-out (``test``) sentence of the codebook, which is
  synthesised with its own phone timings, its own sentence excluded, and played with its
  original audio beside its original video;
* **settings** -- ``N`` examples per phone, context width ``C`` (Eq. 5), smoothing (GCV, off, or
  a fixed spline weight lambda in frames^3), ``gamma``: the codebook's ``S = exp(-gamma_cb D)``
  is re-weighted as ``S' = S ** (gamma / gamma_cb) = exp(-gamma D)`` (Eq. 4 with another gamma);
* **Synthesise** runs :func:`compute_utterance` (phones ->
  :func:`core.synthesis.synthesize_parameters` -> :func:`core.synthesis.render_frames`, and the
  original's trajectory and frames for a held-out sentence) in a background
  :class:`workbench.jobs.Job` with a progress bar and Cancel;
* **preview** -- the frames with Play / Pause and a scrub slider; the audio through QtMultimedia
  with the frame following the audio position (``frame = position_ms * fps / 1000``); without
  an audio device the frames play on a timer and the view says so
  (:mod:`workbench.views.synthesis.playback`);
* **Fig. 3** -- a parameter's original (held-out), unsmoothed and smoothed trajectories over the
  phone tier on one time axis, joins between units marked; **units** -- per target phone the
  phone used (fallbacks marked) and the examples chosen (sentence, context, weight);
* **face** -- the Face selector (:mod:`workbench.views.synthesis.faces`): the talker only, or a
  stored new face (``workbench face add``) speaking the same synthesis beside it, the talker's
  offsets on its mean (:mod:`core.faces`; appearance changes everywhere, in the mouth only or
  not at all); its frames are ``utterance.face_frames`` (``face_name``), rendered in the
  synthesis job, or in a "face" job when the choice changes;
* **export** -- mp4 (H.264 + AAC), PNG frames, CSV (:mod:`workbench.views.synthesis.export`),
  each in a background Job (with a face chosen, the face's frames).

Every failure (unknown words, no codebook or model, Festival missing, unreadable files) is a
message in the view, never a traceback.

:class:`SynthView` holds the state (codebook, model, utterance, frame, parameter) and wires
panels that own their widgets and emit signals: :class:`~.controls.MessageBar`,
:class:`~.inputs.InputPanel`, :class:`~.inputs.SettingsPanel`, :class:`~.controls.RunBar` (the
one background job), :class:`~.results.ResultsPanel` (preview, Fig. 3, units),
:class:`~.export.ExportBar`, and the clock :class:`~.playback.Playback`; loading the codebook and
model is :mod:`workbench.views.synthesis.loading`; the Face selector's wiring to the store is
:class:`~.face_wiring.FaceWiring` (``view.faces``), the acoustic predictor's and Live's
:class:`~.any_speech.AnySpeech` (``view.any_speech``).
"""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtWidgets

from core.synthesis import Utterance, compute_utterance, reweight_codebook
from workbench.jobs import Job, error_text
from workbench.views.synthesis import loading
from workbench.views.synthesis.any_speech import AnySpeech
from workbench.views.synthesis.controls import MessageBar, RunBar
from workbench.views.synthesis.export import ExportBar, ask_target, export_work
from workbench.views.synthesis.face_wiring import FaceWiring
from workbench.views.synthesis.faces import FacePicker, face_frames
from workbench.views.synthesis.inputs import InputPanel, SettingsPanel
from workbench.views.synthesis.loading import MODEL_FILE, NO_PROJECT_TEXT, NotReady
from workbench.views.synthesis.method import MethodPicker
from workbench.views.synthesis.playback import Playback
from workbench.views.synthesis.results import ResultsPanel, notes_text

__all__ = ["SynthView"]


class SynthView(QtWidgets.QWidget):
    """The "Synthesis" tab.

    Parameters
    ----------
    session : workbench.session.Session (reads ``project`` and ``model``; reports on
        ``status``).
    audio : try to play sound through QtMultimedia (False: always the silent timer).

    Signals
    -------
    codebookChanged(object) : the codebook loaded (or None).
    synthesisStarted(), synthesisProgress(float, str), synthesisFinished(object Utterance),
    synthesisFailed(str), synthesisCancelled().
    frameShown(int) : the preview shows this frame.
    playingChanged(bool).
    exportFinished(str kind, str path) : kind "mp4", "png" or "csv". exportFailed(str, str).
    faceRendered(str name) : a newly chosen face was rendered for the shown utterance.
    """

    codebookChanged = QtCore.Signal(object)
    synthesisStarted = QtCore.Signal()
    synthesisProgress = QtCore.Signal(float, str)
    synthesisFinished = QtCore.Signal(object)
    synthesisFailed = QtCore.Signal(str)
    synthesisCancelled = QtCore.Signal()
    frameShown = QtCore.Signal(int)
    playingChanged = QtCore.Signal(bool)
    exportFinished = QtCore.Signal(str, str)
    exportFailed = QtCore.Signal(str, str)
    faceRendered = QtCore.Signal(str)

    def __init__(self, session, parent=None, *, audio: bool = True):
        super().__init__(parent)
        self.session = session
        self.directory: Path | None = None
        self.codebook = None
        self.model = None
        self.model_source = ""
        self.utterance: Utterance | None = None
        self.frame = 0
        self.parameter = 0
        self._manifest: dict = {}
        self._reweighted = None
        self._owner = np.zeros(0, int)
        self._tmp = tempfile.TemporaryDirectory(prefix="tfw-synth-")
        self._counter = 0
        self.playback = Playback(self, audio=audio)
        self._build_ui()
        self.playback.frameChanged.connect(self.show_frame)
        self.playback.playingChanged.connect(self._playing_changed)
        app = QtWidgets.QApplication.instance()
        if app is not None:
            app.aboutToQuit.connect(self.shutdown)
        session.projectChanged.connect(lambda: self.load())
        session.modelChanged.connect(self._model_changed)
        session.dataChanged.connect(self._data_changed)
        self._pending_load = False
        self.run_bar.finished.connect(lambda _kind: self._load_if_pending())
        self.load()

    # ------------------------------------------------------------------ layout
    def _build_ui(self) -> None:
        """Create the panels, lay them out, wire their signals to the view's slots."""
        self.message_bar = MessageBar(NO_PROJECT_TEXT)
        self.input_panel = InputPanel()
        self.input_panel.setMaximumHeight(110)
        self.settings_panel = SettingsPanel()
        self.face_picker = FacePicker()
        self.method_picker = MethodPicker()
        self.predictor = None
        self.run_bar = RunBar()
        self.results = ResultsPanel()
        self.export_bar = ExportBar()
        self.notes_label = QtWidgets.QLabel("")
        self.notes_label.setWordWrap(True)
        self.notes_label.setStyleSheet("color: #555;")
        # the panels' widgets, under the view's names
        self.message = self.message_bar.message
        self.text_edit = self.input_panel.text_edit
        self.synth_button, self.job_bar = self.run_bar.synth_button, self.run_bar.job_bar
        self.preview, self.trajectory = self.results.preview, self.results.trajectory
        self.units_table = self.results.units_table
        self.export_mp4_button, self.export_png_button, self.export_csv_button = \
            self.export_bar.buttons()
        self.status_label = self.export_bar.status_label

        lay = QtWidgets.QVBoxLayout(self)
        lay.addWidget(self.message_bar)
        self.content = QtWidgets.QWidget()
        cl = QtWidgets.QVBoxLayout(self.content)
        cl.setContentsMargins(0, 0, 0, 0)
        top = QtWidgets.QHBoxLayout()
        top.addWidget(self.input_panel, 3)
        right = QtWidgets.QVBoxLayout()
        right.addWidget(self.method_picker)
        right.addWidget(self.settings_panel)
        right.addWidget(self.face_picker)
        right.addWidget(self.run_bar)
        top.addLayout(right, 2)
        cl.addLayout(top)
        cl.addWidget(self.results, 1)
        cl.addWidget(self.export_bar)
        cl.addWidget(self.notes_label)
        lay.addWidget(self.content, 1)
        self.content.setEnabled(False)

        self.method_picker.trainClicked.connect(lambda: self.train_predictor())
        self.method_picker.changed.connect(self._method_changed)
        self._method_changed()
        self.input_panel.submitted.connect(lambda: self.synthesise())
        self.run_bar.synthesiseClicked.connect(lambda: self.synthesise())
        self.run_bar.started.connect(lambda _kind: self._update_buttons())
        self.run_bar.progressed.connect(self._job_progress)
        self.run_bar.succeeded.connect(self._job_succeeded)
        self.run_bar.failed.connect(self._job_failed)
        self.run_bar.cancelled.connect(self._job_cancelled)
        self.run_bar.finished.connect(lambda _kind: self._update_buttons())
        self.results.playClicked.connect(self.toggle_play)
        self.results.scrubbed.connect(self.seek)
        self.results.parameterPicked.connect(self.set_parameter)
        self.results.unitClicked.connect(self.seek_unit)
        self.export_bar.exportClicked.connect(lambda kind: self._export(kind, None))
        self.preview.audio_label.setText(self._audio_device_text())
        self._update_buttons()
        self.faces = FaceWiring(self)         # new faces (core.faces)
        self.any_speech = AnySpeech(self)     # Live mode, the acoustic predictor (issue 24)

    def _audio_device_text(self) -> str:
        if self.playback.device:
            return "Audio plays through the default output device."
        return (f"Audio output is unavailable ({self.playback.device_note}): previews play "
                "silently on a timer; exported videos keep their sound.")

    # ------------------------------------------------------------------ loading
    def load(self, directory=None) -> bool:
        """Read ``directory``'s (default: the session project's) codebook and its model;
        False, with the reason in the view, if either is missing or unreadable."""
        if self.run_bar.running_kind() == "synthesis":
            self.run_bar.cancel()
        self._clear_utterance()
        if directory is None and self.session.project is not None:
            directory = self.session.project.directory
        self.directory = Path(directory) if directory is not None else None
        self.codebook, self.model, self._reweighted, self._manifest = None, None, None, {}
        self.content.setEnabled(False)
        if self.directory is None:
            return self._not_ready(NO_PROJECT_TEXT)
        try:
            self.codebook = loading.read_codebook(self.directory)
        except NotReady as exc:
            return self._not_ready(str(exc))
        self._manifest = loading.read_manifest(self.directory)
        cb = self.codebook
        self.parameter = 0
        self.trajectory.set_parameters(self.parameter_names(), 0)
        self.settings_panel.set_codebook_gamma(cb.gamma)
        self.settings_panel.set_backdrop_available(self.can_composite())
        self.input_panel.set_heldout([(s, loading.sentence_text(self._manifest, cb, s))
                                      for s, sp in zip(cb.sentences, cb.splits) if sp == "test"])
        self.codebookChanged.emit(cb)
        self.faces.list()
        self._load_predictor()
        return self._resolve_model()

    def _method_changed(self) -> None:
        """N and C at the chosen selection's defaults (:data:`core.synthesis.methods.
        DEFAULTS`); the learned predictor has neither."""
        from core.synthesis.methods import DEFAULTS

        method, selection = self.method_picker.choice()
        n, c = DEFAULTS[selection]
        sp = self.settings_panel
        sp.n_spin.setValue(n)
        sp.c_spin.setValue(c)
        for w in (sp.n_spin, sp.c_spin, sp.gamma_spin, sp.gamma_reset):
            w.setEnabled(method == "unit")

    def _load_predictor(self) -> None:
        """The project's learned predictor, if trained on this codebook (the picker says)."""
        from core.synthesis.methods import project_predictor

        self.predictor, why = (None, None) if self.directory is None else \
            project_predictor(self.directory, self.codebook)
        if self.codebook is None or getattr(self.codebook, "speech", None) is None:
            self.method_picker.set_predictor_state("(the codebook predates the speech space: "
                                                   "rebuild it)", False)
            self.method_picker.train_button.setEnabled(False)
            return
        self.method_picker.train_button.setEnabled(True)
        if self.predictor is not None:
            info = self.predictor.info
            self.method_picker.set_predictor_state(
                f"predictor: {info.get('sentences', '?')} sentences, "
                f"{info.get('train_seconds', 0):.0f} s", True)
        else:
            self.method_picker.set_predictor_state(why or "no predictor yet", False)

    def train_blocked(self) -> str | None:
        """Why a predictor cannot be trained now (None: it can)."""
        if self.run_bar.busy():
            return "Busy: wait for the running job or cancel it"
        if self.directory is None or self.codebook is None:
            return self.message.text() or NO_PROJECT_TEXT     # says what is missing
        return None

    def train_predictor(self):
        """Train the learned predictor on the codebook in the background (job "predictor")."""
        from core.synthesis.methods import train_project_predictor

        blocked = self.train_blocked()
        if blocked:
            self._say(blocked)
            return None
        directory = self.directory

        def run(progress, cancel):
            pred, path = train_project_predictor(directory, progress=progress, cancel=cancel)
            return ("predictor", path, f"Trained the predictor on {pred.info['sentences']} "
                    f"sentences in {pred.info['train_seconds']:.0f} s ({path.name})")

        job = self.run_bar.start("predictor", run)
        self._say("Training the predictor...")
        return job

    def _data_changed(self, kinds) -> None:
        """The project changed (``Session.dataChanged``): a new codebook (Build, or
        ``workbench codebook``) is loaded, once the running job is done; a predictor trained
        elsewhere (``workbench predictor`` / ``acoustic``) is read, keeping the utterance
        shown; new faces listed."""
        if "codebook" in kinds and self._is_session_project():
            if self.run_bar.busy():
                self._pending_load = True
            else:
                self.load()
            return
        if "predictors" in kinds and self._is_session_project() and self.codebook is not None:
            self._load_predictor()
            self.any_speech.refresh()
        if "faces" in kinds:
            self.faces.list()

    def _is_session_project(self) -> bool:
        p = self.session.project
        return p is not None and (self.directory is None or
                                  Path(p.directory).resolve() == self.directory.resolve())

    def _load_if_pending(self) -> None:
        if self._pending_load and not self.run_bar.busy():
            self._pending_load = False
            self.load()

    def _not_ready(self, text: str) -> bool:
        self._show_message(text)
        self._say(text.split(":")[0])
        self._update_buttons()
        return False

    def _resolve_model(self) -> bool:
        """The model of the codebook's parameters (:func:`loading.match_model`)."""
        cb = self.codebook
        try:
            self.model, self.model_source, notes = loading.match_model(
                cb, self.directory, self.session.model)
        except NotReady as exc:
            return self._not_ready(str(exc))
        self.content.setEnabled(True)
        self._show_message(" ".join(notes))
        self._say(f"Codebook: {len(cb.sentences)} sentences ({cb.splits.count('test')} held "
                  f"out), {len(cb.phonemes)} phonemes; model: {self.model_source}")
        self._update_buttons()
        return True

    def _model_changed(self, _model) -> None:
        if self.codebook is not None and (self.model is None
                                          or self.model_source != MODEL_FILE):
            self.model = None
            self._resolve_model()

    def parameter_names(self) -> list[str]:
        """'p1'..'pk' (shape) then 'q1'..'ql' (appearance)."""
        return loading.parameter_names(self.codebook)

    def sentence_video(self, sid: str) -> Path | None:
        """The held-out sentence's video: from project.json, else the store's media."""
        from core.synthesis.sources import sentence_video

        return sentence_video(self.directory, sid) if self.directory is not None else None

    def frame_size(self):
        """(H, W) of the frames: the project's frame size (as ``workbench``'s make_video)."""
        return loading.frame_size(self._manifest) or loading.talker_frame_size(
            self.session.project, self.codebook)

    def can_composite(self) -> bool:
        """The codebook's sentences are recordings of a project store (their videos and head
        poses are there), so the face can go into the talker's video."""
        from core.store import Project

        return (self.codebook is not None and self.directory is not None
                and Project.is_project(self.directory) and bool(self.codebook.poses)
                and bool(self.codebook.settings.get("talker")))

    # ------------------------------------------------------------------ synthesis
    def reweighted_codebook(self):
        """The codebook with the gamma of the settings (cached: the synthesiser indexes it)."""
        g = self.settings_panel.gamma()
        if self._reweighted is None or self._reweighted.gamma != g:
            self._reweighted = reweight_codebook(self.codebook, g)
        return self._reweighted

    def synthesise(self) -> bool:
        """Start synthesising the current input in the background; False (with a message)
        when it cannot start."""
        if self.run_bar.busy():
            self._say("Busy: wait for the running job or cancel it")
            return False
        if self.codebook is None or self.model is None:
            self._show_message(self.message.text() or NO_PROJECT_TEXT)
            return False
        request = self.input_panel.request()
        if request["mode"] == "heldout" and request.get("sentence"):
            video = self.sentence_video(request["sentence"])
            request["video"] = str(video) if video else None
        try:
            settings = self.settings_panel.values()
            cb = self.reweighted_codebook()
        except Exception as exc:
            self._error(f"Cannot synthesise: {error_text(exc)}")
            return False
        self._counter += 1
        workdir = Path(self._tmp.name) / f"utt{self._counter:04d}"
        try:
            face = self.faces.chosen()
        except Exception as exc:
            self._error(f"Cannot use the face: {error_text(exc)}")
            return False
        opts = self.face_picker.options()
        model, size, base = self.model, self.frame_size(), self.codebook
        fps = float(base.settings.get("fps", 25.0))
        composite = {"directory": str(self.directory), "feather": 3.0,
                     "renderer": settings.get("renderer", "mouth")} \
            if settings.get("backdrop") == "talker" and self.can_composite() else None
        method, selection = self.method_picker.choice()
        predictor = self.predictor
        acoustic, acoustic_why = self.any_speech.predictor, self.any_speech.why

        def run(progress, cancel):
            utt = compute_utterance(request, cb, model, n_best=settings["n_best"],
                                    context=settings["context"],
                                    smoothing=settings["smoothing"], fps=fps, size=size,
                                    workdir=workdir, composite=composite, progress=progress,
                                    cancel=cancel, method=method, selection=selection,
                                    predictor=predictor, sound_blend=True, acoustic=acoustic,
                                    acoustic_why=acoustic_why)
            utt.codebook = base
            utt.face_frames, utt.face_name = None, None
            if face is not None:
                utt.face_name = face.name
                utt.face_frames = face_frames(model, face, utt.result, opts, cancel=cancel)
            return utt

        self.run_bar.start("synthesis", run)
        self._show_message("")
        self._say("Synthesising...")
        self.synthesisStarted.emit()
        return True

    def cancel(self) -> None:
        """Cancel the running job (synthesis or export)."""
        self.run_bar.cancel()

    def is_busy(self) -> bool:
        return self.run_bar.busy()

    def _job_progress(self, kind: str, fraction: float, message: str) -> None:
        if kind == "synthesis":
            self.synthesisProgress.emit(fraction, message)

    def _job_succeeded(self, kind: str, result) -> None:
        if kind == "synthesis":
            if result.codebook is not self.codebook:  # the project changed meanwhile
                if result.workdir is not None:
                    shutil.rmtree(result.workdir, ignore_errors=True)
                return
            self.set_utterance(result)
            self._say(f"Synthesised {len(result.result)} frames ({result.result.duration:.2f} "
                      f"s, {len(result.result.choices)} phones) from {result.source}")
            self.synthesisFinished.emit(result)
        elif kind == "face":
            self.faces.job_done(result)
        elif kind == "acoustic":
            self.any_speech.job_done(result)
        elif kind == "predictor":
            self._load_predictor()
            self._say(result[2])
            self.method_picker.set_choice("learned")
        else:
            kind, path, text = result
            self._say(text)
            self.exportFinished.emit(kind, str(path))

    def _job_failed(self, kind: str, message: str) -> None:
        if kind == "synthesis":
            self._error(f"Synthesis failed: {message}")
            self.synthesisFailed.emit(message)
        elif kind == "face":
            self._error(f"The face could not be rendered: {message}")
        elif kind in ("predictor", "acoustic"):
            self._error(f"Training the {'acoustic ' * (kind == 'acoustic')}predictor failed: "
                        f"{message}")
        else:
            self._error(f"Export ({kind}) failed: {message}")
            self.exportFailed.emit(kind, message)

    def _job_cancelled(self, kind: str) -> None:
        self._say(f"{kind.capitalize()} cancelled")
        if kind == "synthesis":
            self.synthesisCancelled.emit()

    def _update_buttons(self) -> None:
        ready = self.codebook is not None and self.model is not None
        busy = self.run_bar.busy()
        self.synth_button.setEnabled(ready and not busy)
        self.export_bar.set_ready(self.utterance is not None and not busy)

    # ------------------------------------------------------------------ export
    def export_mp4(self, path=None) -> Job | None:
        """Render the utterance to an H.264 + AAC mp4 with its audio (background Job)."""
        return self._export("mp4", path)

    def export_png(self, folder=None) -> Job | None:
        """Write every frame as ``folder/frame_00000.png`` ... (background Job)."""
        return self._export("png", folder)

    def export_csv(self, path=None) -> Job | None:
        """Write the smoothed trajectory (frame, time, p1..pk, q1..ql) as CSV (background)."""
        return self._export("csv", path)

    def _export(self, kind: str, path) -> Job | None:
        """Export to ``path`` (None: ask); None when there is nothing to export, no target,
        or a job is running."""
        path = Path(path) if path is not None else ask_target(self, kind, self.utterance)
        if path is None or self.utterance is None:
            return None
        path, run = export_work(kind, path, self.utterance, self.model, self.frame_size())
        if self.run_bar.busy():
            self._say("Busy: wait for the running job or cancel it")
            return None
        self._say(f"Exporting {kind} to {path}...")
        return self.run_bar.start(kind, run)

    # ------------------------------------------------------------------ showing
    def set_utterance(self, utt: Utterance) -> None:
        """Show ``utt``: preview at frame 0, Fig. 3, the units table."""
        old = self.utterance
        self.utterance = utt
        res = utt.result
        self._owner = np.zeros(len(res), int)
        for k, ch in enumerate(res.choices):
            self._owner[ch.frames[0]:ch.frames[1]] = k
        self.playback.load(len(res), res.fps, utt.audio)
        self.results.set_utterance(utt, self.playback.note)
        self._draw_curves()
        self.notes_label.setText(notes_text(utt))
        self.frame = -1
        self.show_frame(0)
        self._update_buttons()
        if old is not None and old.workdir is not None and old.workdir != utt.workdir:
            shutil.rmtree(old.workdir, ignore_errors=True)

    def _clear_utterance(self) -> None:
        self.playback.stop()
        self.playback.load(0, 25.0, None)
        if self.utterance is not None and self.utterance.workdir is not None:
            shutil.rmtree(self.utterance.workdir, ignore_errors=True)
        self.utterance = None
        self.results.clear(self._audio_device_text())
        self.notes_label.setText("")
        self._update_buttons()

    def _draw_curves(self) -> None:
        if self.utterance is not None:
            self.results.draw_parameter(self.utterance, self.parameter,
                                        self.parameter_names()[self.parameter])

    def set_parameter(self, which) -> None:
        """The parameter of the Fig. 3 plot: an index into :meth:`parameter_names` or a name."""
        names = self.parameter_names()
        idx = names.index(which) if isinstance(which, str) else int(which)
        if not 0 <= idx < len(names):
            raise ValueError(f"no parameter {which!r}; the codebook has {', '.join(names)}")
        self.parameter = idx
        self.trajectory.select_parameter(idx)
        self._draw_curves()

    def show_frame(self, k: int) -> None:
        """Show frame ``k`` of the utterance (and the original's frame at the same time)."""
        utt = self.utterance
        if utt is None:
            return
        k = int(np.clip(k, 0, len(utt.result) - 1))
        self.results.show_frame(utt, k, int(self._owner[k]), select=k != self.frame)
        self.frame = k
        self.frameShown.emit(k)

    def seek(self, k: int) -> None:
        """Go to frame ``k`` (the audio follows while playing)."""
        if self.utterance is not None:
            self.playback.seek(k)

    def seek_unit(self, k: int) -> None:
        """Go to the first frame of target phone ``k``."""
        if self.utterance is not None and 0 <= k < len(self.utterance.result.choices):
            self.seek(self.utterance.result.choices[k].frames[0])

    def play(self) -> None:
        self.playback.play()

    def pause(self) -> None:
        self.playback.pause()

    def toggle_play(self) -> None:
        self.playback.toggle()

    def is_playing(self) -> bool:
        return self.playback.playing

    def _playing_changed(self, playing: bool) -> None:
        self.preview.set_playing(playing)
        self.preview.audio_label.setText(self.playback.note)
        self.playingChanged.emit(playing)

    # ------------------------------------------------------------------ messages
    def _show_message(self, text: str) -> None:
        self.message_bar.show_message(text)

    def _error(self, text: str) -> None:
        self._show_message(text)
        self._say(text)

    def _say(self, text: str) -> None:
        self.export_bar.say(text)
        self.session.status.emit(text)

    def fit_view(self) -> None:
        """Re-fit the plots (the main window's screenshot calls it)."""
        self.results.fit()

    def prepare_screenshot(self) -> None:
        """For ``workbench gui --screenshot``: synthesise the first held-out sentence and show
        its middle frame (waits for the background job, at most a minute)."""
        import time as _time

        if self.codebook is None or self.is_busy():
            return
        self.input_panel.set_mode("heldout")
        if not self.synthesise():
            return
        t0 = _time.monotonic()
        while self.is_busy() and _time.monotonic() - t0 < 60:
            QtWidgets.QApplication.processEvents()
            _time.sleep(0.01)
        QtWidgets.QApplication.processEvents()
        if self.utterance is not None:
            self.seek(len(self.utterance.frames) // 2)

    def shutdown(self, timeout_ms: int = 15000) -> None:
        """Stop playback, cancel a running job and wait for it, remove the temporary files."""
        self.playback.stop()
        self.any_speech.stop()
        self.run_bar.shutdown(timeout_ms)
        self._tmp.cleanup()

