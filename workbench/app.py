"""The workbench main window.

This first window previews an annotated image folder (frames with their landmarks drawn by the
scheme's contours) and a trained model's mean face. Editing landmarks, the project store and the
mode browser arrive with the GUI issue; tracking, the codebook and synthesis with theirs. Each
view that is not there yet says so plainly.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

from core.dataset import DatasetError, load_annotated_folder

PENDING = {
    "Track": "Tracking video with the model (inverse-compositional AAM fitting), reviewing "
             "and correcting the track: arrives with the tracking issue.",
    "Codebook": "The synthesis codebook (trajectories, phone alignment, phoneme similarity "
                "matrix) and its inspection views: arrive with the codebook issue.",
    "Synthesis": "Unit-selection synthesis with audio preview and video export: arrives with "
                 "the synthesis issue.",
}


def _pending(text: str) -> QtWidgets.QWidget:
    w = QtWidgets.QWidget()
    lay = QtWidgets.QVBoxLayout(w)
    label = QtWidgets.QLabel(f"<h2>Not here yet</h2><p>{text}</p>")
    label.setWordWrap(True)
    label.setAlignment(QtCore.Qt.AlignmentFlag.AlignCenter)
    lay.addWidget(label)
    return w


class FrameView(pg.GraphicsLayoutWidget):
    """An image in a ViewBox (zoom, pan) with landmarks and the scheme's contours over it."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setBackground("k")
        self.vb = self.addViewBox(lockAspect=True, invertY=True)
        self.image = pg.ImageItem(axisOrder="row-major")
        self.vb.addItem(self.image)
        self.lines = pg.PlotCurveItem(pen=pg.mkPen((80, 220, 255), width=1.5), connect="pairs")
        self.points = pg.ScatterPlotItem(size=6, pen=pg.mkPen("k"), brush=pg.mkBrush(255, 200, 0))
        self.vb.addItem(self.lines)
        self.vb.addItem(self.points)

    def show_frame(self, image: np.ndarray, points: np.ndarray | None = None,
                   edges: np.ndarray | None = None) -> None:
        self.image.setImage(image, levels=(0, 255))
        if points is None:
            self.points.clear()
            self.lines.clear()
        else:
            self.points.setData(points[:, 0], points[:, 1])
            if edges is not None and len(edges):
                seg = points[edges.ravel()]
                self.lines.setData(seg[:, 0], seg[:, 1])
        self.vb.autoRange(padding=0.02)


class AnnotatePreview(QtWidgets.QWidget):
    """Annotated frames of a folder, browsable; read-only until the annotation view lands."""

    def __init__(self, folder: Path | None, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QHBoxLayout(self)
        self.list = QtWidgets.QListWidget()
        self.list.setMaximumWidth(220)
        self.view = FrameView()
        right = QtWidgets.QVBoxLayout()
        self.note = QtWidgets.QLabel(
            "Preview only: placing, dragging and undoing landmarks arrives with the "
            "annotation view (GUI issue).")
        self.note.setWordWrap(True)
        right.addWidget(self.view, 1)
        right.addWidget(self.note)
        lay.addWidget(self.list)
        lay.addLayout(right, 1)
        self.data = None
        self.error = None
        if folder is not None:
            try:
                self.data = load_annotated_folder(folder)
            except DatasetError as exc:
                self.error = str(exc)
                self.note.setText(f"Cannot open {folder}: {exc}")
        if self.data is not None:
            for name in self.data.names:
                self.list.addItem(name)
            self.list.currentRowChanged.connect(self._show)
            self.list.setCurrentRow(0)

    def _show(self, row: int) -> None:
        if self.data is None or row < 0:
            return
        self.view.show_frame(self.data.images[row], self.data.shapes[row], self.data.scheme.edges())


class ModelPreview(QtWidgets.QWidget):
    """The mean face of ``model.npz`` in the project folder, if there is one."""

    def __init__(self, folder: Path | None, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        self.view = FrameView()
        self.label = QtWidgets.QLabel()
        self.label.setWordWrap(True)
        lay.addWidget(self.view, 1)
        lay.addWidget(self.label)
        model_path = None if folder is None else folder / "model.npz"
        if model_path is None or not model_path.exists():
            self.label.setText("No model yet. Train one with <tt>workbench train FOLDER -o "
                               "FOLDER/model.npz</tt>. The mode browser (sliders per mode, "
                               "training in the background) arrives with the GUI issue.")
            return
        from core.model_io import ModelFormatError, load_model

        try:
            model = load_model(model_path)
        except ModelFormatError as exc:
            self.label.setText(f"Cannot load the model: {exc}")
            return
        pose = model.reference
        img = model.render(pose, out_shape=model.appearance.warp.mask.shape)
        edges = model.scheme.edges() if model.scheme is not None else None
        self.view.show_frame(img, model.landmarks(pose), edges)
        s = model.summary()
        self.label.setText(f"Mean face of {model_path.name}: {s['shape_modes']} shape modes, "
                           f"{s['appearance_modes']} appearance modes, {s['n_pixels']} pixels. "
                           "The mode browser arrives with the GUI issue.")


class MainWindow(QtWidgets.QMainWindow):
    def __init__(self, project: Path | None = None):
        super().__init__()
        self.setWindowTitle("Talking-face workbench" + (f" - {project}" if project else ""))
        self.resize(1100, 760)
        self.tabs = QtWidgets.QTabWidget()
        self.setCentralWidget(self.tabs)
        frames = None if project is None else _annotated_folder(project)
        self.views: dict[str, QtWidgets.QWidget] = {
            "Annotate": AnnotatePreview(frames),
            "Model": ModelPreview(project),
        }
        self.views.update({name: _pending(text) for name, text in PENDING.items()})
        for name, widget in self.views.items():
            self.tabs.addTab(widget, name)
        status = "No project open" if project is None else f"Project folder: {project}"
        self.statusBar().showMessage(status + "  |  early build: see each view for what is "
                                              "not there yet")
        quit_action = QtGui.QAction("&Quit", self, shortcut=QtGui.QKeySequence.StandardKey.Quit)
        quit_action.triggered.connect(self.close)
        self.menuBar().addMenu("&File").addAction(quit_action)

    def screenshot(self, out_dir: Path) -> list[Path]:
        out_dir.mkdir(parents=True, exist_ok=True)
        written = []
        for i, name in enumerate(self.views):
            self.tabs.setCurrentIndex(i)
            QtWidgets.QApplication.processEvents()
            path = out_dir / f"{name.lower()}.png"
            self.grab().save(str(path))
            written.append(path)
        return written


def _annotated_folder(project: Path) -> Path:
    """A sample project keeps its hand-annotated frames in ``annotated/``."""
    return project / "annotated" if (project / "project.json").exists() else project


def run_gui(project: str | None, screenshot_dir: str | None = None) -> int:
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    pg.setConfigOptions(antialias=True, imageAxisOrder="row-major")
    folder = Path(project) if project else None
    if folder is not None and not folder.exists():
        print(f"workbench gui: error: {folder}: no such project folder", file=sys.stderr)
        return 2
    win = MainWindow(folder)
    win.show()
    if screenshot_dir:
        QtWidgets.QApplication.processEvents()
        for p in win.screenshot(Path(screenshot_dir)):
            print(p)
        win.close()
        return 0
    return app.exec()
