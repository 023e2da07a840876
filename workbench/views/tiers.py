"""A tier of labelled intervals (a Praat / ELAN tier) as a pyqtgraph item, shared by the views
that draw phones or words on a time axis: the Codebook view's sentence panel
(:mod:`workbench.views.codebook.sentence_panel`) and the Synthesis view's Fig. 3 plot
(:mod:`workbench.views.synthesis.results`).
"""
from __future__ import annotations

import bisect

import pyqtgraph as pg
from PySide6 import QtCore

__all__ = ["TierItem"]

LEFT = QtCore.Qt.MouseButton.LeftButton


class TierItem(pg.GraphicsObject):
    """Labelled interval boxes (a Praat / ELAN tier) in data coordinates: x seconds, y 0..1.

    Signal: ``intervalClicked(int index)``.
    """

    intervalClicked = QtCore.Signal(int)

    def __init__(self, colours=((225, 235, 250), (205, 220, 245)), parent=None):
        super().__init__(parent)
        self._starts, self._ends, self._labels, self._texts = [], [], [], []
        self._quiet_set: set[int] = set()
        self._colours = [pg.mkBrush(c) for c in colours]
        self._quiet = pg.mkBrush(238, 238, 238)
        self._hl_brush = pg.mkBrush(255, 190, 90)
        self._pen = pg.mkPen((90, 90, 90), width=1)
        self.highlighted = -1

    def set_intervals(self, intervals, labels, quiet=()) -> None:
        """``intervals`` [(start, end)] seconds, ``labels`` their text; indices in ``quiet``
        (silences) drawn grey."""
        self.prepareGeometryChange()
        for t in self._texts:
            if t.scene() is not None:
                t.scene().removeItem(t)
        self._starts = [float(a) for a, _ in intervals]
        self._ends = [float(b) for _, b in intervals]
        self._labels, self._quiet_set = list(labels), set(quiet)
        self._texts, self.highlighted = [], -1
        for a, b, lab in zip(self._starts, self._ends, self._labels):
            t = pg.TextItem(lab, color=(20, 20, 20), anchor=(0.5, 0.5))
            t.setParentItem(self)
            t.setPos((a + b) / 2, 0.5)
            self._texts.append(t)
        self._fit_labels()
        self.update()

    def viewTransformChanged(self):
        self._fit_labels()

    def _fit_labels(self) -> None:
        """Hide the labels wider than their box at the current zoom."""
        try:
            per_px = self.pixelWidth()
        except Exception:  # not in a view yet
            per_px = 0.0
        for a, b, t in zip(self._starts, self._ends, self._texts):
            width = t.textItem.boundingRect().width()
            t.setVisible(per_px <= 0 or (b - a) / per_px >= width - 4)

    def interval_count(self) -> int:
        return len(self._starts)

    def set_highlight(self, k: int) -> None:
        self.highlighted = k
        self.update()

    def boundingRect(self):
        if not self._starts:
            return QtCore.QRectF()
        return QtCore.QRectF(self._starts[0], 0.0, self._ends[-1] - self._starts[0], 1.0)

    def paint(self, p, *args):
        p.setPen(self._pen)
        for k, (a, b) in enumerate(zip(self._starts, self._ends)):
            if k == self.highlighted:
                p.setBrush(self._hl_brush)
            elif k in self._quiet_set:
                p.setBrush(self._quiet)
            else:
                p.setBrush(self._colours[k % len(self._colours)])
            p.drawRect(QtCore.QRectF(a, 0.08, b - a, 0.84))

    def mouseClickEvent(self, ev):
        if ev.button() != LEFT or not self._starts:
            return ev.ignore()
        x = ev.pos().x()
        k = bisect.bisect_right(self._starts, x) - 1
        if 0 <= k < len(self._starts) and x <= self._ends[k]:
            ev.accept()
            self.intervalClicked.emit(k)
        else:
            ev.ignore()
