"""Tracking real video: GRID s1 clips tracked with a model of other clips, measured on the 40
hand-corrected reference frames (``sample_data/grid-s1-reference``, 2 frames of each of 20
clips; GRID corpus, Cooke et al. 2006, CC BY 4.0).

Run from the repository root: ``python -m bench.bench_track_real``. The model is
:func:`bench.grid_fixture.grid_training_project`'s (or the first of ``$BENCH_GRID_PROJECT``):
80 dlib frames of 80 GRID s1 clips (none of the 20 reference clips) accepted as user
landmarks. The
store is copied to a temporary folder first (never written). Each of the 20 reference clips is
tracked from its first frame (no annotated frame in it), three times: with the tracker of
before this benchmark (``before``: all shape modes fitted, leave-one-out thresholds, no face-box
re-detection), with the defaults (``after``) and with the defaults but every shape mode fitted
(``after_all_modes``). Prints JSON lines:

* ``track_real_thresholds``: the learned bounds of both, with the seconds learning took.
* ``track_real_error``: point error on the 40 reference frames (px; the face is ~100 px wide):
  mean, median and 95th percentile over the 68 points and the lips (48-67), per region, and
  the mean lip offset (x, y); beside them dlib's per-frame predictor on the same frames in the
  same run. The reference points were corrected by hand *from dlib's proposals* (points within
  ~1 px of the hand position were left where dlib put them), so dlib's figure is biased low.
* ``track_real_flags``: frames flagged (any check or FAILED), re-initialised, re-detected, of
  the 1,500 tracked, and the clips' tracking speed (median fps over clips). The first ~12 frames
  of some GRID clips decode as grey or smeared frames (the stream starts before its first
  key frame): those are real failures, counted apart as ``undecodable_frames``.
* ``track_real_block``: a grey block painted over the mouth (frames 30-39 of ``bbal7s``, placed
  from the clean track): frames flagged inside the block and elsewhere, before and after.
* ``track_real_crossval``: the tracker with models of *hand-corrected* frames: ten folds, each
  a model of the 36 reference frames of 18 clips tracking the other 2 clips, measured on their
  4 reference frames (all 40 pooled), beside dlib's proposals on the same frames.
* ``track_real_redetect``: each reference frame started 40 px to the right of its hand points:
  how many the plain fit brings within 3 px (mean) of them, and how many the tracker does (one
  frame tracked from that start: the failed fit is re-initialised from the Haar face box).
"""
from __future__ import annotations

import json
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from bench._harness import report
from core.media import VideoReader
from core.shape import read_pts
from core.store import Project
from core.tracking import (CHECKS, FAILED, HIGH_ERROR, REINIT, Tracker, TrackSettings,
                           learn_thresholds, mean_pose_start)
from core.tracking.learn import _annotated_rows, model_sources
from core.tracking.tracker import REDETECTED

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "sample_data" / "grid-s1-reference"
SHARED = ROOT.parent / "shared" / "grid-s1"
VIDEOS = SHARED if SHARED.is_dir() else ROOT / "sample_data" / "grid-s1"
LIPS = slice(48, 68)
REGIONS = {"jaw": slice(0, 17), "brows": slice(17, 27), "nose": slice(27, 36),
           "eyes": slice(36, 48), "outer_lip": slice(48, 60), "inner_lip": slice(60, 68)}
BEFORE = {"shape_variance": None, "calibration_runs": 0, "redetect": False}
ALL_MODES = {"shape_variance": None}
BLOCK_CLIP, BLOCK = "bbal7s", range(30, 40)


def _reference() -> dict[str, list[tuple[int, np.ndarray, np.ndarray | None]]]:
    """{clip: [(frame, hand points, dlib's raw proposal or None)]} from index.json."""
    index = json.loads((REFERENCE / "index.json").read_text())
    entries = index.get("files", index.get("frames", []))
    raw = {}
    for e in entries if isinstance(entries, list) else []:
        key = (e.get("clip"), int(e.get("frame", -1)))
        if e.get("dlib_proposal_xy_0based") is not None:
            raw[key] = np.asarray(e["dlib_proposal_xy_0based"], float)
    out: dict[str, list] = {}
    for f in sorted(REFERENCE.glob("*_f*.pts")):
        clip, frame = f.stem.rsplit("_f", 1)
        out.setdefault(clip, []).append((int(frame), read_pts(f), raw.get((clip, int(frame)))))
    return out


def _summary(err: np.ndarray, off: np.ndarray) -> dict:
    """err (n, 68) px, off (n, 68, 2) signed px (tracked - hand)."""
    r = lambda v: round(float(v), 3)                        # noqa: E731
    return {"mean_px": r(err.mean()), "median_px": r(np.median(err)),
            "p95_px": r(np.percentile(err, 95)), "lips_mean_px": r(err[:, LIPS].mean()),
            "lips_median_px": r(np.median(err[:, LIPS])),
            "lips_p95_px": r(np.percentile(err[:, LIPS], 95)),
            "regions_mean_px": {k: r(err[:, s].mean()) for k, s in REGIONS.items()},
            "lip_offset_xy_px": [r(v) for v in off[:, LIPS].reshape(-1, 2).mean(axis=0)],
            "frames": len(err)}


