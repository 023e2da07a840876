"""Tests for core.speech.festival: .segs parsing, wav reading and the festival subprocess
wrapper."""
from __future__ import annotations

import os
import stat
import time
import wave

import numpy as np
import pytest

from core.speech import (PHONES, FestivalError, FestivalNotFoundError, Segment, SegsFormatError,
                         UnknownPhoneError, check_festival, festival_available, load_sentences,
                         read_segs, read_wav, scheme_string, synthesize, synthesize_many)

needs_festival = pytest.mark.skipif(not festival_available(),
                                    reason="festival with the kal voice is not installed")
SEGS = """separator ;
nfields 1
#
0.2200 100 pau
0.2871 100 hh
0.3294 100 ax
0.4111 100 l

0.5615 100 ow
0.7000 121 pau
"""


def write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


# ----------------------------------------------------------------------------- read_segs
def test_read_segs_hand_written_file(tmp_path):
    segs = read_segs(write(tmp_path / "a.segs", SEGS))
    assert [s.phone for s in segs] == ["SIL", "HH", "AH", "L", "OW", "SIL"]
    assert [s.label for s in segs] == ["pau", "hh", "ax", "l", "ow", "pau"]
    assert segs[0].start == 0.0 and segs[0].end == pytest.approx(0.22)
    assert segs[2].start == pytest.approx(0.2871) and segs[2].end == pytest.approx(0.3294)
    assert segs[-1].end == pytest.approx(0.7)
    for a, b in zip(segs, segs[1:]):
        assert a.end == b.start
    assert segs[1].duration == pytest.approx(0.0671)


def test_read_segs_festival_minimal_header(tmp_path):
    segs = read_segs(write(tmp_path / "b.segs", "#\n0.1 100 pau\n0.1 100 b\n0.3 100 pau\n"))
    assert [(s.start, s.end, s.phone) for s in segs] == [
        (0.0, 0.1, "SIL"), (0.1, 0.1, "B"), (0.1, 0.3, "SIL")]


@pytest.mark.parametrize("body, line, what", [
    ("#\n0.1 100 pau\n0.2 pau\n", 3, "end_time 100 phone"),
    ("#\n0.1 100 pau\nzero 100 b\n", 3, "bad number"),
    ("#\n0.1 100 pau\n0.2 1x 100 b\n", 3, "expected"),
    ("#\n0.5 100 pau\n0.2 100 b\n", 3, "before the previous"),
    ("#\n0.5 100 pau\nnan 100 b\n", 3, ""),
])
def test_malformed_segs_name_file_and_line(tmp_path, body, line, what):
    path = write(tmp_path / "bad.segs", body)
    with pytest.raises(SegsFormatError) as info:
        read_segs(path)
    assert info.value.line == line
    msg = str(info.value)
    assert str(path) in msg and f"line {line}" in msg and what in msg


def test_segs_without_header_terminator(tmp_path):
    path = write(tmp_path / "nohash.segs", "0.1 100 pau\n0.2 100 b\n")
    with pytest.raises(SegsFormatError, match="'#'"):
        read_segs(path)


def test_unknown_label_in_segs_reports_path_and_line(tmp_path):
    path = write(tmp_path / "unk.segs", "#\n0.1 100 pau\n0.2 100 xq\n")
    with pytest.raises(UnknownPhoneError) as info:
        read_segs(path)
    assert info.value.line == 3 and info.value.path == str(path)
    assert "xq" in str(info.value) and "line 3" in str(info.value)


def test_segment_defaults_label_to_phone():
    s = Segment(0.0, 0.1, "B")
    assert s.label == "B"
    with pytest.raises(Exception):
        s.phone = "P"  # frozen


# ----------------------------------------------------------------------------- wav, escaping
def test_read_wav_stereo_16bit_is_mixed_to_mono(tmp_path):
    path = tmp_path / "st.wav"
    left = (np.arange(100) * 100).astype("<i2")
    right = -left
    inter = np.stack([left, right * 0], axis=1).astype("<i2")
    with wave.open(str(path), "wb") as w:
        w.setnchannels(2)
        w.setsampwidth(2)
        w.setframerate(22050)
        w.writeframes(inter.tobytes())
    x, rate = read_wav(path)
    assert rate == 22050 and x.dtype == np.float32 and x.shape == (100,)
    np.testing.assert_allclose(x, left / 32768.0 / 2, atol=1e-6)


def test_scheme_string_escapes_quotes_backslashes_and_control_chars():
    assert scheme_string('say "hi"') == '"say \\"hi\\""'
    assert scheme_string("a\\b") == '"a\\\\b"'
    assert scheme_string("one\ntwo\tthree") == '"one two three"'


def test_blank_text_is_rejected_before_festival_runs(tmp_path):
    for bad in ["", "   ", "?!", "..."]:
        with pytest.raises(ValueError):
            synthesize(bad, tmp_path / "x.wav")


# ----------------------------------------------------------------------------- missing binary
def test_missing_binary_on_empty_path(tmp_path, monkeypatch):
    empty = tmp_path / "empty"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    assert festival_available() is False
    with pytest.raises(FestivalNotFoundError) as info:
        synthesize("Hello there, my friend.", tmp_path / "x.wav")
    assert "apt-get install festival festvox-kallpc16k festlex-cmu" in str(info.value)
    with pytest.raises(FestivalNotFoundError, match="apt-get install festival"):
        check_festival()
    with pytest.raises(FestivalNotFoundError, match="apt-get install festival"):
        synthesize_many(["One two three four five."], tmp_path / "out")


def test_explicit_missing_binary(tmp_path):
    with pytest.raises(FestivalNotFoundError, match="apt-get install festival"):
        synthesize("Hello there.", tmp_path / "x.wav", binary=tmp_path / "no-festival")


