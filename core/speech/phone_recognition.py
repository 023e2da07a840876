"""Phones from speech audio with no transcript: pocketsphinx recognition.

Two routes, both giving an :class:`core.speech.Alignment` whose phones tile the audio:

* **phone decoding** (no grammar): pocketsphinx's ``allphone`` search with the phone language
  model its wheel ships (``en-us-phone.lm.bin``, a phone trigram model of English); any
  sequence of the 39 ARPAbet phones can come out. Fillers (``+SPN+``, ``+NSN+``) and ``SIL``
  become ``SIL``.
* **word decoding with a grammar** (a JSGF grammar the user gives, e.g. :data:`GRID_GRAMMAR`:
  command colour preposition letter digit adverb): pocketsphinx finds the best word string the
  grammar allows; the phones then come from forced alignment of those words
  (:func:`core.speech.forced_align.align`, CMUdict pronunciations).

:func:`phone_error_rate` scores a recognition against a reference alignment (e.g. the forced
alignment of the transcript): (substitutions + insertions + deletions) / reference phones, on
the speech phones (silence removed), by the edit-distance matching of
:func:`core.speech.forced_align.compare_boundaries`.

A ``Decoder`` is not thread-safe: one is built per thread and configuration and reused.
"""
from __future__ import annotations

import os
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.speech.alignment import Alignment, Segment
from core.speech.forced_align import (FRAME, AlignmentFailed, AudioInput, _load_audio,
                                      _to_pcm16, align, compare_boundaries)
from core.speech.phones import SILENCE, UnknownPhoneError, normalise

__all__ = ["Recognition", "recognise", "recognise_phones", "recognise_words",
           "phone_error_rate", "GRID_GRAMMAR", "read_grammar", "phone_lm_path"]

#: The GRID corpus's sentence grammar (Cooke et al. 2006): six slots, 4 x 4 x 4 x 25 x 10 x 4.
GRID_GRAMMAR = """#JSGF V1.0;
grammar grid;
public <sentence> = <command> <colour> <preposition> <letter> <digit> <adverb>;
<command> = bin | lay | place | set;
<colour> = blue | green | red | white;
<preposition> = at | by | in | with;
<letter> = a | b | c | d | e | f | g | h | i | j | k | l | m | n | o | p | q | r | s | t
         | u | v | x | y | z;
<digit> = zero | one | two | three | four | five | six | seven | eight | nine;
<adverb> = again | now | please | soon;
"""

#: allphone settings: language weight and phone insertion penalty, chosen on 20 GRID s1
#: *training* sentences (phone error 0.71 against 0.75 at lw 6.5, 0.73 at lw 2, pip 1;
#: 0.81 at lw 10, pip 0.05).
ALLPHONE_LW = 4.0
ALLPHONE_PIP = 0.5
_local = threading.local()


@dataclass(frozen=True)
class Recognition:
    """What the recogniser heard: ``alignment`` (phones tiling the audio, words when a grammar
    was used), ``words`` (the recognised word string, '' for phone decoding), ``method``
    (``"phones"`` or ``"grammar"``)."""

    alignment: Alignment
    words: str
    method: str

    @property
    def phones(self) -> tuple[Segment, ...]:
        return self.alignment.phones


def phone_lm_path() -> Path:
    """The phone language model shipped in the pocketsphinx wheel."""
    from pocketsphinx import get_model_path

    return Path(get_model_path()) / "en-us" / "en-us-phone.lm.bin"


def read_grammar(grammar) -> str:
    """JSGF text from a path, the text itself, or ``"grid"`` (:data:`GRID_GRAMMAR`)."""
    if isinstance(grammar, os.PathLike) or (isinstance(grammar, str)
                                            and "\n" not in grammar
                                            and grammar.strip().lower() != "grid"):
        p = Path(grammar)
        if not p.is_file():
            raise ValueError(f"{p}: no such grammar file (JSGF)")
        return p.read_text(encoding="utf-8")
    if isinstance(grammar, str) and grammar.strip().lower() == "grid":
        return GRID_GRAMMAR
    return str(grammar)


def _decoder(key, build):
    cache = getattr(_local, "decoders", None)
    if cache is None:
        cache = _local.decoders = {}
    dec = cache.get(key)
    if dec is None:
        dec = cache[key] = build()
    return dec


def _phone_decoder(lw: float, pip: float):
    from pocketsphinx import Decoder

    return _decoder(("allphone", lw, pip), lambda: Decoder(
        allphone=str(phone_lm_path()), lm=None, lw=lw, pip=pip, beam=1e-20, pbeam=1e-20,
        bestpath=False, loglevel="FATAL"))


