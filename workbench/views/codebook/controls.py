"""The control bar of the Codebook view: Build, Cancel, the build's progress, the
parameter drawn everywhere, and the status line.

:class:`ControlBar` owns its widgets and emits signals; the codebook, the running build
(:class:`~workbench.views.codebook.builder.CodebookBuilder`) and the parameter shown live in
:class:`~workbench.views.codebook.view.CodebookView`, which wires them.
"""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

__all__ = ["ControlBar"]


class ControlBar(QtWidgets.QWidget):
    """Build / Cancel / progress, the parameter combo and the status line (no Reload: the view
    follows the project's changes).

    Signals: ``buildClicked()``, ``cancelClicked()``,
    ``parameterPicked(int)`` (the combo's index; not emitted by :meth:`set_parameters`).
    """

    buildClicked = QtCore.Signal()
    cancelClicked = QtCore.Signal()
    parameterPicked = QtCore.Signal(int)

    def __init__(self, parent=None):
        super().__init__(parent)
        bar = QtWidgets.QHBoxLayout(self)
        bar.setContentsMargins(0, 0, 0, 0)
        self.build_button = QtWidgets.QPushButton("Build")
        self.build_button.setToolTip("Build PROJECT/codebook.npz in the background (Sec. 3-3.1)")
        self.build_button.clicked.connect(self.buildClicked)
        self.cancel_button = QtWidgets.QPushButton("Cancel")
        self.cancel_button.setEnabled(False)
        self.cancel_button.clicked.connect(self.cancelClicked)
        self.progress_bar = QtWidgets.QProgressBar(minimum=0, maximum=100, value=0)
        self.progress_bar.setMaximumWidth(180)
        self.param_combo = QtWidgets.QComboBox()
        self.param_combo.setToolTip("p1..pk shape, q1..ql appearance parameters (sd units)")
        self.param_combo.currentIndexChanged.connect(self.parameterPicked)
        self.status_label = QtWidgets.QLabel("")
        self.status_label.setSizePolicy(QtWidgets.QSizePolicy.Policy.Ignored,
                                        QtWidgets.QSizePolicy.Policy.Preferred)
        for w in (self.build_button, self.cancel_button, self.progress_bar,
                  QtWidgets.QLabel("Parameter"), self.param_combo):
            bar.addWidget(w)
        bar.addWidget(self.status_label, 1)

    def set_parameters(self, names: list[str]) -> None:
        """The combo's parameters (the first current; none: disabled), quietly."""
        self.param_combo.setEnabled(bool(names))
        self.param_combo.blockSignals(True)
        self.param_combo.clear()
        if names:
            self.param_combo.addItems(names)
            self.param_combo.setCurrentIndex(0)
        self.param_combo.blockSignals(False)

    def set_building(self, building: bool, can_build: bool) -> None:
        """Build enabled when not ``building`` and ``can_build``; Cancel while ``building``."""
        self.build_button.setEnabled(not building and can_build)
        self.cancel_button.setEnabled(building)

    def set_progress(self, fraction: float, message: str | None = None) -> None:
        self.progress_bar.setValue(int(round(100 * fraction)))
        if message is not None:
            self.status_label.setText(message)

    def say(self, text: str) -> None:
        self.status_label.setText(text)
        self.status_label.setToolTip(text)
