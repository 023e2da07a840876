import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from core.examples import astronaut_face, perturbed_set
from core.formats import write_pts

pytest.importorskip("pytestqt")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("gui_project")
    image, shape, _ = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=3, seed=2)
    for i, (im, s) in enumerate(zip(images, shapes)):
        Image.fromarray(im).save(d / f"f{i}.png")
        write_pts(d / f"f{i}.pts", s)
    return d


def _non_blank(path):
    a = np.asarray(Image.open(path).convert("RGB"), dtype=float)
    return a.shape[0] > 100 and a.shape[1] > 100 and a.std() > 5


def test_main_window_shows_frames_with_landmarks(qtbot, folder, tmp_path):
    from PySide6 import QtCore

    from workbench.app import MainWindow

    win = MainWindow(folder)
    qtbot.addWidget(win)
    win.show()
    assert [win.tabs.tabText(i) for i in range(win.tabs.count())] == [
        "Annotate", "Model", "Track", "Codebook", "Synthesis"]
    ann = win.views["Annotate"]
    assert ann.list.count() == 3
    qtbot.keyClick(ann.list, QtCore.Qt.Key.Key_Down)
    assert ann.list.currentRow() == 1
    x, y = ann.view.points.getData()
    np.testing.assert_allclose(np.c_[x, y], ann.data.shapes[1])
    paths = win.screenshot(tmp_path)
    assert [p.name for p in paths] == ["annotate.png", "model.png", "track.png", "codebook.png",
                                       "synthesis.png"]
    assert all(_non_blank(p) for p in paths)
    # the landmark overlay is drawn: yellow points in the annotate view's pixels
    shot = np.asarray(Image.open(tmp_path / "annotate.png").convert("RGB")).astype(int)
    yellow = (shot[..., 0] > 200) & (shot[..., 1] > 150) & (shot[..., 2] < 80)
    assert yellow.sum() > 50


def test_screenshot_command_writes_a_png_per_view(folder, tmp_path):
    out = tmp_path / "shots"
    res = subprocess.run([sys.executable, "-m", "workbench", "gui", str(folder), "--screenshot",
                          str(out)], capture_output=True, text=True, timeout=120,
                         env={**os.environ, "QT_QPA_PLATFORM": "offscreen"})
    assert res.returncode == 0, res.stderr
    names = sorted(p.name for p in out.glob("*.png"))
    assert names == ["annotate.png", "codebook.png", "model.png", "synthesis.png", "track.png"]
    assert all(_non_blank(p) for p in out.glob("*.png"))


def test_gui_refuses_a_missing_project(tmp_path):
    res = subprocess.run([sys.executable, "-m", "workbench", "gui", str(tmp_path / "nope")],
                         capture_output=True, text=True, timeout=60,
                         env={**os.environ, "QT_QPA_PLATFORM": "offscreen"})
    assert res.returncode == 2 and "nope" in res.stderr and "Traceback" not in res.stderr
