"""Benchmark and quality figures of tracking (core.tracking.tracker, core.tracking.batch) on the
FULL sample.

Run from the repository root: ``python -m bench.bench_track``. The full synthetic sample (60
sentences, 5,248 frames, ~25-35 s to build) is built once into
``$TMPDIR/workbench-bench-track`` (or taken from ``$BENCH_TRACK_SAMPLE``, a folder written by
``workbench sample``) and made a store project; a model is trained on its ~30 hand-annotated
frames only (as ``workbench train PROJECT`` does) and every talker video is tracked, first
with 1 worker, then again (``force``) with 2 worker processes. Prints JSON lines:

* ``track_fps_1_worker`` / ``track_fps_2_workers``: frames per second of the tracking phase
  (wall clock, after the thresholds are learned; the 2-worker figure includes spawning the
  processes and building a fitter in each), with per-process fitting speed too.
* ``track_error_all68`` / ``track_error_mouth38``: point error of the tracked (not annotated)
  frames against the ground truth, mean and 95th percentile, in pixels and as a fraction of
  the mouth width ``|p54 - p48|`` of the truth; all sentences, the training sentences and the
  held-out ones (mouth38 = iBUG indices 2-14, 31-35, 48-67).
* ``track_flagged``: how many tracked frames were flagged, per flag, and the thresholds.
* ``codebook_tracked_vs_truth``: the synthesis codebook built from the tracked landmarks (the
  paper's workflow, the default wherever every frame is tracked) and from the sample's ground
  truth, and ``workbench eval`` on each (N = 3): RMSE, correlation and landmark distance of the
  synthesis of the held-out sentences, and their differences (tracked - truth).
* ``track_block_detection``: a grey block painted over the mouth in 10 frames of a held-out
  sentence (through a custom frame source): how many of them are flagged, and how many other
  frames are (false alarms).

Each figure carries the machine's 1-minute load average: on a shared 2-core machine speeds
move with the load.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

from bench._harness import report
from core.media import VideoReader
from core.model import FaceModel
from core.sample import build_sample
from core.shape import get_scheme, project_training_data
from core.store import Project
from core.tracking import (CHECKS, FAILED, FLAG_NAMES, HIGH_ERROR, Tracker, TrackSettings,
                           learn_thresholds, load_track, run_batch)

MOUTH38 = list(range(2, 15)) + list(range(31, 36)) + list(range(48, 68))
BLOCK = range(30, 40)


def _sample() -> Path:
    given = os.environ.get("BENCH_TRACK_SAMPLE")
    root = Path(given) if given else Path(tempfile.gettempdir()) / "workbench-bench-track"
    if not (root / "project.json").exists():
        build_sample(root, seed=0)
    Project.create_from_sample(root).close()
    return root


def _model(root: Path) -> str:
    """The name of a model trained on the project's user-annotated frames only."""
    with Project.open(root) as p:
        scheme = get_scheme("ibug68")
        images, shapes, names, _ = project_training_data(p, scheme)   # the talker's frames
        name = f"bench-track-{len(images)}-frames"
        if name not in [m.name for m in p.models()]:
            p.add_model(FaceModel.train(images, shapes, scheme=scheme, names=names), name)
    return name


def _errors(root: Path, names: list[str]) -> dict:
    out: dict[str, dict[str, list]] = {}
    with Project.open(root) as p:
        for name in names:
            m = p.get_media(name)
            t = load_track(p, name)
            truth = p.landmarks_array(name, "truth")[1][t["frames"]]
            keep = ~t["annotated"]
            e = np.linalg.norm(t["landmarks"].astype(float) - truth, axis=2)[keep]
            mw = np.linalg.norm(truth[:, 54] - truth[:, 48], axis=1)[keep][:, None]
            for split in ("all", m.attributes.get("split", "train")):
                d = out.setdefault(split, {"all68": [], "mouth38": [], "all68_r": [],
                                           "mouth38_r": []})
                d["all68"].append(e.ravel())
                d["mouth38"].append(e[:, MOUTH38].ravel())
                d["all68_r"].append((e / mw).ravel())
                d["mouth38_r"].append((e / mw)[:, MOUTH38].ravel())
    figs = {}
    for subset in ("all68", "mouth38"):
        fig = {}
        for split, d in out.items():
            px, r = np.concatenate(d[subset]), np.concatenate(d[subset + "_r"])
            fig[split] = {"mean_px": round(float(px.mean()), 4),
                          "p95_px": round(float(np.percentile(px, 95)), 4),
                          "max_px": round(float(px.max()), 3),
                          "mean_mouth_width": round(float(r.mean()), 5),
                          "p95_mouth_width": round(float(np.percentile(r, 95)), 5),
                          "points": int(px.size)}
        figs[subset] = fig
    return figs


