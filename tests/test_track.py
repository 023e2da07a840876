"""Tests for core.tracking.tracker / core.tracking.batch: AAM tracking with failure detection,
storage, resume, the ``workbench track`` command (process pool and Dask).

One small sample (4 sentences, 12 hand-annotated frames in s001-s003, none in the held-out
s051) with a model trained on its annotated frames only; tests that write copy the folder.
"""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from core.media import Cancelled, VideoReader
from core.model import FaceModel
from core.sample import build_sample
from core.shape import get_scheme, project_training_data
from core.store import Project
from core.tracking import (FAILED, HIGH_ERROR, JUMP, OUTLIER, REINIT, Tracker, TrackSettings,
                           chi2_quantile, coverage, learn_thresholds, load_track, mahalanobis,
                           plan_chunks, run_batch, suggest_frames, track_media)
from workbench.cli import main as cli_main

MOUTH38 = list(range(2, 15)) + list(range(31, 36)) + list(range(48, 68))


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    root = tmp_path_factory.mktemp("track") / "sample"
    build_sample(root, seed=0, limit=4, n_annotated=12, workers=2)
    with Project.create_from_sample(root) as p:
        scheme = get_scheme("ibug68")
        images, shapes, names, _ = project_training_data(p, scheme)
        p.add_model(FaceModel.train(images, shapes, scheme=scheme, names=names), "test-model")
    return root


def copy_project(sample, tmp_path):
    dst = tmp_path / "project"
    shutil.copytree(sample, dst)
    return dst


@pytest.fixture(scope="module")
def setup(sample):
    """(model, thresholds, tracker) learned on the sample (read only)."""
    with Project.open(sample) as p:
        model = p.load_model(p.models()[-1])
        settings = TrackSettings()
        fitter = settings.fitter(model)
        thr = learn_thresholds(model, p, settings=settings, fitter=fitter)
    return model, thr, Tracker(model, settings, thr, fitter=fitter)


@pytest.fixture(scope="module")
def tracked(sample, tmp_path_factory, setup):
    """A copy of the sample with s002 (annotated) and s051 (not) tracked by track_media."""
    d = tmp_path_factory.mktemp("tracked") / "project"
    shutil.copytree(sample, d)
    with Project.open(d) as p:
        before = {f: p.get_landmarks("s002", f, "user") for f in p.annotated_frames("s002")}
    summaries = {m: track_media(d, m, thresholds=setup[1]) for m in ("s002", "s051")}
    return d, before, summaries


def frames_of(project_dir, name):
    with Project.open(project_dir) as p:
        path, truth = p.media_path(name), p.landmarks_array(name, "truth")[1]
    with VideoReader(path) as r:
        return list(r.iter_frames()), truth


def point_errors(landmarks, truth):
    return np.linalg.norm(np.asarray(landmarks, float) - truth, axis=-1)


# ------------------------------------------------------------------------------ accuracy
def test_tracking_stays_close_to_the_truth(tracked):
    d, _, summaries = tracked
    with Project.open(d) as p:
        for name in ("s002", "s051"):
            t = load_track(p, name)
            m = p.get_media(name)
            assert np.array_equal(t["frames"], np.arange(m.n_frames))
            truth = p.landmarks_array(name, "truth")[1]
            e = point_errors(t["landmarks"], truth)[~t["annotated"]]
            assert e[:, MOUTH38].mean() < 1.5, name
            assert np.percentile(e[:, MOUTH38], 95) < 2.5, name
            assert summaries[name].flagged_frames <= 2
            assert summaries[name].frames == m.n_frames
    assert summaries["s002"].flagged["annotated"] == 4


def test_annotated_frames_are_kept_and_used_as_they_are(tracked, setup, sample):
    d, before, _ = tracked
    with Project.open(d) as p:
        t = load_track(p, "s002")
        for f, lm in before.items():
            after = p.get_landmarks("s002", f, "user")
            assert after.provenance == "manual" and np.array_equal(after.points, lm.points)
            assert np.array_equal(t["landmarks"][f], lm.points.astype(np.float32))
            assert t["annotated"][f] and not t["flags"][f] & (REINIT | FAILED)
            assert np.array_equal(p.get_landmarks("s002", f, "predicted").points, lm.points)
        # the store never lets predictions overwrite user landmarks
        f0 = next(iter(before))
        p.set_many_landmarks([("s002", f0, before[f0].points + 5.0)], provenance="predicted")
        assert np.array_equal(p.get_landmarks("s002", f0, "user").points, before[f0].points)
    # an annotation is recorded exactly, not refitted, and the tracker restarts from it
    frames, truth = frames_of(sample, "s051")
    model, thr, tracker = setup
    planted = truth[20] + np.array([1.5, -1.0])
    res = tracker.track(iter(frames[:30]), 0, 30, {20: planted})
    assert np.array_equal(res.landmarks[20], planted)
    assert res.annotated[20] and not res.flags[20] & FAILED and res.annotated.sum() == 1
    assert point_errors(res.landmarks[24], truth[24])[MOUTH38].mean() < 1.5


