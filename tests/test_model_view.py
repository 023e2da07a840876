"""The Model view (mode browser): real key and mouse events through qtbot, offscreen."""
import time
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

pytest.importorskip("pytestqt")

from PySide6 import QtCore, QtGui, QtWidgets  # noqa: E402

from core.model import FaceModel  # noqa: E402
from core.sample import astronaut_face, perturbed_set  # noqa: E402
from workbench.session import Session  # noqa: E402
from workbench.views.model import ModelView  # noqa: E402
from workbench.views.model.mode_column import STEPS_PER_SD  # noqa: E402
from workbench.views.model.view import NO_MODEL_TEXT  # noqa: E402

Key = QtCore.Qt.Key
LEFT = QtCore.Qt.MouseButton.LeftButton


@pytest.fixture(scope="module")
def data():
    image, shape, scheme = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=20, seed=0)
    return images, shapes, scheme


@pytest.fixture(scope="module")
def model(data):
    images, shapes, scheme = data
    return FaceModel.train(images, shapes, scheme=scheme)


def _make_view(qtbot, session, **kw):
    view = ModelView(session, **kw)
    view.train_panel.show_dialogs = False
    qtbot.addWidget(view)
    view.resize(1150, 760)
    view.show()
    qtbot.waitExposed(view)
    return view


@pytest.fixture
def view(qtbot, model):
    session = Session()
    session.set_model(model)
    v = _make_view(qtbot, session)
    yield v
    v.shutdown()


def _mean(view, model):
    return model.render(view.display_pose, out_shape=view.out_shape)


def _mouth_box(view, model):
    lm = model.landmarks(view.display_pose)[48:68]  # iBUG outer + inner lips
    (x0, y0), (x1, y1) = np.floor(lm.min(0)).astype(int) - 3, np.ceil(lm.max(0)).astype(int) + 4
    return slice(y0, y1), slice(x0, x1)


def _shown(view):
    return np.asarray(view.image_item.image).copy()


def _overlay(view):
    x, y = view.points.getData()
    return np.c_[x, y].copy()


def _press(qtbot, widget, key, n=1):
    widget.setFocus()
    for _ in range(n):
        qtbot.keyClick(widget, key)


def test_shape_slider_moves_the_mouth_and_returns_to_the_mean(qtbot, view, model):
    mean = _mean(view, model)
    np.testing.assert_array_equal(_shown(view), mean)
    slider, label = view.shape_column.sliders[0], view.shape_column.labels[0]
    overlay0 = _overlay(view)
    _press(qtbot, slider, Key.Key_PageUp, 3)
    assert slider.value() == 3 * STEPS_PER_SD // 2
    assert label.text() == "+1.50 sd"
    np.testing.assert_allclose(view.parameters()[0][0], 1.5)
    img = _shown(view).astype(int)
    rows, cols = _mouth_box(view, model)
    diff = np.abs(img - mean.astype(int))
    inside = diff[rows, cols].mean()
    outside = (diff.sum() - diff[rows, cols].sum()) / (diff.size - diff[rows, cols].size)
    assert inside > 5 and inside > 2 * outside, (inside, outside)
    assert np.abs(_overlay(view) - overlay0).max() > 1.0      # the landmarks moved too
    _press(qtbot, slider, Key.Key_PageDown, 3)
    assert slider.value() == 0 and label.text() == "+0.00 sd"
    np.testing.assert_array_equal(_shown(view), mean)
    np.testing.assert_allclose(_overlay(view), overlay0)


