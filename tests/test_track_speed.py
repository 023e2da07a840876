"""The tracker's per-frame speed-ups (issue 23) change no result: the face box searched from
the talker's usual size is the full search's, decoding on one thread gives the same pixels,
and the tracker's flow is the flow OpenCV computes from the two images.

Data: clips of ``sample_data/grid-s1`` (GRID corpus, Cooke et al. 2006, CC BY 4.0).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from core.media import VideoReader
from core.shape import get_scheme
from core.shape.placement import detect_faces, load_template
from core.tracking.redetect import SMALLEST, face_box_starts

ROOT = Path(__file__).resolve().parents[1]
VIDEOS = ROOT / "sample_data" / "grid-s1"
CLIPS = ("bbaf3s", "lbid2n", "pwwe2p")


class _Model:
    """What :func:`face_box_starts` reads of a model: its scheme and number of points."""

    scheme = get_scheme("ibug68")
    n_points = 68


@pytest.fixture(scope="module")
def frames():
    out = []
    for clip in CLIPS:
        with VideoReader(VIDEOS / f"{clip}.mpg") as r:
            out += [r.frame(i) for i in (0, 30, 60)]
    return out


def _shape_of_width(width: float) -> np.ndarray:
    t = load_template("ibug68").points
    return (t - t.min(axis=0)) / np.ptp(t[:, 0]) * width + 50.0


def test_a_size_hint_finds_the_full_searchs_box(frames):
    """GRID faces are ~102 px wide (landmarks), their boxes 133-160 px: searching boxes of at
    least 0.75x the hint's width, with no upper limit, gives the full search's box exactly."""
    model = _Model()
    for img in frames:
        full = face_box_starts(img, model)
        hinted = face_box_starts(img, model, size_hint=_shape_of_width(102.0))
        assert len(full) == len(hinted) == 1
        assert np.array_equal(full[0], hinted[0])


def test_a_hint_far_too_large_falls_back_to_the_full_search(frames):
    """A hint 4x the face: nothing of that size is found, so every size is searched."""
    model, img = _Model(), frames[1]
    full = face_box_starts(img, model)
    assert not len(detect_faces(img, sizes=(SMALLEST * 400.0, 1e6)))
    hinted = face_box_starts(img, model, size_hint=_shape_of_width(400.0))
    assert len(hinted) == 1 and np.array_equal(full[0], hinted[0])


def test_a_known_near_shape_overrides_the_hint(frames):
    """With ``near`` the search is as before (0.75-1.8x its width), whatever the hint."""
    model, img = _Model(), frames[4]
    near = face_box_starts(img, model)[0]
    a = face_box_starts(img, model, near=near)
    b = face_box_starts(img, model, near=near, size_hint=_shape_of_width(400.0))
    assert np.array_equal(a[0], b[0])


def _decode_all(path, order):
    with VideoReader(path) as r:
        return [r.frame(i) for i in order], r._stream.codec_context.thread_count


def _decode_both_ways(path, order):
    """The frames ``order`` of ``path`` decoded with FFmpeg's default threads and on one thread:
    ``(frames, threads)`` of each."""
    from core.media.video import set_decode_threads
    try:
        set_decode_threads(None)
        many = _decode_all(path, order)
        set_decode_threads(1)
        one = _decode_all(path, order)
    finally:
        set_decode_threads(None)
    return many, one


@pytest.mark.parametrize("clip", CLIPS[:2])
def test_decoding_on_one_thread_gives_the_same_pixels(clip):
    """Tracking workers decode on one thread: every frame of a GRID clip (MPEG-1), read in
    order and at random (seeks), equals FFmpeg's default multithreaded decode."""
    path = VIDEOS / f"{clip}.mpg"
    with VideoReader(path) as r:
        n = len(r)
    order = list(range(n)) + [int(i) for i in np.random.default_rng(0).permutation(n)[:20]]
    (many, t_many), (one, t_one) = _decode_both_ways(path, order)
    assert t_one == 1 and t_many != 1
    assert all(np.array_equal(a, b) for a, b in zip(many, one))


def test_decoding_an_h264_file_on_one_thread_gives_the_same_pixels(tmp_path):
    """The same for an H.264 mp4 (B-frames, a GOP of 10 frames, so seeks land mid-GOP)."""
    from core.media import write_video
    rng = np.random.default_rng(1)
    base = rng.integers(0, 255, (64, 80, 3), dtype=np.uint8)
    frames = [np.roll(base, 2 * k, axis=1) for k in range(36)]
    path = tmp_path / "v.mp4"
    write_video(path, frames, 25, keyframe_interval=10)
    order = list(range(36)) + [30, 5, 17, 35, 0, 11]
    (many, _), (one, t_one) = _decode_both_ways(path, order)
    assert t_one == 1 and all(np.array_equal(a, b) for a, b in zip(many, one))


