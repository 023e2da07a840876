"""Proposals as a workflow in the Annotate view: the grey shapes waiting for the user (dlib's
proposals and placed templates, landmark kind ``detected``, no user set on their frame),
stepped through in order over the project's recordings, and accepted all at once as one
undoable command; and the command that stores a grey shape (a template, its fit).

A template placed by I is stored as ``detected`` (source ``template:...``) until the user
touches it, so an uncorrected template never trains the model; "Accept all" takes dlib's
proposals only, never templates.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PySide6 import QtGui

from workbench.commands import LandmarkState

__all__ = ["Pending", "pending", "step", "GreyShapeCommand", "AcceptAllCommand",
           "TEMPLATE_SOURCE"]

#: the source of a template's ``detected`` row starts with this
TEMPLATE_SOURCE = "template"


@dataclass(frozen=True)
class Pending:
    """A grey shape waiting for the user: ``media_id``, ``frame``, its ``source``."""

    media_id: int
    frame: int
    source: str

    @property
    def is_template(self) -> bool:
        return self.source.startswith(TEMPLATE_SOURCE)


def pending(project, templates: bool = True) -> list[Pending]:
    """The project's ``detected`` sets on frames without a user set, by media id then frame
    (``templates=False``: dlib's proposals only)."""
    if project is None:
        return []
    users = {m.id: set(project.annotated_frames(m.id).tolist()) for m in project.media()}
    out = []
    for row in project.iter_landmarks(kind="detected"):
        if row.frame in users.get(row.media_id, ()):
            continue
        p = Pending(int(row.media_id), int(row.frame), row.source)
        if templates or not p.is_template:
            out.append(p)
    return out


def step(items: list[Pending], media_order: list[int], media_id: int, frame: int,
         direction: int) -> Pending | None:
    """The pending shape after (``direction`` > 0) or before (< 0) ``(media_id, frame)`` in
    the order of ``media_order`` (media ids) then frame; None at the end."""
    rank = {m: k for k, m in enumerate(media_order)}
    here = (rank.get(media_id, -1), frame)
    keyed = sorted(((rank.get(p.media_id, len(rank)), p.frame), p) for p in items)
    if direction > 0:
        after = [p for k, p in keyed if k > here]
        return after[0] if after else None
    before = [p for k, p in keyed if k < here]
    return before[-1] if before else None


class GreyShapeCommand(QtGui.QUndoCommand):
    """Set (media, frame)'s grey shape (kind ``detected``, with its ``source``) and, with
    ``clear_user``, remove the user's set there; undo restores both."""

    def __init__(self, session, media_id: int, frame: int, after: LandmarkState, source: str,
                 text: str, clear_user: bool = False):
        super().__init__(text)
        p = session.project
        self.session, self.media_id, self.frame = session, int(media_id), int(frame)
        self.after, self.source, self.clear_user = after.copy(), source, clear_user
        self.before_detected = p.get_landmarks(media_id, frame, kind="detected")
        self.before_user = p.get_landmarks(media_id, frame, kind="user") if clear_user else None

    def _set(self, row_or_state, source: str, provenance: str) -> None:
        self.session.project.set_landmarks(self.media_id, self.frame, row_or_state.points,
                                           flags=row_or_state.flags, provenance=provenance,
                                           scheme=row_or_state.scheme, source=source)

    def redo(self) -> None:
        if self.clear_user:
            self.session.project.delete_landmarks(self.media_id, self.frame, kind="user")
        self._set(self.after, self.source, "detected")
        self.session.landmarksChanged.emit(self.media_id, self.frame)

    def undo(self) -> None:
        p = self.session.project
        if self.before_detected is None:
            p.delete_landmarks(self.media_id, self.frame, kind="detected")
        else:
            self._set(self.before_detected, self.before_detected.source, "detected")
        if self.before_user is not None:
            self._set(self.before_user, self.before_user.source, self.before_user.provenance)
        self.session.landmarksChanged.emit(self.media_id, self.frame)


class AcceptAllCommand(QtGui.QUndoCommand):
    """Make every listed proposal the user's, as it is (provenance ``accepted``, written in
    bulk); undo removes those user sets again (the proposals stay, grey)."""

    def __init__(self, session, items: list[Pending]):
        n = len(items)
        super().__init__(f"Accept {n} proposal{'s' * (n != 1)}")
        self.session, self.items = session, list(items)

    def redo(self) -> None:
        p = self.session.project
        by_scheme: dict[str, list] = {}
        for it in self.items:
            d = p.get_landmarks(it.media_id, it.frame, kind="detected")
            if d is not None:
                by_scheme.setdefault(d.scheme, []).append(
                    (it.media_id, it.frame, d.points, np.asarray(d.flags, np.uint8)))
        for scheme, rows in by_scheme.items():
            p.set_many_landmarks(rows, provenance="accepted", scheme=scheme, source="dlib")
        self._announce()

    def undo(self) -> None:
        p = self.session.project
        for it in self.items:
            p.delete_landmarks(it.media_id, it.frame, kind="user")
        self._announce()

    def _announce(self) -> None:
        m = self.session.media
        shown = [it for it in self.items if m is not None and it.media_id == m.id]
        for it in shown or self.items[:1]:
            self.session.landmarksChanged.emit(it.media_id, it.frame)