def test_mouse_drag_on_a_slider_handle(qtbot, view, model):
    slider = view.shape_column.sliders[1]
    view.shape_column.ensureWidgetVisible(slider)
    opt = QtWidgets.QStyleOptionSlider()
    slider.initStyleOption(opt)
    handle = slider.style().subControlRect(QtWidgets.QStyle.ComplexControl.CC_Slider, opt,
                                           QtWidgets.QStyle.SubControl.SC_SliderHandle, slider)
    start, end = handle.center(), QtCore.QPoint(slider.width() - 1, handle.center().y())
    qtbot.mousePress(slider, LEFT, pos=start)
    for f in np.linspace(0, 1, 6)[1:]:
        p = QtCore.QPointF(start.x() + f * (end.x() - start.x()), start.y())
        ev = QtGui.QMouseEvent(QtCore.QEvent.Type.MouseMove, p, slider.mapToGlobal(p), LEFT, LEFT,
                               QtCore.Qt.KeyboardModifier.NoModifier)
        QtWidgets.QApplication.sendEvent(slider, ev)
    qtbot.mouseRelease(slider, LEFT, pos=end)
    assert slider.value() > 1.5 * STEPS_PER_SD
    assert view.shape_column.labels[1].text() == f"{slider.value() / STEPS_PER_SD:+.2f} sd"
    assert view.selected == ("shape", 1)                       # pressing selects the mode
    assert not np.array_equal(_shown(view), _mean(view, model))


def test_appearance_slider_changes_pixels_not_landmarks(qtbot, view, model):
    overlay0, lines0 = _overlay(view), np.c_[view.lines.getData()].copy()
    slider = view.app_column.sliders[0]
    _press(qtbot, slider, Key.Key_PageUp, 4)
    assert view.app_column.labels[0].text() == "+2.00 sd"
    diff = np.abs(_shown(view).astype(int) - _mean(view, model).astype(int))
    assert diff.max() > 10 and (diff > 2).sum() > 500
    np.testing.assert_array_equal(_overlay(view), overlay0)
    np.testing.assert_array_equal(np.c_[view.lines.getData()], lines0)


def test_display_modes_separate_shape_and_appearance(qtbot, view, model):
    _press(qtbot, view.shape_column.sliders[0], Key.Key_PageUp, 2)
    _press(qtbot, view.app_column.sliders[0], Key.Key_PageUp, 2)
    both = _shown(view)
    view.set_display_mode("appearance")                     # appearance on the mean shape
    q = np.zeros(model.appearance.n_modes)
    q[0] = model.appearance.pca.sd[0]
    expect = model.render(view.display_pose, None, q, out_shape=view.out_shape)
    assert np.abs(_shown(view).astype(int) - expect).max() <= 1   # float summation order
    np.testing.assert_allclose(_overlay(view), model.landmarks(view.display_pose))
    view.set_display_mode("shape")
    assert not np.array_equal(_shown(view), both)
    view.overlay_check.click()
    assert len(view.points.getData()[0]) == 0


def test_view_pixels_agree_with_model_render(view, model):
    rng = np.random.default_rng(3)
    for _ in range(3):
        bs = rng.uniform(-2, 2, model.shape.n_modes)
        ba = rng.uniform(-2, 2, model.appearance.n_modes)
        ba[rng.random(len(ba)) < 0.5] = 0.0
        view.set_parameters(bs, ba)
        p, q = view.parameters()
        np.testing.assert_allclose(p, np.round(bs * STEPS_PER_SD) / STEPS_PER_SD)
        expect = model.render(view.display_pose, p * model.shape.pca.sd,
                              q * model.appearance.pca.sd, out_shape=view.out_shape)
        diff = np.abs(_shown(view).astype(int) - expect)
        assert diff.max() <= 1 and (diff > 0).mean() < 0.01


def test_range_switch_to_three_sd(qtbot, view):
    s = view.shape_column.sliders[0]
    assert (s.minimum(), s.maximum()) == (-2 * STEPS_PER_SD, 2 * STEPS_PER_SD)
    _press(qtbot, view.range_combo, Key.Key_Down)
    assert view.k_sd == 3.0
    for col in (view.shape_column, view.app_column):
        assert all((x.minimum(), x.maximum()) == (-3 * STEPS_PER_SD, 3 * STEPS_PER_SD)
                   for x in col.sliders)
    _press(qtbot, s, Key.Key_End)
    assert view.shape_column.labels[0].text() == "+3.00 sd"
    _press(qtbot, view.range_combo, Key.Key_Up)                # back to +-2: value clipped
    assert s.value() == 2 * STEPS_PER_SD and view.shape_column.labels[0].text() == "+2.00 sd"