def _dlib(ref) -> dict:
    """dlib's predictor on the reference frames, run now, and its stored raw proposals."""
    from core.shape import proposals_available
    stored = [(h, d) for rows in ref.values() for _, h, d in rows if d is not None]
    out = {}
    if stored:
        h, d = np.stack([s[0] for s in stored]), np.stack([s[1] for s in stored])
        out["stored_proposals"] = _summary(np.linalg.norm(d - h, axis=2), d - h)
    ok, why = proposals_available()
    if not ok:
        out["note"] = f"dlib not run: {why}"
        return out
    from core.shape import LandmarkProposer
    proposer, E, O = LandmarkProposer(), [], []
    for clip, rows in ref.items():
        with VideoReader(VIDEOS / f"{clip}.mpg") as r:
            for frame, h, _ in rows:
                p = proposer.best(r.frame(frame))
                if p is not None:
                    E.append(np.linalg.norm(p.points - h, axis=1))
                    O.append(p.points - h)
    out["this_run"] = _summary(np.array(E), np.array(O))
    return out


def _undecodable(imgs: list[np.ndarray]) -> np.ndarray:
    """(n,) bool: frames before the stream's first key frame (flat grey, then a faded residual
    of the next frames: contrast under 80% of the clip's median; GRID's lit face on blue has
    a steady contrast)."""
    sd = np.array([float(np.std(im)) for im in imgs])
    return sd < 0.8 * np.median(sd)


def _track_all(tracker: Tracker, ref, fallback) -> dict:
    E, O, fps, per_clip = [], [], [], {}
    flagged = reinit = redet = undecodable = undecodable_flagged = frames = 0
    for clip, rows in ref.items():
        with VideoReader(VIDEOS / f"{clip}.mpg") as r:
            imgs = list(r.iter_frames())
        t0 = time.perf_counter()
        res = tracker.track(iter(imgs), 0, len(imgs), fallback=fallback)
        fps.append(len(imgs) / (time.perf_counter() - t0))
        bad = (res.flags & (CHECKS | FAILED)) > 0
        broken = _undecodable(imgs)
        frames += len(imgs)
        flagged += int(bad[~broken].sum())
        if bad[~broken].any():
            per_clip[clip] = int(bad[~broken].sum())
        undecodable += int(broken.sum())
        undecodable_flagged += int(bad[broken].sum())
        reinit += int(((res.flags & REINIT) > 0).sum())
        redet += int(((res.flags & REDETECTED) > 0).sum())
        for frame, h, _ in rows:
            E.append(np.linalg.norm(res.landmarks[frame] - h, axis=1))
            O.append(res.landmarks[frame] - h)
    return {"error": _summary(np.array(E), np.array(O)),
            "flags": {"frames": frames, "flagged_decodable_frames": flagged,
                      "undecodable_frames": undecodable,
                      "undecodable_frames_flagged": undecodable_flagged,
                      "flagged_decodable_by_clip": per_clip,
                      "reinit": reinit, "redetected": redet,
                      "fps_median_over_clips": round(statistics.median(fps), 1)}}


def _block(trackers: dict, fallback) -> dict:
    with VideoReader(VIDEOS / f"{BLOCK_CLIP}.mpg") as r:
        imgs = list(r.iter_frames())
    clean = trackers["after"].track(iter(imgs), 0, len(imgs), fallback=fallback)
    spoiled = []
    for i, img in enumerate(imgs):
        if i in BLOCK:
            img = img.copy()
            lo = clean.landmarks[i][LIPS].min(axis=0).astype(int) - 6
            hi = clean.landmarks[i][LIPS].max(axis=0).astype(int) + 6
            img[lo[1]:hi[1], lo[0]:hi[0]] = 128
        spoiled.append(img)
    out = {"clip": BLOCK_CLIP, "block_frames": len(BLOCK)}
    inside = np.isin(np.arange(len(imgs)), list(BLOCK))
    for name, tr in trackers.items():
        res = tr.track(iter(spoiled), 0, len(spoiled), fallback=fallback)
        bad = (res.flags & (CHECKS | FAILED)) > 0
        out[name] = {"flagged_in_block": int(bad[inside].sum()),
                     "high_error_in_block": int(((res.flags & HIGH_ERROR) > 0)[inside].sum()),
                     "flagged_elsewhere": int(bad[~inside].sum()),
                     "error_in_block_min": round(float(np.nanmin(res.error[inside])), 3),
                     "error_threshold": round(float(tr.thresholds.error), 3)}
    return out


def _redetect(tracker: Tracker, ref, shift=(40.0, 0.0)) -> dict:
    plain = tracked = 0
    n = 0
    for clip, rows in ref.items():
        with VideoReader(VIDEOS / f"{clip}.mpg") as r:
            for frame, h, _ in rows:
                img, start = r.frame(frame), h + np.asarray(shift)
                n += 1
                e = np.linalg.norm(tracker.fitter.fit(img, start).landmarks - h, axis=1).mean()
                plain += bool(e < 3.0)
                res = tracker.track(iter([img]), 0, 1, initial=start)
                tracked += bool(np.linalg.norm(res.landmarks[0] - h, axis=1).mean() < 3.0)
    return {"start_offset_px": list(shift), "frames": n, "plain_fit_within_3px": plain,
            "tracker_within_3px": tracked}


