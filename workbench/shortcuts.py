"""One registry of keyboard shortcuts, so the cheat sheet lists exactly what is bound; views
can add help pages to it (the Annotate view adds the landmark scheme's numbered diagram)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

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
        self.pages: dict[str, Callable[[], QtWidgets.QWidget]] = {}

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

    def add_page(self, title: str, make: Callable[[], QtWidgets.QWidget]) -> None:
        """A help page for the cheat sheet: ``make()`` builds its widget when it opens (the
        first registration of a title wins)."""
        self.pages.setdefault(title, make)

    def is_free(self, view: str, key: str) -> bool:
        """Whether ``key`` is bound neither in ``view`` nor for all views."""
        seq = QtGui.QKeySequence(key).toString()
        return bool(seq) and not any(QtGui.QKeySequence(s.key).toString() == seq
                                     and s.view in (view, "All") for s in self.entries)

    def conflicts(self) -> list[tuple[str, str, list[str]]]:
        """``(view, key, descriptions)`` for every key bound twice in one view, or in a view
        and for all views (shortcuts of hidden views are disabled, so only these clash)."""
        seen: dict[tuple[str, str], list[str]] = {}
        for s in self.entries:
            key = QtGui.QKeySequence(s.key).toString()
            if key:                            # mouse gestures ("Click") are no key sequence
                seen.setdefault((s.view, key), []).append(s.description)
        out = []
        for (view, key), what in seen.items():
            if view != "All":
                what = what + seen.get(("All", key), [])
            if len(what) > 1:
                out.append((view, key, what))
        return out


class CheatSheet(QtWidgets.QDialog):
    """Every key (the registry's table) and the registered help pages, one tab each."""

    def __init__(self, registry: ShortcutRegistry, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Keyboard shortcuts and help")
        table = QtWidgets.QTableWidget(len(registry.entries), 3, self)
        table.setHorizontalHeaderLabels(["View", "Key", "Does"])
        for r, s in enumerate(registry.entries):
            for c, text in enumerate((s.view, s.key, s.description)):
                table.setItem(r, c, QtWidgets.QTableWidgetItem(text))
        table.resizeColumnsToContents()
        table.horizontalHeader().setStretchLastSection(True)
        self.tabs = QtWidgets.QTabWidget(self)
        self.tabs.addTab(table, "Keys")
        self.pages: dict[str, QtWidgets.QWidget] = {}
        for title, make in registry.pages.items():
            scroll = QtWidgets.QScrollArea()
            scroll.setWidgetResizable(True)
            page = make()
            scroll.setWidget(page)
            self.tabs.addTab(scroll, title)
            self.pages[title] = page
        if self.pages:
            self.resize(1010, 660)
        else:
            self.resize(560, 520)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addWidget(self.tabs)
        self.table = table

    def show_page(self, title: str) -> None:
        """Bring the help page ``title`` to the front."""
        for i in range(self.tabs.count()):
            if self.tabs.tabText(i) == title:
                self.tabs.setCurrentIndex(i)
