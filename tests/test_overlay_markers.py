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
