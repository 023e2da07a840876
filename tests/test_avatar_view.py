"""The Avatar view through qtbot, offscreen: it plays an utterance, turns the head with a
drag and the sliders, switches the wireframe, and exports an mp4 with audio."""
import numpy as np
import pytest

pytest.importorskip("pytestqt")

from PySide6 import QtCore  # noqa: E402

from core.avatar.video import AvatarUtterance  # noqa: E402
from core.media import probe, write_wav  # noqa: E402
from core.model import FaceModel  # noqa: E402
from core.sample import astronaut_face, perturbed_set  # noqa: E402
from workbench.session import Session  # noqa: E402
from workbench.views.avatar import AvatarView  # noqa: E402
from workbench.views.avatar.export import resolve_yaw_path  # noqa: E402

LEFT = QtCore.Qt.MouseButton.LeftButton


@pytest.fixture(scope="module")
def model():
    image, shape, scheme = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=24, seed=5)
    return FaceModel.train(images, shapes, scheme=scheme, max_appearance_modes=8)


@pytest.fixture
def utterance(model, tmp_path):
    rng = np.random.default_rng(3)
    sd = np.sqrt(np.r_[model.shape.pca.eigenvalues, model.appearance.pca.eigenvalues])
    n = 12
    t = np.linspace(0, 1, n)[:, None]
    params = np.sin(2 * np.pi * t * rng.uniform(0.5, 2, len(sd))) * sd * 2   # a mouth moving
    wav = tmp_path / "u.wav"
    write_wav(wav, (0.1 * np.sin(np.arange(int(16000 * n / 25)) / 7)).astype(np.float32), 16000)
    return AvatarUtterance(params, np.arange(n) / 25.0, 25.0, wav, model, "test", "test",
                           tmp_path)


@pytest.fixture
def view(qtbot, model):
    v = AvatarView(Session(), audio=False)
    qtbot.addWidget(v)
    v.resize(1100, 700)
    v.show()
    qtbot.waitExposed(v)
    assert v.set_talker(model)
    yield v
    v.shutdown()


