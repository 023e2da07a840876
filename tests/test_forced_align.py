"""Tests for core.speech.forced_align: pocketsphinx forced alignment and boundary comparison."""
from __future__ import annotations

import threading

import numpy as np
import pytest

from core.speech import PHONES, SILENCE, Alignment, Segment, festival_available
from core.speech import forced_align as fa
from core.speech import load_sentences, read_wav, synthesize_many, words_of

needs_festival = pytest.mark.skipif(not festival_available(), reason="Festival not installed")


def _al(*items) -> Alignment:
    """Alignment from (phone, end) pairs starting at 0."""
    segs, t = [], 0.0
    for ph, end in items:
        segs.append(Segment(t, end, ph))
        t = end
    return Alignment(tuple(segs))


# ----------------------------------------------------------------------------- boundaries
def test_boundary_errors_identical_and_shifted():
    ref = _al(("SIL", 0.2), ("HH", 0.3), ("AY", 0.5), ("SIL", 0.7))
    assert np.array_equal(fa.boundary_errors(ref, ref), [0.0, 0.0])
    hyp = _al(("SIL", 0.21), ("HH", 0.33), ("AY", 0.48), ("SIL", 0.7))
    np.testing.assert_allclose(fa.boundary_errors(ref, hyp), [0.03, -0.02])
    r = fa.compare_boundaries(ref, hyp)
    assert r.n_matched == 2 and r.phones == ("HH", "AY")
    assert r.mean_abs == pytest.approx(0.025) and r.max_abs == pytest.approx(0.03)


def test_boundary_errors_skip_substitutions_and_silences():
    # Festival's reduced vowel (AH) against CMUdict's IH; an extra SIL in the hypothesis
    ref = _al(("SIL", 0.1), ("W", 0.2), ("EH", 0.3), ("D", 0.4), ("AH", 0.5), ("NG", 0.6))
    hyp = _al(("SIL", 0.1), ("W", 0.21), ("EH", 0.3), ("SIL", 0.32), ("D", 0.41),
              ("IH", 0.52), ("NG", 0.6))
    r = fa.compare_boundaries(ref, hyp)
    assert r.phones == ("W", "EH", "D", "NG") and r.n_substituted == 1
    np.testing.assert_allclose(r.errors, [0.01, 0.0, 0.01, 0.0], atol=1e-12)
    with_subs = fa.compare_boundaries(ref, hyp, substitutions=True)
    assert with_subs.n_matched == 5 and with_subs.errors[3] == pytest.approx(0.02)


def test_boundary_errors_insertion_and_deletion():
    ref = _al(("K", 0.1), ("AE", 0.2), ("T", 0.3))
    hyp = _al(("K", 0.1), ("AE", 0.2), ("S", 0.25), ("T", 0.3))
    r = fa.compare_boundaries(ref, hyp)
    assert (r.n_matched, r.n_inserted, r.n_deleted) == (3, 1, 0)
    r = fa.compare_boundaries(hyp, ref)
    assert (r.n_matched, r.n_inserted, r.n_deleted) == (3, 0, 1)
    empty = fa.compare_boundaries(ref, _al(("SIL", 0.3)))
    assert empty.n_matched == 0 and np.isnan(empty.mean_abs)


# ----------------------------------------------------------------------------- input checks
def test_unknown_word_is_reported_before_decoding(monkeypatch):
    def boom():
        raise AssertionError("decoder must not be used")

    monkeypatch.setattr(fa, "get_decoder", boom)
    with pytest.raises(fa.UnknownWordError, match="'zorblaxt'") as exc:
        fa.align(np.zeros(16000), "the zorblaxt sang", rate=16000)
    assert exc.value.word == "zorblaxt"


def test_argument_errors(tmp_path):
    with pytest.raises(ValueError, match="rate"):
        fa.align(np.ones(100), "hello")
    with pytest.raises(ValueError, match="no words"):
        fa.align(np.ones(100), " ,. ", rate=16000)
    with pytest.raises(ValueError, match="shape"):
        fa.align(np.ones((2, 2, 2)), "hello", rate=16000)
    bad = tmp_path / "bad.wav"
    bad.write_bytes(b"not a wav file at all")
    with pytest.raises(fa.AlignmentFailed, match="cannot read"):
        fa.align(bad, "hello")
    with pytest.raises(ValueError, match="rate="):
        fa.align(bad, "hello", rate=16000)


