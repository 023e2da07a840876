"""The tracking review flow through the GUI: go to a flagged frame, drag a point, refit, undo;
accept a fit, retrain and re-track; the metric strip; the frames worth review."""
import numpy as np
import pytest
from PySide6 import QtCore, QtWidgets
from test_annotate import _drag

from core.sample import build_sample
from core.speech import festival_available
from core.store import Project

pytestmark = pytest.mark.skipif(not festival_available(), reason="Festival is not installed")


@pytest.fixture(scope="module")
def tracked(tmp_path_factory):
    from workbench.cli import main

    d = tmp_path_factory.mktemp("review") / "sample"
    build_sample(d, seed=3, limit=3, n_annotated=12, workers=1)
    assert main(["train", str(d), "-q"]) == 0
    assert main(["track", str(d), "--media", "s001", "-q"]) == 0
    # track again with a strict fit-error bound (the 85th percentile of the first track's), so
    # that the latest track has frames flagged for review
    from core.tracking import HIGH_ERROR, load_track, track_media
    with Project.open(d) as p:
        a = load_track(p, "s001")
    bound = float(np.percentile(a["error"][~a["annotated"]], 85))
    track_media(d, "s001", settings={"error_threshold": bound})
    with Project.open(d) as p:
        a = load_track(p, "s001")
    assert ((a["flags"] & HIGH_ERROR) > 0).sum() >= 5
    return d


@pytest.fixture
def window(tracked, open_window):
    win = open_window(tracked, size=(1400, 900))   # wide enough that hints never wrap
    win.tabs.setCurrentWidget(win.views["Track"])
    win.session.set_media(win.session.project.get_media("s001"))
    return win


def _show_unannotated_frame(qtbot, win, first: int) -> int:
    s, view = win.session, win.views["Track"]
    user = set(s.project.annotated_frames(s.media.id).tolist())
    frame = next(i for i in range(first, s.media.n_frames) if i not in user)
    s.set_frame(frame)
    qtbot.waitUntil(lambda: view.image is not None and view._shown == frame, timeout=5000)
    return frame


def test_review_drag_refit_undo(qtbot, window):
    win, view, s = window, window.views["Track"], window.session
    qtbot.waitUntil(lambda: view.arrays is not None, timeout=5000)
    assert len(view.flagged) >= 5
    s.set_frame(0)
    qtbot.keyClick(win, QtCore.Qt.Key.Key_N)                  # next flagged frame
    frame = s.frame
    assert frame == int(view.flagged[0]) and frame > 0
    qtbot.keyClick(win, QtCore.Qt.Key.Key_N)
    assert s.frame == int(view.flagged[1])
    qtbot.keyClick(win, QtCore.Qt.Key.Key_N, QtCore.Qt.KeyboardModifier.ShiftModifier)
    assert s.frame == frame
    user = set(s.project.annotated_frames(s.media.id).tolist())
    while frame in user:                                     # a flagged frame to correct
        qtbot.keyClick(win, QtCore.Qt.Key.Key_N)
        assert s.frame != frame
        frame = s.frame
    qtbot.waitUntil(lambda: view.image is not None and view._shown == frame, timeout=5000)
    assert "flagged: high fit error" in view.hint.text()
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


def test_accept_a_fit_then_retrain_and_retrack(qtbot, window):
    win, view, s = window, window.views["Track"], window.session
    frame = _show_unannotated_frame(qtbot, win, 20)
    pred = s.project.get_landmarks(s.media.id, frame, kind="predicted").points
    n_before = view.n_promoted()
    # A: the fit, unchanged, becomes a training frame; undo and redo
    qtbot.keyClick(win, QtCore.Qt.Key.Key_A)
    row = s.project.get_landmarks(s.media.id, frame, kind="user")
    assert row is not None and row.provenance == "corrected"
    np.testing.assert_array_equal(row.points, pred)
    assert view.n_promoted() == n_before + 1
    qtbot.keyClick(win, QtCore.Qt.Key.Key_Z, QtCore.Qt.KeyboardModifier.ControlModifier)
    assert s.project.get_landmarks(s.media.id, frame, kind="user") is None
    qtbot.keyClick(win, QtCore.Qt.Key.Key_Z, QtCore.Qt.KeyboardModifier.ControlModifier
                   | QtCore.Qt.KeyboardModifier.ShiftModifier)
    assert s.project.get_landmarks(s.media.id, frame, kind="user") is not None
    # retrain and re-track: a new model trained with the accepted frame tracks the media again
    models_before = {m.id for m in s.project.models()}
    button = next(b for b in view.findChildren(QtWidgets.QPushButton)
                  if b.text() == "Retrain && re-track")
    qtbot.mouseClick(button, QtCore.Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: len(s.project.models()) > len(models_before), timeout=60000)
    new = next(m for m in s.project.models() if m.id not in models_before)
    assert s.model_row is not None and s.model_row.id == new.id
    assert f"s001:{frame}" in s.model.metadata["frames"]
    qtbot.waitUntil(lambda: any(t.model_id == new.id for t in s.project.tracks(s.media)),
                    timeout=60000)
    qtbot.waitUntil(lambda: not view.jobs.busy(), timeout=60000)
    a = view.arrays
    k = int(np.flatnonzero(a["frames"] == frame)[0])
    assert a["annotated"][k]                        # the promoted frame is used as given
    np.testing.assert_allclose(a["landmarks"][k], pred, atol=1e-4)  # tracks store float32
    assert f"{n_before + 1} corrected or accepted frames" in view.summary.text()


