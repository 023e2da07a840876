"""Table columns that show their headers whole: every section at least as wide as its
header's text, cells elided (at the right) past ``cap`` pixels, the full text in each cell's
tooltip. Issue 25 point 10: the import table's header read "nment or transc" (a 100 px
default section under "Alignment or transcript")."""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

__all__ = ["fit_columns", "header_width", "set_cell"]

#: room around a header's text: the style's margins on both sides and a sort arrow
_PAD = 28


def header_width(table: QtWidgets.QTableWidget, column: int) -> int:
    """Pixels header ``column``'s text needs (margins included)."""
    h = table.horizontalHeader()
    item = table.horizontalHeaderItem(column)
    text = item.text() if item is not None else ""
    return h.fontMetrics().horizontalAdvance(text) + _PAD


def fit_columns(table: QtWidgets.QTableWidget, cap: int = 320) -> None:
    """Columns sized to their contents, at most ``cap`` px (longer cells elide, their
    tooltips hold the text), never narrower than their header's text."""
    table.setTextElideMode(QtCore.Qt.TextElideMode.ElideRight)
    table.resizeColumnsToContents()
    h = table.horizontalHeader()
    for j in range(table.columnCount()):
        h.resizeSection(j, max(min(h.sectionSize(j), cap), header_width(table, j)))


def set_cell(table: QtWidgets.QTableWidget, row: int, column: int, text: str):
    """A read-only cell whose tooltip is its text (seen whole however narrow the column)."""
    it = QtWidgets.QTableWidgetItem(text)
    it.setToolTip(text)
    table.setItem(row, column, it)
    return it
