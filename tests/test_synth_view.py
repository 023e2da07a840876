"""The Synthesis view: typed text, real clicks and drags through qtbot, offscreen, on a small
sample project with its codebook and model."""
import csv
import shutil

import numpy as np
import pytest

pytest.importorskip("pytestqt")

from PySide6 import QtCore, QtGui, QtWidgets  # noqa: E402

from core.media import VideoReader, probe, read_audio  # noqa: E402
from core.model import load_model  # noqa: E402
from core.speech import festival_available  # noqa: E402
from core.store import Project  # noqa: E402
from core.synthesis import render_frames  # noqa: E402
from core.synthesis import Codebook, build_codebook, reweight_codebook  # noqa: E402
from workbench.session import Session  # noqa: E402
from workbench.views.synthesis import SynthView  # noqa: E402
from workbench.views.synthesis.loading import CODEBOOK_FILE, NO_PROJECT_TEXT  # noqa: E402

LEFT = QtCore.Qt.MouseButton.LeftButton
Key = QtCore.Qt.Key
pytestmark = pytest.mark.skipif(not festival_available(), reason="Festival is not installed")
TEXT = "Please bring me the blue mop."
WAIT_MS = 60000


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def proj(tmp_path_factory):
    """An 8-sentence sample (one held out) with codebook.npz and model.npz."""
    from core.sample import build_sample

    d = tmp_path_factory.mktemp("synthview") / "proj"
    build_sample(d, seed=0, limit=8, n_annotated=12, workers=2)
    build_codebook(d).save(d / CODEBOOK_FILE)          # also trains and saves model.npz
    return d


@pytest.fixture(scope="module")
def cb(proj):
    return Codebook.load(proj / CODEBOOK_FILE)


@pytest.fixture(scope="module")
def model(proj):
    return load_model(proj / "model.npz")


@pytest.fixture
def make_view(qtbot):
    made = []

    def make(directory=None):
        session = Session()
        view = SynthView(session)
        qtbot.addWidget(view)
        view.resize(1300, 850)
        view.show()
        qtbot.waitExposed(view)
        if directory is not None:
            session.open_project(Project.create_from_sample(directory))
        made.append((view, session))
        return view

    yield make
    for view, session in made:
        view.shutdown()
        if session.project is not None:
            session.project.close()


@pytest.fixture
def view(make_view, proj):
    return make_view(proj)


def _synthesise(qtbot, view, text=None):
    """Type ``text`` (if given) and click Synthesise; wait for the utterance."""
    if text is not None:
        view.input_panel.setCurrentIndex(0)
        view.text_edit.clear()
        qtbot.keyClicks(view.text_edit, text)
    with qtbot.waitSignal(view.synthesisFinished, timeout=WAIT_MS) as sig:
        qtbot.mouseClick(view.synth_button, LEFT)
    qtbot.waitUntil(lambda: not view.is_busy(), timeout=5000)
    return sig.args[0]


def _drag_slider(qtbot, slider, fraction):
    opt = QtWidgets.QStyleOptionSlider()
    slider.initStyleOption(opt)
    handle = slider.style().subControlRect(QtWidgets.QStyle.ComplexControl.CC_Slider, opt,
                                           QtWidgets.QStyle.SubControl.SC_SliderHandle, slider)
    start = handle.center()
    end = QtCore.QPoint(int(start.x() + fraction * (slider.width() - 2 * start.x())), start.y())
    qtbot.mousePress(slider, LEFT, pos=start)
    for f in np.linspace(0, 1, 6)[1:]:
        p = QtCore.QPointF(start.x() + f * (end.x() - start.x()), start.y())
        ev = QtGui.QMouseEvent(QtCore.QEvent.Type.MouseMove, p, slider.mapToGlobal(p), LEFT,
                               LEFT, QtCore.Qt.KeyboardModifier.NoModifier)
        QtWidgets.QApplication.sendEvent(slider, ev)
    qtbot.mouseRelease(slider, LEFT, pos=end)


def _shown(view):
    return np.asarray(view.preview.image_item.image)


