"""The new-face wiring of the Synthesis view (the paper's future work, :mod:`core.faces`).

:class:`FaceWiring` (made by :class:`~.view.SynthView` once its panels exist) connects the
view's :class:`~.faces.FacePicker` to the project store:

* lists the stored faces in the Face selector (:meth:`FaceWiring.list`), again when the
  project's faces change (``Session.dataChanged``, e.g. ``workbench face add`` elsewhere);
* opens the Add face... dialog (:meth:`FaceWiring.add_dialog`, kept as ``dialog``), which makes
  a face in the background; the selector lists it when it is stored;
* gives the chosen face to a synthesis (:meth:`FaceWiring.chosen`), and when the choice (or
  its options) changes with an utterance shown, renders that face for it in the view's job bar
  (job ``"face"``, :meth:`FaceWiring.job_done` when it is done).
"""
from __future__ import annotations

from pathlib import Path

from PySide6 import QtCore

from workbench.jobs import error_text
from workbench.views.synthesis.faces import face_frames

__all__ = ["FaceWiring"]


class FaceWiring(QtCore.QObject):
    """The wiring (module docstring); ``dialog`` the last Add face... dialog opened."""

    def __init__(self, view):
        super().__init__(view)
        self.view = view
        self.dialog = None
        picker = view.face_picker
        picker.addClicked.connect(lambda: self.add_dialog())
        picker.faceChanged.connect(lambda _name: self.changed())
        picker.optionsChanged.connect(self.changed)

    def store(self):
        """The session's project store when it is the view's project, else None."""
        v = self.view
        p = v.session.project
        if p is None or v.directory is None or not hasattr(p, "faces"):
            return None
        return p if Path(p.directory).resolve() == v.directory.resolve() else None

    def list(self) -> list[str]:
        """Offer the project's stored faces in the Face selector; their names."""
        store = self.store()
        try:
            names = [f.name for f in store.faces()] if store is not None else []
        except Exception as exc:                       # an old or damaged store: a message
            self.view._error(f"Cannot list the faces: {error_text(exc)}")
            names = []
        self.view.face_picker.set_faces(names, "No stored faces: Add face... makes one from a "
                                                "photo or a video")
        return names

    def add_dialog(self):
        """Open the Add face... dialog: a new face from an image or a video, made in the
        background. None (and a message) without a project and its model."""
        from workbench.views.synthesis.add_face import AddFaceDialog

        v = self.view
        store = self.store()
        if store is None or v.model is None:
            v._error("Adding a face needs a project with a codebook and its model")
            return None
        dlg = AddFaceDialog(store.directory, v.model, v)
        dlg.added.connect(self._added)
        dlg.open()
        self.dialog = dlg
        return dlg

    def _added(self, name: str) -> None:
        self.list()
        self.view.session.poll_changes()
        self.view._say(f"Added the face {name}: choose it in the Face selector")

    def chosen(self):
        """The chosen :class:`core.faces.TargetFace` (None: the talker only); raises with a
        message if it cannot be read."""
        name = self.view.face_picker.face()
        if not name:
            return None
        from core.faces import load_face

        store = self.store()
        if store is None:
            raise ValueError("faces live in a project store; open the project")
        return load_face(store, name)

    def changed(self) -> None:
        """Render the newly chosen face for the current utterance (a "face" job)."""
        v = self.view
        utt = v.utterance
        if utt is None:
            return
        if v.run_bar.busy():
            v._say("Busy: the face changes with the next synthesis")
            return
        try:
            face = self.chosen()
        except Exception as exc:
            v._error(f"Cannot use the face: {error_text(exc)}")
            return
        if face is None:
            utt.face_frames, utt.face_name = None, None
            v.results.set_face(utt)
            v.show_frame(v.frame)
            return
        model, opts = v.model, v.face_picker.options()

        def run(progress, cancel):
            return utt, face.name, face_frames(model, face, utt.result, opts, progress, cancel)

        v.run_bar.start("face", run)
        v._say(f"Rendering face {face.name}...")

    def job_done(self, result) -> None:
        """The view's job "face" succeeded: show its frames if the utterance is still shown."""
        v = self.view
        utt, name, frames = result
        if utt is v.utterance:
            utt.face_frames, utt.face_name = frames, name
            v.results.set_face(utt)
            v.show_frame(v.frame)
            v._say(f"Face {name}: {len(frames)} frames")
            v.faceRendered.emit(name)