# ------------------------------------------------------------------------ failure detection
def test_a_grey_block_over_the_mouth_is_flagged(sample, setup):
    model, thr, tracker = setup
    frames, truth = frames_of(sample, "s051")
    block = set(range(30, 35))

    def source():                     # a custom frame source: some frames are spoiled
        for i, img in enumerate(frames[:50]):
            if i in block:
                img = img.copy()
                lo = truth[i][48:68].min(axis=0).astype(int) - 6
                hi = truth[i][48:68].max(axis=0).astype(int) + 6
                img[lo[1]:hi[1], lo[0]:hi[0]] = 128
            yield img

    res = tracker.track(source(), 0, 50)
    for i in block:
        assert res.flags[i] & HIGH_ERROR and res.flags[i] & FAILED, i
        # above the learned bound or a rise over the clip's accepted residuals before it
        assert res.error[i] > min(thr.error, tracker.settings.error_rise *
                                  np.median(res.error[5:30]))
    clean = [i for i in range(50) if i not in block and i not in (35, 36)]
    assert not (res.flags[clean] & (HIGH_ERROR | OUTLIER | JUMP | FAILED)).any()
    assert point_errors(res.landmarks[45], truth[45])[MOUTH38].mean() < 1.5   # recovered
    first = suggest_frames(res.arrays(), k=5)[0]
    assert first[0] in block and "high error" in first[1]


def test_mahalanobis_flags_an_absurd_shape(sample, setup):
    model, thr, tracker = setup
    k = tracker.fitter.n_shape                        # the modes fitted (90% of the variance)
    assert k == tracker.settings.n_shape(model) and 1 <= k <= model.shape.n_modes
    scale = thr.stats["mahalanobis_scale"]            # held-out spread / training spread
    assert scale >= 1.0
    assert thr.mahalanobis == pytest.approx(scale * chi2_quantile(0.999, k), rel=1e-3)
    with Project.open(sample) as p:
        truth = p.landmarks_array("s001", "truth")[1]
    d2 = [mahalanobis(model, model.shape.project(s)[1], k) for s in truth]
    assert max(d2) < thr.mahalanobis
    pose, p0 = model.shape.project(truth[0])
    absurd = model.landmarks(pose, 5.0 * model.shape.pca.sd)          # 5 sd on every mode
    assert mahalanobis(model, model.shape.project(absurd)[1], k) > thr.mahalanobis
    assert thr.check(3.0, mahalanobis(model, p0, k), 0.0) == 0
    frames, _ = frames_of(sample, "s001")
    res = tracker.track(iter(frames[:3]), 0, 3, {1: absurd, 2: truth[2]})
    assert res.flags[1] & OUTLIER and not res.flags[2] & OUTLIER


def test_suggest_frames_ranks_a_planted_bad_frame_first(tracked):
    d, _, _ = tracked
    with Project.open(d) as p:
        t = load_track(p, "s051")
    thr = t["thresholds"]
    assert np.isfinite(thr).all()
    t["error"] = t["error"].copy()
    t["error"][40] = 3 * thr[0]
    t["flags"] = t["flags"].copy()
    t["flags"][40] |= HIGH_ERROR
    t["jump"] = t["jump"].copy()
    t["jump"][70] = 1.5 * thr[2]
    got = suggest_frames(t, k=3)
    assert [g[0] for g in got[:2]] == [40, 70]
    assert got[0][1] == "high error" and got[0][2] == pytest.approx(3.0, rel=1e-3)
    t["jump"][70] = t["jump"][69]
    no_bounds = {k: v for k, v in t.items() if k != "thresholds"}     # robust bounds instead
    assert suggest_frames(no_bounds, k=1)[0][0] == 40


# ------------------------------------------------------------------------- batch, resume
def test_chunks_start_at_annotated_frames():
    assert plan_chunks(0, 100, [], 80) == [(0, 100)]
    assert plan_chunks(0, 300, [], 100) == [(0, 100), (100, 200), (200, 300)]
    assert plan_chunks(0, 300, [5, 110, 190], 100) == [(0, 110), (110, 190), (190, 300)]
    assert plan_chunks(40, 87, [], 30) == [(40, 70), (70, 87)]


