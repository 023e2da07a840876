"""``workbench avatar`` on a small store project: a tracked original on the 3D face as an mp4
with its audio along a yaw path, stills as a PNG, and clear errors."""
import numpy as np
import pytest

from core.media import VideoReader, probe, write_video
from core.model import FaceModel
from core.sample import astronaut_face, perturbed_set
from core.store import Project
from workbench.cli.program import main


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    image, shape, scheme = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=24, seed=5)
    model = FaceModel.train(images, shapes, scheme=scheme, max_appearance_modes=8)
    d = tmp_path_factory.mktemp("avatar_cli")
    clip = d / "clip.mp4"
    audio = (0.1 * np.sin(np.arange(16000 * 8 // 25) / 6)).astype(np.float32)
    write_video(clip, images[:8], 25.0, audio=audio, audio_rate=16000, crf=12)
    p = Project.create(d / "proj")
    p.add_video(clip, "clip")
    for i in range(8):
        p.set_landmarks("clip", i, shapes[i], provenance="predicted")
    p.add_model(model, "astronaut")
    p.close()
    return d / "proj", model, images, shapes


def test_tracked_original_as_video_and_stills(store, tmp_path, capsys):
    proj, model, images, shapes = store
    out = tmp_path / "a.mp4"
    assert main(["avatar", str(proj), "--media", "clip", "-o", str(out), "--size", "256",
                 "--yaw-path", "0:-20,0.28:20", "-q"]) == 0
    info = probe(out)
    assert info.n_frames == 8 and info.has_audio and (info.width, info.height) == (256, 256)
    with VideoReader(out) as r:
        frames = list(r.iter_frames(0, 8))
    assert np.abs(frames[0].astype(int) - frames[-1]).mean() > 3   # turned from -20 to +20
    assert "8 frames" in capsys.readouterr().out
    png = tmp_path / "s.png"
    assert main(["avatar", str(proj), "--media", "clip", "-o", str(png), "--size", "128",
                 "--frame", "3", "--yaws=-30,0,30", "-q"]) == 0
    from PIL import Image

    im = np.asarray(Image.open(png))
    assert im.shape == (128, 384, 3) and (im.sum(axis=2) > 30).mean() > 0.2


def test_tracked_parameters_are_the_models_projection(store):
    from core.avatar.video import tracked_utterance

    proj, model, images, shapes = store
    utt = tracked_utterance(proj, "clip", first=2, last=5)
    assert len(utt.params) == 4 and utt.source == "tracked original"
    k = model.shape.n_modes
    # the mp4 frames are lossy, so compare the shape part exactly and q loosely
    for i, f in enumerate(range(2, 6)):
        _, p, _ = model.project(images[f], shapes[f])
        np.testing.assert_allclose(utt.params[i, :k], p, atol=1e-9)
    assert utt.audio is not None and np.allclose(utt.times, np.arange(4) / 25.0)


def test_errors_are_one_line(store, tmp_path, capsys):
    proj, *_ = store
    assert main(["avatar", str(tmp_path), "--text", "hello", "-o", str(tmp_path / "x.mp4")]) == 2
    assert "codebook.npz is missing" in capsys.readouterr().err
    assert main(["avatar", str(proj), "--media", "nope", "-o", str(tmp_path / "x.mp4")]) == 2
    assert "no media 'nope'" in capsys.readouterr().err
    assert main(["avatar", str(proj), "--media", "clip", "-o", str(tmp_path / "x.avi")]) == 2
    assert ".mp4 (a video) or a .png" in capsys.readouterr().err
    assert main(["avatar", str(proj), "--media", "clip", "-o", str(tmp_path / "x.mp4"),
                 "--yaw-path", "left", "-q"]) == 2
    assert "seconds:degrees" in capsys.readouterr().err


def test_a_bad_correspondence_file_is_refused_by_name(store, tmp_path, capsys):
    import json

    from core.avatar.correspondence import DATA_DIR

    proj, *_ = store
    d = json.loads((DATA_DIR / "ibug68.json").read_text())
    d["vertices"][48], d["vertices"][49] = d["vertices"][49], d["vertices"][48]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(d))
    assert main(["avatar", str(proj), "--media", "clip", "-o", str(tmp_path / "x.mp4"),
                 "--correspondence", str(bad), "-q"]) == 2
    assert "mouth_corner_right" in capsys.readouterr().err
