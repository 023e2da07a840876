"""pyqtgraph items for landmarks. They draw what they are given and emit signals; they hold no
application state (the annotation view owns the points, the store persists them).
"""
from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

__all__ = ["LandmarkOverlay"]

OCCLUDED, FIXED = 1, 2
_PICK_PX = 7.0  # screen pixels within which a click picks a point


class LandmarkOverlay(pg.GraphicsObject):
    """Points, contours, selection and hover names over an image, in image coordinates.

    Signals
    -------
    pointPressed(int, object) : a point was clicked (index, Qt keyboard modifiers).
    emptyClicked(float, float, object) : a click away from every point (x, y, modifiers).
    dragStarted(int) : a drag began on point ``index``.
    dragMoved(float, float) : the drag moved by (dx, dy) image pixels since it started.
    dragFinished() : the mouse was released (commit the move).
    rubberBand(object) : a Shift-drag on empty space selected this QRectF (image coordinates).
    """

    pointPressed = QtCore.Signal(int, object)
    emptyClicked = QtCore.Signal(float, float, object)
    dragStarted = QtCore.Signal(int)
    dragMoved = QtCore.Signal(float, float)
    dragFinished = QtCore.Signal()
    rubberBand = QtCore.Signal(object)

    def __init__(self, parent=None):
        super().__init__(parent)
        self._points = np.zeros((0, 2))
        self._flags = np.zeros(0, np.uint8)
        self._selected = np.zeros(0, bool)
        self._edges = np.zeros((0, 2), int)
        self._names: tuple[str, ...] = ()
        self._editable, self._muted = True, False
        self._drag_from = None
        self._band = None
        self.lines = pg.PlotCurveItem(pen=pg.mkPen((80, 220, 255), width=1.5), connect="pairs",
                                      parent=self)
        self.scatter = pg.ScatterPlotItem(size=7, pxMode=True, hoverable=True, tip=self._tip)
        self.scatter.setParentItem(self)
        self.band_item = QtWidgets.QGraphicsRectItem(self)
        self.band_item.setPen(pg.mkPen((255, 255, 255), width=1, style=QtCore.Qt.PenStyle.DashLine))
        self.band_item.setVisible(False)
        self.setAcceptHoverEvents(True)

    # --- display ------------------------------------------------------------------------
    def set_data(self, points: np.ndarray, flags: np.ndarray | None = None,
                 selected: np.ndarray | None = None, edges: np.ndarray | None = None,
                 names: tuple[str, ...] | None = None, editable: bool = True,
                 muted: bool = False) -> None:
        """Show ``points`` (n, 2) image pixels (NaN = not placed yet); ``muted`` draws them
        in grey (a prediction, still draggable: editing it makes a correction)."""
        self._points = np.asarray(points, dtype=float).reshape(-1, 2)
        n = len(self._points)
        self._flags = np.zeros(n, np.uint8) if flags is None else np.asarray(flags, np.uint8)
        self._selected = np.zeros(n, bool) if selected is None else np.asarray(selected, bool)
        if edges is not None:
            self._edges = np.asarray(edges, int).reshape(-1, 2)
        if names is not None:
            self._names = tuple(names)
        self._editable, self._muted = editable, muted
        self.lines.setPen(pg.mkPen((175, 175, 175) if muted else (80, 220, 255), width=1.5))
        self._redraw()

    def _redraw(self) -> None:
        pts = self._points
        ok = np.isfinite(pts).all(axis=1)
        e = self._edges
        if len(e) and len(ok):
            e = e[(e < len(ok)).all(axis=1)]
            e = e[ok[e].all(axis=1)]
        else:
            e = e[:0]
        if len(e):
            seg = pts[e.ravel()]
            self.lines.setData(seg[:, 0], seg[:, 1])
        else:
            self.lines.setData([], [])
        idx = np.flatnonzero(ok)
        brushes, pens, symbols = [], [], []
        for i in idx:
            f = self._flags[i]
            if not self._editable or (self._muted and not self._selected[i]):
                colour = (170, 170, 170) if not self._editable else (215, 215, 215)
            elif self._selected[i]:
                colour = (255, 60, 60)
            elif f & FIXED:
                colour = (80, 255, 120)
            else:
                colour = (255, 200, 0)
            brushes.append(pg.mkBrush(*colour) if not f & OCCLUDED else pg.mkBrush(0, 0, 0, 0))
            pens.append(pg.mkPen(colour if f & OCCLUDED else (0, 0, 0), width=1.5))
            symbols.append("x" if f & OCCLUDED else "o")
        self.scatter.setData(x=pts[idx, 0], y=pts[idx, 1], brush=brushes, pen=pens,
                             symbol=symbols, data=idx)
        self.prepareGeometryChange()
        self.update()

    def _tip(self, x, y, data):
        i = int(data)
        name = self._names[i] if i < len(self._names) else f"point {i}"
        return f"{i}: {name}"

    # --- QGraphicsItem --------------------------------------------------------------------
    def boundingRect(self) -> QtCore.QRectF:
        return QtCore.QRectF(-1e6, -1e6, 2e6, 2e6)

    def paint(self, painter, option, widget=None) -> None:
        pass

    def _pick(self, pos: QtCore.QPointF) -> int | None:
        pts = self._points
        ok = np.flatnonzero(np.isfinite(pts).all(axis=1))
        if len(ok) == 0:
            return None
        vb = self.getViewBox()
        px = vb.viewPixelSize() if vb is not None else (1.0, 1.0)
        d = np.hypot((pts[ok, 0] - pos.x()) / px[0], (pts[ok, 1] - pos.y()) / px[1])
        j = int(np.argmin(d))
        return int(ok[j]) if d[j] <= _PICK_PX else None

    def mouseClickEvent(self, ev) -> None:
        if ev.button() != QtCore.Qt.MouseButton.LeftButton or not self._editable:
            ev.ignore()
            return
        pos = ev.pos()
        i = self._pick(pos)
        ev.accept()
        if i is None:
            self.emptyClicked.emit(pos.x(), pos.y(), ev.modifiers())
        else:
            self.pointPressed.emit(i, ev.modifiers())

    def mouseDragEvent(self, ev) -> None:
        if ev.button() != QtCore.Qt.MouseButton.LeftButton or not self._editable:
            ev.ignore()
            return
        if ev.isStart():
            i = self._pick(ev.buttonDownPos())
            shift = bool(ev.modifiers() & QtCore.Qt.KeyboardModifier.ShiftModifier)
            if i is not None:
                self._drag_from = ("point", ev.buttonDownPos())
                self.dragStarted.emit(i)
            elif shift:
                self._drag_from = ("band", ev.buttonDownPos())
            else:
                self._drag_from = None
                ev.ignore()  # let the ViewBox pan
                return
        if self._drag_from is None:
            ev.ignore()
            return
        ev.accept()
        kind, start = self._drag_from
        pos = ev.pos()
        if kind == "point":
            self.dragMoved.emit(pos.x() - start.x(), pos.y() - start.y())
        else:
            rect = QtCore.QRectF(start, pos).normalized()
            self.band_item.setRect(rect)
            self.band_item.setVisible(True)
        if ev.isFinish():
            if kind == "point":
                self.dragFinished.emit()
            else:
                self.band_item.setVisible(False)
                self.rubberBand.emit(QtCore.QRectF(start, pos).normalized())
            self._drag_from = None
