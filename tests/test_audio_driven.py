"""Issue 24: phones from audio without a transcript (real pocketsphinx on a shipped GRID s1
clip, CC BY 4.0) and the acoustic features a live stream computes."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

CLIP = Path(__file__).resolve().parents[1] / "sample_data" / "grid-s1" / "bbaf3s.mpg"
WORDS = "bin blue at f three soon"


@pytest.fixture(scope="module")
def speech():
    from core.synthesis.acoustic import load_audio16k

    if not CLIP.exists():
        pytest.skip("sample_data/grid-s1 is not here")
    return load_audio16k(str(CLIP))


def test_the_grid_grammar_hears_the_sentence_and_its_phones_match_the_transcripts(speech):
    from core.speech.forced_align import align
    from core.speech.phone_recognition import phone_error_rate, recognise

    rec = recognise(speech, rate=16000, grammar="grid")
    assert rec.words == WORDS and rec.method == "grammar"
    ref = align(speech, WORDS, rate=16000)
    assert phone_error_rate(ref, rec.alignment)["per"] == 0.0
    assert rec.phones[0].start == 0.0 and abs(rec.phones[-1].end - len(speech) / 16000) < 1e-6


def test_free_phone_decoding_tiles_the_audio_and_scores_against_the_alignment(speech):
    from core.speech.forced_align import align
    from core.speech.phone_recognition import phone_error_rate, recognise

    rec = recognise(speech, rate=16000)
    ph = rec.phones
    assert rec.method == "phones" and rec.words == ""
    assert ph[0].start == 0.0 and abs(ph[-1].end - len(speech) / 16000) < 1e-6
    assert all(a.end == b.start for a, b in zip(ph, ph[1:]))
    assert sum(p.phone != "SIL" for p in ph) >= 8
    e = phone_error_rate(align(speech, WORDS, rate=16000), rec.alignment)
    assert e["reference"] == 16 and 0.0 < e["per"] < 1.0     # free decoding is imperfect


def test_silence_is_refused_with_a_reason():
    from core.speech.forced_align import AlignmentFailed
    from core.speech.phone_recognition import recognise

    with pytest.raises(AlignmentFailed, match="silent"):
        recognise(np.zeros(16000), rate=16000)


def test_a_slice_of_the_signal_gives_the_whole_signals_feature_frames(speech):
    from core.synthesis.acoustic_features import HOP, WIN, _mfcc, features

    whole = _mfcc(speech)
    k0, k1 = 37, 61
    part = _mfcc(speech[k0 * HOP:(k1 - 1) * HOP + WIN])
    assert part.shape == (k1 - k0, 13)
    np.testing.assert_allclose(part, whole[k0:k1], atol=1e-3)
    F = features(speech)
    assert F.shape == (len(whole), 26) and np.isfinite(F).all()


def test_the_live_stream_gives_the_files_face(speech):
    """A small acoustic predictor on a toy speech space: streamed in 20 ms chunks, every
    frame's parameters equal the file's (the last frames, which need sound after the end,
    aside)."""
    from types import SimpleNamespace

    from core.synthesis.acoustic import AcousticFeatures, features, predict_acoustic
    from core.synthesis.learned import Predictor
    from core.synthesis.live import LiveFace

    win = AcousticFeatures()
    d = (win.past + win.ahead + 1) * 26
    rng = np.random.default_rng(0)
    pred = Predictor([rng.normal(size=(d, 8)).astype(np.float32) * 0.05,
                      rng.normal(size=(8, 3)).astype(np.float32)],
                     [np.zeros(8, np.float32), np.zeros(3, np.float32)],
                     np.zeros(d, np.float32), np.ones(d, np.float32), np.zeros(3), np.ones(3),
                     3, win.past, 0, "mlp", {"acoustic": win.to_info()}, "acoustic")

    class Space:
        n_speech = 3

        def from_coords(self, z):
            return np.concatenate([z, -z], axis=1)

    cb = SimpleNamespace(speech=Space(), scale=np.full(6, 1e6), n_shape=3,
                         settings={"fps": 25.0},
                         trajectories={}, splits=[], sentences=[], poses={})
    import core.synthesis.unit_selection as us
    mp = us.mean_pose
    us.mean_pose = lambda _cb: np.zeros(4)
    try:
        live = LiveFace(pred, cb, None, render=False)
    finally:
        us.mean_pose = mp
    got = []
    for i in range(0, len(speech), 320):
        live.push(speech[i:i + 320])
        while (fr := live.next_frame()) is not None:
            got.append(fr.params)
    n = int(len(speech) / 16000 * 25)
    raw = predict_acoustic(pred, speech, np.arange(n) / 25.0)
    from core.synthesis.acoustic import causal_smooth

    want = Space().from_coords(causal_smooth(raw, live.smooth)[0])
    got = np.array(got)
    assert len(got) >= n - 3
    np.testing.assert_allclose(got[:n - 3], want[:n - 3], rtol=1e-5, atol=1e-3)
    assert live.lookahead == pytest.approx(0.0725)


def test_synth_audio_alone_without_an_acoustic_predictor_says_how_to_train_one(
        tmp_path, sample_store):
    import subprocess
    import sys

    sample = sample_store
    assert (sample / "codebook.npz").exists() and not (sample / "acoustic.npz").exists()
    out = subprocess.run([sys.executable, "-m", "workbench", "synth", str(sample), "--audio",
                          str(CLIP), "-o", str(tmp_path / "o.mp4")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode != 0
    assert "workbench acoustic" in out.stderr, out.stderr[-800:]
