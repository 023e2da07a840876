"""The avatar's picture: an RGB image drawn scaled into the widget (no GL surface needed,
so it works offscreen). A drag emits how far the mouse moved (to turn the head); a click
emits where it landed in image pixels (the correspondence editor picks vertices with it)."""
from __future__ import annotations

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

__all__ = ["AvatarCanvas", "to_qimage"]


def to_qimage(img: np.ndarray) -> QtGui.QImage:
    """A deep-copied QImage of an (H, W, 3) uint8 RGB array."""
    img = np.ascontiguousarray(img, np.uint8)
    h, w = img.shape[:2]
    return QtGui.QImage(img.data, w, h, 3 * w, QtGui.QImage.Format.Format_RGB888).copy()


class AvatarCanvas(QtWidgets.QWidget):
    """Shows one image, aspect kept, centred.

    Signals: ``dragged(float dx, float dy)`` widget pixels since the last move while the left
    button is held; ``clicked(float x, float y)`` image pixels of a click without a drag.
    """

    dragged = QtCore.Signal(float, float)
    clicked = QtCore.Signal(float, float)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setMinimumSize(240, 240)
        self.setSizePolicy(QtWidgets.QSizePolicy.Policy.Expanding,
                           QtWidgets.QSizePolicy.Policy.Expanding)
        self._image: QtGui.QImage | None = None
        self._last: QtCore.QPointF | None = None
        self._moved = 0.0
        self.setCursor(QtCore.Qt.CursorShape.OpenHandCursor)

    def set_image(self, img: np.ndarray) -> None:
        self._image = to_qimage(img)
        self.update()

    def image_rect(self) -> QtCore.QRectF:
        """Where the image is drawn in the widget."""
        if self._image is None:
            return QtCore.QRectF()
        iw, ih = self._image.width(), self._image.height()
        s = min(self.width() / iw, self.height() / ih)
        return QtCore.QRectF((self.width() - iw * s) / 2, (self.height() - ih * s) / 2,
                             iw * s, ih * s)

    def to_image(self, pos: QtCore.QPointF) -> tuple[float, float]:
        r = self.image_rect()
        s = r.width() / self._image.width()
        return (pos.x() - r.x()) / s - 0.5, (pos.y() - r.y()) / s - 0.5

    def paintEvent(self, event) -> None:
        p = QtGui.QPainter(self)
        p.fillRect(self.rect(), QtGui.QColor(20, 20, 20))
        if self._image is not None:
            p.setRenderHint(QtGui.QPainter.RenderHint.SmoothPixmapTransform)
            p.drawImage(self.image_rect(), self._image)
        p.end()

    def mousePressEvent(self, e) -> None:
        if e.button() == QtCore.Qt.MouseButton.LeftButton:
            self._last, self._moved = e.position(), 0.0
            self.setCursor(QtCore.Qt.CursorShape.ClosedHandCursor)

    def mouseMoveEvent(self, e) -> None:
        if self._last is not None:
            d = e.position() - self._last
            self._last = e.position()
            self._moved += abs(d.x()) + abs(d.y())
            self.dragged.emit(d.x(), d.y())

    def mouseReleaseEvent(self, e) -> None:
        if self._last is not None and e.button() == QtCore.Qt.MouseButton.LeftButton:
            if self._moved < 3 and self._image is not None:
                self.clicked.emit(*self.to_image(e.position()))
            self._last = None
            self.setCursor(QtCore.Qt.CursorShape.OpenHandCursor)
