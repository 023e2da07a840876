"""The Synthesis view's choice of synthesiser (:class:`MethodPicker`): unit selection planned
over the whole sentence, the paper's phone-by-phone selection (Eq. 5), or the learned
sliding-window predictor, with the predictor's state and its Train button.

It owns its widgets and emits signals; training runs in the view's background job bar.
"""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

__all__ = ["MethodPicker", "METHOD_CHOICES"]

#: (label, method, selection) in the combo's order.
METHOD_CHOICES = (
    ("Unit selection: whole sentence", "unit", "search"),
    ("Unit selection: phone by phone (Eq. 5)", "unit", "paper"),
    ("Learned predictor", "learned", "search"),
)


class MethodPicker(QtWidgets.QWidget):
    """Signals: ``changed()`` (another synthesiser chosen), ``trainClicked()``."""

    changed = QtCore.Signal()
    trainClicked = QtCore.Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.combo = QtWidgets.QComboBox()
        for text, method, selection in METHOD_CHOICES:
            self.combo.addItem(text, (method, selection))
        self.combo.setToolTip(
            "Whole sentence: one unit per phone on the best paths through the codebook "
            "(target and join costs; runs of units recorded together are free), N paths "
            "blended. Phone by phone: the paper's Eq. 5, N examples per phone. Learned: the "
            "sliding-window network trained on the codebook's sentences (Taylor et al. 2017)")
        self.combo.currentIndexChanged.connect(lambda _i: self.changed.emit())
        self.train_button = QtWidgets.QPushButton("Train predictor")
        self.train_button.setToolTip("Train the learned predictor on the codebook's training "
                                     "sentences (in the background) and keep it in the project")
        self.train_button.clicked.connect(self.trainClicked)
        self.state = QtWidgets.QLabel("")
        self.state.setStyleSheet("color: #555;")
        lay.addWidget(QtWidgets.QLabel("Synthesiser"))
        lay.addWidget(self.combo, 1)
        lay.addWidget(self.train_button)
        lay.addWidget(self.state)

    def choice(self) -> tuple[str, str]:
        """``(method, selection)``: ``("unit" | "learned", "search" | "paper")``."""
        return self.combo.currentData()

    def set_choice(self, method: str, selection: str = "search") -> None:
        for i in range(self.combo.count()):
            m, s = self.combo.itemData(i)
            if m == method and (method == "learned" or s == selection):
                self.combo.setCurrentIndex(i)
                return

    def set_predictor_state(self, text: str, ready: bool) -> None:
        """Say whether the project has a predictor for the current codebook."""
        self.state.setText(text)
        self.train_button.setText("Retrain predictor" if ready else "Train predictor")
        item = self.combo.model().item(2)
        item.setEnabled(bool(ready))
        if not ready and self.choice()[0] == "learned":
            self.combo.setCurrentIndex(0)
