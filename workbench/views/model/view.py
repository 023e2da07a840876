"""The Model view: a mode browser for the session's FaceModel (after Cootes' am_tools viewer).

Train a model from the project's user landmark sets in the background; see the variance each
mode explains; move one slider per shape / appearance mode (in standard deviations) and watch
the synthesised face; reset, animate one mode, export a PNG or a GIF / mp4 of a mode sweeping.
All state lives here (parameters in sd units); the pyqtgraph items only draw.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

from core.shape import Similarity
from workbench.views.model.export import (check_animation_path, sweep_values, write_animation,
                                          write_png)
from workbench.views.model.mode_column import STEPS_PER_SD, ModeColumn
from workbench.views.model.training import TrainPanel, TrainSettings, show_error

#: the variance plot's y range over 100%, room for the legend
Y_HEADROOM = 1.32

__all__ = ["ModelView", "NO_MODEL_TEXT"]

NO_MODEL_TEXT = "No model yet: press Train (needs annotated frames)"
DISPLAY_MODES = {"both": "Shape and appearance", "shape": "Shape modes on the mean texture",
                 "appearance": "Appearance modes on the mean shape"}


def _button(text: str, slot, checkable: bool = False) -> QtWidgets.QPushButton:
    b = QtWidgets.QPushButton(text, checkable=checkable)
    (b.toggled if checkable else b.clicked).connect(slot)
    return b


def _combo(items, slot) -> QtWidgets.QComboBox:
    c = QtWidgets.QComboBox()
    for text, data in items:
        c.addItem(text, data)
    c.currentIndexChanged.connect(slot)
    return c


class ModelView(QtWidgets.QWidget):
    """The "Model" tab: train, plot variance, browse modes, animate, export.

    Parameters
    ----------
    session : workbench.session.Session (reads ``project``, ``model``; calls ``set_model``).
    training_data : optional ``() -> (images, shapes, names)`` used instead of the project's
        user landmark sets (a session may also carry one as ``session.training_data``).
    display_scale : the face is rendered at the reference frame times this (default 2).

    Signals
    -------
    parametersChanged(object, object) : shape and appearance parameters in sd units.
    rendered(object) : the (H, W, 3) uint8 image just shown.
    trainingStarted(), trainingProgress(float, str), trainingFinished(object) (the model),
    trainingFailed(str), trainingCancelled().
    """

    parametersChanged = QtCore.Signal(object, object)
    rendered = QtCore.Signal(object)
    trainingStarted = QtCore.Signal()
    trainingProgress = QtCore.Signal(float, str)
    trainingFinished = QtCore.Signal(object)
    trainingFailed = QtCore.Signal(str)
    trainingCancelled = QtCore.Signal()

    def __init__(self, session, parent=None, *, training_data: Optional[Callable] = None,
                 display_scale: float = 2.0):
        super().__init__(parent)
        self.session = session
        self.training_data = training_data
        self.display_scale = float(display_scale)
        self.model, self.k_sd, self.display_mode, self.selected = None, 2.0, "both", ("shape", 0)
        self.b_shape, self.b_app = np.zeros(0), np.zeros(0)      # slider values, sd units
        self.display_pose: Similarity | None = None               # model frame -> display pixels
        self.out_shape = (1, 1)
        self.image: np.ndarray | None = None                      # the face shown, uint8
        self._tex_key, self._tex = None, None
        self._anim = QtCore.QTimer(self, interval=40)
        self._anim.timeout.connect(self._animate_step)
        self._anim_phase, self._anim_restore = 0, 0.0
        self._build()
        session.modelChanged.connect(self.set_model)
        session.projectChanged.connect(self.refresh_speech)
        if hasattr(session, "dataChanged"):
            session.dataChanged.connect(
                lambda kinds: self.refresh_speech() if set(kinds) & {"codebook", "model"}
                else None)
        self.set_model(session.model)

    # ------------------------------------------------------------------ layout
    def _build(self) -> None:
        lay = QtWidgets.QVBoxLayout(self)
        self.train_panel = TrainPanel(self.session, self.training_data)
        tp = self.train_panel
        self.train_button, self.cancel_button, self.progress_bar = (
            tp.train_button, tp.cancel_button, tp.progress_bar)
        for a, b in ((tp.started, self.trainingStarted), (tp.progressed, self.trainingProgress),
                     (tp.finished_model, self.trainingFinished), (tp.failed, self.trainingFailed),
                     (tp.cancelled, self.trainingCancelled)):
            a.connect(b)
        lay.addWidget(tp)
        self.message = QtWidgets.QLabel(NO_MODEL_TEXT, wordWrap=True,
                                        alignment=QtCore.Qt.AlignmentFlag.AlignCenter)
        self.message.setStyleSheet("font-size: 15pt; padding: 20px;")
        lay.addWidget(self.message, 1)
        self.browser = QtWidgets.QSplitter(QtCore.Qt.Orientation.Horizontal)
        lay.addWidget(self.browser, 1)

        left = QtWidgets.QWidget()
        ll = QtWidgets.QVBoxLayout(left)
        ll.setContentsMargins(0, 0, 0, 0)
        self.face = pg.GraphicsLayoutWidget()
        self.face.setBackground("k")
        self.face.setMinimumSize(260, 260)
        self.vb = self.face.addViewBox(lockAspect=True, invertY=True)
        self.image_item = pg.ImageItem(axisOrder="row-major")
        self.lines = pg.PlotCurveItem(pen=pg.mkPen((80, 220, 255), width=1.5), connect="pairs")
        self.points = pg.ScatterPlotItem(size=5, pen=pg.mkPen("k"), brush=pg.mkBrush(255, 200, 0))
        for item in (self.image_item, self.lines, self.points):
            self.vb.addItem(item)
        ll.addWidget(self.face, 1)
        self.display_combo = _combo([(t, k) for k, t in DISPLAY_MODES.items()],
                                    lambda i: self.set_display_mode(self.display_combo.itemData(i)))
        self.overlay_check = QtWidgets.QCheckBox("Landmarks", checked=True)
        self.overlay_check.toggled.connect(lambda _: self.redraw())
        self.range_combo = _combo([("\u00b12 sd", 2.0), ("\u00b13 sd", 3.0)],
                                  lambda _: self.set_range(self.range_combo.currentData()))
        self.reset_button = _button("Reset", self.reset)
        self.mode_combo = _combo([], self._mode_picked)
        self.animate_button = _button("Animate", self.animate, checkable=True)
        self.export_image_button = _button("Export image...", lambda: self._ask_export(False))
        self.export_anim_button = _button("Export animation...", lambda: self._ask_export(True))
        for widgets in ((self.display_combo, self.overlay_check, QtWidgets.QLabel("Range"),
                         self.range_combo, self.reset_button),
                        (QtWidgets.QLabel("Mode"), self.mode_combo, self.animate_button,
                         self.export_image_button, self.export_anim_button)):
            row = QtWidgets.QHBoxLayout()
            for w in widgets:
                row.addWidget(w)
            row.addStretch(1)
            ll.addLayout(row)
        self.browser.addWidget(left)

        right = QtWidgets.QSplitter(QtCore.Qt.Orientation.Vertical)
        cols = QtWidgets.QWidget()
        cl = QtWidgets.QGridLayout(cols)
        cl.setContentsMargins(0, 0, 0, 0)
        self.shape_column, self.app_column = ModeColumn("S"), ModeColumn("A")
        for j, (title, col) in enumerate((("Shape modes", self.shape_column),
                                          ("Appearance modes", self.app_column))):
            cl.addWidget(QtWidgets.QLabel(f"<b>{title}</b>"), 0, j)
            cl.addWidget(col, 1, j)
        self.speech_note = QtWidgets.QLabel("", wordWrap=True)
        self.speech_note.setStyleSheet("color: grey;")
        cl.addWidget(self.speech_note, 2, 0, 1, 2)
        self.shape_column.valueChanged.connect(lambda i, v: self._slider_moved("shape", i, v))
        self.app_column.valueChanged.connect(lambda i, v: self._slider_moved("appearance", i, v))
        self.shape_column.selected.connect(lambda i: self._slider_pressed("shape", i))
        self.app_column.selected.connect(lambda i: self._slider_pressed("appearance", i))
        right.addWidget(cols)
        self.plot = pg.PlotWidget()
        self.plot.setLabel("left", "variance explained (%)")
        self.plot.setLabel("bottom", "mode")
        # the legend in two columns above the 100% line, where no bar or curve goes
        self.plot.addLegend(offset=(40, 2), colCount=2)
        self.plot.getAxis("left").setTicks([[(v, str(v)) for v in range(0, 101, 20)]])
        self.plot.setYRange(0, 100 * Y_HEADROOM, padding=0)
        made = []
        for what, colour, sym in (("shape", (80, 160, 255), "o"),
                                  ("appearance", (255, 150, 60), "s")):
            made.append(pg.BarGraphItem(x=[], height=[], width=0.4, brush=colour,
                                        name=f"{what}, per mode"))
            made.append(pg.PlotDataItem(pen=pg.mkPen(colour, width=2), symbol=sym, symbolSize=5,
                                        name=f"{what}, cumulative"))
        self.shape_bars, self.shape_cum, self.app_bars, self.app_cum = made
        for item in made:
            self.plot.addItem(item)
        right.addWidget(self.plot)
        right.setSizes([420, 260])
        self.browser.addWidget(right)
        self.browser.setSizes([520, 480])

    # ------------------------------------------------------------------ model
    def set_model(self, model) -> None:
        """Show ``model`` (a FaceModel, or None): rebuild sliders, plot and the display pose."""
        self.animate(False)
        self.model, self._tex_key = model, None
        self.message.setVisible(model is None)
        self.browser.setVisible(model is not None)
        if model is None:
            self.b_shape = self.b_app = np.zeros(0)
            self.image = None
            self.image_item.clear()
            return
        s = model.summary()
        sx, sa = np.asarray(s["shape_explained"]), np.asarray(s["appearance_explained"])
        self.b_shape, self.b_app = np.zeros(len(sx)), np.zeros(len(sa))
        self.shape_column.set_modes(sx, self.k_sd)
        self.app_column.set_modes(sa, self.k_sd)
        self.mode_combo.blockSignals(True)
        self.mode_combo.clear()
        for kind, n, p in (("shape", len(sx), "Shape"), ("appearance", len(sa), "Appearance")):
            for i in range(n):
                self.mode_combo.addItem(f"{p} {i + 1}", f"{kind}:{i}")
        self.mode_combo.blockSignals(False)
        self.select_mode("shape" if len(sx) else "appearance", 0)
        for bars, curve, ex, dx in ((self.shape_bars, self.shape_cum, sx, -0.2),
                                    (self.app_bars, self.app_cum, sa, 0.2)):
            x = np.arange(1, len(ex) + 1, dtype=float)
            bars.setOpts(x=x + dx, height=100 * ex, width=0.4)
            curve.setData(x, 100 * np.cumsum(ex))
        n = max(len(sx), len(sa), 1)
        step = 1 if n <= 12 else 5 if n <= 60 else 10  # whole modes, from 1
        self.plot.getAxis("bottom").setTicks(
            [[(v, str(v)) for v in [1, *range(step, n + 1, step)] if v <= n]])
        self.plot.setXRange(0.4, n + 0.6)
        self.plot.setYRange(0, 100 * Y_HEADROOM, padding=0)
        self.refresh_speech()
        h, w = model.appearance.warp.mask.shape
        k = self.display_scale
        pad = int(round(0.12 * max(h, w) * k))
        r = model.reference
        self.display_pose = Similarity(r.scale * k, r.rotation, r.tx * k + pad, r.ty * k + pad)
        self.out_shape = (int(round(h * k)) + 2 * pad, int(round(w * k)) + 2 * pad)
        self.redraw()
        self.vb.setRange(QtCore.QRectF(0, 0, self.out_shape[1], self.out_shape[0]), padding=0.02)

    def refresh_speech(self) -> None:
        """Each mode's share of speech beside its slider, from the project's codebook when it
        was built on this model (:func:`.speech_share.speech_shares`), else a note why not."""
        from workbench.views.model.speech_share import (SHARE_TOOLTIP, UNUSED_TOOLTIP,
                                                      speech_shares)

        p = getattr(self.session, "project", None)
        try:
            shape, app, note = speech_shares(None if p is None else p.directory, self.model,
                                             getattr(self.session, "model_row", None))
        except Exception as exc:            # an unreadable codebook is a note, never a crash
            shape, app, note = None, None, f"no share of speech: {exc}"
        self.speech_share = (shape, app)
        self.shape_column.set_speech(shape, SHARE_TOOLTIP, UNUSED_TOOLTIP)
        self.app_column.set_speech(app, SHARE_TOOLTIP, UNUSED_TOOLTIP)
        self.speech_note.setText(note)
        self.speech_note.setToolTip(SHARE_TOOLTIP if shape is not None else "")

    def parameters(self) -> tuple[np.ndarray, np.ndarray]:
        """(shape, appearance) parameters in sd units, as the sliders show them."""
        return self.b_shape.copy(), self.b_app.copy()

    def set_parameters(self, b_shape=None, b_app=None) -> None:
        """Move the sliders to ``b_shape`` / ``b_app`` (sd units, rounded to slider steps and
        clipped to the range; None leaves a column as it is), then redraw once."""
        if b_shape is not None:
            self.b_shape[:] = self.shape_column.set_values(b_shape)
        if b_app is not None:
            self.b_app[:] = self.app_column.set_values(b_app)
        self.redraw()
        self.parametersChanged.emit(*self.parameters())

    def reset(self) -> None:
        """Every slider back to 0 (the mean face)."""
        self.animate(False)
        self.set_parameters(np.zeros_like(self.b_shape), np.zeros_like(self.b_app))

    def set_range(self, k_sd: float) -> None:
        """Slider range +-``k_sd`` sd (2 or 3); values outside are clipped."""
        self.k_sd = float(k_sd)
        idx = self.range_combo.findData(self.k_sd)
        if idx >= 0 and idx != self.range_combo.currentIndex():
            self.range_combo.setCurrentIndex(idx)
        self.shape_column.set_range(self.k_sd)
        self.app_column.set_range(self.k_sd)

    def set_display_mode(self, mode: str) -> None:
        """``"both"``, ``"shape"`` (mean texture) or ``"appearance"`` (mean shape)."""
        if mode not in DISPLAY_MODES:
            raise ValueError(f"display mode must be one of {', '.join(DISPLAY_MODES)}")
        self.display_mode = mode
        idx = self.display_combo.findData(mode)
        if idx != self.display_combo.currentIndex():
            self.display_combo.setCurrentIndex(idx)
        self.redraw()

    def select_mode(self, kind: str, index: int) -> None:
        """The mode (``"shape"``/``"appearance"``, 0-based) that Animate and Export sweep."""
        sel = (kind, int(index))
        if sel != self.selected:
            was = self._anim.isActive()
            self.animate(False)
            self.selected = sel
            self.animate(was)
        idx = self.mode_combo.findData(f"{kind}:{int(index)}")
        if idx >= 0 and idx != self.mode_combo.currentIndex():
            self.mode_combo.setCurrentIndex(idx)

    def _mode_picked(self, idx: int) -> None:
        data = self.mode_combo.itemData(idx)
        if data:
            self.select_mode(data.split(":")[0], int(data.split(":")[1]))

    def _slider_pressed(self, kind: str, i: int) -> None:
        self.animate(False)                    # the user takes the slider over
        self.select_mode(kind, i)

    def _slider_moved(self, kind: str, i: int, sd: float) -> None:
        (self.b_shape if kind == "shape" else self.b_app)[i] = sd
        self.redraw()
        self.parametersChanged.emit(*self.parameters())

    # ------------------------------------------------------------------ rendering
    def render_image(self, b_shape=None, b_app=None, mode: str | None = None) -> np.ndarray:
        """The face for parameters in sd units (default the sliders') and a display mode.

        Same pixels as ``model.render(display_pose, p, q, out_shape=out_shape)`` (exactly for
        the mean texture), but the texture ``A0 + sum q_i A_i`` is cached and summed over the
        non-zero modes only, without BLAS: a shape slider re-warps only, and a busy machine's
        BLAS thread pool cannot stall a redraw.
        """
        m, mode = self.model, mode or self.display_mode
        bs = self.b_shape if b_shape is None else np.asarray(b_shape, float)
        ba = self.b_app if b_app is None else np.asarray(b_app, float)
        p = bs * m.shape.pca.sd if mode != "appearance" else None
        q = ba * m.appearance.pca.sd if mode != "shape" else None
        img, _ = m.appearance.warp.from_base(self._texture(q), m.landmarks(self.display_pose, p),
                                             self.out_shape)
        return (np.clip(img, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)

    def _texture(self, q) -> np.ndarray:
        pca = self.model.appearance.pca
        if q is None or not np.any(q):
            return pca.mean.reshape(-1, 3)
        if self._tex_key != q.tobytes():
            v = pca.mean.copy()
            for i in np.flatnonzero(q):
                v += pca.components[i] * q[i]
            self._tex_key, self._tex = q.tobytes(), v.reshape(-1, 3)
        return self._tex

    def redraw(self) -> None:
        """Render the current parameters into the image item (and the landmark overlay)."""
        if self.model is None:
            return
        self.image = self.render_image()
        self.image_item.setImage(self.image, autoLevels=False, levels=(0, 255))
        if self.overlay_check.isChecked():
            shape_on = self.display_mode != "appearance"
            pts = self.model.landmarks(self.display_pose,
                                       self.b_shape * self.model.shape.pca.sd if shape_on else None)
            self.points.setData(pts[:, 0], pts[:, 1])
            if self.model.scheme is not None:
                seg = pts[self.model.scheme.edges().ravel()]
                self.lines.setData(seg[:, 0], seg[:, 1])
        else:
            self.points.clear()
            self.lines.clear()
        self.rendered.emit(self.image)

    # ------------------------------------------------------------------ animation
    def animate(self, on: bool = True) -> None:
        """Start or stop sweeping the selected mode -range..+range and back (QTimer, 25 fps)."""
        on = bool(on) and self.model is not None
        if on == self._anim.isActive():
            self.animate_button.setChecked(on)
            return
        col, i = self._selected_slider()
        if on and col is not None:
            self._anim_restore, self._anim_phase = col.sliders[i].value(), 0
            self._anim.start()
        else:
            self._anim.stop()
            if col is not None:
                col.sliders[i].setValue(self._anim_restore)
        with QtCore.QSignalBlocker(self.animate_button):
            self.animate_button.setChecked(self._anim.isActive())

    def is_animating(self) -> bool:
        return self._anim.isActive()

    def _selected_slider(self):
        kind, i = self.selected
        col = self.shape_column if kind == "shape" else self.app_column
        return (col, i) if i < len(col.sliders) else (None, 0)

    def _animate_step(self) -> None:
        col, i = self._selected_slider()
        if col is None:
            return self._anim.stop()
        v = sweep_values(self.k_sd, 50)[self._anim_phase % 50]
        self._anim_phase += 1
        col.sliders[i].setValue(int(round(v * STEPS_PER_SD)))

    # ------------------------------------------------------------------ export
    def export_image(self, path) -> Path:
        """Write the face as shown (without the overlay) to a PNG, atomically."""
        if self.image is None:
            raise ValueError("no model to export")
        return write_png(path, self.image)

    def animation_frames(self, n_frames: int = 50, kind_index=None) -> list[np.ndarray]:
        """Frames of the selected mode (or ``kind_index``) sweeping, others as the sliders."""
        kind, i = kind_index or self.selected
        mode = self.display_mode if self.display_mode in ("both", kind) else "both"
        frames = []
        for v in sweep_values(self.k_sd, int(n_frames)):
            bs, ba = self.parameters()
            (bs if kind == "shape" else ba)[i] = v
            frames.append(self.render_image(bs, ba, mode))
        return frames

    def export_animation(self, path, n_frames: int = 50, fps: float = 25.0,
                         kind_index=None) -> Path:
        """A GIF or mp4 (by extension) of the selected mode sweeping +-range, atomically."""
        check_animation_path(path)
        return write_animation(path, self.animation_frames(n_frames, kind_index), fps)

    def _ask_export(self, animation: bool) -> None:
        what = "Export animation" if animation else "Export image"
        path, filt = QtWidgets.QFileDialog.getSaveFileName(
            self, what, "mode.gif" if animation else "face.png",
            "GIF animation (*.gif);;H.264 video (*.mp4)" if animation else "PNG image (*.png)")
        if path and not Path(path).suffix:
            path += ".mp4" if "mp4" in filt else ".gif" if animation else ".png"
        if path:
            self._guarded(what, lambda: (self.export_animation if animation
                                         else self.export_image)(path))

    def _guarded(self, what: str, fn) -> None:
        QtWidgets.QApplication.setOverrideCursor(QtCore.Qt.CursorShape.WaitCursor)
        try:
            out = fn()
        except Exception as exc:
            self._error(f"{what} failed: {exc}")
        else:
            self.session.status.emit(f"{what}: wrote {out}")
        finally:
            QtWidgets.QApplication.restoreOverrideCursor()

    def _error(self, text: str) -> None:
        show_error(self, self.session, text, self.train_panel.show_dialogs)

    # ------------------------------------------------------------------ training
    def start_training(self, settings: TrainSettings | None = None) -> bool:
        """Train in the background with ``settings`` (default: the panel's); see TrainPanel."""
        return self.train_panel.start(settings)

    def cancel_training(self) -> None:
        self.train_panel.cancel()

    def is_training(self) -> bool:
        return self.train_panel.thread is not None

    def shutdown(self, timeout_ms: int = 5000) -> None:
        """Cancel any training and wait for its thread (call before the window closes)."""
        self.animate(False)
        self.train_panel.shutdown(timeout_ms)
