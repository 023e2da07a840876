"""The tracking review flow through the GUI: drag a point on a tracked frame, refit, undo."""
import numpy as np
import pytest
from PySide6 import QtCore, QtWidgets

from core.festival import festival_available
from core.sample import build_sample
from core.store import Project

from test_annotate import _drag

pytestmark = pytest.mark.skipif(not festival_available(), reason="Festival is not installed")


@pytest.fixture(scope="module")
def tracked(tmp_path_factory):
    from core.cli import main

    d = tmp_path_factory.mktemp("review") / "sample"
    build_sample(d, seed=3, limit=3, n_annotated=12, workers=1)
    assert main(["train", str(d), "-q"]) == 0
    assert main(["track", str(d), "--media", "s001", "-q"]) == 0
    return d


def test_review_drag_refit_undo(qtbot, tracked):
    from workbench.app import MainWindow

    win = MainWindow()
    qtbot.addWidget(win)
    win.resize(1000, 800)
    win.show()
    assert win.open_project(tracked)
    win.tabs.setCurrentWidget(win.views["Track"])
    view = win.views["Track"]
    s = win.session
    s.set_media(s.project.get_media("s001"))
    user = set(s.project.annotated_frames(s.media.id).tolist())
    frame = next(i for i in range(5, s.media.n_frames) if i not in user)
    s.set_frame(frame)
    qtbot.waitUntil(lambda: view.image is not None and view._shown == frame, timeout=5000)
    view.fit_view()
    QtWidgets.QApplication.processEvents()
    assert view.arrays is not None and view.seekbar.metric_values is not None
    pred = s.project.get_landmarks(s.media.id, frame, kind="predicted").points
    assert view.state is None and view.predicted is not None
    # correct the prediction: drag the lower-lip centre down 3 px
    _drag(qtbot, view, pred[57], pred[57] + (0, 3))
    row = s.project.get_landmarks(s.media.id, frame, kind="user")
    assert row is not None and row.provenance == "corrected" and row.flags[57] & 2
    np.testing.assert_allclose(row.points[57], pred[57] + (0, 3), atol=0.6)
    # refit from the correction: the dragged point stays where the user put it
    qtbot.keyClick(win, QtCore.Qt.Key.Key_F)
    refit = s.project.get_landmarks(s.media.id, frame, kind="user")
    np.testing.assert_array_equal(refit.points[57], row.points[57])
    assert not np.array_equal(refit.points, row.points)  # the rest was fitted again
    # the prediction itself was never overwritten
    np.testing.assert_array_equal(s.project.get_landmarks(s.media.id, frame, kind="predicted").points, pred)
    # undo twice: back to the plain prediction
    for _ in range(2):
        qtbot.keyClick(win, QtCore.Qt.Key.Key_Z, QtCore.Qt.KeyboardModifier.ControlModifier)
    assert s.project.get_landmarks(s.media.id, frame, kind="user") is None
    win.close()
