"""Transcript-only alignment finds the silence at the ends (issue 25, point 9): the speech
span from the signal's energy (a known answer on real speech put between known silences), and
pocketsphinx aligning only that span, the silence around it SIL. GRID clip bbaf3s
(sample_data/grid-s1; GRID corpus, Cooke et al. 2006, CC BY 4.0)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from core.media.video import read_audio
from core.speech.alignment_files import read_grid_align
from core.speech.forced_align import SPAN_PAD, align, speech_span
from core.speech.phones import SILENCE

CLIP = Path(__file__).resolve().parents[1] / "sample_data" / "grid-s1" / "bbaf3s"


def _speech():
    x, sr = read_audio(CLIP.with_suffix(".mpg"))
    x = x.mean(axis=1) if x.ndim == 2 else x
    words, _ = read_grid_align(CLIP.with_suffix(".align"))
    ref = [w for w in words if w.word not in ("sil", "sp")]
    return x, sr, ref


def test_the_speech_span_between_known_silences():
    x, sr, ref = _speech()
    lo, hi = speech_span(x, sr)
    inner = x[lo:hi]                       # the clip's speech alone
    rng = np.random.default_rng(0)
    quiet = lambda s: rng.standard_normal(int(s * sr)) * 1e-3   # noqa: E731
    y = np.concatenate([quiet(0.7), inner, quiet(0.4)])
    a, b = speech_span(y, sr)
    start, stop = 0.7, 0.7 + len(inner) / sr     # where the clip's sound is, above the hiss
    assert abs(a / sr - (start - SPAN_PAD)) < 0.03, a / sr
    assert abs(b / sr - (stop + SPAN_PAD)) < 0.03, b / sr
    assert speech_span(quiet(1.0), sr) in ((0, sr), (0, int(1.0 * sr)))  # nothing stands out


def test_the_alignment_gives_the_leading_silence_to_sil():
    x, sr, ref = _speech()
    text = " ".join(w.word for w in ref)
    al = align(x, text, rate=sr)
    lo, _ = speech_span(x, sr)
    assert al.phones[0].phone == SILENCE and al.phones[0].start == 0.0
    assert al.words[0].start >= lo / sr - 1e-6              # no word before the speech
    assert abs(al.words[0].start - ref[0].start) < 0.1       # GRID's .align: 0.71 s
    assert abs(al.phones[-1].end - len(x) / sr) < 1e-6       # tiles the whole signal
