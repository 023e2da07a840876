"""The Synthesis view's Add face... dialog: a person's photo or video and a name; the face is
made in the background by :func:`core.faces.face_from_file` (the same path as ``workbench
face add``: dlib's proposals, the mean in the talker's model) and stored with
:func:`core.faces.save_face`, with progress and Cancel."""
from __future__ import annotations

import re
from pathlib import Path

from PySide6 import QtCore, QtWidgets

from core.shape import PROPOSAL_LICENCE
from workbench.jobs import Job, JobBar

__all__ = ["AddFaceDialog", "MEDIA_FILTER"]

MEDIA_FILTER = ("Photos and videos (*.jpg *.jpeg *.png *.bmp *.tif *.tiff *.mp4 *.mov *.avi "
                "*.mkv *.webm *.mpg *.mpeg);;All files (*)")


class AddFaceDialog(QtWidgets.QDialog):
    """Signals: ``added(str name)`` once the face is stored; ``failed(str)``."""

    added = QtCore.Signal(str)
    failed = QtCore.Signal(str)

    def __init__(self, directory, model, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Add face")
        self.directory, self.model = Path(directory), model
        self.job: Job | None = None
        form = QtWidgets.QFormLayout()
        row = QtWidgets.QHBoxLayout()
        self.path_edit = QtWidgets.QLineEdit()
        self.path_edit.setPlaceholderText("a photo or a video of the person, face to camera")
        self.browse_button = QtWidgets.QPushButton("Choose...")
        row.addWidget(self.path_edit, 1)
        row.addWidget(self.browse_button)
        form.addRow("Photo or video", row)
        self.name_edit = QtWidgets.QLineEdit()
        self.name_edit.setPlaceholderText("e.g. anna")
        form.addRow("Name", self.name_edit)
        self.replace_check = QtWidgets.QCheckBox("replace a face of this name")
        form.addRow("", self.replace_check)
        note = QtWidgets.QLabel(f"The face's landmarks are dlib's proposals ({PROPOSAL_LICENCE}). "
                                "For a video, its frames' head pose is tracked too.")
        note.setWordWrap(True)
        note.setStyleSheet("color: #555;")
        self.message = QtWidgets.QLabel("")
        self.message.setWordWrap(True)
        self.job_bar = JobBar()
        self.buttons = QtWidgets.QDialogButtonBox()
        self.add_button = self.buttons.addButton("Add face",
                                                 QtWidgets.QDialogButtonBox.ButtonRole.AcceptRole)
        self.close_button = self.buttons.addButton(QtWidgets.QDialogButtonBox.StandardButton.Close)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addLayout(form)
        lay.addWidget(note)
        lay.addWidget(self.job_bar)
        lay.addWidget(self.message)
        lay.addWidget(self.buttons)
        self.resize(560, 240)
        self.browse_button.clicked.connect(self._browse)
        self.path_edit.textChanged.connect(self._path_changed)
        self.name_edit.textChanged.connect(lambda _t: self._update())
        self.add_button.clicked.connect(self.start)
        self.close_button.clicked.connect(self.reject)
        self._update()

    def _browse(self) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(self, "A photo or video of the person",
                                                        "", MEDIA_FILTER)
        if path:
            self.path_edit.setText(path)

    def _path_changed(self, text: str) -> None:
        if text and not self.name_edit.text():
            self.name_edit.setText(re.sub(r"[^\w-]+", "-", Path(text).stem).strip("-").lower())
        self._update()

    def _update(self) -> None:
        busy = self.job is not None
        ok = bool(self.path_edit.text().strip() and self.name_edit.text().strip())
        self.add_button.setEnabled(ok and not busy)
        for w in (self.path_edit, self.name_edit, self.browse_button, self.replace_check):
            w.setEnabled(not busy)

    def start(self) -> Job | None:
        """Make and store the face in the background; None (with a message) if it cannot."""
        path, name = Path(self.path_edit.text().strip()), self.name_edit.text().strip()
        if not path.is_file():
            self._say(f"No such file: {path}")
            return None
        directory, model, replace = self.directory, self.model, self.replace_check.isChecked()

        def work(progress, cancel):
            from core.faces import face_from_file, save_face
            from core.store import Project

            with Project.open(directory) as project:   # a connection of this thread
                if not replace and any(f.name == name for f in project.faces()):
                    raise ValueError(f"a face named {name!r} already exists (tick replace)")
                face = face_from_file(model, path, name=name, progress=progress, cancel=cancel)
                progress(0.99, "storing the face")
                save_face(project, face, replace=replace)
            progress(1.0, "stored")
            return name, face.settings.get("notes", [])

        self.job = Job(work, self)
        self.job.succeeded.connect(self._done)
        self.job.failed.connect(self._failed)
        self.job.cancelled.connect(lambda: self._say("Cancelled: no face was stored"))
        self.job.finished.connect(self._finished)
        self._say(f"Making the face {name} from {path.name}...")
        self.job_bar.run(self.job)
        self._update()
        return self.job

    def _done(self, result) -> None:
        name, notes = result
        self._say(f"Added the face {name}." + "".join(f" Note: {n}" for n in notes))
        self.added.emit(name)

    def _failed(self, message: str) -> None:
        self._say(f"Cannot add the face: {message}")
        self.failed.emit(message)

    def _finished(self) -> None:
        if self.job is not None:
            self.job.wait()
            self.job.deleteLater()
        self.job = None
        self._update()

    def _say(self, text: str) -> None:
        self.message.setText(text)

    def reject(self) -> None:
        if self.job is not None:              # Close while running: cancel, then close
            self.job.cancel()
            self.job.wait(15000)
        super().reject()
