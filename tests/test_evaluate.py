"""Objective evaluation: the measures, the baselines, the held-out guarantee, the table, the CLI."""
import dataclasses
import json

import numpy as np
import pytest

from core.speech import Segment, festival_available
from core.synthesis import (EvaluationError, build_codebook, dominance_baseline, dtw_cost,
                            evaluate, evaluate_project, join_velocity_jumps, random_baseline,
                            score, viseme_baseline)


# ----------------------------------------------------------------------------- measures
def test_dtw_is_zero_for_identical_and_forgives_a_time_shift():
    t = np.linspace(0, 2 * np.pi, 60)
    a = np.stack([np.sin(t), np.cos(t)], 1)
    assert dtw_cost(a, a) == 0.0
    shifted = np.roll(a, 3, axis=0)
    shifted[:3] = a[0]
    direct = np.sqrt(((a - shifted) ** 2).mean(1)).mean()
    assert 0 < dtw_cost(a, shifted) < 0.5 * direct
    # hand-worked: [0, 1] vs [0, 0, 1]: the 0 is matched twice, a path of zero cost
    assert dtw_cost(np.array([[0.0], [1.0]]), np.array([[0.0], [0.0], [1.0]])) == 0.0
    # [0] vs [1]: one diagonal step of cost 1, weighted 2, / (1 + 1)
    assert dtw_cost(np.array([[0.0]]), np.array([[1.0]])) == pytest.approx(1.0)


def test_score_of_the_original_against_itself_and_a_scaled_copy():
    rng = np.random.default_rng(0)
    y = np.cumsum(rng.normal(size=(50, 4)), 0)
    scale = np.array([2.0, 1.0, 1.0, 0.5])
    s = score(y, y, scale=scale, n_shape=2, joins=np.array([10, 20, 30]))
    assert s["rmse"] == 0 and s["r"] == pytest.approx(1) and s["var"] == pytest.approx(1)
    half = score(y, y.mean(0) + 0.5 * (y - y.mean(0)), scale=scale, n_shape=2, joins=[10])
    assert half["r"] == pytest.approx(1) and half["var"] == pytest.approx(0.25)
    # RMSE per mode in sd units: (x - y) / scale
    off = score(y, y + scale, scale=scale, n_shape=2, joins=[10])
    assert off["rmse"] == pytest.approx(1.0) and off["rmse_p"] == pytest.approx(1.0)


def test_join_velocity_jump_of_a_step_and_of_a_ramp():
    x = np.r_[np.zeros(10), np.ones(10)][:, None]
    np.testing.assert_allclose(join_velocity_jumps(x, [10]), [[1.0]])   # a step of 1
    np.testing.assert_allclose(join_velocity_jumps(np.arange(20.0)[:, None], [10]), [[0.0]])


# ----------------------------------------------------------------------------- on a sample
pytestmark_sample = pytest.mark.skipif(not festival_available(),
                                       reason="Festival (kal) not installed")


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    from core.sample import build_sample

    d = tmp_path_factory.mktemp("eval") / "proj"
    build_sample(d, seed=0, limit=8, n_annotated=10, workers=2)
    cb = build_codebook(d)
    cb.save(d / "codebook.npz")
    return d, cb


