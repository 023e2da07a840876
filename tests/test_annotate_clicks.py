"""Clicks that cannot mislabel: a click on a point's drawn marker (screen pixels, any zoom)
selects it, any other click places the next point, and the hint line says which before the
click; Ctrl+Y redoes; the colour legend and Help's numbered diagram; a first shape from the
face detector or a dragged box, fitted when there is a model; frame numbers counted from 1.
Real widgets through qtbot, real frames (carphone, GRID)."""
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from PySide6 import QtCore, QtGui, QtWidgets
from test_annotate import _drag

from core.sample import carphone_path
from core.shape import get_scheme, read_landmarks
from core.store import Project
from workbench.items import HIT_RADIUS_PX, group_colours
from workbench.views.annotate.hints import BOX_HINT

ROOT = Path(__file__).resolve().parents[1]
GRID = next((d for d in (ROOT / "sample_data" / "grid-s1", ROOT.parent / "shared" / "grid-s1")
             if (d / "bbaf3s.mpg").exists()), ROOT.parent / "shared" / "grid-s1")
CARPHONE = ROOT / "sample_data" / "carphone"
CTRL = QtCore.Qt.KeyboardModifier.ControlModifier
NONE = QtCore.Qt.KeyboardModifier.NoModifier


@pytest.fixture
def carphone_dir(tmp_path):
    d = tmp_path / "proj"
    with Project.create(d) as p:
        p.add_video(carphone_path(), name="carphone")
    return d


def _open(qtbot, open_window, d, frame=0, view_name="Annotate", size=(1200, 760)):
    win = open_window(d, size)
    win.tabs.setCurrentWidget(win.views[view_name])
    view = win.views[view_name]
    win.session.set_frame(frame)
    qtbot.waitUntil(lambda: view.image is not None and view._shown == frame, timeout=8000)
    view.fit_view()
    QtWidgets.QApplication.processEvents()
    return win, view


def _screen(view, x, y) -> np.ndarray:
    """Image pixel (x, y) -> float pixel of the canvas viewport."""
    p = view.canvas.viewportTransform().map(view.vb.mapViewToScene(QtCore.QPointF(x, y)))
    return np.array([p.x(), p.y()])


def _image_xy(view, q: QtCore.QPoint) -> np.ndarray:
    v = view.vb.mapSceneToView(view.canvas.mapToScene(q))
    return np.array([v.x(), v.y()])


def _hover(qtbot, view, q: QtCore.QPoint) -> str:
    """Move the mouse to viewport pixel ``q`` (no button) and return the hint line then."""
    vp = view.canvas.viewport()
    qtbot.wait(25)  # pyqtgraph drops mouse moves closer than ~16 ms apart
    ev = QtGui.QMouseEvent(QtCore.QEvent.Type.MouseMove, QtCore.QPointF(q), vp.mapToGlobal(
        QtCore.QPointF(q)), QtCore.Qt.MouseButton.NoButton, QtCore.Qt.MouseButton.NoButton, NONE)
    QtWidgets.QApplication.sendEvent(vp, ev)
    QtWidgets.QApplication.processEvents()
    return view.hint.text()


def _click_at(qtbot, view, q: QtCore.QPoint, modifier=NONE) -> None:
    qtbot.mouseClick(view.canvas.viewport(), QtCore.Qt.MouseButton.LeftButton, modifier, q,
                     QtWidgets.QApplication.doubleClickInterval() + 50)


def _beside(view, point, distance, direction=(1.0, 0.0)) -> tuple[QtCore.QPoint, float]:
    """The whole viewport pixel nearest ``distance`` screen px from image ``point`` along
    ``direction``, and its true distance from the marker's centre."""
    c = _screen(view, *point)
    q = np.round(c + distance * np.asarray(direction) / np.linalg.norm(direction))
    return QtCore.QPoint(int(q[0]), int(q[1])), float(np.hypot(*(q - c)))


def _points(win):
    """The frame's user points, else its grey ones (a placed template is ``detected``)."""
    s = win.session
    row = s.project.get_landmarks(s.media.id, s.frame)
    if row is None:
        row = s.project.get_landmarks(s.media.id, s.frame, "detected")
    return None if row is None else row.points


