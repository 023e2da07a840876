"""Learning the tracker's failure thresholds from a project's annotated frames and from fits of
the talker's frames the model never saw (the rules are in :mod:`core.tracking.tracker`'s
docstring, "Thresholds"), and which annotated frames belong to a model's talker. Used by
:mod:`core.tracking.batch` before tracking a media.

On GRID s1 (a model of 80 dlib-proposed frames of 80 clips; 20 clips it never saw, 1,476
decodable frames): the old tracker (leave-one-out bounds, all 21 shape modes) flagged 69 of
the 75 frames of ``bbaf3s`` as outliers; with the held-out bounds and 5 modes 76 frames are
flagged (52 of them in ``bbaf3s``, whose good fits have 2-3x the usual residual), and all 10
frames of a grey block painted over the mouth of ``bbal7s`` (``python -m
bench.bench_track_real``).
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from core.fitting.basis import LUMA
from core.fitting.blas import single_threaded_blas
from core.fitting.fitter import AAMFitter
from core.media.progress import CancelFn, ProgressFn, Reporter
from core.model.face_model import FaceModel
from core.shape.align import Similarity
from core.shape.dataset import media_source
from core.store.records import StoreError
from core.tracking.redetect import face_box_starts
from core.tracking.tracker import (Thresholds, TrackSettings, chi2_quantile, fit_no_worse,
                                   mahalanobis, mean_pose_start)

__all__ = ["learn_thresholds", "model_sources", "MAX_LEARNING_FRAMES"]


#: At most this many annotated frames (a random subset) are used to learn the thresholds.
MAX_LEARNING_FRAMES = 200


def model_sources(project, model: FaceModel) -> set[str] | None:
    """The talkers (:func:`core.shape.media_source`) of the media the model was trained on
    (from its ``frames`` metadata, ``media:frame``), or None if unknown."""
    names = {str(f).rsplit(":", 1)[0] for f in model.metadata.get("frames", [])}
    found = {media_source(m) for m in project.media() if m.name in names}
    return found or None


def _annotated_rows(model: FaceModel, project, media=None, complete: bool = True,
                    sources: set[str] | None = None) -> list[tuple[Any, int, np.ndarray]]:
    """(media, frame, points in the model's scheme) of the user landmark sets (of one media,
    or of the media of ``sources``), fully placed ones only if ``complete``."""
    from core.shape.dataset import to_scheme
    by_id = {m.id: m for m in project.media() if sources is None or media_source(m) in sources}
    out = []
    for row in project.iter_landmarks(None if media is None else media.id, kind="user"):
        pts = row.points if model.scheme is None else to_scheme(row.points, row.scheme,
                                                                model.scheme)
        if row.media_id in by_id and pts is not None and pts.shape == (model.n_points, 2) \
                and (np.isfinite(pts).all() if complete else np.isfinite(pts).any()):
            out.append((by_id[row.media_id], row.frame, pts))
    return out


def _loo_residuals(X: np.ndarray, G: np.ndarray, fitted: list[list[np.ndarray]],
                   m: int) -> np.ndarray:
    """Leave-one-out residuals: ``X`` (n, d) RGB appearance samples at the annotations, ``G``
    (n, n_pix) their grey versions, ``fitted[i]`` grey samples of frame i's fits. For each i the
    RGB PCA of the other rows (Gram route) gives m modes; their grey images span the subspace
    (as in the fitter) the residual of frame i is measured against."""
    K = X @ X.T
    n, out = len(X), []
    for i in range(n):
        idx = np.delete(np.arange(n), i)
        k = K[np.ix_(idx, idx)]
        H = np.eye(n - 1) - 1.0 / (n - 1)
        w, V = np.linalg.eigh(H @ k @ H)
        keep = np.argsort(w)[::-1][: min(m, n - 2)]
        keep = keep[w[keep] > 1e-9 * max(w.max(), 1e-300)]
        Gi = G[idx]
        mu = Gi.mean(axis=0)
        B = V[:, keep].T @ (Gi - mu)
        Q = np.linalg.qr(B.T)[0] if len(keep) else np.zeros((G.shape[1], 0))
        for g in fitted[i]:
            e = g - mu
            e -= Q @ (Q.T @ e)
            out.append(float(np.sqrt(np.mean(e * e))))
    return np.asarray(out)


def _robust_bound(v: np.ndarray) -> float:
    """``exp(median + 5 x 1.4826 MAD)`` of ``log v`` (v > 0): the robust 5-sigma bound on a
    log scale, as residuals scale with the clip (light, camera gain) more than they shift."""
    lv = np.log(np.maximum(np.asarray(v, float), 1e-9))
    med = float(np.median(lv))
    return float(np.exp(med + 5.0 * 1.4826 * float(np.median(np.abs(lv - med)))))


def _held_out(model: FaceModel, project, fitter: AAMFitter, rows, sources, n_runs: int,
              rng: np.random.Generator, rep: Reporter) -> dict[str, np.ndarray]:
    """Fits of unannotated frames of the talker's videos (module docstring of the tracker):
    ``error``, ``d2`` of the 2nd and 3rd frame of each run, ``jump`` between the frames of a
    run (px); empty arrays when there is no such frame."""
    media = [m for m in project.media() if m.kind == "video" and m.n_frames >= 3
             and (sources is None or media_source(m) in sources)]
    out: dict[str, list] = {"error": [], "d2": [], "jump": []}
    if not media or n_runs <= 0:
        return {k: np.asarray(v, float) for k, v in out.items()}
    start0 = mean_pose_start(model, [r[2] for r in rows])
    k = fitter.n_shape
    for j in range(n_runs * 3):                     # draws that hit annotated frames retried
        if len(out["error"]) >= 2 * n_runs:
            break
        rep.step(len(out["error"]) / (2 * n_runs), "learning thresholds: held-out frames")
        m = media[int(rng.integers(len(media)))]
        i = int(rng.integers(m.n_frames - 2))
        if set(range(i, i + 3)) & set(project.annotated_frames(m, "user").tolist()):
            continue
        try:
            img = project.read_frame(m, i)
        except (StoreError, ValueError, OSError):     # an unreadable clip: learn from others
            media = [x for x in media if x.id != m.id]
            if not media:
                break
            continue
        fits = [fit_no_worse(fitter, img, st) for st in face_box_starts(img, model) + [start0]]
        fits = [r for r in fits if r.errors and np.isfinite(r.landmarks).all()]
        if not fits:
            continue
        S = min(fits, key=lambda r: r.errors[-1]).landmarks
        for f in (i + 1, i + 2):
            r = fit_no_worse(fitter, project.read_frame(m, f), S)
            if not (r.errors and np.isfinite(r.landmarks).all()):
                break
            out["error"].append(float(r.errors[-1]))
            out["d2"].append(mahalanobis(model, r.p, k))
            out["jump"].append(float(np.linalg.norm(r.landmarks - S, axis=1).mean()))
            S = r.landmarks
    return {k: np.asarray(v, float) for k, v in out.items()}


def learn_thresholds(model: FaceModel, project, *, settings: TrackSettings | Mapping | None = None,
                     fitter: AAMFitter | None = None, progress: ProgressFn | None = None,
                     cancel: CancelFn | None = None) -> Thresholds:
    """Learn the failure thresholds from the project's user-annotated frames and held-out fits
    of the talker's other frames (module docstring); values set in ``settings`` are kept as
    they are."""
    with single_threaded_blas():           # many small products: threads only contend
        return _learn(model, project, TrackSettings.coerce(settings), fitter,
                      Reporter(progress, cancel))


def _learn(model: FaceModel, project, s: TrackSettings, fitter: AAMFitter | None,
           rep: Reporter) -> Thresholds:
    fitter = fitter or s.fitter(model)
    sources = model_sources(project, model)
    rows = _annotated_rows(model, project, sources=sources)
    k = fitter.n_shape
    stats: dict[str, Any] = {"n_frames": len(rows), "mahalanobis_dof": k,
                             "mahalanobis_quantile": s.mahalanobis_quantile,
                             "error_rule": "mean + 3 sd of leave-one-out residuals",
                             "jump_rule": "2 x mean distance of annotated shapes from their mean"}
    thr = Thresholds(None, chi2_quantile(s.mahalanobis_quantile, k) if k else None, None, stats)
    if not rows:
        stats["note"] = "no fully annotated frames: error and jump checks are off"
        return thr.overridden(s)
    rng = np.random.default_rng(s.seed)
    if len(rows) > MAX_LEARNING_FRAMES:               # the leave-one-out cost grows as n^2
        pick = np.sort(rng.choice(len(rows), MAX_LEARNING_FRAMES, replace=False))
        rows = [rows[i] for i in pick]
        stats["n_frames_used"] = MAX_LEARNING_FRAMES
    app, sd = model.appearance, model.shape.pca.sd
    X, fitted, in_sample = [], [], []
    for j, (m, frame, pts) in enumerate(rows):
        rep.step(0.5 * j / len(rows), f"learning thresholds: frame {j + 1}/{len(rows)}")
        img = project.read_frame(m, frame)
        X.append(app.sample(img, pts).astype(np.float64))
        pose, p = model.shape.project(pts)
        width = float(np.ptp(pts[:, 0]))
        fitted.append([])
        for _ in range(max(1, s.perturbations)):
            st = model.landmarks(pose, p + rng.normal(size=p.shape) * sd * 0.25)
            c = st.mean(axis=0)
            T = Similarity(1 + rng.uniform(-0.02, 0.02), np.radians(rng.uniform(-2, 2)))
            ang = rng.uniform(0, 2 * np.pi)
            st = T.apply(st - c) + c + 0.02 * width * np.array([np.cos(ang), np.sin(ang)])
            r = fitter.fit(img, st)
            in_sample.append(r.errors[-1])
            if np.isfinite(r.landmarks).all():
                g = app.sample(img, r.landmarks).reshape(-1, 3) @ LUMA * 255.0
                fitted[-1].append(g.astype(np.float64))
    X = np.asarray(X)
    G = X.reshape(len(X), -1, 3) @ LUMA * 255.0
    in_sample = np.asarray(in_sample, float)
    stats["error_in_sample_mean"] = round(float(np.nanmean(in_sample)), 4)
    e = _loo_residuals(X, G, fitted, fitter.n_appearance) if len(rows) >= 3 else []
    if len(e):
        stats.update(error_mean=round(float(e.mean()), 4), error_sd=round(float(e.std()), 4),
                     error_p99=round(float(np.percentile(e, 99)), 4), n_fits=len(e))
        thr.error = float(e.mean() + 3.0 * e.std())
        stats["error_loo_bound"] = round(thr.error, 4)
    elif np.isfinite(in_sample).any():
        stats["error_rule"] = "2 x the largest in-sample residual (fewer than 3 frames)"
        thr.error = float(2.0 * np.nanmax(in_sample))
    shapes = np.stack([r[2] for r in rows])
    spread = float(np.linalg.norm(shapes - shapes.mean(axis=0), axis=2).mean())
    width = float(np.ptp(shapes[:, :, 0], axis=1).mean())
    stats["jump_spread"] = round(spread, 4)
    thr.jump = max(2.0 * spread, 0.01 * width)
    held = _held_out(model, project, fitter, rows, sources or {media_source(r[0]) for r in rows},
                     s.calibration_runs, rng, rep.sub(0.5, 1.0))
    if len(held["error"]) >= 10:
        e, d2 = held["error"], held["d2"]
        scale = max(1.0, float(np.median(d2)) / chi2_quantile(0.5, k)) if k else 1.0
        loo = stats.get("error_loo_bound")
        thr.error = _robust_bound(e) if loo is None else min(_robust_bound(e), 3.0 * loo)
        if k:
            thr.mahalanobis = scale * chi2_quantile(s.mahalanobis_quantile, k)
        stats.update(
            error_rule="held-out fits: median x exp(5 x 1.4826 MAD of log residuals), at most "
                       "3 x the leave-one-out bound",
            mahalanobis_rule="held-out fits: chi-square quantile x median(d2) / chi-square median",
            held_out_fits=len(e), held_out_error_median=round(float(np.median(e)), 4),
            held_out_error_p95=round(float(np.percentile(e, 95)), 4),
            held_out_d2_median=round(float(np.median(d2)), 4), mahalanobis_scale=round(scale, 4),
            held_out_jump_median=round(float(np.median(held["jump"])), 4),
            held_out_jump_p95=round(float(np.percentile(held["jump"], 95)), 4))
    rep.step(1.0, "thresholds learned")
    return thr.overridden(s)


