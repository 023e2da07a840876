"""Loading for the Synthesis view (:class:`SynthLoadingMixin`): ``PROJECT/codebook.npz``,
the face model it was built on (``PROJECT/model.npz``, else the store's latest model, whichever
has the codebook's parameter counts), and the project manifest's sentence texts, videos and
frame size.

A mixin of :class:`workbench.views.synth_view.SynthView`: it uses the view's widgets and
state, and every failure is a message in the view.
"""
from __future__ import annotations

import json
from pathlib import Path

from core.synthesis.utterance import _sha256
from workbench.views.train_worker import error_text

__all__ = ["SynthLoadingMixin", "CODEBOOK_FILE", "MODEL_FILE", "NO_PROJECT_TEXT"]

CODEBOOK_FILE = "codebook.npz"
MODEL_FILE = "model.npz"
NO_PROJECT_TEXT = "Open a project (a sample folder with its codebook) to synthesise."


class SynthLoadingMixin:
    """The codebook / model / manifest methods of :class:`SynthView`."""

    def load(self, directory=None) -> bool:
        """Read ``directory``'s (default: the session project's) codebook and its model;
        False, with the reason in the view, if either is missing or unreadable."""
        from core.synthesis import Codebook

        if self.job is not None and self._job_kind == "synthesis":
            self.job.cancel()
        self._clear_utterance()
        if directory is None and self.session.project is not None:
            directory = self.session.project.directory
        self.directory = Path(directory) if directory is not None else None
        self.codebook, self.model, self._reweighted, self._manifest = None, None, None, {}
        self.content.setEnabled(False)
        if self.directory is None:
            return self._not_ready(NO_PROJECT_TEXT)
        path = self.directory / CODEBOOK_FILE
        if not path.exists():
            return self._not_ready(
                f"No synthesis codebook in {self.directory}: build it in the Codebook tab or "
                f"run  workbench codebook {self.directory}")
        try:
            self.codebook = Codebook.load(path)
        except Exception as exc:  # a corrupt file is a message
            return self._not_ready(f"Cannot read the codebook {path}: {error_text(exc)}")
        try:
            mf = self.directory / "project.json"
            self._manifest = json.loads(mf.read_text(encoding="utf-8")) if mf.exists() else {}
        except (OSError, ValueError):
            self._manifest = {}
        cb = self.codebook
        names = self.parameter_names()
        self.parameter = 0
        self.trajectory.set_parameters(names, 0)
        self.settings_panel.set_codebook_gamma(cb.gamma)
        self.input_panel.set_heldout([(s, self._sentence_text(s)) for s, sp in
                                      zip(cb.sentences, cb.splits) if sp == "test"])
        self.codebookChanged.emit(cb)
        return self._resolve_model()

    def _not_ready(self, text: str) -> bool:
        self._show_message(text)
        self._say(text.split(":")[0])
        self._update_buttons()
        return False

    def _resolve_model(self) -> bool:
        """The model the codebook's parameters belong to: PROJECT/model.npz, else the store's
        latest (session.model), whichever has the codebook's shape and appearance counts."""
        from core.model import load_model

        cb = self.codebook
        k, K = cb.n_shape, len(cb.scale)
        tried, notes = [], []
        path = self.directory / MODEL_FILE
        cands = []
        if path.exists():
            try:
                cands.append((f"{MODEL_FILE}", load_model(path)))
            except Exception as exc:
                tried.append(f"{path.name} is unreadable ({error_text(exc)})")
        if self.session.model is not None:
            cands.append(("the project's latest model", self.session.model))
        for name, m in cands:
            if m.shape.n_modes == k and m.shape.n_modes + m.appearance.n_modes == K:
                self.model, self.model_source = m, name
                break
            tried.append(f"{name} has {m.shape.n_modes} + {m.appearance.n_modes} modes")
        if self.model is None:
            why = "; ".join(tried) or "no model.npz and no model in the project"
            return self._not_ready(f"No face model matches the codebook ({k} shape + {K - k} "
                                   f"appearance parameters): {why}. Train one and rebuild the "
                                   "codebook.")
        want = cb.settings.get("model_sha256")
        if self.model_source == MODEL_FILE and want:
            try:
                if _sha256(path) != want:
                    notes.append(f"{MODEL_FILE} has changed since the codebook was built: "
                                 "rebuild the codebook for faithful faces")
            except OSError:
                pass
        self.content.setEnabled(True)
        self._show_message(" ".join(notes))
        self._say(f"Codebook: {len(cb.sentences)} sentences ({cb.splits.count('test')} held "
                  f"out), {len(cb.phonemes)} phonemes; model: {self.model_source}")
        self._update_buttons()
        return True

    def _model_changed(self, _model) -> None:
        if self.codebook is not None and (self.model is None
                                          or self.model_source != MODEL_FILE):
            self.model = None
            self._resolve_model()

    def parameter_names(self) -> list[str]:
        """'p1'..'pk' (shape) then 'q1'..'ql' (appearance)."""
        if self.codebook is None:
            return []
        k, K = self.codebook.n_shape, len(self.codebook.scale)
        return [f"p{i + 1}" for i in range(k)] + [f"q{i + 1}" for i in range(K - k)]

    def _sentence_entry(self, sid: str) -> dict:
        for src in self._manifest.get("sources", []):
            for s in src.get("sentences", []) or []:
                if s.get("id") == sid:
                    return s
        return {}

    def _sentence_text(self, sid: str) -> str:
        text = self._sentence_entry(sid).get("text")
        if not text:
            text = " ".join(w.word for w in self.codebook.alignments[sid].words)
        return text

    def sentence_video(self, sid: str) -> Path | None:
        """The held-out sentence's video: from project.json, else the store's media."""
        video = self._sentence_entry(sid).get("video")
        if video and (self.directory / video).is_file():
            return self.directory / video
        project = self.session.project
        if project is not None:
            try:
                p = Path(project.media_path(sid))
                return p if p.is_file() else None
            except Exception:
                return None
        return None

    def frame_size(self):
        """(H, W) of the frames: the project's frame size (as ``workbench``'s make_video)."""
        fs = self._manifest.get("frame_size")
        return (int(fs[0]), int(fs[1])) if fs else None
