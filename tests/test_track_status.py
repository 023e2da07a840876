"""The Track view's summary follows corrections (issue 25, point 10: it still said "0
corrected or accepted frames" after a correction): the window refreshes it when the shown
media's landmarks are edited, at once on the Track view, or when it is shown again."""
from __future__ import annotations

import pytest
from PySide6 import QtCore

from core.sample import build_sample
from core.speech import festival_available

pytestmark = pytest.mark.skipif(not festival_available(), reason="Festival is not installed")


@pytest.fixture(scope="module")
def tracked(tmp_path_factory):
    from workbench.cli import main

    d = tmp_path_factory.mktemp("status") / "sample"
    build_sample(d, seed=3, limit=2, n_annotated=10, workers=1)
    assert main(["train", str(d), "-q"]) == 0
    assert main(["track", str(d), "--media", "s001", "-q"]) == 0
    return d


def test_the_summary_counts_a_correction_at_once(qtbot, open_window, tracked):
    win = open_window(tracked, (1400, 900))
    win.activateWindow()
    qtbot.waitUntil(win.isActiveWindow, timeout=3000)
    win.show_view("Track")
    view, s = win.views["Track"], win.session
    s.set_media(s.project.get_media("s001"))
    qtbot.waitUntil(lambda: view.arrays is not None, timeout=8000)
    assert "0 corrected or accepted frames" in view.summary.text()
    user = set(s.project.annotated_frames(s.media.id).tolist())
    frame = next(i for i in range(s.media.n_frames) if i not in user)
    s.set_frame(frame)
    qtbot.waitUntil(lambda: view.image is not None and view._shown == frame, timeout=8000)
    qtbot.keyClick(win, QtCore.Qt.Key.Key_A)                  # accept the fit
    assert s.project.get_landmarks(s.media, frame).provenance == "corrected"
    assert "1 corrected or accepted frames" in view.summary.text()
    win.show_view("Annotate")                                 # edited elsewhere: on return
    qtbot.keyClick(win, QtCore.Qt.Key.Key_Z, QtCore.Qt.KeyboardModifier.ControlModifier)
    assert s.project.get_landmarks(s.media, frame) is None
    win.show_view("Track")
    assert "0 corrected or accepted frames" in view.summary.text()
