"""Finding the face again: starting shapes for the tracker from OpenCV's Haar face box.

A lost frame (every check failed, no annotated frame near) and a media's first frame without
any annotated frame are started from the model's scheme template placed in the frame's Haar
face box (:func:`core.shape.placement.detect_faces` and :func:`core.shape.placement.place_template`,
the placement the Annotate view uses for a first shape: ~6 px mean from hand points on GRID,
within the AAM fit's reach). :class:`core.tracking.Tracker` fits each candidate and keeps the
one its own checks like best.

Shapes are ``(n_points, 2)`` float image pixels, x then y; boxes ``(x, y, w, h)`` pixels.
"""
from __future__ import annotations

import numpy as np

from core.model.face_model import FaceModel
from core.shape.landmarks import SchemeError
from core.shape.placement import detect_faces, load_template

__all__ = ["face_box_starts", "template_for"]

_NO_LIMIT = 1e6     # px: a largest box side no image reaches
#: the smallest box searched, x the landmarks' width (of ``near`` or ``size_hint``). GRID boxes
#: are 1.25-1.57x it; the rectangles the detector groups into a box lie within ~20% of it, so
#: none is smaller: 0.75 gives the boxes 0.6 did (every box equal on 540 frames of the first 60
#: GRID clips, searched from the last frame's landmarks and from the talker's usual size, and
#: on 332 frames of 83 other clips from the usual size) in 12 against 17 ms.
SMALLEST = 0.75


def template_for(model: FaceModel):
    """The shipped face template of the model's scheme (:func:`load_template`), or None when
    the model has no scheme or no template ships for it (then nothing is re-detected)."""
    if model.scheme is None:
        return None
    try:
        t = load_template(model.scheme)
    except SchemeError:
        return None
    return t if len(t.points) == model.n_points else None


def face_box_starts(image: np.ndarray, model: FaceModel, *, near: np.ndarray | None = None,
                    max_faces: int = 1, size_hint: np.ndarray | None = None
                    ) -> list[np.ndarray]:
    """Start shapes from the Haar face boxes of ``image``.

    Parameters
    ----------
    image : (H, W, 3) uint8 RGB (or (H, W) grey).
    model : the face model (its scheme picks the template).
    near : optional (n_points, 2) px, e.g. the last good landmarks: boxes whose centre is
        nearest their centre come first (default: the largest box first), and only boxes of
        :data:`SMALLEST` (0.75) to 1.8x their width are searched (3.3x faster on GRID frames
        than every size).
    max_faces : at most this many boxes are used.
    size_hint : optional (n_points, 2) px of the talker's usual face (e.g. the tracker's
        ``fallback``), used when ``near`` is unknown: boxes smaller than :data:`SMALLEST` x
        its width are not searched first (the small scales are most of the detector's time:
        12 against 39 ms on a GRID frame); only when that finds no face is the whole range
        searched. The largest box is the same: with no upper limit the clusters the detector
        groups keep every rectangle (on 245 GRID frames of 50 clips, every box equal to the
        full search's), whereas an upper limit, as ``near`` sets, moves boxes by 1-3 px.

    Returns
    -------
    list of (n_points, 2) float px, the template placed in each box (empty when the detector
    finds no face or the scheme has no template).
    """
    tmpl = template_for(model)
    if tmpl is None:
        return []
    known = near is not None and np.isfinite(near).all()
    width = float(np.ptp(np.asarray(near, float)[:, 0])) if known else 0.0
    hint = np.asarray(size_hint, float) if size_hint is not None and not known else None
    least = float(np.ptp(hint[:, 0])) if hint is not None and np.isfinite(hint).all() else 0.0
    if width > 8:       # the face keeps its size from frame to frame; its position may jump
        boxes = detect_faces(image, sizes=(SMALLEST * width, 1.8 * width))
    elif least > 8:     # the talker's usual size: smaller boxes only if none is found
        boxes = detect_faces(image, sizes=(SMALLEST * least, _NO_LIMIT))
        if not len(boxes):
            boxes = detect_faces(image)
    else:
        boxes = detect_faces(image)
    if not len(boxes):
        return []
    if known:
        c = np.asarray(near, float).mean(axis=0)
        centres = boxes[:, :2] + boxes[:, 2:] / 2
        boxes = boxes[np.argsort(np.linalg.norm(centres - c, axis=1), kind="stable")]
    return [tmpl.in_box(b) for b in boxes[: max(int(max_faces), 1)]]
