"""Forced alignment of speech audio to a known transcript with pocketsphinx 5.

:func:`align` runs the two pocketsphinx passes (word-level alignment with
``Decoder.set_align_text``, then phone-level with ``Decoder.set_alignment``) on 16 kHz mono
audio (other rates are resampled with :func:`scipy.signal.resample_poly`) and returns an
:class:`core.speech.Alignment` whose phones tile ``[0, audio duration]``: silences the
decoder inserts (``<s>``, ``<sil>``, ``</s>``, noise fillers) become ``SIL`` segments, adjacent
silences are merged, and the final segment is stretched or clipped to the audio's end.
Times are on pocketsphinx's 10 ms frame grid.

Pronunciations come from the CMUdict shipped with the pocketsphinx wheel; the decoder is free
to choose among a word's alternative pronunciations (``the(2)`` ...), and optional silences
may be inserted between words.  Every transcript word is looked up *before* decoding; a
missing one raises :class:`core.speech.UnknownWordError` naming it.

The decoder runs with ``bestpath=False``: with pocketsphinx's default lattice best-path pass
the phone pass failed ("impossible duration", "Alignment failed in frame N") on 11 of the 50
training sentences synthesised by Festival; without it, none failed.  Forced alignment finds
*some* path for any transcript that fits the audio's length, so a wrong transcript is not
detected; silent audio (peak < 1e-3), audio shorter than 30 ms per phone, and audio the
decoder cannot fit (noise, a pure tone) raise :class:`AlignmentFailed`.

Measured here (Festival kal voice, 10 held-out sentences, 3-4 s each): mean absolute phone-end
error 14 ms against Festival's own segments, largest 81 ms; ~70 ms per alignment once the
decoder exists.

Thread safety
-------------
A pocketsphinx ``Decoder`` costs ~0.1 s to build (plus ~0.4 s to load CMUdict for the
unknown-word check, once per process) and is **not** thread-safe.  This module builds one lazily per thread (``threading.local``) and
reuses it for every later call in that thread; separate processes each build their own.
Never share a decoder obtained from :func:`get_decoder` between threads.

:func:`compare_boundaries` / :func:`boundary_errors` measure an alignment against a reference
(e.g. Festival's own segments): phone end times of the speech phones matched by an
edit-distance alignment of the two phone sequences (silences removed).
"""
from __future__ import annotations

import math
import os
import threading
import wave
from dataclasses import dataclass
from fractions import Fraction
from typing import Union

import numpy as np

from core.speech.alignment import Alignment, Segment, Word
from core.speech.phones import SILENCE, UnknownPhoneError, normalise
from core.speech.sentences import UnknownWordError, cmudict_path, load_cmudict, words_of

__all__ = [
    "align", "AlignmentFailed", "get_decoder", "SAMPLE_RATE", "FRAME",
    "BoundaryReport", "compare_boundaries", "boundary_errors",
]

SAMPLE_RATE = 16000  #: the en-us acoustic model's sample rate (Hz)
FRAME = 0.01  #: pocketsphinx frame shift (s)
_MIN_PEAK = 1e-3  # peak amplitude (full scale 1.0) below which audio counts as silent
_local = threading.local()

AudioInput = Union[str, os.PathLike, np.ndarray]


class AlignmentFailed(RuntimeError):
    """The audio could not be aligned to the transcript (silent, too short, no path found)."""


def get_decoder():
    """This thread's lazily built pocketsphinx ``Decoder`` (en-us model, wheel's CMUdict).

    Not thread-safe: use it only from the thread that called this function.
    """
    dec = getattr(_local, "decoder", None)
    if dec is None:
        from pocketsphinx import Decoder

        dec = Decoder(lm=None, dict=str(cmudict_path()), bestpath=False, loglevel="FATAL")
        _local.decoder = dec
    return dec