def _grammar_decoder(jsgf: str):
    from pocketsphinx import Decoder
    from core.speech.sentences import cmudict_path

    def build():
        with tempfile.NamedTemporaryFile("w", suffix=".gram", delete=False) as fh:
            fh.write(jsgf)
        try:
            return Decoder(jsgf=fh.name, lm=None, dict=str(cmudict_path()), bestpath=False,
                           loglevel="FATAL")
        except (RuntimeError, ValueError) as exc:
            raise ValueError(f"pocketsphinx cannot use the grammar: {exc}") from exc
        finally:
            os.unlink(fh.name)

    return _decoder(("jsgf", jsgf), build)


def _samples(audio: AudioInput, rate: int | None) -> tuple[np.ndarray, int]:
    if isinstance(audio, (str, os.PathLike)) and Path(audio).suffix.lower() != ".wav":
        from core.media.video import VideoError, read_audio

        try:
            x, sr = read_audio(audio)
        except VideoError as exc:
            raise AlignmentFailed(f"cannot read audio {os.fspath(audio)}: {exc}") from exc
        x = np.asarray(x, float)
        return (x.mean(axis=1) if x.ndim == 2 else x), int(sr)
    return _load_audio(audio, rate)


def recognise_phones(audio: AudioInput, *, rate: int | None = None, lw: float = ALLPHONE_LW,
                     pip: float = ALLPHONE_PIP) -> Recognition:
    """Phone decoding (module docstring) of a wav / audio-or-video file or samples with
    ``rate``."""
    x, sr = _samples(audio, rate)
    duration = len(x) / sr if sr else 0.0
    if len(x) == 0 or float(np.max(np.abs(x))) < 1e-3:
        raise AlignmentFailed(f"audio ({duration:.3f} s) is silent or empty; no phones in it")
    dec = _phone_decoder(float(lw), float(pip))
    dec.start_utt()
    dec.process_raw(_to_pcm16(x, sr), full_utt=True)
    dec.end_utt()
    phones: list[Segment] = []
    for seg in dec.seg():
        start, end = seg.start_frame * FRAME, (seg.end_frame + 1) * FRAME
        try:
            ph = normalise(seg.word)
        except UnknownPhoneError:
            ph = SILENCE
        start = phones[-1].end if phones else 0.0
        end = min(end, duration)
        if end <= start:
            continue
        if phones and ph == SILENCE and phones[-1].phone == SILENCE:
            phones[-1] = Segment(phones[-1].start, end, SILENCE, phones[-1].label)
        else:
            phones.append(Segment(start, end, ph, seg.word))
    if not phones or not any(p.phone != SILENCE for p in phones):
        raise AlignmentFailed("pocketsphinx heard no phones in the audio")
    last = phones[-1]
    if duration - last.end > 1e-9:
        if last.phone == SILENCE:
            phones[-1] = Segment(last.start, duration, SILENCE, last.label)
        else:
            phones.append(Segment(last.end, duration, SILENCE, "<sil>"))
    return Recognition(Alignment(tuple(phones), ()).validate(), "", "phones")


def recognise_words(audio: AudioInput, grammar, *, rate: int | None = None) -> Recognition:
    """Word decoding with a JSGF ``grammar`` (path, text or ``"grid"``), then forced alignment
    of the words heard (module docstring)."""
    x, sr = _samples(audio, rate)
    if len(x) == 0 or float(np.max(np.abs(x))) < 1e-3:
        raise AlignmentFailed("the audio is silent or empty; no words in it")
    dec = _grammar_decoder(read_grammar(grammar))
    dec.start_utt()
    dec.process_raw(_to_pcm16(x, sr), full_utt=True)
    dec.end_utt()
    hyp = dec.hyp()
    words = " ".join(w for w in (hyp.hypstr.split() if hyp is not None else [])
                     if not w.startswith(("<", "[", "+")))
    if not words:
        raise AlignmentFailed("pocketsphinx found no sentence of the grammar in the audio")
    al = align(x, words, rate=sr)
    return Recognition(al, words, "grammar")


def recognise(audio: AudioInput, *, grammar=None, rate: int | None = None) -> Recognition:
    """:func:`recognise_words` with a grammar, else :func:`recognise_phones`."""
    if grammar:
        return recognise_words(audio, grammar, rate=rate)
    return recognise_phones(audio, rate=rate)


def phone_error_rate(reference: Alignment, hypothesis: Alignment) -> dict:
    """``{"per", "substitutions", "insertions", "deletions", "reference"}``: the phone error
    rate of ``hypothesis`` against ``reference`` on the speech phones (module docstring)."""
    rep = compare_boundaries(reference, hypothesis)
    n = max(rep.n_reference, 1)
    return {"per": (rep.n_substituted + rep.n_inserted + rep.n_deleted) / n,
            "substitutions": rep.n_substituted, "insertions": rep.n_inserted,
            "deletions": rep.n_deleted, "reference": rep.n_reference}

