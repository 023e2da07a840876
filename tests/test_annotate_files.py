"""Landmark files in the Annotate view: a .pts far outside the frame is refused naming the
file (it was accepted: every point at (1e7, -5e6)); Export and Import with no media say so
instead of raising; a frame error is said once, by the view on screen."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from core.shape import write_pts
from core.store import Project, find_recordings, import_recordings

GRID = Path(__file__).resolve().parents[1] / "sample_data" / "grid-s1"


def test_far_outside_pts_is_refused_naming_the_file(qtbot, tmp_path, open_window):
    with Project.create(tmp_path / "p") as p:
        import_recordings(p, [r for r in find_recordings([GRID]) if r.name == "bbaf3s"])
    win = open_window(tmp_path / "p")
    view, s = win.views["Annotate"], win.session
    bad = tmp_path / "far.pts"
    write_pts(bad, np.tile([[1e7, -5e6]], (68, 1)))
    assert not view.import_file(str(bad))
    assert str(bad) in view.last_error.text() and "far outside the 360x288 frame" in \
        view.last_error.text()
    assert s.project.get_landmarks(s.media, s.frame) is None and s.undo_stack.count() == 0
    good = tmp_path / "good.pts"
    write_pts(good, np.c_[np.linspace(120, 240, 68), np.linspace(90, 250, 68)])
    assert view.import_file(str(good)) and s.project.get_landmarks(s.media, s.frame) is not None


def test_export_and_import_without_media_say_so(qtbot, tmp_path, open_window):
    Project.create(tmp_path / "empty").close()
    win = open_window(tmp_path / "empty")
    view, said = win.views["Annotate"], []
    win.session.status.connect(said.append)
    assert view.export(str(tmp_path / "x.pts")) == 0
    view.export_dialog()
    view.import_dialog()
    assert said and all("No media: import a recording first" in m for m in said[-3:])
    assert not (tmp_path / "x.pts").exists()


def test_a_frame_error_is_shown_once(qtbot, tmp_path, open_window):
    with Project.create(tmp_path / "p") as p:
        import_recordings(p, [r for r in find_recordings([GRID]) if r.name == "bbaf3s"])
    win = open_window(tmp_path / "p")
    win.tabs.setCurrentIndex(0)
    annotate, track = win.views["Annotate"], win.views["Track"]
    track.last_error = annotate.last_error = None
    win.loader.failed.emit(win.session.media.id, 3, "a broken packet")
    assert annotate.last_error is not None and "Cannot read frame 4" in annotate.last_error.text()
    assert track.last_error is None                     # one dialog, not two
