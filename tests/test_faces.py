"""New faces (issue 16): a person the codebook never saw, animated by displacing the model's
mean. The talker is a small synthetic sample (its model and codebook); the targets are real
people: the carphone clip with its hand-placed landmarks (sample_data/carphone) and a GRID
speaker (../shared/grid-speakers, GRID corpus, Cooke et al. 2006, CC BY 4.0) with dlib's."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from core.faces import (FaceError, TargetFace, build_face, displaced_model, face_from_file,
                        identity_distances, inner_opening, load_face, motion_transfer,
                        mouth_weights, save_face, seen_opening)
from core.media import VideoReader, probe
from core.shape import load_annotated_folder, proposals_available, read_pts
from core.speech import festival_available
from core.synthesis import landmark_track, render_frames, synthesis_inputs, synthesize_parameters
from workbench.cli import main as cli_main

ROOT = Path(__file__).resolve().parents[1]
CARPHONE_PTS = ROOT / "sample_data" / "carphone" / "frame_0000.pts"
SPEAKER = Path("/work/shared/grid-speakers/lbax4n.mpg")
needs_festival = pytest.mark.skipif(not festival_available(), reason="Festival not installed")
needs_dlib = pytest.mark.skipif(not proposals_available()[0] or not SPEAKER.is_file(),
                                reason="dlib or the GRID speakers are missing")
pytestmark = needs_festival


@pytest.fixture(scope="module")
def talker(tmp_path_factory):
    """A 4-sentence synthetic sample (one held out) with model.npz and codebook.npz."""
    from core.sample import build_sample
    from core.synthesis import build_codebook

    d = tmp_path_factory.mktemp("faces") / "talker"
    build_sample(d, seed=0, limit=4, n_annotated=8, workers=2)
    build_codebook(d).save(d / "codebook.npz")
    return d


@pytest.fixture(scope="module")
def inputs(talker):
    return synthesis_inputs(talker)


@pytest.fixture(scope="module")
def utterance(inputs):
    """The talker's synthesis of its held-out sentence (its own phone timings)."""
    cb = inputs.codebook
    sid = next(s for s, sp in zip(cb.sentences, cb.splits) if sp == "test")
    return synthesize_parameters(cb, list(cb.alignments[sid].phones), n_best=3, context=1)


@pytest.fixture(scope="module")
def carphone(inputs):
    """The carphone man from frame 0 and its hand-placed landmarks (no dlib)."""
    from core.sample import carphone_path

    return face_from_file(inputs.model, carphone_path(), name="carphone", frames=[0],
                          landmarks=[CARPHONE_PTS], track=False)


def _poses(pose, n):
    return np.repeat(np.asarray(pose, float).reshape(1, 4), n, axis=0)


def test_zero_offsets_reproduce_the_targets_own_face(inputs, carphone):
    model = inputs.model
    assert carphone.n_frames == 1 and carphone.frame_size == (144, 176)
    given = read_pts(CARPHONE_PTS)
    # the mean shape is the hand landmarks, moved into the model frame: posed, they come back
    dm = displaced_model(model, carphone)
    np.testing.assert_allclose(landmark_track(dm, np.zeros((1, model.shape.n_modes)),
                                              carphone.poses[:1])[0], given, atol=1e-6)
    zero = np.zeros((1, model.shape.n_modes + model.appearance.n_modes))
    still = carphone.images[0]
    for transfer in ("full", "mouth", "none"):
        d = displaced_model(model, carphone, appearance=transfer)
        out = next(render_frames(d, zero, pose=carphone.poses[0], background=still))
        _, mask = model.appearance.warp.from_base(np.zeros((model.appearance.n_pixels, 3)),
                                                  given, still.shape[:2])
        diff = np.abs(out.astype(float) - still)[mask]
        # the person's own face comes back (one frame: its appearance is that frame's)
        assert diff.mean() < 3.0, (transfer, diff.mean())
        assert (out[~mask] == still[~mask]).all()              # their picture around it
    # a different person from the talker: the target's mean is not the talker's
    assert np.abs(carphone.mean_appearance.ravel() - model.appearance.pca.mean).mean() > 0.05


