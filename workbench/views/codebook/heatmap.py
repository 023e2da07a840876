"""Panels of the Codebook view that show the similarity matrix: the heatmap of ``S`` (Eq. 4)
in ARPAbet order or grouped by viseme class (:func:`viseme_order`), and the pair plot of two
phonemes' mean trajectories.

They draw what they are given and emit signals; the state (codebook, selected pair, phoneme,
sentence, parameter) lives in :class:`workbench.views.codebook.view.CodebookView`. The
pyqtgraph item :class:`CellImage` only turns mouse events into indices.
"""
from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

from core.speech import VISEMES, viseme_of

__all__ = ["CellImage", "HeatmapPanel", "PairPlot", "viseme_order"]

LEFT = QtCore.Qt.MouseButton.LeftButton


class VerticalLabelAxis(pg.AxisItem):
    """A top or bottom axis whose tick labels stand upright (read bottom to top), so 40
    phoneme columns a few pixels wide are labelled without overlapping."""

    def __init__(self, orientation: str, **kwargs):
        super().__init__(orientation, **kwargs)
        self.setHeight(26)

    def drawPicture(self, p, axisSpec, tickSpecs, textSpecs):
        super().drawPicture(p, axisSpec, tickSpecs, [])
        p.setRenderHint(QtGui.QPainter.RenderHint.TextAntialiasing, True)
        if self.style.get("tickFont") is not None:
            p.setFont(self.style["tickFont"])
        p.setPen(self.textPen())
        bottom = self.orientation == "bottom"
        for rect, _flags, text in textSpecs:
            p.save()
            c = rect.center()
            p.translate(c.x(), self.height() - 1 if not bottom else 1)
            p.rotate(-90)
            w = p.fontMetrics().horizontalAdvance(text)
            flag = QtCore.Qt.AlignmentFlag
            side = flag.AlignRight if bottom else flag.AlignLeft
            p.drawText(QtCore.QRectF(-w - 1 if bottom else 1, -6, w, 12),
                       flag.AlignVCenter | side, text)
            p.restore()


def viseme_order(phonemes: list[str]) -> tuple[list[int], list[int]]:
    """Indices of ``phonemes`` grouped by viseme class (MPEG-4 order, members in class order)
    and the display positions where a new class starts (after the first)."""
    order, starts = [], []
    groups = {name: [] for name in VISEMES}
    rest = []
    for i, ph in enumerate(phonemes):
        try:
            groups[viseme_of(ph)].append(i)
        except (KeyError, ValueError):
            rest.append(i)
    for name, members in VISEMES.items():
        idx = sorted(groups[name], key=lambda i: members.index(phonemes[i]))
        if idx:
            if order:
                starts.append(len(order))
            order += idx
    if rest:
        if order:
            starts.append(len(order))
        order += rest
    return order, starts


# ------------------------------------------------------------------------------ heatmap
class CellImage(pg.ImageItem):
    """An ImageItem that reports the cell (row, column) under a left click or the mouse.

    Signals: ``cellClicked(int row, int col)``, ``cellHovered(int row, int col)`` ((-1, -1)
    when the mouse leaves).
    """

    cellClicked = QtCore.Signal(int, int)
    cellHovered = QtCore.Signal(int, int)

    def _cell(self, pos) -> tuple[int, int] | None:
        if self.image is None:
            return None
        r, c = int(math.floor(pos.y())), int(math.floor(pos.x()))
        h, w = self.image.shape[:2]
        return (r, c) if 0 <= r < h and 0 <= c < w else None

    def mouseClickEvent(self, ev):
        cell = self._cell(ev.pos()) if ev.button() == LEFT else None
        if cell is None:
            return super().mouseClickEvent(ev)
        ev.accept()
        self.cellClicked.emit(*cell)

    def hoverEvent(self, ev):
        cell = None if ev.isExit() else self._cell(ev.pos())
        if cell is not None:
            ev.acceptClicks(LEFT)
        self.cellHovered.emit(*(cell or (-1, -1)))