def _load_audio(audio: AudioInput, rate: int | None) -> tuple[np.ndarray, int]:
    """Mono float samples in [-1, 1] and their rate from a wav path, another audio or video
    file (its sound, through PyAV), or an array."""
    if isinstance(audio, (str, os.PathLike)):
        from core.speech.festival import read_wav

        if rate is not None:
            raise ValueError("rate= is only for sample arrays; a wav file carries its own rate")
        if os.fspath(audio).lower().endswith(".wav"):
            try:
                return read_wav(audio)
            except (EOFError, ValueError, wave.Error) as exc:
                raise AlignmentFailed(f"cannot read audio {os.fspath(audio)}: {exc}") from exc
        from core.media.video import VideoError, read_audio

        try:
            x, rate = read_audio(audio)
        except VideoError as exc:
            raise AlignmentFailed(f"cannot read audio {os.fspath(audio)}: {exc}") from exc
        return np.asarray(x, np.float64), int(rate)
    if rate is None:
        raise ValueError("rate= (Hz) is required when passing samples")
    x = np.asarray(audio)
    if x.ndim not in (1, 2):
        raise ValueError(f"samples must have shape (n,) or (n, channels), got {x.shape}")
    if np.issubdtype(x.dtype, np.integer):  # PCM: signed, or unsigned with a mid offset
        info = np.iinfo(x.dtype)
        half = (float(info.max) + 1.0 - float(info.min)) / 2.0
        x = (x.astype(np.float64) - (info.min + half)) / half
    x = np.asarray(x, dtype=np.float64)
    return (x.mean(axis=1) if x.ndim == 2 else x), int(rate)


def _to_pcm16(x: np.ndarray, rate: int) -> bytes:
    if rate != SAMPLE_RATE:
        from scipy.signal import resample_poly

        f = Fraction(SAMPLE_RATE, rate)
        x = resample_poly(x, f.numerator, f.denominator)
    return (np.clip(x, -1.0, 1.0 - 1 / 32768) * 32768).astype("<i2").tobytes()


def _decode(dec, pcm: bytes, text: str):
    """Both pocketsphinx passes; returns the list of (word, [(phone, start_f, n_f)])."""
    dec.set_align_text(text)
    dec.start_utt()
    dec.process_raw(pcm, full_utt=True)
    dec.end_utt()
    if dec.hyp() is None:
        raise AlignmentFailed("no word-level alignment found (audio does not fit the transcript)")
    dec.set_alignment()
    dec.start_utt()
    dec.process_raw(pcm, full_utt=True)
    dec.end_utt()
    result = dec.get_alignment()
    if result is None:
        raise AlignmentFailed("no phone-level alignment found")
    return [(w.name, [(p.name, p.start, p.duration) for p in w]) for w in result]


def align(audio: AudioInput, transcript: str, *, rate: int | None = None,
          trim: bool = True) -> Alignment:
    """Force-align ``audio`` to ``transcript``.

    Parameters
    ----------
    audio : path or ndarray
        A PCM wav file, or samples of shape ``(n,)`` / ``(n, channels)`` (float in [-1, 1] or
        integer PCM) with ``rate``.
    transcript : str
        The words spoken; split with :func:`core.speech.words_of` (punctuation dropped,
        lower case).
    rate : int, optional
        Sample rate of an array input (required then).
    trim : bool
        Align only the speech (:func:`speech_span`: the silence at the ends found from the
        signal's energy), the silence around it ``SIL``; False: the whole signal.

    Returns
    -------
    Alignment
        Validated; phones on :data:`core.speech.phones.PHONES` tiling ``[0, duration of audio]``,
        words (lower case, without fillers) with their times.

    Raises
    ------
    core.speech.UnknownWordError
        A transcript word that is not in the dictionary (checked before decoding).
    AlignmentFailed
        Silent audio, audio too short for the transcript, or no alignment found.
    ValueError
        An empty transcript or a bad ``rate`` / array shape.
    """
    words = words_of(transcript)
    if not words:
        raise ValueError(f"transcript {transcript!r} has no words")
    table = load_cmudict()
    for w in words:
        if w not in table:
            raise UnknownWordError(w, transcript)
    x, sr = _load_audio(audio, rate)
    if sr <= 0:
        raise ValueError(f"invalid sample rate {sr}")
    duration = len(x) / sr
    if len(x) == 0 or not np.all(np.isfinite(x)) or float(np.max(np.abs(x))) < _MIN_PEAK:
        raise AlignmentFailed(f"audio ({duration:.3f} s) is silent or empty; nothing to align")
    n_phones = sum(len(table[w]) for w in words)
    need = 3 * n_phones * FRAME  # 3 emitting HMM states per phone, >= 1 frame each
    if duration < need:
        raise AlignmentFailed(f"audio of {duration:.3f} s is too short for {n_phones} phones "
                              f"(needs at least {need:.2f} s)")
    lo, hi = speech_span(x, sr) if trim else (0, len(x))
    if (hi - lo) / sr < need + 2 * SPAN_PAD:        # too little left: align it all
        lo, hi = 0, len(x)
    try:
        raw = _decode(get_decoder(), _to_pcm16(x[lo:hi], sr), " ".join(words))
    except RuntimeError as exc:
        if isinstance(exc, AlignmentFailed):
            raise
        raise AlignmentFailed(f"pocketsphinx could not align: {exc}") from exc
    al = _to_alignment(raw, (hi - lo) / sr)
    return _shifted(al, lo / sr, duration) if (lo, hi) != (0, len(x)) else al


