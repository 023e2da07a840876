"""pyqtgraph items for landmarks. They draw what they are given and emit signals; they hold no
application state (the annotation view owns the points, the store persists them).

A point is drawn as a marker :data:`MARKER_PX` screen pixels across, filled with its group's
colour (:func:`group_colours`), at every zoom; a click or a drag that starts within the marker's
drawn radius (:data:`HIT_RADIUS_PX`, screen pixels) is on the point, anything else is on the
image. :meth:`LandmarkOverlay.marker_at` is that test, for clicks, drags and hover alike.
"""
from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

__all__ = ["LandmarkOverlay", "group_colours", "point_colours", "OCCLUDED", "FIXED",
           "MARKER_PX", "MARKER_PEN_PX", "HIT_RADIUS_PX"]

OCCLUDED, FIXED = 1, 2
MARKER_PX = 9.0                                 # marker diameter, screen pixels
MARKER_PEN_PX = 1.5                             # its outline, centred on the circle
HIT_RADIUS_PX = (MARKER_PX + MARKER_PEN_PX) / 2  # the drawn radius: a click within is on it
RING_PX = MARKER_PX + 7                         # hover and selection rings around a marker

#: fill colour of each family of groups (``brow_right`` and ``brow_left`` are ``brow``)
FAMILY_COLOURS = {"jaw": (255, 200, 0), "brow": (255, 120, 40), "nose_bridge": (185, 135, 255),
                  "nose_base": (120, 235, 255), "eye": (70, 225, 95), "outer_lip": (60, 120, 255),
                  "inner_lip": (255, 70, 200)}
_SPARE = [(255, 255, 140), (160, 255, 200), (255, 170, 170), (200, 200, 255)]
UNGROUPED = (235, 235, 235)
SELECTED, HOVERED, MUTED, INERT = (255, 40, 40), (255, 255, 255), (215, 215, 215), (170, 170, 170)


def _family(group: str) -> str:
    for side in ("_right", "_left"):
        if group.endswith(side):
            return group[: -len(side)]
    return group


def group_colours(scheme) -> list[tuple[str, tuple[int, int, int], tuple[int, ...]]]:
    """The legend of ``scheme``'s point colours: ``(label, (r, g, b), point indices)`` per
    family of groups, in scheme order (left and right groups share a colour: "brows")."""
    out: dict[str, list] = {}
    for g, idx in scheme.groups.items():
        fam = _family(g)
        if fam not in out:
            colour = FAMILY_COLOURS.get(fam) or _SPARE[len(out) % len(_SPARE)]
            out[fam] = [fam.replace("_", " "), colour, [], 0]
        out[fam][2].extend(int(i) for i in idx)
        out[fam][3] += 1
    return [(label + ("s" if n > 1 else ""), colour, tuple(sorted(idx)))
            for label, colour, idx, n in out.values()]


def point_colours(scheme) -> np.ndarray:
    """(n_points, 3) uint8 fill colour of every point of ``scheme`` (its group's)."""
    colours = np.tile(np.array(UNGROUPED, np.uint8), (scheme.n_points, 1))
    for _, colour, idx in group_colours(scheme):
        colours[list(idx)] = colour
    return colours


_PENS: dict = {}
_BRUSHES: dict = {}


def _pen(colour: tuple, width: float):
    """One QPen per (colour, width), reused: pyqtgraph's symbol atlas keys a marker by its pen
    and brush objects, so a fresh pen per point and redraw re-rendered every marker (68 per
    redraw, ~13 ms) and filled the atlas until it was rebuilt."""
    key = (colour, width)
    if key not in _PENS:
        _PENS[key] = pg.mkPen(colour, width=width)
    return _PENS[key]


def _brush(colour: tuple):
    """One QBrush per colour, reused (see :func:`_pen`)."""
    if colour not in _BRUSHES:
        _BRUSHES[colour] = pg.mkBrush(*colour)
    return _BRUSHES[colour]


class _Marks(pg.ScatterPlotItem):
    """Markers that draw only: clicks and drags go to the overlay beneath them."""

    def mouseClickEvent(self, ev) -> None:
        ev.ignore()

    def mouseDragEvent(self, ev) -> None:
        ev.ignore()


