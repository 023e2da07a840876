"""The annotation view: place, drag, select, transform and flag landmarks on video frames.

Every edit is a :class:`~workbench.commands.SetLandmarksCommand` on the session's undo stack,
persisted to the store at once. Frames load in the background (only the latest request counts).
"""
from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

from core.shape import get_scheme
from workbench.commands import LandmarkState, SetLandmarksCommand, state_of
from workbench.items import FIXED, OCCLUDED, LandmarkOverlay
from workbench.seekbar import SeekBar

__all__ = ["AnnotateView"]


class AnnotateView(QtWidgets.QWidget):
    """Hand annotation of the current media's frames."""

    def __init__(self, session, loader, shortcuts, parent=None):
        super().__init__(parent)
        self.session, self.loader = session, loader
        self.scheme = get_scheme("ibug68")
        self.state: LandmarkState | None = None       # the shown frame's user landmarks
        self.predicted = None                         # shown read-only when no user set
        self.selected = np.zeros(self.scheme.n_points, bool)
        self.image = None
        self.last_error: QtWidgets.QMessageBox | None = None
        self._drag = None
        self._step, self._last_step = 1.0, 0.0
        self._fit_pending = False
        self._shown = -1
        self._build()
        self._bind(shortcuts)
        session.mediaChanged.connect(self._on_media)
        session.frameChanged.connect(self._on_frame)
        session.landmarksChanged.connect(self._on_landmarks)
        session.projectChanged.connect(self._on_project)
        loader.frameReady.connect(self._on_frame_ready)
        loader.failed.connect(lambda m, i, msg: self._error(f"Cannot read frame {i}: {msg}"))

    # --- layout -------------------------------------------------------------------------
    def _build(self) -> None:
        lay = QtWidgets.QVBoxLayout(self)
        bar = QtWidgets.QHBoxLayout()
        self.media_box = QtWidgets.QComboBox()
        self.media_box.setMinimumWidth(140)
        self.media_box.activated.connect(self._pick_media)
        bar.addWidget(QtWidgets.QLabel("Media"))
        bar.addWidget(self.media_box)
        self.frame_label = QtWidgets.QLabel("no media")
        bar.addWidget(self.frame_label)
        bar.addStretch(1)
        for text, slot, tip in (
                ("Copy previous", self.copy_previous, "Copy the previous annotated frame (C)"),
                ("Propagate", self.propagate, "Optical flow to the next frame (P)"),
                ("Fit model", self.fit_model, "Fit the current model, keeping fixed points (F)"),
                ("Occluded", self.toggle_occluded, "Mark selected points occluded (O)"),
                ("Delete", self.delete_selected, "Remove selected points (Del)"),
                ("Import...", self.import_dialog, "Import .pts / LJSON for this frame or all"),
                ("Export...", self.export_dialog, "Export .pts / LJSON for this frame or all"),
                ("Fit view", self.fit_view, "Zoom to the whole frame (Z)")):
            b = QtWidgets.QPushButton(text)
            b.setToolTip(tip)
            b.clicked.connect(slot)
            bar.addWidget(b)
        lay.addLayout(bar)
        self.canvas = pg.GraphicsLayoutWidget()
        self.canvas.setBackground("k")
        self.vb = self.canvas.addViewBox(lockAspect=True, invertY=True)
        self.vb.setMenuEnabled(False)
        self.image_item = pg.ImageItem(axisOrder="row-major")
        self.vb.addItem(self.image_item)
        self.overlay = LandmarkOverlay()
        self.vb.addItem(self.overlay)
        self.overlay.emptyClicked.connect(self._on_empty_click)
        self.overlay.pointPressed.connect(self._on_point_pressed)
        self.overlay.dragStarted.connect(self._on_drag_start)
        self.overlay.dragMoved.connect(self._on_drag_move)
        self.overlay.dragFinished.connect(self._on_drag_finish)
        self.overlay.rubberBand.connect(self._on_band)
        lay.addWidget(self.canvas, 1)
        self.seekbar = SeekBar()
        self.seekbar.seek.connect(self.session.set_frame)
        lay.addWidget(self.seekbar)
        self.hint = QtWidgets.QLabel()
        self.hint.setWordWrap(True)          # a long hint wraps, never widens the window
        lay.addWidget(self.hint)

    VIEW = "Annotate"

    def _bind(self, sc) -> None:
        v = self.VIEW
        sc.add(self, v, "Right", "Next frame (speeds up when held)", lambda: self._walk(+1), True)
        sc.add(self, v, "Left", "Previous frame (speeds up when held)", lambda: self._walk(-1), True)
        sc.add(self, v, "Ctrl+Right", "Next annotated frame", lambda: self.jump_annotated(+1))
        sc.add(self, v, "Ctrl+Left", "Previous annotated frame", lambda: self.jump_annotated(-1))
        sc.add(self, v, "Home", "First frame", lambda: self.session.set_frame(0))
        sc.add(self, v, "End", "Last frame", lambda: self.session.set_frame(10 ** 9))
        sc.add(self, v, "C", "Copy landmarks of the previous annotated frame", self.copy_previous)
        sc.add(self, v, "P", "Propagate to the next frame by optical flow", self.propagate)
        sc.add(self, v, "F", "Fit the model as a starting guess (fixed points kept)", self.fit_model)
        sc.add(self, v, "O", "Toggle occluded on the selection", self.toggle_occluded)
        sc.add(self, v, "Del", "Remove the selected points", self.delete_selected)
        sc.add(self, v, "Ctrl+A", "Select all points", self.select_all)
        sc.add(self, v, "Esc", "Clear the selection", self.clear_selection)
        sc.add(self, v, "R", "Rotate the selection 2 degrees clockwise", lambda: self.transform(rotate=2))
        sc.add(self, v, "Shift+R", "Rotate the selection 2 degrees anticlockwise",
               lambda: self.transform(rotate=-2))
        sc.add(self, v, "=", "Enlarge the selection 2%", lambda: self.transform(scale=1.02))
        sc.add(self, v, "-", "Shrink the selection 2%", lambda: self.transform(scale=1 / 1.02))
        for key, d in (("Shift+Left", (-1, 0)), ("Shift+Right", (1, 0)), ("Shift+Up", (0, -1)),
                       ("Shift+Down", (0, 1))):
            sc.add(self, v, key, "Nudge the selection 1 px", lambda d=d: self.transform(shift=d), True)
        sc.add(self, v, "Z", "Zoom to fit the frame", self.fit_view)
        sc.note(v, "Click", "Place the next unplaced point / select a point (Ctrl adds)")
        sc.note(v, "Drag point", "Move it (or the whole selection); it becomes fixed")
        sc.note(v, "Shift+drag", "Select the points in a rectangle")
        sc.note(v, "Wheel / drag", "Zoom / pan")

    # --- session -> view ----------------------------------------------------------------
    def _on_project(self) -> None:
        self.media_box.clear()
        p = self.session.project
        self.loader.set_project(None if p is None else p.directory)
        for m in ([] if p is None else p.media()):
            self.media_box.addItem(f"{m.name} ({m.n_frames} frames)", m.id)

    def _pick_media(self, row: int) -> None:
        mid = self.media_box.itemData(row)
        media = next((m for m in self.session.project.media() if m.id == mid), None)
        self.session.set_media(media)

    def _on_media(self, media) -> None:
        self.image = None
        self._shown = -1
        self.image_item.clear()
        if media is None:
            self.frame_label.setText("no media")
            return
        i = self.media_box.findData(media.id)
        if i >= 0:
            self.media_box.setCurrentIndex(i)
        self.seekbar.set_frames(media.n_frames)
        self._refresh_marks()
        self._fit_pending = True

    def _refresh_marks(self) -> None:
        m = self.session.media
        if m is None:
            return
        p = self.session.project
        self.seekbar.set_marks(p.annotated_frames(m.id), p.annotated_frames(m.id, kind="predicted"))

    def _on_frame(self, index: int) -> None:
        m = self.session.media
        if m is None:
            return
        self.seekbar.set_current(index)
        self.frame_label.setText(f"frame {index + 1} / {m.n_frames}")
        if not self.isVisible():  # a hidden view (Annotate or Track) catches up when shown,
            self._stale = True    # so a frame change is decoded once, not once per view
            return
        self._stale = False
        if self._shown != index or self.image is None:
            self.loader.request(m, index)
        self._load_landmarks()

    def showEvent(self, event) -> None:
        super().showEvent(event)
        if getattr(self, "_stale", False):
            self._on_frame(self.session.frame)

    def _on_frame_ready(self, media_id: int, index: int, img) -> None:
        m = self.session.media
        if m is None or m.id != media_id or index != self.session.frame:
            return  # a newer request won
        self.image = img
        self._shown = index
        self.image_item.setImage(img, levels=(0, 255))
        if getattr(self, "_fit_pending", False):
            self._fit_pending = False
            self.fit_view()

    def _on_landmarks(self, media_id: int, frame: int) -> None:
        m = self.session.media
        if m is not None and m.id == media_id:
            self._refresh_marks()
            if frame == self.session.frame:
                self._load_landmarks()

    def _load_landmarks(self) -> None:
        m, p = self.session.media, self.session.project
        row = p.get_landmarks(m.id, self.session.frame, kind="user")
        self.state = state_of(row)
        if row is not None:
            self.scheme = get_scheme(row.scheme)
        pred = None if row is not None else p.get_landmarks(m.id, self.session.frame, kind="predicted")
        self.predicted = state_of(pred)
        n = self.scheme.n_points
        if len(self.selected) != n:
            self.selected = np.zeros(n, bool)
        self._redraw()

    def _redraw(self) -> None:
        shown = self.state or self.predicted
        edges, names = self.scheme.edges(), self.scheme.point_names
        if shown is None:
            self.overlay.set_data(np.full((0, 2), np.nan), edges=edges, names=names)
        else:
            self.overlay.set_data(shown.points, shown.flags, self.selected & (self.state is not None),
                                  edges=edges, names=names, editable=True,
                                  muted=self.state is None)
        self._update_hint()

    def _update_hint(self) -> None:
        if self.session.media is None:
            self.hint.setText("Open a project (File > Open) or the sample project.")
            return
        if self.state is None:
            extra = " Predicted points shown in grey: edit them to correct." if self.predicted else ""
            self.hint.setText("Not annotated: click to place point 0 "
                              f"({self.scheme.point_names[0]}), or press C to copy the previous "
                              "annotated frame." + extra)
            return
        todo = np.flatnonzero(~np.isfinite(self.state.points).all(axis=1))
        if len(todo):
            self.hint.setText(f"{len(todo)} points to place; next: {todo[0]} "
                              f"({self.scheme.point_names[todo[0]]}). Drag to move; Ctrl+Z undoes.")
        else:
            self.hint.setText(f"All {len(self.state.points)} points placed ({self.state.provenance}); "
                              f"{int(self.selected.sum())} selected.")

    # --- edits --------------------------------------------------------------------------
    def _editable_state(self) -> LandmarkState:
        """The state to edit: the user's, else a correction of the prediction, else empty."""
        if self.state is not None:
            return self.state.copy()
        n = self.scheme.n_points
        if self.predicted is not None:
            return LandmarkState(self.predicted.points.copy(), self.predicted.flags.copy(),
                                 "corrected", self.predicted.scheme)
        return LandmarkState(np.full((n, 2), np.nan), np.zeros(n, np.uint8), "manual", self.scheme.name)

    def commit(self, new: LandmarkState | None, text: str) -> None:
        m = self.session.media
        if m is None or self.session.project is None:
            return
        before = state_of(self.session.project.get_landmarks(m.id, self.session.frame, kind="user"))
        self.session.undo_stack.push(SetLandmarksCommand(self.session, m.id, self.session.frame,
                                                         before, new, text))

    def _on_empty_click(self, x: float, y: float, modifiers) -> None:
        if self.session.media is None:
            return
        st = self._editable_state()
        todo = np.flatnonzero(~np.isfinite(st.points).all(axis=1))
        if len(todo) == 0:
            self.clear_selection()
            return
        i = int(todo[0])
        st.points[i] = (x, y)
        self.commit(st, f"Place point {i}")

    def _on_point_pressed(self, i: int, modifiers) -> None:
        if modifiers & (QtCore.Qt.KeyboardModifier.ControlModifier | QtCore.Qt.KeyboardModifier.ShiftModifier):
            self.selected[i] = not self.selected[i]
        else:
            self.selected[:] = False
            self.selected[i] = True
        self._redraw()

    def _on_drag_start(self, i: int) -> None:
        if not self.selected[i]:
            self.selected[:] = False
            self.selected[i] = True
        st = self._editable_state()
        self._drag = (st, st.points.copy())

    def _on_drag_move(self, dx: float, dy: float) -> None:
        if self._drag is None:
            return
        st, origin = self._drag
        st.points[self.selected] = origin[self.selected] + (dx, dy)
        self.overlay.set_data(st.points, st.flags, self.selected)

    def _on_drag_finish(self) -> None:
        if self._drag is None:
            return
        st, origin = self._drag
        self._drag = None
        if np.allclose(st.points[self.selected], origin[self.selected], equal_nan=True):
            self._redraw()
            return
        st.flags[self.selected] |= FIXED
        self.commit(st, f"Move {int(self.selected.sum())} point(s)")

    def _on_band(self, rect) -> None:
        shown = self.state or self.predicted
        if shown is None:
            return
        x, y = shown.points[:, 0], shown.points[:, 1]
        inside = (x >= rect.left()) & (x <= rect.right()) & (y >= rect.top()) & (y <= rect.bottom())
        self.selected = self.selected | inside
        self._redraw()

    def select_all(self) -> None:
        self.selected[:] = True
        self._redraw()

    def clear_selection(self) -> None:
        self.selected[:] = False
        self._redraw()

    def toggle_occluded(self) -> None:
        if self.state is None or not self.selected.any():
            return
        st = self.state.copy()
        on = not (st.flags[self.selected] & OCCLUDED).all()
        st.flags[self.selected] = np.where(on, st.flags[self.selected] | OCCLUDED,
                                           st.flags[self.selected] & ~np.uint8(OCCLUDED))
        self.commit(st, "Mark occluded" if on else "Mark visible")

    def delete_selected(self) -> None:
        if self.state is None or not self.selected.any():
            return
        st = self.state.copy()
        st.points[self.selected] = np.nan
        st.flags[self.selected] = 0
        n = int(self.selected.sum())
        self.selected[:] = False
        self.commit(None if not np.isfinite(st.points).any() else st, f"Delete {n} point(s)")

    def transform(self, rotate: float = 0.0, scale: float = 1.0, shift=(0.0, 0.0)) -> None:
        """Rotate (degrees), scale and shift the selected points about their centroid."""
        if self.state is None or not self.selected.any():
            return
        st = self.state.copy()
        sel = self.selected & np.isfinite(st.points).all(axis=1)
        if not sel.any():
            return
        pts = st.points[sel]
        c = pts.mean(axis=0)
        a = np.deg2rad(rotate)
        R = scale * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        st.points[sel] = (pts - c) @ R.T + c + np.asarray(shift, float)
        st.flags[sel] |= FIXED
        what = "Rotate" if rotate else ("Scale" if scale != 1.0 else "Nudge")
        self.commit(st, f"{what} {int(sel.sum())} point(s)")

    # --- navigation ---------------------------------------------------------------------
    def _walk(self, direction: int) -> None:
        now = time.monotonic()
        self._step = min(self._step * 1.3, 25.0) if now - self._last_step < 0.12 else 1.0
        self._last_step = now
        self.session.set_frame(self.session.frame + direction * int(self._step))

    def jump_annotated(self, direction: int) -> None:
        m = self.session.media
        if m is None:
            return
        frames = self.session.project.annotated_frames(m.id)
        f = self.session.frame
        later = frames[frames > f] if direction > 0 else frames[frames < f]
        if len(later):
            self.session.set_frame(int(later[0] if direction > 0 else later[-1]))

    def fit_view(self) -> None:
        if self.image is not None:
            h, w = self.image.shape[:2]
            self.vb.setRange(QtCore.QRectF(0, 0, w, h), padding=0.02)

    # --- tools --------------------------------------------------------------------------
    def copy_previous(self) -> None:
        m = self.session.media
        if m is None:
            return
        frames = self.session.project.annotated_frames(m.id)
        prev = frames[frames < self.session.frame]
        if not len(prev):
            self.session.status.emit("No earlier annotated frame to copy from")
            return
        row = self.session.project.get_landmarks(m.id, int(prev[-1]), kind="user")
        st = state_of(row)
        st = LandmarkState(st.points, st.flags & ~np.uint8(FIXED), "manual", st.scheme)
        self.commit(st, f"Copy landmarks of frame {int(prev[-1]) + 1}")

    def propagate(self) -> None:
        """Track the points to the next frame with pyramidal Lucas-Kanade; go there."""
        import cv2

        m, p = self.session.media, self.session.project
        if m is None or self.state is None or self.session.frame + 1 >= m.n_frames:
            return
        nxt = self.session.frame + 1
        a = cv2.cvtColor(p.read_frame(m, self.session.frame), cv2.COLOR_RGB2GRAY)
        b = cv2.cvtColor(p.read_frame(m, nxt), cv2.COLOR_RGB2GRAY)
        pts = self.state.points
        ok = np.isfinite(pts).all(axis=1)
        new = pts.copy()
        moved, status, _ = cv2.calcOpticalFlowPyrLK(a, b, pts[ok].astype(np.float32).reshape(-1, 1, 2),
                                                    None, winSize=(21, 21), maxLevel=3)
        good = status.ravel() == 1
        tracked = moved.reshape(-1, 2)
        idx = np.flatnonzero(ok)
        new[idx[good]] = tracked[good]
        st = LandmarkState(new, self.state.flags & ~np.uint8(FIXED), "manual", self.state.scheme)
        before = state_of(p.get_landmarks(m.id, nxt, kind="user"))
        self.session.undo_stack.push(SetLandmarksCommand(self.session, m.id, nxt, before, st,
                                                         f"Propagate to frame {nxt + 1}"))
        self.session.set_frame(nxt)

    def fit_model(self) -> None:
        """Fit the current model from the current points; user-fixed points stay put."""
        model = self.session.model
        if model is None or self.state is None or self.image is None:
            self.session.status.emit("Fitting needs a model (Model view) and placed points")
            return
        st = self.state.copy()
        pts = st.points
        if not np.isfinite(pts).all() or model.n_points != len(pts):
            self.session.status.emit("Fitting needs every point placed with the model's scheme")
            return
        fixed = (st.flags & FIXED).astype(bool)
        try:
            from core.fitting import AAMFitter
        except ImportError:
            AAMFitter = None
        if AAMFitter is not None:
            if getattr(self, "_fitter_for", None) is not model:
                self._fitter, self._fitter_for = AAMFitter(model), model
            res = self._fitter.fit(self.image, pts, fixed=(fixed, pts.copy()) if fixed.any() else None)
            new = res.landmarks
        else:  # regularise through the shape model (Eq. 1, clamped to 3 sd)
            pose, sp = model.shape.project(pts)
            new = model.landmarks(pose, model.shape.pca.clamp(sp, 3.0))
        new = np.where(fixed[:, None], pts, new)
        self.commit(LandmarkState(new, st.flags, st.provenance, st.scheme), "Fit model")

    # --- import / export ----------------------------------------------------------------
    def _error(self, message: str) -> None:
        box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Icon.Critical, "Workbench", message,
                                    QtWidgets.QMessageBox.StandardButton.Ok, self)
        box.setWindowModality(QtCore.Qt.WindowModality.WindowModal)
        box.open()
        self.last_error = box
        self.session.status.emit(message)

    def import_dialog(self) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(
            self, "Import landmarks for this frame", "", "Landmarks (*.pts *.ljson *.json *.csv)")
        if path:
            self.import_file(path)

    def import_file(self, path: str) -> bool:
        """Import one landmark file onto the current frame; a bad file changes nothing."""
        from core.shape import LandmarkFormatError, check_point_count, read_landmarks

        try:
            pts = read_landmarks(path)
            check_point_count(pts, self.scheme.n_points, path, self.scheme.name)
        except LandmarkFormatError as exc:
            self._error(f"Cannot import: {exc}")
            return False
        n = len(pts)
        self.commit(LandmarkState(pts, np.zeros(n, np.uint8), "manual", self.scheme.name),
                    f"Import {Path(path).name}")
        return True

    def import_folder(self, folder: str) -> int:
        """Import ``*.pts``/``*.ljson`` whose names end in a frame number (1-based)."""
        imported = 0
        self.session.undo_stack.beginMacro(f"Import {folder}")
        try:
            for f in sorted(Path(folder).iterdir()):
                m = re.search(r"(\d+)$", f.stem)
                if f.suffix.lower() not in (".pts", ".ljson") or not m:
                    continue
                frame = int(m.group(1)) - 1
                if not 0 <= frame < self.session.media.n_frames:
                    continue
                self.session.set_frame(frame)
                imported += bool(self.import_file(str(f)))
        finally:
            self.session.undo_stack.endMacro()
        return imported

    def export_dialog(self) -> None:
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self, "Export this frame (or choose a folder name ending in / for all)", "",
            "iBUG pts (*.pts);;LJSON (*.ljson)")
        if path:
            self.export(path, all_frames=path.endswith("/"))

    def export(self, path: str, all_frames: bool = False) -> int:
        """Write this frame's landmarks to ``path``, or every annotated frame into a folder."""
        from core.shape import write_landmarks, write_ljson

        m, p = self.session.media, self.session.project
        frames = p.annotated_frames(m.id) if all_frames else [self.session.frame]
        out = Path(path)
        written = 0
        for f in frames:
            row = p.get_landmarks(m.id, int(f), kind="user")
            if row is None:
                continue
            target = out / f"{m.name}_f{int(f) + 1:05d}.pts" if all_frames else out
            if target.suffix.lower() == ".ljson":
                write_ljson(target, row.points)
            else:
                if not np.isfinite(row.points).all():
                    self._error(f"Frame {int(f) + 1} has unplaced points; .pts cannot hold them")
                    continue
                write_landmarks(target, row.points)
            written += 1
        self.session.status.emit(f"Exported {written} frame(s) to {out}")
        return written
