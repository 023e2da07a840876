"""Issue 24 in the Synthesis view and on the command line, on a copy of the sample project:
the Audio tab takes a file without its words (the acoustic predictor, trained from the tab in
the background, or the phones pocketsphinx hears), the Live tab, and ``workbench acoustic`` +
``workbench synth --audio`` end to end."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pytestqt")

from PySide6 import QtCore  # noqa: E402

LEFT = QtCore.Qt.MouseButton.LeftButton
WAIT_MS = 180000
SHOTS = Path(os.environ.get("TFW_SCREENSHOTS", "")) if os.environ.get("TFW_SCREENSHOTS") \
    else None


def _copy(sample_store, dest: Path) -> Path:
    shutil.copytree(sample_store, dest, ignore=shutil.ignore_patterns("viewing"))
    (dest / "acoustic.npz").unlink(missing_ok=True)
    return dest


def _speech(project: Path, sid: str = "s051") -> Path:
    from core.synthesis.sources import sentence_video

    path = sentence_video(project, sid)
    assert path is not None, f"no recording of {sid}"
    return Path(path)


def _shot(widget, name):
    if SHOTS is not None:
        SHOTS.mkdir(parents=True, exist_ok=True)
        widget.grab().save(str(SHOTS / name))


@pytest.fixture
def view(qtbot, sample_store, tmp_path):
    from core.store import Project
    from workbench.session import Session
    from workbench.views.synthesis import SynthView

    d = _copy(sample_store, tmp_path / "proj")
    session = Session()
    v = SynthView(session)
    qtbot.addWidget(v)
    v.resize(1300, 850)
    v.show()
    qtbot.waitExposed(v)
    session.open_project(Project.open(d))
    qtbot.waitUntil(lambda: v.codebook is not None and v.model is not None, timeout=30000)
    yield v
    v.shutdown()
    session.project.close()


def _synthesise(qtbot, view):
    with qtbot.waitSignal(view.synthesisFinished, timeout=WAIT_MS) as sig:
        qtbot.mouseClick(view.synth_button, LEFT)
    qtbot.waitUntil(lambda: not view.is_busy(), timeout=5000)
    return sig.args[0]


def test_audio_without_words_trains_the_acoustic_predictor_from_the_tab(qtbot, view):
    ip, msg = view.input_panel, view.message
    wav = _speech(view.directory)
    qtbot.mouseClick(ip.tabBar(), LEFT, pos=ip.tabBar().tabRect(2).center())
    assert ip.mode() == "audio" and ip.tabText(2) == "Audio"
    qtbot.keyClicks(ip.audio_edit, str(wav))
    assert ip.route_combo.isEnabled() and ip.route() == ("acoustic", None)   # the default
    assert ip.acoustic_state.text() == "no acoustic predictor"
    assert "Train acoustic predictor" in ip.acoustic_state.toolTip()
    # no predictor yet: Synthesise says so and how to get one
    with qtbot.waitSignal(view.synthesisFailed, timeout=WAIT_MS) as sig:
        qtbot.mouseClick(view.synth_button, LEFT)
    assert "acoustic predictor" in sig.args[0] and "Train" in sig.args[0]
    qtbot.waitUntil(lambda: not view.is_busy(), timeout=5000)
    assert "Train acoustic predictor" in msg.text() or "Train" in sig.args[0]
    # train it in the background from the tab
    qtbot.mouseClick(ip.train_acoustic_button, LEFT)
    assert view.is_busy() and view.run_bar.running_kind() == "acoustic"
    qtbot.waitUntil(lambda: not view.is_busy(), timeout=WAIT_MS)
    assert (view.directory / "acoustic.npz").exists()
    assert ip.acoustic is not None and "trained on" in ip.acoustic_state.text()
    assert ip.train_acoustic_button.text() == "Retrain acoustic predictor"
    utt = _synthesise(qtbot, view)
    _shot(view, "synth_audio_acoustic.png")
    from core.synthesis.acoustic import load_audio16k

    seconds = len(load_audio16k(str(wav))) / 16000
    assert utt.source == "acoustic predictor" and utt.result.settings["method"] == "acoustic"
    assert len(utt.frames) == int(seconds * 25) and utt.audio == wav
    assert np.std(utt.result.params[:, :view.codebook.n_shape], axis=0).max() > 0.01  # moves
    assert view.preview.slider.maximum() == len(utt.frames) - 1
    # a transcript turns the route off: forced alignment as before
    qtbot.keyClicks(ip.transcript_edit, "words")
    assert not ip.route_combo.isEnabled()
    # with the predictor, a held-out sentence's face is blended with its recorded sound
    ip.set_mode("heldout")
    utt = _synthesise(qtbot, view)
    w = ip.acoustic.info["sound"]
    assert utt.result.settings["sound"] == {"speech": w["speech"], "silence": w["silence"]}
    assert "blended with the recording's sound" in view.notes_label.text()


def test_audio_without_words_by_the_phones_heard(qtbot, view):
    ip = view.input_panel
    ip.set_mode("audio")
    ip.audio_edit.setText(str(_speech(view.directory)))
    ip.route_combo.setCurrentIndex(1)
    utt = _synthesise(qtbot, view)
    assert utt.source == "pocketsphinx phone decoding"
    assert len(utt.result.segments) >= 3 and utt.result.choices
    assert any(s.phone != "SIL" for s in utt.result.segments)


def test_the_live_tab_says_what_it_needs(qtbot, view, monkeypatch):
    from workbench.views.synthesis import live as live_mod

    tabs = view.any_speech.tabs
    assert [tabs.tabText(i) for i in range(tabs.count())] == ["Synthesise", "Live"]
    qtbot.mouseClick(tabs.tabBar(), LEFT, pos=tabs.tabBar().tabRect(1).center())
    panel = view.any_speech.live
    assert tabs.currentWidget() is panel and panel.isVisible()
    qtbot.mouseClick(panel.start_button, LEFT)        # no acoustic predictor in this copy
    assert not panel.start_button.isChecked() and panel.source is None
    assert "acoustic predictor" in panel.info.text() and "Train" in panel.info.text()
    _shot(view, "synth_live_tab.png")
    # with a predictor but no input device: that is said
    from core.synthesis.acoustic import train_project_acoustic

    train_project_acoustic(view.directory, max_epochs=3)
    monkeypatch.setattr(live_mod, "audio_inputs", lambda: ([], "no audio input device: none"))
    panel.refresh_devices()
    qtbot.mouseClick(tabs.tabBar(), LEFT, pos=tabs.tabBar().tabRect(0).center())
    qtbot.mouseClick(tabs.tabBar(), LEFT, pos=tabs.tabBar().tabRect(1).center())
    assert panel.predictor is not None
    qtbot.mouseClick(panel.start_button, LEFT)
    assert not panel.start_button.isChecked() and "no audio input device" in panel.info.text()


def test_workbench_acoustic_then_synth_audio_end_to_end(sample_store, tmp_path):
    from core.media import probe

    d = _copy(sample_store, tmp_path / "proj")
    wav = _speech(d)
    run = lambda *a: subprocess.run([sys.executable, "-m", "workbench", *a],  # noqa: E731
                                    capture_output=True, text=True, timeout=600)
    out = run("acoustic", str(d))
    assert out.returncode == 0, out.stderr[-2000:]
    assert (d / "acoustic.npz").exists() and not (sample_store / "acoustic.npz").exists()
    mp4 = tmp_path / "out.mp4"
    out = run("synth", str(d), "--audio", str(wav), "-o", str(mp4), "--json")
    assert out.returncode == 0, out.stderr[-2000:]
    info = probe(mp4)
    from core.synthesis.acoustic import load_audio16k

    seconds = len(load_audio16k(str(wav))) / 16000
    assert info.has_audio and abs(info.n_frames - int(seconds * 25)) <= 1
    try:
        summary = json.loads(out.stdout)
        assert summary["source"] == "acoustic predictor"
        # drawn as every route draws: the mouth renderer in the talker's video, else the face
        assert summary["renderer"] == ("whole-face" if summary["composited_into"] == "black"
                                       else "mouth")
    except json.JSONDecodeError:
        assert "acoustic" in out.stdout