def test_reset_button(qtbot, view, model):
    _press(qtbot, view.shape_column.sliders[2], Key.Key_PageDown, 2)
    _press(qtbot, view.app_column.sliders[1], Key.Key_PageUp, 1)
    assert not np.array_equal(_shown(view), _mean(view, model))
    qtbot.mouseClick(view.reset_button, LEFT)
    assert all(s.value() == 0 for s in view.shape_column.sliders + view.app_column.sliders)
    assert all(lab.text() == "+0.00 sd" for lab in view.shape_column.labels)
    np.testing.assert_array_equal(_shown(view), _mean(view, model))


def test_variance_plot_has_one_bar_per_mode(view, model):
    assert view.isAncestorOf(view.plot)
    items = view.plot.getPlotItem().items
    s = model.summary()
    for bars, curve, ex in ((view.shape_bars, view.shape_cum, s["shape_explained"]),
                            (view.app_bars, view.app_cum, s["appearance_explained"])):
        assert bars in items and curve in items
        assert len(bars.opts["x"]) == len(ex) == len(bars.opts["height"])
        np.testing.assert_allclose(bars.opts["height"], 100 * np.asarray(ex))
        np.testing.assert_allclose(curve.getData()[1], 100 * np.cumsum(ex))
    assert len(view.shape_bars.opts["x"]) == model.shape.n_modes
    assert len(view.app_bars.opts["x"]) == model.appearance.n_modes
    assert len(view.shape_column.sliders) == model.shape.n_modes
    assert len(view.app_column.sliders) == model.appearance.n_modes


def test_export_image_matches_the_view(qtbot, view, tmp_path, monkeypatch):
    _press(qtbot, view.shape_column.sliders[0], Key.Key_PageUp, 2)
    out = tmp_path / "face.png"
    monkeypatch.setattr(QtWidgets.QFileDialog, "getSaveFileName",
                        staticmethod(lambda *a, **k: (str(out), "PNG image (*.png)")))
    qtbot.mouseClick(view.export_image_button, LEFT)
    saved = np.asarray(Image.open(out).convert("RGB"))
    np.testing.assert_array_equal(saved, _shown(view))
    assert not list(tmp_path.glob(".*.tmp"))                   # no temp file left


def test_export_animation_gif_and_mp4(qtbot, view, tmp_path, monkeypatch):
    view.select_mode("shape", 0)
    gif = view.export_animation(tmp_path / "mode.gif", n_frames=12)
    with Image.open(gif) as im:
        assert im.n_frames >= 8
        frames = []
        for i in range(im.n_frames):
            im.seek(i)
            frames.append(np.asarray(im.convert("RGB")).astype(int))
    assert frames[0].shape[:2] == view.out_shape
    assert max(np.abs(f - frames[0]).mean() for f in frames) > 1.0
    from core.media import probe
    assert probe(view.export_animation(tmp_path / "mode.mp4", n_frames=10)).n_frames == 10
    chosen = tmp_path / "sweep"                                # the button; extension from filter
    monkeypatch.setattr(QtWidgets.QFileDialog, "getSaveFileName",
                        staticmethod(lambda *a, **k: (str(chosen), "GIF animation (*.gif)")))
    qtbot.mouseClick(view.export_anim_button, LEFT)
    with Image.open(tmp_path / "sweep.gif") as im:
        assert im.n_frames >= 25
    with pytest.raises(ValueError, match="gif or .mp4"):
        view.export_animation(tmp_path / "mode.avi")


