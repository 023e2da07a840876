"""Starting (issue 25, point 1): File > New project beside Open, File > Open Recent kept in
QSettings, ``workbench gui DIR`` on a missing folder creates it and says so (the GUI asks), and
an empty project shows a first-run panel that leads to File > Import recordings."""
from __future__ import annotations

import pytest
from PySide6 import QtCore, QtWidgets

from core.store import Project
from workbench.app import MainWindow, run_gui

LEFT = QtCore.Qt.MouseButton.LeftButton


@pytest.fixture(autouse=True)
def own_settings(tmp_path, monkeypatch):
    """QSettings in a folder of the test's (never the user's recent list)."""
    for fmt in (QtCore.QSettings.Format.NativeFormat, QtCore.QSettings.Format.IniFormat):
        QtCore.QSettings.setPath(fmt, QtCore.QSettings.Scope.UserScope, str(tmp_path / "cfg"))
    yield


def _menu(win, title):
    return next(a.menu() for a in win.menuBar().actions() if a.text().replace("&", "") == title)


def _entry(menu, text):
    return next(a for a in menu.actions() if a.text().replace("&", "").startswith(text))


def test_new_project_recent_projects_and_the_first_run_panel(qtbot, tmp_path, monkeypatch):
    win = MainWindow()
    qtbot.addWidget(win)
    win.resize(1100, 700)
    win.show()
    file_menu = _menu(win, "File")
    texts = [a.text().replace("&", "") for a in file_menu.actions()]
    assert texts[:3] == ["New project...", "Open project...", "Open Recent"]
    recent = _entry(file_menu, "Open Recent").menu()
    assert [a.text() for a in recent.actions()] == ["(no recent projects)"]
    # no project: the panel offers New and Open
    panel = win.start_panel
    assert panel.isVisible() and panel.new_button.isVisible() and panel.open_button.isVisible()
    assert not panel.import_button.isVisible()
    target = tmp_path / "my-recordings"
    monkeypatch.setattr(QtWidgets.QFileDialog, "getSaveFileName",
                        staticmethod(lambda *a, **k: (str(target), "")))
    _entry(file_menu, "New project").trigger()                 # File > New project...
    assert Project.is_project(target) and win.session.project.directory == target.resolve()
    # an empty project: the first-run panel leads to Import recordings
    assert panel.isVisible() and panel.import_button.isVisible()
    assert "This project is empty" in panel.text.text()
    assert "Import recordings" in win.statusBar().currentMessage()
    win.grab().save(str(tmp_path / "first_run.png"))
    qtbot.mouseClick(panel.import_button, LEFT)
    dlg = win.recordings_dialog
    assert dlg.isVisible()
    dlg.close()
    # the recent list now holds it, persisted: a new window lists it and opens it from there
    assert [a.text() for a in recent.actions()][0] == str(target.resolve())
    win.close()
    with Project.open(target) as p:                            # give it media: no panel
        p.add_media_record("clip", kind="video", path=tmp_path / "clip.mp4", n_frames=10)
    win2 = MainWindow()
    qtbot.addWidget(win2)
    win2.show()
    recent2 = _entry(_menu(win2, "File"), "Open Recent").menu()
    first = recent2.actions()[0]
    assert first.text() == str(target.resolve())
    first.trigger()
    assert win2.session.project is not None and win2.session.media.name == "clip"
    assert not win2.start_panel.isVisible()
    win2.close()


def test_a_missing_folder_is_offered_as_a_new_project(qtbot, tmp_path, monkeypatch):
    win = MainWindow()
    qtbot.addWidget(win)
    win.show()
    missing = tmp_path / "not-yet"
    asked = []

    def no(*args):
        asked.append(args[2])
        return QtWidgets.QMessageBox.StandardButton.No
    monkeypatch.setattr(QtWidgets.QMessageBox, "question", staticmethod(no))
    assert win.open_project(missing) is False and not missing.exists()
    assert "does not exist" in asked[0] and "Create a new" in asked[0]
    monkeypatch.setattr(QtWidgets.QMessageBox, "question",
                        staticmethod(lambda *a: QtWidgets.QMessageBox.StandardButton.Yes))
    assert win.open_project(missing) is True and Project.is_project(missing)
    assert win.start_panel.import_button.isVisible()
    win.close()


def test_workbench_gui_on_a_missing_folder_creates_it_and_says_so(tmp_path, capsys, qapp):
    missing = tmp_path / "fresh"
    assert run_gui(str(missing), create=False) == 2
    assert "no such project folder" in capsys.readouterr().err and not missing.exists()
    shots = tmp_path / "shots"
    assert run_gui(str(missing), screenshot_dir=str(shots)) == 0
    out = capsys.readouterr().out
    assert f"{missing} did not exist: created a new, empty project there" in out
    assert Project.is_project(missing) and (shots / "annotate.png").is_file()