#: :func:`speech_span`: 10 ms frames; speech is louder than the quiet frames' level (their
#: 10th percentile) by ``SPAN_DB`` or by a quarter of the loud frames' rise above it, for
#: ``SPAN_RUN`` frames running; the span is padded by ``SPAN_PAD`` s of the silence around.
SPAN_DB, SPAN_RUN, SPAN_PAD = 12.0, 3, 0.04


def speech_span(x: np.ndarray, rate: int) -> tuple[int, int]:
    """``(start, stop)`` samples of the speech in ``x``: from the first to the last run of
    :data:`SPAN_RUN` loud 10 ms frames (energy, module constants), padded by
    :data:`SPAN_PAD` s; the whole signal if nothing stands out. Forced alignment of the span
    alone finds the leading and trailing silence that pocketsphinx, asked to cover the whole
    signal with the words, gives to the first and last words (GRID's lwwz8n: "lay" from 0.00
    s where speech starts at 0.28 s)."""
    hop = max(int(rate * 0.01), 1)
    n = len(x) // hop
    if n < 4 * SPAN_RUN:
        return 0, len(x)
    e = np.sqrt(np.mean(np.asarray(x[:n * hop], float).reshape(n, hop) ** 2, axis=1)) + 1e-9
    db = 20 * np.log10(e)
    floor, loud = np.percentile(db, 10), np.percentile(db, 95)
    over = db > floor + max(SPAN_DB, 0.25 * (loud - floor))
    runs = np.convolve(over.astype(int), np.ones(SPAN_RUN, int), "valid") == SPAN_RUN
    k = np.flatnonzero(runs)
    if len(k) == 0:
        return 0, len(x)
    pad = int(SPAN_PAD * rate)
    return max(0, int(k[0]) * hop - pad), min(len(x), (int(k[-1]) + SPAN_RUN) * hop + pad)


def _shifted(al: Alignment, offset: float, duration: float) -> Alignment:
    """An alignment of a span starting at ``offset`` s moved there, silence before and after
    so that it tiles ``[0, duration]``."""
    from core.speech.alignment import Segment, Word

    phones = [Segment(p.start + offset, p.end + offset, p.phone, p.label) for p in al.phones]
    if offset > 0:
        if phones[0].phone == SILENCE:
            phones[0] = Segment(0.0, phones[0].end, SILENCE, phones[0].label)
        else:
            phones.insert(0, Segment(0.0, offset, SILENCE, "<sil>"))
    end = phones[-1].end
    if duration - end > 1e-9:
        if phones[-1].phone == SILENCE:
            phones[-1] = Segment(phones[-1].start, duration, SILENCE, phones[-1].label)
        else:
            phones.append(Segment(end, duration, SILENCE, "<sil>"))
    words = tuple(Word(w.start + offset, w.end + offset, w.word) for w in al.words)
    return Alignment(tuple(phones), words).validate()


def _to_alignment(raw, duration: float) -> Alignment:
    phones: list[Segment] = []
    out_words: list[Word] = []

    def add(start: float, end: float, phone: str, label: str) -> None:
        prev = phones[-1].end if phones else 0.0
        if start > prev + 1e-9:  # a gap (or leading time) not covered: silence
            add(prev, start, SILENCE, "<sil>")
            prev = start
        if phone == SILENCE and phones and phones[-1].phone == SILENCE:
            phones[-1] = Segment(phones[-1].start, end, SILENCE, phones[-1].label)
        elif end > prev:
            phones.append(Segment(prev, end, phone, label))

    for name, plist in raw:
        filler = name.startswith("<") or name.startswith("[") or name.startswith("+")
        for pname, f0, nf in plist:
            try:
                phone = SILENCE if filler else normalise(pname)
            except UnknownPhoneError:
                phone = SILENCE  # noise models (+NSN+ ...) inside filler-like words
            add(f0 * FRAME, (f0 + nf) * FRAME, phone, pname)
        if not filler and plist:
            base = name.split("(", 1)[0]
            out_words.append(Word(plist[0][1] * FRAME, (plist[-1][1] + plist[-1][2]) * FRAME,
                                  base))
    if not any(p.phone != SILENCE for p in phones):
        raise AlignmentFailed("the alignment contains no speech phones")
    # make the phones end exactly at the end of the audio
    while phones and phones[-1].start >= duration:
        phones.pop()
    last = phones[-1]
    if last.phone == SILENCE or duration - last.end < FRAME / 2:
        phones[-1] = Segment(last.start, duration, last.phone, last.label)
    else:
        phones.append(Segment(last.end, duration, SILENCE, "<sil>"))
    out_words = [Word(w.start, min(w.end, duration), w.word) for w in out_words
                 if w.start < duration]
    return Alignment(tuple(phones), tuple(out_words)).validate()


