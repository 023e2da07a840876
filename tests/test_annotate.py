"""The annotation view through real mouse and key events (pytest-qt, offscreen)."""
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from PySide6 import QtCore, QtGui, QtWidgets

from core.sample import carphone_path
from core.store import Project


@pytest.fixture
def project_dir(tmp_path):
    d = tmp_path / "proj"
    with Project.create(d) as p:
        p.add_video(carphone_path(), name="carphone")
    return d


@pytest.fixture
def window(qtbot, project_dir, open_window):
    win = open_window(project_dir, (1000, 760))
    view = win.views["Annotate"]
    qtbot.waitUntil(lambda: view.image is not None, timeout=5000)
    view.fit_view()
    QtWidgets.QApplication.processEvents()
    return win


def _widget_pos(view, x, y) -> QtCore.QPoint:
    scene = view.vb.mapViewToScene(QtCore.QPointF(x, y))
    return view.canvas.mapFromScene(scene)


def _click(qtbot, view, x, y, modifier=QtCore.Qt.KeyboardModifier.NoModifier):
    qtbot.mouseClick(view.canvas.viewport(), QtCore.Qt.MouseButton.LeftButton, modifier,
                     _widget_pos(view, x, y))


def _drag(qtbot, view, a, b, modifier=QtCore.Qt.KeyboardModifier.NoModifier):
    vp = view.canvas.viewport()
    pa, pb = _widget_pos(view, *a), _widget_pos(view, *b)
    # a delay beyond the double-click interval: QTest would otherwise turn this press and the
    # previous click into a double click
    qtbot.mousePress(vp, QtCore.Qt.MouseButton.LeftButton, modifier, pa,
                     QtWidgets.QApplication.doubleClickInterval() + 50)
    for t in np.linspace(0.1, 1.0, 8):
        p = QtCore.QPointF(pa.x() + (pb.x() - pa.x()) * t, pa.y() + (pb.y() - pa.y()) * t)
        ev = QtGui.QMouseEvent(QtCore.QEvent.Type.MouseMove, p, vp.mapToGlobal(p),
                               QtCore.Qt.MouseButton.NoButton, QtCore.Qt.MouseButton.LeftButton,
                               modifier)
        QtWidgets.QApplication.sendEvent(vp, ev)
        qtbot.wait(20)  # pyqtgraph drops mouse moves closer than ~16 ms apart, as a hand is slower
    qtbot.mouseRelease(vp, QtCore.Qt.MouseButton.LeftButton, modifier, pb)


def _targets(n=68):
    rng = np.random.default_rng(0)
    # spread over the 176x144 frame, at least 4 px apart so clicks never pick a neighbour
    xs, ys = np.meshgrid(np.linspace(12, 164, 12), np.linspace(12, 132, 6))
    pts = np.c_[xs.ravel(), ys.ravel()][:n] + rng.uniform(-1, 1, (n, 2))
    return pts


def test_place_every_point_drag_undo_redo_and_reopen(qtbot, window, project_dir):
    view = window.views["Annotate"]
    media = window.session.media
    targets = _targets()
    for x, y in targets:
        _click(qtbot, view, x, y)
    row = window.session.project.get_landmarks(media.id, 0)
    assert row is not None
    np.testing.assert_allclose(row.points, targets, atol=0.6)  # clicks land on whole pixels
    placed = row.points.copy()
    # drag point 20 by (+6, -4)
    _drag(qtbot, view, placed[20], placed[20] + (6, -4))
    moved = window.session.project.get_landmarks(media.id, 0)
    np.testing.assert_allclose(moved.points[20], placed[20] + (6, -4), atol=0.6)
    assert moved.flags[20] & 2  # a hand-moved point becomes fixed
    np.testing.assert_allclose(np.delete(moved.points, 20, 0), np.delete(placed, 20, 0))
    # undo the drag, then redo it (keyboard: Ctrl+Z, Ctrl+Shift+Z)
    qtbot.keyClick(window, QtCore.Qt.Key.Key_Z, QtCore.Qt.KeyboardModifier.ControlModifier)
    np.testing.assert_allclose(window.session.project.get_landmarks(media.id, 0).points, placed)
    qtbot.keyClick(window, QtCore.Qt.Key.Key_Z, QtCore.Qt.KeyboardModifier.ControlModifier
                   | QtCore.Qt.KeyboardModifier.ShiftModifier)
    final = window.session.project.get_landmarks(media.id, 0).points.copy()
    np.testing.assert_allclose(final[20], placed[20] + (6, -4), atol=0.6)
    window.close()
    with Project.open(project_dir) as p:  # close and reopen: the same points
        np.testing.assert_array_equal(p.get_landmarks(p.get_media("carphone").id, 0).points, final)