# ----------------------------------------------------------------------------- synthesis
def test_typed_text_gives_frames_fig3_curves_and_units(qtbot, view, cb):
    assert view.codebook is not None and view.model is not None
    assert not view.export_mp4_button.isEnabled()
    utt = _synthesise(qtbot, view, TEXT)
    assert view.input_panel.request()["text"] == TEXT
    res = utt.result
    segs = res.segments
    n = round((segs[-1].end - segs[0].start) * res.fps)
    assert n > 20 and len(res) == n and len(utt.frames) == n
    assert utt.frames.shape[1:] == (256, 256, 3) and utt.frames.dtype == np.uint8
    assert utt.frames.max() > 100                                  # a face, not black
    assert utt.source == "festival" and utt.audio.exists()
    assert res.params.shape == (n, len(cb.scale))
    assert view.preview.slider.maximum() == n - 1
    np.testing.assert_array_equal(_shown(view), utt.frames[0])
    # Fig. 3: unsmoothed (dotted) and smoothed (dashed) curves with the result's data
    tp = view.trajectory
    x, y = tp.unsmoothed_curve.getData()
    np.testing.assert_array_equal(x, res.times)
    np.testing.assert_array_equal(y, res.unsmoothed[:, 0])
    x, y = tp.smoothed_curve.getData()
    np.testing.assert_array_equal(y, res.params[:, 0])
    assert not np.allclose(res.params[:, 0], res.unsmoothed[:, 0])   # GCV smoothed something
    assert not tp.original_curve.isVisible()                          # no original for text
    assert tp.unsmoothed_curve.opts["pen"].style() == QtCore.Qt.PenStyle.DotLine
    assert tp.smoothed_curve.opts["pen"].style() == QtCore.Qt.PenStyle.DashLine
    # the phone tier on the same time axis, and the joins
    assert tp.tier.interval_count() == len(segs)
    assert tp.tier_plot.getViewBox().linkedView(0) is tp.plot.getViewBox()
    assert len(res.joins) > 5
    np.testing.assert_allclose([ln.value() for ln in tp.join_lines], res.times[res.joins])
    # another parameter through the combo
    q1 = view.parameter_names().index("q1")
    tp.param_combo.setCurrentIndex(q1)
    assert view.parameter == q1 == cb.n_shape
    np.testing.assert_array_equal(tp.smoothed_curve.getData()[1], res.params[:, q1])
    # the units table: a row per target phone, the examples with their weights
    table = view.units_table
    assert table.rowCount() == len(res.choices) == len(segs)
    for r, ch in enumerate(res.choices):
        assert table.item(r, 1).text() == ch.target.lower()
        assert table.item(r, 3).text().startswith(ch.used.lower())
        ex = table.item(r, 4).text()
        assert 1 <= len(ch.examples) <= 5          # 5 paths, fewer if the codebook has fewer
        for e in ch.examples:
            assert e.sentence in ex and f"{e.weight:.2f}" in ex
    assert view.export_mp4_button.isEnabled()


def test_play_advances_the_frame_and_pause_stops_it(qtbot, view):
    utt = _synthesise(qtbot, view, TEXT)
    n = len(utt.result)
    if not view.playback.device:                       # this machine: no sound server
        assert "unavailable" in view.preview.audio_label.text()
    assert view.frame == 0 and view.preview.play_button.text() == "Play"
    qtbot.mouseClick(view.preview.play_button, LEFT)
    assert view.is_playing() and view.preview.play_button.text() == "Pause"
    qtbot.waitUntil(lambda: view.frame >= 5, timeout=3000)
    np.testing.assert_array_equal(_shown(view), utt.frames[view.frame])
    assert view.preview.slider.value() == view.frame
    qtbot.mouseClick(view.preview.play_button, LEFT)
    assert not view.is_playing()
    stopped = view.frame
    qtbot.wait(300)
    assert view.frame == stopped and view.preview.play_button.text() == "Play"
    # real time: about fps frames a second; and playing to the end stops on the last frame
    view.seek(n - 12)
    with qtbot.waitSignal(view.playingChanged, timeout=3000) as sig:
        view.play()
    assert sig.args == [True]
    with qtbot.waitSignal(view.playingChanged, timeout=3000) as sig:
        pass
    assert sig.args == [False] and view.frame == n - 1


