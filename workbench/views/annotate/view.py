"""The annotation view: place, drag, select, transform and flag landmarks on video frames.

Every edit is a :class:`~workbench.commands.SetLandmarksCommand` on the session's undo stack,
persisted to the store at once. Frames load in the background (only the latest request counts).
A click on a point's marker (its drawn radius on screen, at any zoom) selects it, any other
click places the next point, and the hint line says which before the click. A first shape
comes from the face detector or a dragged box (:mod:`.first_shape`); the legend names the
colours and Help shows the scheme's numbered diagram (:mod:`.diagram`).
"""
from __future__ import annotations

import time

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

from core.shape import get_scheme
from workbench.commands import LandmarkState, SetLandmarksCommand, state_of
from workbench.items import FIXED, OCCLUDED, LandmarkOverlay, point_colours
from workbench.seekbar import SeekBar
from workbench.views.annotate import files, hints, proposals, review, toolbar, tools
from workbench.views.annotate.first_shape import FirstShapeTool
from workbench.views.annotate.legend import SchemeLegend
from workbench.views.annotate.proposals import SPREAD_FRAMES, ProposalTool

__all__ = ["AnnotateView"]


class AnnotateView(QtWidgets.QWidget):
    """Hand annotation of the current media's frames."""

    def __init__(self, session, loader, shortcuts, parent=None):
        super().__init__(parent)
        self.session, self.loader = session, loader
        self.scheme = get_scheme("ibug68")
        self.state: LandmarkState | None = None       # the shown frame's user landmarks
        self.predicted = None                         # shown read-only when no user set
        self.predicted_kind = "predicted"             # or "detected": a proposal
        self.selected = np.zeros(self.scheme.n_points, bool)
        self.image = None
        self.last_error: QtWidgets.QMessageBox | None = None
        self._drag = None
        self._step, self._last_step = 1.0, 0.0
        self._fit_pending = False
        self._shown = -1
        self._over_image = False
        self.first_shape = FirstShapeTool(self)
        self.proposals = ProposalTool(self)
        self._build()
        self._bind(shortcuts)
        session.mediaChanged.connect(self._on_media)
        session.frameChanged.connect(self._on_frame)
        session.landmarksChanged.connect(self._on_landmarks)
        session.projectChanged.connect(self._on_project)
        session.dataChanged.connect(self._data_changed)
        session.modelChanged.connect(self._model_changed)
        loader.frameReady.connect(self._on_frame_ready)
        loader.failed.connect(self._on_load_failed)
        self.first_shape.placed.connect(self._on_first_shape)
        self.first_shape.waiting.connect(self._on_box_wait)
        self.first_shape.message.connect(self.session.status.emit)
        self.proposals.message.connect(self.session.status.emit)
        self.proposals.failed.connect(self._error)
        self.proposals.done.connect(lambda _r: (self._refresh_marks(), self._load_landmarks()))

    # --- layout -------------------------------------------------------------------------
    def _build(self) -> None:
        lay = QtWidgets.QVBoxLayout(self)
        lay.addLayout(toolbar.build(self))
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
        self.overlay.boxDrawn.connect(self.first_shape.take_box)
        self.overlay.hovered.connect(self._on_hover)
        self.overlay.left.connect(self._on_hover_left)
        lay.addWidget(self.canvas, 1)
        self.legend = SchemeLegend()
        self.legend.set_scheme(self.scheme)
        lay.addWidget(self.legend)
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
        sc.add(self, v, "Esc", "Clear the selection (or stop waiting for a face box)",
               self.clear_selection)
        sc.add(self, v, "D", "Propose landmarks on this frame (dlib)", self.propose_here)
        # slots through lambdas: triggered(bool) would pass `checked` as the frame count
        sc.add(self, v, "Shift+D", f"Propose landmarks on N new frames (the toolbar's count, "
               f"{SPREAD_FRAMES} at first) spread over the talker's training recordings (dlib)",
               lambda: self.propose_spread())
        sc.add(self, v, "A", "Accept the grey proposal or fit of this frame as it is",
               lambda: self.accept_shown())
        sc.add(self, v, "Shift+A", "Accept all of dlib's proposals in the project as they are "
               "(one undoable command)", lambda: self.accept_all())
        sc.add(self, v, "]", "Next proposal or template waiting for review",
               lambda: self.step_proposal(+1))
        sc.add(self, v, "[", "Previous proposal or template waiting for review",
               lambda: self.step_proposal(-1))
        sc.add(self, v, "I", "Place a first shape in the face the detector finds (then fit the "
               "model, if any)", self.place_first_shape)
        sc.add(self, v, "Shift+I", "Place a first shape in a box you drag around the face",
               self.place_first_shape_in_box)
        sc.add(self, v, "R", "Rotate the selection 2 degrees clockwise", lambda: self.transform(rotate=2))
        sc.add(self, v, "Shift+R", "Rotate the selection 2 degrees anticlockwise",
               lambda: self.transform(rotate=-2))
        sc.add(self, v, "=", "Enlarge the selection 2%", lambda: self.transform(scale=1.02))
        sc.add(self, v, "-", "Shrink the selection 2%", lambda: self.transform(scale=1 / 1.02))
        for key, d in (("Shift+Left", (-1, 0)), ("Shift+Right", (1, 0)), ("Shift+Up", (0, -1)),
                       ("Shift+Down", (0, 1))):
            sc.add(self, v, key, "Nudge the selection 1 px", lambda d=d: self.transform(shift=d), True)
        sc.add(self, v, "Z", "Zoom to fit the frame", self.fit_view)
        sc.note(v, "Click", "On a point's marker: select it (Ctrl adds); elsewhere: place the "
                "next point (the hint line says which before you click)")
        sc.note(v, "Drag point", "Move it (or the whole selection); it becomes fixed")
        sc.note(v, "Shift+drag", "Select the points in a rectangle")
        sc.note(v, "Wheel / drag", "Zoom / pan")
        sc.add_page("Landmark scheme", self._scheme_page)

    def _scheme_page(self) -> QtWidgets.QWidget:
        from workbench.views.annotate.diagram import SchemeDiagram

        return SchemeDiagram(self.scheme)

    # --- session -> view ----------------------------------------------------------------
    def _on_project(self) -> None:
        p = self.session.project
        self.loader.set_project(None if p is None else p.directory)
        self._fill_media()

    def _fill_media(self) -> None:
        """The media list: each media's frames, held out, and a track the current model did
        not make (stale: an older model's; partly tracked), with what is true as its tooltip.
        Rebuilt only when an entry changed (a poll during tracking leaves an open list be)."""
        p = self.session.project
        media = [] if p is None else p.media()
        states = self.track_states(media)
        items = []
        for m in media:
            extra = " held out" if (m.attributes or {}).get("split") == "test" else ""
            st = states.get(m.name)
            mark = {"stale": "stale track", "partial": "partly tracked"}.get(
                getattr(st, "state", ""), "")
            extra += f", {mark}" if mark else ""
            tip = f"{m.name}: {st.describe()}" if st is not None else ""
            items.append((f"{m.name} ({m.n_frames} frames{extra})", m.id, tip, bool(mark)))
        role = QtCore.Qt.ItemDataRole
        box = self.media_box
        shown = [(box.itemText(i), box.itemData(i), box.itemData(i, role.ToolTipRole) or "",
                  box.itemData(i, role.ForegroundRole) is not None) for i in range(box.count())]
        if shown != items:
            with QtCore.QSignalBlocker(box):
                box.clear()
                for text, mid, tip, marked in items:
                    box.addItem(text, mid)
                    i = box.count() - 1
                    if tip:
                        box.setItemData(i, tip, role.ToolTipRole)
                    if marked:
                        box.setItemData(i, QtGui.QBrush(QtGui.QColor(200, 110, 0)),
                                        role.ForegroundRole)
        m = self.session.media
        if m is not None and self.media_box.findData(m.id) >= 0:
            self.media_box.setCurrentIndex(self.media_box.findData(m.id))

    def track_states(self, media=None) -> dict:
        """``core.store.provenance.track_states`` of the media (default all) against the
        current model (the latest stored when the session has none); {} without a model."""
        p = self.session.project
        if p is None:
            return {}
        row = self.session.model_row
        models = [row] if row is not None else p.models()
        if not models:
            return {}
        from core.store.provenance import track_states

        try:
            return track_states(p, models[-1].id, media)
        except Exception:                    # a closed or damaged store: no marks
            return {}

    def _model_changed(self, _model) -> None:
        if self.session.project is not None:
            self._fill_media()

    def _data_changed(self, kinds) -> None:
        """Media imported, renamed or removed, or landmarks added (``workbench propose``,
        ``workbench import``) by another process: the media list, marks and frame follow."""
        p, m = self.session.project, self.session.media
        if p is None:
            return
        if set(kinds) & {"media", "tracks", "model"}:
            self._fill_media()                      # names, frames, stale marks
            if m is not None and self.media_box.findData(m.id) < 0:   # removed meanwhile
                media = p.media()
                self.session.set_media(media[0] if media else None)
                return
        if "landmarks" in kinds and m is not None and self._drag is None:
            self._refresh_marks()
            self._load_landmarks()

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
        user = p.annotated_frames(m.id)
        grey = p.annotated_frames(m.id, kind="detected")
        self.seekbar.set_marks(user, p.annotated_frames(m.id, kind="predicted"),
                               proposals=np.setdiff1d(grey, user))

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
            if self.session.media is not None:
                self._refresh_marks()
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
        if m is not None and m.id == media_id and not self.isVisible():
            self._stale = True        # the hidden view (Annotate or Track) catches up when shown
            return
        if m is not None and m.id == media_id:
            self._refresh_marks()
            if frame == self.session.frame:
                self._load_landmarks()

    def _load_landmarks(self) -> None:
        m, p = self.session.media, self.session.project
        row = p.get_landmarks(m.id, self.session.frame, kind="user")
        self.state = state_of(row)
        if row is not None and row.scheme != self.scheme.name:
            self.scheme = get_scheme(row.scheme)
            self.legend.set_scheme(self.scheme)
        pred, self.predicted_kind = None, "predicted"
        if row is None:  # a proposal first (the user asked for it), else the tracker's fit
            pred = p.get_landmarks(m.id, self.session.frame, kind="detected")
            if pred is not None:
                self.predicted_kind = ("template" if pred.source.startswith(
                    review.TEMPLATE_SOURCE) else "detected")
            else:
                pred = p.get_landmarks(m.id, self.session.frame, kind="predicted")
        self.predicted = state_of(pred)
        n = self.scheme.n_points
        if len(self.selected) != n:
            self.selected = np.zeros(n, bool)
        self._redraw()

    def _redraw(self) -> None:
        shown = self.state or self.predicted
        edges, colours = self.scheme.edges(), point_colours(self.scheme)
        if shown is None:
            self.overlay.set_data(np.full((0, 2), np.nan), edges=edges, colours=colours)
        else:
            self.overlay.set_data(shown.points, shown.flags, self.selected & (self.state is not None),
                                  edges=edges, editable=True, muted=self.state is None,
                                  colours=colours if len(colours) == len(shown.points) else None)
        self._update_hint()

    def _on_hover(self, _index: int) -> None:
        self._over_image = True
        self._update_hint()

    def _on_hover_left(self) -> None:
        self._over_image = False
        self._update_hint()

    def _update_hint(self) -> None:
        """What a click does where the mouse is (said before the click), then the frame's
        state (:mod:`.hints`)."""
        if self.session.media is None:
            self.hint.setText("Open a project (File > Open) or the sample project.")
            return
        if self.overlay.box_mode():
            self.hint.setText(hints.BOX_HINT)
            return
        shown = self.state or self.predicted
        action = hints.click_action(self.scheme, None if shown is None else shown.points,
                                    self.overlay.hovered_marker(), self.state is None
                                    and self.predicted is not None, self._over_image)
        state = hints.frame_state(self.scheme, self.state, self.predicted, int(self.selected.sum()),
                                  self.predicted_kind)
        self.hint.setText(f"{action[0].upper()}{action[1:]}.  {state}")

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

    def _on_load_failed(self, _media_id: int, index: int, message: str) -> None:
        """A frame could not be read: said once, by the view on screen (the Annotate and
        Track views share the loader), in the status bar by the others."""
        text = f"Cannot read frame {index + 1}: {message}"
        if self.isVisible():
            self._error(text)
        else:
            self.session.status.emit(text)

    def propose_here(self):
        """Propose landmarks on the shown frame in the background (D)."""
        return proposals.propose_here(self)

    def propose_spread(self, n: int | None = None):
        """Propose on ``n`` (default: the toolbar's count) new frames spread over the shown
        talker's training recordings (Shift+D)."""
        return proposals.propose_spread(self, n)

    def spread_count(self) -> int:
        """How many frames Shift+D proposes on (the toolbar's spin box)."""
        return int(self.spread_spin.value())

    def step_proposal(self, direction: int) -> bool:
        """Go to the next (``direction`` > 0) or previous grey proposal or template waiting
        for review, over the project's recordings (] and [); False (said) at the end."""
        s = self.session
        if s.project is None or s.media is None:
            return False
        media = s.project.media()
        items = review.pending(s.project)
        nxt = review.step(items, [x.id for x in media], s.media.id, s.frame, direction)
        if nxt is None:
            s.status.emit(f"No {'later' if direction > 0 else 'earlier'} proposal: "
                          f"{len(items)} waiting for review in the project")
            return False
        if nxt.media_id != s.media.id:
            s.set_media(next(x for x in media if x.id == nxt.media_id))
        s.set_frame(nxt.frame)
        s.status.emit(f"Proposal on {s.media.name} frame {nxt.frame + 1}; "
                      f"{len(items)} waiting for review")
        return True

    def accept_all(self) -> int:
        """Accept every waiting dlib proposal of the project as it is: one undoable command
        (Shift+A); templates stay for the user to correct. The number accepted."""
        s = self.session
        items = review.pending(s.project, templates=False)
        if not items:
            s.status.emit("No proposals waiting: Shift+D proposes on new frames")
            return 0
        s.undo_stack.push(review.AcceptAllCommand(s, items))
        n_media = len({it.media_id for it in items})
        s.status.emit(f"Accepted {len(items)} proposals on {n_media} recording"
                      f"{'s' * (n_media != 1)} as training frames (Ctrl+Z undoes)")
        return len(items)

    def accept_shown(self) -> None:
        """Make this frame's grey proposal or fit the user's, as it is (A)."""
        proposals.accept_shown(self)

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
        self.first_shape.cancel()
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
    def place_first_shape(self) -> None:
        """The scheme's template in the largest face the detector finds on this frame (none:
        wait for a dragged box); one undoable command, then a fit if there is a model."""
        if self.session.media is not None:
            self.first_shape.detect(self.image, self.scheme)

    def place_first_shape_in_box(self) -> None:
        """Wait for a box dragged around the face, then place the template in it."""
        if self.session.media is not None:
            self.first_shape.ask_box(self.scheme)

    def _on_box_wait(self, waiting: bool) -> None:
        self.overlay.set_box_mode(waiting)
        self._update_hint()

    def _on_first_shape(self, points: np.ndarray, how: str) -> None:
        """The template, grey (kind ``detected``, source ``template``) until the user
        touches it: an uncorrected template never trains the model."""
        n, m = self.scheme.n_points, self.session.media
        if m is None:
            return
        had = 0 if self.state is None else int(np.isfinite(self.state.points).all(axis=1).sum())
        self.selected[:] = False
        self.session.undo_stack.push(review.GreyShapeCommand(
            self.session, m.id, self.session.frame,
            LandmarkState(points, np.zeros(n, np.uint8), "detected", self.scheme.name),
            f"{review.TEMPLATE_SOURCE}:{'box' if 'box you dragged' in how else 'haar'}",
            "Place first shape", clear_user=self.state is not None))
        said = f"Placed the {self.scheme.name} template {how}, in grey until you correct it"
        if had:
            said += f", replacing {had} points (Ctrl+Z restores them)"
        model = self.session.model
        if model is not None and model.n_points == n and self.image is not None:
            self.fit_model()
            said += "; fitted the current model from there (Ctrl+Z: back to the template)"
        else:
            said += "; drag the points onto the face (a model fits them: Model view, then F)"
        self.session.status.emit(said)

    def copy_previous(self) -> None:
        """Copy the landmarks of the previous annotated frame (fixed flags dropped)."""
        tools.copy_previous(self)

    def propagate(self) -> None:
        """Track the points to the next frame with pyramidal Lucas-Kanade; go there."""
        tools.propagate(self)

    def fit_model(self) -> None:
        """Fit the current model from the current points; user-fixed points stay put."""
        tools.fit_model(self)

    # --- import / export ----------------------------------------------------------------
    def _error(self, message: str) -> None:
        box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Icon.Critical, "Workbench", message,
                                    QtWidgets.QMessageBox.StandardButton.Ok, self)
        box.setWindowModality(QtCore.Qt.WindowModality.WindowModal)
        box.open()
        self.last_error = box
        self.session.status.emit(message)

    def import_dialog(self) -> None:
        files.import_dialog(self)

    def import_file(self, path: str) -> bool:
        """Import one landmark file onto the current frame; a bad file changes nothing."""
        return files.import_file(self, path)

    def import_folder(self, folder: str) -> int:
        """Import ``*.pts``/``*.ljson`` whose names end in a frame number (1-based)."""
        return files.import_folder(self, folder)

    def export_dialog(self) -> None:
        files.export_dialog(self)

    def export(self, path: str, all_frames: bool = False) -> int:
        """Write this frame's landmarks to ``path``, or every annotated frame into a folder."""
        return files.export(self, path, all_frames)
