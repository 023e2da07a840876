"""Proposals in the Annotate view on a real GRID frame (GRID corpus, s1, CC BY 4.0): D proposes
in the background, the proposal is drawn in grey with its hint, A accepts it as the user's
(undoable), Shift+D proposes on frames spread over the talker's recordings."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PySide6 import QtCore

from core.shape import proposals_available
from core.store import Project, find_recordings, import_recordings

GRID = Path(__file__).resolve().parents[1] / "sample_data" / "grid-s1"
pytestmark = pytest.mark.skipif(not proposals_available()[0], reason=proposals_available()[1])


def test_propose_accept_undo_and_spread(qtbot, tmp_path, open_window):
    recs = [r for r in find_recordings([GRID]) if r.name in ("bbaf3s", "bbal7s")]
    with Project.create(tmp_path / "p") as p:
        import_recordings(p, recs, talker="s1", workers=1)
    win = open_window(tmp_path / "p")
    view, s = win.views["Annotate"], win.session
    s.set_frame(30)
    assert view.propose_button.isEnabled() and "commercial" in view.propose_button.toolTip()
    qtbot.waitUntil(lambda: view.image is not None, timeout=5000)
    view.setFocus()
    qtbot.keyClick(view, QtCore.Qt.Key.Key_D)
    qtbot.waitUntil(lambda: view.predicted is not None, timeout=30000)
    assert view.predicted_kind == "detected" and view.state is None
    assert view.hint.text().endswith("A accepts it as it is, dragging a point corrects it.")
    pts = view.predicted.points.copy()
    assert pts.shape == (68, 2) and 60 < np.ptp(pts[:17, 0]) < 160
    qtbot.keyClick(view, QtCore.Qt.Key.Key_A)
    row = s.project.get_landmarks(s.media, 30)
    assert row.provenance == "accepted" and np.array_equal(row.points, pts)
    s.undo_stack.undo()
    assert s.project.get_landmarks(s.media, 30) is None and view.predicted_kind == "detected"
    job = view.propose_spread(4)
    with qtbot.waitSignal(view.proposals.done, timeout=60000):
        pass
    assert not job.isRunning() or job.wait(5000)
    found = list(s.project.iter_landmarks(kind="detected"))
    assert len(found) == 5 and {r.media_id for r in found} == {m.id for m in s.project.media()}
