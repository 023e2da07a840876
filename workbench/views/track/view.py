"""Tracking review: run the tracker, see where it failed, correct, refit, re-track, retrain.

The view is the annotation view (same editing, same undoable commands) plus the track: the
predicted shape over each frame (grey until corrected), a per-frame fit-error strip above the
seek bar with flagged frames marked, keys to step between flagged frames, and buttons to track
the media with the current model, refit the current frame from the user's corrections (dragged
points are fixed and the fit keeps them), re-track forward from here, accept a good fit as it
is, and retrain then re-track.

Promotion to the training set: a corrected or accepted frame becomes a user landmark set with
provenance 'corrected' (one undoable command, stored at once), and training reads every user
set of the talker, so "Retrain && re-track" trains a new model on the annotated frames plus the
promoted ones (in the Model view's training panel, with its progress bar and cancel button),
makes it current and tracks the media again with it.
"""
from __future__ import annotations

import numpy as np
from PySide6 import QtCore, QtWidgets

from core.tracking import tracker
from workbench.commands import LandmarkState
from workbench.items import FIXED
from workbench.jobs import Job, JobBar
from workbench.views.annotate import AnnotateView, proposals

__all__ = ["TrackView"]

CHECKS_AND_FAILED = tracker.CHECKS | tracker.FAILED  # what needs review (REINIT alone does not)
SUGGESTIONS = 15                                  # frames listed as worth review
#: the strip's choices: (label, track array, index of its threshold in ``thresholds``, tooltip)
METRICS = (("fit error", "error", 0, "fit error (RMS grey levels)"),
           ("shape outlier", "mahalanobis", 1, "shape outlier score (Mahalanobis^2)"),
           ("jump", "jump", 2, "jump (mean px from the previous frame)"))


