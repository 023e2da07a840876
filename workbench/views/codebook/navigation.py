"""Sentence and phone navigation of the Codebook view.

:class:`CodebookNavigationMixin` holds :class:`~workbench.views.codebook_view.CodebookView`'s
methods that show a sentence (its trajectory and tiers), select one of its phones (moving the
session to that sentence's media and the phone's centre frame, and showing a strip of at most
:data:`MAX_THUMBNAILS` of its frames), and follow the session's media and frame. The mixin
defines no state or signals of its own: it uses the view's (``codebook``, ``sentence``,
``phone_index``, ``session``, ``sentence_panel``, the ``sentenceSelected`` / ``phoneSelected``
signals).
"""
from __future__ import annotations

import math

import numpy as np

from core.speech import SILENCE
from workbench.jobs import error_text

__all__ = ["CodebookNavigationMixin", "MAX_THUMBNAILS"]

MAX_THUMBNAILS = 8


class CodebookNavigationMixin:
    """The sentence / phone methods of :class:`~workbench.views.codebook_view.CodebookView`."""

    def select_sentence(self, sid: str, force: bool = False) -> None:
        """Show sentence ``sid``'s trajectory and its word and phone tiers."""
        cb = self.codebook
        if cb is None or sid not in cb.trajectories or (sid == self.sentence and not force):
            return
        changed = sid != self.sentence
        self.sentence, m = sid, self.parameter
        tr = cb.trajectory(sid, normalised=True)
        t = np.linspace(tr.start, tr.end, max(10 * len(tr), 200))
        self.sentence_panel.set_trajectory(t, tr(t)[:, m], tr.times, tr.values[:, m],
                                           self.parameter_names()[m])
        al = cb.alignments[sid]
        if changed:
            self.phone_index = -1
            self.sentence_panel.set_tiers(
                [(w.start, w.end, w.word) for w in al.words],
                [(s.start, s.end, s.phone.lower()) for s in al.phones],
                [k for k, s in enumerate(al.phones) if s.phone == SILENCE])
            self.sentence_panel.set_selected_phone(-1)
            split = cb.splits[cb.sentences.index(sid)]
            self.sentence_panel.show_sentence(sid, f"({split}) " + self._sentence_text(sid))
            self._frame_changed(self.session.frame)
            self.sentenceSelected.emit(sid)

    def _sentence_text(self, sid: str) -> str:
        p = self.session.project
        try:
            text = p.get_media(sid).attributes.get("text") if p is not None else None
        except Exception:  # not in the store: fall back on the words
            text = None
        return text or " ".join(w.word for w in self.codebook.alignments[sid].words)

    def select_phone(self, sid: str, k: int, move_session: bool = True) -> None:
        """Select phone ``k`` of sentence ``sid``: its phoneme's panel, the session at that
        sentence's media and the phone's centre frame, and a strip of its frames."""
        cb = self.codebook
        self.select_sentence(sid)
        seg = cb.alignments[sid].phones[k]
        self.phone_index = k
        self.sentence_panel.set_selected_phone(k, seg.start, seg.end)
        self.select_phoneme(seg.phone)
        self.phoneSelected.emit(sid, k)
        if not move_session:
            return
        project = self.session.project
        if project is None:
            return self._say("Open the project to see this phone's frames")
        try:
            media = project.get_media(sid)
        except Exception as exc:
            self.sentence_panel.set_thumbnails(f"No frames: {error_text(exc)}", [])
            return self._say(f"Sentence {sid} is not a media of the project")
        fps = float(media.fps or cb.settings.get("fps", 25.0))
        last = max(media.n_frames - 1, 0)
        centre = int(np.clip(round(0.5 * (seg.start + seg.end) * fps), 0, last))
        if self.session.media is None or self.session.media.id != media.id:
            self.session.set_media(media)
        self.session.set_frame(centre)
        first, end = math.ceil(seg.start * fps - 1e-9), min(math.floor(seg.end * fps + 1e-9), last)
        frames = list(range(first, end + 1)) or [centre]
        if len(frames) > MAX_THUMBNAILS:
            frames = sorted(set(np.round(np.linspace(first, end, MAX_THUMBNAILS)).astype(int)))
        thumbs = []
        try:
            for i in frames:
                thumbs.append((i, project.read_frame(media, int(i))))
        except Exception as exc:
            self._say(f"Cannot read the frames of {sid}: {error_text(exc)}")
        self.sentence_panel.set_thumbnails(
            f"{self._ph(seg.phone)} in {sid}, {seg.start:.2f}-{seg.end:.2f} s: frames "
            f"{', '.join(str(i) for i, _ in thumbs)} (centre {centre})", thumbs)

    # ------------------------------------------------------------------ session
    def _media_changed(self, media) -> None:
        cb = self.codebook
        if cb is not None and media is not None and media.name in cb.trajectories:
            self.select_sentence(media.name)

    def _frame_changed(self, frame: int) -> None:
        m = self.session.media
        if self.codebook is None or m is None or m.name != self.sentence:
            self.sentence_panel.set_cursor(None)
            return
        fps = float(m.fps or self.codebook.settings.get("fps", 25.0))
        self.sentence_panel.set_cursor(frame / fps)
