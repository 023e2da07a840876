import json
import math
import shutil

import numpy as np
import pytest

from core.media import Cancelled
from core.speech import PHONES, festival_available
from core.synthesis import (Codebook, CodebookError, build_codebook, context_weights,
                            default_gamma, eq3_distances, eq4_similarities, observation_areas,
                            parameter_weights, truth_landmarks)


# ----------------------------------------------------------------------------- Eq. 3-4 by hand
def test_eq3_and_eq4_on_a_hand_worked_example():
    # Three phonemes, K = 2 parameters, N = 2 samples; rows are samples, columns parameters.
    P = np.array([[[1.0, 0.0], [1.0, 0.0]],     # a
                  [[0.0, 2.0], [1.0, 2.0]],     # b
                  [[2.0, 0.0], [2.0, 0.0]]])    # c
    v = np.array([1.0, 0.5, 2.0])
    w = np.array([0.5, 0.25])
    # v_i P^i w_m:  a -> [[0.5, 0], [0.5, 0]];  b -> [[0, 0.25], [0.25, 0.25]];
    #               c -> [[2, 0], [2, 0]]
    # D_ab = 0.5^2 + 0.25^2 + 0.25^2 + 0.25^2           = 0.4375
    # D_ac = 1.5^2 + 0 + 1.5^2 + 0                       = 4.5
    # D_bc = 2^2 + 0.25^2 + 1.75^2 + 0.25^2              = 7.1875
    D = eq3_distances(P, v, w)
    np.testing.assert_allclose(D, [[0, 0.4375, 4.5], [0.4375, 0, 7.1875], [4.5, 7.1875, 0]],
                               atol=1e-12)
    # off-diagonal values sorted: .4375 .4375 4.5 4.5 7.1875 7.1875 -> median 4.5,
    # gamma = ln 2 / 4.5, so S_ac = 0.5 and S_ab = 2^(-0.4375 / 4.5) = 0.93483...
    g = default_gamma(D)
    assert g == pytest.approx(math.log(2) / 4.5)
    S = eq4_similarities(D, g)
    assert S[0, 2] == pytest.approx(0.5)
    assert S[0, 1] == pytest.approx(2 ** (-0.4375 / 4.5)) == pytest.approx(0.934831, abs=1e-6)
    assert S[1, 2] == pytest.approx(2 ** (-7.1875 / 4.5))
    np.testing.assert_allclose(np.diag(S), 1.0)
    np.testing.assert_allclose(S, S.T)


def test_v_separates_equal_means_with_unequal_variances():
    P = np.ones((2, 5, 2))
    w = np.array([0.6, 0.4])
    assert eq3_distances(P, np.ones(2), w)[0, 1] == 0.0
    # (v_i - v_j)^2 * sum_n sum_m (P w)^2 = 0.25 * 5 * (0.36 + 0.16) = 0.65
    assert eq3_distances(P, np.array([1.0, 1.5]), w)[0, 1] == pytest.approx(0.65)


def test_w_is_the_eigenvalue_share_split_by_shape_weight():
    # shape eigenvalues 3, 1 (shares .75 .25), appearance 6, 2 (shares .75 .25)
    np.testing.assert_allclose(parameter_weights([3, 1], [6, 2], 0.5), [0.375, 0.125, 0.375, 0.125])
    np.testing.assert_allclose(parameter_weights([3, 1], [6, 2], 0.75),
                               [0.5625, 0.1875, 0.1875, 0.0625])
    np.testing.assert_allclose(parameter_weights([3, 1], [6, 2], 1.0), [0.75, 0.25, 0, 0])
    with pytest.raises(CodebookError):
        parameter_weights([1], [1], 1.5)


def test_area_is_the_trapezoid_integral_of_the_weighted_absolute_deviation():
    obs = np.array([[[1.0, 5.0], [2.0, 5.0], [1.0, 5.0]],
                    [[0.0, 0.0], [0.0, 0.0], [-4.0, 0.0]]])
    mean = np.zeros((3, 2))
    # w = (1, 0): deviations per sample (1, 2, 1) -> 0.5 * (0.5 + 2 + 0.5) = 1.5;
    #             (0, 0, 4) -> 0.5 * (0.5 * 4) = 1.0
    np.testing.assert_allclose(observation_areas(obs, mean, [1.0, 0.0]), [1.5, 1.0])
    # w = (0.5, 0.1): the second parameter adds 0.1 * 5 over the whole unit interval
    np.testing.assert_allclose(observation_areas(obs, mean, [0.5, 0.1]), [1.25, 0.5])