def test_navigation_copy_select_and_occlude(qtbot, window):
    view = window.views["Annotate"]
    s = window.session
    for x, y in _targets():
        _click(qtbot, view, x, y)
    first = s.project.get_landmarks(s.media.id, 0).points.copy()
    qtbot.keyClick(window, QtCore.Qt.Key.Key_Right)
    assert s.frame == 1
    qtbot.keyClick(window, QtCore.Qt.Key.Key_C)  # copy the previous annotated frame
    np.testing.assert_array_equal(s.project.get_landmarks(s.media.id, 1).points, first)
    for _ in range(5):
        qtbot.keyClick(window, QtCore.Qt.Key.Key_Right)
    qtbot.keyClick(window, QtCore.Qt.Key.Key_Left, QtCore.Qt.KeyboardModifier.ControlModifier)
    assert s.frame == 1  # previous annotated frame
    qtbot.keyClick(window, QtCore.Qt.Key.Key_Home)
    assert s.frame == 0
    # Shift-drag a rectangle around the top-left points, then mark them occluded
    _drag(qtbot, view, (5, 5), (45, 20), QtCore.Qt.KeyboardModifier.ShiftModifier)
    inside = (first[:, 0] <= 45) & (first[:, 1] <= 20)
    assert inside.sum() >= 3 and (view.selected == inside).all()
    qtbot.keyClick(window, QtCore.Qt.Key.Key_O)
    flags = s.project.get_landmarks(s.media.id, 0).flags
    assert ((flags & 1).astype(bool) == inside).all()
    # rotate the selection: points move, the others do not
    qtbot.keyClick(window, QtCore.Qt.Key.Key_R)
    after = s.project.get_landmarks(s.media.id, 0).points
    assert np.abs(after[inside] - first[inside]).max() > 0.05
    np.testing.assert_array_equal(after[~inside], first[~inside])


def test_propagate_by_optical_flow_follows_the_head(qtbot, window):
    view = window.views["Annotate"]
    s = window.session
    pts = _targets()[:20] * 0.5 + (50, 40)  # points on the face region
    from workbench.commands import LandmarkState

    full = np.full((68, 2), np.nan)
    full[:20] = pts
    view.commit(LandmarkState(full, np.zeros(68, np.uint8)), "test points")
    qtbot.keyClick(window, QtCore.Qt.Key.Key_P)
    assert s.frame == 1
    nxt = s.project.get_landmarks(s.media.id, 1)
    assert nxt is not None and np.isfinite(nxt.points[:20]).all()
    moved = np.linalg.norm(nxt.points[:20] - pts, axis=1)
    assert np.median(moved) < 1.5 and moved.max() < 10  # consecutive frames barely move
    assert (moved > 0).any()  # but the points were tracked, not copied


def test_malformed_pts_shows_an_error_and_changes_nothing(qtbot, window, tmp_path):
    view = window.views["Annotate"]
    s = window.session
    bad = tmp_path / "bad.pts"
    bad.write_text("version: 1\nn_points: 68\n{\n1 2\nthree 4\n}\n")
    assert view.import_file(str(bad)) is False
    assert view.last_error is not None and view.last_error.isVisible()
    assert "bad.pts" in view.last_error.text() and "line 5" in view.last_error.text()
    assert s.project.get_landmarks(s.media.id, 0) is None
    assert s.undo_stack.count() == 0
    wrong = tmp_path / "wrong.pts"
    wrong.write_text("version: 1\nn_points: 2\n{\n1 2\n3 4\n}\n")
    assert view.import_file(str(wrong)) is False and "68" in view.last_error.text()
    good = tmp_path / "good.pts"
    from core.shape import write_pts

    write_pts(good, _targets())
    assert view.import_file(str(good)) is True
    np.testing.assert_allclose(s.project.get_landmarks(s.media.id, 0).points, _targets())


