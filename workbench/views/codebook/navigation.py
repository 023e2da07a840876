"""Sentence and phone navigation of the Codebook view, as plain functions: a sentence's tiers
and text, the frames of a phone (its centre frame, where the session goes, and at most
:data:`MAX_THUMBNAILS` frames for the strip) and reading them.

:class:`~workbench.views.codebook.view.CodebookView` holds the sentence and phone selected and
calls these; they keep no state and touch no widget.
"""
from __future__ import annotations

import math

import numpy as np

from core.speech import SILENCE
from workbench.jobs import error_text

__all__ = ["MAX_THUMBNAILS", "sentence_tiers", "sentence_text", "phone_frames",
           "read_thumbnails"]

MAX_THUMBNAILS = 8


def sentence_tiers(alignment) -> tuple[list, list, list[int]]:
    """``(words, phones, silences)`` of an alignment for the sentence panel's tiers: words and
    phones as ``(start, end, label)``, silences as indices into the phones."""
    return ([(w.start, w.end, w.word) for w in alignment.words],
            [(s.start, s.end, s.phone.lower()) for s in alignment.phones],
            [k for k, s in enumerate(alignment.phones) if s.phone == SILENCE])


def sentence_text(project, codebook, sid: str) -> str:
    """Sentence ``sid``'s text: the store media's ``text`` attribute, else its words."""
    try:
        text = project.get_media(sid).attributes.get("text") if project is not None else None
    except Exception:  # not in the store: fall back on the words
        text = None
    return text or " ".join(w.word for w in codebook.alignments[sid].words)


def phone_frames(seg, fps: float, n_frames: int) -> tuple[int, list[int]]:
    """``(centre, frames)`` of phone ``seg`` in a media of ``n_frames`` at ``fps``: the frame at
    the phone's centre and the frames within it (at most :data:`MAX_THUMBNAILS`, evenly spread;
    the centre alone for a phone shorter than a frame)."""
    last = max(n_frames - 1, 0)
    centre = int(np.clip(round(0.5 * (seg.start + seg.end) * fps), 0, last))
    first, end = math.ceil(seg.start * fps - 1e-9), min(math.floor(seg.end * fps + 1e-9), last)
    frames = list(range(first, end + 1)) or [centre]
    if len(frames) > MAX_THUMBNAILS:
        frames = sorted(set(np.round(np.linspace(first, end, MAX_THUMBNAILS)).astype(int)))
    return centre, frames


def read_thumbnails(project, media, frames) -> tuple[list, str]:
    """``([(frame, image)], error)``: the frames read, up to the first that cannot be (then
    ``error`` is its message, else "")."""
    thumbs = []
    try:
        for i in frames:
            thumbs.append((i, project.read_frame(media, int(i))))
    except Exception as exc:
        return thumbs, error_text(exc)
    return thumbs, ""
