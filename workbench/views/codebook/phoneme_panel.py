"""Per-phoneme widgets of the Codebook view: the rank table (paper Table 1, each phoneme's most
similar phonemes with their scores) and the panel of one phoneme's observations (every
sub-trajectory, the mean, +-1 sd, each context).

They draw what they are given and emit signals; the state lives in
:class:`workbench.views.codebook.view.CodebookView`.
"""
from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

__all__ = ["RankTable", "PhonemePanel", "PHONE_ROLE", "SORT_ROLE"]

PHONE_ROLE = QtCore.Qt.ItemDataRole.UserRole + 1     # rank table: the ARPAbet phone of a cell
SORT_ROLE = QtCore.Qt.ItemDataRole.UserRole + 2      # rank table: the sort key of a cell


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

    def set_table(self, table: list[dict], counts: dict | None = None) -> None:
        """Fill from ``Codebook.table(k)``; rows in its order. ``counts`` (phoneme ->
        observations): a phoneme with fewer than ``FEW_OBSERVATIONS`` is starred, in orange,
        its tooltip saying how many."""
        from workbench.views.codebook.heatmap import FEW_OBSERVATIONS

        counts = counts or {}
        self.setSortingEnabled(False)
        self.setRowCount(len(table))
        for r, row in enumerate(table):
            n_obs = counts.get(row["phone"])
            few = n_obs is not None and n_obs < FEW_OBSERVATIONS
            cells = [(self.phone_text(row["ipa"], row["phone"]) + (" *" if few else ""),
                      row["phone"], r)]
            cells += [(f"{self.phone_text(x['ipa'], x['phone'])} {x['score']:.2f}",
                       x["phone"], float(x["score"])) for x in row["ranks"][:self.k]]
            for c in range(self.k + 1):
                text, phone, key = cells[c] if c < len(cells) else ("", "", -1.0)
                item = _SortItem(text)
                item.setData(PHONE_ROLE, phone)
                item.setData(SORT_ROLE, key)
                if few:
                    item.setForeground(QtGui.QColor(200, 90, 0))
                    item.setToolTip(f"/{row['ipa']}/ has only {n_obs} observations (fewer than "
                                    f"{FEW_OBSERVATIONS}): its most similar phonemes mean little")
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
