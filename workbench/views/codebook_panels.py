"""Panels of the Codebook view: the build thread, the similarity heatmap, the rank table, the
per-phoneme and the sentence panels.

They draw what they are given and emit signals; the state (codebook, selected pair, phoneme,
sentence, parameter) lives in :class:`workbench.views.codebook_view.CodebookView`. The
pyqtgraph items (:class:`CellImage`, :class:`TierItem`) only turn mouse events into indices.
"""
from __future__ import annotations

import bisect
import math
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

from core.progress import Reporter
from workbench.jobs import Job

__all__ = ["build_job", "CellImage", "TierItem", "HeatmapPanel", "PairPlot", "RankTable",
           "PhonemePanel", "SentencePanel", "PHONE_ROLE", "SORT_ROLE", "rgb_pixmap"]

LEFT = QtCore.Qt.MouseButton.LeftButton
PHONE_ROLE = QtCore.Qt.ItemDataRole.UserRole + 1     # rank table: the ARPAbet phone of a cell
SORT_ROLE = QtCore.Qt.ItemDataRole.UserRole + 2      # rank table: the sort key of a cell
AXIS_WIDTH = 58                                      # left axes of the stacked sentence plots
THUMB_HEIGHT = 72


def rgb_pixmap(image: np.ndarray, height: int) -> QtGui.QPixmap:
    """An (H, W, 3) uint8 RGB array as a pixmap scaled to ``height`` pixels."""
    a = np.ascontiguousarray(image[..., :3], dtype=np.uint8)
    h, w = a.shape[:2]
    q = QtGui.QImage(a.data, w, h, 3 * w, QtGui.QImage.Format.Format_RGB888).copy()
    return QtGui.QPixmap.fromImage(q).scaledToHeight(
        height, QtCore.Qt.TransformationMode.SmoothTransformation)


# ------------------------------------------------------------------------------ background
def build_job(directory, out_name: str = "codebook.npz", build=None, parent=None) -> Job:
    """A :class:`~workbench.jobs.Job` (not started): ``build(directory)`` (default
    ``core.codebook.build_codebook``) then ``save(directory / out_name)`` (atomic); it
    succeeds with ``(codebook, path)``."""
    directory = Path(directory)
    out = directory / out_name

    def work(progress, cancel):
        from core.codebook import build_codebook

        rep = Reporter(progress, cancel)
        cb = (build or build_codebook)(directory, progress=rep.sub(0.0, 0.97).step, cancel=cancel)
        rep.step(0.97, f"saving {out.name}")
        cb.save(out)
        return cb, str(out)

    return Job(work, parent)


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
        self.plot = self.glw.addPlot()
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

    def set_matrix(self, S: np.ndarray, labels: list[str], groups: list[int] = ()) -> None:
        """Show ``S`` (n, n, already in display order) labelled ``labels``; a separator line
        before every index in ``groups``."""
        self.matrix, self.labels = np.asarray(S, float), list(labels)
        n = len(labels)
        self.image.setImage(self.matrix, autoLevels=False, levels=(0.0, 1.0))
        self.image.setRect(QtCore.QRectF(0, 0, n, n))
        ticks = [(k + 0.5, lab.lower()) for k, lab in enumerate(labels)]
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
        self.hover_label.setText(f"{self.labels[r].lower()} - {self.labels[c].lower()}: "
                                 f"{self.matrix[r, c]:.2f}")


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


class _SortItem(QtWidgets.QTableWidgetItem):
    def __lt__(self, other):
        a, b = self.data(SORT_ROLE), other.data(SORT_ROLE)
        if a is None or b is None:
            return super().__lt__(other)
        return a < b