class LandmarkOverlay(pg.GraphicsObject):
    """Points, contours, selection and hover rings over an image, in image coordinates.

    Signals
    -------
    pointPressed(int, object) : a click on point ``index``'s marker (index, Qt modifiers).
    emptyClicked(float, float, object) : a click on no marker (x, y image pixels, modifiers).
    dragStarted(int) : a drag began on point ``index``'s marker.
    dragMoved(float, float) : the drag moved by (dx, dy) image pixels since it started.
    dragFinished() : the mouse was released (commit the move).
    rubberBand(object) : a Shift-drag on no marker selected this QRectF (image coordinates).
    boxDrawn(object) : in box mode, a drag drew this QRectF (image coordinates).
    hovered(int) : the mouse entered, or the marker under it changed: its index, or -1.
    left() : the mouse left the overlay.
    """

    pointPressed = QtCore.Signal(int, object)
    emptyClicked = QtCore.Signal(float, float, object)
    dragStarted = QtCore.Signal(int)
    dragMoved = QtCore.Signal(float, float)
    dragFinished = QtCore.Signal()
    rubberBand = QtCore.Signal(object)
    boxDrawn = QtCore.Signal(object)
    hovered = QtCore.Signal(int)
    left = QtCore.Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        self._points = np.zeros((0, 2))
        self._flags = np.zeros(0, np.uint8)
        self._selected = np.zeros(0, bool)
        self._colours = None
        self._edges = np.zeros((0, 2), int)
        self._editable, self._muted, self._box_mode = True, False, False
        self._drag_from = None
        self._hover_pos: QtCore.QPointF | None = None
        self._hover = -1
        self.lines = pg.PlotCurveItem(connect="pairs", parent=self)
        self.scatter = _Marks(size=MARKER_PX, pxMode=True, hoverable=False)
        self.scatter.setParentItem(self)
        self.rings = _Marks(size=RING_PX, pxMode=True, hoverable=False, symbol="o",
                            brush=pg.mkBrush(0, 0, 0, 0))
        self.rings.setParentItem(self)
        self.band_item = QtWidgets.QGraphicsRectItem(self)
        self.band_item.setVisible(False)
        self.setAcceptHoverEvents(True)

    # --- display ------------------------------------------------------------------------
    def set_data(self, points: np.ndarray, flags: np.ndarray | None = None,
                 selected: np.ndarray | None = None, edges: np.ndarray | None = None,
                 names=None, editable: bool = True, muted: bool = False,
                 colours: np.ndarray | None = None) -> None:
        """Show ``points`` (n, 2) image pixels (NaN = not placed yet) filled with ``colours``
        (n, 3) uint8 (None: keep the last; see :func:`point_colours`); ``muted`` draws them
        in grey (a prediction, still draggable: editing it makes a correction). ``names`` is
        accepted for compatibility and unused (the view's hint line names points)."""
        self._points = np.asarray(points, dtype=float).reshape(-1, 2)
        n = len(self._points)
        self._flags = np.zeros(n, np.uint8) if flags is None else np.asarray(flags, np.uint8)
        self._selected = np.zeros(n, bool) if selected is None else np.asarray(selected, bool)
        if edges is not None:
            self._edges = np.asarray(edges, int).reshape(-1, 2)
        if colours is not None:
            self._colours = np.asarray(colours, np.uint8).reshape(-1, 3)
        self._editable, self._muted = editable, muted
        self._redraw()

    def set_box_mode(self, on: bool) -> None:
        """In box mode a drag anywhere draws a box (``boxDrawn``) and clicks do nothing."""
        self._box_mode = bool(on)
        self.band_item.setVisible(False)

    def box_mode(self) -> bool:
        return self._box_mode

    def _colour(self, i: int) -> tuple[int, int, int]:
        if not self._editable:
            return INERT
        if self._muted:
            return MUTED
        if self._colours is not None and i < len(self._colours):
            return tuple(int(c) for c in self._colours[i])
        return FAMILY_COLOURS["jaw"]

    def _redraw(self) -> None:
        pts = self._points
        ok = np.isfinite(pts).all(axis=1)
        e = self._edges
        if len(e) and len(ok):
            e = e[(e < len(ok)).all(axis=1)]
            e = e[ok[e].all(axis=1)]
        else:
            e = e[:0]
        grey = self._muted or not self._editable
        self.lines.setPen(pg.mkPen((160, 160, 160) if grey else (235, 235, 235, 150), width=1.2))
        seg = pts[e.ravel()] if len(e) else np.zeros((0, 2))
        self.lines.setData(seg[:, 0], seg[:, 1])
        idx = np.flatnonzero(ok)
        brushes, pens, symbols = [], [], []
        for i in idx:
            f, colour = self._flags[i], self._colour(i)
            outline = (255, 255, 255) if f & FIXED and not grey else (0, 0, 0)
            brushes.append(_brush((0, 0, 0, 0) if f & OCCLUDED else tuple(colour)))
            pens.append(_pen(tuple(colour) if f & OCCLUDED else outline, MARKER_PEN_PX))
            symbols.append("x" if f & OCCLUDED else "o")
        self.scatter.setData(x=pts[idx, 0], y=pts[idx, 1], brush=brushes, pen=pens,
                             symbol=symbols, data=idx)
        self._hover = self.marker_at(self._hover_pos) if self._hover_pos is not None else -1
        self._draw_rings()
        self.prepareGeometryChange()
        self.update()

    def _draw_rings(self) -> None:
        pts, ok = self._points, np.isfinite(self._points).all(axis=1)
        ring = np.flatnonzero(self._selected[: len(pts)] & ok) if len(self._selected) else []
        ring = [int(i) for i in ring]
        pens = [_pen(tuple(SELECTED), 2)] * len(ring)
        if self._hover >= 0:
            ring.append(self._hover)
            pens.append(_pen(tuple(HOVERED), 2))
        ring = np.asarray(ring, int)
        if len(ring):
            self.rings.setData(x=pts[ring, 0], y=pts[ring, 1], pen=pens)
        else:
            self.rings.setData(x=[], y=[])

    # --- the hit test -------------------------------------------------------------------
    def _to_screen(self, xy: np.ndarray) -> np.ndarray | None:
        """(n, 2) item coordinates -> (n, 2) pixels of the view widget (None: not shown)."""
        view = self.getViewWidget()
        if view is None:
            return None
        tr = self.deviceTransform(view.viewportTransform())
        m = np.array([[tr.m11(), tr.m12()], [tr.m21(), tr.m22()]])
        return np.asarray(xy, float).reshape(-1, 2) @ m + (tr.dx(), tr.dy())

    def marker_at(self, pos: QtCore.QPointF | None) -> int:
        """Index of the point whose drawn marker holds ``pos`` (item coordinates): within
        :data:`HIT_RADIUS_PX` screen pixels of its centre, at the current zoom; the nearest
        if several; -1 if none (or not editable)."""
        pts = self._points
        ok = np.flatnonzero(np.isfinite(pts).all(axis=1))
        if pos is None or not len(ok) or not self._editable:
            return -1
        screen = self._to_screen(np.vstack([pts[ok], [[pos.x(), pos.y()]]]))
        if screen is None:
            return -1
        d = np.hypot(*(screen[:-1] - screen[-1]).T)
        j = int(np.argmin(d))
        return int(ok[j]) if d[j] <= HIT_RADIUS_PX else -1

    def hoverEvent(self, ev) -> None:
        if ev.isExit():
            self._hover_pos, self._hover = None, -1
            self._draw_rings()
            self.left.emit()
            return
        entered, self._hover_pos = self._hover_pos is None, ev.pos()
        i = self.marker_at(self._hover_pos)
        if i != self._hover or entered:
            self._hover = i
            self._draw_rings()
            self.hovered.emit(i)

    def hovered_marker(self) -> int:
        """The marker under the mouse (-1: none)."""
        return self._hover

    # --- mouse --------------------------------------------------------------------------
    def mouseClickEvent(self, ev) -> None:
        if ev.button() != QtCore.Qt.MouseButton.LeftButton or not self._editable:
            ev.ignore()
            return
        ev.accept()
        if self._box_mode:
            return
        pos = ev.pos()
        i = self.marker_at(pos)
        if i < 0:
            self.emptyClicked.emit(pos.x(), pos.y(), ev.modifiers())
        else:
            self.pointPressed.emit(i, ev.modifiers())

    def mouseDragEvent(self, ev) -> None:
        if ev.button() != QtCore.Qt.MouseButton.LeftButton or not self._editable:
            ev.ignore()
            return
        if ev.isStart():
            start = ev.buttonDownPos()
            i = -1 if self._box_mode else self.marker_at(start)
            shift = bool(ev.modifiers() & QtCore.Qt.KeyboardModifier.ShiftModifier)
            if self._box_mode:
                self._drag_from = ("box", start)
            elif i >= 0:
                self._drag_from = ("point", start)
                self.dragStarted.emit(i)
            elif shift:
                self._drag_from = ("band", start)
            else:
                self._drag_from = None
                ev.ignore()  # let the ViewBox pan
                return
            solid = self._drag_from[0] == "box"
            self.band_item.setPen(pg.mkPen((255, 200, 0) if solid else (255, 255, 255), width=1.5,
                                           style=QtCore.Qt.PenStyle.SolidLine if solid
                                           else QtCore.Qt.PenStyle.DashLine, cosmetic=True))
        if self._drag_from is None:
            ev.ignore()
            return
        ev.accept()
        kind, start = self._drag_from
        pos = ev.pos()
        if kind == "point":
            self.dragMoved.emit(pos.x() - start.x(), pos.y() - start.y())
        else:
            self.band_item.setRect(QtCore.QRectF(start, pos).normalized())
            self.band_item.setVisible(True)
        if ev.isFinish():
            self._drag_from = None
            if kind == "point":
                self.dragFinished.emit()
                return
            self.band_item.setVisible(False)
            rect = QtCore.QRectF(start, pos).normalized()
            (self.boxDrawn if kind == "box" else self.rubberBand).emit(rect)

    # --- QGraphicsItem --------------------------------------------------------------------
    def boundingRect(self) -> QtCore.QRectF:
        return QtCore.QRectF(-1e6, -1e6, 2e6, 2e6)

    def paint(self, painter, option, widget=None) -> None:
        pass
