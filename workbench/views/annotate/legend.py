"""The colour legend under the image: which colour is which group of the scheme (with the
groups' point numbers), and what the outlines and rings mean."""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from workbench.items import HOVERED, MUTED, SELECTED, group_colours

__all__ = ["SchemeLegend", "span_text"]


def _hex(rgb) -> str:
    return "#%02x%02x%02x" % tuple(int(c) for c in rgb[:3])


def span_text(indices) -> str:
    """``"60-67"`` for a run, ``"17-21, 22-26"`` for runs (point numbers, 0-based)."""
    idx = sorted(int(i) for i in indices)
    runs, start = [], idx[0] if idx else None
    for a, b in zip(idx, idx[1:] + [None]):
        if b != a + 1:
            runs.append(f"{start}" if start == a else f"{start}-{a}")
            start = b
    return ", ".join(runs)


class SchemeLegend(QtWidgets.QLabel):
    """One line: a coloured dot, name and point numbers per group family, then the marks."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setWordWrap(True)
        self.setTextFormat(QtCore.Qt.TextFormat.RichText)
        self.entries: list[tuple[str, tuple, tuple]] = []

    def set_scheme(self, scheme) -> None:
        self.entries = group_colours(scheme)
        dot = '<span style="color:{c}; font-size:15px">&#9679;</span>&nbsp;{label} {span}'
        parts = [dot.format(c=_hex(c), label=label, span=span_text(idx))
                 for label, c, idx in self.entries]
        chip = '<span style="background-color:#202226; color:{c}">&nbsp;{g}&nbsp;</span>'
        marks = " &nbsp; ".join((
            chip.format(c="#ffc800", g="&#9679;") + " white outline: fixed (moved by a drag)",
            chip.format(c="#ffc800", g="&times;") + " occluded",
            chip.format(c=_hex(SELECTED), g="&#9711;") + " selected",
            chip.format(c=_hex(HOVERED), g="&#9711;") + " under the mouse (a click selects it)",
            chip.format(c=_hex(MUTED), g="&#9679;") + " prediction"))
        self.setText(f"<b>{scheme.name}</b>: " + " &nbsp; ".join(parts)
                     + f" &nbsp;|&nbsp; {marks}")
        self.setToolTip("Point colours by group (numbers as in Help > Keyboard shortcuts > "
                        "Landmark scheme)")
