"""The viewer-facing part of the Evaluate view (:class:`SessionPanel`): a viewer enters an ID
and rates the test's stimuli in their own order (:class:`core.viewing.ViewingSession`).

Pages: **start** (test, viewer ID, Start; Start resumes a session begun before and says so),
**trial** (only the stimulus: "Sequence 3 of 20" and ``A`` / ``B``, never a condition or a file
name; it plays, then the rating slider(s) take the rating, Replay while replays remain),
**break** (every ``break_every`` trials: "Take a break", Continue) and **end** ("Thank you").
A DSCQS trial plays A then B, then takes both ratings. Each rating is committed to the store
the moment it is given; a stimulus rated before (a resumed trial) shows as rated.
"""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from workbench.jobs import error_text
from workbench.views.evaluate.pages import NoticePage, StartPage, TrialPage
from workbench.views.evaluate.player import StimulusPlayer
from workbench.views.evaluate.slider import RatingSlider

__all__ = ["SessionPanel"]


class SessionPanel(QtWidgets.QWidget):
    """Runs one viewer's session of a stored test in the open project store.

    Parameters
    ----------
    audio : play the stimuli's sound (False: silent timer). speed : frame-rate factor of the
        silent timer (1: real time; tests use more).

    Signals
    -------
    sessionStarted(str viewer, bool resumed) ; sessionEnded(str viewer, bool complete) ;
    ratingCommitted(str test, str viewer, str stimulus) ; message(str) for the view's bar.
    stateChanged(str) : ``start``, ``playing``, ``rating``, ``break``, ``end``.
    fullScreenToggled(bool) : the viewer asked for (or left) full screen (F11, Esc leaves);
        the view moves the panel into a window of its own.
    """

    sessionStarted = QtCore.Signal(str, bool)
    sessionEnded = QtCore.Signal(str, bool)
    ratingCommitted = QtCore.Signal(str, str, str)
    message = QtCore.Signal(str)
    stateChanged = QtCore.Signal(str)
    fullScreenToggled = QtCore.Signal(bool)

    def __init__(self, parent=None, *, audio: bool = True, speed: float = 1.0):
        super().__init__(parent)
        self.project = None
        self.session = None       # core.viewing.ViewingSession
        self.trial = None         # core.viewing.Trial
        self.state = "start"
        self.replays_used = 0
        self.sliders: list[RatingSlider] = []
        self._queue: list[int] = []   # indices of the trial's stimuli still to play
        self._break_done = -1
        self.player = StimulusPlayer(audio=audio, speed=speed)
        self._build()
        self.player.finished.connect(self._played)

    # ------------------------------------------------------------------ layout
    def _build(self) -> None:
        self.pages = QtWidgets.QStackedWidget()
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.pages)
        self.start_page = StartPage()
        self.trial_page = TrialPage(self.player)
        self.break_page = NoticePage("Take a break", "Continue")
        self.end_page = NoticePage("Thank you", "Next viewer")
        for page in (self.start_page, self.trial_page, self.break_page, self.end_page):
            self.pages.addWidget(page)
        sp, tp = self.start_page, self.trial_page
        # the pages' widgets, under the panel's names
        self.test_combo, self.viewer_edit = sp.test_combo, sp.viewer_edit
        self.start_button, self.fullscreen_button = sp.start_button, sp.fullscreen_button
        self.header, self.resume_note = tp.header, tp.resume_note
        self.rating_box, self.rating_layout = tp.rating_box, tp.rating_layout
        self.replay_button, self.replays_label = tp.replay_button, tp.replays_label
        self.stop_button = tp.stop_button
        self.break_label, self.break_progress = self.break_page.title, self.break_page.note
        self.continue_button = self.break_page.button
        self.end_label, self.end_note = self.end_page.title, self.end_page.note
        self.done_button = self.end_page.button
        sp.startClicked.connect(self.start)
        sp.fullscreen_button.toggled.connect(self.fullScreenToggled)
        tp.replay_button.clicked.connect(self.replay)
        tp.stop_button.clicked.connect(self.stop)
        self.break_page.button.clicked.connect(self.continue_after_break)
        self.end_page.button.clicked.connect(self.to_start)

    # ------------------------------------------------------------------ tests to run
    def set_project(self, project) -> None:
        """The open project store (or None); back to the start page."""
        self.to_start()
        self.project = project
        self.refresh_tests()

    def refresh_tests(self, select: str | None = None) -> None:
        """List the project's tests whose stimuli are all rendered."""
        keep = select or self.test_combo.currentText()
        self.test_combo.clear()
        if self.project is None:
            return
        names = []
        for t in self.project.viewing_tests():
            stim = self.project.stimuli(t.name)
            if stim and all(s.sha256 for s in stim):
                names.append(t.name)
        self.test_combo.addItems(names)
        if keep in names:
            self.test_combo.setCurrentText(keep)
        self.start_button.setEnabled(bool(names))

    # ------------------------------------------------------------------ session
    def start(self, test: str | None = None, viewer: str | None = None) -> bool:
        """Start (or resume) ``viewer``'s session of ``test`` (default: the page's fields);
        False with the reason as a message when it cannot start."""
        from core.viewing import ViewingSession

        if self.state != "start" or self.project is None:
            return False
        test = test or self.test_combo.currentText()
        viewer = (viewer if viewer is not None else self.viewer_edit.text()).strip()
        if not test:
            self.message.emit("No rendered viewing test: define one and render its stimuli "
                              "in the Design tab")
            return False
        try:
            self.session = ViewingSession(self.project, test, viewer)
        except Exception as exc:  # SessionError, StoreError: a message
            self.message.emit(f"Cannot start: {error_text(exc)}")
            return False
        s = self.session
        self.message.emit("")
        self.sessionStarted.emit(viewer, s.resumed)
        if s.resumed and not s.done:
            self.resume_note.setText(f"Welcome back, {viewer}: you rated {s.n_rated()} of "
                                     f"{s.n_stimuli()} sequences; your session resumes here.")
        else:
            self.resume_note.setText("")
        self._break_done = -1
        self._next()
        return True

    def _next(self) -> None:
        s = self.session
        self.trial = s.current()
        if self.trial is None:
            return self._end()
        if s.break_due() and self._break_done != self.trial.index:
            self.break_progress.setText(f"{self.trial.index} of {self.trial.total} done")
            self._set_state("break", 2)
            self.continue_button.setFocus()
            return
        self._show_trial()

    def continue_after_break(self) -> None:
        if self.state == "break" and self.trial is not None:
            self._break_done = self.trial.index
            self._show_trial()

    def _show_trial(self) -> None:
        t, s = self.trial, self.session
        self.replays_used = 0
        for w in self.sliders:
            w.setParent(None)
            w.deleteLater()
        self.sliders = []
        for k, row in enumerate(t.stimuli):
            w = RatingSlider(t.labels[k] if len(t.stimuli) > 1 else "")
            if row.stimulus in s.rated:
                w.lock("Rated before")
            w.submitted.connect(lambda v, k=k: self._rated(k, v))
            self.rating_layout.addWidget(w, 1)
            self.sliders.append(w)
        self.rating_box.setEnabled(False)
        self._queue = list(range(len(t.stimuli)))
        self._set_state("playing", 1)
        self._play_next()

    def _play_next(self) -> None:
        t = self.trial
        k = self._queue.pop(0)
        tag = f"  -  {t.labels[k]}" if len(t.stimuli) > 1 else ""
        self.header.setText(f"Sequence {t.index + 1} of {t.total}{tag}")
        try:
            self.player.load(t.files[k])
        except Exception as exc:  # VideoError: a message, back to the start
            self.message.emit(f"Cannot play a stimulus: {error_text(exc)}")
            return self.stop()
        self.player.play()

    def _played(self) -> None:
        if self.state != "playing":
            return
        if self._queue:
            return self._play_next()
        t = self.trial
        self.header.setText(f"Sequence {t.index + 1} of {t.total}: your rating")
        self.rating_box.setEnabled(True)
        self._set_state("rating", 1)
        self._update_replay()
        self._focus_next_slider()

    def replay(self) -> None:
        """Play the trial again (A then B), if a replay remains."""
        if self.state != "rating" or self.replays_used >= self.session.design.replays:
            return
        self.replays_used += 1
        self.rating_box.setEnabled(False)
        self._queue = list(range(len(self.trial.stimuli)))
        self._set_state("playing", 1)
        self._update_replay()
        self._play_next()

    def _update_replay(self) -> None:
        left = self.session.design.replays - self.replays_used
        self.replay_button.setEnabled(self.state == "rating" and left > 0)
        self.replays_label.setText(f"{left} replay{'s' if left != 1 else ''} left")

    def _focus_next_slider(self) -> None:
        for w in self.sliders:
            if not w.locked:
                w.setFocus()
                return

    def _rated(self, k: int, value: float) -> None:
        """A slider's rating: commit it at once; on to the next trial when all are rated."""
        row = self.trial.stimuli[k]
        try:
            self.session.rate(row.stimulus, value, self.replays_used)
        except Exception as exc:  # StoreError / SessionError: say it, keep the page
            self.message.emit(f"Rating not stored: {error_text(exc)}")
            return
        self.ratingCommitted.emit(self.session.name, self.session.viewer, row.stimulus)
        self.resume_note.setText("")
        if all(w.locked for w in self.sliders):
            self._next()
        else:
            self._focus_next_slider()

    def _end(self) -> None:
        s = self.session
        self.player.stop()
        self.end_note.setText(f"You rated all {s.n_stimuli()} sequences." if s.n_rated()
                              else "")
        self._set_state("end", 3)
        self.sessionEnded.emit(s.viewer, True)

    def stop(self) -> None:
        """Leave the session (ratings given are stored; Start resumes it)."""
        if self.state in ("playing", "rating", "break"):
            viewer = self.session.viewer if self.session else ""
            self.to_start()
            self.sessionEnded.emit(viewer, False)

    def to_start(self) -> None:
        self.player.stop()
        self.player.blank()
        self.session = self.trial = None
        self.viewer_edit.clear()
        self._set_state("start", 0)
        self.viewer_edit.setFocus()

    def _set_state(self, state: str, page: int) -> None:
        self.state = state
        self.pages.setCurrentIndex(page)
        self.replay_button.setEnabled(False if state != "rating" else
                                      self.replay_button.isEnabled())
        self.stateChanged.emit(state)

    # ------------------------------------------------------------------ window
    def keyPressEvent(self, event) -> None:  # noqa: N802 - Qt's name
        """F11 toggles full screen, Escape leaves it (keys the panel's widgets pass on; a
        QShortcut would not follow the panel into its full-screen window)."""
        if event.key() == QtCore.Qt.Key.Key_F11:
            self.fullscreen_button.toggle()
        elif event.key() == QtCore.Qt.Key.Key_Escape and self.fullscreen_button.isChecked():
            self.fullscreen_button.setChecked(False)
        else:
            return super().keyPressEvent(event)
        event.accept()

    def texts(self) -> list[str]:
        """Every text the panel's widgets show (titles, labels, buttons, tooltips)."""
        out = []
        for w in [self] + self.findChildren(QtWidgets.QWidget):
            for attr in ("text", "toolTip", "windowTitle", "placeholderText", "currentText",
                         "accessibleName", "statusTip", "whatsThis"):
                fn = getattr(w, attr, None)
                if callable(fn):
                    try:
                        v = fn()
                    except TypeError:
                        continue
                    if isinstance(v, str) and v:
                        out.append(v)
        return out

    def shutdown(self) -> None:
        self.player.shutdown()
