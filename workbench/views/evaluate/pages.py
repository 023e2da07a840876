"""The pages of a viewing session (:class:`StartPage`, :class:`TrialPage`, :class:`NoticePage`),
laid out here; :class:`workbench.views.evaluate.session_panel.SessionPanel` switches between
them and drives them. Nothing on them names a condition or a file.
"""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

__all__ = ["StartPage", "TrialPage", "NoticePage"]

_BIG = "font-size: 20pt;"
_HUGE = "font-size: 28pt;"
_CENTRE = QtCore.Qt.AlignmentFlag.AlignCenter


class StartPage(QtWidgets.QWidget):
    """Test, viewer ID, Start (Enter in the ID field too), Full screen.

    Signal ``startClicked()``."""

    startClicked = QtCore.Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        outer = QtWidgets.QHBoxLayout(self)
        column = QtWidgets.QWidget()
        column.setMaximumWidth(560)
        outer.addStretch(1)
        outer.addWidget(column, 3)
        outer.addStretch(1)
        lay = QtWidgets.QVBoxLayout(column)
        lay.addStretch(1)
        title = QtWidgets.QLabel("Viewing test")
        title.setStyleSheet(_BIG)
        lay.addWidget(title)
        form = QtWidgets.QFormLayout()
        self.test_combo = QtWidgets.QComboBox()
        self.viewer_edit = QtWidgets.QLineEdit()
        self.viewer_edit.setPlaceholderText("your viewer ID")
        self.viewer_edit.returnPressed.connect(self.startClicked)
        form.addRow("Test", self.test_combo)
        form.addRow("Viewer ID", self.viewer_edit)
        lay.addLayout(form)
        row = QtWidgets.QHBoxLayout()
        self.start_button = QtWidgets.QPushButton("Start")
        self.start_button.setDefault(True)
        self.start_button.clicked.connect(self.startClicked)
        self.fullscreen_button = QtWidgets.QPushButton("Full screen (F11, Esc leaves)")
        self.fullscreen_button.setCheckable(True)
        row.addWidget(self.start_button)
        row.addStretch(1)
        row.addWidget(self.fullscreen_button)
        lay.addLayout(row)
        self.note = QtWidgets.QLabel(
            "You will see short sequences of a talking face. Watch each one, then rate how "
            "natural it looks on the scale from Bad to Excellent: move the slider with the "
            "arrow keys (or the mouse) and press Enter.")
        self.note.setWordWrap(True)
        self.note.setStyleSheet("color: #444; padding-top: 12px;")
        lay.addWidget(self.note)
        lay.addStretch(2)


class TrialPage(QtWidgets.QWidget):
    """"Sequence 3 of 20" (and A / B), a resume note, the player, the rating row (sliders
    added by the panel), Replay with the replays left, Stop session."""

    def __init__(self, player: QtWidgets.QWidget, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        self.header = QtWidgets.QLabel("")
        self.header.setStyleSheet(_BIG)
        self.header.setAlignment(_CENTRE)
        self.resume_note = QtWidgets.QLabel("")
        self.resume_note.setAlignment(_CENTRE)
        self.resume_note.setStyleSheet("color: #205080;")
        lay.addWidget(self.header)
        lay.addWidget(self.resume_note)
        lay.addWidget(player, 1)
        self.rating_box = QtWidgets.QWidget()
        self.rating_layout = QtWidgets.QHBoxLayout(self.rating_box)
        lay.addWidget(self.rating_box)
        row = QtWidgets.QHBoxLayout()
        self.replay_button = QtWidgets.QPushButton("Replay")
        self.replay_button.setFocusPolicy(QtCore.Qt.FocusPolicy.NoFocus)  # Enter is the rating's
        self.replays_label = QtWidgets.QLabel("")
        self.stop_button = QtWidgets.QPushButton("Stop session")
        self.stop_button.setFocusPolicy(QtCore.Qt.FocusPolicy.NoFocus)
        self.stop_button.setToolTip("Back to the start page; the ratings given are kept and the "
                                    "viewer can resume later")
        row.addWidget(self.replay_button)
        row.addWidget(self.replays_label)
        row.addStretch(1)
        row.addWidget(self.stop_button)
        lay.addLayout(row)


class NoticePage(QtWidgets.QWidget):
    """A big centred ``title`` ("Take a break", "Thank you"), a ``note`` and one ``button``."""

    def __init__(self, title: str, button: str, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addStretch(1)
        self.title = QtWidgets.QLabel(title)
        self.title.setStyleSheet(_HUGE)
        self.title.setAlignment(_CENTRE)
        self.note = QtWidgets.QLabel("")
        self.note.setAlignment(_CENTRE)
        self.button = QtWidgets.QPushButton(button)
        lay.addWidget(self.title)
        lay.addWidget(self.note)
        lay.addWidget(self.button, 0, _CENTRE)
        lay.addStretch(1)