def test_the_talker_as_its_own_target_reproduces_the_ordinary_synthesis(inputs, talker,
                                                                        utterance):
    model, res = inputs.model, utterance
    data = load_annotated_folder(talker / "annotated")       # the frames the model learnt
    own = build_face(model, data.images, data.shapes, name="talker")
    np.testing.assert_allclose(own.mean_shape, model.shape.mean_shape, atol=1e-4)
    np.testing.assert_allclose(own.mean_appearance.ravel(), model.appearance.pca.mean,
                               atol=1e-5)
    dm = displaced_model(model, own)
    poses = _poses(res.pose, len(res))
    np.testing.assert_allclose(landmark_track(dm, res.params[:, :res.n_shape], poses),
                               landmark_track(model, res.params[:, :res.n_shape], poses),
                               atol=0.02)
    a = np.stack(list(render_frames(model, res.params, n_shape=res.n_shape, pose=poses,
                                    size=inputs.size)))
    b = np.stack(list(render_frames(dm, res.params, n_shape=res.n_shape, pose=poses,
                                    size=inputs.size)))
    d = np.abs(a.astype(int) - b)
    assert d.mean() < 0.05 and (d > 2).mean() < 1e-3          # a few edge pixels at most


@needs_dlib
def test_a_grid_speaker_opens_its_mouth_where_the_talker_does(inputs, utterance):
    """dlib, run on the rendered frames of the new face, sees its mouth open and close with
    the talker's synthesised opening: r > 0.8 (0.97 measured), amplitude within a factor 2."""
    from core.faces import animate_frames
    from core.shape import LandmarkProposer

    model, res = inputs.model, utterance
    face = face_from_file(model, SPEAKER, name="lbax4n", frames=[0], track=False)
    assert face.settings["landmarks"] == "dlib" and face.frame_size == (288, 360)
    talker_open = inner_opening(landmark_track(model, res.params[:, :res.n_shape],
                                               _poses(res.pose, len(res))), model)
    assert np.ptp(talker_open) > 0.15                          # the talker does speak
    frames = list(animate_frames(model, face, res.params, n_shape=res.n_shape,
                                 backdrop="still"))
    assert frames[0].shape == (288, 360, 3)
    every = slice(0, None, 3)
    seen = seen_opening(frames[every], LandmarkProposer())
    got = motion_transfer(talker_open[every], seen)
    assert np.isfinite(seen).all() and got["r"] > 0.8, got
    assert 0.5 < got["amplitude_ratio"] < 2.0, got
    # scaling the lips by the ratio of mouth widths brings the amplitude towards the talker's
    poses, p = _poses(face.poses[0], len(res)), res.params[:, :res.n_shape]
    zero = np.zeros_like(p)
    plain, scaled = (displaced_model(model, face, mouth_scale=s) for s in (False, True))
    ratio = scaled.metadata["displaced"]["mouth_ratio"]
    assert ratio != pytest.approx(1.0, abs=0.02)
    move = [landmark_track(m, p, poses) - landmark_track(m, zero, poses) for m in (plain, scaled)]
    lips = np.arange(48, 68)
    np.testing.assert_allclose(move[1][:, lips], move[0][:, lips] * ratio, atol=1e-9)
    np.testing.assert_allclose(move[1][:, :48], move[0][:, :48], atol=1e-9)
    amp = [motion_transfer(talker_open, inner_opening(landmark_track(m, p, poses), model))
           ["amplitude_ratio"] for m in (plain, scaled)]
    assert abs(np.log(amp[1])) < abs(np.log(amp[0]))           # nearer the talker's


def test_mouth_only_transfer_keeps_the_targets_skin(inputs, carphone, utterance):
    model, res = inputs.model, utterance
    q = res.params[:, res.n_shape:]
    w = mouth_weights(model)
    assert 0 < (w == 1).mean() < 0.25 and (w > 0).mean() < 0.5 and w.max() == 1.0
    full, mouth = (displaced_model(model, carphone, appearance=a) for a in ("full", "mouth"))
    app = mouth.appearance.pca.reconstruct(q).reshape(len(q), -1, 3)
    skin = w == 0
    np.testing.assert_allclose(app[:, skin], np.broadcast_to(
        carphone.mean_appearance[skin], app[:, skin].shape), atol=1e-6)
    inside = w == 1
    np.testing.assert_allclose(app[:, inside], full.appearance.pca.reconstruct(q).reshape(
        len(q), -1, 3)[:, inside], atol=1e-5)
    # identity: nearer its own mean than the talker's, and more so with the mouth only
    d_full = identity_distances(full, q, model.appearance.pca.mean)
    d_mouth = identity_distances(mouth, q, model.appearance.pca.mean)
    assert (d_full[:, 0] < d_full[:, 1]).all() and (d_mouth[:, 0] <= d_full[:, 0] + 1e-6).all()
    with pytest.raises(FaceError, match="one of full, mouth, none"):
        displaced_model(model, carphone, appearance="skin")


