"""The learned sliding-window synthesiser (core.synthesis.learned) on the sample talker:
training, the arrays-only file, prediction as NumPy products, synthesis, the project's
predictor through the command line and its staleness."""
import numpy as np
import pytest

from core.synthesis.learned import (Predictor, PredictorError, train_linear, train_predictor,
                                    window_features)


@pytest.fixture(scope="module")
def cb(sample_store):
    from core.synthesis import Codebook

    return Codebook.load(sample_store / "codebook.npz")


@pytest.fixture(scope="module")
def pred(cb):
    return train_predictor(cb, hidden=(128,), max_epochs=30)


def test_the_file_holds_only_arrays_and_predicts_the_same(pred, cb, tmp_path):
    path = tmp_path / "p.npz"
    pred.save(path)
    with np.load(path, allow_pickle=False) as z:          # no pickled objects in it
        assert "W0" in z.files and "meta" in z.files
    back = Predictor.load(path)
    sid = cb.sentences[0]
    X = pred.inputs(cb.alignments[sid], len(cb.trajectories[sid]), 25.0)
    np.testing.assert_allclose(back.predict(X), pred.predict(X), rtol=1e-6)
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(PredictorError, match="bad.npz"):
        Predictor.load(tmp_path / "bad.npz")


def test_the_windows_are_averaged_over_overlaps(pred, cb):
    sid = cb.sentences[1]
    X = pred.inputs(cb.alignments[sid], 30, 25.0)
    Yw = pred.predict_windows(X)
    z = pred.predict(X)
    Wy = pred.output_frames
    t = 10                                   # frame t is predicted by the windows t-Wy..t+Wy
    expect = np.mean([Yw[t - o, Wy + o] for o in range(-Wy, Wy + 1)], axis=0)
    np.testing.assert_allclose(z[t], expect, rtol=1e-6)


def test_features_know_where_a_frame_is_in_its_phone():
    from core.speech.alignment import Segment

    segs = [Segment(0.0, 0.2, "SIL"), Segment(0.2, 0.4, "AA"), Segment(0.4, 0.6, "SIL")]
    F = window_features(segs, 15, 25.0, width=1)
    phase, dur = F[:, -4], F[:, -3]
    assert phase[5] == pytest.approx(0.0) and phase[7] == pytest.approx(0.4)
    assert dur[6] == pytest.approx(0.2)
    assert F[:, -2][0] == pytest.approx(4 / 25)          # 4 frames before the phone starts


def test_learned_synthesis_moves_the_speech_only(pred, cb):
    from core.synthesis.methods import synthesize

    sid = next(s for s, sp in zip(cb.sentences, cb.splits) if sp == "test")
    res = synthesize(cb, list(cb.alignments[sid].phones), method="learned", predictor=pred)
    assert res.params.shape == (len(res.times), len(cb.scale)) and res.settings["method"] == \
        "learned"
    lim = 3.0 * cb.scale                   # frames not clipped to the model's legal range
    free = ~np.any(np.isclose(np.abs(res.unsmoothed), lim), axis=1)
    assert free.mean() > 0.8
    np.testing.assert_allclose(cb.speech.other_coords(res.unsmoothed[free]), 0.0, atol=1e-9)
    orig = cb.speech.speech_coords(cb.trajectories[sid].values)[:len(res)]
    got = cb.speech.speech_coords(res.params)[:len(orig)]
    r = [np.corrcoef(got[:, k], orig[:, k])[0, 1] for k in range(3)]
    assert np.mean(r) > 0.3        # it follows the held-out sentence (10 training sentences)
    lin = train_linear(cb)
    assert lin.kind == "linear" and lin.output_frames == 0


def test_workbench_predictor_stores_it_and_eval_uses_it(sample_store, tmp_path, capsys):
    import json
    import shutil

    from workbench.cli import main

    d = tmp_path / "proj"
    shutil.copytree(sample_store, d)
    assert main(["eval", str(d), "--json", "-q", "--n", "3"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert "learned" not in out["rows"] and any("no learned predictor" in n for n in out["notes"])
    assert main(["predictor", str(d), "--epochs", "3", "-q", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert (d / "predictor.npz").exists() and info["parameters"] > 1000
    assert main(["eval", str(d), "--json", "-q", "--n", "3"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert "learned" in out["rows"] and out["rows"]["learned"]["r_open"] is not None
    # a new codebook makes the stored predictor stale: said, not used
    from core.synthesis import Codebook

    cb = Codebook.load(d / "codebook.npz")
    cb.notes.append("rebuilt")
    cb.save(d / "codebook.npz")
    assert main(["eval", str(d), "--json", "-q", "--n", "3"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert "learned" not in out["rows"]
    assert any("earlier codebook" in n for n in out["notes"])
    assert main(["synth", str(d), "--text", "bin blue", "--method", "learned", "-o",
                 str(tmp_path / "x.mp4"), "-q"]) == 2
    assert "earlier codebook" in capsys.readouterr().err
