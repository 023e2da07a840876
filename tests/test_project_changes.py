"""Views notice new data (issue 25, point 4): the store says what changed
(:mod:`core.store.changes`), the session polls it each second and emits one
``dataChanged(kinds)``; after Build the Synthesis and Evaluate views know the codebook and the
Avatar's Speak enables, without a Reload button (there is none) or a restart; a face added by
``workbench face add`` in another process reaches the Face selector, and so does one made with
the Synthesis view's Add face... dialog."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PySide6 import QtCore, QtWidgets

from core.store import Project
from core.store.changes import ChangeWatcher
from core.store.viewing_tests import StimulusRow

ROOT = Path(__file__).resolve().parents[1]
CARPHONE_PTS = ROOT / "sample_data" / "carphone" / "frame_0000.pts"
LEFT = QtCore.Qt.MouseButton.LeftButton


def test_the_watcher_says_what_changed_whoever_wrote_it(tmp_path):
    d = tmp_path / "p"
    with Project.create(d) as mine, Project.open(d) as other:
        w = ChangeWatcher(mine)
        assert w.poll() == frozenset()
        other.add_media_record("a", kind="video", path=d / "a.mp4", n_frames=5)
        assert w.poll() == {"media"}                       # another connection's commit
        assert w.poll() == frozenset()                     # said once
        other.set_media_attributes("a", split="test")      # no count changes: still seen
        assert w.poll() == {"media"}
        mine.set_landmarks("a", 2, np.zeros((68, 2)) + 1.0)
        assert w.poll() == {"landmarks"}                   # this connection's own commit
        (d / "codebook.npz").write_bytes(b"x")             # the codebook is a file
        assert w.poll() == {"codebook"}
        (d / "acoustic.npz").write_bytes(b"y")             # a predictor: not the codebook
        assert w.poll() == {"predictors"}
        (d / "predictor.npz").write_bytes(b"z")
        assert w.poll() == {"predictors"}
        other.add_face("f", {"mean": np.zeros(3)})
        other.add_viewing_test("t", "dscqs", {"design": {}},
                               [StimulusRow("v01", "smoothed", "s1", "viewing/t/v01.mp4")])
        assert w.poll() == {"faces", "viewing_tests"}
        other.set_stimulus_rendered("t", "v01", "0" * 64)    # a render job's progress
        assert w.poll() == {"viewing_tests"}
        other.rename_media("a", "b")
        assert w.poll() == {"media"}
    assert w.poll() == frozenset()                         # closed: quiet, no error


@pytest.fixture
def fresh(sample_store, tmp_path):
    """A copy of the sample project without its codebook (as before the first Build)."""
    d = tmp_path / "proj"
    shutil.copytree(sample_store, d, ignore=shutil.ignore_patterns("codebook.npz",
                                                                   "project.sqlite-*"))
    return d


def _no_reload_button(win):
    return not [b for b in win.findChildren(QtWidgets.QPushButton) if "Reload" in b.text()]


def test_after_build_every_view_knows_the_codebook(qtbot, open_window, fresh):
    win = open_window(fresh, (1200, 800))
    assert _no_reload_button(win)
    synth, ev, av, cbv = (win.views[n] for n in ("Synthesis", "Evaluate", "Avatar", "Codebook"))
    assert synth.codebook is None and "No synthesis codebook" in synth.message.text()
    assert ev.codebook is None and not ev.form.create_button.isEnabled()
    qtbot.waitUntil(lambda: not av._loading, timeout=20000)
    assert not av.speak_panel.speak_button.isEnabled()
    kinds = []
    win.session.dataChanged.connect(kinds.append)
    win.show_view("Codebook")
    with qtbot.waitSignal(cbv.buildFinished, timeout=180000):
        qtbot.mouseClick(cbv.build_button, LEFT)
    assert any("codebook" in k for k in kinds)
    # at once (Build asks the session to look), no Reload
    assert synth.codebook is not None and synth.synth_button.isEnabled()
    assert not synth.message.isVisible()
    assert ev.codebook is not None and ev.form.create_button.isEnabled()
    qtbot.waitUntil(lambda: av.speak_panel.speak_button.isEnabled(), timeout=30000)
    win.show_view("Synthesis")
    QtWidgets.QApplication.processEvents()
    win.grab().save(str(fresh.parent / "synthesis_after_build.png"))


def _carphone_image(tmp_path) -> Path:
    from PIL import Image

    from core.media import VideoReader
    from core.sample import carphone_path

    with VideoReader(carphone_path()) as r:
        frame = r.frame(0)
    out = tmp_path / "person.png"
    Image.fromarray(frame).save(out)
    return out


def test_a_face_added_from_the_command_line_reaches_the_face_selector(qtbot, open_window,
                                                                      sample_store, tmp_path):
    d = tmp_path / "proj"
    shutil.copytree(sample_store, d, ignore=shutil.ignore_patterns("project.sqlite-*"))
    win = open_window(d)
    synth = win.views["Synthesis"]
    combo = synth.face_picker.combo
    assert combo.findData("carphone") < 0
    image = _carphone_image(tmp_path)
    r = subprocess.run([sys.executable, "-m", "workbench", "face", "add", str(d), "carphone",
                        str(image), "--landmarks", str(CARPHONE_PTS), "-q"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    # the window polls each second: the new face appears without Reload or restart
    qtbot.waitUntil(lambda: combo.findData("carphone") >= 0, timeout=5000)
    assert combo.isEnabled()


def test_the_add_face_dialog_makes_a_face_in_the_background(qtbot, open_window, sample_store,
                                                           tmp_path, monkeypatch):
    from core.shape import proposals_available

    if not proposals_available()[0]:
        pytest.skip(proposals_available()[1])
    d = tmp_path / "proj"
    shutil.copytree(sample_store, d, ignore=shutil.ignore_patterns("project.sqlite-*"))
    win = open_window(d)
    win.show_view("Synthesis")
    synth = win.views["Synthesis"]
    image = _carphone_image(tmp_path)
    assert synth.face_picker.add_button.isEnabled()
    qtbot.mouseClick(synth.face_picker.add_button, LEFT)
    dlg = synth.faces.dialog
    assert dlg.isVisible() and not dlg.add_button.isEnabled()
    monkeypatch.setattr(QtWidgets.QFileDialog, "getOpenFileName",
                        staticmethod(lambda *a, **k: (str(image), "")))
    qtbot.mouseClick(dlg.browse_button, LEFT)                  # the file chooser
    assert dlg.name_edit.text() == "person" and dlg.add_button.isEnabled()
    dlg.name_edit.setText("anna")
    with qtbot.waitSignal(dlg.added, timeout=120000) as sig:
        qtbot.mouseClick(dlg.add_button, LEFT)
        assert not dlg.add_button.isEnabled()                 # busy: progress, Cancel
        assert dlg.job_bar.cancel_button.isEnabled()
    assert sig.args == ["anna"] and "Added the face anna" in dlg.message.text()
    assert synth.face_picker.combo.findData("anna") >= 0
    dlg.grab().save(str(tmp_path / "add_face.png"))
    qtbot.waitUntil(lambda: dlg.job is None, timeout=5000)
    # a second face of the same name is refused, in words
    with qtbot.waitSignal(dlg.failed, timeout=60000) as sig:
        qtbot.mouseClick(dlg.add_button, LEFT)
    assert "already exists" in sig.args[0]
    dlg.close()


def test_a_model_trained_elsewhere_becomes_current(qtbot, open_window, sample_store, tmp_path):
    d = tmp_path / "proj"
    shutil.copytree(sample_store, d, ignore=shutil.ignore_patterns("project.sqlite-*"))
    win = open_window(d)
    s = win.session
    before = s.model_row
    seen = []
    s.modelChanged.connect(seen.append)
    with Project.open(d) as other:                   # as `workbench train` would, elsewhere
        from core.model.face_model import load_model

        row = other.add_model(load_model(d / "model.npz"), "retrained-elsewhere")
    qtbot.waitUntil(lambda: s.model_row is not None and s.model_row.id == row.id, timeout=5000)
    assert seen and s.model is not None and (before is None or before.id != row.id)


def test_a_predictor_trained_elsewhere_is_used_and_the_utterance_stays(qtbot, open_window,
                                                                       sample_store, tmp_path):
    d = tmp_path / "proj"
    shutil.copytree(sample_store, d, ignore=shutil.ignore_patterns("project.sqlite-*",
                                                                   "acoustic.npz"))
    win = open_window(d)
    win.show_view("Synthesis")
    synth = win.views["Synthesis"]
    ip = synth.input_panel
    assert synth.any_speech.predictor is None
    ip.set_mode("heldout")
    with qtbot.waitSignal(synth.synthesisFinished, timeout=120000):
        qtbot.mouseClick(synth.synth_button, LEFT)
    shown = synth.utterance
    assert shown is not None
    r = subprocess.run([sys.executable, "-m", "workbench", "acoustic", str(d), "--epochs", "2",
                        "-q"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    # the window polls each second: the predictor is read, no Reload, nothing dropped
    qtbot.waitUntil(lambda: synth.any_speech.predictor is not None, timeout=5000)
    assert synth.utterance is shown and synth.any_speech.why is None
    assert synth.any_speech.live.predictor is synth.any_speech.predictor
