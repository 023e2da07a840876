"""A seek bar that marks annotated frames and, optionally, a per-frame metric strip."""
from __future__ import annotations

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

__all__ = ["SeekBar", "STRIP_HEIGHT", "PROPOSAL_COLOUR"]

#: the ticks of proposals waiting for review (the lower half of the bar)
PROPOSAL_COLOUR = QtGui.QColor(0, 220, 230)

#: height of the metric strip's bars, pixels: tall enough to tell 40% from 90% of a threshold
STRIP_HEIGHT = 44


class SeekBar(QtWidgets.QWidget):
    """Click or drag to seek. Marks (annotated frames) are drawn as ticks.

    Signals
    -------
    seek(int) : the user asked for this frame.
    """

    seek = QtCore.Signal(int)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.n_frames = 1
        self.current = 0
        self.marks = np.zeros(0, int)
        self.predicted = np.zeros(0, int)
        self.proposals = np.zeros(0, int)
        self.metric_values = None
        self.metric_threshold = None
        self.setMinimumHeight(28)
        self.setSizePolicy(QtWidgets.QSizePolicy.Policy.Expanding, QtWidgets.QSizePolicy.Policy.Fixed)
        self.setToolTip("Click or drag to seek; yellow ticks mark annotated frames, cyan ones "
                        "proposals waiting for review")
        self.setMouseTracking(True)     # the frame under the mouse, in a tooltip

    def set_frames(self, n_frames: int) -> None:
        self.n_frames = max(int(n_frames), 1)
        self.update()

    def set_current(self, index: int) -> None:
        self.current = int(index)
        self.update()

    def set_marks(self, frames, predicted=None, proposals=None) -> None:
        """Ticks: ``frames`` annotated (yellow, full height), ``predicted`` (blue) and
        ``proposals`` waiting for review (cyan, the lower half); None keeps those shown."""
        self.marks = np.asarray(frames, int)
        if predicted is not None:
            self.predicted = np.asarray(predicted, int)
        if proposals is not None:
            self.proposals = np.asarray(proposals, int)
        self.update()

    def set_metric(self, values, threshold: float | None = None, name: str = "") -> None:
        """A per-frame metric (n_frames,) drawn as a strip above the bar (None hides it);
        values above ``threshold`` are drawn red, the threshold as a dashed line."""
        self.metric_values = None if values is None else np.asarray(values, float)
        ok = threshold is not None and np.isfinite(threshold) and threshold > 0
        self.metric_threshold = float(threshold) if ok else None
        self.setMinimumHeight(28 if values is None else 28 + STRIP_HEIGHT + 6)
        tip = "Click or drag to seek; ticks mark annotated frames"
        if values is not None and name:
            tip += f"; the strip shows {name}" + (f" (threshold {threshold:.3g}, red above it)"
                                                  if ok else "")
        self.setToolTip(tip)
        self.update()

    def _x(self, frame) -> np.ndarray:
        w = max(self.width() - 8, 1)
        return 4 + (np.asarray(frame, float) + 0.5) * w / self.n_frames

    def frame_at(self, x: float) -> int:
        w = max(self.width() - 8, 1)
        return int(np.clip((x - 4) * self.n_frames / w, 0, self.n_frames - 1))

    def paintEvent(self, event) -> None:
        p = QtGui.QPainter(self)
        h = self.height()
        top = 0
        if self.metric_values is not None and len(self.metric_values):
            top = STRIP_HEIGHT + 6
            base = STRIP_HEIGHT + 2                       # the strip's zero line
            m = self.metric_values
            finite = np.isfinite(m)
            thr = self.metric_threshold
            p.fillRect(QtCore.QRectF(4, 1, self.width() - 8, STRIP_HEIGHT + 2),
                       QtGui.QColor(35, 35, 35))
            if finite.any():
                hi = max(np.nanmax(m), 1e-9 if thr is None else 1.25 * thr)
                xs = self._x(np.arange(len(m)))
                bw = max(1.0, (self.width() - 8) / self.n_frames - 0.4)
                normal, over = QtGui.QColor(255, 150, 60), QtGui.QColor(255, 40, 40)
                for x, v in zip(xs[finite], m[finite]):
                    hgt = STRIP_HEIGHT * min(v / hi, 1.0)
                    p.fillRect(QtCore.QRectF(x - bw / 2, base - hgt, bw, max(hgt, 1.0)),
                               over if thr is not None and v > thr else normal)
                if thr is not None:
                    y = base - STRIP_HEIGHT * thr / hi
                    p.setPen(QtGui.QPen(QtGui.QColor(230, 230, 230), 1, QtCore.Qt.PenStyle.DashLine))
                    p.drawLine(QtCore.QPointF(4, y), QtCore.QPointF(self.width() - 4, y))
        p.fillRect(QtCore.QRectF(4, top + 6, self.width() - 8, h - top - 12), QtGui.QColor(60, 60, 60))
        if len(self.predicted):
            p.setPen(QtGui.QPen(QtGui.QColor(120, 120, 200)))
            for x in self._x(self.predicted):
                p.drawLine(QtCore.QPointF(x, top + 8), QtCore.QPointF(x, h - 8))
        p.setPen(QtGui.QPen(QtGui.QColor(255, 255, 255), 1))
        cx = float(self._x(self.current))
        p.drawLine(QtCore.QPointF(cx, top + 1), QtCore.QPointF(cx, h - 1))
        p.setBrush(QtGui.QColor(255, 255, 255))
        p.drawPolygon(QtGui.QPolygonF([QtCore.QPointF(cx - 5, top), QtCore.QPointF(cx + 5, top),
                                       QtCore.QPointF(cx, top + 6)]))
        p.setPen(QtGui.QPen(QtGui.QColor(255, 200, 0), 2))
        for x in self._x(self.marks):
            p.drawLine(QtCore.QPointF(x, top + 8), QtCore.QPointF(x, h - 4))
        p.setPen(QtGui.QPen(PROPOSAL_COLOUR, 2))
        mid = top + 6 + (h - top - 12) / 2
        for x in self._x(self.proposals):
            p.drawLine(QtCore.QPointF(x, mid), QtCore.QPointF(x, h - 2))
        p.end()

    def mousePressEvent(self, ev) -> None:
        self.seek.emit(self.frame_at(ev.position().x()))

    def mouseMoveEvent(self, ev) -> None:
        frame = self.frame_at(ev.position().x())
        if ev.buttons() & QtCore.Qt.MouseButton.LeftButton:
            self.seek.emit(frame)
        else:
            QtWidgets.QToolTip.showText(ev.globalPosition().toPoint(), self.frame_tip(frame), self)

    def frame_tip(self, frame: int) -> str:
        """What the bar says of 0-based ``frame``: numbered from 1, as the frame counter."""
        what = " (annotated)" if frame in self.marks else (
            " (proposal to review)" if frame in self.proposals else "")
        if self.metric_values is not None and 0 <= frame < len(self.metric_values) \
                and np.isfinite(self.metric_values[frame]):
            what += f", strip {self.metric_values[frame]:.3g}"
        return f"frame {frame + 1} / {self.n_frames}{what}"
