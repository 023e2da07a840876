"""The distribution of a viewing test's ratings per condition (:class:`DistributionPlot`):
per condition a box from :func:`core.viewing.box_stats` (quartiles, the median in red,
whiskers to the most extreme ratings within 1.5 IQR) and every rating as a dot, spread
sideways by a fixed-seed jitter so ties stay visible; the 1-50 axis carries ITU-R BT.500's
five quality words. The same picture as the HTML report's SVG
(:func:`core.viewing.distribution_svg`). The items hold no application state: :meth:`show`
redraws from the groups given.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

from core.viewing import box_stats
from core.viewing.design import QUALITY_WORDS

__all__ = ["DistributionPlot"]

BOX_WIDTH = 0.5


class DistributionPlot(pg.PlotWidget):
    """Boxes and dots of ratings per condition; :attr:`boxes` holds one
    :class:`core.viewing.BoxStats` per condition drawn, in order."""

    def __init__(self, parent=None):
        super().__init__(parent, background="w")
        self.setMenuEnabled(False)
        self.setMouseEnabled(x=False, y=False)
        self.hideButtons()
        self.setMinimumHeight(220)
        self.plotItem.showGrid(x=False, y=True, alpha=0.15)
        left = self.getAxis("left")
        left.setTicks([[(1 + 49 * (i + 0.5) / 5, w) for i, w in enumerate(QUALITY_WORDS)],
                       [(v, str(v)) for v in (1, 10, 20, 30, 40, 50)]])
        left.setLabel("rating")
        self.getAxis("bottom").setHeight(40)
        self.setYRange(0, 51, padding=0)
        self.boxes: list = []
        self.names: list[str] = []
        self._items: list = []

    def show_groups(self, groups: Mapping[str, Sequence[float]]) -> None:
        """Draw ``groups`` (condition -> ratings, in display order)."""
        for it in self._items:
            self.removeItem(it)
        self._items, self.boxes, self.names = [], [], list(groups)
        rng = np.random.default_rng(0)
        box_pen, med_pen = pg.mkPen("#333", width=1.2), pg.mkPen("#c03", width=2.5)
        for j, (name, vals) in enumerate(groups.items()):
            b = box_stats(vals)
            self.boxes.append(b)
            if b.n == 0:
                continue
            h = BOX_WIDTH / 2
            lo, hi = min(b.lo, b.q1), max(b.hi, b.q3)   # whiskers never inside the box
            whisk = pg.PlotDataItem([j, j, np.nan, j, j], [lo, b.q1, np.nan, b.q3, hi],
                                    pen=box_pen, connect="finite")
            caps = pg.PlotDataItem([j - h / 2, j + h / 2, np.nan, j - h / 2, j + h / 2],
                                   [lo, lo, np.nan, hi, hi], pen=box_pen,
                                   connect="finite")
            rect = QtWidgets.QGraphicsRectItem(QtCore.QRectF(j - h, b.q1, 2 * h,
                                                             max(b.q3 - b.q1, 0.2)))
            rect.setPen(box_pen)
            rect.setBrush(pg.mkBrush("#cfe0f3"))
            med = pg.PlotDataItem([j - h, j + h], [b.median, b.median], pen=med_pen)
            v = np.asarray(vals, float)
            dots = pg.ScatterPlotItem(j + (rng.random(len(v)) - 0.5) * BOX_WIDTH * 0.8, v,
                                      size=6, pen=pg.mkPen(None),
                                      brush=pg.mkBrush(18, 36, 68, 120))
            for it in (rect, whisk, caps, med, dots):
                self.addItem(it)
                self._items.append(it)
        self.getAxis("bottom").setTicks(
            [[(j, f"{n}\nn = {b.n}") for j, (n, b) in enumerate(zip(self.names, self.boxes))]])
        self.setXRange(-0.6, max(len(self.names), 1) - 0.4, padding=0)
        self.setYRange(0, 51, padding=0)

    def clear_plot(self) -> None:
        self.show_groups({})