def test_scrubbing_the_slider_shows_that_frame(qtbot, view, model):
    utt = _synthesise(qtbot, view, TEXT)
    res, slider = utt.result, view.preview.slider
    _drag_slider(qtbot, slider, 0.6)
    k = slider.value()
    assert 0.3 * len(res) < k < len(res) - 1
    assert view.frame == k
    np.testing.assert_array_equal(_shown(view), utt.frames[k])
    # the frame shown is the model's rendering of that frame's parameters
    again = next(render_frames(model, res.params[k:k + 1], n_shape=res.n_shape, pose=res.pose,
                               size=(256, 256)))
    assert np.abs(_shown(view).astype(int) - again.astype(int)).max() <= 1
    assert not np.array_equal(utt.frames[k], utt.frames[0])
    slider.setFocus()
    qtbot.keyClick(slider, Key.Key_End)
    assert view.frame == len(res) - 1
    np.testing.assert_array_equal(_shown(view), utt.frames[-1])
    qtbot.keyClick(slider, Key.Key_Left)
    assert view.frame == len(res) - 2
    # clicking a unit goes to its first frame
    r = len(res.choices) // 2
    table = view.units_table
    qtbot.mouseClick(table.viewport(), LEFT, pos=table.visualItemRect(table.item(r, 1)).center())
    assert view.frame == res.choices[r].frames[0]


def test_heldout_sentence_shows_the_original_beside_and_its_curve(qtbot, view, cb, proj):
    test = [s for s, sp in zip(cb.sentences, cb.splits) if sp == "test"]
    assert test == ["s051"]
    view.input_panel.set_mode("heldout")
    assert view.input_panel.heldout_combo.currentData() == "s051"
    utt = _synthesise(qtbot, view)
    res = utt.result
    al = cb.alignments["s051"]
    assert [s.phone for s in res.segments] == [s.phone for s in al.phones]
    assert len(res) == round((al.phones[-1].end - al.phones[0].start) * res.fps)
    assert all(e.sentence != "s051" for ch in res.choices for e in ch.examples)
    assert view.preview.original_pane.isVisible()
    assert "s051" in view.preview.original_pane.title.text
    video = proj / "talker" / "s051.mp4"
    view.seek(20)
    with VideoReader(video) as reader:
        np.testing.assert_array_equal(np.asarray(view.preview.original_item.image),
                                      reader.frame(20))
    np.testing.assert_array_equal(_shown(view), utt.frames[20])
    # its own audio, and its own trajectory as the original curve of Fig. 3
    samples, rate = read_audio(utt.audio)
    assert abs(len(samples) / rate - read_audio(video)[0].size / rate) < 0.01
    tp = view.trajectory
    assert tp.original_curve.isVisible()
    m = view.parameter_names().index("p2")
    tp.param_combo.setCurrentIndex(m)
    x, y = tp.original_curve.getData()
    np.testing.assert_allclose(y, cb.trajectories["s051"](res.times)[:, m])
    np.testing.assert_array_equal(tp.smoothed_curve.getData()[1], res.params[:, m])
    # back to typed text: the original pane goes away
    _synthesise(qtbot, view, TEXT)
    assert not view.preview.original_pane.isVisible()
    assert not view.trajectory.original_curve.isVisible()


