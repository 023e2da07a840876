"""Synthesis (Section 4): Eq. 5, warping, blending, smoothing, fallbacks, rendering, the CLI."""
import json

import numpy as np
import pytest
from scipy.interpolate import make_smoothing_spline

from core.speech import Alignment, Segment, festival_available
from core.synthesis import (Codebook, Observations, SynthError, Trajectory, build_codebook,
                            context_similarity, gcv_lambda, join_velocity_jumps, smooth_trajectory,
                            synthesize_parameters)

pytestmark = pytest.mark.skipif(not festival_available(), reason="Festival (kal) not installed")

# ----------------------------------------------------------------------------- a tiny codebook
PH = ["AA", "B", "M", "SIL"]
S = np.array([[1.0, 0.2, 0.3, 0.1],
              [0.2, 1.0, 0.8, 0.4],
              [0.3, 0.8, 1.0, 0.5],
              [0.1, 0.4, 0.5, 1.0]])


def tiny_codebook(values=None):
    """Three observations of AA, each in its own sentence; contexts stored two deep.

    j0: (B, SIL) _ (M, AA)    j1: (M, B) _ (SIL, SIL)    j2: (SIL, SIL) _ (B, M)
    Trajectories are constant [1, 10], [2, 20], [4, 40] (or ``values(t)``).
    """
    t = np.arange(26) / 25.0
    consts = [np.array([1.0, 10.0]), np.array([2.0, 20.0]), np.array([4.0, 40.0])]
    ids = ["a", "b", "c"]
    trajs = {s: Trajectory(t, np.tile(c, (len(t), 1)) if values is None else values(t))
             for s, c in zip(ids, consts)}
    obs = Observations(
        phone=np.array(["AA"] * 3), sentence=np.array(ids), token=np.array([2, 2, 2]),
        start=np.full(3, 0.2), end=np.full(3, 0.6),
        left=np.array([["B", "SIL"], ["M", "B"], ["SIL", "SIL"]]),
        right=np.array([["M", "AA"], ["SIL", "SIL"], ["B", "M"]]),
        samples=np.zeros((3, 5, 2)), area=np.zeros(3))
    al = Alignment((Segment(0.0, 0.2, "SIL"), Segment(0.2, 0.6, "AA"), Segment(0.6, 1.0, "SIL")))
    return Codebook(ids, ["train"] * 3, trajs, {s: np.zeros((26, 4)) for s in ids},
                    {s: al for s in ids}, 1, np.ones(2), obs, PH, np.zeros((4, 5, 2)),
                    np.ones(4), np.full(2, 0.5), np.zeros((4, 4)), S, 1.0)


TARGET = [Segment(0.0, 0.2, "M"), Segment(0.2, 0.4, "B"), Segment(0.4, 0.6, "AA"),
          Segment(0.6, 0.8, "B"), Segment(0.8, 1.0, "M")]


def test_eq5_on_hand_made_contexts():
    L = np.array([[1, 3], [2, 1], [3, 3]])       # indices into PH
    R = np.array([[2, 0], [3, 3], [1, 2]])
    # C = 1, target B _ B: (S[B,B] + S[M,B]) / 2 = .9, (S[M,B] + S[SIL,B]) / 2 = .6, (.4 + 1) / 2
    np.testing.assert_allclose(context_similarity(S, L[:, :1], R[:, :1], [1], [1]), [.9, .6, .7])
    # C = 2, target (B, M) _ (B, M): the second neighbours weigh 1/3
    np.testing.assert_allclose(context_similarity(S, L, R, [1, 2], [1, 2]),
                               [.9 + (.5 + .3) / 3, .6 + (.8 + .5) / 3, .7 + (.5 + 1) / 3])
    # a phone outside S counts as similarity 0: only the right halves S[r, B] / 2 remain
    np.testing.assert_allclose(context_similarity(S, L[:, :1], R[:, :1], [-1], [1]),
                               [.4, .2, .5])


@pytest.mark.parametrize("C, first, weights, value", [
    (1, ("a", "c"), (0.9 / 1.6, 0.7 / 1.6), 0.9 / 1.6 * 1 + 0.7 / 1.6 * 4),
    (2, ("c", "a"), (1.2 / (1.2 + 3.5 / 3), (3.5 / 3) / (1.2 + 3.5 / 3)),
     (1.2 * 4 + 3.5 / 3 * 1) / (1.2 + 3.5 / 3))])