#: a phoneme with fewer observations has too noisy a mean trajectory for its nearest
#: neighbours (Table 1) to mean much: starred in the heatmap and the rank table
FEW_OBSERVATIONS = 20


def few_observed(phonemes, counts: dict) -> list[str]:
    """The ``phonemes`` with fewer than :data:`FEW_OBSERVATIONS` observations in ``counts``."""
    return [p for p in phonemes if p in counts and counts[p] < FEW_OBSERVATIONS]


def few_text(few: list[str], counts: dict) -> str:
    """What the star means, with each starred phoneme's count ('' when none is starred)."""
    if not few:
        return ""
    return (f"* fewer than {FEW_OBSERVATIONS} observations, too few for a stable mean "
            "trajectory, so their most similar phonemes mean little: "
            + ", ".join(f"{p.lower()} ({counts[p]})" for p in few))


class HeatmapPanel(QtWidgets.QWidget):
    """``S`` as an image with phoneme ticks on both axes, a colour bar, viseme separators,
    the selected pair outlined and a hover read-out ("m - p: 0.87").

    Signals: ``cellClicked(str row_phone, str col_phone)``, ``orderChanged(str)`` ("arpabet" or
    "viseme", from the combo).
    """

    cellClicked = QtCore.Signal(str, str)
    orderChanged = QtCore.Signal(str)
    ORDERS = (("ARPAbet order", "arpabet"), ("viseme classes", "viseme"))

    def __init__(self, parent=None):
        super().__init__(parent)
        self.labels: list[str] = []           # the phonemes shown, in display order
        self.counts: dict[str, int] = {}      # observations per phoneme
        self.matrix = np.zeros((0, 0))        # S in display order
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        top = QtWidgets.QHBoxLayout()
        top.addWidget(QtWidgets.QLabel("<b>Phoneme similarity S (Eq. 4)</b>"))
        top.addStretch(1)
        top.addWidget(QtWidgets.QLabel("Order"))
        self.order_combo = QtWidgets.QComboBox()
        for text, key in self.ORDERS:
            self.order_combo.addItem(text, key)
        self.order_combo.currentIndexChanged.connect(
            lambda _i: self.orderChanged.emit(self.order_combo.currentData()))
        top.addWidget(self.order_combo)
        lay.addLayout(top)
        self.hover_label = QtWidgets.QLabel(" ")
        lay.addWidget(self.hover_label)
        self.glw = pg.GraphicsLayoutWidget()
        self.glw.setBackground("w")
        self.glw.setMinimumSize(300, 300)
        self.plot = self.glw.addPlot(axisItems={"bottom": VerticalLabelAxis("bottom"),
                                                "top": VerticalLabelAxis("top")})
        self.plot.setMenuEnabled(False)
        self.plot.hideButtons()
        self.vb = self.plot.getViewBox()
        self.vb.invertY(True)
        self.vb.setAspectLocked(True)
        self.vb.setMouseEnabled(False, False)
        self.image = CellImage(axisOrder="row-major")
        self.plot.addItem(self.image)
        font = QtGui.QFont()
        font.setPointSize(7)
        self.plot.showAxis("top")
        self.plot.showAxis("right")
        for name in ("left", "bottom", "top", "right"):
            ax = self.plot.getAxis(name)
            ax.setStyle(tickFont=font, tickLength=0)
            ax.setPen(pg.mkPen("k"))
            ax.setTextPen(pg.mkPen("k"))
        self.colorbar = pg.ColorBarItem(values=(0.0, 1.0), colorMap=pg.colormap.get("viridis"),
                                        label="S", interactive=False, width=14)
        self.colorbar.setImageItem(self.image, insert_in=self.plot)
        self.separators = pg.PlotCurveItem(pen=pg.mkPen("w", width=2), connect="pairs")
        self.plot.addItem(self.separators)
        self.selection = []
        for colour in ((230, 30, 30), (255, 140, 140)):
            r = QtWidgets.QGraphicsRectItem(0, 0, 1, 1)
            r.setPen(pg.mkPen(colour, width=2))
            r.setVisible(False)
            self.plot.addItem(r)
            self.selection.append(r)
        lay.addWidget(self.glw, 1)
        self.image.cellClicked.connect(self._clicked)
        self.image.cellHovered.connect(self._hovered)

    def set_matrix(self, S: np.ndarray, labels: list[str], groups: list[int] = (),
                   counts: dict | None = None) -> None:
        """Show ``S`` (n, n, already in display order) labelled ``labels``; a separator line
        before every index in ``groups``; ``counts`` (phoneme -> observations): phonemes with
        fewer than :data:`FEW_OBSERVATIONS` are starred on the axes, the tooltip says how
        many."""
        self.matrix, self.labels = np.asarray(S, float), list(labels)
        self.counts = dict(counts or {})
        few = few_observed(self.labels, self.counts)
        n = len(labels)
        self.image.setImage(self.matrix, autoLevels=False, levels=(0.0, 1.0))
        self.image.setRect(QtCore.QRectF(0, 0, n, n))
        ticks = [(k + 0.5, lab.lower() + ("*" if lab in few else ""))
                 for k, lab in enumerate(labels)]
        self.glw.setToolTip(few_text(few, self.counts))
        # labels alternate between opposite axes (rows left / right, columns bottom / top)
        # so that 40 of them fit beside a few hundred pixels
        for name, part in (("left", 0), ("right", 1), ("bottom", 0), ("top", 1)):
            self.plot.getAxis(name).setTicks([ticks[part::2]])
        xs, ys = [], []
        for g in groups:
            xs += [g, g, 0, n]
            ys += [0, n, g, g]
        self.separators.setData(np.array(xs, float), np.array(ys, float))
        self.vb.setRange(QtCore.QRectF(0, 0, n, n), padding=0.0)

    def set_selection(self, row: str | None, col: str | None) -> None:
        """Outline the cell (row, col) and its mirror (col, row)."""
        ok = row in self.labels and col in self.labels
        for rect, (a, b) in zip(self.selection, ((row, col), (col, row))):
            rect.setVisible(ok)
            if ok:
                rect.setRect(self.labels.index(b), self.labels.index(a), 1, 1)

    def _clicked(self, r: int, c: int) -> None:
        self.cellClicked.emit(self.labels[r], self.labels[c])

    def _hovered(self, r: int, c: int) -> None:
        if r < 0 or r >= len(self.labels):
            self.hover_label.setText(" ")
            return
        few = few_observed([self.labels[r], self.labels[c]], self.counts)
        note = "".join(f"; {p.lower()}: only {self.counts[p]} observations" for p in few)
        self.hover_label.setText(f"{self.labels[r].lower()} - {self.labels[c].lower()}: "
                                 f"{self.matrix[r, c]:.2f}{note}")


