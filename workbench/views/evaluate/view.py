"""The Evaluate view: the paper's subjective viewing tests (Section 5) run in the workbench.

Three tabs, each a panel that owns its widgets and emits signals, wired here:

* **Design** (:class:`~.design_panel.DesignPanel`) -- the project's stored tests (name, design,
  version, stimuli rendered, viewers, ratings) and the form of a new one: name, design (paired
  DSCQS or naturalness), held-out sentences of the codebook (all, or a number drawn with the
  seed), the design's conditions, audio (the recording or Festival's), face (on black or in the
  talker's video), replays, break every K trials, seed. **Create test** stores the definition
  (:func:`core.viewing.create_test`); **Render stimuli** renders its mp4s into the project in a
  background :class:`workbench.jobs.Job` with progress and Cancel
  (:func:`core.viewing.render_stimuli`; a cancelled run resumes).
* **Session** (:class:`~.session_panel.SessionPanel`) -- the viewer-facing part: viewer ID,
  Start (resumes, and says so), then only the stimuli with the rating slider(s); every rating
  committed at once (:class:`core.viewing.ViewingSession`). While a viewer's session runs the
  other tabs are hidden, so nothing names a condition; Stop session brings them back.
* **Results** (:class:`~.results_panel.ResultsPanel`) -- the tables (Table 2, or Tables 3-5
  and Dunn-Holm pairs) of :func:`core.viewing.build_report`, the rating distributions per
  condition, Import ratings CSV, Export ratings CSV, Export report (HTML); refreshed when
  ratings change.

Every failure (DesignError, StimulusError, StoreError, SourceError, SessionError,
RatingsError, unreadable files) is a message on the view's band, never a traceback.
"""
from __future__ import annotations

from pathlib import Path

from PySide6 import QtCore, QtWidgets

from workbench.jobs import Job, error_text
from workbench.views.evaluate.design_panel import DesignPanel
from workbench.views.evaluate.results_panel import ResultsPanel
from workbench.views.evaluate.session_panel import SessionPanel
from workbench.views.synthesis import loading

__all__ = ["EvaluateView", "NO_PROJECT_TEXT"]

NO_PROJECT_TEXT = "Open a project (with a codebook and held-out sentences) to run viewing tests."