def test_the_hit_radius_is_the_drawn_marker(qtbot, open_window, carphone_dir):
    win, view = _open(qtbot, open_window, carphone_dir)
    _click_at(qtbot, view, QtCore.QPoint(*np.round(_screen(view, 150, 50)).astype(int)))  # bright
    p0 = _points(win)[0]
    _hover(qtbot, view, QtCore.QPoint(5, 5))            # no hover ring near the marker
    with_marker = view.canvas.grab().toImage()
    view.overlay.setVisible(False)
    without = view.canvas.grab().toImage()
    view.overlay.setVisible(True)

    def changed(d):
        c = _screen(view, *p0)
        diffs = []
        for a in np.linspace(0, 2 * np.pi, 16, endpoint=False):
            x, y = np.round(c + d * np.array([np.cos(a), np.sin(a)])).astype(int)
            u, v = with_marker.pixelColor(x, y), without.pixelColor(x, y)
            diffs.append(abs(u.red() - v.red()) + abs(u.green() - v.green())
                         + abs(u.blue() - v.blue()))
        return np.array(diffs)
    assert (changed(HIT_RADIUS_PX - 1.5) > 60).all()     # inside the radius: the marker
    assert (changed(HIT_RADIUS_PX + 1.5) < 40).all()     # just outside: the frame


@pytest.mark.parametrize("zoom", [1.0, 3.0])
def test_a_click_beside_a_marker_places_and_on_it_selects(qtbot, open_window, carphone_dir, zoom):
    win, view = _open(qtbot, open_window, carphone_dir)
    s, scheme = win.session, get_scheme("ibug68")
    _click_at(qtbot, view, QtCore.QPoint(*np.round(_screen(view, 80, 60)).astype(int)))
    p0 = _points(win)[0].copy()
    fit_px = np.hypot(*(_screen(view, *(p0 + (1, 0))) - _screen(view, *p0)))
    if zoom != 1.0:
        view.vb.scaleBy((1 / zoom, 1 / zoom), center=QtCore.QPointF(*p0))
        QtWidgets.QApplication.processEvents()
    px = np.hypot(*(_screen(view, *(p0 + (1, 0))) - _screen(view, *p0)))  # screen px / image px
    assert px == pytest.approx(zoom * fit_px, rel=1e-3) and px > 3
    # just outside marker 0 (its drawn radius + 1.5 screen px): the hint says "place point 1"
    # and the click places point 1 there
    q, d = _beside(view, p0, HIT_RADIUS_PX + 1.5)
    assert d > HIT_RADIUS_PX + 0.5
    hint = _hover(qtbot, view, q)
    assert hint.startswith("Click: place point 1 (jaw 01)"), hint
    n_commands = s.undo_stack.count()
    _click_at(qtbot, view, q)
    pts = _points(win)
    np.testing.assert_array_equal(pts[0], p0)
    np.testing.assert_allclose(pts[1], _image_xy(view, q), atol=0.75 / px + 1e-6)
    assert np.isnan(pts[2:]).all() and s.undo_stack.count() == n_commands + 1
    # on marker 0 (its drawn radius - 1.5 px, on the side away from point 1): "select point 0"
    q, d = _beside(view, p0, HIT_RADIUS_PX - 1.5, (-1.0, 0.3))
    assert d < HIT_RADIUS_PX - 0.4
    hint = _hover(qtbot, view, q)
    assert hint.startswith("Click: select point 0 (jaw 00); drag to move it"), hint
    _click_at(qtbot, view, q)
    assert s.undo_stack.count() == n_commands + 1            # nothing placed or moved
    np.testing.assert_array_equal(_points(win)[:2], pts[:2])
    assert np.isnan(_points(win)[2:]).all()
    assert view.selected.nonzero()[0].tolist() == [0]
    # the label that follows is the right one: the next click away from markers places 2
    q, _ = _beside(view, p0, 4 * HIT_RADIUS_PX, (0.0, 1.0))
    assert _hover(qtbot, view, q).startswith(f"Click: place point 2 ({scheme.point_names[2]}"
                                             .replace("_", " "))
    _click_at(qtbot, view, q)
    np.testing.assert_allclose(_points(win)[2], _image_xy(view, q), atol=0.75 / px + 1e-6)


