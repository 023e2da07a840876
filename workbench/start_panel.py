"""The first-run panel above the views: with no project open it offers New project, Open
project and the recent projects; with an empty project open it leads to File > Import
recordings. It hides itself once the project has media."""
from __future__ import annotations

from pathlib import Path

from PySide6 import QtCore, QtWidgets

__all__ = ["StartPanel"]

NO_PROJECT = ("<b>No project open.</b> A project is a folder holding your recordings' "
              "annotations, models and codebooks. Make a new one, or open one.")
EMPTY = ("<b>This project is empty.</b> Start by importing your recordings: videos with their "
         "sound, and beside each its transcript (a <code>.txt</code>, GRID <code>.align</code>, "
         "TextGrid, <code>.lab</code>...). The dialog lists what it found before anything "
         "changes (File &gt; Import recordings..., Ctrl+I).")


class StartPanel(QtWidgets.QFrame):
    """Signals: ``newClicked()``, ``openClicked()``, ``importClicked()``,
    ``recentChosen(str folder)``."""

    newClicked = QtCore.Signal()
    openClicked = QtCore.Signal()
    importClicked = QtCore.Signal()
    recentChosen = QtCore.Signal(str)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setObjectName("startPanel")
        self.setStyleSheet("#startPanel { background: #eef4fb; border: 1px solid #9db8d9; "
                           "border-radius: 4px; }")
        lay = QtWidgets.QVBoxLayout(self)
        self.text = QtWidgets.QLabel(NO_PROJECT)
        self.text.setWordWrap(True)
        self.text.setTextFormat(QtCore.Qt.TextFormat.RichText)
        lay.addWidget(self.text)
        row = QtWidgets.QHBoxLayout()
        self.import_button = QtWidgets.QPushButton("Import recordings...")
        self.import_button.setToolTip("File > Import recordings... (Ctrl+I)")
        self.new_button = QtWidgets.QPushButton("New project...")
        self.new_button.setToolTip("File > New project... (Ctrl+N)")
        self.open_button = QtWidgets.QPushButton("Open project...")
        self.open_button.setToolTip("File > Open project... (Ctrl+O)")
        self.recent_box = QtWidgets.QComboBox()
        self.recent_box.setPlaceholderText("Recent projects")
        self.recent_box.setMinimumContentsLength(30)
        for w in (self.import_button, self.new_button, self.open_button, self.recent_box):
            row.addWidget(w)
        row.addStretch(1)
        lay.addLayout(row)
        self.import_button.clicked.connect(self.importClicked)
        self.new_button.clicked.connect(self.newClicked)
        self.open_button.clicked.connect(self.openClicked)
        self.recent_box.activated.connect(
            lambda i: self.recentChosen.emit(self.recent_box.itemData(i)))
        self.set_state(None, 0)

    def set_recent(self, folders: list[str]) -> None:
        self.recent_box.clear()
        for f in folders:
            self.recent_box.addItem(Path(f).name or f, f)
            self.recent_box.setItemData(self.recent_box.count() - 1, f,
                                        QtCore.Qt.ItemDataRole.ToolTipRole)
        self.recent_box.setCurrentIndex(-1)
        self.recent_box.setVisible(bool(folders) and not self.import_button.isVisibleTo(self))

    def set_state(self, project, n_media: int) -> None:
        """Show the panel for ``project`` (None: no project) with ``n_media`` media; hidden
        when there are media."""
        empty = project is not None
        self.text.setText(EMPTY if empty else NO_PROJECT)
        self.import_button.setVisible(empty)
        for w in (self.new_button, self.open_button):
            w.setVisible(not empty)
        self.recent_box.setVisible(not empty and self.recent_box.count() > 0)
        self.setVisible(project is None or n_media == 0)
