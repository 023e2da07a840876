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
* **Synthesise** runs :func:`compute_utterance` (phones -> :func:`core.synth.synthesize_parameters`
  -> :func:`core.render.render_frames`, and the original's trajectory and frames for a held-out
  sentence) in a background :class:`workbench.jobs.Job` with a progress bar and Cancel;
* **preview** -- the frames with Play / Pause and a scrub slider; the audio through QtMultimedia
  with the frame following the audio position (``frame = position_ms * fps / 1000``); without
  an audio device the frames play on a timer and the view says so (:mod:`synth_panels`);
* **Fig. 3** -- a parameter's original (held-out), unsmoothed and smoothed trajectories over the
  phone tier on one time axis, joins between units marked; **units** -- per target phone the
  phone used (fallbacks marked) and the examples chosen (sentence, context, weight);
* **export** -- mp4 (H.264 + AAC, :func:`core.render.render_video`), PNG frames
  (:func:`core.render.write_png_frames`), CSV (:func:`core.render.write_trajectory_csv`), each
  in a background Job.

Every failure (unknown words, no codebook or model, Festival missing, unreadable files) is a
message in the view, never a traceback.
"""
from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtWidgets

from core.utterance import Utterance, _sha256, compute_utterance, reweight_codebook
from workbench.jobs import Job, JobBar
from workbench.views.synth_panels import (InputPanel, Playback, PreviewPanel, SettingsPanel,
                                          TrajectoryPanel, UnitsTable)
from workbench.views.train_worker import error_text

__all__ = ["SynthView", "Utterance", "compute_utterance", "reweight_codebook",
           "CODEBOOK_FILE", "MODEL_FILE", "NO_PROJECT_TEXT"]

CODEBOOK_FILE = "codebook.npz"
MODEL_FILE = "model.npz"
NO_PROJECT_TEXT = "Open a project (a sample folder with its codebook) to synthesise."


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
        self.job: Job | None = None
        self._job_kind = ""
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
        self.load()

    # ------------------------------------------------------------------ layout
    def _build_ui(self) -> None:
        lay = QtWidgets.QVBoxLayout(self)
        self.message = QtWidgets.QLabel(NO_PROJECT_TEXT, wordWrap=True)
        self.message.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
        self.message.setStyleSheet("padding: 6px; background: #fde8e4; color: #7a1a0a;")
        head = QtWidgets.QHBoxLayout()
        head.addWidget(self.message, 1)
        self.reload_button = QtWidgets.QPushButton("Reload")
        self.reload_button.setToolTip("Read PROJECT/codebook.npz and the model again (after "
                                      "building a new codebook)")
        self.reload_button.clicked.connect(lambda: self.load(self.directory))
        head.addWidget(self.reload_button, 0, QtCore.Qt.AlignmentFlag.AlignTop)
        lay.addLayout(head)
        self.content = QtWidgets.QWidget()
        cl = QtWidgets.QVBoxLayout(self.content)
        cl.setContentsMargins(0, 0, 0, 0)
        top = QtWidgets.QHBoxLayout()
        self.input_panel = InputPanel()
        self.input_panel.setMaximumHeight(110)
        self.input_panel.submitted.connect(lambda: self.synthesise())
        self.text_edit = self.input_panel.text_edit
        top.addWidget(self.input_panel, 3)
        right = QtWidgets.QVBoxLayout()
        self.settings_panel = SettingsPanel()
        right.addWidget(self.settings_panel)
        row = QtWidgets.QHBoxLayout()
        self.synth_button = QtWidgets.QPushButton("Synthesise")
        self.synth_button.setToolTip("Unit selection, smoothing and rendering in the background")
        self.synth_button.clicked.connect(lambda: self.synthesise())
        self.job_bar = JobBar()
        row.addWidget(self.synth_button)
        row.addWidget(self.job_bar, 1)
        right.addLayout(row)
        top.addLayout(right, 2)
        cl.addLayout(top)

        split = QtWidgets.QSplitter(QtCore.Qt.Orientation.Horizontal)
        self.preview = PreviewPanel()
        self.preview.playClicked.connect(self.toggle_play)
        self.preview.scrubbed.connect(self.seek)
        split.addWidget(self.preview)
        side = QtWidgets.QSplitter(QtCore.Qt.Orientation.Vertical)
        self.trajectory = TrajectoryPanel()
        self.trajectory.parameterPicked.connect(self.set_parameter)
        self.trajectory.phoneClicked.connect(self.seek_unit)
        self.units_table = UnitsTable()
        self.units_table.unitClicked.connect(self.seek_unit)
        side.addWidget(self.trajectory)
        side.addWidget(self.units_table)
        side.setSizes([330, 250])
        split.addWidget(side)
        split.setSizes([520, 680])
        cl.addWidget(split, 1)

        bottom = QtWidgets.QHBoxLayout()
        self.export_mp4_button = QtWidgets.QPushButton("Export mp4...")
        self.export_mp4_button.setToolTip("H.264 + AAC video with the utterance's audio")
        self.export_mp4_button.clicked.connect(lambda: self.export_mp4())
        self.export_png_button = QtWidgets.QPushButton("Export PNG frames...")
        self.export_png_button.clicked.connect(lambda: self.export_png())
        self.export_csv_button = QtWidgets.QPushButton("Export CSV...")
        self.export_csv_button.setToolTip("frame, time, p1..pk, q1..ql (smoothed, raw values)")
        self.export_csv_button.clicked.connect(lambda: self.export_csv())
        self.status_label = QtWidgets.QLabel("")
        self.status_label.setSizePolicy(QtWidgets.QSizePolicy.Policy.Ignored,
                                        QtWidgets.QSizePolicy.Policy.Preferred)
        for w in (self.export_mp4_button, self.export_png_button, self.export_csv_button):
            bottom.addWidget(w)
        bottom.addWidget(self.status_label, 1)
        cl.addLayout(bottom)
        self.notes_label = QtWidgets.QLabel("")
        self.notes_label.setWordWrap(True)
        self.notes_label.setStyleSheet("color: #555;")
        cl.addWidget(self.notes_label)
        lay.addWidget(self.content, 1)
        self.content.setEnabled(False)
        self.preview.audio_label.setText(self._audio_device_text())
        self._update_buttons()

    def _audio_device_text(self) -> str:
        if self.playback.device:
            return "Audio plays through the default output device."
        return (f"Audio output is unavailable ({self.playback.device_note}): previews play "
                "silently on a timer; exported videos keep their sound.")

    # ------------------------------------------------------------------ loading
    def load(self, directory=None) -> bool:
        """Read ``directory``'s (default: the session project's) codebook and its model;
        False, with the reason in the view, if either is missing or unreadable."""
        from core.codebook import Codebook

        if self.job is not None and self._job_kind == "synthesis":
            self.job.cancel()
        self._clear_utterance()
        if directory is None and self.session.project is not None:
            directory = self.session.project.directory
        self.directory = Path(directory) if directory is not None else None
        self.codebook, self.model, self._reweighted, self._manifest = None, None, None, {}
        self.content.setEnabled(False)
        if self.directory is None:
            return self._not_ready(NO_PROJECT_TEXT)
        path = self.directory / CODEBOOK_FILE
        if not path.exists():
            return self._not_ready(
                f"No synthesis codebook in {self.directory}: build it in the Codebook tab or "
                f"run  workbench codebook {self.directory}")
        try:
            self.codebook = Codebook.load(path)
        except Exception as exc:  # a corrupt file is a message
            return self._not_ready(f"Cannot read the codebook {path}: {error_text(exc)}")
        try:
            mf = self.directory / "project.json"
            self._manifest = json.loads(mf.read_text(encoding="utf-8")) if mf.exists() else {}
        except (OSError, ValueError):
            self._manifest = {}
        cb = self.codebook
        names = self.parameter_names()
        self.parameter = 0
        self.trajectory.set_parameters(names, 0)
        self.settings_panel.set_codebook_gamma(cb.gamma)
        self.input_panel.set_heldout([(s, self._sentence_text(s)) for s, sp in
                                      zip(cb.sentences, cb.splits) if sp == "test"])
        self.codebookChanged.emit(cb)
        return self._resolve_model()

    def _not_ready(self, text: str) -> bool:
        self._show_message(text)
        self._say(text.split(":")[0])
        self._update_buttons()
        return False

    def _resolve_model(self) -> bool:
        """The model the codebook's parameters belong to: PROJECT/model.npz, else the store's
        latest (session.model), whichever has the codebook's shape and appearance counts."""
        from core.model_io import load_model

        cb = self.codebook
        k, K = cb.n_shape, len(cb.scale)
        tried, notes = [], []
        path = self.directory / MODEL_FILE
        cands = []
        if path.exists():
            try:
                cands.append((f"{MODEL_FILE}", load_model(path)))
            except Exception as exc:
                tried.append(f"{path.name} is unreadable ({error_text(exc)})")
        if self.session.model is not None:
            cands.append(("the project's latest model", self.session.model))
        for name, m in cands:
            if m.shape.n_modes == k and m.shape.n_modes + m.appearance.n_modes == K:
                self.model, self.model_source = m, name
                break
            tried.append(f"{name} has {m.shape.n_modes} + {m.appearance.n_modes} modes")
        if self.model is None:
            why = "; ".join(tried) or "no model.npz and no model in the project"
            return self._not_ready(f"No face model matches the codebook ({k} shape + {K - k} "
                                   f"appearance parameters): {why}. Train one and rebuild the "
                                   "codebook.")
        want = cb.settings.get("model_sha256")
        if self.model_source == MODEL_FILE and want:
            try:
                if _sha256(path) != want:
                    notes.append(f"{MODEL_FILE} has changed since the codebook was built: "
                                 "rebuild the codebook for faithful faces")
            except OSError:
                pass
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
        if self.codebook is None:
            return []
        k, K = self.codebook.n_shape, len(self.codebook.scale)
        return [f"p{i + 1}" for i in range(k)] + [f"q{i + 1}" for i in range(K - k)]

    def _sentence_entry(self, sid: str) -> dict:
        for src in self._manifest.get("sources", []):
            for s in src.get("sentences", []) or []:
                if s.get("id") == sid:
                    return s
        return {}

    def _sentence_text(self, sid: str) -> str:
        text = self._sentence_entry(sid).get("text")
        if not text:
            text = " ".join(w.word for w in self.codebook.alignments[sid].words)
        return text

    def sentence_video(self, sid: str) -> Path | None:
        """The held-out sentence's video: from project.json, else the store's media."""
        video = self._sentence_entry(sid).get("video")
        if video and (self.directory / video).is_file():
            return self.directory / video
        project = self.session.project
        if project is not None:
            try:
                p = Path(project.media_path(sid))
                return p if p.is_file() else None
            except Exception:
                return None
        return None

    def frame_size(self):
        """(H, W) of the frames: the project's frame size (as ``workbench``'s make_video)."""
        fs = self._manifest.get("frame_size")
        return (int(fs[0]), int(fs[1])) if fs else None

    # ------------------------------------------------------------------ synthesis
    def _gamma(self) -> float:
        """The gamma asked for (the codebook's own when the spin box shows it, rounded)."""
        spin, g = self.settings_panel.gamma_spin, float(self.codebook.gamma)
        v = float(spin.value())
        return g if abs(v - round(g, spin.decimals())) <= 0.5 * 10 ** -spin.decimals() else v

    def reweighted_codebook(self):
        """The codebook with the gamma of the settings (cached: the synthesiser indexes it)."""
        g = self._gamma()
        if self._reweighted is None or self._reweighted.gamma != g:
            self._reweighted = reweight_codebook(self.codebook, g)
        return self._reweighted

    def synthesise(self) -> bool:
        """Start synthesising the current input in the background; False (with a message)
        when it cannot start."""
        if self.job is not None:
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
        model, size, base = self.model, self.frame_size(), self.codebook
        fps = float(base.settings.get("fps", 25.0))

        def run(progress, cancel):
            utt = compute_utterance(request, cb, model, n_best=settings["n_best"],
                                    context=settings["context"],
                                    smoothing=settings["smoothing"], fps=fps, size=size,
                                    workdir=workdir, progress=progress, cancel=cancel)
            utt.codebook = base
            return utt

        self._start_job("synthesis", run)
        self._show_message("")
        self._say("Synthesising...")
        self.synthesisStarted.emit()
        return True

    def cancel(self) -> None:
        """Cancel the running job (synthesis or export)."""
        if self.job is not None:
            self.job.cancel()

    def is_busy(self) -> bool:
        return self.job is not None

    def _start_job(self, kind: str, fn) -> Job:
        self._job_kind = kind
        job = Job(fn, self)
        job.progress.connect(self._job_progress)
        job.succeeded.connect(self._job_succeeded)
        job.failed.connect(self._job_failed)
        job.cancelled.connect(self._job_cancelled)
        job.finished.connect(self._job_finished)
        self.job = job
        self._update_buttons()
        self.job_bar.run(job)
        return job

    def _job_progress(self, fraction: float, message: str) -> None:
        if self._job_kind == "synthesis":
            self.synthesisProgress.emit(fraction, message)

    def _job_succeeded(self, result) -> None:
        if self._job_kind == "synthesis":
            if result.codebook is not self.codebook:  # the project changed meanwhile
                if result.workdir is not None:
                    shutil.rmtree(result.workdir, ignore_errors=True)
                return
            self.set_utterance(result)
            self._say(f"Synthesised {len(result.result)} frames ({result.result.duration:.2f} "
                      f"s, {len(result.result.choices)} phones) from {result.source}")
            self.synthesisFinished.emit(result)
        else:
            kind, path, text = result
            self._say(text)
            self.exportFinished.emit(kind, str(path))

    def _job_failed(self, message: str) -> None:
        if self._job_kind == "synthesis":
            self._error(f"Synthesis failed: {message}")
            self.synthesisFailed.emit(message)
        else:
            self._error(f"Export ({self._job_kind}) failed: {message}")
            self.exportFailed.emit(self._job_kind, message)

    def _job_cancelled(self) -> None:
        self._say(f"{self._job_kind.capitalize()} cancelled")
        if self._job_kind == "synthesis":
            self.synthesisCancelled.emit()

    def _job_finished(self) -> None:
        job, self.job = self.job, None
        if self.job_bar.job is job:
            self.job_bar.job = None     # the bar must not touch the deleted job later
        if job is not None:
            job.wait()
            job.deleteLater()
        self._update_buttons()

    def _update_buttons(self) -> None:
        ready = self.codebook is not None and self.model is not None
        self.synth_button.setEnabled(ready and self.job is None)
        self.reload_button.setEnabled(self.job is None and (self.directory is not None
                                                            or self.session.project is not None))
        has = self.utterance is not None and self.job is None
        for b in (self.export_mp4_button, self.export_png_button, self.export_csv_button):
            b.setEnabled(has)

    # ------------------------------------------------------------------ showing
    def set_utterance(self, utt: Utterance) -> None:
        """Show ``utt``: preview at frame 0, Fig. 3, the units table."""
        old = self.utterance
        self.utterance = utt
        res = utt.result
        n = len(res)
        self._owner = np.zeros(n, int)
        for k, ch in enumerate(res.choices):
            self._owner[ch.frames[0]:ch.frames[1]] = k
        self.playback.load(n, res.fps, utt.audio)
        title = f"original ({utt.sentence})" if utt.original_frames is not None else None
        self.preview.set_count(n, title)
        self.preview.audio_label.setText(self.playback.note)
        self.trajectory.set_tier(list(res.segments))
        self.trajectory.set_joins(res.times[res.joins] if len(res.joins) else [])
        self._draw_curves()
        self.units_table.set_choices(res.choices, res.notes)
        lam = "off" if res.lam is None else \
            f"lambda {np.min(res.lam):.3g}-{np.max(res.lam):.3g}"
        s = res.settings
        self.notes_label.setText(
            f"{utt.source}: {utt.label}  |  N = {s['n_best']}, C = {s['context']}, smoothing "
            f"{lam}, gamma = {utt.gamma:.4g}" + ("  |  " + "; ".join(res.notes) if res.notes
                                                 else ""))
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
        self.preview.clear()
        self.preview.audio_label.setText(self._audio_device_text())
        self.trajectory.clear()
        self.units_table.setRowCount(0)
        self.notes_label.setText("")
        self._update_buttons()

    def _draw_curves(self) -> None:
        utt, m = self.utterance, self.parameter
        if utt is None:
            return
        res = utt.result
        orig = utt.original[:, m] if utt.original is not None else None
        self.trajectory.set_curves(res.times, res.unsmoothed[:, m], res.params[:, m], orig,
                                   self.parameter_names()[m])

    def set_parameter(self, which) -> None:
        """The parameter of the Fig. 3 plot: an index into :meth:`parameter_names` or a name."""
        names = self.parameter_names()
        idx = names.index(which) if isinstance(which, str) else int(which)
        if not 0 <= idx < len(names):
            raise ValueError(f"no parameter {which!r}; the codebook has {', '.join(names)}")
        self.parameter = idx
        combo = self.trajectory.param_combo
        if combo.currentIndex() != idx:
            combo.blockSignals(True)
            combo.setCurrentIndex(idx)
            combo.blockSignals(False)
        self._draw_curves()

    def show_frame(self, k: int) -> None:
        """Show frame ``k`` of the utterance (and the original's frame at the same time)."""
        utt = self.utterance
        if utt is None:
            return
        res = utt.result
        k = int(np.clip(k, 0, len(res) - 1))
        orig = utt.original_frames[utt.original_index[k]] \
            if utt.original_frames is not None else None
        unit = int(self._owner[k])
        ch = res.choices[unit]
        t = float(res.times[k])
        self.preview.show_frame(k, utt.frames[k], orig,
                                f"frame {k + 1}/{len(res)}  {t:.2f} s  /{ch.target.lower()}/")
        self.trajectory.set_cursor(t)
        if k != self.frame:
            self.units_table.select_unit(unit)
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

    # ------------------------------------------------------------------ export
    def _export_target(self, path, title: str, filt: str, folder: bool = False):
        if path is not None:
            return Path(path)
        stem = "utterance" if self.utterance is None else (self.utterance.sentence or "utterance")
        if folder:
            got = QtWidgets.QFileDialog.getExistingDirectory(self, title)
        else:
            got, _ = QtWidgets.QFileDialog.getSaveFileName(self, title, stem, filt)
        return Path(got) if got else None

    def _export(self, kind: str, path, fn) -> Job | None:
        if self.utterance is None:
            self._say("Synthesise something first")
            return None
        if self.job is not None:
            self._say("Busy: wait for the running job or cancel it")
            return None
        self._say(f"Exporting {kind} to {path}...")
        return self._start_job(kind, fn)

    def export_mp4(self, path=None) -> Job | None:
        """Render the utterance to an H.264 + AAC mp4 with its audio (background Job)."""
        path = self._export_target(path, "Export mp4", "MPEG-4 video (*.mp4)")
        if path is None or self.utterance is None:
            return None
        if path.suffix.lower() != ".mp4":
            path = path.with_suffix(".mp4")
        from core.render import render_video

        utt, model, size = self.utterance, self.model, self.frame_size()

        def run(progress, cancel):
            info = render_video(model, utt.result, path, audio=str(utt.audio) if utt.audio
                                else None, size=size or utt.frames.shape[1:3],
                                progress=progress, cancel=cancel)
            return ("mp4", path, f"Wrote {path}: {info.n_frames} frames, "
                                 f"{'with' if info.has_audio else 'without'} audio")

        return self._export("mp4", path, run)

    def export_png(self, folder=None) -> Job | None:
        """Write every frame as ``folder/frame_00000.png`` ... (background Job)."""
        folder = self._export_target(folder, "Export PNG frames into a folder", "", True)
        if folder is None or self.utterance is None:
            return None
        from core.render import write_png_frames

        frames = self.utterance.frames

        def run(progress, cancel):
            paths = write_png_frames(iter(frames), folder, n_frames=len(frames),
                                     progress=progress, cancel=cancel)
            return ("png", folder, f"Wrote {len(paths)} PNG frames to {folder}")

        return self._export("png", folder, run)

    def export_csv(self, path=None) -> Job | None:
        """Write the smoothed trajectory (frame, time, p1..pk, q1..ql) as CSV (background)."""
        path = self._export_target(path, "Export trajectory CSV", "CSV (*.csv)")
        if path is None or self.utterance is None:
            return None
        from core.render import write_trajectory_csv

        res = self.utterance.result

        def run(progress, cancel):
            progress(0.0, "writing")
            write_trajectory_csv(path, res)
            return ("csv", path, f"Wrote {path}: {len(res)} frames")

        return self._export("csv", path, run)

    # ------------------------------------------------------------------ messages
    def _show_message(self, text: str) -> None:
        self.message.setText(text)
        self.message.setVisible(bool(text))

    def _error(self, text: str) -> None:
        self._show_message(text)
        self._say(text)

    def _say(self, text: str) -> None:
        self.status_label.setText(text)
        self.status_label.setToolTip(text)
        self.session.status.emit(text)

    def fit_view(self) -> None:
        """Re-fit the plots (the main window's screenshot calls it)."""
        self.trajectory.plot.enableAutoRange()
        for pane in (self.preview.synth_pane, self.preview.original_pane):
            pane.vb.autoRange(padding=0.0)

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
        if self.job is not None:
            self.job.cancel()
            self.job.wait(timeout_ms)
        self._tmp.cleanup()