def test_selection_and_blend_on_the_tiny_codebook(C, first, weights, value):
    cb = tiny_codebook()
    res = synthesize_parameters(cb, TARGET, n_best=2, context=C, smoothing=None, clamp_sd=None)
    aa = res.choices[2]
    assert aa.target == aa.used == "AA"
    assert tuple(e.sentence for e in aa.examples) == first
    np.testing.assert_allclose([e.weight for e in aa.examples], weights)
    f0, f1 = aa.frames
    assert (f0, f1) == (10, 15)
    np.testing.assert_allclose(res.unsmoothed[f0:f1, 0], value)
    np.testing.assert_allclose(res.unsmoothed[f0:f1, 1], 10 * value)
    # B and M have no observation: the most similar phoneme by S that has one (AA), noted
    assert res.choices[1].used == "AA" and any("B has no observation" in n for n in res.notes)


def test_sub_trajectories_are_warped_linearly_to_the_target_duration():
    cb = tiny_codebook(values=lambda t: np.stack([t, -t], axis=1))
    res = synthesize_parameters(cb, TARGET, n_best=1, smoothing=None, clamp_sd=None)
    f0, f1 = res.choices[2].frames
    t = res.times[f0:f1]
    # target [0.4, 0.6) read from the observation's [0.2, 0.6]: twice as fast
    np.testing.assert_allclose(res.unsmoothed[f0:f1, 0], 0.2 + (t - 0.4) / 0.2 * 0.4, atol=1e-9)


def test_bad_options_are_refused():
    cb = tiny_codebook()
    with pytest.raises(SynthError):
        synthesize_parameters(cb, [], n_best=1)
    with pytest.raises(SynthError):
        synthesize_parameters(cb, TARGET, n_best=0)
    with pytest.raises(SynthError):
        synthesize_parameters(cb, TARGET, smoothing="lots")


# ----------------------------------------------------------------------------- smoothing
def test_gcv_lambda_is_scipys_and_the_fit_is_make_smoothing_spline():
    import scipy.interpolate._bsplines as bs

    rng = np.random.default_rng(3)
    x = np.arange(60.0)
    Y = np.stack([np.sin(x / 5) + 0.1 * rng.normal(size=60),
                  np.cumsum(rng.normal(size=60))], axis=1)
    lam = gcv_lambda(Y)
    for k in range(2):
        # scipy's own GCV search (lam=None) over (0, n) finds the same minimum
        found = bs._compute_optimal_gcv_parameter
        seen = []
        bs._compute_optimal_gcv_parameter = lambda *a: seen.append(found(*a)) or seen[-1]
        try:
            make_smoothing_spline(x, Y[:, k])
        finally:
            bs._compute_optimal_gcv_parameter = found
        assert lam[k] == pytest.approx(seen[0], rel=0.05)
    fit, used = smooth_trajectory(Y, "gcv")
    for k in range(2):
        np.testing.assert_allclose(fit[:, k], make_smoothing_spline(x, Y[:, k], lam=used[k])(x),
                                   atol=1e-9)
    assert smooth_trajectory(Y, None)[1] is None


# ----------------------------------------------------------------------------- on a sample
@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    from core.sample import build_sample

    d = tmp_path_factory.mktemp("synth") / "proj"
    build_sample(d, seed=0, limit=8, n_annotated=10, workers=2)
    cb = build_codebook(d)
    cb.save(d / "codebook.npz")
    return d, cb


def _held_out(cb):
    return [s for s, sp in zip(cb.sentences, cb.splits) if sp == "test"][0]


def test_held_out_synthesis_follows_the_original(sample):
    _, cb = sample
    sid = _held_out(cb)
    assert sid not in set(cb.observations.sentence)
    res = synthesize_parameters(cb, cb.alignments[sid], n_best=3, exclude_sentences=(sid,))
    orig = cb.trajectories[sid].values
    m = min(len(orig), len(res))
    assert abs(len(orig) - len(res)) <= 1
    r = np.corrcoef(res.params[:m, 0], orig[:m, 0])[0, 1]
    assert r > 0.6
    rmse = np.sqrt((((res.params[:m] - orig[:m]) / cb.scale) ** 2).mean())
    assert rmse < 0.6          # sd units; random movement with the training sd gives ~0.75


