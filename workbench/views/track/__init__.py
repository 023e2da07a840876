"""The Track view: track a media with the current model and review the result -- the fitted
shape over each frame, a per-frame fit-error strip with the flagged frames marked, keys to
step between them -- then correct a frame, refit it, re-track from there, accept a good fit, or
promote the corrections to training frames and retrain and re-track. It is the Annotate view
(same editing, same undoable commands) plus the track.
"""
from workbench.views.track.view import TrackView

__all__ = ["TrackView"]