def _crossval(ref) -> dict:
    """Ten folds over the 20 reference clips (two per fold, in name order): a model of the 36
    hand frames of the other 18 clips tracks the two, measured on their 4 hand frames; the 40
    frames pooled, beside dlib's stored proposals on the same frames."""
    from core.model import FaceModel
    from core.shape import get_scheme, project_training_data
    from core.tracking import load_track, track_media

    clips = sorted(ref)
    E, O, D, DO = [], [], [], []
    scheme = get_scheme("ibug68")
    with tempfile.TemporaryDirectory(prefix="tfw-crossval-") as tmp:
        for k in range(0, len(clips), 2):
            held = clips[k:k + 2]
            d = Path(tmp) / f"fold{k // 2}"
            with Project.create(d) as p:
                for clip in clips:
                    m = p.add_video(VIDEOS / f"{clip}.mpg", attributes={"source": "s1"})
                    if clip not in held:
                        for frame, hand, _ in ref[clip]:
                            p.set_landmarks(m, frame, hand, provenance="manual")
                images, shapes, names, _ = project_training_data(p, scheme)
                p.add_model(FaceModel.train(images, shapes, scheme=scheme, names=names), "hand")
            for clip in held:
                track_media(d, clip)
                with Project.open(d) as p:
                    t = load_track(p, clip)
                for frame, hand, raw in ref[clip]:
                    E.append(np.linalg.norm(t["landmarks"][frame] - hand, axis=1))
                    O.append(t["landmarks"][frame] - hand)
                    if raw is not None:
                        D.append(np.linalg.norm(raw - hand, axis=1))
                        DO.append(raw - hand)
    return {"folds": len(clips) // 2, "training_frames_per_fold": 36,
            "tracked": _summary(np.array(E), np.array(O)),
            "dlib_stored_proposals": _summary(np.array(D), np.array(DO)) if D else None,
            "note": "models of hand-corrected frames of 18 clips, tracking the 2 others; the "
                    "reference was corrected from dlib's proposals, so dlib's figure is biased "
                    "low"}


def main() -> None:
    from bench.grid_fixture import FixtureUnavailable, grid_training_project

    given = os.environ.get("BENCH_GRID_PROJECT")
    try:
        src = Path(given) if given else grid_training_project()
    except FixtureUnavailable as exc:
        print(json.dumps({"name": "track_real", "skipped": str(exc)}), flush=True)
        return
    if not Project.is_project(src):
        print(json.dumps({"name": "track_real", "skipped": f"no GRID project at {src}"}))
        return
    tmp = Path(tempfile.mkdtemp(prefix="tfw-bench-track-real-"))
    try:
        shutil.copytree(src, tmp / "p")
        load = lambda: round(os.getloadavg()[0], 2)            # noqa: E731
        with Project.open(tmp / "p") as p:
            row = p.models()[0]
            model = p.load_model(row)
            rows = _annotated_rows(model, p, sources=model_sources(p, model))
            fallback = mean_pose_start(model, [r[2] for r in rows])
            trackers, learned = {}, {}
            for name, kw in (("before", BEFORE), ("after", {}), ("after_all_modes", ALL_MODES)):
                s = TrackSettings(**kw)
                fitter = s.fitter(model)
                t0 = time.perf_counter()
                thr = learn_thresholds(model, p, settings=s, fitter=fitter)
                learned[name] = {"seconds": round(time.perf_counter() - t0, 2),
                                 "shape_modes_fitted": fitter.n_shape,
                                 **{k: round(v, 3) for k, v in thr.to_dict().items()
                                    if k != "stats"}, "rules": {
                                        k: v for k, v in thr.stats.items() if "rule" in k}}
                trackers[name] = Tracker(model, s, thr, fitter=fitter)
        print(json.dumps({"name": "track_real_thresholds", "model": row.name,
                          "training_frames": len(rows), **learned}), flush=True)
        ref = _reference()
        runs = {name: _track_all(tr, ref, fallback) for name, tr in trackers.items()}
        print(json.dumps({"name": "track_real_error", "clips": len(ref),
                          **{k: v["error"] for k, v in runs.items()},
                          "dlib": _dlib(ref), "goal": {"mean_px": 1.5, "lips_mean_px": 1.2},
                          "note": "reference corrected by hand from dlib's proposals: dlib's "
                                  "error is biased low"}), flush=True)
        for name, v in runs.items():
            report(f"track_real_flags_{name}", [1.0 / v["flags"]["fps_median_over_clips"]],
                   unit="ms", **v["flags"], load_avg_1min=load())
        print(json.dumps({"name": "track_real_block", **_block(trackers, fallback)}),
              flush=True)
        print(json.dumps({"name": "track_real_redetect", **_redetect(trackers["after"], ref)}),
              flush=True)
        print(json.dumps({"name": "track_real_crossval", **_crossval(ref)}), flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