class PairPlot(pg.PlotWidget):
    """The two selected phonemes' mean trajectories ``P^i`` for one parameter (sd units)."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setBackground("w")
        self.setMenuEnabled(False)
        self.setLabel("bottom", "normalised time \u03c4")
        self.getAxis("left").enableAutoSIPrefix(False)
        self.addLegend(offset=(-10, -30), brush=pg.mkBrush(255, 255, 255, 210), labelTextColor="k")
        self.curves = [pg.PlotDataItem(pen=pg.mkPen(c, width=2.5), symbol=s, symbolSize=7,
                                       symbolBrush=c, symbolPen=None)
                       for c, s in (((30, 90, 200), "o"), ((220, 80, 20), "s"))]
        for c in self.curves:
            self.addItem(c)
        self.showGrid(x=True, y=True, alpha=0.25)

    def set_pair(self, tau, ya, yb, names: tuple[str, str], parameter: str) -> None:
        legend = self.getPlotItem().legend
        legend.clear()
        for c, y, name in zip(self.curves, (ya, yb), names):
            c.setData(np.asarray(tau, float), np.asarray(y, float))
            legend.addItem(c, name)
        self.setTitle(f"mean trajectories, {parameter}")
        self.setLabel("left", f"mean {parameter} (sd)")

    def clear_pair(self) -> None:
        for c in self.curves:
            c.setData([], [])
        self.getPlotItem().legend.clear()