def fake_festival(tmp_path, action):
    """A stand-in binary that passes the voice check, then runs ``action`` (sh)."""
    exe = tmp_path / "fakefestival"
    exe.write_text("#!/bin/sh\n"
                   'if grep -q voice.list "$2"; then echo TFW-VOICE-OK >&2; exit 0; fi\n'
                   f"{action}\n")
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    return exe


def test_timeout_kills_festival(tmp_path):
    exe = fake_festival(tmp_path, "exec sleep 30")
    t0 = time.monotonic()
    with pytest.raises(FestivalError, match="timed out"):
        synthesize("Hello there.", tmp_path / "x.wav", binary=exe, timeout=1.0)
    assert time.monotonic() - t0 < 10


def test_crash_reports_signal_text_and_stderr(tmp_path):
    exe = fake_festival(tmp_path, "echo 'TFW-DONE 0' >&2; echo boom-detail >&2; kill -SEGV $$")
    with pytest.raises(FestivalError) as info:
        synthesize_many(["First one is fine.", "Second one crashes."], tmp_path / "o",
                        binary=exe)
    msg = str(info.value)
    assert "signal 11" in msg and "Second one crashes." in msg and "boom-detail" in msg


# ----------------------------------------------------------------------------- real festival
@needs_festival
def test_missing_voice_names_the_fix(tmp_path):
    with pytest.raises(FestivalNotFoundError) as info:
        synthesize("Hello there.", tmp_path / "x.wav", voice="no_such_voice_xyz")
    assert "no_such_voice_xyz" in str(info.value) and "apt-get install festival" in str(info.value)


@needs_festival
def test_synthesize_one_sentence(tmp_path):
    wav_path = tmp_path / "sub" / "one.wav"
    segs = synthesize("The brave boy moved five heavy boxes.", wav_path,
                      segs_path=tmp_path / "one.segs")
    assert wav_path.read_bytes()[:4] == b"RIFF"
    x, rate = read_wav(wav_path)
    assert rate == 16000 and x.ndim == 1 and np.abs(x).max() > 0.05
    duration = len(x) / rate
    assert abs(duration - segs[-1].end) <= 0.020
    assert segs[0].start == 0.0
    for a, b in zip(segs, segs[1:]):
        assert a.end == b.start and a.start <= a.end
    assert segs[0].phone == "SIL" and segs[-1].phone == "SIL"
    assert all(s.phone in PHONES for s in segs)
    speech = [s.phone for s in segs if s.phone != "SIL"]
    assert speech[:4] == ["DH", "AH", "B", "R"]
    # the raw .segs keeps Festival's own times: only the final pause was extended
    raw = read_segs(tmp_path / "one.segs")
    assert [s.label for s in raw] == [s.label for s in segs]
    assert [s.end for s in raw[:-1]] == [s.end for s in segs[:-1]]
    assert 0 <= segs[-1].end - raw[-1].end < 0.05


@needs_festival
def test_quotes_and_backslashes_survive(tmp_path):
    segs = synthesize('He said "stop" and typed a back\\slash; (really).', tmp_path / "q.wav")
    labels = [s.label for s in segs]
    assert labels[0] == "pau" and labels.count("s") >= 2 and "t" in labels


@needs_festival
def test_synthesize_many_matches_single_calls(tmp_path):
    texts = ["Five brave sheep jumped over the ditch.", "Would you move the van?",
             "My father found a puppy."]
    calls = []
    many = synthesize_many(texts, tmp_path / "many", progress=lambda i, n: calls.append((i, n)))
    assert calls == [(1, 3), (2, 3), (3, 3)]
    assert [p.name for p, _ in many] == ["s000.wav", "s001.wav", "s002.wav"]
    assert all((tmp_path / "many" / f"s{i:03d}.segs").is_file() for i in range(3))
    for i, (text, (wav_path, segs)) in enumerate(zip(texts, many)):
        single = synthesize(text, tmp_path / f"single{i}.wav")
        assert [s.label for s in segs] == [s.label for s in single]
        assert [s.end for s in segs] == pytest.approx([s.end for s in single], abs=1e-4)
        _, rate = read_wav(wav_path)
        assert rate == 16000


@needs_festival
def test_custom_stems(tmp_path):
    out = synthesize_many(["One small step.", "Two big jumps."], tmp_path, stems=["a", "b"],
                          keep_segs=False)
    assert [p.name for p, _ in out] == ["a.wav", "b.wav"]
    assert not list(tmp_path.glob("*.segs"))
    with pytest.raises(ValueError):
        synthesize_many(["x y z.", "a b c."], tmp_path, stems=["same", "same"])
    with pytest.raises(ValueError):
        synthesize_many(["x y z."], tmp_path, stems=["../evil"])


@needs_festival
def test_every_label_kal_emits_on_the_project_sentences_normalises(tmp_path):
    sentences = load_sentences()
    out = synthesize_many([s.text for s in sentences], tmp_path)
    assert len(out) == len(sentences)
    labels = {s.label for _, segs in out for s in segs}
    phones = {s.phone for _, segs in out for s in segs}
    assert phones == set(PHONES), f"missing {set(PHONES) - phones}"
    # measured: kal emits the 39 CMUdict phones in lower case, plus ax and pau only
    assert labels <= {p.lower() for p in PHONES if p != "SIL"} | {"ax", "pau"}
    for wav_path, segs in out:
        x, rate = read_wav(wav_path)
        assert abs(len(x) / rate - segs[-1].end) <= 0.020
        assert segs[0].phone == segs[-1].phone == "SIL"
