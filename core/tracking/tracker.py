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
  (:class:`core.fitting.AAMFitter`). A media's first frame starts from ``initial`` or the
  nearest annotated frame; without either it is fitted from the model's template in the
  frame's Haar face box (:mod:`core.tracking.redetect`) and from ``fallback``
  (:mod:`core.tracking.batch`: the mean shape at the mean pose of the annotated frames of the
  talker's other media), and the better fit is kept (REDETECTED when it is the face box's).
* **Velocity start** (``TrackSettings.velocity_start``, on by default; issue #23): the flow
  was the largest part of a tracked frame once fitting was fast (``bench.bench_fit_profile``),
  so a frame is fitted first from the previous landmarks moved by their last step (constant
  velocity, :func:`velocity_start`) and the flow's start is computed only when that fit
  fails a check (then the better of the two fits is kept). On the 20 GRID reference clips
  (``bench.bench_track_real``'s model and thresholds) the 40 reference frames end 0.972 px
  (mean) / 2.753 px (95th percentile) / 1.164 px (lips) from the hand points against the
  flow's 0.972 / 2.759 / 1.164, with the same 29 frames flagged, at 626 against 344 frames/s
  per clip; half the last step (0.5) or none (0) gave 0.974 px.
* **Shape modes fitted**: the leading modes explaining ``TrackSettings.shape_variance`` (0.9)
  of the model's shape variance, at least ``MIN_SHAPE_MODES`` (None: all). Measured on the 40
  GRID reference frames (``bench.bench_track_real``, a model of 80 dlib frames, 21 modes):
  the 9 modes of 90% end 0.97 px from the hand points, 1.16 px on the lips, 29 frames of the
  20 clips flagged, 509 frames/s per clip; all 21 modes 0.95 / 1.12 px, 65 flagged, 402
  frames/s (the trailing modes of a few dozen noisy shapes mostly fit noise and make more
  fits look unusual). All modes diverged (39 px) until the fitter's per-vertex Jacobians were
  weighted by the triangles' areas. A fit that stops at the iteration cap with a larger
  residual than its start's is replaced by its start (:func:`fit_no_worse`).
* **Failure detection** on each fit: ``error`` = ``FitResult.errors[-1]`` (RMS grey-level
  residual at the final shape after the best appearance fit) above ``Thresholds.error``, or
  above both ``TrackSettings.error_rise`` (2) x the median residual of the last 25 accepted
  frames (once there are 5) and the leave-one-out bound of the training frames
  (``stats["error_loo_bound"]``, below): HIGH_ERROR. The second bound follows the clip:
  residuals of good fits differ between GRID clips by 3x (light), more than a grey block
  over the mouth raises them (2.4x on bbal7s); ``mahalanobis`` = ``sum_i p_i^2 / lambda_i``
  over the fitted shape modes above ``Thresholds.mahalanobis``: OUTLIER; ``jump`` = mean
  landmark displacement from the previous frame above ``Thresholds.jump``: JUMP (only checked when
  the previous frame was accepted).
* **On failure, first a retry** from the same start with the accurate algorithm
  (``TrackSettings.retry_algorithm``, default simultaneous inverse compositional): project-out
  fitting is fast but assumes the appearance variation is captured well enough to be projected
  out, which fails first on a model of a few frames (on the carphone clip with five annotated
  frames, project-out alone lost the tilted, open-mouthed head in 27 of 120 frames before the
  fitter's Jacobians were area-weighted, and in none since; the retry still rescues a few
  frames there). A retry that passes every check is kept, flagged RETRIED only (not for review).
* **Then re-initialisation**: the frame is refitted (with the retry algorithm, if any) from the
  nearest annotated frame's landmarks, from the template in the frame's Haar face box (the
  box nearest the last accepted landmarks, without them first among boxes of the talker's
  usual size, ``fallback``'s: :func:`core.tracking.redetect.face_box_starts`;
  ``TrackSettings.redetect``) and from
  ``fallback``; of these fits and the failed one, the one with the smallest largest value /
  threshold ratio is kept (REINIT, and REDETECTED if it started from the face box), flagged
  FAILED as well if it still fails a check; the next frame then starts from the last accepted
  landmarks, without flow.

Flags (uint8 bits): HIGH_ERROR 1, OUTLIER 2, JUMP 4 (found on the frame's first fit, and on the
kept one if it failed; not kept when the retry passed), REINIT 8, FAILED 16 (the kept result
still fails a check), RETRIED 32 (the accurate algorithm was needed), REDETECTED 64 (the kept
fit started from the Haar face box). User frames
are marked in the separate ``annotated`` array (they can carry HIGH_ERROR / OUTLIER, for review,
never REINIT / FAILED).

Thresholds (:func:`learn_thresholds`)
--------------------------------------
The annotated frames used are those of the model's talker(s) (the media of its training
frames, by ``source`` attribute, else name: one person per model). Bounds from the model's own
training frames are too tight for video it never saw, so where the talker has frames that are
not annotated, ``error`` and ``mahalanobis`` are learned from those (*held-out* fits, below);
the leave-one-out rule is the fallback.

* **held-out fits** (``TrackSettings.calibration_runs``, 24): runs of three consecutive
  unannotated frames drawn at random from the talker's media; the first is fitted from the
  Haar face box and from the mean pose of the annotated frames (the lower residual kept), the
  next two each from the fit before, as tracking does. Their values on the 2nd and 3rd frames
  give ``error`` = ``exp(median + 5 x 1.4826 MAD)`` of the log residuals (robust, and on a log
  scale as a clip's light scales its residuals; some fits of the sample fail), at most 3 x
  the leave-one-out bound below (a sample of mostly failed fits: 5 carphone frames), and
  ``mahalanobis`` = the chi-square quantile below scaled by median(d2) / chi-square median (at
  least 1): held-out shapes spread more than the training set on the same modes.
* ``error`` (no held-out frames; its bound is kept in ``stats["error_loo_bound"]``): every
  such annotated frame is fitted from its own landmarks perturbed slightly (0.25 sd per
  shape mode, 2% of the face width of translation, +-2% scale, +-2 degrees; ``perturbations``
  starts per frame). The residual of each fitted appearance is measured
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
from dataclasses import dataclass, replace
from typing import Iterable, Mapping

import cv2
import numpy as np

from core.fitting.blas import single_threaded_blas
from core.fitting.fitter import AAMFitter, FitResult
from core.media.progress import CancelFn, ProgressFn, Reporter
from core.model.face_model import FaceModel
from core.shape.align import Similarity
from core.tracking.redetect import face_box_starts
from core.tracking.review import suggest_frames
from core.tracking.settings import (CHECKS, FAILED, FLAG_NAMES, HIGH_ERROR, JUMP, OUTLIER,
                                    REDETECTED, REINIT, RETRIED, Thresholds, TrackSettings,
                                    chi2_quantile, mahalanobis)

__all__ = ["HIGH_ERROR", "OUTLIER", "JUMP", "REINIT", "FAILED", "RETRIED", "REDETECTED",
           "FLAG_NAMES", "CHECKS", "TrackSettings", "Thresholds", "TrackResult", "Tracker",
           "mahalanobis",
           "chi2_quantile", "suggest_frames", "mean_pose_start", "fit_no_worse"]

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


def velocity_start(prev: np.ndarray, before: np.ndarray | None) -> np.ndarray:
    """The previous frame's landmarks ``prev`` (n, 2) moved by their last step (from
    ``before``, the frame before it; ``prev`` itself when there is none): a constant-velocity
    prediction of the next frame's."""
    return prev if before is None else prev + (prev - before)


def fit_no_worse(fitter: AAMFitter, image: np.ndarray, start: np.ndarray, fixed=None
                 ) -> FitResult:
    """``fitter.fit(image, start)``, or, when that stopped at the iteration cap with a larger
    residual than its start's, the start projected onto the model (a fit of 0 iterations).
    The fitter takes every
    Gauss-Newton step, and on real video a step can climb (GRID bbaf3s frame 18 fitted from
    its hand points: residual 6.8 -> 10.2 grey levels, 1.6 px away from them)."""
    r = fitter.fit(image, start, fixed=fixed)
    if r.converged:                     # only a fit stopped by the iteration cap is checked
        return r
    r0 = fitter.fit(image, start, fixed=fixed, max_iters=0)
    if r0.errors and np.isfinite(r0.errors[-1]) and not r.errors[-1] <= r0.errors[-1]:
        return r0
    return r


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
    result: FitResult          # its ``q`` is read only for the fits kept (it costs ~0.2 ms)
    error: float
    d2: float
    jump: float
    bits: int
    converged: bool
    annotated: bool = False
    q: np.ndarray | None = None

    def keep(self) -> "_Fit":
        """The frame's kept fit: its appearance parameters read now, the image let go."""
        if self.result is not None:
            self.q, self.result = self.result.q, None
        return self


class _Frame:
    """One frame's fits and face boxes, each made once: a fit asked for again with the same
    fitter from the same start (the re-initialisation's start from ``fallback`` or the face box
    is often the retry's, and the first frame's box is searched again when its fit fails) is
    the one made before (fitting is deterministic): a lost frame with no good frame before it
    pays 3 fits instead of 4, a failed first frame one face search instead of two. Fits are
    assessed against the previous frame (``prev``, ``check_jump``), as every fit of a frame
    is."""

    def __init__(self, tracker: "Tracker", img, fixed, prev, check_jump: bool):
        self.tracker, self.img, self.fixed = tracker, img, fixed
        self.prev, self.check_jump = prev, check_jump
        self._fits: list[tuple[AAMFitter, np.ndarray, _Fit]] = []
        self._boxes: list[tuple[object, object, list]] = []

    def fit(self, fitter: AAMFitter, start) -> _Fit:
        """``fitter``'s fit from ``start``, assessed (before any flag of it is changed)."""
        st = np.asarray(start, float)
        for fz, sz, done in self._fits:
            if fz is fitter and np.array_equal(sz, st):
                return done
        t = self.tracker
        done = t._assess(fit_no_worse(fitter, self.img, st, self.fixed), self.prev,
                         self.check_jump)
        self._fits.append((fitter, st.copy(), done))
        return done

    def boxes(self, near, hint) -> list[np.ndarray]:
        """:meth:`Tracker._boxes` of this frame."""
        for nz, hz, done in self._boxes:
            if nz is near and hz is hint:
                return done
        done = self.tracker._boxes(self.img, near, hint)
        self._boxes.append((near, hint, done))
        return done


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
        self.thresholds = self._now = thresholds
        self._recent: list[float] = []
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
        bits = self._now.check(err, d2, jump if check_jump else float("nan"))
        return _Fit(S, r.p, r, err, d2, jump, bits, bool(r.converged))

    def _accept(self, f: _Fit) -> None:
        """Note an accepted frame's residual; the error bound of the next frames becomes
        ``min(thresholds.error, max(error_rise x median of the last 25 accepted residuals,
        the leave-one-out bound))``."""
        if not np.isfinite(f.error) or not self.settings.error_rise:
            return
        self._recent = (self._recent + [f.error])[-25:]
        if len(self._recent) >= 5:
            local = float(self.settings.error_rise * np.median(self._recent))
            local = max(local, float(self.thresholds.stats.get("error_loo_bound", 0.0)))
            bound = local if self.thresholds.error is None else min(self.thresholds.error, local)
            self._now = replace(self.thresholds, error=bound)

    def _severity(self, f: _Fit, check_jump: bool) -> float:
        return self._now.severity(f.error, f.d2, f.jump if check_jump else np.nan)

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

    def _boxes(self, img: np.ndarray, near: np.ndarray | None, hint: np.ndarray | None = None
               ) -> list[np.ndarray]:
        """Start shapes from the frame's Haar face box (nearest ``near``; without it, boxes
        of about the size of ``hint``, the fallback shape, are searched first), if
        re-detecting."""
        if not self.settings.redetect:
            return []
        return face_box_starts(img, self.model, near=near, size_hint=hint)

    def _first(self, frame: "_Frame", fallback) -> tuple[_Fit, np.ndarray, bool]:
        """A media's first frame without annotations: the better of the fits from the face
        box and from ``fallback`` (fit, its start, whether the face box won)."""
        tried = [(b, True) for b in frame.boxes(None, fallback)] + [(fallback, False)]
        fits = [(frame.fit(self.fitter, st), st, d) for st, d in tried]
        return min(fits, key=lambda c: self._severity(c[0], False))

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
        self._now, self._recent = self.thresholds, []
        prev = last_good = prev_grey = before_prev = None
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
                out.append(f.keep())
                before_prev = None
                prev, last_good, prev_grey, prev_ok = f.landmarks, f.landmarks, grey, True
                continue
            fixed = None
            if i in ann_all:                       # partly placed: keep the placed points
                fixed = (np.isfinite(ann_all[i]).all(axis=1), ann_all[i])
            frame = _Frame(self, img, fixed, prev, prev_ok)
            detected = False
            f = None
            if prev is None and last_good is None:
                begin = initial if initial is not None else nearest(i)
                if begin is None:                  # no annotated frame: face box or fallback
                    f, begin, detected = self._first(frame, fallback)
                begin = np.asarray(begin, float)
            elif prev_ok and s.optical_flow and s.velocity_start:
                # the previous shape moved by its last step: fitted first; the flow's start
                # only when that fit fails a check
                begin = velocity_start(prev, before_prev)
                f = frame.fit(self.fitter, begin)
                if f.bits:
                    begin = self._flow(prev_grey, grey, prev)
                    g = frame.fit(self.fitter, begin)
                    if not self._worse(g, f, prev_ok):
                        f = g
            elif prev_ok:
                begin = self._flow(prev_grey, grey, prev) if s.optical_flow else prev
            else:
                begin = last_good if last_good is not None else fallback
            if not detected and f is None:
                f = frame.fit(self.fitter, begin)
            found = f.bits
            again = self.retry_fitter if found else None
            if again is not None:
                c = frame.fit(again, begin)
                if not c.bits:                  # the retry passes: kept, not for review
                    c.bits, found = RETRIED, 0
                    f = c
                elif self._worse(f, c, prev_ok):
                    f = c
            if found and s.reinit:
                refit = again or self.fitter
                starts = [(nearest(i), 0)] + [(b, REDETECTED) for b in frame.boxes(
                    last_good, fallback)] + [(fallback, 0)]
                tried = [(f, REDETECTED if detected else 0)] + [
                    (frame.fit(refit, st), bit) for st, bit in starts if st is not None]
                f, bit = min(tried, key=lambda c: self._severity(c[0], prev_ok))
                f.bits = found | REINIT | bit | (f.bits | FAILED if f.bits else 0)
            elif found:
                f.bits |= FAILED | (REDETECTED if detected else 0)
            elif detected:
                f.bits |= REDETECTED
            out.append(f.keep())
            before_prev = prev if prev_ok and not f.bits & FAILED else None
            prev, prev_grey, prev_ok = f.landmarks, grey, not f.bits & FAILED
            if prev_ok:
                last_good = f.landmarks
                self._accept(f)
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
            q=np.array([f.keep().q for f in out], f32).reshape(n, l),
            error=np.array([f.error for f in out], f32),
            mahalanobis=np.array([f.d2 for f in out], f32),
            jump=np.array([f.jump for f in out], f32),
            flags=np.array([f.bits for f in out], np.uint8),
            converged=np.array([f.converged for f in out], bool),
            annotated=np.array([f.annotated for f in out], bool),
            thresholds=self.thresholds, seconds=float(seconds))
