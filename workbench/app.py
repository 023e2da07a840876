"""The workbench main window: views over one shared session, menus, recent projects,
shortcuts with a cheat sheet, and offscreen screenshots of every view.
"""
from __future__ import annotations

import sys
import traceback
from pathlib import Path

import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

from workbench.frames import FrameLoader
from workbench.session import Session
from workbench.shortcuts import CheatSheet, ShortcutRegistry
from workbench.start_panel import StartPanel

ORG, APP = "talking-face-workbench", "workbench"


def _pending(text: str) -> QtWidgets.QWidget:
    w = QtWidgets.QWidget()
    lay = QtWidgets.QVBoxLayout(w)
    label = QtWidgets.QLabel(f"<h2>Not here yet</h2><p>{text}</p>")
    label.setWordWrap(True)
    label.setAlignment(QtCore.Qt.AlignmentFlag.AlignCenter)
    lay.addWidget(label)
    return w


def open_project_dir(path: str | Path):
    """A store project for ``path``: an existing project, or a sample folder imported in place."""
    from core.store import Project

    path = Path(path)
    if Project.is_project(path):
        return Project.open(path)
    if (path / "project.json").exists():
        return Project.create_from_sample(path)
    return Project.create(path)


class MainWindow(QtWidgets.QMainWindow):
    def __init__(self, project=None):
        super().__init__()
        from workbench import file_dialogs

        file_dialogs.install()  # every file dialog picks icons by name: none opens the store
        self.setWindowTitle("Talking-face workbench")
        self.resize(1200, 800)
        self.session = Session(self)
        self.loader = FrameLoader(self)
        self.shortcuts = ShortcutRegistry()
        self.settings = QtCore.QSettings(ORG, APP)
        self.tabs = QtWidgets.QTabWidget()
        self.start_panel = StartPanel()
        central = QtWidgets.QWidget()
        cl = QtWidgets.QVBoxLayout(central)
        cl.setContentsMargins(0, 0, 0, 0)
        cl.addWidget(self.start_panel)
        cl.addWidget(self.tabs, 1)
        self.setCentralWidget(central)
        from workbench.views.annotate import AnnotateView

        self.views: dict[str, QtWidgets.QWidget] = {
            "Annotate": AnnotateView(self.session, self.loader, self.shortcuts)}
        self.views["Model"] = self._model_view()
        from workbench.views.track import TrackView

        self.views["Track"] = TrackView(self.session, self.loader, self.shortcuts)
        from workbench.views.codebook import CodebookView

        self.views["Codebook"] = CodebookView(self.session)
        from workbench.views.synthesis import SynthView

        self.views["Synthesis"] = SynthView(self.session)
        from workbench.views.avatar import AvatarView

        self.views["Avatar"] = AvatarView(self.session)
        from workbench.views.evaluate import EvaluateView

        self.views["Evaluate"] = EvaluateView(self.session)
        for name, widget in self.views.items():
            self.tabs.addTab(widget, name)
        self.tabs.currentChanged.connect(self._on_tab)
        viewer = self.views["Evaluate"].session_panel   # a viewer's session: no other views
        viewer.sessionStarted.connect(lambda *_: self._lock_to("Evaluate", True))
        viewer.sessionEnded.connect(lambda *_: self._lock_to("Evaluate", False))
        self._menus()
        self.session.status.connect(lambda m: self.statusBar().showMessage(m, 8000))
        self.session.frameChanged.connect(self._update_title)
        self.session.mediaChanged.connect(lambda _m: self._update_title())
        self.session.projectChanged.connect(self._update_start)
        self.session.dataChanged.connect(self._data_changed)
        self.session.landmarksChanged.connect(self._landmarks_edited)
        sp = self.start_panel
        sp.newClicked.connect(lambda: self.new_project())
        sp.openClicked.connect(self.open_dialog)
        sp.importClicked.connect(self.import_recordings)
        sp.recentChosen.connect(self.open_project)
        self.statusBar().showMessage("Open a project with File > Open, or the sample project")
        self._on_tab(0)
        if project is not None:
            self.open_project(project)

    def _model_view(self) -> QtWidgets.QWidget:
        try:
            from workbench.views.model import ModelView
        except ImportError:
            return _pending("The mode browser (train in the background, one slider per mode) "
                            "arrives with the GUI issue.")
        return ModelView(self.session)

    # --- menus --------------------------------------------------------------------------
    def _menus(self) -> None:
        mb = self.menuBar()
        f = mb.addMenu("&File")
        self._action(f, "&New project...", "Ctrl+N", lambda: self.new_project())
        self._action(f, "&Open project...", "Ctrl+O", self.open_dialog)
        self.recent_menu = f.addMenu("Open &Recent")
        f.addSeparator()
        self._action(f, "Import &recordings...", "Ctrl+I", self.import_recordings,
                     register="Import recordings with their transcripts")
        self._action(f, "Import &video...", "", self.import_video)
        self._action(f, "Import image &folder...", "", self.import_folder)
        f.addSeparator()
        self._action(f, "Re&name media...", "", self.rename_media)
        self._action(f, "Re&move media...", "", self.remove_media)
        f.addSeparator()
        self._action(f, "&Close project", "Ctrl+W", self.session.close_project)
        self._action(f, "&Quit", "Ctrl+Q", self.close)
        e = mb.addMenu("&Edit")
        undo = self.session.undo_stack.createUndoAction(self, "&Undo")
        undo.setShortcut(QtGui.QKeySequence.StandardKey.Undo)
        redo = self.session.undo_stack.createRedoAction(self, "&Redo")
        # Ctrl+Y first: the menu shows it, as F1 and the README say; Ctrl+Shift+Z also redoes
        redo.setShortcuts([QtGui.QKeySequence("Ctrl+Y"), QtGui.QKeySequence("Ctrl+Shift+Z")])
        e.addAction(undo)
        e.addAction(redo)
        self.addAction(undo)
        self.addAction(redo)
        self.undo_action, self.redo_action = undo, redo
        self.shortcuts.note("All", "Ctrl+Z", "Undo")
        self.shortcuts.note("All", "Ctrl+Y", "Redo")
        self.shortcuts.note("All", "Ctrl+Shift+Z", "Redo (also)")
        v = mb.addMenu("&View")
        self.view_actions: dict[str, QtGui.QAction] = {}
        for i, name in enumerate(self.views):
            # triggered(bool) passes `checked`: take it, so it cannot override the index
            self.view_actions[name] = self._action(
                v, name, f"Ctrl+{i + 1}", lambda _checked=False, i=i: self.show_view(i),
                register=f"Show the {name} view")
        h = mb.addMenu("&Help")
        self._action(h, "&Keyboard shortcuts...", "F1", self.show_cheat_sheet)
        self._action(h, "&About", "", self._about)
        self._refresh_recent()

    def show_view(self, which: int | str) -> None:
        """Bring view ``which`` (index or name) to the front."""
        i = list(self.views).index(which) if isinstance(which, str) else int(which)
        self.tabs.setCurrentIndex(i)

    def _action(self, menu, text, key, slot, register: str | None = None) -> QtGui.QAction:
        a = menu.addAction(text)
        if key:
            a.setShortcut(QtGui.QKeySequence(key))
            self.shortcuts.note("All", key, register or text.replace("&", "").rstrip("."))
        a.triggered.connect(slot)
        return a

    def show_cheat_sheet(self) -> CheatSheet:
        dlg = CheatSheet(self.shortcuts, self)
        dlg.open()
        self._cheat = dlg
        return dlg

    def _about(self) -> None:
        QtWidgets.QMessageBox.about(self, "Talking-face workbench",
                                    "Shape and appearance models for visual speech synthesis "
                                    "(Theobald, Bangham, Matthews & Cawley 2004).")

    def _update_start(self) -> None:
        p = self.session.project
        try:
            n = len(p.media()) if p is not None else 0
        except Exception:                    # a closed or damaged store: the views say so
            n = 0
        self.start_panel.set_state(p, n)

    def _data_changed(self, kinds) -> None:
        if "media" in kinds:
            self._update_start()

    def _landmarks_edited(self, media_id: int, _frame: int) -> None:
        """The Track view's summary counts the corrected and accepted frames: refresh it
        (now if it shows the edited media, else when it is shown)."""
        track = self.views.get("Track")
        m = self.session.media
        if track is None or not hasattr(track, "_load_track") or m is None or m.id != media_id:
            return
        if self.tabs.currentWidget() is track:
            track._load_track()
        else:
            self._track_stale = True

    _track_stale = False

    def _on_tab(self, index: int) -> None:
        if self._track_stale and self.tabs.widget(index) is self.views.get("Track"):
            self._track_stale = False
            self.views["Track"]._load_track()
        for i, w in enumerate(self.views.values()):  # shortcuts of hidden views stay quiet
            for a in w.actions():
                a.setEnabled(i == index)

    def _update_title(self, *_):
        p, m = self.session.project, self.session.media
        title = "Talking-face workbench"
        if p is not None:
            title += f" - {p.directory.name}"
        if m is not None:
            title += f" - {m.name} frame {self.session.frame + 1}/{m.n_frames}"
        self.setWindowTitle(title)

    # --- projects -----------------------------------------------------------------------
    def open_dialog(self) -> None:
        d = QtWidgets.QFileDialog.getExistingDirectory(self, "Open or create a project folder")
        if d:
            self.open_project(d)

    def open_project(self, path, ask: bool = True) -> bool:
        """Open (or create) the project in folder ``path`` (or a ``core.store.Project``); a
        folder that does not exist is created after asking (``ask=False``: without)."""
        from core.store import StoreError

        if not hasattr(path, "media") and not Path(path).exists():
            if ask:
                answer = QtWidgets.QMessageBox.question(
                    self, "No such folder", f"{path} does not exist. Create a new, empty "
                    "project there?")
                if answer != QtWidgets.QMessageBox.StandardButton.Yes:
                    self._forget_recent(str(path))
                    return False
            return self.new_project(path)
        try:
            project = open_project_dir(path) if not hasattr(path, "media") else path
        except (StoreError, OSError, ValueError) as exc:
            self._error(f"Cannot open {path}: {exc}")
            return False
        self.session.open_project(project)
        recent = [str(project.directory)] + [r for r in self._recent() if r != str(project.directory)]
        self.settings.setValue("recent", recent[:8])
        self._refresh_recent()
        self._update_title()
        self.statusBar().showMessage(f"Opened {project.directory}", 5000)
        return True

    def _recent(self) -> list[str]:
        v = self.settings.value("recent", [])
        return [v] if isinstance(v, str) else list(v or [])

    def _refresh_recent(self) -> None:
        self.recent_menu.clear()
        recent = self._recent()
        for r in recent:
            self.recent_menu.addAction(r).triggered.connect(
                lambda _checked=False, r=r: self.open_project(r))
        if not recent:
            self.recent_menu.addAction("(no recent projects)").setEnabled(False)
        else:
            self.recent_menu.addSeparator()
            self.recent_menu.addAction("Clear the list", self._clear_recent)
        self.start_panel.set_recent(recent)

    def _forget_recent(self, folder: str) -> None:
        self.settings.setValue("recent", [r for r in self._recent() if r != folder])
        self._refresh_recent()

    def _clear_recent(self) -> None:
        self.settings.setValue("recent", [])
        self._refresh_recent()

    def new_project(self, path: str | Path | None = None) -> bool:
        """File > New project...: a new project in a new (or empty) folder, opened."""
        from core.store import Project, StoreError

        if path is None:
            start = str(Path(self._recent()[0]).parent) if self._recent() else str(Path.home())
            path, _ = QtWidgets.QFileDialog.getSaveFileName(
                self, "New project: name its folder", str(Path(start) / "new-project"), "",
                options=QtWidgets.QFileDialog.Option.ShowDirsOnly)
            if not path:
                return False
        try:
            project = Project.create(path)
        except StoreError as exc:
            self._error(f"Cannot create a project there: {exc}")
            return False
        ok = self.open_project(project)
        if ok:
            self.statusBar().showMessage(
                f"Created the project {project.directory}: import recordings to start (File > "
                "Import recordings...)", 10000)
        return ok

    def import_recordings(self) -> QtWidgets.QDialog | None:
        """File > Import recordings...: the dialog (kept as ``recordings_dialog``)."""
        if self.session.project is None:
            return self._error("Open or create a project first (File > Open project...)")
        from workbench.recordings_dialog import ImportRecordingsDialog

        dlg = ImportRecordingsDialog(self.session, self.settings, self)
        dlg.imported.connect(self._recordings_imported)
        dlg.open()
        self.recordings_dialog = dlg
        return dlg

    def _recordings_imported(self, report) -> None:
        added = [r.name for r in report.results if r.added]
        self.session.open_project(self.session.project)
        self._update_start()
        if added:
            self.session.set_media(self.session.project.get_media(added[0]))
        self.statusBar().showMessage(f"Imported {len(added)} recordings", 8000)

    def _last_folder(self, key: str) -> str:
        return str(self.settings.value(f"dialogs/{key}", ""))

    def import_video(self) -> None:
        if self.session.project is None:
            return self._error("Open a project first")
        from workbench.recordings_dialog import VIDEO_FILTER

        path, _ = QtWidgets.QFileDialog.getOpenFileName(self, "Import video",
                                                        self._last_folder("video"), VIDEO_FILTER)
        if path:
            self.settings.setValue("dialogs/video", str(Path(path).parent))
            self._import(lambda: self.session.project.add_video(path))

    def import_folder(self) -> None:
        if self.session.project is None:
            return self._error("Open a project first")
        d = QtWidgets.QFileDialog.getExistingDirectory(self, "Import image folder",
                                                       self._last_folder("images"))
        if d:
            self.settings.setValue("dialogs/images", str(Path(d).parent))
            self._import(lambda: self.session.project.add_image_folder(d))

    def rename_media(self, new_name: str | None = None) -> None:
        """Rename the current media (asks for the name unless given)."""
        s = self.session
        if s.project is None or s.media is None:
            return self._error("No media to rename: import a recording first")
        if new_name is None:
            new_name, ok = QtWidgets.QInputDialog.getText(self, "Rename media", "New name:",
                                                          text=s.media.name)
            if not ok:
                return None
        from core.store import StoreError

        try:
            m = s.project.rename_media(s.media, new_name)
        except StoreError as exc:
            return self._error(str(exc))
        s.open_project(s.project)
        s.set_media(m)
        return None

    def remove_media(self, confirm: bool = True) -> bool:
        """Remove the current media, after a confirmation naming what goes with it."""
        s = self.session
        if s.project is None or s.media is None:
            self._error("No media to remove")
            return False
        m = s.media
        goes = {k: v for k, v in s.project.media_dependents(m).items() if v}
        what = ", ".join(f"{v} {k}" for k, v in goes.items()) or "nothing else"
        if confirm:
            answer = QtWidgets.QMessageBox.question(
                self, "Remove media", f"Remove {m.name!r} from the project, and with it "
                f"{what}? The video file itself stays on disk.")
            if answer != QtWidgets.QMessageBox.StandardButton.Yes:
                return False
        s.project.remove_media(m)
        s.open_project(s.project)
        self.statusBar().showMessage(f"Removed {m.name} and {what}", 8000)
        return True

    def _import(self, fn) -> None:
        try:
            media = fn()
        except Exception as exc:  # noqa: BLE001 - the message names the file
            return self._error(str(exc))
        self.session.open_project(self.session.project)
        self.session.set_media(media)

    def _error(self, message: str) -> None:
        box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Icon.Critical, "Workbench", message,
                                    QtWidgets.QMessageBox.StandardButton.Ok, self)
        box.open()
        self.last_error = box
        self.statusBar().showMessage(message, 10000)

    def closeEvent(self, event) -> None:
        for view in self.views.values():  # let background work (training, building) finish
            if hasattr(view, "shutdown"):
                view.shutdown()
        self.loader.stop()
        self.session.wait_for_background()
        if self.session.project is not None:
            self.session.project.close()
        super().closeEvent(event)

    def _lock_to(self, name: str, locked: bool) -> None:
        """While a viewer rates, only view ``name`` can be reached (its tab stays current)."""
        for i, view in enumerate(self.views):
            self.tabs.setTabEnabled(i, view == name or not locked)
        self.menuBar().setEnabled(not locked)

    # --- screenshots --------------------------------------------------------------------
    def screenshot(self, out_dir: Path) -> list[Path]:
        out_dir.mkdir(parents=True, exist_ok=True)
        s = self.session
        if s.media is not None and s.project is not None and not s.frame:
            # show an annotated frame: the first of this media's, else of the first media with any
            for m in [s.media] + [m for m in s.project.media() if m.id != s.media.id]:
                marks = s.project.annotated_frames(m.id)
                if len(marks):
                    if m.id != s.media.id:
                        s.set_media(m)
                    s.set_frame(int(marks[0]))
                    break
        written = []
        for i, name in enumerate(self.views):
            self.tabs.setCurrentIndex(i)
            for _ in range(20):  # let the background frame loader deliver
                QtWidgets.QApplication.processEvents()
                QtCore.QThread.msleep(10)
            view = self.views[name]
            if hasattr(view, "prepare_screenshot"):
                view.prepare_screenshot()
            if hasattr(view, "fit_view"):
                view.fit_view()
                QtWidgets.QApplication.processEvents()
            path = out_dir / f"{name.lower()}.png"
            self.grab().save(str(path))
            written.append(path)
        return written


