"""The Avatar view's panels: what to say, the head pose, what to draw, and the export."""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

__all__ = ["SpeakPanel", "PosePanel", "DisplayPanel", "ExportPanel"]


class SpeakPanel(QtWidgets.QGroupBox):
    """Text to speak, a sentence of the codebook, or a recorded original (a media's tracked
    frames). ``speak(dict)``: ``{"text": ...}``, ``{"sentence": ...}`` or ``{"media": ...}``."""

    speak = QtCore.Signal(dict)

    def __init__(self, parent=None):
        super().__init__("Utterance", parent)
        lay = QtWidgets.QGridLayout(self)
        self.text = QtWidgets.QLineEdit("Please bring me the blue mop.")
        self.text.setPlaceholderText("a sentence to speak (Festival)")
        self.speak_button = QtWidgets.QPushButton("Speak")
        self.sentences = QtWidgets.QComboBox()
        self.sentences.setToolTip("a held-out (test) sentence of the codebook: synthesised "
                                  "with its own timing, itself excluded")
        self.sentence_button = QtWidgets.QPushButton("Play sentence")
        lay.addWidget(self.text, 0, 0)
        lay.addWidget(self.speak_button, 0, 1)
        lay.addWidget(self.sentences, 1, 0)
        lay.addWidget(self.sentence_button, 1, 1)
        self.media = QtWidgets.QComboBox()
        self.media.setToolTip("a recording with tracked (or annotated) frames: the original "
                              "on the 3D face")
        self.media_button = QtWidgets.QPushButton("Play original")
        lay.addWidget(self.media, 2, 0)
        lay.addWidget(self.media_button, 2, 1)
        self.media_button.clicked.connect(
            lambda: self.media.currentText() and
            self.speak.emit({"media": self.media.currentText()}))
        self.speak_button.clicked.connect(lambda: self.speak.emit({"text": self.text.text()}))
        self.text.returnPressed.connect(self.speak_button.click)
        self.sentence_button.clicked.connect(
            lambda: self.sentences.currentText() and
            self.speak.emit({"sentence": self.sentences.currentText()}))

    def set_sentences(self, names) -> None:
        self.sentences.clear()
        self.sentences.addItems(list(names))
        self.sentence_button.setEnabled(bool(names))

    def set_media(self, names) -> None:
        self.media.clear()
        self.media.addItems(list(names))

    def set_ready(self, speak: bool, originals: bool) -> None:
        """Enable synthesis (needs a codebook) and recorded originals (a project and model)."""
        for w in (self.text, self.speak_button, self.sentences):
            w.setEnabled(speak)
        self.sentence_button.setEnabled(speak and self.sentences.count() > 0)
        self.media.setEnabled(originals)
        self.media_button.setEnabled(originals and self.media.count() > 0)


