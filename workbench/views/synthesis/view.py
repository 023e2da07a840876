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
  an audio device the frames play on a timer and the view says so (:mod:`synth_playback`);
* **Fig. 3** -- a parameter's original (held-out), unsmoothed and smoothed trajectories over the
  phone tier on one time axis, joins between units marked; **units** -- per target phone the
  phone used (fallbacks marked) and the examples chosen (sentence, context, weight);
* **export** -- mp4 (H.264 + AAC, :func:`core.render.render_video`), PNG frames
  (:func:`core.render.write_png_frames`), CSV (:func:`core.render.write_trajectory_csv`), each
  in a background Job.

Every failure (unknown words, no codebook or model, Festival missing, unreadable files) is a
message in the view, never a traceback.

:class:`SynthView` is assembled from mixins: its widgets (:mod:`synth_layout`), loading the
codebook and model (:mod:`synth_loading`) and export (:mod:`synth_export`); the panels are in
:mod:`synth_panels` and :mod:`synth_result_panels`, the playback clock in :mod:`synth_playback`.
"""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtWidgets

from core.synthesis import Utterance, compute_utterance, reweight_codebook
from workbench.jobs import Job
from workbench.views.synth_export import SynthExportMixin
from workbench.views.synth_layout import SynthLayoutMixin
from workbench.views.synth_loading import (CODEBOOK_FILE, MODEL_FILE, NO_PROJECT_TEXT,
                                           SynthLoadingMixin)
from workbench.views.synth_playback import Playback
from workbench.views.train_worker import error_text

__all__ = ["SynthView", "Utterance", "compute_utterance", "reweight_codebook",
           "CODEBOOK_FILE", "MODEL_FILE", "NO_PROJECT_TEXT"]


class SynthView(SynthLayoutMixin, SynthLoadingMixin, SynthExportMixin, QtWidgets.QWidget):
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

    def _audio_device_text(self) -> str:
        if self.playback.device:
            return "Audio plays through the default output device."
        return (f"Audio output is unavailable ({self.playback.device_note}): previews play "
                "silently on a timer; exported videos keep their sound.")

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