def test_view_plays_turns_and_switches(qtbot, view, utterance):
    first = view.image.copy()
    assert (first.sum(axis=2) > 30).mean() > 0.2                 # the mean face is drawn
    view.set_utterance(utterance)
    seen = []
    view.frameShown.connect(seen.append)
    qtbot.mouseClick(view.play_button, LEFT)
    qtbot.waitUntil(lambda: bool(seen) and seen[-1] == len(utterance.params) - 1,
                    timeout=10000)
    assert len(set(seen)) > 3                                    # it played through frames
    last = view.image.copy()
    view.slider.setValue(0)
    assert np.abs(view.image.astype(int) - last).mean() > 0.5    # the mouth moved
    # a drag to the right turns the face: yaw goes up, the picture changes
    c = view.canvas
    before = view.image.copy()
    p0 = QtCore.QPoint(c.width() // 2, c.height() // 2)
    qtbot.mousePress(c, LEFT, pos=p0)
    for k in range(1, 6):
        qtbot.mouseMove(c, p0 + QtCore.QPoint(10 * k, 0))
    qtbot.mouseRelease(c, LEFT, pos=p0 + QtCore.QPoint(50, 0))
    assert view.pose_panel.sliders["yaw"].value() >= 20
    assert np.abs(view.image.astype(int) - before).mean() > 2
    view.pose_panel.sliders["pitch"].setValue(15)
    assert view._pose[1] == 15
    # the x slider moves the head to the right on screen, the Front button brings it back
    def centre_x(img):
        face = img.astype(int).sum(-1) > 30
        return np.nonzero(face)[1].mean()
    x0 = centre_x(view.image)
    view.pose_panel.shift_sliders["x"].setValue(60)
    assert view._shift == (60.0, 0.0, 0.0) and centre_x(view.image) > x0 + 20
    qtbot.mouseClick(view.pose_panel.reset_button, LEFT)
    assert view._shift == (0.0, 0.0, 0.0) and view._pose == (0.0, 0.0, 0.0)
    view.pose_panel.sliders["pitch"].setValue(15)
    # wireframe and constrained vertices switch on drawn pixels
    plain = view.image.copy()
    view.display.wireframe.setChecked(True)
    green = (view.image[..., 1] > 200) & (view.image[..., 0] < 80)
    assert green.mean() > 0.01 and not ((plain[..., 1] > 200) & (plain[..., 0] < 80)).any()
    view.display.textured.setChecked(False)
    view.display.points.setChecked(True)
    red = (view.image[..., 0] > 200) & (view.image[..., 1] < 80)
    assert red.sum() > 100
    view.display.camera.setCurrentText("orthographic")
    assert view.avatar.camera.kind == "orthographic"


def test_view_exports_an_mp4_along_a_yaw_path(qtbot, view, utterance, tmp_path):
    view.set_utterance(utterance)
    out = tmp_path / "avatar.mp4"
    view.ask_export_path = lambda: out
    view.export_panel.yaw_path.setText("0:-30,END:30")
    with qtbot.waitSignal(view.exportFinished, timeout=30000) as sig:
        qtbot.mouseClick(view.export_panel.button, LEFT)
    assert sig.args == [str(out)]
    info = probe(out)
    assert info.n_frames == len(utterance.params) and info.has_audio
    assert (info.width, info.height) == (512, 512)
    assert resolve_yaw_path("0:-30,END:30", 2.5) == "0:-30,2.500:30"
    # a bad path is a message, not a traceback
    view.export_panel.yaw_path.setText("left")
    with qtbot.waitSignal(view.failed, timeout=5000):
        qtbot.mouseClick(view.export_panel.button, LEFT)
    assert "seconds:degrees" in view.message.text()


def test_correspondence_editor_pairs_by_clicks_with_undo_check_and_save(qtbot, view, tmp_path):
    from core.avatar import load_correspondence

    ed = view.editor
    view.tabs.setCurrentWidget(ed)
    qtbot.waitExposed(ed.canvas)
    av = view.avatar
    orig = ed.corr.vertices.copy()
    xy = av.camera.project(av.mesh.rest)
    # choose landmark 48 (right mouth corner) and click on a free vertex beside it
    ed.points.setCurrentRow(48)
    free = [v for v in np.argsort(np.hypot(*(xy - xy[orig[48]]).T)) if v not in set(orig)][0]
    r = ed.canvas.image_rect()
    s = r.width() / ed.image.shape[1]
    pos = QtCore.QPoint(int(r.x() + (xy[free, 0] + 0.5) * s), int(r.y() + (xy[free, 1] + 0.5) * s))
    qtbot.mouseClick(ed.canvas, LEFT, pos=pos)
    assert ed.corr.vertices[48] == free
    mirror = av.mesh.mesh.mirror_index()[free]
    assert ed.corr.vertices[54] == mirror                       # the mirror corner followed
    assert "vertex" in ed.points.item(48).text() and str(free) in ed.points.item(48).text()
    qtbot.mouseClick(ed.buttons["Check"], LEFT)
    assert "Check passed" in ed.status.text()
    qtbot.mouseClick(ed.buttons["Undo"], LEFT)
    assert np.array_equal(ed.corr.vertices, orig)
    qtbot.mouseClick(ed.buttons["Redo"], LEFT)
    assert ed.corr.vertices[48] == free
    # a vertex already used elsewhere fails the check, with the points named
    ed.mirror.setChecked(False)
    ed.points.setCurrentRow(49)
    v = orig[50]
    pos = QtCore.QPoint(int(r.x() + (xy[v, 0] + 0.5) * s), int(r.y() + (xy[v, 1] + 0.5) * s))
    qtbot.mouseClick(ed.canvas, LEFT, pos=pos)
    qtbot.mouseClick(ed.buttons["Check"], LEFT)
    assert "several points" in ed.status.text()
    qtbot.mouseClick(ed.buttons["Undo"], LEFT)
    # save, then apply: the avatar is rebuilt on the edited pairs
    out = tmp_path / "mine.json"
    ed.ask_save = lambda: out
    qtbot.mouseClick(ed.buttons["Save..."], LEFT)
    assert load_correspondence(out).vertices[48] == free
    with qtbot.waitSignal(view.talkerReady, timeout=5000):
        qtbot.mouseClick(ed.buttons["Apply"], LEFT)
    assert view.avatar.mesh.constrained[48] == free


def test_view_on_a_project_without_codebook_plays_a_tracked_original(qtbot, model, tmp_path):
    from core.media import write_video
    from core.store import Project

    image, shape, _ = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=6, seed=9)
    clip = tmp_path / "clip.mp4"
    write_video(clip, images, 25.0, crf=12)
    with Project.create(tmp_path / "proj") as p:
        p.add_video(clip, "clip")
        for i in range(6):
            p.set_landmarks("clip", i, shapes[i], provenance="predicted")
        p.add_model(model, "astronaut")
    session = Session()
    v = AvatarView(session, audio=False)
    qtbot.addWidget(v)
    v.show()
    try:
        with qtbot.waitSignal(v.talkerReady, timeout=20000):
            session.open_project(Project.open(tmp_path / "proj"))
        assert "posable but silent" in v.message.text() and "codebook" in v.message.text()
        assert not v.speak_panel.speak_button.isEnabled()          # no codebook: cannot speak
        assert v.speak_panel.media.currentText() == "clip"
        with qtbot.waitSignal(v.utteranceReady, timeout=20000) as sig:
            qtbot.mouseClick(v.speak_panel.media_button, LEFT)
        utt = sig.args[0]
        assert len(utt.params) == 6 and utt.source == "tracked original"
        assert v.play_button.isEnabled() and v.slider.maximum() == 5
    finally:
        v.shutdown()
        session.project.close()