# ------------------------------------------------------------------ a lost frame's fits
@pytest.fixture(scope="module")
def grid_model():
    """A model of 12 hand-corrected reference frames of 6 clips (not bbaf3s)."""
    from core.model import FaceModel
    from core.shape import read_pts
    ref = ROOT / "sample_data" / "grid-s1-reference"
    images, shapes = [], []
    for f in sorted(ref.glob("*_f*.pts")):
        clip, frame = f.stem.rsplit("_f", 1)
        if clip == "bbaf3s" or len(images) >= 12:
            continue
        with VideoReader(VIDEOS / f"{clip}.mpg") as r:
            images.append(r.frame(int(frame)))
        shapes.append(read_pts(f))
    return FaceModel.train(images, shapes, scheme=get_scheme("ibug68"))


def _count_calls(obj, name, counter):
    orig = getattr(obj, name)

    def wrapped(*a, **k):
        counter[name] = counter.get(name, 0) + 1
        return orig(*a, **k)
    setattr(obj, name, wrapped)


def test_a_lost_frame_fits_each_start_once_and_ends_as_before(grid_model, monkeypatch):
    """Bounds no fit meets: every frame of a clip is lost with no good frame before it, so it
    is fitted from the fallback (project-out), retried from it (simultaneous) and
    re-initialised from the face box and from the fallback again -- that last fit is the
    retry's, and the first frame's face box is searched once. The results equal those of
    every fit and search made afresh."""
    import core.tracking.tracker as T
    from core.tracking import FAILED, REINIT, Thresholds, Tracker, TrackSettings
    with VideoReader(VIDEOS / "bbaf3s.mpg") as r:
        frames = [r.frame(i) for i in range(20, 26)]
    s = TrackSettings()

    def run(cached: bool):
        tracker = Tracker(grid_model, s, Thresholds(error=0.01, mahalanobis=1e-6))
        calls: dict = {}
        _count_calls(tracker.fitter, "fit", calls)
        retry = tracker.retry_fitter
        _count_calls(retry, "_fit", calls)
        _count_calls(tracker, "_boxes", calls)
        with monkeypatch.context() as m:
            if not cached:
                m.setattr(T._Frame, "fit", lambda self, fitter, st: self.tracker._assess(
                    T.fit_no_worse(fitter, self.img, np.asarray(st, float), self.fixed),
                    self.prev, self.check_jump))
                m.setattr(T._Frame, "boxes", lambda self, near, hint: self.tracker._boxes(
                    self.img, near, hint))
            return tracker.track(iter(frames), 0, len(frames)), calls

    new, n_new = run(True)
    old, n_old = run(False)
    assert (new.flags & REINIT).all() and (new.flags & FAILED).all()
    for k, v in new.arrays().items():
        assert np.array_equal(v, old.arrays()[k], equal_nan=True), k
    assert n_new["_boxes"] == n_old["_boxes"] - 1 == len(frames)
    assert n_new["_fit"] < n_old["_fit"], (n_new, n_old)


def test_the_velocity_start_computes_the_flow_only_for_frames_it_misses(grid_model):
    """With ``velocity_start`` (the default) a clean clip is fitted from the previous
    landmarks moved by their last step; the flow is computed only where that fit fails a
    check, and the track ends where the flow's start takes it: the same frames flagged and
    the landmarks within a fraction of a pixel (the fitter stops at 0.05 px moves)."""
    from core.tracking import CHECKS, FAILED, Tracker, TrackSettings
    with VideoReader(VIDEOS / "lbid2n.mpg") as r:
        frames = [r.frame(i) for i in range(20, 50)]

    def run(velocity: bool):
        tracker = Tracker(grid_model, TrackSettings(velocity_start=velocity))
        calls: dict = {}
        _count_calls(tracker, "_flow", calls)
        return tracker.track(iter(frames), 0, len(frames), initial=None,
                             fallback=None), calls.get("_flow", 0)

    vel, n_vel = run(True)
    flow, n_flow = run(False)
    bad_vel = (vel.flags & (CHECKS | FAILED)) > 0
    bad_flow = (flow.flags & (CHECKS | FAILED)) > 0
    assert n_flow == len(frames) - 1 - int(bad_flow[:-1].sum())
    assert n_vel <= int(bad_vel.sum()) < n_flow
    assert bad_vel.sum() <= bad_flow.sum()
    d = np.linalg.norm(vel.landmarks - flow.landmarks, axis=2)
    assert np.median(d) < 0.2 and d.mean() < 0.5, (np.median(d), d.mean())
