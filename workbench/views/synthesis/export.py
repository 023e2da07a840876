"""Export for the Synthesis view (:class:`SynthExportMixin`): the utterance as an H.264 + AAC
mp4 (:func:`core.render.render_video`), PNG frames (:func:`core.render.write_png_frames`) or
its smoothed trajectory as CSV (:func:`core.render.write_trajectory_csv`), each in a
background :class:`workbench.jobs.Job`.

A mixin of :class:`workbench.views.synth_view.SynthView`: the jobs run through the view's
``_start_job`` and report through its ``exportFinished`` / ``exportFailed`` signals.
"""
from __future__ import annotations

from pathlib import Path

from PySide6 import QtWidgets

from workbench.jobs import Job

__all__ = ["SynthExportMixin"]


class SynthExportMixin:
    """The export methods of :class:`SynthView`."""

    def _export_target(self, path, title: str, filt: str, folder: bool = False):
        if path is not None:
            return Path(path)
        stem = "utterance" if self.utterance is None else (self.utterance.sentence or "utterance")
        if folder:
            got = QtWidgets.QFileDialog.getExistingDirectory(self, title)
        else:
            got, _ = QtWidgets.QFileDialog.getSaveFileName(self, title, stem, filt)
        return Path(got) if got else None

    def _export(self, kind: str, path, fn) -> Job | None:
        if self.utterance is None:
            self._say("Synthesise something first")
            return None
        if self.job is not None:
            self._say("Busy: wait for the running job or cancel it")
            return None
        self._say(f"Exporting {kind} to {path}...")
        return self._start_job(kind, fn)

    def export_mp4(self, path=None) -> Job | None:
        """Render the utterance to an H.264 + AAC mp4 with its audio (background Job)."""
        path = self._export_target(path, "Export mp4", "MPEG-4 video (*.mp4)")
        if path is None or self.utterance is None:
            return None
        if path.suffix.lower() != ".mp4":
            path = path.with_suffix(".mp4")
        from core.synthesis import render_video

        utt, model, size = self.utterance, self.model, self.frame_size()

        def run(progress, cancel):
            info = render_video(model, utt.result, path, audio=str(utt.audio) if utt.audio
                                else None, size=size or utt.frames.shape[1:3],
                                progress=progress, cancel=cancel)
            return ("mp4", path, f"Wrote {path}: {info.n_frames} frames, "
                                 f"{'with' if info.has_audio else 'without'} audio")

        return self._export("mp4", path, run)

    def export_png(self, folder=None) -> Job | None:
        """Write every frame as ``folder/frame_00000.png`` ... (background Job)."""
        folder = self._export_target(folder, "Export PNG frames into a folder", "", True)
        if folder is None or self.utterance is None:
            return None
        from core.synthesis import write_png_frames

        frames = self.utterance.frames

        def run(progress, cancel):
            paths = write_png_frames(iter(frames), folder, n_frames=len(frames),
                                     progress=progress, cancel=cancel)
            return ("png", folder, f"Wrote {len(paths)} PNG frames to {folder}")

        return self._export("png", folder, run)

    def export_csv(self, path=None) -> Job | None:
        """Write the smoothed trajectory (frame, time, p1..pk, q1..ql) as CSV (background)."""
        path = self._export_target(path, "Export trajectory CSV", "CSV (*.csv)")
        if path is None or self.utterance is None:
            return None
        from core.synthesis import write_trajectory_csv

        res = self.utterance.result

        def run(progress, cancel):
            progress(0.0, "writing")
            write_trajectory_csv(path, res)
            return ("csv", path, f"Wrote {path}: {len(res)} frames")

        return self._export("csv", path, run)