def test_matching_the_opening_starts_the_face_from_the_talkers_mean_mouth(inputs, carphone,
                                                                          utterance):
    model, res = inputs.model, utterance
    talker_mean = inner_opening(model.shape.mean_shape, model)[0]
    own = inner_opening(carphone.mean_shape, model)[0]
    assert abs(own - talker_mean) > 0.02                       # a different mouth at rest
    plain, matched = (displaced_model(model, carphone, match_opening=m) for m in (False, True))
    assert inner_opening(matched.shape.mean_shape, model)[0] == pytest.approx(talker_mean,
                                                                              abs=1e-6)
    d = matched.metadata["displaced"]["opening_offset_sd"]
    assert 0 < d < 3                                           # a plausible articulation
    # the offsets themselves are unchanged: the same motion from another starting mouth
    p, poses = res.params[:, :res.n_shape], _poses(carphone.poses[0], len(res))
    zero = np.zeros_like(p)
    move = [landmark_track(m, p, poses) - landmark_track(m, zero, poses) for m in (plain, matched)]
    np.testing.assert_allclose(move[0], move[1], atol=1e-9)
    talker = inner_opening(landmark_track(model, p, _poses(res.pose, len(res))), model)
    got = inner_opening(landmark_track(matched, p, poses), model)
    np.testing.assert_allclose(got - got.mean(), talker - talker.mean(), atol=0.03)


def test_face_arrays_round_trip_through_the_store(inputs, carphone, tmp_path):
    from core.store import Project, StoreError

    with Project.create(tmp_path / "p") as p:
        save_face(p, carphone)
        with pytest.raises(StoreError, match="already exists"):
            save_face(p, carphone)
        got = load_face(p, "carphone")
    for name, a in carphone.to_arrays().items():
        np.testing.assert_array_equal(getattr(got, name), a)
    assert got.key == carphone.key and got.for_model(inputs.model) is got
    with pytest.raises(FaceError, match="lack"):
        TargetFace.from_arrays("x", {"images": carphone.images})


