"""The sentence panel of the Codebook view: a sentence's trajectory for one parameter over its
word and phone tiers (one time axis), and a strip of the selected phone's frames.

:class:`SentencePanel` draws what it is given and emits signals (the state lives in
:class:`workbench.views.codebook.view.CodebookView`); the tiers are
:class:`workbench.views.tiers.TierItem`.
"""
from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

from workbench.views.tiers import TierItem

__all__ = ["SentencePanel", "rgb_pixmap"]

AXIS_WIDTH = 58                                      # left axes of the stacked sentence plots
THUMB_HEIGHT = 72


def rgb_pixmap(image: np.ndarray, height: int) -> QtGui.QPixmap:
    """An (H, W, 3) uint8 RGB array as a pixmap scaled to ``height`` pixels."""
    a = np.ascontiguousarray(image[..., :3], dtype=np.uint8)
    h, w = a.shape[:2]
    q = QtGui.QImage(a.data, w, h, 3 * w, QtGui.QImage.Format.Format_RGB888).copy()
    return QtGui.QPixmap.fromImage(q).scaledToHeight(
        height, QtCore.Qt.TransformationMode.SmoothTransformation)


# ------------------------------------------------------------------------------ one sentence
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
            lab.setToolTip(f"frame {i + 1}")  # counted from 1, as the frame counters
            self.strip.insertWidget(k, lab)
            self.thumbs.append(lab)
            self.thumb_frames.append(int(i))
        self.strip_title.setText(title)