@pytestmark_sample
def test_baselines_do_what_they_say(sample):
    _, cb = sample
    n = 300
    x = random_baseline(cb, n, 25.0, seed=1) / cb.scale
    train = np.concatenate([cb.trajectories[s].values for s, sp in zip(cb.sentences, cb.splits)
                            if sp == "train"]) / cb.scale
    np.testing.assert_allclose(x.std(0), train.std(0), rtol=1e-6)
    # low-pass: neighbouring frames strongly correlated, unlike white noise
    assert np.mean([np.corrcoef(x[1:, k], x[:-1, k])[0, 1] for k in range(x.shape[1])]) > 0.8
    # phone centres on frames 2, 7, 12, 17 (0.08, 0.28, 0.48, 0.68 s at 25 fps)
    segs = [Segment(0.0, 0.16, "SIL"), Segment(0.16, 0.40, "AA"), Segment(0.40, 0.56, "M"),
            Segment(0.56, 0.80, "SIL")]
    mid = cb.means.shape[1] // 2
    target = cb.means[cb.index("AA"), mid] * cb.scale
    m_target = cb.means[cb.index("M"), mid] * cb.scale
    v = viseme_baseline(cb, segs, 25.0)
    assert v.shape == (20, len(cb.scale))
    np.testing.assert_allclose(v[7], target, atol=1e-9)
    np.testing.assert_allclose(v[12], m_target, atol=1e-9)
    np.testing.assert_allclose(v[9], 0.6 * target + 0.4 * m_target, atol=1e-9)   # linear
    np.testing.assert_allclose(v[0], v[2])                                         # held
    one = dominance_baseline(cb, [Segment(0.0, 0.5, "AA")], 25.0)
    np.testing.assert_allclose(one, np.tile(target, (len(one), 1)))
    d = dominance_baseline(cb, segs, 25.0)
    assert np.all(np.isfinite(d)) and d.shape == v.shape


@pytestmark_sample
def test_evaluation_table_has_the_baselines_and_synthesis_beats_random(sample, capsys):
    from workbench.cli import main

    d, cb = sample
    ev = evaluate_project(d)
    for row in ("random", "viseme", "dominance", "N=1", "N=3", "N=5", "original, smoothed",
                "original"):
        assert row in ev.rows and row in ev.table()
    for n in (1, 3, 5):
        for m in ("rmse", "r", "lm", "dtw"):
            assert ev.beats(f"N={n}", "random", m), (n, m, ev.table())
    assert ev.rows["original"]["rmse"] == 0 and ev.rows["original"]["lm"] == 0
    assert 0 < ev.rows["original"]["lm_truth"] < ev.rows["N=3"]["lm_truth"]
    assert ev.rows["N=3"]["r_p1"] > 0.6
    assert ev.rows["N=3"]["var"] < ev.rows["original"]["var"] == pytest.approx(1)
    assert ev.sentences == [s for s, sp in zip(cb.sentences, cb.splits) if sp == "test"]
    assert main(["eval", str(d), "--json", "-q", "--n", "1", "3"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["rows"]) == {"random", "viseme", "dominance", "N=1", "N=3", "search",
                                "linear", "original, smoothed", "floor", "original"}
    for key in ("r_open", "open_err", "lip_shape"):          # the mouth's measures, by name
        assert all(isinstance(r[key], float) for r in out["rows"].values())
    assert out["rows"]["floor"]["r_open"] > out["rows"]["N=3"]["r_open"] > \
        out["rows"]["random"]["r_open"]
    assert main(["eval", str(d), "-q"]) == 0
    text = capsys.readouterr().out
    assert "dominance" in text and "N=5" in text and "RMSE" in text


@pytestmark_sample
def test_held_out_sentences_in_the_codebook_are_refused(sample):
    from core.model import FaceModel

    d, cb = sample
    sid = [s for s, sp in zip(cb.sentences, cb.splits) if sp == "test"][0]
    o = cb.observations
    leaked_sentence = o.sentence.copy()
    leaked_sentence[0] = sid
    leaky = dataclasses.replace(cb, observations=dataclasses.replace(o, sentence=leaked_sentence))
    with pytest.raises(EvaluationError, match="held-out"):
        evaluate(leaky, FaceModel.load(d / "model.npz"))
    with pytest.raises(EvaluationError, match="no held-out"):
        evaluate(dataclasses.replace(cb, splits=["train"] * len(cb.splits)),
                 FaceModel.load(d / "model.npz"))


def test_length_mismatches_are_one_note_not_one_per_sentence():
    from core.synthesis.evaluation import _length_note

    note = _length_note({"b2": (75, 74), "a1": (75, 74), "c3": (80, 82)}, 39)
    assert note.startswith("3 of 39 held-out sentences:")
    assert "differ by -1, +2 frames" in note
    assert "e.g. a1: 75 original frames, synthesis 74" in note
