"""The landmark overlay's markers: redrawing the same kinds of point renders no new symbol
(pyqtgraph's atlas keys a marker by its pen and brush objects; a fresh pen per point and
redraw re-rendered all 68 markers each time, most of a 40 ms fit-and-redraw in Annotate)."""
import numpy as np
import pyqtgraph as pg

from workbench.items import FIXED, OCCLUDED, LandmarkOverlay


def test_redraws_reuse_the_rendered_markers(qtbot):
    widget = pg.GraphicsLayoutWidget()
    qtbot.addWidget(widget)
    view = widget.addViewBox()
    overlay = LandmarkOverlay()
    view.addItem(overlay)
    widget.resize(300, 300)
    widget.show()
    rng = np.random.default_rng(0)
    pts = rng.uniform(10, 200, (68, 2))
    flags = np.zeros(68, np.uint8)
    flags[5] |= FIXED
    flags[9] |= OCCLUDED
    colours = np.repeat([[255, 0, 0], [0, 0, 255]], 34, axis=0).astype(np.uint8)
    overlay.set_data(pts, flags, colours=colours)
    widget.grab()
    atlas = overlay.scatter.fragmentAtlas
    first = len(atlas)
    assert 3 <= first <= 5                       # red, blue, fixed outline, occluded
    for k in range(20):                          # moved points, the same kinds
        overlay.set_data(pts + k, flags, colours=colours)
        widget.grab()
    assert len(atlas) == first
    # a new kind of point (another colour) adds its marker once
    colours[0] = (0, 200, 0)
    overlay.set_data(pts, flags, colours=colours)
    overlay.set_data(pts + 1, flags, colours=colours)
    assert len(atlas) == first + 1


def test_an_edit_in_one_view_shows_in_the_other_when_it_is_shown(qtbot, open_window,
                                                                  sample_store, tmp_path):
    """Annotate and Track share the landmarks: the hidden one skips the redraw of an edit
    and catches up (points and seek-bar marks) when shown."""
    import shutil

    from workbench.commands import LandmarkState

    d = tmp_path / "proj"
    shutil.copytree(sample_store, d, ignore=shutil.ignore_patterns("project.sqlite-*"))
    win = open_window(d, size=(1200, 800))
    win.show_view("Track")
    track, annotate = win.views["Track"], win.views["Annotate"]
    s = win.session
    s.set_frame(3)
    qtbot.waitUntil(lambda: track.image is not None, timeout=10000)
    pts = np.random.default_rng(1).uniform(20, 120, (track.scheme.n_points, 2))
    track.commit(LandmarkState(pts, np.zeros(len(pts), np.uint8), "corrected",
                               track.scheme.name), "edit")
    assert annotate._stale
    win.show_view("Annotate")
    qtbot.waitUntil(lambda: annotate.state is not None, timeout=5000)
    np.testing.assert_allclose(annotate.state.points, pts)
    np.testing.assert_allclose(annotate.overlay._points, pts)
    assert 3 in annotate.seekbar.marks                  # the seek bar's tick, caught up too