def test_animate_sweeps_the_selected_mode_and_restores_it(qtbot, view):
    view.select_mode("appearance", 1)
    assert view.mode_combo.currentText() == "Appearance 2"
    slider = view.app_column.sliders[1]
    seen = set()
    view.parametersChanged.connect(lambda bs, ba: seen.add(round(ba[1], 2)))
    qtbot.mouseClick(view.animate_button, LEFT)
    assert view.is_animating()
    qtbot.waitUntil(lambda: len(seen) >= 4 and max(seen) > 0.5 and min(seen) < -0.5,
                    timeout=5000)
    qtbot.mouseClick(view.animate_button, LEFT)
    assert not view.is_animating() and slider.value() == 0
    qtbot.mouseClick(view.animate_button, LEFT)
    qtbot.waitUntil(lambda: slider.value() != 0, timeout=5000)
    other = view.shape_column.sliders[0]                       # pressing a slider takes over
    qtbot.mousePress(other, LEFT, pos=other.rect().center())
    qtbot.mouseRelease(other, LEFT, pos=other.rect().center())
    assert not view.is_animating() and slider.value() == 0
    assert view.selected == ("shape", 0) and view.mode_combo.currentText() == "Shape 1"


def test_no_model_message_then_model_changed(qtbot, model):
    session = Session()
    view = _make_view(qtbot, session)
    assert view.message.isVisible() and view.message.text() == NO_MODEL_TEXT
    assert not view.browser.isVisible()
    session.set_model(model)
    assert view.browser.isVisible() and not view.message.isVisible()
    assert len(view.shape_column.sliders) == model.shape.n_modes
    session.set_model(None)
    assert view.message.isVisible() and view.image is None
    qtbot.mouseClick(view.train_button, LEFT)                  # no project: a message, no crash
    assert "Open a project first" in view.train_panel.status.text()


class FakeProject:
    """The ``core.store.Project`` calls the view makes, over in-memory frames."""

    def __init__(self, images, shapes, delay=0.0, extra_rows=()):
        self.images, self.shapes, self.delay = images, shapes, delay
        self.rows = [SimpleNamespace(media_id=1, frame=i, points=np.asarray(s, float),
                                     flags=np.zeros(len(s), np.uint8), provenance="manual",
                                     scheme="ibug68") for i, s in enumerate(shapes)]
        self.rows += list(extra_rows)
        self.added, self.reads = [], 0

    def media(self):
        return [SimpleNamespace(id=1, name="fake", kind="images", n_frames=len(self.images))]

    def iter_landmarks(self, media_id=None, kind="user"):
        assert kind == "user"
        yield from self.rows

    def read_frame(self, media, i):
        time.sleep(self.delay)
        self.reads += 1
        return self.images[i]

    def add_model(self, model, name):
        self.added.append((model, name))
        return SimpleNamespace(id=len(self.added), name=name)

    def models(self):
        return [SimpleNamespace(id=i + 1, name=n) for i, (_, n) in enumerate(self.added)]

    def load_model(self, row):
        return self.added[row.id - 1][0]

    def close(self):
        pass


def _session_with(project):
    session = Session()
    session.project = project       # as open_project would, without a media list to show
    return session


def test_training_in_the_background_reaches_100_percent(qtbot, data):
    images, shapes, _ = data
    unplaced = np.array(shapes[0], float)
    unplaced[5] = np.nan
    extra = [SimpleNamespace(media_id=1, frame=0, points=unplaced, flags=None,
                             provenance="manual", scheme="ibug68")]
    project = FakeProject(images[:12], shapes[:12], extra_rows=extra)
    session = _session_with(project)
    view = _make_view(qtbot, session)
    view.train_panel.scheme_combo.setCurrentText("mouth38")
    view.train_panel.max_app_spin.setValue(5)
    progress = []
    view.trainingProgress.connect(lambda f, m: progress.append(f))
    with qtbot.waitSignal(session.modelChanged, timeout=30000) as blocker:
        qtbot.mouseClick(view.train_button, LEFT)
        assert view.is_training() and not view.train_button.isEnabled()
    model = blocker.args[0]
    assert isinstance(model, FaceModel) and session.model is model
    assert model.n_points == 38 and model.scheme.name == "mouth38"
    assert model.appearance.n_modes <= 5 and model.metadata["n_frames"] == 12
    assert progress and progress[-1] == 1.0 and progress == sorted(progress)
    assert view.progress_bar.value() == 100
    assert len(project.added) == 1 and session.model_row.name == project.added[0][1]
    assert "1 skipped (unplaced points)" in view.train_panel.status.text()
    assert len(view.shape_column.sliders) == model.shape.n_modes      # rebuilt on modelChanged
    qtbot.waitUntil(lambda: not view.is_training())
    assert view.train_button.isEnabled() and not view.cancel_button.isEnabled()