class EvaluateView(QtWidgets.QWidget):
    """The "Evaluate" tab.

    Parameters
    ----------
    session : workbench.session.Session (reads ``project``; reports on ``status``).
    audio : play the stimuli's sound through QtMultimedia (False: the silent timer).
    speed : the silent timer's speed-up (tests); 1 plays in real time, with sound.

    Signals
    -------
    testCreated(str), renderFinished(str test, object result), renderFailed(str),
    renderCancelled(), reportShown(object TestReport), messageShown(str).
    """

    testCreated = QtCore.Signal(str)
    renderFinished = QtCore.Signal(str, object)
    renderFailed = QtCore.Signal(str)
    renderCancelled = QtCore.Signal()
    reportShown = QtCore.Signal(object)
    messageShown = QtCore.Signal(str)

    def __init__(self, session, parent=None, *, audio: bool = True, speed: float = 1.0):
        super().__init__(parent)
        self.session = session
        self.directory: Path | None = None
        self.codebook = None
        self.report = None
        self.job: Job | None = None
        self._render_name = ""
        self._results_dirty = False
        self.full_screen_window: QtWidgets.QWidget | None = None
        self._build_ui(audio, speed)
        app = QtWidgets.QApplication.instance()
        if app is not None:
            app.aboutToQuit.connect(self.shutdown)
        session.projectChanged.connect(self.load)
        session.dataChanged.connect(self._data_changed)
        self._pending: set = set()
        self.load()

    # ------------------------------------------------------------------ layout
    def _build_ui(self, audio: bool, speed: float) -> None:
        self.message = QtWidgets.QLabel(NO_PROJECT_TEXT, wordWrap=True)
        self.message.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
        self.message.setStyleSheet("padding: 6px; background: #fde8e4; color: #7a1a0a;")
        self.design_panel = DesignPanel()
        self.session_panel = SessionPanel(audio=audio, speed=speed)
        self.results_panel = ResultsPanel()
        self.form = self.design_panel.form
        self.tabs = QtWidgets.QTabWidget()
        self.tabs.addTab(self.design_panel, "Design")
        self.tabs.addTab(self.session_panel, "Session")
        self.tabs.addTab(self.results_panel, "Results")
        lay = QtWidgets.QVBoxLayout(self)
        lay.addWidget(self.message)
        lay.addWidget(self.tabs, 1)

        self.design_panel.createClicked.connect(lambda: self.create_test())
        self.design_panel.pickClicked.connect(self._pick)
        self.design_panel.renderClicked.connect(lambda name: self.render(name))
        self.design_panel.testSelected.connect(self._test_selected)
        sp = self.session_panel
        sp.message.connect(self._show_message)
        sp.stateChanged.connect(lambda state: self._viewer_mode(state != "start"))
        sp.stateChanged.connect(lambda state: self._apply_pending() if state == "start" else None)
        sp.ratingCommitted.connect(self._rating_committed)
        sp.fullScreenToggled.connect(self.set_full_screen)
        rp = self.results_panel
        rp.testChosen.connect(lambda name: self.show_results(name))
        rp.refreshClicked.connect(lambda: self.show_results())
        rp.importClicked.connect(lambda: self.import_ratings())
        rp.exportCsvClicked.connect(lambda: self.export_csv())
        rp.exportHtmlClicked.connect(lambda: self.export_html())
        self.tabs.currentChanged.connect(self._tab_changed)

    # ------------------------------------------------------------------ loading
    @property
    def project(self):
        return self.session.project

    def load(self) -> bool:
        """Read the open project's codebook (held-out sentences) and its tests."""
        if self.session_panel.state != "start":
            self.session_panel.to_start()
        self._viewer_mode(False)
        self.codebook, self.report = None, None
        p = self.project
        self.directory = Path(p.directory) if p is not None else None
        self.session_panel.set_project(p)
        self.form.set_sentences([])
        if p is None:
            self.results_panel.set_tests([])
            self.design_panel.test_list.set_rows([])
            self.setEnabled(True)
            self.tabs.setEnabled(False)
            self._show_message(NO_PROJECT_TEXT)
            return False
        self.tabs.setEnabled(True)
        self._load_codebook()
        self.refresh()
        return True

    def _load_codebook(self) -> None:
        """The codebook's held-out sentences into the form (a message without one)."""
        self._show_message("")
        self.codebook = None
        self.form.set_sentences([])
        try:
            self.codebook = loading.read_codebook(self.directory)
        except loading.NotReady as exc:
            self._show_message(f"{exc} (new tests need it; stored tests can still be run and "
                               "analysed)")
        if self.codebook is not None:
            man = loading.read_manifest(self.directory)
            held = [(s, loading.sentence_text(man, self.codebook, s)) for s, sp in
                    zip(self.codebook.sentences, self.codebook.splits) if sp == "test"]
            self.form.set_sentences(held)
            if not held:
                self._show_message("The codebook has no held-out sentences: import with a "
                                   "held-out split and build the codebook again")
        self.design_panel.form.create_button.setEnabled(self.codebook is not None)

    def _data_changed(self, kinds) -> None:
        """A new codebook (its held-out sentences) or tests, stimuli and ratings stored by
        another process are shown; never while a viewer rates (applied after the session)."""
        todo = set(kinds) & {"codebook", "viewing_tests"}
        if not todo or self.project is None:
            return
        self._pending |= todo
        if self.session_panel.state == "start":
            self._apply_pending()

    def _apply_pending(self) -> None:
        todo, self._pending = self._pending, set()
        if self.project is None:
            return
        if "codebook" in todo:
            self._load_codebook()
        if "viewing_tests" in todo:
            self.refresh(self.design_panel.test_list.selected() or None)

    def refresh(self, select: str | None = None) -> None:
        """Re-read the stored tests into the list, the session's and the results' choosers."""
        p = self.project
        if p is None:
            return
        rows, names = [], []
        try:
            for t in p.viewing_tests():
                stim = p.stimuli(t.name)
                rows.append((t.name, t.design, t.version, sum(bool(s.sha256) for s in stim),
                             len(stim), len(p.sessions(t.name)), len(p.ratings(t.name))))
                names.append(t.name)
        except Exception as exc:  # StoreError: an older store, a locked file
            return self._show_message(f"Cannot read the viewing tests: {error_text(exc)}")
        self.design_panel.test_list.set_rows(rows, select)
        self.design_panel.render_button.setEnabled(bool(rows) and not self.busy())
        self.session_panel.refresh_tests(select)
        self.results_panel.set_tests(names, select)
        self._test_selected(self.design_panel.test_list.selected())
        if self.tabs.currentWidget() is self.results_panel:
            self.show_results()
        else:
            self._results_dirty = True

    def _test_selected(self, name: str) -> None:
        if not name or self.project is None:
            self.design_panel.detail.setText("")
            return
        t = self.project.get_viewing_test(name)
        d = t.definition.get("design", {})
        self.design_panel.detail.setText(
            f"{name}: {t.design}, version {t.version}; sentences "
            f"{', '.join(d.get('sentences', []))}; conditions {', '.join(d.get('conditions', []))}; audio {d.get('audio')}, face "
            f"{d.get('face')}; {d.get('replays')} replay(s); break every {d.get('break_every')};"
            f" seed {d.get('seed')}")

    # ------------------------------------------------------------------ design
    def _pick(self, count: int, seed: int) -> None:
        from core.viewing import held_out_sentences

        if self.codebook is None:
            return
        try:
            self.form.check_sentences(held_out_sentences(self.codebook, count, seed))
        except Exception as exc:  # DesignError
            self._show_message(error_text(exc))

    def create_test(self) -> bool:
        """Store the form's test (:func:`core.viewing.create_test`); False with a message."""
        from core.viewing import create_test

        if self.directory is None:
            return False
        name = self.form.name()
        try:
            if not name:
                raise ValueError("give the test a name")
            design = self.form.design()
            create_test(self.directory, name, design,
                        replace=self.form.replace_check.isChecked())
        except Exception as exc:  # DesignError, StimulusError, StoreError, SourceError
            self._show_message(f"Cannot create the test: {error_text(exc)}")
            return False
        self._show_message("")
        self._say(f"Viewing test {name!r} stored ({design.design}, {len(design.sentences)} "
                  f"sentences x {len(design.conditions)} conditions); render its stimuli next")
        self.refresh(name)
        self.testCreated.emit(name)
        return True

    def busy(self) -> bool:
        return self.job is not None

    def render(self, name: str | None = None) -> Job | None:
        """Render test ``name``'s stimuli (default: the selected test) in the background."""
        from core.viewing import render_stimuli

        name = name or self.design_panel.test_list.selected()
        if self.busy() or not name or self.directory is None:
            return None
        directory = self.directory
        job = Job(lambda progress, cancel: render_stimuli(directory, name, progress=progress,
                                                          cancel=cancel), self)
        job.succeeded.connect(lambda res: self._rendered(name, res))
        job.failed.connect(self._render_failed)
        job.cancelled.connect(self._render_cancelled)
        job.finished.connect(self._job_finished)
        self.job, self._render_name = job, name
        self.design_panel.render_button.setEnabled(False)
        self._say(f"Rendering the stimuli of {name!r}...")
        self.design_panel.job_bar.run(job)
        return job

    def _rendered(self, name: str, res) -> None:
        self._show_message("")
        self._say(f"{name}: {res['rendered']} stimuli rendered, {res['kept']} already there")
        self.renderFinished.emit(name, res)

    def _render_failed(self, message: str) -> None:
        self._show_message(f"Rendering failed: {message}")
        self.renderFailed.emit(message)

    def _render_cancelled(self) -> None:
        self._show_message("Rendering stopped; the stimuli rendered so far are kept (Render "
                           "stimuli resumes)")
        self.renderCancelled.emit()

    def _job_finished(self) -> None:
        job, self.job = self.job, None
        if self.design_panel.job_bar.job is job:
            self.design_panel.job_bar.job = None
        if job is not None:
            job.wait()
            job.deleteLater()
        self.refresh(self._render_name)

    # ------------------------------------------------------------------ session
    def _viewer_mode(self, on: bool) -> None:
        """From Start until the start page again (Stop session, or Next viewer after "Thank
        you") only the Session tab shows: no condition names anywhere."""
        self.tabs.tabBar().setVisible(not on)
        if on and self.tabs.indexOf(self.session_panel) >= 0:
            self.tabs.setCurrentWidget(self.session_panel)

    def set_full_screen(self, on: bool) -> None:
        """Show the Session panel alone, full screen, in a window of its own (nothing else of
        the workbench in view); back into its tab when ``on`` is False."""
        sp = self.session_panel
        if on and self.full_screen_window is None:
            self.tabs.removeTab(self.tabs.indexOf(sp))
            win = QtWidgets.QWidget(None, QtCore.Qt.WindowType.Window)
            win.setWindowTitle("Viewing test")
            QtWidgets.QVBoxLayout(win).addWidget(sp)
            sp.show()               # the tab widget hid it when it left
            self.full_screen_window = win
            win.showFullScreen()
            win.activateWindow()
            QtCore.QTimer.singleShot(0, sp.viewer_edit.setFocus)
        elif not on and self.full_screen_window is not None:
            win, self.full_screen_window = self.full_screen_window, None
            self.tabs.insertTab(1, sp, "Session")
            self.tabs.setCurrentWidget(sp)
            win.close()
            win.deleteLater()
        sp.fullscreen_button.blockSignals(True)
        sp.fullscreen_button.setChecked(self.full_screen_window is not None)
        sp.fullscreen_button.blockSignals(False)

    def _rating_committed(self, test: str, _viewer: str, _stimulus: str) -> None:
        self._results_dirty = True

    def _tab_changed(self, _i: int) -> None:
        if self.tabs.currentWidget() is self.results_panel and self._results_dirty:
            self.refresh()

    # ------------------------------------------------------------------ results
    def show_results(self, name: str | None = None):
        """Build and show test ``name``'s report (default: the chosen one); the report."""
        from core.viewing import build_report

        name = name or self.results_panel.current()
        if not name or self.project is None:
            return None
        try:
            rep = build_report(self.project, name)
        except Exception as exc:  # StoreError, a test without conditions
            self._show_message(f"Cannot analyse {name!r}: {error_text(exc)}")
            return None
        self.report = rep
        self._results_dirty = False
        self.results_panel.show_report(rep)
        self.reportShown.emit(rep)
        return rep

    def _ask(self, save: bool, title: str, suggestion: str, filt: str) -> Path | None:
        start = str((self.directory or Path.home()) / suggestion)
        fn = QtWidgets.QFileDialog.getSaveFileName if save else \
            QtWidgets.QFileDialog.getOpenFileName
        path, _ = fn(self, title, start, filt)
        return Path(path) if path else None

    def import_ratings(self, path=None) -> int:
        """Import a ratings CSV (:func:`core.viewing.import_ratings`) into the chosen test."""
        from core.viewing import import_ratings

        name = self.results_panel.current()
        if not name or self.project is None:
            return 0
        path = Path(path) if path else self._ask(False, "Import ratings", "", "CSV (*.csv)")
        if path is None:
            return 0
        try:
            n = import_ratings(self.project, name, path)
        except Exception as exc:  # RatingsError names the file and line
            self._show_message(f"Nothing imported: {error_text(exc)}")
            return 0
        self._show_message("")
        self._say(f"Imported {n} ratings from {path.name} into {name!r}")
        self.refresh(name)
        self.show_results(name)
        return n

    def export_csv(self, path=None) -> Path | None:
        """The chosen test's raw ratings as CSV (the import's columns)."""
        from core.viewing import write_ratings_csv

        return self._export(path, "ratings", "ratings.csv", "CSV (*.csv)",
                            lambda p, rep: write_ratings_csv(p, rep.ratings))

    def export_html(self, path=None) -> Path | None:
        """The chosen test's one-page report (tables, plot, the paper's tables) as HTML."""
        from core.viewing import write_html

        name = self.directory.name if self.directory else ""
        return self._export(path, "report", "report.html", "HTML (*.html)",
                            lambda p, rep: write_html(p, rep, project_name=name))

    def _export(self, path, what: str, suffix: str, filt: str, write) -> Path | None:
        """Write the chosen test's fresh report with ``write(path, report)`` to ``path``
        (None: ask); the path, or None (cancelled, or a message saying why not)."""
        rep = self.show_results()
        if rep is None:
            return None
        path = Path(path) if path else self._ask(True, f"Export {what}", f"{rep.name}-{suffix}",
                                                 filt)
        if path is None:
            return None
        try:
            write(path, rep)
        except Exception as exc:  # OSError
            self._show_message(f"Cannot write {path}: {error_text(exc)}")
            return None
        self._say(f"Wrote the {what} of {rep.name!r} ({len(rep.ratings)} ratings) to {path}")
        return path

    # ------------------------------------------------------------------ messages
    def _show_message(self, text: str) -> None:
        self.message.setText(text)
        self.message.setVisible(bool(text))
        if text:
            self.messageShown.emit(text)

    def _say(self, text: str) -> None:
        self.session.status.emit(text)

    def prepare_screenshot(self) -> None:
        """For ``workbench gui --screenshot``: the Results of the first test with ratings."""
        p = self.project
        if p is None:
            return
        for t in p.viewing_tests():
            if p.ratings(t.name):
                self.tabs.setCurrentWidget(self.results_panel)
                self.results_panel.test_combo.setCurrentText(t.name)
                self.show_results(t.name)
                return

    def shutdown(self, timeout_ms: int = 15000) -> None:
        """Stop the player, leave full screen, cancel a running render and wait for it."""
        self.session_panel.shutdown()
        self.set_full_screen(False)
        if self.job is not None:
            self.job.cancel()
            self.job.wait(timeout_ms)