def test_inner_lip_points_keep_their_labels_among_close_markers(qtbot, open_window, carphone_dir):
    """The reported failure: clicks near earlier points took the wrong labels. Every point
    placed 1.5 screen px outside its neighbour's marker keeps its own number."""
    win, view = _open(qtbot, open_window, carphone_dir)
    s = win.session
    from workbench.commands import LandmarkState

    start = np.full((68, 2), np.nan)
    start[:60] = read_landmarks(CARPHONE / "frame_0000.pts")[:60]   # all but the inner lips
    view.commit(LandmarkState(start, np.zeros(68, np.uint8)), "outer points")
    centre = start[48:60].mean(axis=0)
    view.vb.scaleBy((0.5, 0.5), center=QtCore.QPointF(*centre))
    QtWidgets.QApplication.processEvents()
    placed = {}
    step = int(np.ceil(HIT_RADIUS_PX + 1.5))
    q, _ = _beside(view, centre, 3.5 * step, (-1.0, 0.0))  # a row across the mouth's middle
    for k in range(60, 68):                                   # a row, marker radius + 1.5 apart
        hint = _hover(qtbot, view, q)
        assert hint.startswith(f"Click: place point {k} (inner lip,"), (k, hint)
        _click_at(qtbot, view, q)
        placed[k] = _image_xy(view, q)
        q = QtCore.QPoint(q.x() + step, q.y())
    pts = s.project.get_landmarks(s.media.id, 0).points
    for k, xy in placed.items():
        np.testing.assert_allclose(pts[k], xy, atol=0.3)
    np.testing.assert_array_equal(pts[:60], start[:60])
    # and a click on marker 63 selects it, moves nothing
    before = pts.copy()
    q, _ = _beside(view, pts[63], 1.0, (0.0, -1.0))
    assert _hover(qtbot, view, q).startswith("Click: select point 63 (inner lip")
    _click_at(qtbot, view, q)
    np.testing.assert_array_equal(s.project.get_landmarks(s.media.id, 0).points, before)
    assert view.selected.nonzero()[0].tolist() == [63]


def test_ctrl_y_redoes_an_undone_placement(qtbot, open_window, carphone_dir):
    win, view = _open(qtbot, open_window, carphone_dir)
    q = QtCore.QPoint(*np.round(_screen(view, 70, 40)).astype(int))
    _click_at(qtbot, view, q)
    placed = _points(win)[0].copy()
    qtbot.keyClick(win, QtCore.Qt.Key.Key_Z, CTRL)
    assert _points(win) is None
    qtbot.keyClick(win, QtCore.Qt.Key.Key_Y, CTRL)
    np.testing.assert_array_equal(_points(win)[0], placed)
    assert win.shortcuts.conflicts() == []                    # no key bound twice in a view


def test_legend_and_the_numbered_diagram_in_help(qtbot, open_window, carphone_dir):
    win, view = _open(qtbot, open_window, carphone_dir)
    scheme = get_scheme("ibug68")
    legend = view.legend.text()
    for label, colour, idx in group_colours(scheme):
        assert label in legend and "#%02x%02x%02x" % colour in legend
    assert "inner lip 60-67" in legend and "outer lip 48-59" in legend and "brows 17-26" in legend
    # the overlay fills each point with its group's colour
    from workbench.commands import LandmarkState

    view.commit(LandmarkState(read_landmarks(CARPHONE / "frame_0000.pts"), np.zeros(68, np.uint8)),
                "all")
    brushes = view.overlay.scatter.data["brush"]
    for _, colour, idx in group_colours(scheme):
        assert all(brushes[i].color().getRgb()[:3] == colour for i in idx)
    dlg = win.show_cheat_sheet()                              # F1
    page = dlg.pages["Landmark scheme"]
    dlg.show_page("Landmark scheme")
    img = page.image
    assert img.width() >= 900 and page.positions.shape == (68, 2)
    for _, colour, idx in group_colours(scheme):              # each point's dot in its colour
        for i in idx:
            x, y = np.round(page.positions[i]).astype(int)
            assert img.pixelColor(x, y).getRgb()[:3] == colour, i
    dlg.close()


@pytest.mark.skipif(not (GRID / "bbaf3s.mpg").exists(), reason="GRID clip bbaf3s.mpg not here")
def test_place_first_shape_on_a_grid_frame(qtbot, open_window, tmp_path):
    d = tmp_path / "grid"
    with Project.create(d) as p:
        p.add_video(GRID / "bbaf3s.mpg", name="bbaf3s")
    win, view = _open(qtbot, open_window, d)
    s = win.session
    assert "I places a first shape" in view.hint.text()
    button = next(b for b in view.findChildren(QtWidgets.QPushButton)
                  if b.text() == "Place first shape")
    qtbot.mouseClick(button, QtCore.Qt.MouseButton.LeftButton)
    assert s.undo_stack.count() == 1 and s.undo_stack.text(0) == "Place first shape"
    pts = _points(win)
    hand = read_landmarks(ROOT / "tests" / "data" / "grid_bbaf3s_f0.pts")
    assert np.linalg.norm(pts - hand, axis=1).mean() < 9.0     # as in test_placement
    assert s.project.get_landmarks(s.media, s.frame) is None   # grey: no training frame yet
    assert "Template in grey" in view.hint.text()
    win.grab().save(str(tmp_path / "annotate_first_shape.png"))
    qtbot.keyClick(win, QtCore.Qt.Key.Key_Z, CTRL)             # one command: all 68 go
    assert _points(win) is None