def test_cancel_stops_training_without_setting_a_model(qtbot, data):
    images, shapes, _ = data
    project = FakeProject(images[:20] * 2, np.concatenate([shapes, shapes]), delay=0.05)
    session = _session_with(project)
    view = _make_view(qtbot, session)
    changed = []
    session.modelChanged.connect(changed.append)
    with qtbot.waitSignal(view.trainingProgress, timeout=5000):
        qtbot.mouseClick(view.train_button, LEFT)
    assert view.cancel_button.isEnabled()
    with qtbot.waitSignal(view.trainingCancelled, timeout=10000):
        qtbot.mouseClick(view.cancel_button, LEFT)
    qtbot.waitUntil(lambda: not view.is_training(), timeout=5000)
    assert session.model is None and changed == [] and project.added == []
    assert project.reads < 20            # stopped reading frames soon after Cancel (40 to read)
    assert "cancelled" in view.train_panel.status.text()
    assert view.progress_bar.value() == 0 and view.train_button.isEnabled()


def test_training_errors_become_messages(qtbot, data):
    images, shapes, _ = data
    session = _session_with(FakeProject(images[:1], shapes[:1]))
    view = _make_view(qtbot, session)
    statuses = []
    session.status.connect(statuses.append)
    with qtbot.waitSignal(view.trainingFailed, timeout=10000) as blocker:
        qtbot.mouseClick(view.train_button, LEFT)
    assert "annotate at least 2 frames" in blocker.args[0]
    assert any("Training failed" in s for s in statuses) and session.model is None
    qtbot.waitUntil(lambda: not view.is_training())


def test_training_from_a_training_data_callable(qtbot, data):
    images, shapes, _ = data
    session = Session()
    view = _make_view(qtbot, session,
                      training_data=lambda: (images[:8], shapes[:8], [f"f{i}" for i in range(8)]))
    with qtbot.waitSignal(session.modelChanged, timeout=30000):
        view.start_training()
    assert session.model.metadata["n_frames"] == 8 and session.model_row is None
    qtbot.waitUntil(lambda: not view.is_training())


def test_training_from_a_real_project_store(qtbot, data, tmp_path):
    store = pytest.importorskip("core.store")
    Project = store.Project
    if not all(hasattr(Project, a) for a in ("create", "add_image_folder", "set_landmarks",
                                             "add_model", "models", "reopen")):
        pytest.skip("core.store.Project does not have the full API yet")
    images, shapes, _ = data
    frames = tmp_path / "frames"
    frames.mkdir()
    for i, im in enumerate(images[:6]):
        Image.fromarray(im).save(frames / f"f{i:02d}.png")
    project = Project.create(tmp_path / "proj")
    media = project.add_image_folder(frames, "frames")
    for i in range(6):
        project.set_landmarks(media.id, i, shapes[i], provenance="manual", scheme="ibug68")
    session = Session()
    session.open_project(project)
    view = _make_view(qtbot, session)
    with qtbot.waitSignal(session.modelChanged, timeout=30000):
        qtbot.mouseClick(view.train_button, LEFT)
    qtbot.waitUntil(lambda: not view.is_training())
    rows = project.models()
    assert len(rows) == 1 and session.model_row == rows[0]
    assert project.load_model(rows[0]).metadata["n_frames"] == 6
    session.close_project()