# ----------------------------------------------------------------------------- evaluation
@dataclass(frozen=True)
class BoundaryReport:
    """Phone-end comparison of a hypothesis alignment against a reference.

    Attributes
    ----------
    errors : ndarray, shape (n_matched,)
        ``hypothesis end - reference end`` (s) for each matched speech phone.
    phones : tuple of str
        The matched phones (the reference's), in order.
    n_reference, n_hypothesis : int
        Speech phones (SIL removed) in each alignment.
    n_substituted, n_inserted, n_deleted : int
        Edit operations of the sequence alignment (hypothesis relative to reference).
    """

    errors: np.ndarray
    phones: tuple[str, ...]
    n_reference: int
    n_hypothesis: int
    n_substituted: int
    n_inserted: int
    n_deleted: int

    @property
    def n_matched(self) -> int:
        return int(self.errors.size)

    @property
    def mean_abs(self) -> float:
        """Mean absolute boundary error (s); NaN when nothing matched."""
        return float(np.mean(np.abs(self.errors))) if self.errors.size else math.nan

    @property
    def max_abs(self) -> float:
        """Largest absolute boundary error (s); NaN when nothing matched."""
        return float(np.max(np.abs(self.errors))) if self.errors.size else math.nan


def _edit_pairs(a: list[str], b: list[str], keep_subs: bool = False
                ) -> tuple[list[tuple[int, int]], int, int, int]:
    """Levenshtein alignment of ``a`` and ``b``: (matched pairs, substitutions, ins, dels).

    Matched pairs are the equal ones, plus the substituted ones when ``keep_subs``.
    """
    n, m = len(a), len(b)
    d = np.zeros((n + 1, m + 1), dtype=np.int64)
    d[:, 0] = np.arange(n + 1)
    d[0, :] = np.arange(m + 1)
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            d[i, j] = min(d[i - 1, j - 1] + (a[i - 1] != b[j - 1]), d[i - 1, j] + 1,
                          d[i, j - 1] + 1)
    pairs, subs, ins, dels = [], 0, 0, 0
    i, j = n, m
    while i > 0 or j > 0:
        if i > 0 and j > 0 and d[i, j] == d[i - 1, j - 1] + (a[i - 1] != b[j - 1]):
            if a[i - 1] != b[j - 1]:
                subs += 1
            if keep_subs or a[i - 1] == b[j - 1]:
                pairs.append((i - 1, j - 1))
            i, j = i - 1, j - 1
        elif i > 0 and d[i, j] == d[i - 1, j] + 1:
            dels, i = dels + 1, i - 1
        else:
            ins, j = ins + 1, j - 1
    return pairs[::-1], subs, ins, dels


def compare_boundaries(reference: Alignment, hypothesis: Alignment, *,
                       substitutions: bool = False) -> BoundaryReport:
    """Compare the phone end times of two alignments of the same utterance.

    SIL segments are removed from both; the remaining phone sequences are aligned by edit
    distance (unit costs) and the end times of the phones that match *exactly* are compared
    (also those of substituted pairs, e.g. Festival's ``ax`` against CMUdict's ``IH``, if
    ``substitutions``).  Inserted and deleted phones contribute no boundary; all counts are
    reported.  When the sequences are equal every speech phone is matched.
    """
    ref = [s for s in reference.phones if s.phone != SILENCE]
    hyp = [s for s in hypothesis.phones if s.phone != SILENCE]
    pairs, subs, ins, dels = _edit_pairs([s.phone for s in ref], [s.phone for s in hyp],
                                         substitutions)
    errors = np.array([hyp[j].end - ref[i].end for i, j in pairs], dtype=float)
    return BoundaryReport(errors, tuple(ref[i].phone for i, _ in pairs), len(ref), len(hyp),
                          subs, ins, dels)


def boundary_errors(reference: Alignment, hypothesis: Alignment) -> np.ndarray:
    """Signed phone-end errors ``hypothesis - reference`` (s) of the matched speech phones.

    Shape ``(n_matched,)``; see :func:`compare_boundaries` for the matching and the counts.
    """
    return compare_boundaries(reference, hypothesis).errors
