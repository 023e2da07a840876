"""Export for the Synthesis view: the utterance as an H.264 + AAC mp4
(:func:`core.synthesis.render_video`), PNG frames (:func:`core.synthesis.write_png_frames`) or
its smoothed trajectory as CSV (:func:`core.synthesis.write_trajectory_csv`).

:class:`ExportBar` is the strip of export buttons with the view's status line;
:func:`ask_target` asks where to write; :func:`export_work` makes the ``fn(progress, cancel)``
that :class:`workbench.views.synthesis.view.SynthView` runs in its background job (through
:class:`workbench.views.synthesis.controls.RunBar`).
"""
from __future__ import annotations

from pathlib import Path

from PySide6 import QtCore, QtWidgets

__all__ = ["ExportBar", "ask_target", "export_work", "KINDS"]

#: export kinds: (kind, dialog title, file filter, a folder?).
KINDS = (("mp4", "Export mp4", "MPEG-4 video (*.mp4)", False),
         ("png", "Export PNG frames into a folder", "", True),
         ("csv", "Export trajectory CSV", "CSV (*.csv)", False))


class ExportBar(QtWidgets.QWidget):
    """Export mp4 / PNG frames / CSV, and the status line beside them.

    Signal: ``exportClicked(str kind)`` ("mp4", "png" or "csv").
    """

    exportClicked = QtCore.Signal(str)

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.mp4_button = QtWidgets.QPushButton("Export mp4...")
        self.mp4_button.setToolTip("H.264 + AAC video with the utterance's audio")
        self.png_button = QtWidgets.QPushButton("Export PNG frames...")
        self.csv_button = QtWidgets.QPushButton("Export CSV...")
        self.csv_button.setToolTip("frame, time, p1..pk, q1..ql (smoothed, raw values)")
        for kind, button in zip(("mp4", "png", "csv"), self.buttons()):
            button.clicked.connect(lambda _checked=False, k=kind: self.exportClicked.emit(k))
            lay.addWidget(button)
        self.status_label = QtWidgets.QLabel("")
        self.status_label.setSizePolicy(QtWidgets.QSizePolicy.Policy.Ignored,
                                        QtWidgets.QSizePolicy.Policy.Preferred)
        lay.addWidget(self.status_label, 1)

    def buttons(self) -> tuple[QtWidgets.QPushButton, ...]:
        return self.mp4_button, self.png_button, self.csv_button

    def set_ready(self, ready: bool) -> None:
        """Enable the export buttons (an utterance to export and no job running)."""
        for b in self.buttons():
            b.setEnabled(ready)

    def say(self, text: str) -> None:
        self.status_label.setText(text)
        self.status_label.setToolTip(text)


def ask_target(parent: QtWidgets.QWidget, kind: str, utterance) -> Path | None:
    """Ask for the file (the folder, for "png") to export ``utterance`` to; None: cancelled."""
    _, title, filt, folder = next(k for k in KINDS if k[0] == kind)
    stem = "utterance" if utterance is None else (utterance.sentence or "utterance")
    if folder:
        got = QtWidgets.QFileDialog.getExistingDirectory(parent, title)
    else:
        got, _ = QtWidgets.QFileDialog.getSaveFileName(parent, title, stem, filt)
    return Path(got) if got else None


def export_work(kind: str, path: Path, utterance, model, size):
    """``(path, fn)``: where ``kind`` is written (an mp4 gets its suffix) and the
    ``fn(progress, cancel)`` that writes it, returning ``(kind, path, report text)``."""
    if kind == "mp4":
        return _mp4(path, utterance, model, size)
    if kind == "png":
        return _png(path, utterance)
    if kind == "csv":
        return _csv(path, utterance)
    raise ValueError(f"no export {kind!r}")


def _mp4(path: Path, utt, model, size):
    """The utterance's frames as previewed (on black or in the talker's video) to an H.264 +
    AAC mp4 with its audio."""
    if path.suffix.lower() != ".mp4":
        path = path.with_suffix(".mp4")
    from core.media import write_video

    frames = _shown_frames(utt)

    def run(progress, cancel):
        info = write_video(path, iter(frames), utt.result.fps,
                           audio=str(utt.audio) if utt.audio else None, crf=18,
                           n_frames=len(frames), progress=progress, cancel=cancel)
        return ("mp4", path, f"Wrote {path}: {info.n_frames} frames, "
                             f"{'with' if info.has_audio else 'without'} audio")

    return path, run


def _shown_frames(utt):
    """The frames to export: a chosen new face's (the Face selector), else the talker's."""
    face = getattr(utt, "face_frames", None)
    return utt.frames if face is None else face


def _png(folder: Path, utt):
    """Every frame as ``folder/frame_00000.png`` ..."""
    from core.synthesis import write_png_frames

    frames = _shown_frames(utt)

    def run(progress, cancel):
        paths = write_png_frames(iter(frames), folder, n_frames=len(frames),
                                 progress=progress, cancel=cancel)
        return ("png", folder, f"Wrote {len(paths)} PNG frames to {folder}")

    return folder, run


def _csv(path: Path, utt):
    """The smoothed trajectory (frame, time, p1..pk, q1..ql) as CSV."""
    from core.synthesis import write_trajectory_csv

    res = utt.result

    def run(progress, cancel):
        progress(0.0, "writing")
        write_trajectory_csv(path, res)
        return ("csv", path, f"Wrote {path}: {len(res)} frames")

    return path, run
