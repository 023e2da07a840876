"""The Annotate view: place, drag, select, transform and flag (occluded) landmarks on a
media's video frames, copy them from an earlier frame, propagate them to the next by optical
flow or fit the current model to them, place a first shape (the scheme's template in the
face the detector finds, or in a dragged box), and import or export them as ``.pts`` / LJSON
files; every edit is an undoable command, stored at once. A click on a marker selects, any
other click places the next point, and the hint line says which before the click; a legend
names the colours and Help shows the scheme's numbered diagram. The Track view is built on it.
"""
from workbench.views.annotate.view import AnnotateView

__all__ = ["AnnotateView"]
