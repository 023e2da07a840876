"""Panels of the Synthesis view: the input, the settings, the playback clock, the preview, the
Fig. 3 trajectory plot and the units table.

They draw what they are given and emit signals; the state (codebook, model, the synthesised
utterance, the frame shown) lives in :class:`workbench.views.synth_view.SynthView`.

Playback (:class:`Playback`): with an audio output device the utterance's wav plays through
QtMultimedia (``QMediaPlayer`` + ``QAudioOutput``) and the frame shown follows the audio
position, ``frame = floor(position_ms * fps / 1000)`` (the player reports its position in
steps of ~40-60 ms, so between reports the position is extrapolated on a monotonic clock from
the last one). Without a device (no sound server, as on a headless machine), or without a
soundtrack, or when the player fails, the same clock runs on a ``QTimer`` alone and
:attr:`Playback.note` says why there is no sound.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

from core.phones import SILENCE
from workbench.views.codebook_panels import TierItem

__all__ = ["InputPanel", "SettingsPanel", "Playback", "PreviewPanel", "TrajectoryPanel",
           "UnitsTable", "MODES", "SMOOTHING", "context_text", "audio_outputs"]

#: input modes, in the order of the input tabs: (key, tab title).
MODES = (("text", "Text"), ("phones", "Phone file"), ("audio", "Audio + transcript"),
         ("heldout", "Held-out sentence"))
#: smoothing choices: (combo text, key) -- "weight" uses the lambda spin box.
SMOOTHING = (("GCV", "gcv"), ("off", "off"), ("weight \u03bb", "weight"))
PHONE_FILTER = "Phone alignments (*.lab *.TextGrid *.textgrid *.csv *.segs);;All files (*)"
AUDIO_FILTER = "Audio (*.wav *.flac *.mp3 *.ogg *.mp4 *.m4a);;All files (*)"
AXIS_WIDTH = 58


def audio_outputs() -> tuple[bool, str]:
    """(is there an audio output device, why not). Never raises."""
    try:
        from PySide6 import QtMultimedia
    except Exception as exc:  # QtMultimedia or its system libraries missing
        return False, f"QtMultimedia is not available ({exc})"
    try:
        devices = QtMultimedia.QMediaDevices.audioOutputs()
    except Exception as exc:
        return False, f"no audio devices ({exc})"
    if not devices:
        return False, "no audio output device (no sound server)"
    return True, ""


def context_text(left, right, phone: str) -> str:
    """``left`` (nearest first) and ``right`` phones around ``phone``: ``"sil dh [ah] k"``."""
    lo = " ".join(p.lower() for p in reversed(list(left)))
    hi = " ".join(p.lower() for p in right)
    return " ".join(x for x in (lo, f"[{phone.lower()}]", hi) if x)


def _browse_row(placeholder: str, tip: str) -> tuple[QtWidgets.QWidget, QtWidgets.QLineEdit,
                                                      QtWidgets.QPushButton]:
    w = QtWidgets.QWidget()
    lay = QtWidgets.QHBoxLayout(w)
    lay.setContentsMargins(0, 0, 0, 0)
    edit = QtWidgets.QLineEdit()
    edit.setPlaceholderText(placeholder)
    edit.setToolTip(tip)
    button = QtWidgets.QPushButton("Browse...")
    lay.addWidget(edit, 1)
    lay.addWidget(button)
    return w, edit, button


# ------------------------------------------------------------------------------ input
class InputPanel(QtWidgets.QTabWidget):
    """The paper's inputs (Section 4), one tab each: text (Festival), a phone file (HTK
    ``.lab`` / TextGrid / CSV / ``.segs``, with an optional soundtrack), audio + transcript
    (pocketsphinx forced alignment), or a held-out sentence of the codebook.

    Signal: ``submitted()`` (Return in a text field).
    """

    submitted = QtCore.Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setDocumentMode(True)
        # text
        page = QtWidgets.QWidget()
        lay = QtWidgets.QVBoxLayout(page)
        self.text_edit = QtWidgets.QLineEdit()
        self.text_edit.setPlaceholderText("Type a sentence; Festival gives its phones, "
                                          "durations and audio")
        self.text_edit.returnPressed.connect(self.submitted)
        self.lts_check = QtWidgets.QCheckBox("Allow words outside CMUdict (Festival guesses "
                                             "them by letter-to-sound rules)")
        lay.addWidget(self.text_edit)
        lay.addWidget(self.lts_check)
        lay.addStretch(1)
        self.addTab(page, MODES[0][1])
        # phone file
        page = QtWidgets.QWidget()
        form = QtWidgets.QFormLayout(page)
        row, self.phones_edit, self.phones_browse = _browse_row(
            "an HTK .lab, TextGrid, CSV or Festival .segs file", "The target phones and times")
        self.phones_browse.clicked.connect(
            lambda: self._pick(self.phones_edit, "Phone file", PHONE_FILTER))
        form.addRow("Phones", row)
        row, self.phones_audio_edit, self.phones_audio_browse = _browse_row(
            "optional: the soundtrack for playback and export", "A wav (or any audio file)")
        self.phones_audio_browse.clicked.connect(
            lambda: self._pick(self.phones_audio_edit, "Soundtrack", AUDIO_FILTER))
        form.addRow("Audio", row)
        self.addTab(page, MODES[1][1])
        # audio + transcript
        page = QtWidgets.QWidget()
        form = QtWidgets.QFormLayout(page)
        row, self.audio_edit, self.audio_browse = _browse_row(
            "speech to align (pocketsphinx, 16 kHz mono is best)", "The utterance's audio")
        self.audio_browse.clicked.connect(
            lambda: self._pick(self.audio_edit, "Audio", AUDIO_FILTER))
        form.addRow("Audio", row)
        self.transcript_edit = QtWidgets.QLineEdit()
        self.transcript_edit.setPlaceholderText("what is said, word for word")
        self.transcript_edit.returnPressed.connect(self.submitted)
        form.addRow("Transcript", self.transcript_edit)
        self.addTab(page, MODES[2][1])
        # held-out
        page = QtWidgets.QWidget()
        lay = QtWidgets.QVBoxLayout(page)
        self.heldout_combo = QtWidgets.QComboBox()
        self.heldout_combo.setToolTip("A 'test' sentence of the codebook: synthesised with its "
                                      "own phone timings, shown beside its original video, "
                                      "played with its original audio")
        lay.addWidget(self.heldout_combo)
        lay.addStretch(1)
        self.addTab(page, MODES[3][1])

    def _pick(self, edit: QtWidgets.QLineEdit, title: str, filt: str) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(self, title, edit.text(), filt)
        if path:
            edit.setText(path)

    def mode(self) -> str:
        return MODES[max(self.currentIndex(), 0)][0]

    def set_mode(self, mode: str) -> None:
        self.setCurrentIndex([k for k, _ in MODES].index(mode))

    def set_heldout(self, items: list[tuple[str, str]]) -> None:
        """Held-out sentences ``(id, text)``."""
        self.heldout_combo.clear()
        for sid, text in items:
            self.heldout_combo.addItem(f"{sid}: {text}" if text else sid, sid)
        self.setTabEnabled(3, bool(items))

    def request(self) -> dict:
        """The current input as a dict (``mode`` plus its fields; empty fields are None)."""
        def val(edit):
            return edit.text().strip() or None

        mode = self.mode()
        if mode == "text":
            return {"mode": mode, "text": val(self.text_edit), "lts": self.lts_check.isChecked()}
        if mode == "phones":
            return {"mode": mode, "phones": val(self.phones_edit),
                    "audio": val(self.phones_audio_edit)}
        if mode == "audio":
            return {"mode": mode, "audio": val(self.audio_edit),
                    "transcript": val(self.transcript_edit)}
        return {"mode": mode, "sentence": self.heldout_combo.currentData()}


# ------------------------------------------------------------------------------ settings
class SettingsPanel(QtWidgets.QWidget):
    """N, C, smoothing (GCV / off / a fixed lambda) and gamma.

    gamma re-weights the similarity matrix: ``S = exp(-gamma_cb D)`` in the codebook, so
    ``S' = S ** (gamma / gamma_cb) = exp(-gamma D)`` (Eq. 4 with another gamma); the ranking
    of contexts by Eq. 5 changes only through the sums, the blend weights change more.
    """

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.n_spin = QtWidgets.QSpinBox(minimum=1, maximum=50, value=3)
        self.n_spin.setToolTip("N: codebook examples blended per target phone (paper: 1, 3, 5)")
        self.c_spin = QtWidgets.QSpinBox(minimum=0, maximum=6, value=1)
        self.c_spin.setToolTip("C: context width of Eq. 5 (1 = triphones, as in the paper)")
        self.smooth_combo = QtWidgets.QComboBox()
        for text, key in SMOOTHING:
            self.smooth_combo.addItem(text, key)
        self.smooth_combo.setToolTip("Cubic smoothing spline through each parameter: lambda by "
                                     "generalised cross-validation, none, or a fixed weight")
        self.lam_spin = QtWidgets.QDoubleSpinBox(minimum=0.0, maximum=1e6, value=10.0,
                                                 decimals=3)
        self.lam_spin.setStepType(QtWidgets.QAbstractSpinBox.StepType.AdaptiveDecimalStepType)
        self.lam_spin.setToolTip("The smoothing spline's lambda (time in frames; 0 interpolates)")
        self.lam_spin.setEnabled(False)
        self.smooth_combo.currentIndexChanged.connect(
            lambda _i: self.lam_spin.setEnabled(self.smooth_combo.currentData() == "weight"))
        self.gamma_spin = QtWidgets.QDoubleSpinBox(minimum=1e-4, maximum=1e4, value=1.0,
                                                   decimals=4)
        self.gamma_spin.setStepType(QtWidgets.QAbstractSpinBox.StepType.AdaptiveDecimalStepType)
        self.gamma_spin.setToolTip(
            "gamma of Eq. 4, S = exp(-gamma D). The codebook's S is re-weighted as "
            "S' = S ** (gamma / gamma_codebook) = exp(-gamma D): larger gamma, sharper "
            "similarities (more weight on the closest contexts)")
        self.gamma_reset = QtWidgets.QPushButton("Codebook \u03b3")
        self.gamma_reset.setToolTip("Back to the codebook's own gamma")
        self.codebook_gamma = 1.0
        self.gamma_reset.clicked.connect(lambda: self.gamma_spin.setValue(self.codebook_gamma))
        for w in (QtWidgets.QLabel("N"), self.n_spin, QtWidgets.QLabel("C"), self.c_spin,
                  QtWidgets.QLabel("Smoothing"), self.smooth_combo, self.lam_spin,
                  QtWidgets.QLabel("\u03b3"), self.gamma_spin, self.gamma_reset):
            lay.addWidget(w)

    def set_codebook_gamma(self, gamma: float) -> None:
        self.codebook_gamma = float(gamma)
        self.gamma_spin.setValue(float(gamma))

    def set_smoothing(self, value) -> None:
        """``"gcv"``, ``"off"`` / None, or a float lambda."""
        if value is None or value == "off":
            key = "off"
        elif isinstance(value, str):
            key = value
        else:
            key = "weight"
            self.lam_spin.setValue(float(value))
        self.smooth_combo.setCurrentIndex(self.smooth_combo.findData(key))

    def smoothing(self):
        key = self.smooth_combo.currentData()
        return float(self.lam_spin.value()) if key == "weight" else key

    def values(self) -> dict:
        return {"n_best": self.n_spin.value(), "context": self.c_spin.value(),
                "smoothing": self.smoothing(), "gamma": float(self.gamma_spin.value())}


# ------------------------------------------------------------------------------ playback
class Playback(QtCore.QObject):
    """The clock of the preview: frames at ``fps``, with the utterance's audio when possible.

    Signals: ``frameChanged(int)`` (the frame to show), ``playingChanged(bool)``.

    Parameters
    ----------
    audio : try QtMultimedia (False: always the silent timer, e.g. for tests).
    """

    frameChanged = QtCore.Signal(int)
    playingChanged = QtCore.Signal(bool)
    TICK_MS = 10

    def __init__(self, parent=None, audio: bool = True):
        super().__init__(parent)
        self.timer = QtCore.QTimer(self)
        self.timer.setTimerType(QtCore.Qt.TimerType.PreciseTimer)
        self.timer.setInterval(self.TICK_MS)
        self.timer.timeout.connect(self._tick)
        self.clock = QtCore.QElapsedTimer()
        self.device, why = audio_outputs() if audio else (False, "audio switched off")
        self.device_note = why
        self.player = self.output = None
        self.using_audio = False
        self.n, self.fps, self.frame, self.playing = 0, 25.0, 0, False
        self.note = ""
        self._origin_ms = 0.0       # position at the clock's start (timer mode)
        self._anchor = (0.0, 0)     # (player position ms, clock ms) at the last report

    @property
    def audio_available(self) -> bool:
        """Sound comes out: a device and a soundtrack that the player accepted."""
        return self.using_audio

    def _make_player(self) -> bool:
        if self.player is not None:
            return True
        try:
            from PySide6 import QtMultimedia

            self.player = QtMultimedia.QMediaPlayer(self)
            self.output = QtMultimedia.QAudioOutput(self)
            self.player.setAudioOutput(self.output)
            self.player.errorOccurred.connect(self._player_error)
            self.player.positionChanged.connect(self._player_position)
            return True
        except Exception as exc:
            self.player = self.output = None
            self.device, self.device_note = False, f"QtMultimedia failed ({exc})"
            return False

    def load(self, n_frames: int, fps: float, audio_path=None) -> None:
        """A new utterance of ``n_frames`` at ``fps``, with ``audio_path`` (or None)."""
        self.pause()
        self.n, self.fps, self.frame = int(n_frames), float(fps), 0
        self.using_audio = False
        if self.player is not None:
            self.player.setSource(QtCore.QUrl())
        if audio_path is None:
            self.note = "No soundtrack for this utterance: the frames play silently on a timer."
        elif not self.device or not self._make_player():
            self.note = (f"Audio output is unavailable ({self.device_note}): the frames play "
                         "on a timer, silently.")
        else:
            self.player.setSource(QtCore.QUrl.fromLocalFile(str(Path(audio_path).resolve())))
            self.using_audio = True
            self.note = f"Audio: {Path(audio_path).name} through the default output."

    def _player_error(self, error, message: str = "") -> None:
        if self.using_audio:
            pos = self._position_ms()
            self.using_audio = False
            self.note = (f"Audio playback failed ({message or error}): the frames play on a "
                         "timer, silently.")
            if self.playing:  # carry on from where the audio was, on the timer
                self._origin_ms = pos
                self.clock.restart()

    def _audio_running(self) -> bool:
        from PySide6 import QtMultimedia

        return self.player.playbackState() == QtMultimedia.QMediaPlayer.PlaybackState.PlayingState

    def _player_position(self, ms: int) -> None:
        # reports while stopped (e.g. the rewind at the end of the media) are not the clock
        if self.clock.isValid() and self.playing and self.using_audio and self._audio_running():
            self._anchor = (float(ms), self.clock.elapsed())

    def _position_ms(self) -> float:
        if not self.clock.isValid():
            return self._origin_ms
        now = self.clock.elapsed()
        if self.using_audio:
            pos, at = self._anchor
            if self._audio_running():  # extrapolate between the player's reports
                return pos + min(now - at, 250)
            return pos + (now - at)    # the soundtrack ended first: the clock carries on
        return self._origin_ms + now

    def position_ms(self) -> float:
        """Where the clock is (ms from the first frame)."""
        return self._position_ms() if self.playing else self.frame * 1000.0 / self.fps

    def play(self) -> None:
        if self.n == 0 or self.playing:
            return
        if self.frame >= self.n - 1:
            self.seek(0)
        self._origin_ms = self.frame * 1000.0 / self.fps
        self.clock.start()
        self._anchor = (self._origin_ms, 0)
        if self.using_audio:
            self.player.setPosition(int(round(self._origin_ms)))
            self.player.play()
        self.playing = True
        self.timer.start()
        self.playingChanged.emit(True)

    def pause(self) -> None:
        if not self.playing:
            return
        self.timer.stop()
        if self.player is not None:
            self.player.pause()
        self.playing = False
        self.playingChanged.emit(False)

    def toggle(self) -> None:
        self.pause() if self.playing else self.play()

    def seek(self, frame: int) -> None:
        """Show ``frame`` (clipped); the audio follows."""
        if self.n == 0:
            return
        frame = int(np.clip(frame, 0, self.n - 1))
        self.frame = frame
        ms = frame * 1000.0 / self.fps
        if self.playing:
            self._origin_ms = ms
            self.clock.restart()
            self._anchor = (ms, 0)
        if self.using_audio:
            self.player.setPosition(int(round(ms)))
        self.frameChanged.emit(frame)

    def _tick(self) -> None:
        f = int(math.floor(self._position_ms() * self.fps / 1000.0 + 1e-9))
        if f >= self.n:
            if self.frame != self.n - 1:
                self.frame = self.n - 1
                self.frameChanged.emit(self.frame)
            self.pause()
            return
        if f > self.frame or 0 <= f < self.frame - 3:  # no one-frame jitter back
            self.frame = f
            self.frameChanged.emit(f)

    def stop(self) -> None:
        self.pause()
        if self.player is not None:
            self.player.stop()
            self.player.setSource(QtCore.QUrl())


# ------------------------------------------------------------------------------ preview
class _FacePane(pg.GraphicsLayoutWidget):
    def __init__(self, title: str, parent=None):
        super().__init__(parent)
        self.setBackground("k")
        self.setMinimumSize(200, 200)
        self.title = self.addLabel(title, row=0, col=0, color="w")
        self.vb = self.addViewBox(row=1, col=0, lockAspect=True, invertY=True)
        self.vb.setMenuEnabled(False)
        self.image_item = pg.ImageItem(axisOrder="row-major")
        self.vb.addItem(self.image_item)
        self._shape = None

    def set_image(self, image: np.ndarray | None) -> None:
        if image is None:
            self.image_item.clear()
            self._shape = None
            return
        self.image_item.setImage(image, autoLevels=False, levels=(0, 255))
        if image.shape[:2] != self._shape:
            self._shape = image.shape[:2]
            self.vb.autoRange(padding=0.0)


class PreviewPanel(QtWidgets.QWidget):
    """The synthesised frame (and the original one of a held-out sentence, side by side),
    Play / Pause, a scrub slider, the frame readout and the audio status.

    Signals: ``scrubbed(int)`` (slider), ``playClicked()``.
    """

    scrubbed = QtCore.Signal(int)
    playClicked = QtCore.Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        faces = QtWidgets.QHBoxLayout()
        self.synth_pane = _FacePane("synthesised")
        self.original_pane = _FacePane("original")
        self.original_pane.setVisible(False)
        faces.addWidget(self.synth_pane, 1)
        faces.addWidget(self.original_pane, 1)
        lay.addLayout(faces, 1)
        self.image_item = self.synth_pane.image_item
        self.original_item = self.original_pane.image_item
        row = QtWidgets.QHBoxLayout()
        self.play_button = QtWidgets.QPushButton("Play")
        self.play_button.setEnabled(False)
        self.play_button.clicked.connect(self.playClicked)
        self.slider = QtWidgets.QSlider(QtCore.Qt.Orientation.Horizontal)
        self.slider.setRange(0, 0)
        self.slider.setEnabled(False)
        self.slider.valueChanged.connect(self.scrubbed)
        self.frame_label = QtWidgets.QLabel("no utterance")
        self.frame_label.setMinimumWidth(190)
        row.addWidget(self.play_button)
        row.addWidget(self.slider, 1)
        row.addWidget(self.frame_label)
        lay.addLayout(row)
        self.audio_label = QtWidgets.QLabel("")
        self.audio_label.setWordWrap(True)
        self.audio_label.setStyleSheet("color: #555;")
        lay.addWidget(self.audio_label)

    def set_count(self, n: int, original_title: str | None) -> None:
        """``n`` frames; an original pane titled ``original_title`` (None: hidden)."""
        self.slider.blockSignals(True)
        self.slider.setRange(0, max(n - 1, 0))
        self.slider.setValue(0)
        self.slider.blockSignals(False)
        self.slider.setEnabled(n > 0)
        self.play_button.setEnabled(n > 0)
        self.original_pane.setVisible(original_title is not None)
        if original_title is not None:
            self.original_pane.title.setText(original_title, color="w")
        else:
            self.original_pane.set_image(None)

    def show_frame(self, k: int, image, original, text: str) -> None:
        self.synth_pane.set_image(image)
        if original is not None:
            self.original_pane.set_image(original)
        self.slider.blockSignals(True)
        self.slider.setValue(k)
        self.slider.blockSignals(False)
        self.frame_label.setText(text)

    def set_playing(self, playing: bool) -> None:
        self.play_button.setText("Pause" if playing else "Play")

    def clear(self) -> None:
        self.set_count(0, None)
        self.synth_pane.set_image(None)
        self.frame_label.setText("no utterance")


# ------------------------------------------------------------------------------ Fig. 3
class TrajectoryPanel(QtWidgets.QWidget):
    """Fig. 3: one parameter's original (held-out only, solid), unsmoothed (dotted) and
    smoothed (dashed) trajectories over the phone tier, one time axis, joins marked.

    Signals: ``parameterPicked(int)`` (the combo), ``phoneClicked(int)`` (tier index).
    """

    parameterPicked = QtCore.Signal(int)
    phoneClicked = QtCore.Signal(int)

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        top = QtWidgets.QHBoxLayout()
        top.addWidget(QtWidgets.QLabel("<b>Trajectory (Fig. 3)</b>  parameter"))
        self.param_combo = QtWidgets.QComboBox()
        self.param_combo.setToolTip("p1..pk shape, q1..ql appearance parameters (raw values)")
        self.param_combo.currentIndexChanged.connect(
            lambda i: self.parameterPicked.emit(i) if i >= 0 else None)
        top.addWidget(self.param_combo)
        top.addStretch(1)
        lay.addLayout(top)
        self.glw = pg.GraphicsLayoutWidget()
        self.glw.setBackground("w")
        self.plot = self.glw.addPlot(row=0, col=0)
        self.tier_plot = self.glw.addPlot(row=1, col=0)
        self.glw.ci.layout.setRowFixedHeight(1, 64)
        self.tier = TierItem(((250, 232, 210), (240, 215, 185)))
        self.tier.intervalClicked.connect(self.phoneClicked)
        self.tier_plot.addItem(self.tier)
        self.tier_plot.setMouseEnabled(x=True, y=False)
        self.tier_plot.setYRange(0, 1, padding=0)
        self.tier_plot.getAxis("left").setTicks([[]])
        self.tier_plot.setLabel("left", "phones", **{"font-size": "7pt"})
        self.tier_plot.setLabel("bottom", "time (s)")
        self.tier_plot.setXLink(self.plot)
        self.plot.getAxis("bottom").setStyle(showValues=False)
        for p in (self.plot, self.tier_plot):
            p.setMenuEnabled(False)
            p.hideButtons()
            p.getAxis("left").setWidth(AXIS_WIDTH)
            p.getAxis("left").enableAutoSIPrefix(False)
        self.plot.showGrid(x=True, y=True, alpha=0.25)
        dash = QtCore.Qt.PenStyle
        self.original_curve = pg.PlotDataItem(pen=pg.mkPen((20, 20, 20), width=2))
        self.unsmoothed_curve = pg.PlotDataItem(pen=pg.mkPen((200, 60, 40), width=2,
                                                             style=dash.DotLine))
        self.smoothed_curve = pg.PlotDataItem(pen=pg.mkPen((30, 90, 200), width=2,
                                                           style=dash.DashLine))
        for c in (self.original_curve, self.unsmoothed_curve, self.smoothed_curve):
            self.plot.addItem(c)
        self.legend = pg.LegendItem(offset=(8, 8), labelTextColor=(30, 30, 30),
                                    brush=pg.mkBrush(255, 255, 255, 200),
                                    pen=pg.mkPen((160, 160, 160)))
        self.legend.setParentItem(self.plot.getViewBox())
        self.legend.addItem(self.unsmoothed_curve, "unsmoothed")
        self.legend.addItem(self.smoothed_curve, "smoothed")
        self._legend_original = False
        self.join_lines: list[pg.InfiniteLine] = []
        self.cursors = []
        for p in (self.plot, self.tier_plot):
            c = pg.InfiniteLine(angle=90, movable=False, pen=pg.mkPen((200, 0, 0), width=1))
            c.setVisible(False)
            p.addItem(c)
            self.cursors.append(c)
        lay.addWidget(self.glw, 1)

    def set_parameters(self, names: list[str], current: int = 0) -> None:
        self.param_combo.blockSignals(True)
        self.param_combo.clear()
        self.param_combo.addItems(names)
        self.param_combo.setCurrentIndex(current if names else -1)
        self.param_combo.blockSignals(False)

    def set_curves(self, times, unsmoothed, smoothed, original, name: str) -> None:
        """The curves of one parameter; ``original`` None hides the original."""
        t = np.asarray(times, float)
        self.unsmoothed_curve.setData(t, np.asarray(unsmoothed, float))
        self.smoothed_curve.setData(t, np.asarray(smoothed, float))
        if original is None:
            self.original_curve.setData([], [])
            self.original_curve.setVisible(False)
            if self._legend_original:
                self.legend.removeItem(self.original_curve)
                self._legend_original = False
        else:
            self.original_curve.setData(t, np.asarray(original, float))
            self.original_curve.setVisible(True)
            if not self._legend_original:
                self.legend.addItem(self.original_curve, "original")
                self._legend_original = True
        self.plot.setLabel("left", f"{name} (raw)")
        self.plot.enableAutoRange(axis="y")

    def set_joins(self, times) -> None:
        """Vertical marks where two units meet (the first frame of each new unit)."""
        for line in self.join_lines:
            self.plot.removeItem(line)
        pen = pg.mkPen((120, 120, 120), width=1, style=QtCore.Qt.PenStyle.DashDotLine)
        self.join_lines = [pg.InfiniteLine(float(t), angle=90, movable=False, pen=pen)
                           for t in np.asarray(times, float)]
        for line in self.join_lines:
            line.setZValue(-5)
            self.plot.addItem(line)

    def set_tier(self, segments) -> None:
        """The target phones ``[Segment]`` as a tier under the plot."""
        self.tier.set_intervals([(s.start, s.end) for s in segments],
                                [s.phone.lower() for s in segments],
                                [k for k, s in enumerate(segments) if s.phone == SILENCE])
        if segments:
            self.plot.setXRange(segments[0].start, segments[-1].end, padding=0.01)

    def set_cursor(self, t: float | None) -> None:
        for c in self.cursors:
            c.setVisible(t is not None)
            if t is not None:
                c.setValue(t)

    def clear(self) -> None:
        self.set_curves([], [], [], None, "")
        self.set_joins([])
        self.tier.set_intervals([], [])
        self.set_cursor(None)


# ------------------------------------------------------------------------------ units
class UnitsTable(QtWidgets.QTableWidget):
    """One row per target phone: its span, the phone used (a fallback is marked, its note in
    the tooltip), and the chosen codebook examples (sentence, context, weight), best first.

    Signal: ``unitClicked(int)`` (row = index into ``SynthResult.choices``).
    """

    unitClicked = QtCore.Signal(int)
    COLUMNS = ("#", "phone", "span (s)", "used", "examples: sentence [context] weight")
    FALLBACK_BRUSH = QtGui.QBrush(QtGui.QColor(255, 225, 180))

    def __init__(self, parent=None):
        super().__init__(0, len(self.COLUMNS), parent)
        self.setHorizontalHeaderLabels(self.COLUMNS)
        self.setEditTriggers(QtWidgets.QAbstractItemView.EditTrigger.NoEditTriggers)
        self.setSelectionBehavior(QtWidgets.QAbstractItemView.SelectionBehavior.SelectRows)
        self.setSelectionMode(QtWidgets.QAbstractItemView.SelectionMode.SingleSelection)
        self.verticalHeader().setVisible(False)
        self.horizontalHeader().setStretchLastSection(True)
        self.setWordWrap(False)
        self.cellClicked.connect(lambda r, _c: self.unitClicked.emit(r))

    def set_choices(self, choices, notes=()) -> None:
        self.setRowCount(0)
        self.setRowCount(len(choices))
        for r, ch in enumerate(choices):
            note = next((n for n in notes if n.startswith(f"{ch.target} has no observation")),
                        "") if ch.used != ch.target else ""
            used = ch.used.lower() + ("  (fallback)" if ch.used != ch.target else "")
            ex = "; ".join(f"{e.sentence} {context_text(*e.context, ch.used)} {e.weight:.2f}"
                           for e in ch.examples)
            tip = "\n".join(f"{e.sentence} phone #{e.token} {e.start:.3f}-{e.end:.3f} s, "
                            f"context {context_text(*e.context, ch.used)}, delta {d:.3f}, "
                            f"weight {e.weight:.3f}" for e, d in zip(ch.examples, ch.deltas))
            cells = (str(r + 1), ch.target.lower(), f"{ch.start:.3f}-{ch.end:.3f}", used, ex)
            for c, text in enumerate(cells):
                item = QtWidgets.QTableWidgetItem(text)
                if c == 3 and note:
                    item.setToolTip(note)
                    item.setBackground(self.FALLBACK_BRUSH)
                elif c == 4:
                    item.setToolTip(tip)
                self.setItem(r, c, item)
        self.resizeColumnsToContents()

    def select_unit(self, k: int) -> None:
        if 0 <= k < self.rowCount() and self.currentRow() != k:
            self.blockSignals(True)
            self.selectRow(k)
            self.blockSignals(False)
            self.scrollToItem(self.item(k, 0))
