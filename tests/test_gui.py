import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from core.sample import build_sample, carphone_path
from core.speech import festival_available
from core.store import Project


def _non_blank(path):
    a = np.asarray(Image.open(path).convert("RGB"), dtype=float)
    return a.shape[0] > 100 and a.shape[1] > 100 and a.std() > 5


@pytest.fixture(scope="module")
def sample_dir(tmp_path_factory):
    if not festival_available():
        pytest.skip("Festival is not installed")
    d = tmp_path_factory.mktemp("gui") / "sample"
    build_sample(d, seed=1, limit=2, n_annotated=4, workers=1)
    return d


def test_main_window_views_and_screenshots(qtbot, tmp_path):
    from workbench.app import MainWindow

    d = tmp_path / "p"
    with Project.create(d) as p:
        m = p.add_video(carphone_path(), name="carphone")
        p.set_landmarks(m.id, 0, np.c_[np.linspace(40, 130, 68), np.linspace(30, 110, 68)])
    win = MainWindow()
    qtbot.addWidget(win)
    win.show()
    assert win.open_project(d)
    assert [win.tabs.tabText(i) for i in range(win.tabs.count())] == [
        "Annotate", "Model", "Track", "Codebook", "Synthesis", "Avatar", "Evaluate"]
    paths = win.screenshot(tmp_path / "shots")
    assert [p.name for p in paths] == ["annotate.png", "model.png", "track.png", "codebook.png",
                                       "synthesis.png", "avatar.png", "evaluate.png"]
    assert all(_non_blank(p) for p in paths)
    # the landmark overlay is drawn: yellow points over the frame in the annotate view
    shot = np.asarray(Image.open(paths[0]).convert("RGB")).astype(int)
    yellow = (shot[..., 0] > 200) & (shot[..., 1] > 150) & (shot[..., 2] < 80)
    assert yellow.sum() > 100
    win.close()


def test_screenshot_command_on_a_sample_folder(sample_dir, tmp_path):
    out = tmp_path / "shots"
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen"}
    res = subprocess.run([sys.executable, "-m", "workbench", "gui", str(sample_dir), "--screenshot",
                          str(out)], capture_output=True, text=True, timeout=180, env=env)
    assert res.returncode == 0, res.stderr
    names = sorted(p.name for p in out.glob("*.png"))
    assert names == ["annotate.png", "avatar.png", "codebook.png", "evaluate.png", "model.png",
                     "synthesis.png", "track.png"]
    assert all(_non_blank(p) for p in out.glob("*.png"))
    assert Project.is_project(sample_dir)  # imported in place on first open


def test_gui_refuses_a_missing_project(tmp_path):
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen"}
    res = subprocess.run([sys.executable, "-m", "workbench", "gui", str(tmp_path / "nope"),
                          "--no-create"], capture_output=True, text=True, timeout=60, env=env)
    assert res.returncode == 2 and "nope" in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "nope").exists()
