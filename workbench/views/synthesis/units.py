"""The units table of the Synthesis view: per target phone the phone used (fallbacks marked)
and the codebook examples chosen (sentence, context, weight).

It draws what it is given and emits signals; the state lives in
:class:`workbench.views.synthesis.view.SynthView`.
"""
from __future__ import annotations

from PySide6 import QtCore, QtGui, QtWidgets

__all__ = ["UnitsTable", "context_text"]


def context_text(left, right, phone: str) -> str:
    """``left`` (nearest first) and ``right`` phones around ``phone``: ``"sil dh [ah] k"``."""
    lo = " ".join(p.lower() for p in reversed(list(left)))
    hi = " ".join(p.lower() for p in right)
    return " ".join(x for x in (lo, f"[{phone.lower()}]", hi) if x)



class UnitsTable(QtWidgets.QTableWidget):
    """One row per target phone: its span, the phone used (a fallback is marked, its note in
    the tooltip), and the chosen codebook examples (sentence, context, weight), best first.

    Signal: ``unitClicked(int)`` (row = index into ``SynthResult.choices``).
    """

    unitClicked = QtCore.Signal(int)
    COLUMNS = ("#", "phone", "span (s)", "used", "examples: sentence [context] weight")
    FALLBACK_BRUSH = QtGui.QBrush(QtGui.QColor(255, 225, 180))

    def __init__(self, parent=None):
        super().__init__(0, len(self.COLUMNS), parent)
        self.setHorizontalHeaderLabels(self.COLUMNS)
        self.setEditTriggers(QtWidgets.QAbstractItemView.EditTrigger.NoEditTriggers)
        self.setSelectionBehavior(QtWidgets.QAbstractItemView.SelectionBehavior.SelectRows)
        self.setSelectionMode(QtWidgets.QAbstractItemView.SelectionMode.SingleSelection)
        self.verticalHeader().setVisible(False)
        self.horizontalHeader().setStretchLastSection(True)
        self.setWordWrap(False)
        self.cellClicked.connect(lambda r, _c: self.unitClicked.emit(r))

    def set_choices(self, choices, notes=()) -> None:
        self.setRowCount(0)
        self.setRowCount(len(choices))
        for r, ch in enumerate(choices):
            note = next((n for n in notes if n.startswith(f"{ch.target} has no observation")),
                        "") if ch.used != ch.target else ""
            used = ch.used.lower() + ("  (fallback)" if ch.used != ch.target else "")
            ex = "; ".join(f"{e.sentence} {context_text(*e.context, ch.used)} {e.weight:.2f}"
                           for e in ch.examples)
            tip = "\n".join(f"{e.sentence} phone #{e.token} {e.start:.3f}-{e.end:.3f} s, "
                            f"context {context_text(*e.context, ch.used)}, delta {d:.3f}, "
                            f"weight {e.weight:.3f}" for e, d in zip(ch.examples, ch.deltas))
            cells = (str(r + 1), ch.target.lower(), f"{ch.start:.3f}-{ch.end:.3f}", used, ex)
            for c, text in enumerate(cells):
                item = QtWidgets.QTableWidgetItem(text)
                if c == 3 and note:
                    item.setToolTip(note)
                    item.setBackground(self.FALLBACK_BRUSH)
                elif c == 4:
                    item.setToolTip(tip)
                self.setItem(r, c, item)
        self.resizeColumnsToContents()

    def select_unit(self, k: int) -> None:
        if 0 <= k < self.rowCount() and self.currentRow() != k:
            self.blockSignals(True)
            self.selectRow(k)
            self.blockSignals(False)
            self.scrollToItem(self.item(k, 0))
