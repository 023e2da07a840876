"""The Annotate view's hint line: what a click will do where the mouse is, said before the
click (place the next point, or select the point under the mouse), and the frame's state.

Plain functions of the scheme and the shown landmarks, so the text is testable without a
window; the view calls them whenever the hovered marker or the landmarks change.
"""
from __future__ import annotations

import numpy as np

__all__ = ["point_label", "next_point", "click_action", "frame_state", "BOX_HINT"]

BOX_HINT = ("Drag a box around the face, brows to chin and jaw edge to jaw edge, to place the "
            "first shape in it; Esc cancels.")


def point_label(scheme, i: int) -> str:
    """``"point 61 (inner lip, inner upper right)"``: number (0-based, as the diagram in Help
    and the legend), group and name ("right" is the subject's right, on the image's left)."""
    name = scheme.point_names[i].replace("_", " ")
    group = (scheme.group_of(i) or "").replace("_", " ")
    if not group or name.startswith(group):
        return f"point {i} ({name})"
    return f"point {i} ({group}, {name})"


def next_point(points: np.ndarray | None, n_points: int) -> int:
    """The point the next click places: the first unplaced (NaN) one; -1 when all are placed.
    ``points`` (n_points, 2) image pixels, or None (nothing placed yet)."""
    if points is None:
        return 0 if n_points else -1
    todo = np.flatnonzero(~np.isfinite(points).all(axis=1))
    return int(todo[0]) if len(todo) else -1


def click_action(scheme, editable, hovered: int, predicted: bool = False,
                 over_image: bool = True) -> str:
    """What a left click does now.

    Parameters
    ----------
    scheme : the frame's scheme.
    editable : (n_points, 2) points a click edits (the user's, else the prediction), or None.
    hovered : the marker under the mouse (-1: none); the overlay's hit test.
    predicted : the shown points are a prediction (editing them makes a correction).
    over_image : the mouse is over the image (else: said for a click on the image).
    """
    if hovered >= 0:
        what = "drag to correct it" if predicted else "drag to move it; Ctrl+click adds it"
        return f"click: select {point_label(scheme, hovered)}; {what}"
    where = "click" if over_image else "click on the image"
    k = next_point(editable, scheme.n_points)
    if k < 0:
        return f"{where}: clear the selection (every point is placed)"
    return f"{where}: place {point_label(scheme, k)}"


def frame_state(scheme, state, predicted, n_selected: int, kind: str = "predicted") -> str:
    """The shown frame's landmarks in a sentence (``state`` and ``predicted`` are
    :class:`~workbench.commands.LandmarkState` or None; ``kind`` of ``predicted``:
    ``predicted`` (the tracker's fit), ``detected`` (a proposal) or ``template`` (a placed
    template, untouched))."""
    if state is None:
        if predicted is not None and kind == "template":
            return ("Template in grey, not yet a training frame: drag points onto the face to "
                    "correct it, F fits the model, A accepts it as it is.")
        if predicted is not None and kind == "detected":
            return ("Proposal (dlib) in grey: A accepts it as it is, dragging a point corrects "
                    "it.")
        if predicted is not None:
            return "Predicted points in grey: drag one to correct them, or edit them."
        return ("Not annotated: I places a first shape (face detector, or Shift+I and drag a "
                "box), D proposes points with dlib, C copies the previous annotated frame.")
    placed = int(np.isfinite(state.points).all(axis=1).sum())
    n = len(state.points)
    if placed < n:
        return f"{placed} of {n} points placed; Ctrl+Z undoes, Ctrl+Y redoes."
    return f"All {n} points placed ({state.provenance}); {n_selected} selected."