def test_v_is_the_area_variance_normalised_to_mean_one():
    # A: areas 0, 0, 0, 3 (variance 1.6875); B: 1, 1.2, 0.8, 1 (variance 0.02)
    v, few = context_weights([np.array([0, 0, 0, 3.0]), np.array([1, 1.2, 0.8, 1.0])])
    np.testing.assert_allclose(v, np.array([1.6875, 0.02]) / 0.85375)
    assert v.mean() == pytest.approx(1.0) and few == []
    # fewer than 3 observations: the median of the others, and reported
    v, few = context_weights([np.array([0, 0, 0, 3.0]), np.array([1.0, 2.0]),
                              np.array([1, 1.2, 0.8, 1.0])])
    assert few == [1] and v[1] == pytest.approx((v[0] + v[2]) / 2)
    np.testing.assert_allclose(context_weights([np.arange(4.0)] * 2, "none")[0], 1.0)
    v_sd, _ = context_weights([np.array([0, 0, 0, 3.0]), np.array([1, 1.2, 0.8, 1.0])], "sd")
    assert v_sd[0] / v_sd[1] == pytest.approx(math.sqrt(1.6875 / 0.02))
    with pytest.raises(CodebookError):
        context_weights([], "mean")


def test_more_context_variation_gives_larger_v():
    rng = np.random.default_rng(3)
    w = parameter_weights([2.0, 1.0], [1.0], 0.5)
    areas = []
    for spread in (1.0, 0.2):  # phoneme A strongly modified by context, B hardly at all
        base = np.linspace(0, 1, 5)[:, None] * np.array([1.0, -1.0, 0.5])
        obs = base + spread * rng.normal(size=(60, 1, 3)) * np.linspace(0.5, 1.5, 5)[:, None]
        areas.append(observation_areas(obs, obs.mean(axis=0), w))
    v, _ = context_weights(areas)
    assert v[0] > 5 * v[1]


# ----------------------------------------------------------------------------- sample project
needs_festival = pytest.mark.skipif(not festival_available(), reason="Festival is not installed")


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    from core.sample import build_sample

    d = tmp_path_factory.mktemp("cb") / "proj"
    build_sample(d, seed=0, limit=6, n_annotated=10, workers=2)
    return d


@pytest.fixture(scope="module")
def codebook(project):
    calls = []

    def source(project_dir, sentence):
        calls.append(sentence["id"])
        return truth_landmarks(project_dir, sentence)

    assert not (project / "model.npz").exists()
    cb = build_codebook(project, landmarks_source=source)
    cb.calls = calls
    return cb