@needs_dlib
def test_face_add_list_synth_and_remove_through_the_command_line(talker, tmp_path, capsys):
    from core.store import Project

    p = str(talker)
    assert cli_main(["face", "add", p, "lbax4n", str(SPEAKER), "--frames", "0", "30",
                     "--no-track", "-q", "--json"]) == 0
    added = json.loads(capsys.readouterr().out)
    assert added["frames"] == [0, 30] and added["landmarks"] == "dlib"
    assert cli_main(["face", "add", p, "lbax4n", str(SPEAKER), "-q"]) == 2
    assert "already exists" in capsys.readouterr().err
    assert cli_main(["face", "add", p, "bad", str(CARPHONE_PTS), "-q"]) == 2
    assert "not a readable image or video" in capsys.readouterr().err
    assert cli_main(["face", "list", p, "--json"]) == 0
    assert [f["name"] for f in json.loads(capsys.readouterr().out)] == ["lbax4n"]
    out = tmp_path / "face.mp4"
    assert cli_main(["synth", p, "--text", "Bring me the blue mop.", "-o", str(out),
                     "--face", "lbax4n", "--face-appearance", "mouth", "--json", "-q"]) == 0
    summary = json.loads(capsys.readouterr().out)
    info = probe(out)
    assert info.has_audio and (info.width, info.height) == (360, 288)
    assert summary["face"] == "lbax4n" and summary["backdrop"] == "still"
    with Project.open(talker) as store:
        still = load_face(store, "lbax4n").images[0].astype(float)
    with VideoReader(out) as r:
        frame = r.frame(len(r) // 2).astype(float)
    assert np.abs(frame[:60] - still[:60]).mean() < 4.0         # their own picture around
    assert cli_main(["synth", p, "--text", "mop", "-o", str(out), "--face", "nobody",
                     "-q"]) == 2
    assert "no face named 'nobody'" in capsys.readouterr().err
    assert cli_main(["face", "remove", p, "lbax4n"]) == 0
    capsys.readouterr()
    assert cli_main(["face", "list", p]) == 0 and "no faces" in capsys.readouterr().out


def test_a_face_from_a_media_with_hand_corrected_landmarks(talker, inputs, capsys):
    """``face add --media``: the user's landmarks stored on a media's frames (the Annotate
    view's), here the carphone clip's hand-placed ones."""
    from core.sample import carphone_path
    from core.store import Project

    car = ROOT / "sample_data" / "carphone"
    with Project.create_from_sample(talker) as store:
        if "carphone-clip" not in {m.name for m in store.media()}:
            store.add_video(carphone_path(), "carphone-clip")
        for f in (0, 40):
            store.set_landmarks("carphone-clip", f, read_pts(car / f"frame_{f:04d}.pts"))
    assert cli_main(["face", "add", str(talker), "car", "--media", "carphone-clip",
                     "--no-track", "--replace", "-q", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["frames"] == [0, 40]
    with Project.open(talker) as store:
        got = load_face(store, "car")
        store.remove_face("car")
    want = face_from_file(inputs.model, carphone_path(), frames=[0, 40], track=False,
                          landmarks=[car / "frame_0000.pts", car / "frame_0040.pts"])
    np.testing.assert_allclose(got.mean_shape, want.mean_shape, atol=1e-12)
    np.testing.assert_allclose(got.mean_appearance, want.mean_appearance, atol=1e-6)
    assert got.settings["landmarks"] == "user" and got.settings["media"] == "carphone-clip"
    assert cli_main(["face", "add", str(talker), "x", "--media", "s001", "--frames", "1",
                     "-q"]) == 2
    assert "frame 1 has no landmarks of yours" in capsys.readouterr().err
    assert cli_main(["face", "add", str(talker), "x", "-q"]) == 2
    assert "IMAGE_OR_VIDEO or --media" in capsys.readouterr().err


def test_the_face_selector_shows_a_stored_face_beside_the_talker(qtbot, talker, carphone,
                                                                tmp_path):
    pytest.importorskip("pytestqt")
    from PySide6 import QtCore

    from core.store import Project
    from workbench.session import Session
    from workbench.views.synthesis import SynthView
    from workbench.views.synthesis.faces import TALKER_TEXT

    with Project.create_from_sample(talker) as store:
        save_face(store, carphone, replace=True)
    session = Session()
    view = SynthView(session, audio=False)
    qtbot.addWidget(view)
    view.resize(1300, 850)
    view.show()
    qtbot.waitExposed(view)
    try:
        session.open_project(Project.create_from_sample(talker))
        combo = view.face_picker.combo
        assert [combo.itemText(i) for i in range(combo.count())] == [TALKER_TEXT, "carphone"]
        combo.setFocus()
        qtbot.keyClick(combo, QtCore.Qt.Key.Key_Down)              # choose the new face
        assert view.face_picker.face() == "carphone"
        view.input_panel.setCurrentIndex(0)
        qtbot.keyClicks(view.text_edit, "Bring me the blue mop.")
        with qtbot.waitSignal(view.synthesisFinished, timeout=60000) as sig:
            qtbot.mouseClick(view.synth_button, QtCore.Qt.MouseButton.LeftButton)
        qtbot.waitUntil(lambda: not view.is_busy(), timeout=5000)
        utt = sig.args[0]
        assert utt.face_name == "carphone" and len(utt.face_frames) == len(utt.frames)
        pane = view.preview.face_pane
        assert pane.isVisible() and view.preview.synth_pane.isVisible()
        assert pane.x() > view.preview.synth_pane.x()               # side by side
        view.seek(len(utt.frames) // 2)
        k = view.frame
        shown = np.asarray(view.preview.face_item.image)
        assert shown.shape == (144, 176, 3)
        np.testing.assert_array_equal(shown, utt.face_frames[k])
        np.testing.assert_array_equal(np.asarray(view.preview.image_item.image), utt.frames[k])
        still = carphone.images[0].astype(int)
        assert np.abs(shown[:20].astype(int) - still[:20]).mean() < 4   # its own picture
        (x0, y0), (x1, y1) = carphone.points[0][48:68].min(0), carphone.points[0][48:68].max(0)
        mouth = utt.face_frames[:, int(y0):int(y1) + 1, int(x0):int(x1) + 1].astype(float)
        moving = np.ptp(mouth, axis=0).mean()
        assert moving > 5                                           # its mouth moves
        with qtbot.waitSignal(view.exportFinished, timeout=30000):  # exports the face's video
            view.export_mp4(tmp_path / "face.mp4")
        qtbot.waitUntil(lambda: not view.is_busy(), timeout=5000)
        info = probe(tmp_path / "face.mp4")
        assert (info.width, info.height, info.n_frames) == (176, 144, len(utt.frames))
        # back to the talker only: the face pane goes; the mouth-only transfer renders again
        qtbot.keyClick(combo, QtCore.Qt.Key.Key_Up)
        assert not pane.isVisible() and utt.face_frames is None
        view.face_picker.transfer_combo.setCurrentIndex(1)         # appearance: mouth
        with qtbot.waitSignal(view.faceRendered, timeout=30000):
            qtbot.keyClick(combo, QtCore.Qt.Key.Key_Down)
        qtbot.waitUntil(lambda: not view.is_busy(), timeout=5000)
        assert pane.isVisible() and utt.face_name == "carphone"
    finally:
        view.shutdown()
        if session.project is not None:
            session.project.close()
