"""The playback clock of the Synthesis view's preview (:class:`Playback`).

With an audio output device the utterance's wav plays through QtMultimedia
(``QMediaPlayer`` + ``QAudioOutput``) and the frame shown follows the audio position,
``frame = floor(position_ms * fps / 1000)`` (the player reports its position in steps of
~40-60 ms, so between reports the position is extrapolated on a monotonic clock from the last
one). The output takes 0.2-1.5 s to start (measured through a PulseAudio sink here): until
the player's first report the picture holds its frame instead of running ahead of the sound,
and if no report comes within ``START_TIMEOUT_MS`` the clock carries on silently. Without a device (no sound server, as on a headless machine), or without a soundtrack,
or when the player fails, the same clock runs on a ``QTimer`` alone and :attr:`Playback.note`
says why there is no sound.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PySide6 import QtCore

__all__ = ["Playback", "audio_outputs"]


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
    START_TIMEOUT_MS = 3000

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
        self._anchor = (0.0, 0)     # (player position ms, clock ms) at the last report; None:
        #                             playing, waiting for the sound to start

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
            if self._anchor is None and not -1 <= ms - self._origin_ms <= 500:
                return                  # a stale report from before the play / seek
            self._anchor = (float(ms), self.clock.elapsed())

    def _position_ms(self) -> float:
        if not self.clock.isValid():
            return self._origin_ms
        now = self.clock.elapsed()
        if self.using_audio and self._anchor is None:   # the sound has not started yet
            if now < self.START_TIMEOUT_MS:
                return self._origin_ms
            self.using_audio = False
            self.note = (f"Audio output did not start within {self.START_TIMEOUT_MS / 1000:g} s: "
                         "the frames play on a timer, silently.")
            if self.player is not None:
                self.player.pause()
            self.clock.restart()
            return self._origin_ms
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
        self._anchor = None if self.using_audio else (self._origin_ms, 0)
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
            self._anchor = None if self.using_audio else (ms, 0)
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
