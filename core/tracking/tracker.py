"""Tracking a face through a video with the AAM (Theobald et al. 2004, Sec. 3: every frame of
the training video is mapped into the model space by an AAM search started from the last).

Per frame (:meth:`Tracker.track`)
---------------------------------
* **Annotated (user) frames** are taken as they are: their landmarks are recorded unchanged,
  never refitted, and reset the tracker. Their error is the fitter's residual at the model's
  projection of the user shape, their Mahalanobis distance that of the projection (a
  misplaced annotation shows as OUTLIER; user frames are never re-initialised).
* **Other frames** start from the previous frame's landmarks, moved by pyramidal Lucas-Kanade
  optical flow (``cv2.calcOpticalFlowPyrLK``, forward-backward checked: points moving back
  more than 1 px take the median motion of the good ones), then fitted
  (:class:`core.fitting.AAMFitter`). A media's first frame starts from the nearest annotated frame,
  else from ``fallback`` (:mod:`core.tracking.batch`: the mean shape at the mean pose of the
  annotated frames of the talker's other media).
* **Failure detection** on each fit: ``error`` = ``FitResult.errors[-1]`` (RMS grey-level
  residual at the final shape after the best appearance fit) above ``Thresholds.error``:
  HIGH_ERROR; ``mahalanobis`` = ``sum_i p_i^2 / lambda_i`` over the fitted shape modes above
  ``Thresholds.mahalanobis``: OUTLIER; ``jump`` = mean landmark displacement from the previous
  frame above ``Thresholds.jump``: JUMP (only checked when the previous frame was accepted).
* **On failure, first a retry** from the same start with the accurate algorithm
  (``TrackSettings.retry_algorithm``, default simultaneous inverse compositional): project-out
  fitting is fast but assumes the appearance variation is captured well enough to be projected
  out, which fails first on a model of a few frames (on the carphone clip with five annotated
  frames, project-out alone loses the tilted, open-mouthed head in 27 of 120 frames, the retry
  in none). A retry that passes every check is kept, flagged RETRIED only (not for review).
* **Then re-initialisation**: the frame is refitted (with the retry algorithm, if any) from the
  nearest annotated frame's landmarks, then from ``fallback``; the first refit passing every
  check is kept (REINIT). If none passes, the least bad (smallest largest value / threshold
  ratio) is kept, flagged REINIT | FAILED; the next frame then starts from the last accepted
  landmarks, without flow.

Flags (uint8 bits): HIGH_ERROR 1, OUTLIER 2, JUMP 4 (found on the frame's first fit, and on the
kept one if it failed; not kept when the retry passed), REINIT 8, FAILED 16 (the kept result
still fails a check), RETRIED 32 (the accurate algorithm was needed). User frames
are marked in the separate ``annotated`` array (they can carry HIGH_ERROR / OUTLIER, for review,
never REINIT / FAILED).

Thresholds (:func:`learn_thresholds`)
--------------------------------------
The annotated frames used are those of the model's talker(s) (the media of its training
frames, by ``source`` attribute, else name: one person per model).

* ``error``: every such annotated frame is fitted from its own landmarks perturbed slightly
  (0.25 sd per shape mode, 2% of the face width of translation, +-2% scale, +-2 degrees;
  ``perturbations`` starts per frame). The residual of each fitted appearance is measured
  *leave-one-out*: against the grey appearance subspace (same modes, same construction as the
  fitter's) of an appearance PCA trained on the other annotated frames, because the model
  reconstructs its own training frames better than any tracked frame. The threshold is the
  mean + 3 sd of those residuals (the 99th percentile is kept in ``stats``). With fewer than
  three annotated frames: twice the largest in-sample residual; at most 200 frames (a random
  subset) are used.
* ``mahalanobis``: the chi-square quantile ``mahalanobis_quantile`` (0.999) with k degrees of
  freedom, k the number of shape modes fitted (Mahalanobis^2 of a Gaussian shape).
* ``jump``: twice the mean landmark distance of the annotated shapes (image frame, pose
  included) from their mean, at least 1% of the face width (one fixed camera per talker).
Any of them can be set in :class:`TrackSettings` instead (None = learned).
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Iterable, Mapping

import cv2
import numpy as np
from scipy.special import gammaincinv

from core.fitting.blas import single_threaded_blas
from core.fitting.fitter import AAMFitter, FitResult
from core.media.progress import CancelFn, ProgressFn, Reporter
from core.model.face_model import FaceModel
from core.shape.align import Similarity

__all__ = ["HIGH_ERROR", "OUTLIER", "JUMP", "REINIT", "FAILED", "RETRIED", "FLAG_NAMES",
           "CHECKS", "TrackSettings", "Thresholds", "TrackResult", "Tracker", "mahalanobis",
           "chi2_quantile", "suggest_frames", "mean_pose_start"]

HIGH_ERROR, OUTLIER, JUMP, REINIT, FAILED, RETRIED = 1, 2, 4, 8, 16, 32
FLAG_NAMES = {HIGH_ERROR: "high_error", OUTLIER: "outlier", JUMP: "jump", REINIT: "reinit",
              FAILED: "failed", RETRIED: "retried"}
CHECKS = HIGH_ERROR | OUTLIER | JUMP


@dataclass
class TrackSettings:
    """How to track. Fitter: ``algorithm``, ``n_levels``, ``max_iters``, ``eps`` (see
    :class:`core.fitting.AAMFitter`). ``optical_flow``: move the previous landmarks by LK flow
    (``flow_window`` px, ``flow_levels`` pyramid levels) before fitting. ``reinit``:
    re-initialise failed frames. Thresholds: None = learned (module docstring).
    ``chunk_frames``: batch / resume unit (:mod:`core.tracking.batch`). ``perturbations``,
    ``seed``: threshold learning. ``retry_algorithm``: refit a failed frame with this
    algorithm before re-initialising (None or the same as ``algorithm``: no retry)."""

    algorithm: str = "project-out"
    n_levels: int = 2
    max_iters: int = 10
    eps: float = 0.05
    optical_flow: bool = True
    flow_window: int = 21
    flow_levels: int = 3
    reinit: bool = True
    retry_algorithm: str | None = "simultaneous"
    error_threshold: float | None = None
    mahalanobis_threshold: float | None = None
    mahalanobis_quantile: float = 0.999
    jump_threshold: float | None = None
    chunk_frames: int = 1000
    perturbations: int = 2
    seed: int = 0

    @classmethod
    def coerce(cls, s: "TrackSettings | Mapping | None") -> "TrackSettings":
        """Settings from None (defaults), a TrackSettings or a dict (unknown keys refused)."""
        if s is None:
            return cls()
        if isinstance(s, cls):
            return s
        names = {f.name for f in fields(cls)}
        bad = sorted(set(s) - names)
        if bad:
            raise ValueError(f"unknown track settings: {', '.join(bad)}")
        return cls(**dict(s))

    def to_dict(self) -> dict:
        return asdict(self)

    def fitter(self, model: FaceModel, algorithm: str | None = None) -> AAMFitter:
        return AAMFitter(model, algorithm=algorithm or self.algorithm, n_levels=self.n_levels,
                         max_iters=self.max_iters, eps=self.eps)


@dataclass
class Thresholds:
    """Failure bounds: ``error`` (grey levels), ``mahalanobis`` (squared distance), ``jump``
    (px); None switches that check off. ``stats``: how they were learned."""

    error: float | None = None
    mahalanobis: float | None = None
    jump: float | None = None
    stats: dict = field(default_factory=dict)

    def check(self, error: float, d2: float, jump: float) -> int:
        """Flag bits (HIGH_ERROR, OUTLIER, JUMP) of one frame's values; NaN error or shape
        counts as failing, NaN jump (no previous frame) as passing."""
        bits = 0
        if self.error is not None and not error <= self.error:
            bits |= HIGH_ERROR
        if self.mahalanobis is not None and not d2 <= self.mahalanobis:
            bits |= OUTLIER
        if self.jump is not None and jump > self.jump:
            bits |= JUMP
        return bits

    def severity(self, error: float, d2: float, jump: float) -> float:
        """Largest value / threshold ratio (inf for NaN error); < 1 passes every check."""
        r = [v / t for v, t in ((error, self.error), (d2, self.mahalanobis), (jump, self.jump))
             if t is not None and t > 0 and not np.isnan(v)]
        return float("inf") if np.isnan(error) else max(r, default=0.0)

    def as_array(self) -> np.ndarray:
        """(3,) float64 error, mahalanobis, jump (NaN = check off)."""
        return np.array([np.nan if v is None else v for v in (self.error, self.mahalanobis,
                                                              self.jump)], dtype=np.float64)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping) -> "Thresholds":
        return cls(**{f.name: d[f.name] for f in fields(cls) if f.name in d})

    def overridden(self, s: TrackSettings) -> "Thresholds":
        """These thresholds with the values set explicitly in ``s`` taking precedence."""
        given = {"error": s.error_threshold, "mahalanobis": s.mahalanobis_threshold,
                 "jump": s.jump_threshold}
        return replace(self, **{k: float(v) for k, v in given.items() if v is not None})


def chi2_quantile(q: float, k: int) -> float:
    """The ``q`` quantile of the chi-square distribution with ``k`` degrees of freedom."""
    return float(2.0 * gammaincinv(0.5 * k, q))


def mahalanobis(model: FaceModel, p: np.ndarray, n_modes: int | None = None) -> float:
    """Squared Mahalanobis distance ``sum_i p_i^2 / lambda_i`` of shape parameters ``p``."""
    lam = np.asarray(model.shape.pca.eigenvalues, float)
    k = len(lam) if n_modes is None else int(n_modes)
    p = np.asarray(p, float)[:k]
    return float(np.sum(p * p / np.maximum(lam[: len(p)], 1e-300)))


def mean_pose_start(model: FaceModel, shapes: Iterable[np.ndarray] | None = None) -> np.ndarray:
    """The mean shape at the mean pose (scale, rotation, translation averaged) of ``shapes``
    (image frame; default the model's training poses): (n, 2)."""
    if shapes is not None:
        poses = [model.shape.project(np.asarray(s, float))[0] for s in shapes]
    else:
        poses = [Similarity(**d) for d in model.metadata.get("training_poses", [])]
    if not poses:
        raise ValueError("no annotated shapes to place the mean shape")
    pr = np.array([[q.scale, q.rotation, q.tx, q.ty] for q in poses]).mean(axis=0)
    return model.landmarks(Similarity(*pr))


# ----------------------------------------------------------------------------- tracking
@dataclass
class TrackResult:
    """Per-frame results of :meth:`Tracker.track` (arrays indexed like ``frames``).

    frames (n,) int64; landmarks (n, N, 2) float64 px; p (n, k), q (n, l) float32; error,
    mahalanobis, jump (n,) float32 (jump NaN where there is no previous frame); flags (n,)
    uint8; converged, annotated (n,) bool (annotated: a user frame, taken as it is); seconds:
    wall time of the loop."""

    frames: np.ndarray
    landmarks: np.ndarray
    p: np.ndarray
    q: np.ndarray
    error: np.ndarray
    mahalanobis: np.ndarray
    jump: np.ndarray
    flags: np.ndarray
    converged: np.ndarray
    annotated: np.ndarray
    thresholds: Thresholds
    seconds: float = 0.0

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays to store with :meth:`core.store.Project.add_track` (``landmarks``
        float32, ``thresholds`` (3,) error / mahalanobis / jump, NaN = off)."""
        return {"frames": self.frames, "landmarks": self.landmarks.astype(np.float32),
                "p": self.p, "q": self.q, "error": self.error, "mahalanobis": self.mahalanobis,
                "jump": self.jump, "flags": self.flags, "converged": self.converged,
                "annotated": self.annotated, "thresholds": self.thresholds.as_array()}


@dataclass
class _Fit:
    landmarks: np.ndarray
    p: np.ndarray
    q: np.ndarray
    error: float
    d2: float
    jump: float
    bits: int
    converged: bool
    annotated: bool = False


class Tracker:
    """Track a face through frames with a :class:`~core.model.FaceModel` (module docstring).

    Parameters
    ----------
    model : the face model.
    settings : :class:`TrackSettings` or a dict of its fields (default settings).
    thresholds : failure bounds (default: from ``settings``; None values switch a check off,
        the Mahalanobis bound defaults to the chi-square quantile). :func:`learn_thresholds`
        learns them from a project.
    fitter : an :class:`~core.fitting.AAMFitter` of ``model`` to reuse (built from ``settings``).
    """

    def __init__(self, model: FaceModel, settings: TrackSettings | Mapping | None = None,
                 thresholds: Thresholds | None = None, *, fitter: AAMFitter | None = None,
                 retry_fitter: AAMFitter | None = None):
        self.model, self.settings = model, TrackSettings.coerce(settings)
        self.fitter = fitter or self.settings.fitter(model)
        if thresholds is None:
            k = self.fitter.n_shape
            thresholds = Thresholds(None, chi2_quantile(self.settings.mahalanobis_quantile, k)
                                    if k else None).overridden(self.settings)
        self.thresholds = thresholds
        self._k = self.fitter.n_shape
        self._retry: AAMFitter | None = retry_fitter
        r = self.settings.retry_algorithm
        self._retry_wanted = bool(r) and r != self.fitter.algorithm

    @property
    def retry_fitter(self) -> AAMFitter | None:
        """The accurate fitter of failed frames (built on first use), or None."""
        if self._retry is None and self._retry_wanted:
            self._retry = self.settings.fitter(self.model, self.settings.retry_algorithm)
        return self._retry if self._retry_wanted else None

    def _assess(self, r: FitResult, prev: np.ndarray | None, check_jump: bool) -> _Fit:
        S = r.landmarks
        ok = np.isfinite(S).all()
        err = float(r.errors[-1]) if r.errors and ok else float("nan")
        d2 = mahalanobis(self.model, r.p, self._k) if ok else float("nan")
        jump = float(np.linalg.norm(S - prev, axis=1).mean()) if prev is not None and ok \
            else float("nan")
        bits = self.thresholds.check(err, d2, jump if check_jump else float("nan"))
        return _Fit(S, r.p, r.q, err, d2, jump, bits, bool(r.converged))

    def _severity(self, f: _Fit, check_jump: bool) -> float:
        return self.thresholds.severity(f.error, f.d2, f.jump if check_jump else np.nan)

    def _worse(self, a: _Fit, b: _Fit, check_jump: bool) -> bool:
        """Is fit ``a`` worse than ``b`` (larger largest value / threshold ratio)?"""
        return self._severity(a, check_jump) > self._severity(b, check_jump)

    def _flow(self, g0: np.ndarray, g1: np.ndarray, pts: np.ndarray) -> np.ndarray:
        s = self.settings
        kw = dict(winSize=(s.flow_window, s.flow_window), maxLevel=s.flow_levels,
                  criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.03))
        p0 = np.ascontiguousarray(pts, np.float32).reshape(-1, 1, 2)
        p1, st1, _ = cv2.calcOpticalFlowPyrLK(g0, g1, p0, None, **kw)
        p0b, st2, _ = cv2.calcOpticalFlowPyrLK(g1, g0, p1, None, **kw)
        good = (st1.ravel() == 1) & (st2.ravel() == 1) & \
            (np.linalg.norm((p0b - p0).reshape(-1, 2), axis=1) < 1.0)
        if good.sum() < len(pts) / 2:
            return pts
        d = (p1 - p0).reshape(-1, 2).astype(float)
        d[~good] = np.median(d[good], axis=0)
        return pts + d

    def _annotated(self, img, pts, prev) -> _Fit:
        r = self.fitter.fit(img, pts, fixed=(np.ones(len(pts), bool), pts), max_iters=0)
        f = self._assess(r, prev, False)
        f.landmarks, f.bits, f.converged, f.annotated = pts.copy(), f.bits & ~JUMP, True, True
        return f

    def track(self, frames, start: int = 0, stop: int | None = None,
              annotations: Mapping[int, np.ndarray] | None = None,
              progress: ProgressFn | None = None, cancel: CancelFn | None = None, *,
              initial: np.ndarray | None = None, fallback: np.ndarray | None = None
              ) -> TrackResult:
        """Track frames ``start .. stop - 1``.

        Parameters
        ----------
        frames : an object with ``frame(i)`` (and ``len``), e.g. a
            :class:`core.media.VideoReader`, read from ``start``; or an iterable yielding the
            frames ``start, start + 1, ...`` (H, W, 3) uint8 RGB, read until ``stop`` or its end.
        annotations : {frame: (N, 2)} user landmarks, taken as they are (NaN rows: the frame
            is fitted with its placed points fixed instead).
        progress, cancel : :mod:`core.media.progress` callbacks (cancelling raises ``Cancelled``).
        initial : start shape of the first frame (default: the nearest annotated frame's
            landmarks, else ``fallback``).
        fallback : re-initialisation shape when there is no annotated frame (default the mean
            shape at the mean pose of the model's training frames).
        """
        with single_threaded_blas():        # once for the whole run (each fit would, too)
            return self._track(frames, start, stop, annotations, progress, cancel, initial,
                               fallback)

    def _track(self, frames, start, stop, annotations, progress, cancel, initial, fallback
               ) -> TrackResult:
        rep, s = Reporter(progress, cancel), self.settings
        ann_all = {int(k): np.asarray(v, float) for k, v in (annotations or {}).items()}
        ann = {k: v for k, v in ann_all.items() if np.isfinite(v).all()}
        keys = np.array(sorted(ann), dtype=np.int64)
        fallback = mean_pose_start(self.model) if fallback is None else np.asarray(fallback, float)
        if hasattr(frames, "frame"):
            stop = len(frames) if stop is None else min(int(stop), len(frames))
            source: Iterable = (frames.frame(i) for i in range(start, stop))
        else:
            source = frames
        total = None if stop is None else max(int(stop) - int(start), 1)

        def nearest(i):
            return ann[int(keys[np.argmin(np.abs(keys - i))])] if len(keys) else None

        out: list[_Fit] = []
        prev = last_good = prev_grey = None
        prev_ok = False
        t0 = time.perf_counter()
        for k, img in enumerate(source):
            i = start + k
            if stop is not None and i >= stop:
                break
            if k % 5 == 0:
                rep.step(k / total if total else 0.0, f"tracking frame {i}")
            img = np.asarray(img)
            grey = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) if s.optical_flow and img.ndim == 3 \
                else (img if s.optical_flow else None)
            if i in ann:
                f = self._annotated(img, ann[i], prev)
                out.append(f)
                prev, last_good, prev_grey, prev_ok = f.landmarks, f.landmarks, grey, True
                continue
            fixed = None
            if i in ann_all:                       # partly placed: keep the placed points
                fixed = (np.isfinite(ann_all[i]).all(axis=1), ann_all[i])
            if prev is None and last_good is None:
                begin = initial if initial is not None else nearest(i)
                begin = fallback if begin is None else np.asarray(begin, float)
            elif prev_ok:
                begin = self._flow(prev_grey, grey, prev) if s.optical_flow else prev
            else:
                begin = last_good if last_good is not None else fallback
            f = self._assess(self.fitter.fit(img, begin, fixed=fixed), prev, prev_ok)
            found = f.bits
            again = self.retry_fitter if found else None
            if again is not None:
                c = self._assess(again.fit(img, begin, fixed=fixed), prev, prev_ok)
                if not c.bits:                  # the retry passes: kept, not for review
                    c.bits, found = RETRIED, 0
                    f = c
                elif self._worse(f, c, prev_ok):
                    f = c
            if found and s.reinit:
                tried = [f]
                refit = again or self.fitter
                for st in (nearest(i), fallback):
                    if st is None:
                        continue
                    c = self._assess(refit.fit(img, st, fixed=fixed), prev, prev_ok)
                    tried.append(c)
                    if not c.bits:
                        break
                f = tried[-1] if not tried[-1].bits else min(
                    tried, key=lambda c: self._severity(c, prev_ok))
                f.bits = found | REINIT | (f.bits | FAILED if f.bits else 0)
            elif found:
                f.bits |= FAILED
            out.append(f)
            prev, prev_grey, prev_ok = f.landmarks, grey, not f.bits & FAILED
            if prev_ok:
                last_good = f.landmarks
        rep.step(1.0, "tracked")
        return self._result(out, start, time.perf_counter() - t0)

    def _result(self, out: list[_Fit], start: int, seconds: float) -> TrackResult:
        n, N = len(out), self.model.n_points
        k, l = self.model.shape.n_modes, self.model.appearance.n_modes
        f32 = np.float32
        return TrackResult(
            frames=np.arange(start, start + n, dtype=np.int64),
            landmarks=np.array([f.landmarks for f in out], float).reshape(n, N, 2),
            p=np.array([f.p for f in out], f32).reshape(n, k),
            q=np.array([f.q for f in out], f32).reshape(n, l),
            error=np.array([f.error for f in out], f32),
            mahalanobis=np.array([f.d2 for f in out], f32),
            jump=np.array([f.jump for f in out], f32),
            flags=np.array([f.bits for f in out], np.uint8),
            converged=np.array([f.converged for f in out], bool),
            annotated=np.array([f.annotated for f in out], bool),
            thresholds=self.thresholds, seconds=float(seconds))


# ----------------------------------------------------------------------------- review
_REASONS = ((FAILED, "failed"), (HIGH_ERROR, "high error"), (OUTLIER, "outlier shape"),
            (JUMP, "jump"), (REINIT, "re-initialised"), (RETRIED, "retried"))


def suggest_frames(track_arrays: Mapping[str, np.ndarray], k: int = 20, *,
                   thresholds: Thresholds | None = None, include_annotated: bool = False,
                   min_gap: int = 0) -> list[tuple[int, str, float]]:
    """Frames worth review, most suspicious first: ``[(frame, reason, score)]``.

    ``score`` = the largest ratio value / threshold over ``error``, ``mahalanobis`` and
    ``jump`` (bounds from ``thresholds``, else the track's ``thresholds`` array, else robust
    ones from the track itself: median + 5 x 1.4826 MAD), + 1 for a FAILED frame, inf for a
    diverged fit (NaN error). ``reason`` names the frame's flags, or for an unflagged frame the
    measure nearest its bound. Annotated frames are left out unless ``include_annotated``;
    ``min_gap`` > 0 keeps the suggestions at least that many frames apart. Frames scoring 0
    are never suggested.
    """
    frames = np.asarray(track_arrays["frames"], np.int64)
    n = len(frames)
    flags = np.asarray(track_arrays.get("flags", np.zeros(n)), np.int64)
    annotated = np.asarray(track_arrays.get("annotated", np.zeros(n)), bool)
    names = ("error", "mahalanobis", "jump")
    bounds = thresholds.as_array() if thresholds is not None else np.asarray(
        track_arrays.get("thresholds", [np.nan] * 3), float)
    ratios = np.zeros((n, 3))
    for j, name in enumerate(names):
        v = np.asarray(track_arrays.get(name, np.full(n, np.nan)), float)
        t = bounds[j]
        if not (np.isfinite(t) and t > 0):
            fin = v[np.isfinite(v)]
            if len(fin) < 3:
                continue
            med = float(np.median(fin))
            t = med + 5 * 1.4826 * float(np.median(np.abs(fin - med))) + 1e-9
        ratios[:, j] = np.nan_to_num(v / t, nan=0.0)
        if name == "error":
            ratios[np.isnan(v) & ~annotated, j] = np.inf
    score = ratios.max(axis=1) + ((flags & FAILED) > 0)
    out: list[tuple[int, str, float]] = []
    for idx in np.argsort(-score, kind="stable"):
        if len(out) >= k or not score[idx] > 0:
            break
        if annotated[idx] and not include_annotated:
            continue
        if min_gap and any(abs(int(frames[idx]) - f) < min_gap for f, _, _ in out):
            continue
        why = [lab for bit, lab in _REASONS if flags[idx] & bit]
        if not why:
            j = int(np.argmax(ratios[idx]))
            why = [f"{names[j]} at {ratios[idx, j]:.0%} of its bound"]
        out.append((int(frames[idx]), ", ".join(why), float(score[idx])))
    return out