class PosePanel(QtWidgets.QGroupBox):
    """Yaw, pitch and roll sliders (degrees), ``poseChanged(float, float, float)``, and the
    head's translation (world pixels: x right, y down, z toward the camera),
    ``shiftChanged(float, float, float)``."""

    poseChanged = QtCore.Signal(float, float, float)
    shiftChanged = QtCore.Signal(float, float, float)
    LIMITS = {"yaw": 60, "pitch": 40, "roll": 40}
    SHIFTS = {"x": 100, "y": 100, "z": 200}

    def __init__(self, parent=None):
        super().__init__("Head pose (drag the face to turn it)", parent)
        lay = QtWidgets.QFormLayout(self)
        self.sliders: dict[str, QtWidgets.QSlider] = {}
        self.labels: dict[str, QtWidgets.QLabel] = {}
        for name, lim in self.LIMITS.items():
            s = QtWidgets.QSlider(QtCore.Qt.Orientation.Horizontal)
            s.setRange(-lim, lim)
            s.setObjectName(name)
            lab = QtWidgets.QLabel("0")
            lab.setMinimumWidth(30)
            row = QtWidgets.QHBoxLayout()
            row.addWidget(s, 1)
            row.addWidget(lab)
            lay.addRow(name, row)
            s.valueChanged.connect(self._changed)
            self.sliders[name], self.labels[name] = s, lab
        self.shift_sliders: dict[str, QtWidgets.QSlider] = {}
        for name, lim in self.SHIFTS.items():
            s = QtWidgets.QSlider(QtCore.Qt.Orientation.Horizontal)
            s.setRange(-lim, lim)
            s.setObjectName(f"shift_{name}")
            s.setToolTip(f"move the head along {name} (pixels: x right, y down, z toward the "
                         "camera)")
            lab = QtWidgets.QLabel("0")
            lab.setMinimumWidth(30)
            row = QtWidgets.QHBoxLayout()
            row.addWidget(s, 1)
            row.addWidget(lab)
            lay.addRow(f"move {name}", row)
            s.valueChanged.connect(lambda v, lab=lab: (lab.setText(f"{v:d}"),
                                                       self.shiftChanged.emit(*self.shift())))
            self.shift_sliders[name] = s
        self.reset_button = QtWidgets.QPushButton("Front")
        self.reset_button.clicked.connect(self.reset)
        lay.addRow(self.reset_button)

    def shift(self) -> tuple[float, float, float]:
        """The head's translation (tx, ty, tz), world pixels."""
        return tuple(float(self.shift_sliders[n].value()) for n in ("x", "y", "z"))

    def reset(self) -> None:
        """Face the camera, in the middle."""
        for s in self.shift_sliders.values():
            s.setValue(0)
        self.set_pose(0, 0, 0)

    def pose(self) -> tuple[float, float, float]:
        return tuple(float(self.sliders[n].value()) for n in ("yaw", "pitch", "roll"))

    def set_pose(self, yaw: float, pitch: float, roll: float) -> None:
        for n, v in zip(("yaw", "pitch", "roll"), (yaw, pitch, roll)):
            s = self.sliders[n]
            s.blockSignals(True)
            s.setValue(int(round(max(s.minimum(), min(s.maximum(), v)))))
            s.blockSignals(False)
        self._changed()

    def turn(self, dyaw: float, dpitch: float) -> None:
        y, p, r = self.pose()
        self.set_pose(y + dyaw, p + dpitch, r)

    def _changed(self, *_):
        for n, s in self.sliders.items():
            self.labels[n].setText(f"{s.value():d}")
        self.poseChanged.emit(*self.pose())


class DisplayPanel(QtWidgets.QGroupBox):
    """Texture / wireframe / constrained vertices / lighting, and the camera.
    ``changed(dict)`` with keys textured, wireframe, points, lighting, camera."""

    changed = QtCore.Signal(dict)

    def __init__(self, parent=None):
        super().__init__("Display", parent)
        lay = QtWidgets.QVBoxLayout(self)
        self.textured = QtWidgets.QCheckBox("Texture (the synthesised appearance)")
        self.textured.setChecked(True)
        self.wireframe = QtWidgets.QCheckBox("Wireframe")
        self.points = QtWidgets.QCheckBox("Constrained vertices")
        self.lighting = QtWidgets.QCheckBox("Lighting")
        self.camera = QtWidgets.QComboBox()
        self.camera.addItems(["perspective", "orthographic"])
        for w in (self.textured, self.wireframe, self.points, self.lighting):
            lay.addWidget(w)
            w.toggled.connect(self._emit)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(QtWidgets.QLabel("Camera"))
        row.addWidget(self.camera, 1)
        lay.addLayout(row)
        self.camera.currentTextChanged.connect(self._emit)

    def options(self) -> dict:
        return {"textured": self.textured.isChecked(), "wireframe": self.wireframe.isChecked(),
                "points": self.points.isChecked(),
                "lighting": 0.6 if self.lighting.isChecked() else 0.0,
                "camera": self.camera.currentText()}

    def _emit(self, *_):
        self.changed.emit(self.options())


class ExportPanel(QtWidgets.QGroupBox):
    """The mp4 export along a yaw path. ``export(str yaw_path)``."""

    export = QtCore.Signal(str)

    def __init__(self, parent=None):
        super().__init__("Export", parent)
        lay = QtWidgets.QHBoxLayout(self)
        self.yaw_path = QtWidgets.QLineEdit("0:-30,END:30")
        self.yaw_path.setToolTip("yaw key poses, seconds:degrees; END is the utterance's end; "
                                 "empty: the sliders' pose throughout")
        self.button = QtWidgets.QPushButton("Export mp4...")
        lay.addWidget(QtWidgets.QLabel("yaw path"))
        lay.addWidget(self.yaw_path, 1)
        lay.addWidget(self.button)
        self.button.clicked.connect(lambda: self.export.emit(self.yaw_path.text()))
