"""Automatic landmark proposals in the Annotate view: dlib's 68-point predictor
(:mod:`core.shape.proposals`) on the current frame (D) or on N frames spread over the talker's
recordings (Shift+D), in the background; the proposal is drawn in grey until the user accepts
it as it is (A: provenance ``accepted``) or corrects it by dragging (``corrected``).

Without dlib the actions are disabled and their tooltip says why and how to install it. The
predictor's training data (iBUG 300-W) excludes commercial use; the tooltip says so too.
"""
from __future__ import annotations

import numpy as np
from PySide6 import QtCore

from core.shape import PROPOSAL_LICENCE, proposals_available
from workbench.commands import LandmarkState
from workbench.jobs import Job

__all__ = ["ProposalTool", "SPREAD_FRAMES", "propose_here", "propose_spread", "accept_shown",
           "spread_frames"]

#: how many frames Shift+D proposes on
SPREAD_FRAMES = 20


class ProposalTool(QtCore.QObject):
    """Runs proposals in a :class:`workbench.jobs.Job` on its own project connection.

    Signals
    -------
    done(object) : the :class:`core.store.ProposalReport` (the view reloads the frame).
    message(str) : progress and results for the status bar.
    failed(str) : one line (dlib missing, no media, a frame unreadable).
    """

    done = QtCore.Signal(object)
    message = QtCore.Signal(str)
    failed = QtCore.Signal(str)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.available, self.reason = proposals_available()
        self.tooltip = (f"Propose iBUG-68 points with dlib ({PROPOSAL_LICENCE})"
                        if self.available else self.reason)
        self.job: Job | None = None
        self._proposer = None

    def busy(self) -> bool:
        return self.job is not None and self.job.isRunning()

    def propose(self, project, frames) -> Job | None:
        """Propose on ``frames`` ((media, frame) pairs) of ``project``; None if it cannot start
        (the reason is emitted as ``failed``)."""
        if not self.available:
            self.failed.emit(self.reason)
            return None
        if project is None or not frames:
            self.failed.emit("No project open: open one first" if project is None else
                             "No frames to propose on: import a recording first")
            return None
        if self.busy():
            self.message.emit("Proposals are still running")
            return None

        def run(progress, cancel):
            from core.shape import LandmarkProposer
            from core.store import propose_frames

            if self._proposer is None:
                progress(0.0, "loading dlib's predictor")
                self._proposer = LandmarkProposer()
            own = project.reopen()  # SQLite connections stay in their thread
            try:
                return propose_frames(own, frames, proposer=self._proposer, progress=progress,
                                      cancel=cancel)
            finally:
                own.close()

        self.job = Job(run, self)
        self.job.progress.connect(lambda f, m: self.message.emit(f"{m} ({f:.0%})"))
        self.job.succeeded.connect(self._finished)
        self.job.failed.connect(self.failed)
        self.job.start()
        return self.job

    def _finished(self, report) -> None:
        n, miss = len(report.proposed), len(report.no_face)
        text = f"Proposed on {n} frame{'s' * (n != 1)} ({report.ms_per_frame:.0f} ms each)"
        if miss:
            text += f"; no face on {miss}"
        self.message.emit(text + "; A accepts a proposal, dragging a point corrects it")
        self.done.emit(report)


def propose_here(view):
    """Propose landmarks on the shown frame in the background (:mod:`.proposals`)."""
    m = view.session.media
    frames = [] if m is None else [(m, view.session.frame)]
    return view.proposals.propose(view.session.project, frames)


def spread_frames(project, media, n: int) -> tuple[list, int]:
    """``n`` frames spread over ``media`` that have neither a proposal nor a user set yet
    (a second Shift+D goes on to new frames), and how many spread frames were skipped for
    having one."""
    from core.store import spanning_frames

    done = {m.id: set(project.annotated_frames(m.id).tolist())
            | set(project.annotated_frames(m.id, kind="detected").tolist()) for m in media}
    total = sum(int(m.n_frames) for m in media)
    k, picks, skipped = n, [], 0
    while True:
        cand = spanning_frames(media, k)
        picks = [(m, f) for m, f in cand if f not in done[m.id]]
        skipped = len(cand) - len(picks)
        if len(picks) >= n or k >= total:
            break
        k = min(2 * k, total)
    if len(picks) > n:                      # keep them spread: every len/n-th
        idx = np.round(np.linspace(0, len(picks) - 1, n)).astype(int)
        picks = [picks[i] for i in idx]
    return picks, skipped


def propose_spread(view, n: int | None = None):
    """Propose on ``n`` (default: the view's count) new frames spread over the training
    recordings of the shown media's talker (held-out recordings never get proposals)."""
    from core.shape import media_source
    from core.store.proposals import training_media

    n = int(view.spread_count() if n is None else n)
    m, p = view.session.media, view.session.project
    if m is None or p is None:
        return view.proposals.propose(p, [])
    talker = media_source(m)
    mine = [x for x in p.media() if media_source(x) == talker]
    media = training_media(mine)
    if not media:
        view.proposals.failed.emit(f"All {len(mine)} recordings of talker {talker} are held "
                                   "out for evaluation: they never get proposals")
        return None
    frames, _skipped = spread_frames(p, media, n)
    if not frames:
        view.proposals.failed.emit(
            f"Every frame of the {len(media)} training recordings of talker {talker} already "
            "has a proposal or an annotation: nothing left to propose on")
        return None
    held = len(mine) - len(media)
    view.proposals.message.emit(
        f"Proposing on {len(frames)} new frames of {len(media)} recordings of {talker}"
        + (f" ({held} held-out recordings left out)" if held else ""))
    return view.proposals.propose(p, frames)


def accept_shown(view, nothing: str = "Nothing to accept on this frame: propose (D) first"
                 ) -> None:
    """Make the grey shape of this frame (a proposal, or the tracker's fit) the user's, as
    it is: provenance ``accepted`` for a proposal, ``corrected`` for a fit; ``nothing``: what
    to say when there is no complete grey shape."""
    if view.state is not None:
        view.session.status.emit("This frame is already a training frame")
        return
    if view.predicted is None or not np.isfinite(view.predicted.points).all():
        view.session.status.emit(nothing)
        return
    new = view._editable_state()
    if view.predicted_kind in ("detected", "template"):
        new = LandmarkState(new.points, new.flags, "accepted", new.scheme)
    view.commit(new, {"detected": "Accept proposal", "template": "Accept template"}.get(
        view.predicted_kind, "Accept fit"))
    view.session.status.emit(f"Frame {view.session.frame + 1} accepted as a training frame")