def test_durations_are_kept_to_a_frame(sample):
    _, cb = sample
    rng = np.random.default_rng(0)
    phones = [p for p in cb.phonemes if p != "SIL"]
    for trial in range(5):
        d = rng.uniform(0.03, 0.25, 12)
        ends = np.cumsum(d)
        segs = [Segment(float(a), float(b), str(rng.choice(phones)))
                for a, b in zip(np.r_[0.0, ends[:-1]], ends)]
        for fps in (25.0, 30.0):
            res = synthesize_parameters(cb, segs, fps=fps)
            assert len(res) == round(ends[-1] * fps) == len(res.params) == len(res.unsmoothed)
            for i, (seg, c) in enumerate(zip(segs, res.choices)):
                # frames at k / fps inside [start, end); the last phone also loses the rounding
                tol = 1.0 if i < len(segs) - 1 else 1.5
                assert abs((c.frames[1] - c.frames[0]) - seg.duration * fps) <= tol
            assert res.choices[-1].frames[1] == len(res)
            assert res.times[1] - res.times[0] == pytest.approx(1 / fps)


def test_smoothing_reduces_join_velocity_jumps(sample):
    _, cb = sample
    sid = _held_out(cb)
    res = synthesize_parameters(cb, cb.alignments[sid], n_best=3)
    x, u = res.params / cb.scale, res.unsmoothed / cb.scale
    assert len(res.joins) > 10
    smoothed = join_velocity_jumps(x, res.joins).mean()
    raw = join_velocity_jumps(u, res.joins).mean()
    assert smoothed < 0.8 * raw
    heavy = synthesize_parameters(cb, cb.alignments[sid], n_best=3, smoothing=20.0)
    assert join_velocity_jumps(heavy.params / cb.scale, res.joins).mean() < smoothed
    off = synthesize_parameters(cb, cb.alignments[sid], n_best=3, smoothing="off")
    np.testing.assert_array_equal(off.params, off.unsmoothed)
    assert off.lam is None and res.lam is not None and len(res.lam) == len(cb.scale)


def test_missing_phoneme_falls_back_and_is_noted(sample):
    _, cb = sample
    assert "CH" in cb.missing            # 7 training sentences: no /tS/
    segs = [Segment(0.0, 0.1, "SIL"), Segment(0.1, 0.25, "CH"), Segment(0.25, 0.4, "IY"),
            Segment(0.4, 0.5, "SIL")]
    res = synthesize_parameters(cb, segs)
    assert res.choices[1].target == "CH" and res.choices[1].used in ("SH", "JH", "ZH")
    assert res.choices[1].examples
    assert all(e.sentence in cb.sentences for e in res.choices[1].examples)
    assert any(n.startswith("CH has no observation") for n in res.notes)
    # a phoneme whose only sentence is excluded falls back to its most similar by S
    o = cb.observations
    for ph in cb.phonemes:
        sents = set(o.sentence[o.phone == ph])
        if len(sents) == 1 and ph != "SIL":
            break
    segs[2] = Segment(0.25, 0.4, ph)
    res = synthesize_parameters(cb, segs, exclude_sentences=tuple(sents))
    ranked = [q for q, _ in cb.most_similar(ph, len(cb.phonemes))]
    expected = next(q for q in ranked if set(o.sentence[o.phone == q]) - sents)
    assert res.choices[2].used == expected != ph
    assert not any(e.sentence in sents for c in res.choices for e in c.examples)
    assert any(n.startswith(f"{ph} has no observation outside the excluded") for n in res.notes)


