"""``workbench audio [WAV]``: play a sound through the Synthesis view's playback clock and say
what happened -- is there an output device, did the sound start, how late, did the picture
wait for it.

It drives the same :class:`workbench.views.synthesis.playback.Playback` as the preview (25
frames/s), so "no sound in the preview" can be told apart from "no sound server": the report
names the device, whether the player took the soundtrack, the start latency (play() to the
player's first position report), and how far the frames ran ahead of the audio position
(``video_ahead_of_audio_ms``; the player reports its position in ~64 ms blocks, so a few tens
of ms is the measurement; sound lagging the picture by up to ~125 ms goes unnoticed, ITU-R
BT.1359). Without a WAV it plays a one-second 440 Hz tone.
"""
from __future__ import annotations

import math
import sys
import tempfile
import time
import wave
from pathlib import Path

import numpy as np

__all__ = ["check_audio", "write_tone"]


def write_tone(path, seconds: float = 1.0, hz: float = 440.0, rate: int = 16000) -> Path:
    """A mono 16-bit wav of a sine at half full scale."""
    t = np.arange(int(seconds * rate)) / rate
    x = (0.5 * np.sin(2 * np.pi * hz * t) * 32767).astype("<i2")
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(x.tobytes())
    return Path(path)


def _wav_seconds(path) -> float:
    with wave.open(str(path), "rb") as w:
        return w.getnframes() / float(w.getframerate())


def check_audio(wav=None, fps: float = 25.0, timeout_s: float = 10.0) -> dict:
    """Play ``wav`` (default a 1 s tone) on the preview clock; returns the report (module
    docstring). Needs a Qt application (made if there is none). Never raises for audio
    problems: they are in the report."""
    from PySide6 import QtCore, QtWidgets

    from workbench.views.synthesis.playback import Playback, audio_outputs

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    tmp = None
    if wav is None:
        tmp = tempfile.TemporaryDirectory(prefix="workbench-audio-")
        wav = write_tone(Path(tmp.name) / "tone.wav")
    try:
        seconds = _wav_seconds(wav)
        n = max(1, int(math.ceil(seconds * fps)))
        device, why = audio_outputs()
        report = {"wav": str(wav), "seconds": round(seconds, 3), "frames": n,
                  "device": device, "device_note": why, "device_name": None}
        if device:
            from PySide6 import QtMultimedia
            report["device_name"] = QtMultimedia.QMediaDevices.defaultAudioOutput().description()
        pb = Playback(audio=True)
        pb.load(n, fps, wav)
        report["player_took_sound"] = pb.using_audio
        clock = QtCore.QElapsedTimer()
        shown: list[tuple[float, int]] = []
        heard: list[tuple[float, int]] = []
        pb.frameChanged.connect(lambda f: shown.append((clock.elapsed(), int(f))))
        if pb.player is not None:
            pb.player.positionChanged.connect(lambda ms: heard.append((clock.elapsed(), int(ms))))
        clock.start()
        pb.play()
        while pb.playing and clock.elapsed() < timeout_s * 1000:
            app.processEvents(QtCore.QEventLoop.ProcessEventsFlag.AllEvents, 5)
            time.sleep(0.002)
        pb.stop()
        frames = [f for _, f in shown]
        started = [t for t, ms in heard if ms > 0]
        if not started and pb.using_audio:
            pb.using_audio = False
        # how far a shown frame's start ran ahead of the sound: the audio position at the
        # moment of showing, interpolated between the player's reports (before the first
        # report the sound has not started: any frame but the first is ahead)
        ahead = 0.0
        ht = np.array([t for t, ms in heard if ms > 0], float)
        hm = np.array([ms for _, ms in heard if ms > 0], float)
        for t, f in shown:
            if not pb.using_audio:
                break
            start = f * 1000.0 / fps
            pos = np.interp(t, ht, hm) if len(ht) and t >= ht[0] else 0.0
            ahead = max(ahead, start - pos)
        report.update({
            "sound_played": pb.using_audio and bool(started),
            "note": pb.note,
            "start_latency_ms": round(started[0], 1) if started else None,
            "wall_ms": clock.elapsed(),
            "frames_shown": len(frames),
            "last_frame": frames[-1] if frames else None,
            "frames_monotonic": all(b >= a for a, b in zip(frames, frames[1:])),
            "first_frame_ms": shown[0][0] if shown else None,
            "video_ahead_of_audio_ms": round(float(ahead), 1),
            "position_reports": len(heard)})
        return report
    finally:
        if tmp is not None:
            tmp.cleanup()