def test_no_face_found_then_a_dragged_box(qtbot, open_window, carphone_dir):
    win, view = _open(qtbot, open_window, carphone_dir, frame=60)  # head tilted: no detection
    s = win.session
    qtbot.keyClick(win, QtCore.Qt.Key.Key_I)
    assert _points(win) is None and view.overlay.box_mode() and view.hint.text() == BOX_HINT
    assert "No face found" in win.statusBar().currentMessage()
    _drag(qtbot, view, (50, 35), (105, 100))
    pts = _points(win)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    np.testing.assert_allclose(np.r_[lo, hi], (50, 35, 105, 100), atol=1.0)
    assert not view.overlay.box_mode() and s.undo_stack.count() == 1
    # Shift+I asks for a box even where a face is found; Esc gives up waiting
    qtbot.keyClick(win, QtCore.Qt.Key.Key_I, QtCore.Qt.KeyboardModifier.ShiftModifier)
    assert view.overlay.box_mode()
    qtbot.keyClick(win, QtCore.Qt.Key.Key_Escape)
    assert not view.overlay.box_mode() and s.undo_stack.count() == 1


def test_with_a_model_the_first_shape_is_fitted(qtbot, open_window, tmp_path):
    from core.model import FaceModel
    from core.sample import astronaut_face, perturbed_set

    image, shape, scheme = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=30, seed=3)
    model = FaceModel.train(images[:25], shapes[:25], scheme=scheme)
    folder = tmp_path / "imgs"
    folder.mkdir()
    Image.fromarray(images[25]).save(folder / "f0.png")
    d = tmp_path / "proj"
    with Project.create(d) as p:
        p.add_image_folder(folder, name="faces")
    win, view = _open(qtbot, open_window, d)
    win.session.set_model(model)
    qtbot.keyClick(win, QtCore.Qt.Key.Key_I)
    s = win.session
    assert [s.undo_stack.text(i) for i in range(s.undo_stack.count())] == [
        "Place first shape", "Fit model"]
    fitted = _points(win).copy()
    qtbot.keyClick(win, QtCore.Qt.Key.Key_Z, CTRL)             # back to the template
    template = _points(win)
    truth = shapes[25]
    err = lambda pts: np.linalg.norm(pts - truth, axis=1).mean()  # noqa: E731
    assert err(fitted) < 0.5 * err(template) and err(fitted) < 2.0, (err(template), err(fitted))


def test_frame_numbers_count_from_one_in_the_track_view(qtbot, open_window, tmp_path):
    from core.tracking import load_track, suggest_frames, track_media
    from workbench.cli import main

    d = tmp_path / "proj"
    with Project.create(d) as p:
        m = p.add_video(carphone_path(), name="carphone")
        for f in sorted(CARPHONE.glob("frame_*.pts")):
            p.set_landmarks(m.id, int(f.stem.split("_")[1]), read_landmarks(f))
    assert main(["train", str(d), "--talker", "carphone", "-q"]) == 0
    track_media(d, "carphone")
    with Project.open(d) as p:
        want = suggest_frames(load_track(p, "carphone"), k=15, min_gap=3)
    assert want
    win, view = _open(qtbot, open_window, d, view_name="Track")
    qtbot.waitUntil(lambda: view.arrays is not None, timeout=5000)
    for k, (frame, why, score) in enumerate(want):
        assert view.suggestions.item(k).text() == f"{frame + 1}: {why} ({score:.2f})"
    frame = want[0][0]
    view.suggestions.scrollToItem(view.suggestions.item(0))
    rect = view.suggestions.visualItemRect(view.suggestions.item(0))
    qtbot.mouseClick(view.suggestions.viewport(), QtCore.Qt.MouseButton.LeftButton,
                     pos=rect.center())
    assert win.session.frame == frame
    assert view.frame_label.text() == f"frame {frame + 1} / 120"
    qtbot.waitUntil(lambda: view._shown == frame, timeout=5000)
    qtbot.keyClick(win, QtCore.Qt.Key.Key_A)                   # accept the fit
    assert f"Frame {frame + 1} accepted" in win.statusBar().currentMessage()
