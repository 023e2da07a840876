"""The View menu and Ctrl+1...Ctrl+7 open their own view (issue 25, point 5: every entry opened
Annotate, triggered(bool) overriding the lambda's default), and Redo is Ctrl+Y in the Edit
menu as in F1 and the README, Ctrl+Shift+Z also redoing (point 10)."""
from __future__ import annotations

from PySide6 import QtCore, QtGui

from workbench.app import MainWindow


def _shown(qtbot, win):
    win.show()
    win.activateWindow()
    qtbot.waitUntil(win.isActiveWindow, timeout=3000)   # window shortcuts need it active


def _menu(win, title):
    return next(a.menu() for a in win.menuBar().actions() if a.text().replace("&", "") == title)


def test_every_view_entry_and_shortcut_opens_its_own_view(qtbot):
    win = MainWindow()
    qtbot.addWidget(win)
    _shown(qtbot, win)
    names = list(win.views)
    assert len(names) == 7
    entries = [a for a in _menu(win, "View").actions() if a.text() in names]
    assert [a.text() for a in entries] == names
    for action in reversed(entries):            # through the menu's own actions
        action.trigger()
        assert win.tabs.tabText(win.tabs.currentIndex()) == action.text()
        assert win.tabs.currentWidget() is win.views[action.text()]
    for i in reversed(range(len(names))):        # and the keys, as typed
        qtbot.keyClick(win, QtCore.Qt.Key(QtCore.Qt.Key.Key_1 + i),
                       QtCore.Qt.KeyboardModifier.ControlModifier)
        assert win.tabs.tabText(win.tabs.currentIndex()) == names[i], f"Ctrl+{i + 1}"
        assert win.view_actions[names[i]].shortcut().toString() == f"Ctrl+{i + 1}"
    win.close()


def test_redo_is_ctrl_y_in_the_menu_and_the_cheat_sheet(qtbot):
    win = MainWindow()
    qtbot.addWidget(win)
    _shown(qtbot, win)
    redo = next(a for a in _menu(win, "Edit").actions() if a.text().replace("&", "") == "Redo")
    assert redo.shortcut().toString() == "Ctrl+Y"            # what the menu shows
    assert [k.toString() for k in redo.shortcuts()] == ["Ctrl+Y", "Ctrl+Shift+Z"]
    sheet = win.show_cheat_sheet()
    rows = {(sheet.table.item(r, 1).text(), sheet.table.item(r, 2).text())
            for r in range(sheet.table.rowCount())}
    assert ("Ctrl+Y", "Redo") in rows and ("Ctrl+Shift+Z", "Redo (also)") in rows
    sheet.close()
    # both keys redo: an edit on the stack, undone, redone by each
    stack = win.session.undo_stack
    done = []

    class Edit(QtGui.QUndoCommand):
        def redo(self):
            done.append(1)

        def undo(self):
            done.pop()
    stack.push(Edit("edit"))
    for key, mods in ((QtCore.Qt.Key.Key_Y, QtCore.Qt.KeyboardModifier.ControlModifier),
                      (QtCore.Qt.Key.Key_Z, QtCore.Qt.KeyboardModifier.ControlModifier
                       | QtCore.Qt.KeyboardModifier.ShiftModifier)):
        qtbot.keyClick(win, QtCore.Qt.Key.Key_Z, QtCore.Qt.KeyboardModifier.ControlModifier)
        assert done == []
        qtbot.keyClick(win, key, mods)
        assert done == [1]
    win.close()