@pytest.mark.parametrize("samples, why", [
    (np.zeros(32000), "silent"),
    (np.zeros(0), "silent"),
    (np.random.default_rng(0).normal(0, 0.1, 1600), "too short"),
    (np.random.default_rng(1).normal(0, 0.1, 48000), "no word-level"),
    (0.3 * np.sin(2 * np.pi * 440 * np.arange(32000) / 16000), "no word-level"),
])
def test_unalignable_audio_raises_alignment_failed(samples, why):
    with pytest.raises(fa.AlignmentFailed, match=why):
        fa.align(samples, "the pianist played a beautiful melody", rate=16000)


def test_decoder_is_cached_per_thread():
    d = fa.get_decoder()
    assert fa.get_decoder() is d
    other = []
    t = threading.Thread(target=lambda: other.append(fa.get_decoder()))
    t.start()
    t.join()
    assert other and other[0] is not d


# ----------------------------------------------------------------------------- real audio
@pytest.fixture(scope="module")
def festival_pair(tmp_path_factory):
    if not festival_available():
        pytest.skip("Festival not installed")
    sents = [s for s in load_sentences() if s.split == "test"][:2]
    out = tmp_path_factory.mktemp("fa")
    res = synthesize_many([s.text for s in sents], out, stems=["a", "b"])
    return [(s.text, wav, Alignment(tuple(segs)).validate()) for s, (wav, segs) in zip(sents, res)]


@needs_festival
def test_agrees_with_festival_segments(festival_pair):
    for text, wav, ref in festival_pair:
        hyp = fa.align(wav, text)
        x, rate = read_wav(wav)
        assert hyp.phones[0].start == 0.0
        assert hyp.phones[-1].end == pytest.approx(len(x) / rate, abs=1e-9)
        assert all(s.phone in PHONES for s in hyp.phones)
        assert [w.word for w in hyp.words] == words_of(text)
        r = fa.compare_boundaries(ref, hyp)
        assert r.n_matched >= 0.9 * r.n_reference
        assert r.mean_abs < 0.030, (text, r.mean_abs)
        assert r.max_abs < 0.120
        for w in hyp.words:  # each word's span is covered by speech phones
            inside = [s for s in hyp.phones if w.start - 1e-9 <= s.start and s.end <= w.end + 1e-9]
            assert inside and any(s.phone != SILENCE for s in inside)


@needs_festival
@pytest.mark.parametrize("rate", [8000, 44100])
def test_resampled_and_array_input(festival_pair, rate):
    from scipy.signal import resample_poly

    text, wav, ref = festival_pair[0]
    x, sr = read_wav(wav)
    y = resample_poly(x, rate // 100, sr // 100) if rate == 8000 else resample_poly(x, 441, 160)
    stereo = np.stack([y, y], axis=1)
    hyp = fa.align(stereo, text, rate=rate)
    assert hyp.phones[-1].end == pytest.approx(len(y) / rate, abs=1e-9)
    assert fa.compare_boundaries(ref, hyp).mean_abs < 0.030


@needs_festival
def test_int16_input_and_recovery_after_failure(festival_pair):
    text, wav, ref = festival_pair[1]
    x, sr = read_wav(wav)
    with pytest.raises(fa.AlignmentFailed):
        fa.align(np.zeros(sr), text, rate=sr)
    pcm = np.round(x * 32767).astype(np.int16)
    hyp = fa.align(pcm, text, rate=sr)  # the cached decoder still works after a failure
    assert fa.compare_boundaries(ref, hyp).mean_abs < 0.030
    hyp2 = fa.align(np.stack([pcm, pcm], axis=1), text, rate=sr)  # stereo int16 is scaled too
    assert [s.end for s in hyp2.phones] == [s.end for s in hyp.phones]
