"""The speech / non-speech split (core.synthesis.speech_space) on data with a known answer:
a parameter the phones drive, one that wanders like a head turn, one mixing both, one that
blinks; and the talker's own silence before speech."""
import numpy as np
import pytest

from core.speech.alignment import Segment
from core.synthesis.speech_space import (SYMBOLS, SpeechSpace, fit_speech_space, frame_labels,
                                         phone_context_features, ridge_fit, silence_distances)

PHONES = [p for p in SYMBOLS if p != "SIL"][:12]


def _corpus(n_sentences=60, seed=0):
    """Sentences of 80 frames: 8 frames of silence, phones of 3-6 frames, 8 of silence.
    Parameter 0 = the phone's own target (speech), 1 = a random walk (pose), 2 = their sum,
    3 = blinks (random spikes); parameter 0 also opens 4 frames before speech starts."""
    rng = np.random.default_rng(seed)
    target = {p: rng.normal() for p in PHONES}
    values, labels, aligns = [], [], []
    for _ in range(n_sentences):
        segs, t = [Segment(0.0, 8 / 25, "SIL")], 8
        while t < 72:
            d = int(rng.integers(3, 7))
            segs.append(Segment(t / 25, (t + d) / 25, PHONES[int(rng.integers(len(PHONES)))]))
            t += d
        segs.append(Segment(t / 25, (t + 8) / 25, "SIL"))
        n = t + 8
        lab = frame_labels(segs, n, 25.0)
        speech = np.array([target.get(SYMBOLS[k], -1.0) for k in lab])
        speech[4:8] = 2.0                                  # the breath before speaking
        pose = np.cumsum(rng.normal(scale=0.3, size=n))
        blink = (rng.random(n) < 0.05) * 3.0
        values.append(np.column_stack([speech, pose, speech + pose, blink])
                      + rng.normal(scale=0.02, size=(n, 4)))
        labels.append(lab)
        aligns.append(segs)
    return values, labels, aligns


@pytest.fixture(scope="module")
def space():
    values, labels, _ = _corpus()
    scale = np.concatenate(values).std(0)
    return fit_speech_space(values, labels, scale, width=4), values, labels


def test_the_phone_driven_direction_is_speech_and_the_rest_is_not(space):
    sp, values, _ = space
    assert sp.n_speech == 1
    # the phones explain the speech direction (not all of it: the breath before speaking is
    # an AND of "silence here" and "a phone 4 frames on", beyond a linear window) and nothing
    # of the others
    assert sp.r2[0] > 0.7 and (sp.r2[1:] < 0.05).all()
    share = sp.mode_share()
    assert share[0] > 0.95 and share[1] < 0.05 and share[3] < 0.05   # speech, pose, blinks
    assert 0.1 < share[2] < 0.9                                       # a mode mixing both


def test_speech_part_keeps_the_speech_and_sets_the_rest_neutral(space):
    sp, values, _ = space
    x = values[0]
    s = sp.speech_part(x)
    assert np.corrcoef(s[:, 0], x[:, 0])[0, 1] > 0.99       # the speech parameter kept
    assert s[:, 1].std() < 0.15 * x[:, 1].std()             # the wandering pose gone
    # the speech part of a speech part is itself; speech + other of the same frames = x
    np.testing.assert_allclose(sp.speech_part(s), s, atol=1e-9)
    np.testing.assert_allclose(sp.with_other(x, x), x, atol=1e-9)


def test_with_other_takes_the_non_speech_part_of_the_other_recording(space):
    sp, values, _ = space
    a, b = values[0][:60], values[1][:60]
    mix = sp.with_other(a, b)
    np.testing.assert_allclose(sp.speech_coords(mix), sp.speech_coords(a), atol=1e-9)
    np.testing.assert_allclose(sp.other_coords(mix), sp.other_coords(b), atol=1e-9)


def test_the_talkers_own_silence_opens_before_speech(space):
    sp, _, _ = space
    before = np.arange(8.0)                 # frames before the next phone
    z = sp.silence_coords(before, np.full(8, np.inf))
    x = sp.from_coords(z)[:, 0]
    # open 0-3 frames before (the curve is a 3-frame moving average: bin 3 is half way)
    assert x[:3].min() > 1.9 and 0.5 < x[3] < 1.5 and x[5:].max() < -0.5
    far = sp.from_coords(sp.silence_coords(np.array([100.0]), np.array([100.0])))[0, 0]
    # no silence here lasts a second: the rest is the mean of every silence frame,
    # (12 x -1 + 4 x 2) / 16 = -0.25
    assert far == pytest.approx(-0.25, abs=0.05)


def test_arrays_round_trip(space):
    sp = space[0]
    back = SpeechSpace.from_arrays(sp.to_arrays())
    for f in ("W", "A", "r2", "centre", "rest", "silence_pre", "silence_post"):
        np.testing.assert_array_equal(getattr(back, f), getattr(sp, f))
    assert back.n_speech == sp.n_speech and back.threshold == sp.threshold
    assert SpeechSpace.from_arrays({}) is None


def test_features_distances_and_ridge_have_known_answers():
    lab = np.array([0, 0, 3, 3, 5, 0])
    F = phone_context_features(lab, 1).reshape(6, 3, len(SYMBOLS))
    assert F[0, 0, 0] == 1 and F[2, 1, 3] == 1 and F[3, 2, 5] == 1 and F[5, 2, 0] == 1
    assert F.sum() == 18
    before, after, nxt, prv = silence_distances(lab)
    assert list(before[:2]) == [1, 0] and nxt[0] == 3 and after[5] == 0 and prv[5] == 5
    assert np.isinf(after[0]) and np.isinf(before[5])
    rng = np.random.default_rng(1)
    X = rng.normal(size=(200, 5))
    B = rng.normal(size=(5, 2))
    Bh, bh = ridge_fit(X, X @ B + 3.0, alpha=1e-9)
    np.testing.assert_allclose(Bh, B, atol=1e-6)
    np.testing.assert_allclose(bh, 3.0, atol=1e-6)
