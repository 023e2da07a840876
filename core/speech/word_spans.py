"""Phones within known word spans: forced alignment when a corpus gives the words' times but
not the phones' (the GRID corpus's ``.align`` files).

:func:`align_within_words` cuts the audio into *runs*: words that touch (the next starts where
one ends, within :data:`JOIN_S`), separated by pauses. Each run is force-aligned by pocketsphinx
(:func:`core.speech.forced_align.get_decoder`, the two passes of
:func:`core.speech.forced_align.align`) to the run's words, each with the pronunciation of
:func:`core.speech.lexicon.pronounce_word` (letters as their names when ``letters``). The phones
pocketsphinx gives a word are then mapped linearly from its word span onto the given word span,
so the result keeps the corpus's word boundaries exactly and takes only the phone boundaries
inside each word from the recogniser. Silence before, between and after the runs is ``SIL``.

A run pocketsphinx cannot align (too short for its phones, or no path) falls back to phones of
equal length inside each word; :class:`WordSpanResult` counts those runs, so a caller can say
how many recordings were aligned how.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from core.speech.alignment import Alignment, Segment, Word
from core.speech.forced_align import FRAME, AlignmentFailed, _decode, _to_pcm16, get_decoder
from core.speech.lexicon import pronounce_word
from core.speech.phones import SILENCE

__all__ = ["align_within_words", "WordSpanResult", "JOIN_S"]

#: Words closer than this (seconds) belong to one run.
JOIN_S = 0.02
_TOKEN = "tfw_{}"  # decoder entries of this module: one per distinct pronunciation


@dataclass(frozen=True)
class WordSpanResult:
    """An alignment and how it was made: ``runs`` aligned by pocketsphinx, ``fallback_runs``
    split evenly (their words listed in ``fallback_words``)."""

    alignment: Alignment
    runs: int
    fallback_runs: int
    fallback_words: tuple[str, ...]


def _runs(words: Sequence[Word]) -> list[list[int]]:
    """Indices of ``words`` in runs of touching words (gaps of at most :data:`JOIN_S`)."""
    runs: list[list[int]] = []
    for k, w in enumerate(words):
        if runs and w.start - words[runs[-1][-1]].end <= JOIN_S:
            runs[-1].append(k)
        else:
            runs.append([k])
    return runs


def _token(dec, phones: tuple[str, ...], known: dict) -> str:
    """A decoder word for this pronunciation (added to the dictionary once)."""
    key = " ".join(phones)
    if key not in known:
        name = _TOKEN.format(len(known))
        dec.add_word(name, key, True)
        known[key] = name
    return known[key]


_TOKENS: dict[int, dict[str, str]] = {}  # per decoder: pronunciation -> token


def _even(w: Word, phones: tuple[str, ...]) -> list[Segment]:
    edges = np.linspace(w.start, w.end, len(phones) + 1)
    return [Segment(float(a), float(b), p) for a, b, p in zip(edges, edges[1:], phones)]


def _aligned_run(x: np.ndarray, rate: int, run: list[Word], prons: list[tuple[str, ...]]
                 ) -> list[Segment]:
    """Phones of one run by pocketsphinx, each word's mapped onto its given span."""
    start, end = run[0].start, run[-1].end
    seg = x[int(round(start * rate)):int(round(end * rate))]
    if len(seg) / rate < 3 * FRAME * sum(len(p) for p in prons) or \
            float(np.max(np.abs(seg), initial=0.0)) < 1e-3:
        raise AlignmentFailed("run too short or silent")
    dec = get_decoder()
    known = _TOKENS.setdefault(id(dec), {})
    text = " ".join(_token(dec, p, known) for p in prons)
    try:
        raw = _decode(dec, _to_pcm16(seg, rate), text)
    except RuntimeError as exc:  # AlignmentFailed included
        raise AlignmentFailed(str(exc)) from exc
    spoken = [(name, plist) for name, plist in raw if name.split("(", 1)[0] in known.values()]
    if len(spoken) != len(run):
        raise AlignmentFailed(f"{len(spoken)} words aligned for {len(run)}")
    out: list[Segment] = []
    for w, p, (_, plist) in zip(run, prons, spoken):
        if len(plist) != len(p):
            out += _even(w, p)
            continue
        a, b = plist[0][1], plist[-1][1] + plist[-1][2]
        scale = (w.end - w.start) / max(b - a, 1)
        ends = [w.start + (f0 + nf - a) * scale for _, f0, nf in plist]
        ends[-1] = w.end
        t = w.start
        for phone, e in zip(p, ends):
            out.append(Segment(t, max(e, t), phone))
            t = max(e, t)
    return out


def align_within_words(audio: np.ndarray, rate: int, words: Sequence[Word], end: float, *,
                       letters: bool = False) -> WordSpanResult:
    """Phones for ``words`` whose times are known, from the audio.

    Parameters
    ----------
    audio : (n,) float, mono samples in [-1, 1].
    rate : samples per second.
    words : the spoken words with their spans, seconds, in order, not overlapping.
    end : where the alignment ends, seconds (e.g. the end of the corpus's last interval).
    letters : read single-letter words as letter names (GRID's ``bin blue at f two now``).

    Returns
    -------
    WordSpanResult
        ``alignment``: phones tiling ``[0, end]`` (``SIL`` outside the words), the words as
        given; and how many runs were aligned and how many fell back to even phones.

    Raises
    ------
    core.speech.UnknownWordError
        A word with no pronunciation (checked before anything is aligned).
    """
    x = np.asarray(audio, dtype=np.float64)
    words = [Word(w.start, min(w.end, end), w.word) for w in words if w.start < end]
    prons = [pronounce_word(w.word, letters=letters) for w in words]
    phones: list[Segment] = []
    n_runs = n_fallback = 0
    fallback_words: list[str] = []
    for idx in _runs(words):
        run, p = [words[k] for k in idx], [prons[k] for k in idx]
        n_runs += 1
        try:
            segs = _aligned_run(x, rate, run, p)
        except AlignmentFailed:
            n_fallback += 1
            fallback_words += [w.word for w in run]
            segs = [s for w, q in zip(run, p) for s in _even(w, q)]
        phones += segs
    alignment = Alignment(tuple(_tile(phones, end)), tuple(words)).validate()
    return WordSpanResult(alignment, n_runs, n_fallback, tuple(fallback_words))


def _tile(phones: list[Segment], end: float) -> list[Segment]:
    """Phones tiling ``[0, end]``: a gap of up to :data:`JOIN_S` (words that touch, to the
    corpus's rounding) joins the phone before it, a longer one is ``SIL``."""
    out: list[Segment] = []
    for s in phones:
        t = out[-1].end if out else 0.0
        if s.start > t + JOIN_S or (not out and s.start > 0):
            out.append(Segment(t, s.start, SILENCE))
            t = s.start
        elif s.start > t:
            out[-1] = Segment(out[-1].start, s.start, out[-1].phone, out[-1].label)
            t = s.start
        out.append(Segment(t, max(s.end, t), s.phone, s.label))
    t = out[-1].end if out else 0.0
    if end > t:
        out.append(Segment(t, end, SILENCE))
    return out
