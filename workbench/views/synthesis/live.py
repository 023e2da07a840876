"""The Synthesis view's Live mode: the talker's face speaking with the default input device.

The sound is read as soon as it is in (``readyRead`` and a 5 ms poll) from a source with a
second of room (:data:`BUFFER_BYTES`), after :meth:`core.synthesis.live.LiveFace.warm_up`:
the multi-second delay the live benchmark measured came from the first frame stalling the
program for seconds (librosa's import) while PulseAudio kept what did not fit the old 100 ms
room and went on delivering it at the real rate, seconds late for ever. Should the stream still
fall :data:`MAX_HELD_S` behind the wall clock, the source is reopened (``resyncs``).

:class:`LivePanel` listens through QtMultimedia (``QAudioSource``, 16 kHz mono, PulseAudio
here) and feeds :class:`core.synthesis.live.LiveFace`; every frame whose sound is in is drawn
at once (25 a second of sound), with its latency (what the program adds after the sound reached
it, plus the acoustic look-ahead) and the frame rate shown. After a stall, frames more than
:data:`MAX_BEHIND` behind are skipped (counted as dropped). Without an input device it says so.
"Record" keeps what was shown and writes it with the sound to an mp4 when stopped. ``workbench live PROJECT [--device NAME]`` opens it in
its own window (:func:`run_live`).
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

__all__ = ["LivePanel", "audio_inputs", "run_live", "BUFFER_BYTES", "MAX_HELD_S"]

BUFFER_BYTES = 32000   #: the source's room: 1 s of 16 kHz 16-bit mono
MAX_HELD_S = 0.3       #: the stream behind the wall clock by more: the source is reopened
#: frames waiting beyond this many after a stall are skipped (counted as dropped): 4 frames,
#: 160 ms, so a stall that still leaves a frame inside the 200 ms goal draws it
MAX_BEHIND = 4


def audio_inputs():
    """``(devices, note)``: QtMultimedia's audio inputs, or an empty list and why."""
    try:
        from PySide6 import QtMultimedia
    except Exception as exc:
        return [], f"QtMultimedia is not available ({exc})"
    try:
        devs = list(QtMultimedia.QMediaDevices.audioInputs())
    except Exception as exc:
        return [], f"no audio devices ({exc})"
    if not devs:
        return [], ("no audio input device: no microphone, or no sound server (PulseAudio) "
                    "running")
    return devs, ""


