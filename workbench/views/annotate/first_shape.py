"""A first shape without a model: the scheme's template placed in the face box that OpenCV's
Haar cascade finds on the frame (the largest if several), or, when it finds none or the user
asks, in a box the user drags around the face (:mod:`core.shape.placement`).

The tool holds one bit of state (waiting for a dragged box) and emits signals; the view
turns ``placed`` into one undoable command and, with a model, fits it from there.
"""
from __future__ import annotations

import numpy as np
from PySide6 import QtCore

from core.shape import SchemeError, detect_faces, place_template

__all__ = ["FirstShapeTool"]


class FirstShapeTool(QtCore.QObject):
    """Detect-or-drag placement of a scheme's template.

    Signals
    -------
    placed(object, str) : (n_points, 2) image pixels of the template, and how it was placed.
    waiting(bool) : waiting for the user to drag a face box (True), or not any more (False).
    message(str) : something to tell the user (status bar).
    """

    placed = QtCore.Signal(object, str)
    waiting = QtCore.Signal(bool)
    message = QtCore.Signal(str)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.scheme = None
        self.is_waiting = False
        self.last_boxes = np.zeros((0, 4))

    def detect(self, image: np.ndarray | None, scheme) -> None:
        """Find faces on ``image`` (H, W, 3) and place ``scheme``'s template in the largest;
        none found: say so and wait for a dragged box."""
        if image is None:
            self.message.emit("No frame shown yet to find a face on")
            return
        if not template_available(scheme):
            self.message.emit(f"No template shape for scheme {scheme.name}: place the points "
                              "by clicking")
            return
        self.scheme = scheme
        self.last_boxes = detect_faces(image)
        if not len(self.last_boxes):
            self.ask_box(scheme, "No face found by the detector: drag a box around the face")
            return
        x, y, w, h = self.last_boxes[0]
        more = f" (the largest of {len(self.last_boxes)})" if len(self.last_boxes) > 1 else ""
        self._place(place_template(self.last_boxes[0], scheme),
                    f"in the face box found at x {x:.0f}, y {y:.0f}, {w:.0f} px wide{more}")

    def ask_box(self, scheme, why: str = "Drag a box around the face") -> None:
        """Wait for :meth:`take_box` (the overlay's box mode)."""
        if not template_available(scheme):
            self.message.emit(f"No template shape for scheme {scheme.name}: place the points "
                              "by clicking")
            return
        self.scheme = scheme
        self.is_waiting = True
        self.waiting.emit(True)
        self.message.emit(f"{why} (brows to chin, jaw edge to jaw edge); Esc cancels")

    def take_box(self, rect: QtCore.QRectF) -> None:
        """A box the user dragged (image pixels): place the template's landmarks to fill it."""
        if not self.is_waiting:
            return
        if rect.width() < 4 or rect.height() < 4:
            self.message.emit("That box is too small: drag from one corner of the face to the "
                              "opposite one")
            return
        self.cancel()
        self._place(place_template((rect.x(), rect.y(), rect.width(), rect.height()),
                                   self.scheme, kind="landmarks"), "in the box you dragged")

    def cancel(self) -> None:
        if self.is_waiting:
            self.is_waiting = False
            self.waiting.emit(False)

    def _place(self, points: np.ndarray, how: str) -> None:
        self.placed.emit(np.asarray(points, float), how)


def template_available(scheme) -> bool:
    """Whether ``scheme`` has a template to place (ibug68 and its subsets)."""
    from core.shape import load_template

    try:
        load_template(scheme)
    except SchemeError:
        return False
    return True
