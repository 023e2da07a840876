"""Issue 22: only the region speech moves is replaced, the recording's own pixels elsewhere;
recorded mouth samples give the detail; the seam carries the recording's colour."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from core.synthesis import Codebook
from core.synthesis.evaluation import landmark_track
from core.synthesis.mouth_region import speech_region
from core.synthesis.mouth_render import RegionCompositor, check_renderer
from core.synthesis.mouth_samples import load_samples, select_samples
from core.synthesis.render import render_frames
from core.synthesis.sources import synthesis_inputs


@pytest.fixture(scope="module")
def talker(sample_store):
    inp = synthesis_inputs(sample_store)
    return sample_store, Codebook.load(sample_store / "codebook.npz"), inp.model


def _ref_points(model, idx):
    return model.reference_points[list(idx)]


def _inside(mask, pts):
    p = np.round(pts).astype(int)
    return mask[p[:, 1], p[:, 0]]


def test_the_region_lies_on_the_mouth_and_jaw_not_the_eyes(talker):
    _, cb, model = talker
    reg = speech_region(model, cb)
    assert 0.05 < reg.fraction < 0.6
    assert _inside(reg.mask, _ref_points(model, range(60, 68))).all()      # inner lips
    assert _inside(reg.mask, _ref_points(model, range(48, 60))).mean() >= 0.9
    assert not _inside(reg.mask, _ref_points(model, range(36, 48))).any()  # eyes
    assert not _inside(reg.mask, _ref_points(model, range(17, 27))).any()  # brows
    a = reg.alpha(3.0)
    assert a.max() == pytest.approx(1.0) and a[~reg.mesh].max() == 0.0
    # the blend weight is 0 on the mesh's own border (the warp's rim is never shown)
    border = reg.mesh & ~cv2.erode(reg.mesh.astype(np.uint8), np.ones((3, 3), np.uint8)
                                   ).astype(bool)
    assert a[border].max() == 0.0


def _own_frame(store, cb, model, sid, i):
    from core.media.video import VideoReader
    from core.synthesis.sources import sentence_video

    with VideoReader(sentence_video(store, sid)) as r:
        frame = r.frame(i)
    x = np.asarray(cb.trajectories[sid].values, float)[i]
    P = np.asarray(cb.poses[sid], float)[i]
    return frame, x, P


@pytest.mark.parametrize("renderer", ["mouth-model", "mouth"])
def test_outside_the_region_the_recording_is_untouched(talker, renderer):
    store, cb, model = talker
    sid = next(s for s, sp in zip(cb.sentences, cb.splits) if sp == "test")
    frame, x, P = _own_frame(store, cb, model, sid, 10)
    smp = load_samples(store, cb, model, select_samples(cb, x[None], exclude=(sid,)))
    out = next(render_frames(model, x[None], n_shape=cb.n_shape, pose=P[None],
                             background=[frame], feather=3.0, renderer=renderer,
                             region=speech_region(model, cb), samples=smp))
    changed = (out != frame).any(2)
    assert changed.any()
    # every changed pixel is inside the region warped onto the frame's own landmarks
    comp = RegionCompositor(model, speech_region(model, cb))
    pts = landmark_track(model, x[None, :cb.n_shape], P[None])[0]
    w, m = model.appearance.warp.from_base(comp._alpha, pts, frame.shape[:2])
    a = w * m
    assert not changed[a == 0].any()
    np.testing.assert_array_equal(out[a == 0], frame[a == 0])
    # the eyes are the recording's own
    eyes = pts[36:48]
    y0, x0 = np.floor(eyes.min(0)[::-1]).astype(int)
    y1, x1 = np.ceil(eyes.max(0)[::-1]).astype(int)
    np.testing.assert_array_equal(out[y0:y1, x0:x1], frame[y0:y1, x0:x1])
    # and the re-synthesised mouth is close to the recorded one
    my0, mx0 = np.floor(pts[48:68].min(0)[::-1]).astype(int)
    my1, mx1 = np.ceil(pts[48:68].max(0)[::-1]).astype(int)
    err = np.abs(out[my0:my1, mx0:mx1].astype(float) - frame[my0:my1, mx0:mx1]).mean()
    assert err < 12


def test_the_region_takes_the_recordings_colour_at_its_edge(talker):
    """A recording 20 levels brighter than the model: the region is drawn 20 levels brighter
    too (the membrane), so no step at its edge; without it the step is the full 20."""
    _, cb, model = talker
    x = np.asarray(cb.trajectories[cb.sentences[0]].values, float)[5]
    P = np.asarray(cb.poses[cb.sentences[0]], float)[5]
    H, W = 200, 200
    P = P.copy()
    pts = landmark_track(model, x[None, :cb.n_shape], P[None])[0]
    P[2:] += np.array([W / 2, H / 2]) - pts.mean(0)
    pts = landmark_track(model, x[None, :cb.n_shape], P[None])[0]
    app = model.appearance.pca.reconstruct(x[None, cb.n_shape:]).reshape(-1, 3)
    face, _ = model.appearance.warp.from_base(app * 255.0, pts, (H, W))
    bg = np.clip(face + 20.0, 0, 255).astype(np.uint8)
    reg = speech_region(model, cb)
    got = RegionCompositor(model, reg).composite(bg, pts, app).astype(float)
    flat = RegionCompositor(model, reg, membrane=0).composite(bg, pts, app).astype(float)
    w, m = model.appearance.warp.from_base(RegionCompositor(model, reg)._alpha, pts, (H, W))
    inner = (w * m) > 0.99
    assert np.abs(got[inner] - bg[inner]).mean() < 2.5
    assert np.abs(flat[inner] - bg[inner]).mean() > 15


def test_samples_follow_a_recorded_run_and_one_texture_per_frame(talker):
    store, cb, model = talker
    sid = next(s for s, sp in zip(cb.sentences, cb.splits) if sp == "train")
    x = np.asarray(cb.trajectories[sid].values, float)[5:25]
    ch = select_samples(cb, x)
    assert (ch.sentence == sid).all() and ch.frame.tolist() == list(range(5, 25))
    assert ch.runs == 1 and ch.distance.max() < 1e-2       # float32 distances
    smp = load_samples(store, cb, model, ch)
    assert all(img is not None and img.dtype == np.uint8 for img in smp.images)
    assert np.isfinite(smp.points).all()
    # without the sentence itself, others are chosen and the runs are few, not one per frame
    other = select_samples(cb, x, exclude=(sid,))
    assert sid not in set(other.sentence) and other.runs < len(x)


def test_renderer_names_and_on_black_the_whole_face(talker):
    _, cb, model = talker
    with pytest.raises(ValueError, match="renderer"):
        check_renderer("sharp")
    x = np.asarray(cb.trajectories[cb.sentences[0]].values, float)[:2]
    P = np.asarray(cb.poses[cb.sentences[0]], float)[:2]
    a = list(render_frames(model, x, n_shape=cb.n_shape, pose=P, size=(160, 160)))
    b = list(render_frames(model, x, n_shape=cb.n_shape, pose=P, size=(160, 160),
                           renderer="mouth"))
    for u, v in zip(a, b):
        np.testing.assert_array_equal(u, v)


def test_the_command_line_offers_the_renderers():
    from workbench.cli.program import build_parser

    args = build_parser().parse_args(["synth", "p", "--text", "x", "-o", "o.mp4"])
    assert args.renderer == "mouth"
    args = build_parser().parse_args(["synth", "p", "--text", "x", "-o", "o.mp4",
                                      "--renderer", "whole-face"])
    assert args.renderer == "whole-face"
    with pytest.raises(SystemExit):
        build_parser().parse_args(["synth", "p", "--text", "x", "-o", "o.mp4",
                                   "--renderer", "sharp"])


def test_the_preview_of_a_held_out_sentence_keeps_the_recordings_eyes(talker):
    """The Synthesis view's preview (compute_utterance) in the talker's video: with the mouth
    renderer the eyes are the backdrop's own pixels; with the whole face they are the model's."""
    from core.synthesis.utterance import compute_utterance

    store, cb, model = talker
    sid = next(s for s, sp in zip(cb.sentences, cb.splits) if sp == "test")
    from core.synthesis.sources import sentence_video

    req = {"mode": "heldout", "sentence": sid, "video": str(sentence_video(store, sid))}
    got = {}
    for r in ("mouth", "whole-face"):
        got[r] = compute_utterance(req, cb, model, composite={"directory": str(store),
                                                              "renderer": r})
    utt = got["mouth"]
    assert utt.backdrop == sid
    P = np.asarray(cb.poses[sid], float)
    own = np.asarray(cb.trajectories[sid].values, float)
    i = 12
    pts = landmark_track(model, own[i:i + 1, :cb.n_shape], P[i:i + 1])[0]
    y0, x0 = np.floor(pts[36:48].min(0)[::-1]).astype(int) - 1
    y1, x1 = np.ceil(pts[36:48].max(0)[::-1]).astype(int) + 1
    frame = utt.original_frames[i]
    np.testing.assert_array_equal(utt.frames[i][y0:y1, x0:x1], frame[y0:y1, x0:x1])
    assert (got["whole-face"].frames[i][y0:y1, x0:x1] != frame[y0:y1, x0:x1]).any()
    assert not (utt.frames[i] == frame).all()                    # the mouth is drawn
    # both curves of Fig. 3 carry the backdrop's own non-speech part (head pose, blinks)
    res, sp = utt.result, cb.speech
    n = len(res.params)
    np.testing.assert_allclose(sp.other_coords(res.unsmoothed), sp.other_coords(own[:n]),
                               atol=1e-6)
    np.testing.assert_allclose(sp.other_coords(res.params), sp.other_coords(own[:n]), atol=1e-6)
