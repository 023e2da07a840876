"""The preview panel of the Synthesis view: the synthesised frame (and a held-out sentence's
original beside it, and a new face speaking it: the Face selector), Play / Pause, a scrub
slider, the frame readout and the audio status.

It draws what it is given and emits signals; the state lives in
:class:`workbench.views.synthesis.view.SynthView`.
"""
from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

__all__ = ["PreviewPanel"]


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
        self.face_pane = _FacePane("face")
        self.face_pane.setVisible(False)
        faces.addWidget(self.synth_pane, 1)
        faces.addWidget(self.original_pane, 1)
        faces.addWidget(self.face_pane, 1)
        lay.addLayout(faces, 1)
        self.image_item = self.synth_pane.image_item
        self.original_item = self.original_pane.image_item
        self.face_item = self.face_pane.image_item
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

    def set_face(self, title: str | None) -> None:
        """A pane for a new face speaking the synthesis, titled ``title`` (None: hidden)."""
        self.face_pane.setVisible(title is not None)
        if title is not None:
            self.face_pane.title.setText(title, color="w")
        else:
            self.face_pane.set_image(None)

    def show_frame(self, k: int, image, original, text: str, face=None) -> None:
        self.synth_pane.set_image(image)
        if original is not None:
            self.original_pane.set_image(original)
        if face is not None:
            self.face_pane.set_image(face)
        self.slider.blockSignals(True)
        self.slider.setValue(k)
        self.slider.blockSignals(False)
        self.frame_label.setText(text)

    def set_playing(self, playing: bool) -> None:
        self.play_button.setText("Pause" if playing else "Play")

    def clear(self) -> None:
        self.set_count(0, None)
        self.set_face(None)
        self.synth_pane.set_image(None)
        self.frame_label.setText("no utterance")
