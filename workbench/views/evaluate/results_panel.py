"""The Results part of the Evaluate view (:class:`ResultsPanel`): a test's tables -- Table 2
(per-viewer Wilcoxon signed-rank tests, DSCQS) or Tables 3-5 (Kruskal-Wallis, naturalness) and
Dunn's pairwise tests with Holm's correction -- in QTableWidgets, the distribution plot, and the
import / export buttons. It shows a :class:`core.viewing.TestReport` it is given and emits
what the user asks for; :class:`workbench.views.evaluate.view.EvaluateView` does the work.
"""
from __future__ import annotations

import math

from PySide6 import QtCore, QtWidgets

from workbench.views.evaluate.plot import DistributionPlot

__all__ = ["ResultsPanel", "fmt", "fmt_p"]


def fmt(v, d: int) -> str:
    """``v`` with ``d`` decimals; "-" for None / NaN."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{d}f}"


def fmt_p(p) -> str:
    if p is None or not math.isfinite(p):
        return "-"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def _table(headers: list[str], rows: list[list[str]]) -> QtWidgets.QTableWidget:
    t = QtWidgets.QTableWidget(len(rows), len(headers))
    t.setHorizontalHeaderLabels(headers)
    t.verticalHeader().setVisible(False)
    t.setEditTriggers(QtWidgets.QAbstractItemView.EditTrigger.NoEditTriggers)
    for i, row in enumerate(rows):
        for j, text in enumerate(row):
            it = QtWidgets.QTableWidgetItem(text)
            if j:
                it.setTextAlignment(QtCore.Qt.AlignmentFlag.AlignRight
                                    | QtCore.Qt.AlignmentFlag.AlignVCenter)
            t.setItem(i, j, it)
    t.verticalHeader().setDefaultSectionSize(22)
    t.resizeColumnsToContents()
    for j in range(1, len(headers)):
        t.setColumnWidth(j, max(t.columnWidth(j), 70))
    h = t.horizontalHeader().height() + sum(t.rowHeight(i) for i in range(len(rows))) + 6
    t.setFixedHeight(min(h, 260))
    return t


class ResultsPanel(QtWidgets.QWidget):
    """Signals: ``testChosen(str)``, ``refreshClicked()``, ``importClicked()``,
    ``exportCsvClicked()``, ``exportHtmlClicked()``.

    Attributes after :meth:`show_report`: ``tables`` [(title, QTableWidget, H/p QLabel)],
    ``dunn_table`` (or None), ``plot`` (:class:`DistributionPlot`)."""

    testChosen = QtCore.Signal(str)
    refreshClicked = QtCore.Signal()
    importClicked = QtCore.Signal()
    exportCsvClicked = QtCore.Signal()
    exportHtmlClicked = QtCore.Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        top = QtWidgets.QHBoxLayout()
        self.test_combo = QtWidgets.QComboBox()
        self.test_combo.setMinimumWidth(200)
        self.test_combo.currentTextChanged.connect(
            lambda t: self.testChosen.emit(t) if t else None)
        self.refresh_button = QtWidgets.QPushButton("Refresh")
        self.refresh_button.clicked.connect(self.refreshClicked)
        self.import_button = QtWidgets.QPushButton("Import ratings CSV...")
        self.import_button.setToolTip("Ratings collected elsewhere: columns viewer, stimulus, "
                                      "condition, sentence, rating (1-50)")
        self.import_button.clicked.connect(self.importClicked)
        self.export_csv_button = QtWidgets.QPushButton("Export ratings CSV...")
        self.export_csv_button.clicked.connect(self.exportCsvClicked)
        self.export_html_button = QtWidgets.QPushButton("Export report (HTML)...")
        self.export_html_button.clicked.connect(self.exportHtmlClicked)
        top.addWidget(QtWidgets.QLabel("Test"))
        top.addWidget(self.test_combo)
        top.addWidget(self.refresh_button)
        top.addStretch(1)
        for b in (self.import_button, self.export_csv_button, self.export_html_button):
            top.addWidget(b)
        lay.addLayout(top)
        self.summary = QtWidgets.QLabel("")
        self.summary.setWordWrap(True)
        lay.addWidget(self.summary)
        split = QtWidgets.QSplitter(QtCore.Qt.Orientation.Horizontal)
        self.scroll = QtWidgets.QScrollArea()
        self.scroll.setWidgetResizable(True)
        self.tables_box = QtWidgets.QWidget()
        self.tables_layout = QtWidgets.QVBoxLayout(self.tables_box)
        self.scroll.setWidget(self.tables_box)
        split.addWidget(self.scroll)
        right = QtWidgets.QWidget()
        rl = QtWidgets.QVBoxLayout(right)
        rl.setContentsMargins(0, 0, 0, 0)
        self.plot_title = QtWidgets.QLabel("Ratings per condition")
        self.plot_title.setStyleSheet("font-weight: bold;")
        self.plot = DistributionPlot()
        rl.addWidget(self.plot_title)
        rl.addWidget(self.plot, 1)
        self.notes = QtWidgets.QLabel(
            "Z: a condition's mean rank minus the overall mean rank, over its standard "
            "deviation under the null hypothesis. W: the smaller signed-rank sum (W+ beside "
            "it), zero differences dropped (n counts the non-zero ones).")
        self.notes.setWordWrap(True)
        self.notes.setStyleSheet("color: #555;")
        rl.addWidget(self.notes)
        split.addWidget(right)
        split.setSizes([560, 440])
        lay.addWidget(split, 1)
        self.tables: list = []
        self.dunn_table = None
        self.set_enabled(False)

    def set_tests(self, names: list[str], select: str | None = None) -> None:
        keep = select or self.test_combo.currentText()
        self.test_combo.blockSignals(True)
        self.test_combo.clear()
        self.test_combo.addItems(names)
        if keep in names:
            self.test_combo.setCurrentText(keep)
        self.test_combo.blockSignals(False)
        self.set_enabled(bool(names))
        if not names:
            self.clear()

    def current(self) -> str:
        return self.test_combo.currentText()

    def set_enabled(self, on: bool) -> None:
        for b in (self.refresh_button, self.import_button, self.export_csv_button,
                  self.export_html_button):
            b.setEnabled(on)

    def clear(self) -> None:
        while self.tables_layout.count():
            it = self.tables_layout.takeAt(0)
            w = it.widget()
            if w is not None:
                w.setParent(None)
                w.deleteLater()
        self.tables, self.dunn_table = [], None
        self.summary.setText("")
        self.plot.clear_plot()

    def _add(self, title: str, table, foot: str = ""):
        cap = QtWidgets.QLabel(title)
        cap.setStyleSheet("font-weight: bold;")
        cap.setWordWrap(True)
        self.tables_layout.addWidget(cap)
        self.tables_layout.addWidget(table)
        label = QtWidgets.QLabel(foot)
        if foot:
            self.tables_layout.addWidget(label)
        return label

    def show_report(self, report) -> None:
        """Show a :class:`core.viewing.TestReport`."""
        self.clear()
        self.summary.setText(
            f"{report.name}: {report.design}, version {report.version}; {len(report.ratings)} "
            f"of {report.expected} ratings from {len(report.viewers)} viewer"
            f"{'s' if len(report.viewers) != 1 else ''}.")
        if report.design == "dscqs":
            a, b = report.conditions
            rows = [[v, str(w.N), str(w.n), fmt(w.W, 1), fmt(w.W_plus, 1), fmt(w.p, 4)]
                    for v, w in report.paired.items()]
            title = f"Table 2: per-viewer Wilcoxon signed-rank test, {b} vs {a}"
            t = _table(["Viewer", "N", "n", "W", "W+", "p"], rows)
            self.tables.append((title, t, self._add(title, t)))
        for ct in report.tables:
            r = ct.result
            rows = [[c.condition, str(c.n), fmt(c.median, 1), fmt(c.mean_rank, 1), fmt(c.z, 2)]
                    for c in r.conditions]
            title = f"{ct.title}: Kruskal-Wallis, {ct.caption}"
            p = fmt_p(r.p)
            foot = (f"H = {fmt(r.H, 2)} (df {r.df}), p {p if p.startswith('<') else '= ' + p}")
            t = _table(["Sequence type", "n", "Median", "Mean rank", "Z"], rows)
            self.tables.append((title, t, self._add(title, t, foot)))
        if report.dunn:
            rows = [[f"{d.a} vs {d.b}", fmt(d.z, 2), fmt_p(d.p), fmt_p(d.p_holm)]
                    for d in report.dunn]
            self.dunn_table = _table(["Pair", "z", "p", "p (Holm)"], rows)
            self._add("Dunn's pairwise tests (Holm-adjusted p), over Table 3's conditions",
                      self.dunn_table)
        if not report.ratings:
            self.tables_layout.addWidget(QtWidgets.QLabel("No ratings yet."))
        self.tables_layout.addStretch(1)
        groups = report.groups()
        self.plot.show_groups({c: groups.get(c, []) for c in report.conditions})