def test_export_mp4_png_and_csv(qtbot, view, tmp_path):
    utt = _synthesise(qtbot, view, TEXT)
    n = len(utt.result)
    out = tmp_path / "out.mp4"
    with qtbot.waitSignal(view.exportFinished, timeout=WAIT_MS) as sig:
        assert view.export_mp4(out) is not None
    assert sig.args == ["mp4", str(out)]
    info = probe(out)
    assert info.n_frames == n and info.has_audio and info.audio_codec == "aac"
    assert info.video_codec == "h264" and (info.height, info.width) == (256, 256)
    assert abs(info.audio_duration - read_audio(utt.audio)[0].size / 16000) < 0.1
    qtbot.waitUntil(lambda: not view.is_busy(), timeout=5000)
    with qtbot.waitSignal(view.exportFinished, timeout=WAIT_MS):
        view.export_png(tmp_path / "png")
    pngs = sorted((tmp_path / "png").glob("*.png"))
    assert len(pngs) == n
    q = QtGui.QImage(str(pngs[3])).convertToFormat(QtGui.QImage.Format.Format_RGB888)
    img = np.frombuffer(q.constBits(), np.uint8, q.height() * q.bytesPerLine()).reshape(
        q.height(), q.bytesPerLine())[:, :3 * q.width()].reshape(q.height(), q.width(), 3)
    np.testing.assert_array_equal(img, utt.frames[3])
    qtbot.waitUntil(lambda: not view.is_busy(), timeout=5000)
    with qtbot.waitSignal(view.exportFinished, timeout=WAIT_MS):
        view.export_csv(tmp_path / "traj.csv")
    rows = list(csv.reader(open(tmp_path / "traj.csv")))
    assert rows[0][:3] == ["frame", "time", "p1"] and len(rows) == n + 1
    np.testing.assert_allclose([float(v) for v in rows[5][2:]], utt.result.params[4], rtol=1e-6)


# ----------------------------------------------------------------------------- settings
def test_settings_n_context_smoothing_and_gamma(qtbot, view, cb):
    assert view.method_picker.choice() == ("unit", "search")     # the default synthesiser
    sp = view.settings_panel
    assert (sp.n_spin.value(), sp.c_spin.value()) == (5, 2)      # 5 paths, 2 phones of context
    view.method_picker.set_choice("unit", "paper")               # Eq. 5's weights follow gamma
    assert (sp.n_spin.value(), sp.c_spin.value(), sp.smoothing()) == (3, 1, "gcv")
    assert sp.gamma_spin.value() == pytest.approx(cb.gamma, abs=1e-4)
    base = _synthesise(qtbot, view, TEXT).result
    assert base.settings["n_best"] == 3 and base.lam is not None
    sp.n_spin.setValue(1)
    sp.c_spin.setValue(2)
    sp.smooth_combo.setCurrentIndex(sp.smooth_combo.findData("off"))
    sp.gamma_spin.setValue(4 * cb.gamma)
    res = _synthesise(qtbot, view).result
    assert res.settings["n_best"] == 1 and res.settings["context"] == 2
    assert all(len(ch.examples) == 1 for ch in res.choices)
    np.testing.assert_array_equal(res.params, res.unsmoothed)       # smoothing off
    assert res.lam is None and view.utterance.gamma == pytest.approx(4 * cb.gamma, rel=1e-3)
    # gamma re-weights S: S' = S ** (gamma / gamma_cb) = exp(-gamma D)
    s4 = reweight_codebook(cb, 4 * cb.gamma)
    np.testing.assert_allclose(s4.S, cb.S ** 4)
    np.testing.assert_allclose(s4.S, np.exp(-4 * cb.gamma * cb.D), atol=1e-12)
    assert reweight_codebook(cb, cb.gamma) is cb
    # a fixed smoothing weight, N = 3 and the sharper gamma: the blend weights change
    sp.n_spin.setValue(3)
    sp.c_spin.setValue(1)
    sp.smooth_combo.setCurrentIndex(sp.smooth_combo.findData("weight"))
    assert sp.lam_spin.isEnabled()
    sp.lam_spin.setValue(50.0)
    res = _synthesise(qtbot, view).result
    np.testing.assert_allclose(res.lam, 50.0)
    w0 = np.concatenate([[e.weight for e in ch.examples] for ch in base.choices])
    w4 = np.concatenate([[e.weight for e in ch.examples] for ch in res.choices])
    assert w0.shape == w4.shape and not np.allclose(w0, w4)


