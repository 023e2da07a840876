"""The Face selector of the Synthesis view: who speaks the synthesis, the talker or a stored new
face (``workbench face add``, :mod:`core.faces`), and how the talker's appearance changes reach
it (everywhere, the mouth only, or not at all; the lips optionally scaled by the ratio of
mouth widths; optionally from the talker's mean mouth opening).

:class:`FacePicker` owns its widgets and emits signals; the view loads the chosen face from the
project (in the GUI thread: the store's connection lives there) and renders it with
:func:`face_frames` in its background job, beside the talker.
"""
from __future__ import annotations

import numpy as np
from PySide6 import QtCore, QtWidgets

__all__ = ["FacePicker", "face_frames", "TALKER_TEXT", "TRANSFERS"]

TALKER_TEXT = "the talker only"
#: appearance transfers: (combo text, key of core.faces.displaced_model, tooltip).
TRANSFERS = (("appearance: full", "full", "add all of the talker's appearance changes"),
             ("appearance: mouth", "mouth", "add them in the mouth region only; keep the "
                                            "face's own skin elsewhere"),
             ("appearance: none", "none", "move the shape only"))


class FacePicker(QtWidgets.QWidget):
    """``Face`` combo (the talker only, or a stored face), the appearance transfer, "scale
    lips" and "match opening".

    Signals: ``faceChanged(str)`` (the face's name, "" for the talker only);
    ``optionsChanged()`` (transfer or lip scaling); ``addClicked()`` (Add face...).
    """

    faceChanged = QtCore.Signal(str)
    optionsChanged = QtCore.Signal()
    addClicked = QtCore.Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.combo = QtWidgets.QComboBox()
        self.combo.setToolTip("Show a new face speaking the synthesis beside the talker: the "
                              "talker's offsets on its mean shape and appearance (Add face... "
                              "makes one from a photo or a video)")
        self.transfer_combo = QtWidgets.QComboBox()
        for text, key, tip in TRANSFERS:
            self.transfer_combo.addItem(text, key)
            self.transfer_combo.setItemData(self.transfer_combo.count() - 1, tip,
                                            QtCore.Qt.ItemDataRole.ToolTipRole)
        self.scale_check = QtWidgets.QCheckBox("scale lips")
        self.scale_check.setToolTip("Scale the lip movements by the ratio of the face's mouth "
                                    "width to the talker's")
        self.match_check = QtWidgets.QCheckBox("match opening")
        self.match_check.setToolTip("Start from the talker's mean mouth opening: a face made "
                                    "from closed-mouth frames otherwise crosses its lips on "
                                    "closures")
        lay.addWidget(QtWidgets.QLabel("Face"))
        lay.addWidget(self.combo, 1)
        lay.addWidget(self.transfer_combo)
        lay.addWidget(self.scale_check)
        lay.addWidget(self.match_check)
        self.add_button = QtWidgets.QPushButton("Add face...")
        self.add_button.setToolTip("Make a new face from a photo or a video of a person (its "
                                   "landmarks by dlib's proposals, research use only)")
        self.add_button.clicked.connect(self.addClicked)
        lay.addWidget(self.add_button)
        self.set_faces([])
        self.combo.currentIndexChanged.connect(lambda _i: self.faceChanged.emit(self.face()))
        self.transfer_combo.currentIndexChanged.connect(lambda _i: self.optionsChanged.emit())
        self.scale_check.toggled.connect(lambda _b: self.optionsChanged.emit())
        self.match_check.toggled.connect(lambda _b: self.optionsChanged.emit())

    def set_faces(self, names, note: str = "") -> None:
        """Offer ``names`` (the chosen one kept if still there); ``note`` as the tooltip of
        an empty list (why there are none)."""
        keep = self.face()
        self.combo.blockSignals(True)
        self.combo.clear()
        self.combo.addItem(TALKER_TEXT, "")
        for n in names:
            self.combo.addItem(n, n)
        i = self.combo.findData(keep)
        self.combo.setCurrentIndex(max(i, 0))
        self.combo.blockSignals(False)
        has = bool(names)
        for w in (self.combo, self.transfer_combo, self.scale_check, self.match_check):
            w.setEnabled(has)
        if not has and note:
            self.combo.setToolTip(note)
        if keep and i < 0:
            self.faceChanged.emit("")

    def face(self) -> str:
        """The chosen face's name ("" for the talker only)."""
        return self.combo.currentData() or "" if self.combo.count() else ""

    def choose(self, name: str) -> None:
        """Select the face ``name`` ("" for the talker only)."""
        i = self.combo.findData(name or "")
        if i < 0:
            raise ValueError(f"no face {name!r} to choose")
        self.combo.setCurrentIndex(i)

    def options(self) -> dict:
        """``{"appearance": full | mouth | none, "mouth_scale": bool, "match_opening": bool}``."""
        return {"appearance": self.transfer_combo.currentData(),
                "mouth_scale": self.scale_check.isChecked(),
                "match_opening": self.match_check.isChecked()}


def face_frames(model, face, result, options: dict, progress=None, cancel=None) -> np.ndarray:
    """(n, H, W, 3) uint8: the talker's synthesis ``result`` spoken by ``face`` (a
    :class:`core.faces.TargetFace`) in its own picture (:func:`core.faces.animate_frames`)."""
    from core.faces import animate_frames

    return np.stack(list(animate_frames(model, face, result.params, n_shape=result.n_shape,
                                        appearance=options.get("appearance", "full"),
                                        mouth_scale=bool(options.get("mouth_scale")),
                                        match_opening=bool(options.get("match_opening")),
                                        progress=progress, cancel=cancel)))