class RankTable(QtWidgets.QTableWidget):
    """Table 1: per phoneme its ``k`` most similar phonemes with their scores; sortable (the
    phoneme column by codebook order, a rank column by score).

    Signals: ``phonemeClicked(str)`` (the phoneme column), ``pairClicked(str, str)`` (a rank).
    """

    phonemeClicked = QtCore.Signal(str)
    pairClicked = QtCore.Signal(str, str)

    def __init__(self, k: int = 3, parent=None):
        super().__init__(0, k + 1, parent)
        self.k = k
        self.setHorizontalHeaderLabels(["Phoneme"] + [f"Rank {i + 1}" for i in range(k)])
        self.setEditTriggers(QtWidgets.QAbstractItemView.EditTrigger.NoEditTriggers)
        self.setSelectionBehavior(QtWidgets.QAbstractItemView.SelectionBehavior.SelectItems)
        self.verticalHeader().setVisible(False)
        self.horizontalHeader().setSectionResizeMode(QtWidgets.QHeaderView.ResizeMode.Stretch)
        self.verticalHeader().setDefaultSectionSize(self.fontMetrics().height() + 6)
        self.setWordWrap(False)
        self.cellClicked.connect(self._clicked)

    @staticmethod
    def phone_text(ipa: str, phone: str) -> str:
        return f"/{ipa}/ {phone}"

    def set_table(self, table: list[dict]) -> None:
        """Fill from ``Codebook.table(k)``; rows in its order."""
        self.setSortingEnabled(False)
        self.setRowCount(len(table))
        for r, row in enumerate(table):
            cells = [(self.phone_text(row["ipa"], row["phone"]), row["phone"], r)]
            cells += [(f"{self.phone_text(x['ipa'], x['phone'])} {x['score']:.2f}",
                       x["phone"], float(x["score"])) for x in row["ranks"][:self.k]]
            for c in range(self.k + 1):
                text, phone, key = cells[c] if c < len(cells) else ("", "", -1.0)
                item = _SortItem(text)
                item.setData(PHONE_ROLE, phone)
                item.setData(SORT_ROLE, key)
                self.setItem(r, c, item)
        self.setSortingEnabled(True)
        self.sortByColumn(0, QtCore.Qt.SortOrder.AscendingOrder)

    def _clicked(self, r: int, c: int) -> None:
        row_phone = self.item(r, 0).data(PHONE_ROLE)
        other = self.item(r, c).data(PHONE_ROLE) if self.item(r, c) is not None else ""
        if c == 0 or not other:
            self.phonemeClicked.emit(row_phone)
        else:
            self.pairClicked.emit(row_phone, other)


# ------------------------------------------------------------------------------ one phoneme
class PhonemePanel(QtWidgets.QWidget):
    """Every observation's sub-trajectory (thin), the mean (thick) with a +-1 sd band, and the
    observations' contexts; clicking a list row or a curve highlights it.

    Signals: ``observationClicked(int k)``, ``k`` indexing the rows given to
    :meth:`set_observations`.
    """

    observationClicked = QtCore.Signal(int)
    THIN = pg.mkPen((60, 110, 180, 110), width=1)
    HIGHLIGHT = pg.mkPen((230, 60, 20), width=3)

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.title = QtWidgets.QLabel("<b>Phoneme</b>")
        lay.addWidget(self.title)
        split = QtWidgets.QSplitter(QtCore.Qt.Orientation.Horizontal)
        self.plot = pg.PlotWidget()
        self.plot.setBackground("w")
        self.plot.setMenuEnabled(False)
        self.plot.setLabel("bottom", "normalised time \u03c4")
        self.plot.getAxis("left").enableAutoSIPrefix(False)
        self.plot.showGrid(x=True, y=True, alpha=0.25)
        self.upper = pg.PlotCurveItem(pen=pg.mkPen(None))
        self.lower = pg.PlotCurveItem(pen=pg.mkPen(None))
        self.band = pg.FillBetweenItem(self.upper, self.lower, brush=pg.mkBrush(255, 170, 0, 70))
        self.mean_curve = pg.PlotDataItem(pen=pg.mkPen((20, 20, 20), width=3.5))
        for item in (self.upper, self.lower, self.band, self.mean_curve):
            self.plot.addItem(item)
        self.band.setZValue(-10)
        self.mean_curve.setZValue(20)
        self.curves: list[pg.PlotDataItem] = []
        self.highlighted = -1
        split.addWidget(self.plot)
        self.list = QtWidgets.QListWidget()
        self.list.setMinimumWidth(150)
        self.list.currentRowChanged.connect(self._row_changed)
        split.addWidget(self.list)
        split.setSizes([380, 170])
        lay.addWidget(split, 1)

    def set_observations(self, title: str, tau, curves, mean, sd, contexts: list[str],
                         parameter: str) -> None:
        """``curves`` (n, N) one per observation, ``mean``/``sd`` (N,), ``contexts`` (n,)."""
        for c in self.curves:
            self.plot.removeItem(c)
        self.curves, self.highlighted = [], -1
        tau = np.asarray(tau, float)
        for k, y in enumerate(np.asarray(curves, float).reshape(-1, len(tau))):
            c = pg.PlotDataItem(tau, y, pen=self.THIN)
            c.setCurveClickable(True, width=6)
            c.sigClicked.connect(lambda _item, _ev, k=k: self.observationClicked.emit(k))
            self.plot.addItem(c)
            self.curves.append(c)
        mean, sd = np.asarray(mean, float), np.asarray(sd, float)
        self.mean_curve.setData(tau, mean)
        self.upper.setData(tau, mean + sd)
        self.lower.setData(tau, mean - sd)
        self.band.setVisible(len(tau) > 0)
        self.list.blockSignals(True)
        self.list.clear()
        self.list.addItems(contexts)
        self.list.blockSignals(False)
        self.title.setText(title)
        self.plot.setLabel("left", f"{parameter} (sd)")
        self.plot.enableAutoRange()

    def clear(self, title: str) -> None:
        self.set_observations(title, [], np.zeros((0, 0)), [], [], [], "")

    def highlight(self, k: int) -> None:
        """Draw curve ``k`` thick and on top (-1: none) and select its list row."""
        for i, c in enumerate(self.curves):
            c.setPen(self.HIGHLIGHT if i == k else self.THIN)
            c.setZValue(30 if i == k else 0)
        self.highlighted = k if 0 <= k < len(self.curves) else -1
        self.list.blockSignals(True)
        self.list.setCurrentRow(self.highlighted)
        self.list.blockSignals(False)

    def _row_changed(self, row: int) -> None:
        if row >= 0:
            self.observationClicked.emit(row)


