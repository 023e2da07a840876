"""Tracking real video (GRID corpus, Cooke et al. 2006, CC BY 4.0): a model trained on the
hand-corrected reference frames (``sample_data/grid-s1-reference``) of 18 of its 20 clips tracks
the other two, and a lost frame is found again from the Haar face box.

One small project holds the 20 shipped clips (talker ``s1``) with the 36 reference frames of
the 18 training clips as user landmarks; the model is trained on them only.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from core.media import VideoReader
from core.model import FaceModel
from core.shape import get_scheme, project_training_data, read_pts
from core.store import Project
from core.tracking import (FAILED, REINIT, Tracker, TrackSettings, learn_thresholds, load_track,
                           track_media)
from core.tracking.tracker import REDETECTED

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "sample_data" / "grid-s1-reference"
VIDEOS = ROOT / "sample_data" / "grid-s1"
HELD_OUT = ("lbid2n", "pwwe2p")
LIPS = slice(48, 68)


def _reference() -> dict[str, dict[int, np.ndarray]]:
    out: dict[str, dict[int, np.ndarray]] = {}
    for f in sorted(REFERENCE.glob("*_f*.pts")):
        clip, frame = f.stem.rsplit("_f", 1)
        out.setdefault(clip, {})[int(frame)] = read_pts(f)
    return out


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    """(project folder, reference points): the 20 clips, 36 hand frames, a model of them."""
    ref = _reference()
    assert len(ref) == 20 and all(c in ref for c in HELD_OUT)
    d = tmp_path_factory.mktemp("grid") / "project"
    with Project.create(d) as p:
        for clip, frames in ref.items():
            m = p.add_video(VIDEOS / f"{clip}.mpg", attributes={"source": "s1"})
            if clip not in HELD_OUT:
                for frame, pts in frames.items():
                    p.set_landmarks(m, frame, pts, provenance="manual")
        scheme = get_scheme("ibug68")
        images, shapes, names, _ = project_training_data(p, scheme)
        assert len(images) == 36 and not any(n.startswith(HELD_OUT) for n in names)
        p.add_model(FaceModel.train(images, shapes, scheme=scheme, names=names), "hand-36")
    return d, ref


def test_a_clip_the_model_never_saw_is_tracked_within_a_stated_error(grid):
    """Measured: 0.64 px mean over the 68 points, 0.75 px on the lips (48-67), 1.47 px at the
    95th percentile on the 4 held-out hand frames (dlib's proposals on them: 0.50 px and
    0.92 px on the lips, biased low as the hand points were corrected from them); bounds
    1.0 px, 1.1 px and 2.2 px. At most 2 frames of a clip flagged (measured: 0 and 2)."""
    d, ref = grid
    errors = []
    for clip in HELD_OUT:
        summary = track_media(d, clip)
        with Project.open(d) as p:
            t = load_track(p, clip)
            assert np.array_equal(t["frames"], np.arange(p.get_media(clip).n_frames))
        for frame, hand in ref[clip].items():
            assert not t["flags"][frame] & FAILED, (clip, frame)
            errors.append(np.linalg.norm(t["landmarks"][frame] - hand, axis=1))
        assert summary.flagged_frames <= 2, (clip, summary.flagged)
    e = np.array(errors)
    assert e.mean() < 1.0 and e[:, LIPS].mean() < 1.1, (e.mean(), e[:, LIPS].mean())
    assert np.percentile(e, 95) < 2.2


def test_a_start_far_off_is_recovered_from_the_haar_face_box(grid):
    """A held-out frame started 40 px to the right of its hand points: the plain fit stays
    far off (measured 39.9 px), the tracker's failure checks re-initialise it from the Haar face
    box to 0.57 px (bound 1.5 px); without re-detection (the fallback start put as far off)
    it is not found."""
    d, ref = grid
    clip = HELD_OUT[0]
    frame, hand = next(iter(ref[clip].items()))
    with Project.open(d) as p:
        model = p.load_model(p.models()[-1])
        s = TrackSettings()
        fitter = s.fitter(model)
        thr = learn_thresholds(model, p, settings=s, fitter=fitter)
    with VideoReader(VIDEOS / f"{clip}.mpg") as r:
        img = r.frame(frame)
    start = hand + np.array([40.0, 0.0])
    plain = np.linalg.norm(fitter.fit(img, start).landmarks - hand, axis=1).mean()
    assert plain > 10.0
    res = Tracker(model, s, thr, fitter=fitter).track(iter([img]), 0, 1, initial=start,
                                                       fallback=start)
    e = np.linalg.norm(res.landmarks[0] - hand, axis=1).mean()
    assert e < 1.5 and res.flags[0] & REINIT and res.flags[0] & REDETECTED
    assert not res.flags[0] & FAILED
    off = Tracker(model, TrackSettings(redetect=False), thr, fitter=fitter)
    res = off.track(iter([img]), 0, 1, initial=start, fallback=start)
    assert np.linalg.norm(res.landmarks[0] - hand, axis=1).mean() > 10.0
    assert res.flags[0] & FAILED and not res.flags[0] & REDETECTED