@needs_festival
def test_codebook_trains_the_model_and_projects_every_frame(project, codebook):
    from core.media import VideoReader
    from core.model import FaceModel

    manifest = json.loads((project / "project.json").read_text())
    sentences = manifest["sources"][0]["sentences"]
    assert (project / "model.npz").exists() and any("model trained" in n for n in codebook.notes)
    assert codebook.calls == [s["id"] for s in sentences]  # the landmarks hook was used
    assert codebook.sentences == [s["id"] for s in sentences]
    assert codebook.splits.count("test") >= 1
    model = FaceModel.load(project / "model.npz")
    s = sentences[1]
    tr = codebook.trajectories[s["id"]]
    assert len(tr) == s["n_frames"] and tr.dim == model.shape.n_modes + model.appearance.n_modes
    lm = truth_landmarks(project, s)
    with VideoReader(project / s["video"]) as reader:
        _, p, q = model.project(reader.frame(7), lm[7])
    np.testing.assert_allclose(tr.values[7], np.r_[p, q], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(tr(tr.times), tr.values, atol=1e-12)  # Hermite through frames
    np.testing.assert_allclose(codebook.scale, np.r_[model.shape.pca.sd, model.appearance.pca.sd])


@needs_festival
def test_observations_are_the_training_phones_with_context(codebook):
    o = codebook.observations
    train = [s for s, sp in zip(codebook.sentences, codebook.splits) if sp == "train"]
    assert set(o.sentence) == set(train)
    assert len(o) == sum(len(codebook.alignments[s].phones) for s in train)
    i = int(np.flatnonzero((o.token > 2))[0])
    sid, k = o.sentence[i], o.token[i]
    phones = [g.phone for g in codebook.alignments[sid].phones]
    assert o.phone[i] == phones[k] and list(o.left[i][:2]) == [phones[k - 1], phones[k - 2]]
    first = [g.phone for g in codebook.alignments[o.sentence[0]].phones]
    assert o.token[0] == 0 and list(o.right[0]) == first[1:4]
    assert (o.left[o.token == 0] == "SIL").all()  # silence beyond the sentence
    tr = codebook.trajectories[sid]
    n = codebook.settings["n_samples"]
    speech = codebook.speech                  # the samples are of the speech part
    np.testing.assert_allclose(o.samples[i], speech.speech_part(tr.sample(o.start[i], o.end[i],
                                                                          n)) / codebook.scale)
    j = codebook.index(o.phone[i])
    np.testing.assert_allclose(codebook.means[j], o.samples[o.phone == o.phone[i]].mean(axis=0))


@needs_festival
def test_similarity_matrix_and_missing_phonemes(codebook):
    cb = codebook
    assert cb.missing and set(cb.missing) | set(cb.phonemes) == set(PHONES)
    assert not set(cb.missing) & set(cb.observations.phone)
    assert any(n.startswith("no observation") and cb.missing[0] in n for n in cb.notes)
    with pytest.raises(KeyError, match="no observation"):
        cb.most_similar(cb.missing[0])
    S = cb.S
    assert S.shape == (len(cb.phonemes),) * 2
    np.testing.assert_allclose(S, S.T)
    np.testing.assert_allclose(np.diag(S), 1.0)
    assert ((S > 0) & (S <= 1)).all()
    assert np.median(S[~np.eye(len(S), dtype=bool)]) == pytest.approx(0.5, abs=1e-3)
    assert cb.v.mean() == pytest.approx(1.0) and cb.w.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(cb.D, eq3_distances(cb.means, cb.v, cb.w))
    top = cb.most_similar(cb.phonemes[0], k=3)
    assert len(top) == 3 and top[0][1] >= top[1][1] >= top[2][1]
    assert cb.phonemes[0] not in [p for p, _ in top]
    row = cb.table(3)[0]
    assert row["phone"] == cb.phonemes[0] and len(row["ranks"]) == 3 and "ipa" in row


@needs_festival
def test_save_load_round_trip(codebook, tmp_path):
    path = tmp_path / "codebook.npz"
    codebook.save(path)
    back = Codebook.load(path)
    for name in ("sentences", "splits", "phonemes", "missing", "notes", "settings", "n_shape"):
        assert getattr(back, name) == getattr(codebook, name)
    for name in ("scale", "means", "v", "w", "D", "S"):
        np.testing.assert_array_equal(getattr(back, name), getattr(codebook, name))
    assert back.gamma == codebook.gamma
    for f in ("phone", "sentence", "token", "start", "end", "left", "right", "samples", "area"):
        np.testing.assert_array_equal(getattr(back.observations, f),
                                      getattr(codebook.observations, f))
    for s in codebook.sentences:
        np.testing.assert_array_equal(back.trajectories[s].values, codebook.trajectories[s].values)
        np.testing.assert_array_equal(back.poses[s], codebook.poses[s])
        assert back.alignments[s] == codebook.alignments[s]
    t = np.linspace(0, 1, 7)
    s0 = codebook.sentences[0]
    np.testing.assert_allclose(back.trajectories[s0](t), codebook.trajectories[s0](t))
    assert back.table() == codebook.table()
    with np.load(path, allow_pickle=False) as z:  # readable without pickle
        assert int(z["format_version"]) == 1
    np.savez(tmp_path / "other.npz", x=np.zeros(1))
    with pytest.raises(CodebookError, match="not a synthesis codebook"):
        Codebook.load(tmp_path / "other.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(CodebookError, match="unreadable"):
        Codebook.load(tmp_path / "junk.npz")


@needs_festival
def test_settings_gamma_and_a_mouth_only_model(project, codebook, tmp_path):
    from core.model import FaceModel
    from core.shape import get_scheme, load_annotated_folder

    cb = build_codebook(project, gamma=0.25, n_samples=3, shape_weight=0.8)
    assert cb.gamma == 0.25 and cb.means.shape[1] == 3
    np.testing.assert_allclose(cb.S, np.exp(-0.25 * cb.D))
    assert cb.w[:cb.n_shape].sum() == pytest.approx(0.8)
    assert cb.settings["model_sha256"] == codebook.settings["model_sha256"]
    # a model.npz on the mouth38 scheme: the iBUG-68 truth is converted to it
    other = tmp_path / "proj"
    shutil.copytree(project, other, ignore=shutil.ignore_patterns("model.npz", "codebook.npz"))
    data = load_annotated_folder(other / "annotated", get_scheme("mouth38"))
    FaceModel.train(data.images, data.shapes, scheme=data.scheme).save(other / "model.npz")
    mouth = build_codebook(other)
    assert mouth.provenance["model_summary"]["n_points"] == 38
    assert not any("model trained" in n for n in mouth.notes)
    with pytest.raises(Cancelled):
        build_codebook(other, cancel=lambda: True)
    with pytest.raises(CodebookError, match="n_samples"):
        build_codebook(other, n_samples=1)
    with pytest.raises(CodebookError, match="project.json"):
        build_codebook(tmp_path)


@needs_festival
def test_cli_builds_saves_and_prints_the_table(project, codebook, capsys):
    from workbench.cli import main

    assert main(["codebook", str(project), "-q"]) == 0
    out = capsys.readouterr().out
    assert (project / "codebook.npz").exists()
    assert "rank 1" in out and "rank 3" in out and "note: no observation" in out
    ph = codebook.phonemes[0]
    row = next(line for line in out.splitlines() if line.startswith(f"{ph} "))
    best, score = codebook.most_similar(ph, 1)[0]
    assert best in row and f"{score:.3f}" in row
    assert main(["codebook", str(project), "--json", "-q", "--samples", "4"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["settings"]["n_samples"] == 4 and info["missing"] == codebook.missing
    assert len(info["table"]) == len(codebook.phonemes)
    assert main(["codebook", str(project / "nowhere"), "-q"]) == 2
    assert "project.json" in capsys.readouterr().err