class LivePanel(QtWidgets.QWidget):
    """Live mode (module docstring). ``set_sources(predictor, codebook, model)`` before
    Start; without an acoustic predictor Start explains how to train one.

    Signals: ``status(str)``.
    """

    status = QtCore.Signal(str)

    def __init__(self, parent=None, device: str | None = None):
        super().__init__(parent)
        self.device_name = device
        self.face = None
        self.predictor = self.codebook = self.model = None
        self.why = "no acoustic predictor: train one (workbench acoustic PROJECT)"
        self.source = self.io = None
        self.dropped = 0
        self.drawn: list[tuple[int, float, float]] = []   # (frame, drawn wall, ready wall)
        self.t_start = None
        self.on_first_sound = None
        lay = QtWidgets.QVBoxLayout(self)
        row = QtWidgets.QHBoxLayout()
        self.device_combo = QtWidgets.QComboBox()
        self.device_combo.setToolTip("The sound input the face listens to")
        self.start_button = QtWidgets.QPushButton("Start")
        self.start_button.setCheckable(True)
        self.start_button.toggled.connect(self._toggled)
        self.record_check = QtWidgets.QCheckBox("Record")
        self.record_check.setToolTip("Keep what is shown and write it with the sound to an "
                                     "mp4 when stopped")
        self.record_edit = QtWidgets.QLineEdit("live.mp4")
        row.addWidget(QtWidgets.QLabel("Input"))
        row.addWidget(self.device_combo, 1)
        row.addWidget(self.start_button)
        row.addWidget(self.record_check)
        row.addWidget(self.record_edit)
        lay.addLayout(row)
        self.image = QtWidgets.QLabel()
        self.image.setAlignment(QtCore.Qt.AlignmentFlag.AlignCenter)
        self.image.setMinimumSize(208, 248)
        self.image.setText("Start: the talker's face speaking with the sound input, frame by "
                           "frame, its latency below")
        self.image.setStyleSheet("color: #777;")
        lay.addWidget(self.image, 1)
        self.info = QtWidgets.QLabel("")
        self.info.setWordWrap(True)
        lay.addWidget(self.info)
        self.refresh_devices()

    # ------------------------------------------------------------------ set-up
    def refresh_devices(self) -> None:
        self.device_combo.clear()
        devs, note = audio_inputs()
        for d in devs:
            self.device_combo.addItem(d.description(), d)
        if self.device_name:
            for i in range(self.device_combo.count()):
                d = self.device_combo.itemData(i)
                if self.device_name in (d.description(), bytes(d.id()).decode(errors="ignore")):
                    self.device_combo.setCurrentIndex(i)
        elif devs:
            from PySide6 import QtMultimedia

            default = QtMultimedia.QMediaDevices.defaultAudioInput()
            for i in range(self.device_combo.count()):
                if self.device_combo.itemData(i).id() == default.id():
                    self.device_combo.setCurrentIndex(i)
        if note:
            self.info.setText(note)

    def set_sources(self, predictor, codebook, model, why: str | None = None) -> None:
        self.predictor, self.codebook, self.model = predictor, codebook, model
        if why:
            self.why = why

    # ------------------------------------------------------------------ running
    def _toggled(self, on: bool) -> None:
        if on:
            if not self.start():
                self.start_button.blockSignals(True)
                self.start_button.setChecked(False)
                self.start_button.blockSignals(False)
        else:
            self.stop()

    def start(self) -> bool:
        """Start listening; False (and the reason shown) if it cannot."""
        from core.synthesis.live import LiveFace

        if self.predictor is None or self.codebook is None:
            self.info.setText(self.why)
            return False
        dev = self.device_combo.currentData()
        if dev is None:
            self.info.setText(audio_inputs()[1] or "no audio input device")
            return False
        from PySide6 import QtMultimedia

        fmt = QtMultimedia.QAudioFormat()
        fmt.setSampleRate(16000)
        fmt.setChannelCount(1)
        fmt.setSampleFormat(QtMultimedia.QAudioFormat.SampleFormat.Int16)
        if not dev.isFormatSupported(fmt):
            self.info.setText(f"{dev.description()}: 16 kHz mono 16-bit input is not "
                              "supported")
            return False
        self.face = LiveFace(self.predictor, self.codebook, self.model,
                             keep_frames=self.record_check.isChecked())
        # every step once before the sound flows: the first frame used to stall the program
        # for seconds (librosa's import), and the source never caught up on that backlog
        self.info.setText("preparing the face ...")
        self.warm_up_s = self.face.warm_up()
        self.dropped, self.drawn, self.resyncs, self.skipped_s = 0, [], 0, 0.0
        self.shown_params = []
        self._dev, self._fmt = dev, fmt
        if not self._open():
            return False
        self._poll = QtCore.QTimer(self)
        self._poll.setTimerType(QtCore.Qt.TimerType.PreciseTimer)
        self._poll.timeout.connect(self._read)
        self._poll.start(5)
        self.t_start = time.time()
        self.info.setText(f"listening to {dev.description()}")
        return True

    def _open(self) -> bool:
        """Open the sound source (again, after a backlog: :meth:`_read`)."""
        from PySide6 import QtMultimedia

        self.source = QtMultimedia.QAudioSource(self._dev, self._fmt)
        # a second of room: a stall of the program up to that long is read in one go when it
        # ends (and the late frames skipped); with 100 ms, PulseAudio kept what did not fit
        # and delivered it at the real rate ever after, a latency that never went away.
        # The room adds no delay: the sound is read as soon as it is in (readyRead, and a
        # 5 ms poll).
        self.source.setBufferSize(BUFFER_BYTES)
        self.io = self.source.start()
        if self.io is None or self.source.error().name != "NoError":
            self.info.setText(f"cannot open {self._dev.description()} "
                              f"({self.source.error()}, {self.io!r})")
            self.source = self.io = None
            return False
        self.io.readyRead.connect(self._read)
        self._since = None                    # (wall time, samples) of the stream's first read
        return True

    def _read(self) -> None:
        if self.io is None:
            return
        data = bytes(self.io.readAll())
        if not data:
            return
        now = time.time()
        n = len(data) // 2
        if self._since is None:
            self._since = (now, self.face.n_samples if self.face else 0)
        else:
            t0, n0 = self._since
            held = (now - t0) - (self.face.n_samples + n - n0) / 16000.0
            if held > MAX_HELD_S:
                # sound is held back somewhere (a stall longer than the room): start the
                # source afresh rather than run that much behind for ever
                self.resyncs += 1
                self.skipped_s += held
                self.source.stop()
                self._open()
                return
        if self.on_first_sound is not None:          # the stream flows
            self.on_first_sound()
            self.on_first_sound = None
        x = np.frombuffer(data[:len(data) // 2 * 2], "<i2").astype(np.float32) / 32768.0
        self.face.push(x, now)
        behind = self.face.available() - MAX_BEHIND
        if behind > 0:                          # more than MAX_BEHIND frames late: catch up
            for _ in range(behind):
                self.face.next_frame_params_only()
            self.dropped += behind
        while True:
            fr = self.face.next_frame()
            if fr is None:
                break
            self._show(fr)

    def _show(self, fr) -> None:
        img = np.ascontiguousarray(fr.image)
        h, w = img.shape[:2]
        q = QtGui.QImage(img.data, w, h, 3 * w, QtGui.QImage.Format.Format_RGB888)
        self.image.setPixmap(QtGui.QPixmap.fromImage(q.copy()))
        self.image.repaint()
        fr.drawn = time.time()
        self.drawn.append((fr.index, fr.drawn, fr.ready))
        self.shown_params.append(fr.params)
        if fr.index % 5 == 0:
            lat = self.latencies_ms()[-25:]
            sec = fr.index / self.face.fps
            self.info.setText(
                f"latency {np.median(lat):.0f} ms after the sound reached the program "
                f"(look-ahead {self.face.lookahead * 1e3:.0f} ms included; the device's "
                f"buffer comes on top) | {len(self.drawn) / max(sec, 1e-9):.1f} frames per "
                f"second of sound | dropped {self.dropped}")

    def latencies_ms(self) -> np.ndarray:
        la = self.face.lookahead if self.face else 0.0
        return np.array([(d - r + la) * 1e3 for _, d, r in self.drawn])

    def stop(self) -> dict:
        """Stop listening; write the recording if asked. Returns the report."""
        if self.source is not None:
            self._poll.stop()
            self.source.stop()
        self.source = self.io = None
        rep = self.report()
        if self.face is not None and self.record_check.isChecked() and self.face.frames:
            path = Path(self.record_edit.text() or "live.mp4")
            info = self.face.record(path)
            rep["recorded"] = str(path)
            rep["recorded_frames"] = info.n_frames
            self.info.setText(self.info.text() + f" | recorded {path}")
        return rep

    def report(self) -> dict:
        if self.face is None:
            return {"frames": 0}
        lat = self.latencies_ms()
        n = len(self.drawn)
        sec = self.face.n_samples / 16000.0
        gaps = np.diff([d for _, d, _ in self.drawn]) if n > 1 else np.zeros(0)
        return {"frames": n, "dropped": int(self.dropped),
                "resyncs": int(getattr(self, "resyncs", 0)),
                "skipped_s": round(float(getattr(self, "skipped_s", 0.0)), 3),
                "warm_up_s": round(float(getattr(self, "warm_up_s", 0.0)), 3),
                "sound_seconds": round(sec, 3),
                "fps_held": round(n / max(self.face.next_index, 1) * self.face.fps, 2),
                "fps_wall": round((n - 1) / max(self.drawn[-1][1] - self.drawn[0][1], 1e-9), 2)
                if n > 1 else 0.0,
                "latency_app_ms_median": round(float(np.median(lat)), 1) if n else None,
                "latency_app_ms_p95": round(float(np.percentile(lat, 95)), 1) if n else None,
                "lookahead_ms": round(self.face.lookahead * 1e3, 1),
                "draw_gap_ms_p95": round(float(np.percentile(gaps, 95)) * 1e3, 1)
                if len(gaps) else None,
                "drawn": [[i, round(d, 4)] for i, d, _ in self.drawn],
                "params": [[round(float(v), 5) for v in p] for p in self.shown_params],
                "arrivals": [[n, round(w, 4)] for n, w in self.face._arrivals]}


def run_live(args) -> int:
    """``workbench live PROJECT``: the Live panel in its own window (module docstring).
    ``--seconds S`` stops after S seconds (with ``--report`` / ``--json``: the report)."""
    from core.synthesis.acoustic import project_acoustic
    from core.synthesis.codebook import Codebook
    from core.synthesis.learned import Predictor, PredictorError
    from core.synthesis.sources import SourceError, synthesis_inputs

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    try:
        inputs = synthesis_inputs(args.project)
    except SourceError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    cb = Codebook.load(args.codebook) if args.codebook else inputs.codebook
    if args.acoustic:
        try:
            pred, why = Predictor.load(args.acoustic), None
        except PredictorError as exc:
            pred, why = None, str(exc)
    else:
        pred, why = project_acoustic(args.project, cb)
    win = QtWidgets.QMainWindow()
    win.setWindowTitle(f"Live - {Path(args.project).name}")
    panel = LivePanel(device=args.device)
    panel.set_sources(pred, cb, inputs.model, why)
    if args.record:
        panel.record_check.setChecked(True)
        panel.record_edit.setText(str(args.record))
    win.setCentralWidget(panel)
    win.resize(520, 420)
    win.show()
    if pred is None:
        print(f"error: {why}", file=sys.stderr)
        if args.seconds:
            return 2
    result = {}
    if args.seconds:
        if args.ready_file:
            panel.on_first_sound = lambda: Path(args.ready_file).write_text("listening")
        if not panel.start():
            print(f"error: {panel.info.text()}", file=sys.stderr)
            return 1

        def finish():
            result.update(panel.stop())
            app.quit()

        QtCore.QTimer.singleShot(int(args.seconds * 1000), finish)
        app.exec()
        if args.report:
            from core.media.video import write_wav

            wav = Path(args.report).with_suffix(".wav")
            write_wav(wav, panel.face.audio(), 16000)
            result["captured_wav"] = str(wav)
            Path(args.report).write_text(json.dumps(result))
        if args.json:
            summary = {k: v for k, v in result.items() if k not in ("drawn", "params")}
            print(json.dumps(summary, indent=1))
        return 0
    panel.start_button.setChecked(True)
    app.exec()
    panel.stop()
    return 0