def test_mp4_reads_back_with_audio_and_the_frame_count(sample, tmp_path):
    from core.media import probe, read_audio
    from core.model import FaceModel
    from core.shape import Similarity
    from core.synthesis import render_frames, render_video, write_trajectory_csv

    d, cb = sample
    model = FaceModel.load(d / "model.npz")
    sid = _held_out(cb)
    res = synthesize_parameters(cb, cb.alignments[sid])
    video = d / "talker" / f"{sid}.mp4"
    info = render_video(model, res, tmp_path / "out.mp4", audio=video, size=(256, 256))
    back = probe(tmp_path / "out.mp4")
    assert back.n_frames == len(res) == info.n_frames and back.has_audio
    assert (back.width, back.height) == (256, 256)
    audio, rate = read_audio(tmp_path / "out.mp4")
    assert abs(len(audio) / rate - cb.alignments[sid].duration) < 0.05
    # composited into the talker's own video; frames are model.render's
    frames = list(render_frames(model, res.params[:5], n_shape=res.n_shape, pose=res.pose,
                                background=video))
    k = res.n_shape
    pose = Similarity.from_params(res.pose)
    from core.media import VideoReader
    with VideoReader(video) as reader:
        for i, f in enumerate(frames):
            ref = model.render(pose, res.params[i, :k], res.params[i, k:],
                               background=reader.frame(i))
            assert np.abs(f.astype(int) - ref).max() <= 1
    write_trajectory_csv(tmp_path / "t.csv", res)
    rows = (tmp_path / "t.csv").read_text().splitlines()
    assert len(rows) == len(res) + 1 and rows[0].startswith("frame,time,p1,")


def test_workbench_synth_text_end_to_end(sample, tmp_path, capsys):
    from core.media import probe
    from workbench.cli import main

    d, _ = sample
    out = tmp_path / "hello.mp4"
    assert main(["synth", str(d), "--text", "Check the cheap chair.", "-o", str(out), "-q",
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    info = probe(out)
    assert info.has_audio and info.n_frames == summary["frames"] > 20
    assert abs(info.n_frames / 25.0 - info.audio_duration) < 0.06
    assert any("CH has no observation" in n for n in summary["notes"])
    assert main(["synth", str(d), "--text", "Check.", "-o", str(tmp_path / "b.mp4"), "-q",
                 "--n", "1", "--smoothing", "off"]) == 0
    text = capsys.readouterr().out
    assert "note: CH has no observation" in text and "wrote" in text
    assert main(["synth", str(d), "--transcript", "hello", "-o", str(tmp_path / "c.mp4")]) == 2


def test_workbench_synth_into_a_background(sample, tmp_path, capsys):
    from core.media import VideoReader, probe
    from workbench.cli import main

    d, cb = sample
    sid = _held_out(cb)
    bg_video = d / "talker" / f"{sid}.mp4"
    out = tmp_path / "into.mp4"
    assert main(["synth", str(d), "--text", "Bring the blue mop.", "-o", str(out), "-q",
                 "--background", str(bg_video), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["background"] == str(bg_video)
    with VideoReader(out) as r, VideoReader(bg_video) as b:
        assert (r.info.width, r.info.height) == (b.info.width, b.info.height)
        n_bg = len(b)
        for i in (0, len(r) - 1):
            f, g = r.frame(i).astype(int), b.frame(min(i, n_bg - 1)).astype(int)
            # the top rows (above the head) are the background video's, the face is new
            assert np.abs(f[:12] - g[:12]).mean() < 2.5, np.abs(f[:12] - g[:12]).mean()
            assert np.abs(f[100:180, 90:170] - g[100:180, 90:170]).mean() > 2 * np.abs(
                f[:12] - g[:12]).mean()
    # a still image as the background: the same size, its pixels outside the face
    img = np.zeros((200, 300, 3), np.uint8)
    img[:, :, 2] = 200
    from PIL import Image
    Image.fromarray(img).save(tmp_path / "blue.png")
    assert main(["synth", str(d), "--text", "Mop.", "-o", str(tmp_path / "s.mp4"), "-q",
                 "--background", str(tmp_path / "blue.png")]) == 0
    info = probe(tmp_path / "s.mp4")
    assert (info.width, info.height) == (300, 200)
    with VideoReader(tmp_path / "s.mp4") as r:
        corner = r.frame(0)[:20, -20:].astype(int)
    assert abs(corner[..., 2].mean() - 200) < 8 and corner[..., 0].mean() < 10
    # a file that is neither: one line naming it
    (tmp_path / "junk.mp4").write_bytes(b"not a video")
    capsys.readouterr()
    assert main(["synth", str(d), "--text", "Mop.", "-o", str(tmp_path / "j.mp4"), "-q",
                 "--background", str(tmp_path / "junk.mp4")]) == 2
    err = capsys.readouterr().err
    assert "junk.mp4" in err and "Traceback" not in err
