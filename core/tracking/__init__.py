"""Tracking video (paper Section 3): the per-frame tracker with failure detection, a retry
with the accurate fitter and re-initialisation; thresholds learned from the annotated frames;
a project's media tracked in parallel processes or on a Dask cluster, stored chunk by chunk
and resumable.

Takes a project's media and a model (:mod:`core.store`, :mod:`core.fitting`); gives per-frame
landmarks, parameters and flags, stored as predicted landmark sets and tracks.
"""
from core._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "settings": ["HIGH_ERROR", "OUTLIER", "JUMP", "REINIT", "FAILED", "RETRIED", "REDETECTED",
                 "FLAG_NAMES", "CHECKS", "MIN_SHAPE_MODES", "TrackSettings", "Thresholds",
                 "mahalanobis", "chi2_quantile"],
    "tracker": ["TrackResult", "Tracker", "mean_pose_start", "fit_no_worse"],
    "review": ["suggest_frames"],
    "learn": ["learn_thresholds", "model_sources", "MAX_LEARNING_FRAMES"],
    "tracks": ["track_media", "track_range", "TrackSummary", "load_track", "plan_chunks",
               "coverage", "TrackError"],
    "batch": ["run_batch", "run_chunk"],
})