class TrackView(AnnotateView):
    """Review and correct the track of the current media."""

    VIEW = "Track"

    def __init__(self, session, loader, shortcuts, parent=None):
        self.arrays = None           # the latest track's arrays for the current media
        self.flagged = np.zeros(0, int)
        self.suggestions = QtWidgets.QListWidget()   # laid out by _build_suggestions
        self._hooked = None          # the training panel whose signals retrain() listens to
        self._retrain_media = None   # media id to re-track when the retraining finishes
        super().__init__(session, loader, shortcuts, parent)
        lay = self.layout()
        row = QtWidgets.QHBoxLayout()
        for text, slot, tip in (
                ("Track media", self.track_media, "Track every frame of this media (T)"),
                ("Track all...", self.track_all, "Track every recording, the stale ones or "
                 "the selected ones in the background, with progress per clip"),
                ("Re-track from here", self.retrack_forward, "Track from this frame to the end"),
                ("Refit frame", self.refit, "Fit this frame again keeping your corrections (F)"),
                ("Accept fit", self.accept_fit,
                 "Promote this frame's fit, as it is, to a training frame (A)"),
                ("Retrain && re-track", self.retrain,
                 "Train a new model with the corrected and accepted frames, then track again"),
                ("Previous flagged", lambda: self.jump_flagged(-1), "Shift+N"),
                ("Next flagged", lambda: self.jump_flagged(+1), "N")):
            b = QtWidgets.QPushButton(text)
            b.setToolTip(tip)
            b.clicked.connect(slot)
            row.addWidget(b)
        self.metric_combo = QtWidgets.QComboBox()
        self.metric_combo.addItems([m[0] for m in METRICS])
        self.metric_combo.setToolTip("What the strip above the seek bar shows")
        self.metric_combo.currentIndexChanged.connect(lambda _i: self._show_metric())
        row.addWidget(self.metric_combo)
        self.jobs = JobBar()
        row.addWidget(self.jobs, 1)
        lay.insertLayout(1, row)
        self.summary = QtWidgets.QLabel("No track yet: press Track media (needs a model).")
        self.summary.setWordWrap(True)
        lay.insertWidget(2, self.summary)
        self._build_suggestions(lay)
        session.modelChanged.connect(lambda _m: self._load_track())

    def _build_suggestions(self, lay) -> None:
        """The frames most worth review (``core.tracking.suggest_frames``) beside the image."""
        self.suggestions.setToolTip("The frames most worth review (numbered from 1, as the "
                                    "frame counter), most suspicious first (score: largest "
                                    "value / threshold); click to go there")
        # long reasons wrap within the side panel (never cut off), each whole in its tooltip
        self.suggestions.setWordWrap(True)
        self.suggestions.setTextElideMode(QtCore.Qt.TextElideMode.ElideNone)
        self.suggestions.setResizeMode(QtWidgets.QListView.ResizeMode.Adjust)
        self.suggestions.setHorizontalScrollBarPolicy(
            QtCore.Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        self.suggestions.itemClicked.connect(self._go_to_suggestion)
        self.suggestions.itemActivated.connect(self._go_to_suggestion)
        side = QtWidgets.QWidget()
        v = QtWidgets.QVBoxLayout(side)
        v.setContentsMargins(0, 0, 0, 0)
        v.addWidget(QtWidgets.QLabel("Worth review"))
        v.addWidget(self.suggestions, 1)
        split = QtWidgets.QSplitter(QtCore.Qt.Orientation.Horizontal)
        i = lay.indexOf(self.canvas)
        lay.removeWidget(self.canvas)
        split.addWidget(self.canvas)
        split.addWidget(side)
        split.setStretchFactor(0, 1)
        split.setSizes([860, 290])
        lay.insertWidget(i, split, 1)

    def _go_to_suggestion(self, item) -> None:
        frame = item.data(QtCore.Qt.ItemDataRole.UserRole)
        if frame is not None:
            self.session.set_frame(int(frame))

    def _fill_suggestions(self) -> None:
        self.suggestions.clear()
        if self.arrays is None:
            it = QtWidgets.QListWidgetItem("(track the media: the frames most worth review "
                                           "are listed here)")
            it.setFlags(QtCore.Qt.ItemFlag.NoItemFlags)
            self.suggestions.addItem(it)
            return
        for frame, why, score in tracker.suggest_frames(self.arrays, k=SUGGESTIONS, min_gap=3):
            # frame numbers as the frame counter shows them: from 1
            it = QtWidgets.QListWidgetItem(f"{frame + 1}: {why} ({score:.2f})")
            it.setToolTip(f"Frame {frame + 1}: {why}; score {score:.2f} (largest value / "
                          "threshold); click to go there")
            it.setData(QtCore.Qt.ItemDataRole.UserRole, frame)
            self.suggestions.addItem(it)

    def _bind(self, sc) -> None:
        super()._bind(sc)
        sc.add(self, self.VIEW, "N", "Next flagged frame", lambda: self.jump_flagged(+1))
        sc.add(self, self.VIEW, "Shift+N", "Previous flagged frame", lambda: self.jump_flagged(-1))
        sc.add(self, self.VIEW, "T", "Track the current media", self.track_media)

    # --- track data ---------------------------------------------------------------------
    def _on_media(self, media) -> None:
        super()._on_media(media)
        self._load_track()

    def _load_track(self) -> None:
        m, p = self.session.media, self.session.project
        self.arrays, self.flagged = None, np.zeros(0, int)
        self._fill_suggestions()
        if m is None or p is None:
            self.seekbar.set_metric(None)
            return
        from core.tracking import load_track

        self.arrays = load_track(p, m)  # every stored chunk of the latest model, merged
        if self.arrays is None:
            self.seekbar.set_metric(None)
            self.summary.setText(
                "No track of this media yet: press Track media (T)." if self.session.model
                is not None else "No track yet, and no model: train one in the Model view, "
                "then press Track media (T).")
            return
        frames = self.arrays["frames"].astype(int)
        self._show_metric()
        self._fill_suggestions()
        flags = self.arrays["flags"].astype(int)
        self.flagged = np.sort(frames[(flags & CHECKS_AND_FAILED) != 0])
        self.summary.setText(
            self.track_state_text() +
            f"Track of {len(frames)} frames: mean fit error {np.nanmean(self.arrays['error']):.1f} "
            f"grey levels, {len(self.flagged)} frames flagged for review (N / Shift+N); "
            f"{self.n_promoted()} corrected or accepted frames for training.")
        self._refresh_marks()

    def track_state(self):
        """The current media's :class:`core.store.provenance.TrackState` against the current
        model (None without media or model)."""
        m, p = self.session.media, self.session.project
        if m is None or p is None:
            return None
        row = self.session.model_row
        models = p.models() if row is None else [row]
        if not models:
            return None
        from core.store.provenance import track_states

        return track_states(p, models[-1].id, [m.id])[m.name]

    def track_state_text(self) -> str:
        """"Stale: ..." when an older model (or only part of it) tracked this media."""
        st = self.track_state()
        if st is None or st.state == "current":
            return ""
        label = {"stale": "Stale", "partial": "Partly tracked"}.get(st.state, "Not tracked")
        return (f"{label}: {st.describe()} (Track media, or Track all... for every stale "
                "recording). ")

    def track_all(self, selected=None):
        """Open Track all... (``selected``: names to check; default the current media)."""
        from workbench.views.track.track_all import TrackAllDialog

        if self.session.project is None:
            return None
        m = self.session.media
        names = selected if selected is not None else ([m.name] if m is not None else [])
        dlg = TrackAllDialog(self.session, names, parent=self)
        dlg.tracked.connect(lambda _s: self._after_tracking())
        dlg.setAttribute(QtCore.Qt.WidgetAttribute.WA_DeleteOnClose)
        self._track_all = dlg
        dlg.open()
        return dlg

    def _show_metric(self) -> None:
        """Draw the chosen per-frame metric, with its threshold, above the seek bar."""
        m = self.session.media
        if self.arrays is None or m is None:
            self.seekbar.set_metric(None)
            return
        _, key, k, label = METRICS[max(self.metric_combo.currentIndex(), 0)]
        values = np.full(m.n_frames, np.nan)
        frames = self.arrays["frames"].astype(int)
        ok = (frames >= 0) & (frames < m.n_frames)
        values[frames[ok]] = np.asarray(self.arrays[key], float)[ok]
        thr = np.asarray(self.arrays.get("thresholds", np.full(3, np.nan)), float)
        self.seekbar.set_metric(values, float(thr[k]) if len(thr) > k else None, label)

    def _refresh_marks(self) -> None:
        super()._refresh_marks()
        if self.arrays is not None and self.session.media is not None:
            # with a track, the blue ticks are the frames flagged for review (none: none)
            self.seekbar.set_marks(self.session.project.annotated_frames(self.session.media.id),
                                   self.flagged)

    def _update_hint(self) -> None:
        super()._update_hint()
        if self.arrays is None or self.session.media is None:
            return
        frames = self.arrays["frames"].astype(int)
        hit = np.flatnonzero(frames == self.session.frame)
        if len(hit):
            k = int(hit[0])
            reasons = _reasons(int(self.arrays["flags"][k]))
            accept = "; A accepts the fit as a training frame" if self.state is None else ""
            self.hint.setText(self.hint.text() + f"  |  fit error {float(self.arrays['error'][k]):.1f}"
                              + (f", flagged: {', '.join(reasons)}" if reasons else "") + accept)

    def jump_flagged(self, direction: int) -> None:
        f = self.session.frame
        later = self.flagged[self.flagged > f] if direction > 0 else self.flagged[self.flagged < f]
        if len(later):
            self.session.set_frame(int(later[0] if direction > 0 else later[-1]))

    # --- actions ------------------------------------------------------------------------
    def _tracking_job(self, start: int) -> None:
        m, p = self.session.media, self.session.project
        if m is None or p is None:
            return
        if self.session.model is None:
            self._error("Tracking needs a model: train one in the Model view")
            return
        if self.jobs.busy():
            return
        from core.tracking import track_media

        directory, name = p.directory, m.name
        row = self.session.model_row          # the current model (None: the latest stored)
        model = row.id if row is not None else None
        job = Job(lambda progress, cancel: track_media(directory, name, model=model, start=start,
                                                      progress=progress, cancel=cancel))
        job.succeeded.connect(lambda _s: self._after_tracking())
        job.failed.connect(self._error)
        job.cancelled.connect(lambda: self.session.status.emit("Tracking cancelled; what was "
                                                               "stored is kept"))
        self.jobs.run(job)

    def _after_tracking(self) -> None:
        self._load_track()
        self._load_landmarks()
        self.session.status.emit("Tracking finished")

    def track_media(self) -> None:
        self._tracking_job(0)

    def retrack_forward(self) -> None:
        self._tracking_job(self.session.frame)

    def refit(self) -> None:
        """Refit the current frame from the shown points; corrected (fixed) points stay put."""
        model = self.session.model
        if model is None or self.image is None:
            self.session.status.emit("Refitting needs a model and a frame")
            return
        st = self._editable_state()
        if not np.isfinite(st.points).all():
            self.session.status.emit("Refitting needs every point placed")
            return
        fixed = (st.flags & FIXED).astype(bool)
        res = self.session.fitter().fit(self.image, st.points,
                                        fixed=(fixed, st.points.copy()) if fixed.any() else None)
        new = np.where(fixed[:, None], st.points, res.landmarks)
        provenance = "corrected" if st.provenance != "manual" else "manual"
        self.commit(LandmarkState(new, st.flags, provenance, st.scheme), "Refit frame")

    fit_model = refit

    def n_promoted(self) -> int:
        """Corrected or accepted frames (user sets with provenance 'corrected', or 'accepted':
        an accepted proposal) of this media."""
        m, p = self.session.media, self.session.project
        if m is None or p is None:
            return 0
        return sum(r.provenance in ("corrected", "accepted")      # accepted proposals too
                   for r in p.iter_landmarks(m.id, kind="user"))

    def accept_fit(self) -> None:
        """Promote the shown prediction (or proposal) of this frame, unchanged, to a training
        frame (A)."""
        proposals.accept_shown(self, "No fit to accept on this frame: track the media first")

    accept_shown = accept_fit

    def retrain(self) -> None:
        """Train a new model on every user frame, promoted ones included, then re-track."""
        model_view = getattr(self.window(), "views", {}).get("Model")
        panel = getattr(model_view, "train_panel", None)
        if panel is None:
            self._error("The Model view is not available to train")
            return
        if self.jobs.busy():
            self.session.status.emit("Wait for the tracking to finish, or cancel it")
            return
        if self._hooked is not panel:
            panel.finished_model.connect(self._retrained)
            panel.progressed.connect(self._retrain_progress)
            panel.failed.connect(self._retrain_over)
            panel.cancelled.connect(self._retrain_over)
            self._hooked = panel
        m = self.session.media
        self._retrain_media = None if m is None else m.id
        if not model_view.start_training():
            self._retrain_media = None

    def _retrained(self, _model) -> None:
        media, self._retrain_media = self._retrain_media, None
        m = self.session.media
        if media is not None and m is not None and m.id == media:
            self.track_media()

    def _retrain_progress(self, fraction: float, message: str) -> None:
        if self._retrain_media is not None:
            self.summary.setText(f"Retraining ({100 * fraction:.0f}%): {message}")

    def _retrain_over(self, *_args) -> None:
        self._retrain_media = None
        self._load_track()

    def shutdown(self, timeout_ms: int = 10000) -> None:
        self.jobs.shutdown(timeout_ms)
        dlg = getattr(self, "_track_all", None)
        if dlg is not None:
            try:
                dlg.shutdown(timeout_ms)
            except RuntimeError:            # already deleted
                pass


def _reasons(flags: int) -> list[str]:
    names = [(tracker.HIGH_ERROR, "high fit error"), (tracker.OUTLIER, "implausible shape"),
             (tracker.JUMP, "sudden jump"), (tracker.REINIT, "re-initialised"),
             (tracker.FAILED, "failed"), (tracker.RETRIED, "refitted by the accurate algorithm")]
    return [text for bit, text in names if flags & bit]
