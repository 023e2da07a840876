"""The rating slider of a viewing test (:class:`RatingSlider`): ITU-R BT.500's continuous
quality scale as a 1-50 slider labelled with the five quality words, Bad to Excellent.

Keyboard operable: the arrows move it by 1, Page Up / Page Down by 10, Home / End to the ends;
Enter (or Return) submits the value shown. A rating is never taken without the viewer acting:
the slider starts in the middle with no value ("not rated"), and Enter submits only after the
viewer moved it or, with the handle in the middle untouched, pressed Enter a second time to
confirm the middle. Once submitted the slider is locked (:meth:`RatingSlider.reset` unlocks it
for the next stimulus).
"""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from core.viewing.design import QUALITY_WORDS

__all__ = ["RatingSlider", "RATING_MIN", "RATING_MAX"]

RATING_MIN, RATING_MAX = 1, 50
_ENTER = (QtCore.Qt.Key.Key_Return, QtCore.Qt.Key.Key_Enter)


class _Slider(QtWidgets.QSlider):
    """A QSlider that reports Enter instead of passing it on."""

    enterPressed = QtCore.Signal()

    def keyPressEvent(self, event) -> None:
        if event.key() in _ENTER:
            self.enterPressed.emit()
            event.accept()
            return
        super().keyPressEvent(event)


class RatingSlider(QtWidgets.QWidget):
    """One rating: a caption (``A``, ``B`` or empty), the 1-50 slider, the five words.

    Signals
    -------
    submitted(float) : the viewer gave this rating (1-50); the slider is locked after it.
    touched() : the viewer moved the slider for the first time.
    """

    submitted = QtCore.Signal(float)
    touched = QtCore.Signal()

    def __init__(self, caption: str = "", parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(4, 4, 4, 4)
        self.caption = QtWidgets.QLabel(caption)
        self.caption.setStyleSheet("font-size: 16pt; font-weight: bold;")
        self.caption.setAlignment(QtCore.Qt.AlignmentFlag.AlignCenter)
        self.caption.setVisible(bool(caption))
        lay.addWidget(self.caption)
        self.slider = _Slider(QtCore.Qt.Orientation.Horizontal)
        self.slider.setRange(RATING_MIN, RATING_MAX)
        self.slider.setSingleStep(1)
        self.slider.setPageStep(10)
        self.slider.setTickPosition(QtWidgets.QSlider.TickPosition.TicksBelow)
        self.slider.setTickInterval(10)
        self.slider.setMinimumWidth(420)
        self.slider.setFocusPolicy(QtCore.Qt.FocusPolicy.StrongFocus)
        lay.addWidget(self.slider)
        words = QtWidgets.QHBoxLayout()
        self.word_labels = []
        for w in QUALITY_WORDS:
            lab = QtWidgets.QLabel(w)
            lab.setAlignment(QtCore.Qt.AlignmentFlag.AlignCenter)   # at the grade's centre
            words.addWidget(lab, 1)
            self.word_labels.append(lab)
        lay.addLayout(words)
        self.state = QtWidgets.QLabel("")
        self.state.setAlignment(QtCore.Qt.AlignmentFlag.AlignCenter)
        self.state.setStyleSheet("color: #555;")
        lay.addWidget(self.state)
        self.slider.valueChanged.connect(self._moved)
        self.slider.enterPressed.connect(self.confirm)
        self.moved = self.locked = False
        self._confirm_middle = False
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Unlocked, in the middle, not rated."""
        self.locked = self.moved = self._confirm_middle = False
        self.slider.blockSignals(True)
        self.slider.setValue((RATING_MIN + RATING_MAX) // 2)
        self.slider.blockSignals(False)
        self.slider.setEnabled(True)
        self.state.setText("Move the slider (arrow keys), then press Enter")

    def lock(self, text: str = "Rated") -> None:
        """No more input (rated, or rated before this session resumed)."""
        self.locked = True
        self.slider.setEnabled(False)
        self.state.setText(text)

    def value(self) -> float:
        return float(self.slider.value())

    def _moved(self, _v: int) -> None:
        if self.locked:
            return
        first = not self.moved
        self.moved, self._confirm_middle = True, False
        self.state.setText("Press Enter to give this rating")
        if first:
            self.touched.emit()

    def confirm(self) -> bool:
        """Enter: submit the value if the viewer moved the slider or confirms the middle;
        True when a rating was submitted."""
        if self.locked or not self.slider.isEnabled():
            return False
        if not self.moved and not self._confirm_middle:
            self._confirm_middle = True
            self.state.setText("Press Enter again to give the middle rating, or move the slider")
            return False
        self.lock("Rated")
        self.submitted.emit(self.value())
        return True

    def setFocus(self, *args) -> None:  # noqa: N802 - Qt's name
        self.slider.setFocus(*args)
