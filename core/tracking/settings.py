"""What the tracker checks and how it is set: the per-frame flags, :class:`TrackSettings`,
the failure bounds (:class:`Thresholds`, learned by :mod:`core.tracking.learn`) and the shape
distance they bound. The rules themselves are in :mod:`core.tracking.tracker`'s docstring.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace
from typing import Mapping

import numpy as np
from scipy.special import gammaincinv

from core.fitting.fitter import AAMFitter
from core.model.face_model import FaceModel

__all__ = ["HIGH_ERROR", "OUTLIER", "JUMP", "REINIT", "FAILED", "RETRIED", "REDETECTED",
           "FLAG_NAMES", "CHECKS", "MIN_SHAPE_MODES", "TrackSettings", "Thresholds",
           "chi2_quantile", "mahalanobis"]

HIGH_ERROR, OUTLIER, JUMP, REINIT, FAILED, RETRIED, REDETECTED = 1, 2, 4, 8, 16, 32, 64
FLAG_NAMES = {HIGH_ERROR: "high_error", OUTLIER: "outlier", JUMP: "jump", REINIT: "reinit",
              FAILED: "failed", RETRIED: "retried", REDETECTED: "redetected"}
CHECKS = HIGH_ERROR | OUTLIER | JUMP
#: the fewest shape modes fitted (or all of a smaller model): pose, jaw and mouth need them
MIN_SHAPE_MODES = 5


@dataclass
class TrackSettings:
    """How to track. Fitter: ``algorithm``, ``n_levels``, ``max_iters``, ``eps`` (see
    :class:`core.fitting.AAMFitter`). ``optical_flow``: move the previous landmarks by LK flow
    (``flow_window`` px, ``flow_levels`` pyramid levels) before fitting; with
    ``velocity_start``, a frame is fitted first from the previous landmarks moved by their
    last step and the flow's start is computed only when that fit fails a check
    (:mod:`core.tracking.tracker`). ``reinit``:
    re-initialise failed frames. Thresholds: None = learned (module docstring).
    ``chunk_frames``: batch unit, a task of a worker (:mod:`core.tracking.batch`);
    ``store_frames``: storage and resume unit, a task's chunks stored one by one, each
    continuing from the previous one's last fit. ``perturbations``,
    ``seed``: threshold learning. ``retry_algorithm``: refit a failed frame with this
    algorithm before re-initialising (None or the same as ``algorithm``: no retry).
    ``shape_variance``: fit the leading shape modes explaining this fraction of the model's
    shape variance (None: all; module docstring). ``redetect``: start lost frames and
    unannotated media from the Haar face box too. ``calibration_runs``: held-out runs of
    threshold learning (0: the leave-one-out rule only). ``error_rise``: a residual above this
    multiple of the median of the last 25 accepted frames' is HIGH_ERROR too (None: off)."""

    algorithm: str = "project-out"
    n_levels: int = 2
    max_iters: int = 10
    eps: float = 0.05
    optical_flow: bool = True
    velocity_start: bool = True
    flow_window: int = 21
    flow_levels: int = 3
    reinit: bool = True
    retry_algorithm: str | None = "simultaneous"
    error_threshold: float | None = None
    mahalanobis_threshold: float | None = None
    mahalanobis_quantile: float = 0.999
    jump_threshold: float | None = None
    chunk_frames: int = 1000
    store_frames: int = 125
    perturbations: int = 2
    seed: int = 0
    shape_variance: float | None = 0.9
    error_rise: float | None = 2.0
    redetect: bool = True
    calibration_runs: int = 24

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

    def n_shape(self, model: FaceModel) -> int:
        """How many of ``model``'s shape modes are fitted (``shape_variance``, at least
        ``MIN_SHAPE_MODES`` or all the model has)."""
        k = model.shape.n_modes
        if self.shape_variance is None or k == 0:
            return k
        cum = np.cumsum(np.asarray(model.shape.pca.explained_variance_ratio, float))
        n = int(np.searchsorted(cum, float(self.shape_variance) - 1e-9) + 1)
        return int(min(k, max(n, MIN_SHAPE_MODES)))

    def fitter(self, model: FaceModel, algorithm: str | None = None) -> AAMFitter:
        return AAMFitter(model, algorithm=algorithm or self.algorithm, n_levels=self.n_levels,
                         max_iters=self.max_iters, eps=self.eps, n_shape=self.n_shape(model))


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