def test_resume_skips_stored_media_and_fills_gaps(sample, tmp_path, setup):
    d = copy_project(sample, tmp_path)
    first = run_batch(d, media=["s003"])
    assert first["totals"]["frames"] == 95 and first["skipped"] == []
    again = run_batch(d, media=["s003"])
    assert again["skipped"] == ["s003"] and again["totals"]["frames"] == 0
    with Project.open(d) as p:
        assert len(p.tracks("s003")) == 1
    forced = run_batch(d, media=["s003"], force=True)
    assert forced["totals"]["frames"] == 95, forced["errors"]
    # a run stopped after the first part: only the rest is tracked
    track_media(d, "s051", start=0, stop=40, thresholds=setup[1])
    rest = run_batch(d, media=["s051"], settings={"chunk_frames": 30})
    assert rest["media"]["s051"]["chunks"] == [[40, 70], [70, 87]]
    with Project.open(d) as p:
        model_id = p.models()[-1].id
        assert coverage(p, "s051", model_id) == [(0, 87)]
        assert np.array_equal(p.annotated_frames("s051", "predicted"), np.arange(87))


def test_a_cancelled_run_resumes_from_what_is_stored(sample, tmp_path):
    d = copy_project(sample, tmp_path)
    seen = []
    with pytest.raises(Cancelled):        # cancelled once s001 is stored
        run_batch(d, media=["s001", "s003"], progress=lambda f, msg: seen.append(msg),
                  cancel=lambda: any(m.startswith("tracked s001") for m in seen))
    with Project.open(d) as p:
        assert len(p.tracks("s001")) == 1 and p.tracks("s003") == []
        assert len(p.annotated_frames("s003", "predicted")) == 0
    again = run_batch(d, media=["s001", "s003"])
    assert again["skipped"] == ["s001"] and set(again["media"]) == {"s003"}


def test_cli_track_without_a_model_fails_clearly(tmp_path, capsys):
    Project.create(tmp_path / "empty").close()
    assert cli_main(["track", str(tmp_path / "empty"), "-q"]) == 2
    assert "no model" in capsys.readouterr().err


def _check_predicted_everywhere(d, names):
    with Project.open(d) as p:
        for name in names:
            m = p.get_media(name)
            assert np.array_equal(p.annotated_frames(m, "predicted"), np.arange(m.n_frames))
            assert len(p.tracks(m)) >= 1


def test_cli_track_with_two_workers(sample, tmp_path, capsys):
    d = copy_project(sample, tmp_path)
    rc = cli_main(["track", str(d), "--workers", "2", "--json", "-q"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["errors"] == [] and out["workers"] == 2
    talker = ["s001", "s002", "s003", "s051"]          # the model's talker, not carphone
    assert sorted(out["media"]) == talker and out["totals"]["frames"] == 111 + 106 + 95 + 87
    _check_predicted_everywhere(d, talker)
    with Project.open(d) as p:
        assert p.tracks("carphone") == []
    rc = cli_main(["track", str(d), "--media", "s001", "--json", "-q"])
    assert rc == 0 and json.loads(capsys.readouterr().out)["skipped"] == ["s001"]


def test_cli_track_on_a_dask_cluster(sample, tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    import concurrent.futures as cf
    pool = cf.ThreadPoolExecutor(1)
    fut = pool.submit(distributed.LocalCluster, n_workers=2, processes=True,
                      dashboard_address=None, threads_per_worker=1)
    try:
        cluster = fut.result(timeout=30)
    except Exception as exc:                          # noqa: BLE001 - any failure: skip
        pytest.skip(f"no LocalCluster within 30 s: {exc}")
    finally:
        pool.shutdown(wait=False)
    try:
        d = copy_project(sample, tmp_path)
        rc = cli_main(["track", str(d), "--media", "s003", "--media", "s051",
                       "--scheduler", cluster.scheduler_address, "--json", "-q"])
        out = json.loads(capsys.readouterr().out)
        assert rc == 0 and out["errors"] == [], out["errors"]
        assert out["scheduler"] == cluster.scheduler_address
        _check_predicted_everywhere(d, ["s003", "s051"])
    finally:
        cluster.close()


def test_cli_track_suggests_frames_for_review(sample, tmp_path, capsys):
    d = copy_project(sample, tmp_path)
    rc = cli_main(["track", str(d), "--media", "s051", "--suggest", "4", "--json", "-q"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    got = out["media"]["s051"]["suggested"]
    with Project.open(d) as p:
        want = suggest_frames(load_track(p, "s051"), k=4, min_gap=3)
    assert [g["frame"] for g in got] == [f for f, _, _ in want] and len(got) == 4
    assert [g["score"] for g in got] == sorted((g["score"] for g in got), reverse=True)
    rc = cli_main(["track", str(d), "--media", "s051", "--force", "--suggest", "2", "-q"])
    assert rc == 0 and capsys.readouterr().out.count("review frame") == 2