def _excepthook(exc_type, exc, tb) -> None:
    """Never a traceback in the GUI: log it and say what failed in a dialog."""
    traceback.print_exception(exc_type, exc, tb)
    app = QtWidgets.QApplication.instance()
    if app is not None and not isinstance(exc, KeyboardInterrupt):
        QtWidgets.QMessageBox.critical(None, "Workbench", f"{exc_type.__name__}: {exc}")


def run_gui(project: str | None, screenshot_dir: str | None = None, frame: int | None = None,
            media: str | None = None, create: bool = True) -> int:
    import os

    if screenshot_dir and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) \
            and not os.environ.get("QT_QPA_PLATFORM"):
        os.environ["QT_QPA_PLATFORM"] = "offscreen"  # screenshots need no display
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    from workbench import file_dialogs

    file_dialogs.install()          # before any dialog: none may read project.sqlite's files
    app.setOrganizationName(ORG)
    app.setApplicationName(APP)
    pg.setConfigOptions(antialias=True, imageAxisOrder="row-major")
    folder = Path(project) if project else None
    if folder is not None and not folder.exists():
        if not create:
            print(f"workbench gui: error: {folder}: no such project folder (leave out "
                  "--no-create to make a new project there)", file=sys.stderr)
            return 2
        from core.store import Project, StoreError

        try:
            Project.create(folder).close()
        except StoreError as exc:
            print(f"workbench gui: error: {exc}", file=sys.stderr)
            return 2
        print(f"workbench gui: {folder} did not exist: created a new, empty project there")
    win = MainWindow()
    if folder is not None and not win.open_project(folder):
        print(f"workbench gui: error: cannot open {folder}", file=sys.stderr)
        return 2
    if media is not None:
        try:
            win.session.set_media(win.session.project.get_media(media))
        except Exception as exc:             # unknown name: say so, do not open half-way
            print(f"workbench gui: error: {exc}", file=sys.stderr)   # names project and media
            win.close()
            return 2
    if frame is not None:
        win.session.set_frame(frame)
    win.show()
    if screenshot_dir:
        QtWidgets.QApplication.processEvents()
        for p in win.screenshot(Path(screenshot_dir)):
            print(p)
        win.close()
        return 0
    sys.excepthook = _excepthook
    return app.exec()