def _block_check(root: Path, model_name: str) -> dict:
    with Project.open(root) as p:
        model = p.load_model(p.get_model(model_name))
        name = next(m.name for m in p.media() if m.attributes.get("split") == "test")
        truth = p.landmarks_array(name, "truth")[1]
        path = p.media_path(name)
        s = TrackSettings()
        fitter = s.fitter(model)
        thr = learn_thresholds(model, p, settings=s, fitter=fitter)
    tracker = Tracker(model, s, thr, fitter=fitter)

    def frames():                         # the video with a grey block over the mouth
        with VideoReader(path) as reader:
            for i, img in enumerate(reader.iter_frames()):
                if i in BLOCK:
                    img = img.copy()
                    lo = truth[i][48:68].min(axis=0).astype(int) - 6
                    hi = truth[i][48:68].max(axis=0).astype(int) + 6
                    img[lo[1]:hi[1], lo[0]:hi[0]] = 128
                yield img

    res = tracker.track(frames(), 0, len(truth))
    bad = (res.flags & (CHECKS | FAILED)) > 0
    inside = np.isin(res.frames, list(BLOCK))
    return {"media": name, "block_frames": len(BLOCK), "flagged_in_block": int(bad[inside].sum()),
            "high_error_in_block": int(((res.flags & HIGH_ERROR) > 0)[inside].sum()),
            "flagged_elsewhere": int(bad[~inside].sum()),
            "flagged_elsewhere_frames": res.frames[bad & ~inside].tolist(),
            "error_in_block_min": round(float(res.error[inside].min()), 3),
            "error_elsewhere_max": round(float(res.error[~inside].max()), 3),
            "error_threshold": round(thr.error, 3), "frames": len(res.frames)}


def main() -> None:
    root = _sample()
    model_name = _model(root)
    with Project.open(root) as p:
        talkers = [m.name for m in p.media() if m.attributes.get("source") == "talker"]
    load = lambda: round(os.getloadavg()[0], 2)            # noqa: E731
    last = None
    for workers in (1, 2):
        s = run_batch(root, media=talkers, model=model_name, workers=workers, force=True)
        tot = s["totals"]
        name = "track_fps_1_worker" if workers == 1 else "track_fps_2_workers"
        report(name, [tot["tracking_wall_seconds"]], unit="s", fps=tot["fps"],
               frames=tot["frames"], media=tot["media_tracked"], workers=workers,
               fitting_fps_per_process=round(tot["frames"] / tot["tracking_seconds"], 1),
               errors=len(s["errors"]), load_avg_1min=load())
        last = s
    for subset, fig in _errors(root, talkers).items():
        print(json.dumps({"name": f"track_error_{subset}", "unit": "px / mouth width",
                          **fig}), flush=True)
    flagged = {n: sum(m["flagged"][n] for m in last["media"].values())
               for n in (*FLAG_NAMES.values(), "annotated")}
    print(json.dumps({"name": "track_flagged", "frames": last["totals"]["frames"],
                      "flagged_frames": last["totals"]["flagged_frames"], **flagged,
                      "thresholds": {k: v for k, v in last["thresholds"].items()}}), flush=True)
    print(json.dumps({"name": "track_block_detection", **_block_check(root, model_name),
                      "load_avg_1min": load()}), flush=True)
    print(json.dumps({"name": "codebook_tracked_vs_truth", **_codebooks(root)}), flush=True)


def _codebooks(root: Path) -> dict:
    """The codebook from tracks and from the truth, each evaluated on the held-out sentences."""
    from core.synthesis import build_project_codebook, evaluate

    out = {}
    for mode in ("tracked", "truth"):
        cb = build_project_codebook(root, landmarks=mode)     # on the sample's model.npz
        model = FaceModel.load(root / "model.npz")
        ev = evaluate(cb, model, project_dir=root, n_values=(3,))
        row = ev.rows["N=3"]
        out[mode] = {"landmarks_source": cb.settings["landmarks_source"],
                     "gamma": round(float(cb.gamma), 4),
                     **{k: round(float(row[k]), 4) for k in ("rmse", "r", "lm", "lm_truth")},
                     "b_p_similarity": round(float(cb.S[cb.phonemes.index("B"),
                                                        cb.phonemes.index("P")]), 3)}
    out["difference_tracked_minus_truth"] = {
        k: round(out["tracked"][k] - out["truth"][k], 4) for k in ("rmse", "r", "lm", "lm_truth")}
    return out


if __name__ == "__main__":
    main()
