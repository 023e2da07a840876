"""The Fig. 3 panel of the Synthesis view: one parameter's original (held-out), unsmoothed and
smoothed trajectories over the phone tier (:class:`workbench.views.tiers.TierItem`) on one time
axis, the joins between units marked.

It draws what it is given and emits signals; the state lives in
:class:`workbench.views.synthesis.view.SynthView`.
"""
from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

from core.speech import SILENCE
from workbench.views.tiers import TierItem

__all__ = ["TrajectoryPanel"]

AXIS_WIDTH = 58


class TrajectoryPanel(QtWidgets.QWidget):
    """Fig. 3: one parameter's original (held-out only, solid), unsmoothed (dotted) and
    smoothed (dashed) trajectories over the phone tier, one time axis, joins marked.

    Signals: ``parameterPicked(int)`` (the combo), ``phoneClicked(int)`` (tier index).
    """

    parameterPicked = QtCore.Signal(int)
    phoneClicked = QtCore.Signal(int)

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        top = QtWidgets.QHBoxLayout()
        top.addWidget(QtWidgets.QLabel("<b>Trajectory (Fig. 3)</b>  parameter"))
        self.param_combo = QtWidgets.QComboBox()
        self.param_combo.setToolTip("p1..pk shape, q1..ql appearance parameters (raw values)")
        self.param_combo.currentIndexChanged.connect(
            lambda i: self.parameterPicked.emit(i) if i >= 0 else None)
        top.addWidget(self.param_combo)
        top.addStretch(1)
        lay.addLayout(top)
        self.glw = pg.GraphicsLayoutWidget()
        self.glw.setBackground("w")
        self.plot = self.glw.addPlot(row=0, col=0)
        self.tier_plot = self.glw.addPlot(row=1, col=0)
        self.glw.ci.layout.setRowFixedHeight(1, 64)
        self.tier = TierItem(((250, 232, 210), (240, 215, 185)))
        self.tier.intervalClicked.connect(self.phoneClicked)
        self.tier_plot.addItem(self.tier)
        self.tier_plot.setMouseEnabled(x=True, y=False)
        self.tier_plot.setYRange(0, 1, padding=0)
        self.tier_plot.getAxis("left").setTicks([[]])
        self.tier_plot.setLabel("left", "phones", **{"font-size": "7pt"})
        self.tier_plot.setLabel("bottom", "time (s)")
        self.tier_plot.setXLink(self.plot)
        self.plot.getAxis("bottom").setStyle(showValues=False)
        for p in (self.plot, self.tier_plot):
            p.setMenuEnabled(False)
            p.hideButtons()
            p.getAxis("left").setWidth(AXIS_WIDTH)
            p.getAxis("left").enableAutoSIPrefix(False)
        self.plot.showGrid(x=True, y=True, alpha=0.25)
        dash = QtCore.Qt.PenStyle
        self.original_curve = pg.PlotDataItem(pen=pg.mkPen((20, 20, 20), width=2))
        self.unsmoothed_curve = pg.PlotDataItem(pen=pg.mkPen((200, 60, 40), width=2,
                                                             style=dash.DotLine))
        self.smoothed_curve = pg.PlotDataItem(pen=pg.mkPen((30, 90, 200), width=2,
                                                           style=dash.DashLine))
        for c in (self.original_curve, self.unsmoothed_curve, self.smoothed_curve):
            self.plot.addItem(c)
        self.legend = pg.LegendItem(offset=(8, 8), labelTextColor=(30, 30, 30),
                                    brush=pg.mkBrush(255, 255, 255, 200),
                                    pen=pg.mkPen((160, 160, 160)))
        self.legend.setParentItem(self.plot.getViewBox())
        self.legend.addItem(self.unsmoothed_curve, "unsmoothed")
        self.legend.addItem(self.smoothed_curve, "smoothed")
        self._legend_original = False
        self.join_lines: list[pg.InfiniteLine] = []
        self.cursors = []
        for p in (self.plot, self.tier_plot):
            c = pg.InfiniteLine(angle=90, movable=False, pen=pg.mkPen((200, 0, 0), width=1))
            c.setVisible(False)
            p.addItem(c)
            self.cursors.append(c)
        lay.addWidget(self.glw, 1)

    def set_parameters(self, names: list[str], current: int = 0) -> None:
        self.param_combo.blockSignals(True)
        self.param_combo.clear()
        self.param_combo.addItems(names)
        self.param_combo.setCurrentIndex(current if names else -1)
        self.param_combo.blockSignals(False)

    def select_parameter(self, index: int) -> None:
        """Show parameter ``index`` in the combo (without emitting ``parameterPicked``)."""
        if self.param_combo.currentIndex() != index:
            self.param_combo.blockSignals(True)
            self.param_combo.setCurrentIndex(index)
            self.param_combo.blockSignals(False)

    def set_curves(self, times, unsmoothed, smoothed, original, name: str) -> None:
        """The curves of one parameter; ``original`` None hides the original."""
        t = np.asarray(times, float)
        self.unsmoothed_curve.setData(t, np.asarray(unsmoothed, float))
        self.smoothed_curve.setData(t, np.asarray(smoothed, float))
        if original is None:
            self.original_curve.setData([], [])
            self.original_curve.setVisible(False)
            if self._legend_original:
                self.legend.removeItem(self.original_curve)
                self._legend_original = False
        else:
            self.original_curve.setData(t, np.asarray(original, float))
            self.original_curve.setVisible(True)
            if not self._legend_original:
                self.legend.addItem(self.original_curve, "original")
                self._legend_original = True
        self.plot.setLabel("left", f"{name} (raw)")
        self.plot.enableAutoRange(axis="y")

    def set_joins(self, times) -> None:
        """Vertical marks where two units meet (the first frame of each new unit)."""
        for line in self.join_lines:
            self.plot.removeItem(line)
        pen = pg.mkPen((120, 120, 120), width=1, style=QtCore.Qt.PenStyle.DashDotLine)
        self.join_lines = [pg.InfiniteLine(float(t), angle=90, movable=False, pen=pen)
                           for t in np.asarray(times, float)]
        for line in self.join_lines:
            line.setZValue(-5)
            self.plot.addItem(line)

    def set_tier(self, segments) -> None:
        """The target phones ``[Segment]`` as a tier under the plot."""
        self.tier.set_intervals([(s.start, s.end) for s in segments],
                                [s.phone.lower() for s in segments],
                                [k for k, s in enumerate(segments) if s.phone == SILENCE])
        if segments:
            self.plot.setXRange(segments[0].start, segments[-1].end, padding=0.01)

    def set_cursor(self, t: float | None) -> None:
        for c in self.cursors:
            c.setVisible(t is not None)
            if t is not None:
                c.setValue(t)

    def clear(self) -> None:
        self.set_curves([], [], [], None, "")
        self.set_joins([])
        self.tier.set_intervals([], [])
        self.set_cursor(None)
