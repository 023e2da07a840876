"""The panels of the Synthesis view that show a synthesised utterance: the preview (the
synthesised frame, and a held-out sentence's original beside it, with Play / Pause and a
scrub slider), the Fig. 3 trajectory plot over the phone tier, and the units table.

They draw what they are given and emit signals; the state lives in
:class:`workbench.views.synth_view.SynthView`.
"""
from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

from core.speech import SILENCE
from workbench.views.codebook_panels import TierItem

__all__ = ["PreviewPanel", "TrajectoryPanel", "UnitsTable", "context_text"]

AXIS_WIDTH = 58


def context_text(left, right, phone: str) -> str:
    """``left`` (nearest first) and ``right`` phones around ``phone``: ``"sil dh [ah] k"``."""
    lo = " ".join(p.lower() for p in reversed(list(left)))
    hi = " ".join(p.lower() for p in right)
    return " ".join(x for x in (lo, f"[{phone.lower()}]", hi) if x)


# ------------------------------------------------------------------------------ preview
class _FacePane(pg.GraphicsLayoutWidget):
    def __init__(self, title: str, parent=None):
        super().__init__(parent)
        self.setBackground("k")
        self.setMinimumSize(200, 200)
        self.title = self.addLabel(title, row=0, col=0, color="w")
        self.vb = self.addViewBox(row=1, col=0, lockAspect=True, invertY=True)
        self.vb.setMenuEnabled(False)
        self.image_item = pg.ImageItem(axisOrder="row-major")
        self.vb.addItem(self.image_item)
        self._shape = None

    def set_image(self, image: np.ndarray | None) -> None:
        if image is None:
            self.image_item.clear()
            self._shape = None
            return
        self.image_item.setImage(image, autoLevels=False, levels=(0, 255))
        if image.shape[:2] != self._shape:
            self._shape = image.shape[:2]
            self.vb.autoRange(padding=0.0)


class PreviewPanel(QtWidgets.QWidget):
    """The synthesised frame (and the original one of a held-out sentence, side by side),
    Play / Pause, a scrub slider, the frame readout and the audio status.

    Signals: ``scrubbed(int)`` (slider), ``playClicked()``.
    """

    scrubbed = QtCore.Signal(int)
    playClicked = QtCore.Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        faces = QtWidgets.QHBoxLayout()
        self.synth_pane = _FacePane("synthesised")
        self.original_pane = _FacePane("original")
        self.original_pane.setVisible(False)
        faces.addWidget(self.synth_pane, 1)
        faces.addWidget(self.original_pane, 1)
        lay.addLayout(faces, 1)
        self.image_item = self.synth_pane.image_item
        self.original_item = self.original_pane.image_item
        row = QtWidgets.QHBoxLayout()
        self.play_button = QtWidgets.QPushButton("Play")
        self.play_button.setEnabled(False)
        self.play_button.clicked.connect(self.playClicked)
        self.slider = QtWidgets.QSlider(QtCore.Qt.Orientation.Horizontal)
        self.slider.setRange(0, 0)
        self.slider.setEnabled(False)
        self.slider.valueChanged.connect(self.scrubbed)
        self.frame_label = QtWidgets.QLabel("no utterance")
        self.frame_label.setMinimumWidth(190)
        row.addWidget(self.play_button)
        row.addWidget(self.slider, 1)
        row.addWidget(self.frame_label)
        lay.addLayout(row)
        self.audio_label = QtWidgets.QLabel("")
        self.audio_label.setWordWrap(True)
        self.audio_label.setStyleSheet("color: #555;")
        lay.addWidget(self.audio_label)

    def set_count(self, n: int, original_title: str | None) -> None:
        """``n`` frames; an original pane titled ``original_title`` (None: hidden)."""
        self.slider.blockSignals(True)
        self.slider.setRange(0, max(n - 1, 0))
        self.slider.setValue(0)
        self.slider.blockSignals(False)
        self.slider.setEnabled(n > 0)
        self.play_button.setEnabled(n > 0)
        self.original_pane.setVisible(original_title is not None)
        if original_title is not None:
            self.original_pane.title.setText(original_title, color="w")
        else:
            self.original_pane.set_image(None)

    def show_frame(self, k: int, image, original, text: str) -> None:
        self.synth_pane.set_image(image)
        if original is not None:
            self.original_pane.set_image(original)
        self.slider.blockSignals(True)
        self.slider.setValue(k)
        self.slider.blockSignals(False)
        self.frame_label.setText(text)

    def set_playing(self, playing: bool) -> None:
        self.play_button.setText("Pause" if playing else "Play")

    def clear(self) -> None:
        self.set_count(0, None)
        self.synth_pane.set_image(None)
        self.frame_label.setText("no utterance")


# ------------------------------------------------------------------------------ Fig. 3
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


# ------------------------------------------------------------------------------ units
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