def test_the_strip_shows_the_chosen_metric_red_above_its_threshold(qtbot, window):
    view, s = window.views["Track"], window.session
    qtbot.waitUntil(lambda: view.arrays is not None, timeout=5000)
    a = view.arrays
    view.metric_combo.setCurrentIndex(1)                  # shape outlier score
    got = view.seekbar.metric_values
    np.testing.assert_array_equal(got[a["frames"].astype(int)], a["mahalanobis"])
    assert view.seekbar.metric_threshold == pytest.approx(float(a["thresholds"][1]))
    # plant one frame far above the threshold: its bar, and only its, is red
    frame = int(a["frames"][len(a["frames"]) // 2])
    planted = got.copy()
    planted[:] = 0.5 * view.seekbar.metric_threshold
    planted[frame] = 10 * view.seekbar.metric_threshold
    view.seekbar.set_metric(planted, view.seekbar.metric_threshold, "test")
    img = view.seekbar.grab().toImage()
    x = int(round(float(view.seekbar._x(frame))))

    def red(px, py):
        c = img.pixelColor(px, py)
        return c.red() > 200 and c.green() < 90 and c.blue() < 90

    half = max(3, (img.width() - 8) / view.seekbar.n_frames / 2 + 1)  # the bar's own width
    assert any(red(x + dx, 6) for dx in (-1, 0, 1))
    assert not any(red(px, 16) for px in range(4, img.width() - 4) if abs(px - x) > half)
    view.metric_combo.setCurrentIndex(0)                  # back to the fit error
    np.testing.assert_array_equal(view.seekbar.metric_values[a["frames"].astype(int)], a["error"])


def test_the_frames_worth_review_are_listed_and_a_click_goes_there(qtbot, window):
    from core.tracking import suggest_frames

    view, s = window.views["Track"], window.session
    qtbot.waitUntil(lambda: view.arrays is not None, timeout=5000)
    want = suggest_frames(view.arrays, k=15, min_gap=3)
    assert want and view.suggestions.count() == len(want)
    for k, (frame, why, score) in enumerate(want):
        assert view.suggestions.item(k).text() == f"{frame + 1}: {why} ({score:.2f})"
    annotated = set(s.project.annotated_frames(s.media.id).tolist())
    assert not annotated & {f for f, _, _ in want}             # annotated frames are not listed
    item = view.suggestions.item(len(want) - 1)
    view.suggestions.scrollToItem(item)
    rect = view.suggestions.visualItemRect(item)
    qtbot.mouseClick(view.suggestions.viewport(), QtCore.Qt.MouseButton.LeftButton,
                     pos=rect.center())
    assert s.frame == want[-1][0]


def test_the_views_share_one_fitter_built_in_the_background(qtbot, window):
    """The model's fitter is built (and its compiled kernels loaded) in a background thread as
    soon as the model is current, before any F: the Annotate and Track views share it, and a
    new current model gets its own."""
    s = window.session
    s.wait_for_background()
    done = s._fitter
    assert done is not None and done[0] is s.model        # built before anything asked
    f = s.fitter()
    assert f is done[1] and s.fitter() is f and f.model is s.model
    other = s.project.load_model(s.model_row)
    s.set_model(other, s.model_row)
    assert s.fitter().model is other and s.fitter() is not f
