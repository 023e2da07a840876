"""The correspondence editor: which mesh vertex each landmark belongs to (paper Section 6:
"defined manually prior to synthesis").

The talker's adapted mesh is drawn (front view by default, turnable with the Avatar tab's
pose) with every vertex as a grey dot and the constrained ones in red with their landmark
numbers; click a landmark in the list (or press N / P for the next / previous), then click the
vertex it belongs to: the nearest vertex facing the camera is paired with it (an undoable
edit; with "Mirror" on, its mirror landmark gets the mirror vertex too). **Check** runs the
file checks (one vertex per point, mirror symmetry), **Save** writes the JSON (atomically),
**Load** reads one, **Apply** rebuilds the avatar with the edited pairs.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from workbench.views.avatar.canvas import AvatarCanvas

__all__ = ["CorrespondenceEditor", "PairCommand"]

PICK_RADIUS_PX = 12.0


class PairCommand(QtGui.QUndoCommand):
    """Pair landmarks with vertices: ``changes`` [(point, old vertex, new vertex)]."""

    def __init__(self, editor: "CorrespondenceEditor", changes, text: str):
        super().__init__(text)
        self.editor, self.changes = editor, list(changes)

    def redo(self) -> None:
        for point, _old, new in self.changes:
            self.editor._set(point, new)
        self.editor.refresh()

    def undo(self) -> None:
        for point, old, _new in reversed(self.changes):
            self.editor._set(point, old)
        self.editor.refresh()


class CorrespondenceEditor(QtWidgets.QWidget):
    """Signals: ``changed()`` after every edit; ``applied(object Correspondence)``;
    ``message(str)``."""

    changed = QtCore.Signal()
    applied = QtCore.Signal(object)
    message = QtCore.Signal(str)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.avatar = None
        self.scheme = None
        self.corr = None
        self.pose = (0.0, 0.0, 0.0)
        self.undo_stack = QtGui.QUndoStack(self)
        self.canvas = AvatarCanvas()
        self.points = QtWidgets.QListWidget()
        self.mirror = QtWidgets.QCheckBox("Mirror (pair the mirror landmark too)")
        self.mirror.setChecked(True)
        self.status = QtWidgets.QLabel("Open a project with a model to edit its correspondence.")
        self.status.setWordWrap(True)
        buttons = QtWidgets.QGridLayout()
        self.buttons = {}
        for i, name in enumerate(("Undo", "Redo", "Check", "Apply", "Load...", "Save...")):
            b = QtWidgets.QPushButton(name)
            self.buttons[name] = b
            buttons.addWidget(b, i // 2, i % 2)
        side = QtWidgets.QVBoxLayout()
        side.addWidget(QtWidgets.QLabel("Landmark (then click its vertex):"))
        side.addWidget(self.points, 1)
        side.addWidget(self.mirror)
        side.addLayout(buttons)
        side.addWidget(self.status)
        lay = QtWidgets.QHBoxLayout(self)
        lay.addWidget(self.canvas, 3)
        lay.addLayout(side, 1)
        self.canvas.clicked.connect(self.pick)
        self.points.currentRowChanged.connect(lambda _r: self.refresh())
        self.buttons["Undo"].clicked.connect(self.undo_stack.undo)
        self.buttons["Redo"].clicked.connect(self.undo_stack.redo)
        self.buttons["Check"].clicked.connect(self.check)
        self.buttons["Apply"].clicked.connect(self.apply)
        self.buttons["Load..."].clicked.connect(lambda: self.load(self.ask_open()))
        self.buttons["Save..."].clicked.connect(lambda: self.save(self.ask_save()))
        for key, step in ((QtCore.Qt.Key.Key_N, 1), (QtCore.Qt.Key.Key_P, -1)):
            sc = QtGui.QShortcut(QtGui.QKeySequence(key), self)
            sc.activated.connect(lambda s=step: self.points.setCurrentRow(
                (self.points.currentRow() + s) % max(self.points.count(), 1)))
        self.ask_open = lambda: self._ask(False)
        self.ask_save = lambda: self._ask(True)

    # --- state --------------------------------------------------------------------------
    def set_avatar(self, avatar) -> None:
        """Edit the correspondence ``avatar`` was built with, on its mesh."""
        from core.avatar import model_scheme

        self.avatar = avatar
        self.scheme = model_scheme(avatar.model)
        self.corr = avatar.mesh.correspondence
        self.undo_stack.clear()
        self.points.blockSignals(True)
        self.points.clear()
        for i, name in enumerate(self.scheme.point_names):
            self.points.addItem(f"{i:2d} {name}")
        self.points.setCurrentRow(0)
        self.points.blockSignals(False)
        self.status.setText(f"{self.corr.scheme} on {self.corr.mesh}: pick a landmark, then "
                            "click its vertex (N / P: next / previous landmark).")
        self.refresh()

    def _set(self, point: int, vertex: int) -> None:
        self.corr = self.corr.with_vertex(point, vertex)

    def refresh(self) -> None:
        """Redraw the mesh with the pairs and relabel the list."""
        if self.avatar is None:
            return
        for i in range(self.points.count()):
            self.points.item(i).setText(f"{i:2d} {self.scheme.point_names[i]} -> vertex "
                                        f"{int(self.corr.vertices[i])}")
        av = self.avatar
        img = av.frame(None, self.pose, wireframe=True).copy()
        xy = av.camera.project(av.mesh.rest, _pose(self.pose))
        for x, y in xy:
            cv2.circle(img, (int(round(x)), int(round(y))), 1, (170, 170, 170), -1)
        sel = self.points.currentRow()
        for i, v in enumerate(self.corr.vertices):
            x, y = (int(round(c)) for c in xy[v])
            colour = (255, 230, 0) if i == sel else (255, 40, 30)
            cv2.circle(img, (x, y), 5 if i == sel else 3, colour, -1, cv2.LINE_AA)
            cv2.putText(img, str(i), (x + 4, y - 3), cv2.FONT_HERSHEY_SIMPLEX, 0.33, colour, 1,
                        cv2.LINE_AA)
        self.image = img
        self.canvas.set_image(img)
        self.changed.emit()

    # --- editing ------------------------------------------------------------------------
    def vertex_at(self, x: float, y: float) -> int | None:
        """The vertex facing the camera nearest to image pixel (x, y), within the pick radius."""
        from core.avatar import rotation_matrix, vertex_normals

        av = self.avatar
        xy = av.camera.project(av.mesh.rest, _pose(self.pose))
        n = vertex_normals(av.mesh.rest, av.mesh.triangles) @ rotation_matrix(*self.pose).T
        facing = n[:, 2] * np.sign(n[av.mesh.constrained[30], 2] or 1.0) > -0.05
        d = np.hypot(xy[:, 0] - x, xy[:, 1] - y)
        d[~facing] = np.inf
        v = int(np.argmin(d))
        return v if d[v] <= PICK_RADIUS_PX else None

    def pick(self, x: float, y: float) -> None:
        """Pair the selected landmark with the vertex clicked at image pixel (x, y)."""
        if self.avatar is None or self.points.currentRow() < 0:
            return
        v = self.vertex_at(x, y)
        if v is None:
            self.status.setText("No vertex there: click on a grey dot.")
            return
        i = self.points.currentRow()
        changes = [(i, int(self.corr.vertices[i]), v)]
        if self.mirror.isChecked():
            j = int(self.scheme.mirror_permutation()[i])
            if j != i:
                mv = int(self.avatar.mesh.mesh.mirror_index()[v])
                changes.append((j, int(self.corr.vertices[j]), mv))
        changes = [c for c in changes if c[1] != c[2]]
        if not changes:
            return
        self.undo_stack.push(PairCommand(self, changes, f"pair {self.scheme.point_names[i]} "
                                                         f"with vertex {v}"))
        self.status.setText(f"{self.scheme.point_names[i]} -> vertex {v}"
                            + (" (and its mirror)" if len(changes) > 1 else ""))

    def check(self) -> bool:
        from core.avatar import CorrespondenceError, check_correspondence

        try:
            st = check_correspondence(self.corr, self.avatar.mesh.mesh, self.scheme,
                                      origin="the edited correspondence")
        except CorrespondenceError as exc:
            self.status.setText(f"Check failed: {exc}")
            return False
        self.status.setText(f"Check passed: one vertex per point; mirror pairs within "
                            f"{st['max_mirror_error']:.2g} mesh units.")
        return True

    def apply(self) -> None:
        """Rebuild the avatar with the edited pairs (after a passing check)."""
        if self.avatar is not None and self.check():
            self.applied.emit(self.corr)

    def _ask(self, save: bool) -> Path | None:
        f = (QtWidgets.QFileDialog.getSaveFileName if save else
             QtWidgets.QFileDialog.getOpenFileName)(self, "Correspondence", "correspondence.json",
                                                     "Correspondence (*.json)")[0]
        return Path(f) if f else None

    def save(self, path) -> None:
        if path is None or self.corr is None:
            return
        path = Path(path)
        try:
            self.corr.save(path)
        except OSError as exc:
            self.status.setText(f"Cannot save {path}: {exc.strerror or exc}")
            return
        self.status.setText(f"Saved {path}.")

    def load(self, path) -> None:
        from core.avatar import CorrespondenceError, check_correspondence, load_correspondence

        if path is None or self.avatar is None:
            return
        try:
            corr = load_correspondence(path)
            check_correspondence(corr, self.avatar.mesh.mesh, self.scheme, origin=str(path))
        except CorrespondenceError as exc:
            self.status.setText(str(exc))
            return
        old = self.corr
        self.undo_stack.push(PairCommand(self, [(i, int(a), int(b)) for i, (a, b) in
                                                enumerate(zip(old.vertices, corr.vertices))
                                                if a != b], f"load {Path(path).name}"))
        self.status.setText(f"Loaded {path}.")


def _pose(p):
    from core.avatar import HeadPose

    return HeadPose(*p)
