"""Measures that look at the mouth (core.synthesis.mouth_measures) against known answers, and
the composite's own motion: a face put into a recording keeps that recording's head pose,
blinks and colour (core.synthesis.composite.Backdrop.own_motion)."""
import numpy as np
import pytest

from core.shape.landmarks import ibug68
from core.synthesis.mouth_measures import (inner_opening, mouth_points, mouth_scores,
                                           phone_class_of)


def _face(opening: float, width: float = 40.0) -> np.ndarray:
    """68 points with the mouth corners ``width`` apart and the inner lips ``opening`` px."""
    rng = np.random.default_rng(0)
    pts = rng.normal(scale=20.0, size=(68, 2)) + 100
    pts[48], pts[54] = (80, 150), (80 + width, 150)
    pts[60], pts[64] = (82, 150), (78 + width, 150)
    for up, lo, x in ((61, 67, 90), (62, 66, 100), (63, 65, 110)):
        pts[up], pts[lo] = (x, 150 - opening / 2), (x, 150 + opening / 2)
    return pts


def test_inner_opening_is_the_inner_lip_gap_over_the_mouth_width():
    mp = mouth_points(ibug68(), 68)
    assert list(mp.upper) == [61, 62, 63] and list(mp.lower) == [67, 66, 65]
    lm = np.stack([_face(0.0), _face(8.0), _face(8.0, width=50.0)])
    np.testing.assert_allclose(inner_opening(lm, mp), [0.0, 0.2, 0.16])


def test_lip_shape_ignores_where_the_mouth_is_and_r_open_follows_the_opening():
    mp = mouth_points(ibug68(), 68)
    orig = np.stack([_face(o) for o in np.linspace(0, 10, 12)])
    c, s = np.cos(0.2), np.sin(0.2)                     # the same lips turned, scaled, moved
    moved = orig.copy()
    moved[:, mp.lips] = 1.1 * orig[:, mp.lips] @ np.array([[c, s], [-s, c]]) + (7.0, -3.0)
    sc = mouth_scores(moved, orig, mp)
    assert sc["lip_shape"] == pytest.approx(0.0, abs=1e-9)
    assert sc["r_open"] == pytest.approx(1.0)
    closed = np.stack([_face(0.5) for _ in range(12)])
    sc = mouth_scores(closed, orig, mp, np.array(["B"] * 6 + ["AA"] * 6))
    # the lips moved by +-(opening - 0.5) / 2 px on the six inner points of 20 lip points
    gap = np.abs(np.linspace(0, 10, 12) - 0.5) / 2
    assert sc["lip_shape"] > 0 and sc["open_err"] == pytest.approx(np.mean(2 * gap / 40.0))
    assert sc["n_bilabial"] == 6 and sc["n_open"] == 6
    assert sc["lip_bilabial"] < sc["lip_open"]          # the closed frames were nearly closed


def test_phone_classes():
    assert [phone_class_of(p) for p in ("P", "V", "UW", "AA", "T", "SIL")] == \
        ["bilabial", "labiodental", "rounded", "open", "other", "sil"]


def test_a_face_in_a_recording_keeps_its_head_pose_and_blinks(sample_store):
    """Only the speech moves: the composited parameters' non-speech part is the backdrop
    frame's, so the landmarks outside the mouth follow the recording, the lips the synthesis."""
    from core.model import FaceModel
    from core.synthesis import Codebook
    from core.synthesis.composite import Backdrop
    from core.synthesis.evaluation import landmark_track
    from core.synthesis.methods import synthesize

    cb = Codebook.load(sample_store / "codebook.npz")
    model = FaceModel.load(sample_store / "model.npz")
    sp = cb.speech
    bd_id = next(s for s, spl in zip(cb.sentences, cb.splits) if spl == "train")
    own = cb.trajectories[bd_id].values
    m = len(own)
    bd = Backdrop(bd_id, sample_store, np.zeros((m, 4, 4, 3), np.uint8), cb.poses[bd_id], own)
    sid = next(s for s, spl in zip(cb.sentences, cb.splits) if spl == "test")
    res = synthesize(cb, list(cb.alignments[sid].phones), exclude_sentences=(sid,))
    n = min(len(res), m)
    x = bd.own_motion(cb, res.params[:n])
    idx = bd.index(n)
    np.testing.assert_allclose(sp.other_coords(x), sp.other_coords(own[idx]), atol=1e-8)
    np.testing.assert_allclose(sp.speech_coords(x), sp.speech_coords(res.params[:n]), atol=1e-8)
    # in pixels: outside the mouth the composited landmarks sit nearer the recording's own
    # than the synthesis on its own does (the mouth's nearer the synthesis)
    poses = cb.poses[bd_id][idx]
    lx, lrec, lsyn = (landmark_track(model, v[:, :cb.n_shape], poses)
                      for v in (x, own[idx], res.params[:n]))
    outside, mouth = np.arange(0, 48), np.arange(48, 68)
    d = lambda a, b, k: np.linalg.norm(a[:, k] - b[:, k], axis=-1).mean()
    assert d(lx, lrec, outside) < d(lsyn, lrec, outside)
    assert d(lx, lsyn, mouth) < d(lx, lrec, mouth)
