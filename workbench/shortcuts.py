"""One registry of keyboard shortcuts, so the cheat sheet lists exactly what is bound."""
from __future__ import annotations

from dataclasses import dataclass

from PySide6 import QtGui, QtWidgets

__all__ = ["Shortcut", "ShortcutRegistry", "CheatSheet"]


@dataclass(frozen=True)
class Shortcut:
    view: str
    key: str
    description: str


class ShortcutRegistry:
    def __init__(self):
        self.entries: list[Shortcut] = []

    def add(self, parent: QtWidgets.QWidget, view: str, key: str, description: str, slot,
            auto_repeat: bool = False) -> QtGui.QAction:
        """Bind ``key`` on ``parent`` (shortcut context: the parent's window) to ``slot``."""
        action = QtGui.QAction(description, parent)
        action.setShortcut(QtGui.QKeySequence(key))
        action.setAutoRepeat(auto_repeat)
        action.triggered.connect(slot)
        parent.addAction(action)
        self.entries.append(Shortcut(view, key, description))
        return action

    def note(self, view: str, key: str, description: str) -> None:
        """List a binding handled elsewhere (mouse gestures, keys handled by a widget)."""
        self.entries.append(Shortcut(view, key, description))


class CheatSheet(QtWidgets.QDialog):
    def __init__(self, registry: ShortcutRegistry, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Keyboard shortcuts")
        self.resize(560, 520)
        table = QtWidgets.QTableWidget(len(registry.entries), 3, self)
        table.setHorizontalHeaderLabels(["View", "Key", "Does"])
        for r, s in enumerate(registry.entries):
            for c, text in enumerate((s.view, s.key, s.description)):
                table.setItem(r, c, QtWidgets.QTableWidgetItem(text))
        table.resizeColumnsToContents()
        table.horizontalHeader().setStretchLastSection(True)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addWidget(table)
        self.table = table
