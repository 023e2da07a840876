"""The Annotate view: place, drag, select, transform and flag (occluded) landmarks on a
media's video frames, copy them from an earlier frame, propagate them to the next by optical
flow or fit the current model to them, and import or export them as ``.pts`` / LJSON files;
every edit is an undoable command, stored at once. The Track view is built on it.
"""
from workbench.views.annotate.view import AnnotateView

__all__ = ["AnnotateView"]
