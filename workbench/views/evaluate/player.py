"""The stimulus player of a viewing session (:class:`StimulusPlayer`): the frames of a rendered
stimulus (mp4), decoded with :class:`core.media.VideoReader` when it is loaded, shown on black at
the video's frame rate, with its sound through QtMultimedia.

The clock is the Synthesis view's :class:`workbench.views.synthesis.playback.Playback`: with an
audio device the mp4's soundtrack plays and the frame follows the audio position; without one
the frames play on a timer, silently (:attr:`StimulusPlayer.sound_note` says why). ``speed``
other than 1 plays the frames faster on the silent timer (tests, demonstrations).

The player shows nothing of the stimulus but its picture: no file name, no condition.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from core.media import VideoReader
from workbench.views.synthesis.playback import Playback

__all__ = ["StimulusPlayer", "read_frames"]


def read_frames(path) -> tuple[list[np.ndarray], float]:
    """Every frame of the video at ``path`` ((H, W, 3) uint8 RGB each) and its fps."""
    with VideoReader(path) as reader:
        return list(reader.iter_frames()), float(reader.info.fps or 25.0)


class StimulusPlayer(QtWidgets.QLabel):
    """Plays one stimulus at a time, the picture scaled to fit on black.

    Signals
    -------
    started() : playing began. finished() : the last frame was shown.
    frameShown(int) : frame shown.
    """

    started = QtCore.Signal()
    finished = QtCore.Signal()
    frameShown = QtCore.Signal(int)

    def __init__(self, parent=None, *, audio: bool = True, speed: float = 1.0):
        super().__init__(parent)
        self.setAlignment(QtCore.Qt.AlignmentFlag.AlignCenter)
        self.setStyleSheet("background: black;")
        self.setMinimumSize(320, 320)
        self.setSizePolicy(QtWidgets.QSizePolicy.Policy.Expanding,
                           QtWidgets.QSizePolicy.Policy.Expanding)
        self.speed = float(speed)
        self.playback = Playback(self, audio=audio and self.speed == 1.0)
        self.playback.frameChanged.connect(self.show_frame)
        self.playback.playingChanged.connect(self._playing_changed)
        self.frames: list[np.ndarray] = []
        self.fps = 25.0
        self.frame = -1
        self._running = False

    @property
    def sound_note(self) -> str:
        """Why there is no sound ("" when the stimulus plays with its sound)."""
        if self.playback.audio_available:
            return ""
        return self.playback.device_note or "silent"

    def load(self, path) -> None:
        """Decode the stimulus at ``path`` (:class:`core.media.VideoError` if unreadable) and
        show black until :meth:`play`."""
        self.stop()
        self.frames, self.fps = read_frames(path)
        audio = Path(path) if self.speed == 1.0 else None
        self.playback.load(len(self.frames), self.fps * self.speed, audio)
        self.blank()

    def blank(self) -> None:
        self.frame = -1
        self.clear()

    def play(self) -> None:
        """Play from the first frame."""
        if not self.frames:
            return
        self.playback.pause()
        self.playback.seek(0)
        self._running = True
        self.playback.play()
        self.started.emit()

    def stop(self) -> None:
        self._running = False
        self.playback.stop()

    def is_playing(self) -> bool:
        return self._running

    def show_frame(self, k: int) -> None:
        if not self.frames:
            return
        k = int(np.clip(k, 0, len(self.frames) - 1))
        img = np.ascontiguousarray(self.frames[k])
        h, w = img.shape[:2]
        qimg = QtGui.QImage(img.data, w, h, 3 * w, QtGui.QImage.Format.Format_RGB888).copy()
        pix = QtGui.QPixmap.fromImage(qimg).scaled(
            self.contentsRect().size(), QtCore.Qt.AspectRatioMode.KeepAspectRatio,
            QtCore.Qt.TransformationMode.SmoothTransformation)
        self.setPixmap(pix)
        self.frame = k
        self.frameShown.emit(k)

    def _playing_changed(self, playing: bool) -> None:
        if not playing and self._running and self.playback.frame >= len(self.frames) - 1:
            self._running = False
            self.finished.emit()

    def shutdown(self) -> None:
        self.stop()
