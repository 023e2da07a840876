"""Proposals as a workflow in the Annotate view (issue 25, point 6): Shift+D proposes on the
count chosen in the toolbar, never on held-out recordings, and a second Shift+D goes on to new
frames (it said "No frames to propose on: import a recording first": the shortcut's
triggered(bool) gave the frame count False); proposals are cyan ticks on the seek bar, ] and
[ step through them over the recordings, Shift+A accepts them all as one undoable command
(templates excepted). GRID clips (Cooke et al. 2006, CC BY 4.0); a stand-in for dlib's
predictor, so the test measures the workflow, not dlib."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PySide6 import QtCore, QtGui, QtWidgets

from core.shape import proposals_available
from core.shape.proposals import Proposal
from core.store import Project
from workbench.seekbar import PROPOSAL_COLOUR

GRID = Path(__file__).resolve().parents[1] / "sample_data" / "grid-s1"
CLIPS = ("bbaf3s", "bbal7s", "bbas2p")
SHIFT = QtCore.Qt.KeyboardModifier.ShiftModifier
pytestmark = pytest.mark.skipif(not proposals_available()[0] or not all(
    (GRID / f"{c}.mpg").exists() for c in CLIPS), reason="dlib or the GRID clips are missing")


class StandIn:
    """A face in the middle of every frame (the template's points, shifted a little)."""

    def __init__(self):
        from core.shape import place_template

        self.points = place_template((130, 60, 100, 120), "ibug68", kind="landmarks")
        self.calls = 0

    def best(self, image):
        self.calls += 1
        return Proposal(self.points + 0.1 * self.calls, (130, 60, 230, 180), 1.0, 1.0)


@pytest.fixture
def win(qtbot, open_window, tmp_path):
    d = tmp_path / "p"
    with Project.create(d) as p:
        for c in CLIPS:
            p.add_video(GRID / f"{c}.mpg", name=c,
                        attributes={"source": "s1", "split": "test" if c == "bbal7s" else "train"})
    w = open_window(d, (1200, 800))
    w.activateWindow()
    qtbot.waitUntil(w.isActiveWindow, timeout=3000)
    view = w.views["Annotate"]
    view.proposals._proposer = StandIn()
    qtbot.waitUntil(lambda: view.image is not None, timeout=8000)
    return w


def _shift_d(qtbot, win):
    view = win.views["Annotate"]
    with qtbot.waitSignal(view.proposals.done, timeout=60000):
        qtbot.keyClick(win, QtCore.Qt.Key.Key_D, SHIFT)
    qtbot.waitUntil(lambda: not view.proposals.busy(), timeout=5000)


def _detected(p):
    return {(r.media_id, r.frame) for r in p.iter_landmarks(kind="detected")}


def test_shift_d_twice_count_held_out_marks_navigation_and_accept_all(qtbot, win, tmp_path):
    view, s = win.views["Annotate"], win.session
    p = s.project
    held = p.get_media("bbal7s").id
    view.spread_spin.setValue(6)
    assert "On 6 new frames" in view.spread_action.text()
    _shift_d(qtbot, win)
    first = _detected(p)
    assert len(first) == 6 and held not in {m for m, _ in first}
    errors = []
    view.proposals.failed.connect(errors.append)
    _shift_d(qtbot, win)                                      # the second Shift+D: new frames
    both = _detected(p)
    assert errors == [] and len(both) == 12 and not (both - first) & first
    assert held not in {m for m, _ in both}
    assert "Proposed on 6 frames" in win.statusBar().currentMessage()
    # cyan ticks on the seek bar where the shown recording's proposals are
    mine = sorted(f for m, f in both if m == s.media.id)
    assert list(view.seekbar.proposals) == mine
    img = view.seekbar.grab().toImage()
    x = int(round(float(view.seekbar._x(mine[0]))))
    y = img.height() - 4
    assert any(img.pixelColor(x + dx, y) == PROPOSAL_COLOUR for dx in (-1, 0, 1))
    view.seekbar.grab().save(str(tmp_path / "seekbar.png"))
    assert "proposal to review" in view.seekbar.frame_tip(mine[0])
    # ] steps through all 12, over the recordings in order, then says it is at the end
    order = sorted(both, key=lambda mf: ([m.id for m in p.media()].index(mf[0]), mf[1]))
    s.set_media(p.get_media(CLIPS[0]))
    seen = []
    for _ in order:
        qtbot.keyClick(win, QtCore.Qt.Key.Key_BracketRight)
        seen.append((s.media.id, s.frame))
        assert view.predicted_kind == "detected" and view.state is None
    assert seen == order
    qtbot.keyClick(win, QtCore.Qt.Key.Key_BracketRight)
    assert seen[-1] == (s.media.id, s.frame)
    assert "No later proposal: 12 waiting" in win.statusBar().currentMessage()
    qtbot.keyClick(win, QtCore.Qt.Key.Key_BracketLeft)
    assert (s.media.id, s.frame) == order[-2]
    # a template is grey too, but Accept all leaves it for the user to correct
    s.set_media(p.get_media(CLIPS[0]))
    s.set_frame(1)
    qtbot.waitUntil(lambda: view.image is not None and view._shown == 1, timeout=8000)
    view.first_shape.placed.emit(StandIn().points, "in the box you dragged")
    assert view.predicted_kind == "template" and "Template in grey" in view.hint.text()
    assert p.get_landmarks(s.media, 1) is None
    n_before = s.undo_stack.count()
    qtbot.keyClick(win, QtCore.Qt.Key.Key_A, SHIFT)           # Shift+A: accept all
    assert s.undo_stack.count() == n_before + 1
    assert s.undo_stack.text(s.undo_stack.index() - 1) == "Accept 12 proposals"
    for m, f in both:
        row = p.get_landmarks(m, f)
        assert row is not None and row.provenance == "accepted"
    assert p.get_landmarks(s.media, 1) is None                # the template stays grey
    assert "Accepted 12 proposals on 2 recordings" in win.statusBar().currentMessage()
    assert list(view.seekbar.proposals) == [1]                # only the template's tick left
    qtbot.keyClick(win, QtCore.Qt.Key.Key_Z, QtCore.Qt.KeyboardModifier.ControlModifier)
    assert all(p.get_landmarks(m, f) is None for m, f in both)   # one undo: all back to grey
    assert _detected(p) >= both


def test_the_menu_and_shift_d_on_a_talker_whose_recordings_are_all_held_out(qtbot, win):
    view, s = win.views["Annotate"], win.session
    s.set_media(s.project.get_media("bbal7s"))
    for m in s.project.media():
        s.project.set_media_attributes(m, source="s1" if m.name != "bbal7s" else "s9")
    s.set_media(s.project.get_media("bbal7s"))
    errors = []
    view.proposals.failed.connect(errors.append)
    qtbot.keyClick(win, QtCore.Qt.Key.Key_D, SHIFT)
    assert errors and "held out for evaluation" in errors[0] and not _detected(s.project)
