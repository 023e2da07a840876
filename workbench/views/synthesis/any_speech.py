"""Issue 24's wiring in the Synthesis view ("any speech in"): the Audio tab's acoustic
predictor and the Live mode.

:class:`AnySpeech` (made by :class:`~.view.SynthView` once its panels exist):

* puts the view's synthesis panels and a :class:`~.live.LivePanel` into two tabs,
  "Synthesise" and "Live" (Live listens to the default input device and draws the talker's
  face speaking with it; leaving the tab stops it);
* gives the project's acoustic predictor (``PROJECT/acoustic.npz``,
  :func:`core.synthesis.acoustic.project_acoustic`) to the Audio tab (audio without a
  transcript, route "acoustic predictor") and to the Live panel, or the reason there is none;
* trains it in the view's background job bar (job ``"acoustic"``) when the Audio tab's
  "Train acoustic predictor" is clicked, as "Train predictor" does for the learned predictor.
"""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from workbench.views.synthesis.live import LivePanel

__all__ = ["AnySpeech"]


class AnySpeech(QtCore.QObject):
    """The wiring (module docstring). ``tabs`` (Synthesise / Live), ``live`` the panel."""

    def __init__(self, view):
        super().__init__(view)
        self.view = view
        self.predictor, self.why = None, "no project"
        lay = view.layout()
        at = lay.indexOf(view.content)
        lay.removeWidget(view.content)
        self.tabs = QtWidgets.QTabWidget()
        self.tabs.setDocumentMode(True)
        self.tabs.addTab(view.content, "Synthesise")
        self.live = LivePanel()
        self.live.setToolTip("The talker's face speaking live with the sound input")
        self.tabs.addTab(self.live, "Live")
        lay.insertWidget(at, self.tabs, 1)
        self.tabs.currentChanged.connect(self._tab_changed)
        view.input_panel.trainAcousticClicked.connect(lambda: self.train())
        # the Audio tab has a third row (the route without a transcript)
        view.input_panel.setMaximumHeight(max(view.input_panel.maximumHeight(), 124))
        # after load() has resolved the model too
        view.codebookChanged.connect(lambda _cb: QtCore.QTimer.singleShot(0, self.refresh))
        self.refresh()

    def refresh(self) -> None:
        """Read the project's acoustic predictor; tell the Audio tab and the Live panel."""
        from core.synthesis.acoustic import project_acoustic

        v = self.view
        if v.directory is None or v.codebook is None:
            self.predictor, self.why = None, "no project with a codebook"
        elif getattr(v.codebook, "speech", None) is None:
            self.predictor, self.why = None, ("the codebook predates the speech space: "
                                              "rebuild it")
        else:
            self.predictor, self.why = project_acoustic(v.directory, v.codebook)
            if self.why:
                self.why += " (or Train acoustic predictor in the Audio tab)"
        v.input_panel.set_acoustic(self.predictor, self.why)
        v.input_panel.train_acoustic_button.setEnabled(
            v.codebook is not None and getattr(v.codebook, "speech", None) is not None)
        self.live.set_sources(self.predictor, v.codebook, v.model,
                              self.why or "no acoustic predictor")

    def _tab_changed(self, i: int) -> None:
        if self.tabs.widget(i) is self.live:
            self.view.pause()
            self.refresh()
        elif self.live.source is not None:
            self.live.start_button.setChecked(False)        # stops listening

    def show_live(self) -> None:
        self.tabs.setCurrentWidget(self.live)

    # ------------------------------------------------------------------ training
    def train(self):
        """Train the acoustic predictor in the background (job "acoustic"); None if busy."""
        from core.synthesis.acoustic import train_project_acoustic

        v = self.view
        blocked = v.train_blocked()
        if blocked:
            v._say(blocked)
            return None
        directory = v.directory

        def run(progress, cancel):
            pred, path = train_project_acoustic(directory, progress=progress, cancel=cancel)
            return ("acoustic", path, f"Trained the acoustic predictor on "
                    f"{pred.info['sentences']} sentences in {pred.info['train_seconds']:.0f} s "
                    f"({path.name})")

        job = v.run_bar.start("acoustic", run)
        v._say("Training the acoustic predictor...")
        return job

    def job_done(self, result) -> None:
        """The view's job "acoustic" succeeded."""
        self.refresh()
        self.view._say(result[2])
        ip = self.view.input_panel
        ip.route_combo.setCurrentIndex(0)

    def stop(self) -> None:
        if self.live.source is not None:
            self.live.start_button.setChecked(False)