# ----------------------------------------------------------------------------- other inputs
def test_phone_file_and_audio_with_transcript(qtbot, view, proj, cb):
    ip = view.input_panel
    ip.set_mode("phones")
    ip.phones_edit.setText(str(proj / "talker" / "s002.lab"))
    res = _synthesise(qtbot, view).result
    assert view.utterance.source == "phone file" and view.utterance.audio is None
    assert "No soundtrack" in view.preview.audio_label.text()
    assert [s.phone for s in res.segments] == [s.phone for s in cb.alignments["s002"].phones]
    # the Festival wav of a typed sentence, forced-aligned with its transcript
    wav = shutil.copy(_synthesise(qtbot, view, TEXT).audio, proj.parent / "speech.wav")
    ip.set_mode("audio")
    ip.audio_edit.setText(str(wav))
    qtbot.keyClicks(ip.transcript_edit, TEXT)
    utt = _synthesise(qtbot, view)
    assert utt.source == "forced alignment"
    words = [s.phone for s in utt.result.segments if s.phone != "SIL"]
    assert words[:3] == ["P", "L", "IY"]


# ----------------------------------------------------------------------------- errors
def test_unknown_word_is_a_message_not_a_crash(qtbot, view):
    assert not view.message.isVisible()
    view.input_panel.setCurrentIndex(0)
    qtbot.keyClicks(view.text_edit, "Please bring the xqzzt")
    with qtbot.waitSignal(view.synthesisFailed, timeout=WAIT_MS) as sig:
        qtbot.mouseClick(view.synth_button, LEFT)
    assert "xqzzt" in sig.args[0]
    qtbot.waitUntil(lambda: not view.is_busy(), timeout=5000)
    assert view.message.isVisible() and "xqzzt" in view.message.text()
    assert view.utterance is None and view.synth_button.isEnabled()
    # allowing letter-to-sound guesses, the same text synthesises
    view.input_panel.lts_check.setChecked(True)
    utt = _synthesise(qtbot, view)
    assert len(utt.frames) == len(utt.result) and not view.message.isVisible()
    # an empty text is a message too
    view.text_edit.clear()
    with qtbot.waitSignal(view.synthesisFailed, timeout=WAIT_MS):
        qtbot.mouseClick(view.synth_button, LEFT)
    assert "type a sentence" in view.message.text()


def test_festival_missing_is_a_message(qtbot, view, monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))            # no festival on PATH
    qtbot.keyClicks(view.text_edit, TEXT)
    with qtbot.waitSignal(view.synthesisFailed, timeout=WAIT_MS) as sig:
        qtbot.mouseClick(view.synth_button, LEFT)
    qtbot.waitUntil(lambda: not view.is_busy(), timeout=5000)
    assert "festival" in sig.args[0].lower() and "apt-get install" in view.message.text()
    assert view.utterance is None and view.synth_button.isEnabled()


def test_cancel_leaves_the_previous_utterance(qtbot, view):
    first = _synthesise(qtbot, view, TEXT)
    view.text_edit.setText("The treasure map was hidden beneath a loose board.")
    with qtbot.waitSignal(view.synthesisCancelled, timeout=WAIT_MS):
        qtbot.mouseClick(view.synth_button, LEFT)
        qtbot.mouseClick(view.job_bar.cancel_button, LEFT)
    qtbot.waitUntil(lambda: not view.is_busy(), timeout=5000)
    assert view.utterance is first and "cancelled" in view.status_label.text()


def test_missing_codebook_or_project_is_a_message(qtbot, make_view, proj, tmp_path):
    view = make_view()
    assert view.message.text() == NO_PROJECT_TEXT and not view.synth_button.isEnabled()
    bare = tmp_path / "bare"
    shutil.copytree(proj, bare, ignore=shutil.ignore_patterns(CODEBOOK_FILE, "project.sqlite*"))
    assert view.load(bare) is False
    assert "No synthesis codebook" in view.message.text() and view.message.isVisible()
    assert not view.synth_button.isEnabled() and view.synthesise() is False
    shutil.copy(proj / CODEBOOK_FILE, bare / CODEBOOK_FILE)       # built meanwhile
    assert view.load(bare)
    assert view.codebook is not None and view.synth_button.isEnabled()
    assert not view.message.isVisible()
    (bare / "model.npz").unlink()
    assert view.load(bare) is False
    assert "No face model matches the codebook" in view.message.text()
    (bare / CODEBOOK_FILE).write_bytes(b"not a codebook")
    assert view.load(bare) is False and "Cannot read the codebook" in view.message.text()
