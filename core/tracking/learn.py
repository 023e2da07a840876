"""Learning the tracker's failure thresholds from a project's annotated frames (the rules are
in :mod:`core.tracking.tracker`'s docstring, "Thresholds"), and which annotated frames belong to a
model's talker. Used by :mod:`core.tracking.batch` before tracking a media.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from core.fitting.basis import LUMA
from core.fitting.fitter import AAMFitter
from core.media.progress import CancelFn, ProgressFn, Reporter
from core.model.face_model import FaceModel
from core.shape.align import Similarity
from core.shape.dataset import media_source
from core.tracking.tracker import Thresholds, TrackSettings, chi2_quantile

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


def learn_thresholds(model: FaceModel, project, *, settings: TrackSettings | Mapping | None = None,
                     fitter: AAMFitter | None = None, progress: ProgressFn | None = None,
                     cancel: CancelFn | None = None) -> Thresholds:
    """Learn the failure thresholds from the project's user-annotated frames (module
    docstring); values set in ``settings`` are kept as they are."""
    s = TrackSettings.coerce(settings)
    rep = Reporter(progress, cancel)
    fitter = fitter or s.fitter(model)
    rows = _annotated_rows(model, project, sources=model_sources(project, model))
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
        rep.step(j / len(rows), f"learning thresholds: frame {j + 1}/{len(rows)}")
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
    elif np.isfinite(in_sample).any():
        stats["error_rule"] = "2 x the largest in-sample residual (fewer than 3 frames)"
        thr.error = float(2.0 * np.nanmax(in_sample))
    shapes = np.stack([r[2] for r in rows])
    spread = float(np.linalg.norm(shapes - shapes.mean(axis=0), axis=2).mean())
    width = float(np.ptp(shapes[:, :, 0], axis=1).mean())
    stats["jump_spread"] = round(spread, 4)
    thr.jump = max(2.0 * spread, 0.01 * width)
    rep.step(1.0, "thresholds learned")
    return thr.overridden(s)