def test_cheat_sheet_lists_the_bindings(qtbot, window):
    dlg = window.show_cheat_sheet()
    keys = {dlg.table.item(r, 1).text() for r in range(dlg.table.rowCount())}
    assert {"Right", "Ctrl+Right", "C", "P", "F", "O", "Ctrl+Z", "F1"} <= keys


KILL_SCRIPT = textwrap.dedent("""
    import sys, numpy as np
    from PySide6 import QtWidgets
    from workbench.app import MainWindow
    from workbench.commands import LandmarkState
    app = QtWidgets.QApplication([])
    win = MainWindow()
    win.open_project(sys.argv[1])
    view = win.views["Annotate"]
    for i in range(400):
        pts = np.full((68, 2), float(i))
        view.session.set_frame(i % 100)
        view.commit(LandmarkState(pts, np.zeros(68, np.uint8)), "edit")
        print(i, flush=True)
""")


def test_kill_9_mid_edits_loses_nothing_committed(project_dir, tmp_path):
    script = tmp_path / "edits.py"
    script.write_text(KILL_SCRIPT)
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen"}
    proc = subprocess.Popen([sys.executable, str(script), str(project_dir)], stdout=subprocess.PIPE,
                            text=True, env=env)
    done = []
    t0 = time.time()
    while len(done) < 150 and time.time() - t0 < 60:
        line = proc.stdout.readline()
        if not line:
            break
        done.append(int(line))
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert len(done) >= 150
    last = {}
    for i in done:
        last[i % 100] = i
    with Project.open(project_dir) as p:
        m = p.get_media("carphone")
        for frame, i in last.items():
            got = p.get_landmarks(m.id, frame).points[0, 0]
            assert got >= i  # this edit, or a later one that also committed


def test_fit_model_as_a_starting_guess_keeps_fixed_points(qtbot, tmp_path):
    from PIL import Image

    from core.model import FaceModel
    from core.sample import astronaut_face, perturbed_set
    from workbench.app import MainWindow
    from workbench.commands import LandmarkState

    image, shape, scheme = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=30, seed=3)
    model = FaceModel.train(images[:25], shapes[:25], scheme=scheme)
    folder = tmp_path / "imgs"
    folder.mkdir()
    for i, im in enumerate(images[25:]):
        Image.fromarray(im).save(folder / f"f{i}.png")
    d = tmp_path / "proj"
    with Project.create(d) as p:
        p.add_image_folder(folder, name="faces")
    win = MainWindow()
    qtbot.addWidget(win)
    win.show()
    win.open_project(d)
    view = win.views["Annotate"]
    qtbot.waitUntil(lambda: view.image is not None, timeout=5000)
    win.session.set_model(model)
    truth = shapes[25]
    start = truth + (4.0, -3.0)          # a rough guess, the whole face 5 px off
    flags = np.zeros(68, np.uint8)
    flags[30] = 2                       # the user placed (fixed) the nose tip exactly
    start[30] = truth[30]
    view.commit(LandmarkState(start, flags), "rough guess")
    qtbot.keyClick(win, QtCore.Qt.Key.Key_F)
    fitted = win.session.project.get_landmarks(win.session.media.id, 0).points
    before = np.linalg.norm(start - truth, axis=1).mean()
    after = np.linalg.norm(fitted - truth, axis=1).mean()
    assert after < 0.5 * before and after < 2.0, (before, after)
    np.testing.assert_array_equal(fitted[30], truth[30])
    qtbot.keyClick(win, QtCore.Qt.Key.Key_Z, QtCore.Qt.KeyboardModifier.ControlModifier)
    np.testing.assert_allclose(win.session.project.get_landmarks(win.session.media.id, 0).points, start)
    win.close()
