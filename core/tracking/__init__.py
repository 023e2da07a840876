"""Tracking video (paper Section 3): the per-frame tracker with failure detection, a retry
with the accurate fitter and re-initialisation; thresholds learned from the annotated frames;
a project's media tracked in parallel processes or on a Dask cluster, stored chunk by chunk
and resumable.

Takes a project's media and a model (:mod:`core.store`, :mod:`core.fitting`); gives per-frame
landmarks, parameters and flags, stored as predicted landmark sets and tracks.
"""
from core._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "tracker": ["HIGH_ERROR", "OUTLIER", "JUMP", "REINIT", "FAILED", "RETRIED", "FLAG_NAMES",
                "CHECKS", "TrackSettings", "Thresholds", "TrackResult", "Tracker", "mahalanobis",
                "chi2_quantile", "suggest_frames", "mean_pose_start"],
    "learn": ["learn_thresholds", "model_sources", "MAX_LEARNING_FRAMES"],
    "batch": ["track_media", "track_range", "TrackSummary", "load_track", "run_batch",
              "run_chunk", "plan_chunks", "coverage", "TrackError"],
})