# ------------------------------------------------------------------------------ one sentence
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


class SentencePanel(QtWidgets.QWidget):
    """A sentence's trajectory for one parameter (the Hermite curve finely sampled, the frame
    samples as dots) over a word tier and a phone tier on one time axis, and a strip of frames.

    Signals: ``sentenceChosen(str)`` (the combo), ``phoneClicked(int)`` (phone tier index),
    ``wordClicked(int)``.
    """

    sentenceChosen = QtCore.Signal(str)
    phoneClicked = QtCore.Signal(int)
    wordClicked = QtCore.Signal(int)

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        top = QtWidgets.QHBoxLayout()
        top.addWidget(QtWidgets.QLabel("<b>Sentence</b>"))
        self.combo = QtWidgets.QComboBox()
        self.combo.setMinimumContentsLength(12)
        self.combo.currentIndexChanged.connect(self._chosen)
        top.addWidget(self.combo)
        self.text_label = QtWidgets.QLabel("")
        self.text_label.setSizePolicy(QtWidgets.QSizePolicy.Policy.Ignored,
                                      QtWidgets.QSizePolicy.Policy.Preferred)
        top.addWidget(self.text_label, 1)
        lay.addLayout(top)
        self.glw = pg.GraphicsLayoutWidget()
        self.glw.setBackground("w")
        self.traj_plot = self.glw.addPlot(row=0, col=0)
        self.word_plot = self.glw.addPlot(row=1, col=0)
        self.phone_plot = self.glw.addPlot(row=2, col=0)
        for k, h in ((1, 32), (2, 68)):  # the phone row holds the time axis too
            self.glw.ci.layout.setRowFixedHeight(k, h)
        self.word_tier, self.phone_tier = TierItem(), TierItem(((250, 232, 210), (240, 215, 185)))
        self.cursors = []
        for plot, tier, name in ((self.traj_plot, None, ""), (self.word_plot, self.word_tier,
                                 "words"), (self.phone_plot, self.phone_tier, "phones")):
            plot.setMenuEnabled(False)
            plot.hideButtons()
            plot.getAxis("left").setWidth(AXIS_WIDTH)
            plot.getAxis("left").enableAutoSIPrefix(False)
            if tier is not None:
                plot.addItem(tier)
                plot.setMouseEnabled(x=True, y=False)
                plot.setYRange(0, 1, padding=0)
                plot.getAxis("left").setTicks([[]])
                plot.setLabel("left", name, **{"font-size": "7pt"})
                plot.setXLink(self.traj_plot)
            if plot is not self.phone_plot:
                plot.getAxis("bottom").setStyle(showValues=False)
            cursor = pg.InfiniteLine(angle=90, movable=False, pen=pg.mkPen((200, 0, 0), width=1))
            cursor.setVisible(False)
            plot.addItem(cursor)
            self.cursors.append(cursor)
        self.phone_plot.setLabel("bottom", "time (s)")
        self.traj_plot.showGrid(x=True, y=True, alpha=0.25)
        self.region = pg.LinearRegionItem(movable=False, brush=pg.mkBrush(255, 190, 90, 60),
                                          pen=pg.mkPen(None))
        self.region.setVisible(False)
        self.traj_plot.addItem(self.region)
        self.curve = pg.PlotDataItem(pen=pg.mkPen((30, 90, 200), width=2))
        self.dots = pg.ScatterPlotItem(size=5, pen=pg.mkPen(None), brush=pg.mkBrush(10, 10, 10))
        self.traj_plot.addItem(self.curve)
        self.traj_plot.addItem(self.dots)
        self.phone_tier.intervalClicked.connect(self.phoneClicked)
        self.word_tier.intervalClicked.connect(self.wordClicked)
        lay.addWidget(self.glw, 1)
        self.strip_title = QtWidgets.QLabel("Click a phone in the phone tier to see its frames")
        lay.addWidget(self.strip_title)
        strip = QtWidgets.QWidget()
        self.strip = QtWidgets.QHBoxLayout(strip)
        self.strip.setContentsMargins(0, 0, 0, 0)
        self.strip.addStretch(1)
        strip.setMinimumHeight(THUMB_HEIGHT + 6)
        lay.addWidget(strip)
        self.thumbs: list[QtWidgets.QLabel] = []
        self.thumb_frames: list[int] = []

    def set_sentences(self, items: list[tuple[str, str]], current: str | None) -> None:
        """Combo entries ``(id, text shown)``; select ``current`` without emitting."""
        self.combo.blockSignals(True)
        self.combo.clear()
        for sid, text in items:
            self.combo.addItem(text, sid)
        self.combo.setCurrentIndex(max(self.combo.findData(current), 0))
        self.combo.blockSignals(False)

    def _chosen(self, idx: int) -> None:
        sid = self.combo.itemData(idx)
        if sid:
            self.sentenceChosen.emit(sid)

    def show_sentence(self, sid: str, text: str) -> None:
        self.combo.blockSignals(True)
        self.combo.setCurrentIndex(max(self.combo.findData(sid), 0))
        self.combo.blockSignals(False)
        self.text_label.setText(text)

    def set_trajectory(self, t_fine, y_fine, t_frames, y_frames, parameter: str) -> None:
        self.curve.setData(np.asarray(t_fine, float), np.asarray(y_fine, float))
        self.dots.setData(np.asarray(t_frames, float), np.asarray(y_frames, float))
        self.traj_plot.setLabel("left", f"{parameter} (sd)")

    def set_tiers(self, words, phones, quiet_phones=(), quiet_words=()) -> None:
        """``words`` / ``phones``: [(start, end, label)]."""
        self.word_tier.set_intervals([(a, b) for a, b, _ in words], [w for *_, w in words],
                                     quiet_words)
        self.phone_tier.set_intervals([(a, b) for a, b, _ in phones], [p for *_, p in phones],
                                      quiet_phones)
        ends = [b for _, b, _ in phones] + [b for _, b, _ in words]
        self.traj_plot.setXRange(0.0, max(ends, default=1.0), padding=0.01)
        self.traj_plot.enableAutoRange(axis="y")

    def set_selected_phone(self, k: int, start: float = 0.0, end: float = 0.0) -> None:
        self.phone_tier.set_highlight(k)
        self.region.setVisible(k >= 0)
        if k >= 0:
            self.region.setRegion((start, end))

    def set_cursor(self, t: float | None) -> None:
        for c in self.cursors:
            c.setVisible(t is not None)
            if t is not None:
                c.setValue(t)

    def set_thumbnails(self, title: str, frames: list[tuple[int, np.ndarray]]) -> None:
        """A strip of (frame index, RGB image) thumbnails under ``title``."""
        for w in self.thumbs:
            self.strip.removeWidget(w)
            w.deleteLater()
        self.thumbs, self.thumb_frames = [], []
        for k, (i, img) in enumerate(frames):
            lab = QtWidgets.QLabel()
            lab.setPixmap(rgb_pixmap(img, THUMB_HEIGHT))
            lab.setToolTip(f"frame {i}")
            self.strip.insertWidget(k, lab)
            self.thumbs.append(lab)
            self.thumb_frames.append(int(i))
        self.strip_title.setText(title)
