"""The avatar rendered offscreen with OpenGL (moderngl through EGL): non-blank frames that
match the 2D synthesis at zero pose, vertices where the camera puts them, head pose, and an
mp4 with audio."""
import numpy as np
import pytest

from core.avatar import Avatar, HeadPose, pose_path, render_avatar_video
from core.avatar.checks import eq7_check, psnr, zero_pose_check
from core.media import probe, write_wav
from core.model import FaceModel
from core.sample import astronaut_face, perturbed_set
from core.shape import Similarity


@pytest.fixture(scope="module")
def model():
    image, shape, scheme = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=24, seed=5)
    return FaceModel.train(images, shapes, scheme=scheme, max_appearance_modes=8)


@pytest.fixture(scope="module")
def params(model):
    rng = np.random.default_rng(7)
    sd = np.sqrt(np.r_[model.shape.pca.eigenvalues, model.appearance.pca.eigenvalues])
    return rng.normal(size=(6, len(sd))) * sd * 1.5


@pytest.fixture(scope="module")
def avatar(model):
    av = Avatar(model, size=(256, 256))
    yield av
    av.release()


def test_zero_pose_orthographic_render_matches_the_2d_synthesis(model, params):
    # some in-plane placement, as a talker has: a little bigger, turned, off-centre
    s = model.reference.scale * 1.1
    pose = Similarity(s, 0.05, 120.0, 130.0)
    size = (260, 240)
    chk = zero_pose_check(model, params, pose, size)
    assert chk.psnr.min() >= 30.0, chk.summary()
    assert chk.projection_error.max() <= 0.5, chk.summary()
    # and the check can fail: a shifted 2D render is far worse
    from core.synthesis import render_frames

    shifted = list(render_frames(model, params, pose=Similarity(s, 0.05, 123.0, 130.0),
                                 size=size))
    bad = zero_pose_check(model, params, pose, size, frames2d=shifted)
    assert bad.psnr.max() < 28.0


def test_frames_are_non_blank_and_gpu_projection_is_the_cameras(avatar, model, params):
    img = avatar.frame(params[0])
    assert img.shape == (256, 256, 3) and img.dtype == np.uint8
    assert avatar.renderer.name                              # e.g. llvmpipe
    face = img.sum(axis=2) > 30
    assert 0.2 < face.mean() < 0.95                         # a face on black, inside the frame
    gpu = avatar.renderer.project(avatar.camera)
    V = avatar.vertices(params[:1])[0]
    np.testing.assert_allclose(gpu, avatar.camera.project(V), atol=2e-3)
    # the marked constrained vertices are drawn where the camera puts them
    pose = HeadPose(yaw=25)
    marked = avatar.frame(params[0], pose, points=avatar.mesh.constrained, textured=False)
    red = (marked[..., 0] > 200) & (marked[..., 1] < 80) & (marked[..., 2] < 80)
    xy = avatar.camera.project(V[avatar.mesh.constrained], pose)
    hits = [red[int(round(y)), int(round(x))] for x, y in xy]
    assert np.mean(hits) > 0.8                              # a few hide behind the nose


def test_head_pose_turns_the_face(avatar, model):
    front = avatar.frame(None)
    V = avatar.mesh.rest
    nose = avatar.mesh.constrained[30]
    left, right = (avatar.camera.project(V[[nose]], HeadPose(yaw=a))[0] for a in (-30, 30))
    centre = avatar.camera.project(V[[nose]])[0]
    assert left[0] < centre[0] - 10 and right[0] > centre[0] + 10   # +yaw: nose to image +x
    up = avatar.camera.project(V[[nose]], HeadPose(pitch=20))[0]
    assert up[1] < centre[1] - 5
    turned = avatar.frame(None, HeadPose(yaw=30))
    assert psnr(front, turned) < 20                          # a different picture
    assert (turned.sum(axis=2) > 30).mean() > 0.2            # still a face, not blank
    lit = avatar.frame(None, HeadPose(yaw=30), lighting=0.8)
    assert lit.mean() < turned.mean()                        # shading darkens, never brightens
    wire = avatar.frame(None, wireframe=True)
    green = (wire[..., 1] > 200) & (wire[..., 0] < 80)
    assert green.mean() > 0.02
    # perspective vs orthographic: same pivot plane scale, but the nose (ahead) is bigger
    ortho = avatar.camera.with_(kind="orthographic")
    pivot = avatar.mesh.pivot[None]
    assert np.allclose(ortho.project(pivot), avatar.camera.project(pivot))
    ahead = pivot + [[0.0, 0.0, 30.0]]
    side = pivot + [[40.0, 0.0, 0.0]]
    spread = lambda cam: np.linalg.norm(cam.project(ahead + [[40.0, 0, 0]]) - cam.project(ahead))
    assert spread(avatar.camera) > spread(ortho) * 1.01       # nearer looks bigger
    assert np.allclose(np.linalg.norm(avatar.camera.project(side) - avatar.camera.project(pivot)),
                       np.linalg.norm(ortho.project(side) - ortho.project(pivot)))


def test_eq7_check_on_an_adapted_mesh(avatar, model, params):
    U = avatar.mesh.landmarks(params[:, :model.shape.n_modes]) - avatar.mesh.mean_landmarks
    r = eq7_check(avatar.mesh.deformer, U)
    assert r["unconstrained_vs_direct_px"] < 1e-6 and r["constrained_vs_u_px"] < 1e-9


def test_video_along_a_yaw_path_with_audio(avatar, params, tmp_path):
    times = np.arange(len(params)) / 25.0
    poses = pose_path(times, yaw="0:-30,0.2:30")
    assert poses[0, 0] == -30 and poses[-1, 0] == 30
    wav = tmp_path / "a.wav"
    write_wav(wav, (0.1 * np.sin(np.arange(4000) / 5)).astype(np.float32), 16000)
    out = tmp_path / "a.mp4"
    info = render_avatar_video(avatar, params, 25.0, out, poses=poses, audio=wav)
    got = probe(out)
    assert got.n_frames == info.n_frames == len(params) and (got.width, got.height) == (256, 256)
    assert got.has_audio and got.audio_duration > 0.2
    with pytest.raises(ValueError, match="seconds:degrees"):
        pose_path(times, yaw="left")
    # END is the last time, as the README's `workbench avatar ... --yaw-path 0:-30,END:30`
    end = pose_path(times, yaw="0:-30,END:30")
    assert end[0, 0] == -30 and end[-1, 0] == pytest.approx(30, abs=1e-6)
    assert end[len(times) // 2, 0] == pytest.approx(-30 + 60 * times[len(times) // 2]
                                                    / times[-1], abs=0.2)


def test_pose_track_csv(tmp_path):
    from core.avatar import AvatarError, read_pose_track

    f = tmp_path / "pose.csv"
    f.write_text("time,yaw,tx\n0,-10,0\n1,30,8\n")
    P = read_pose_track(f, [0.0, 0.5, 2.0])
    np.testing.assert_allclose(P[:, 0], [-10, 10, 30])
    np.testing.assert_allclose(P[:, 3], [0, 4, 8])
    assert (P[:, [1, 2, 4, 5]] == 0).all()
    f.write_text("t,yaw\n0,1\n")
    with pytest.raises(AvatarError, match="pose.csv: a pose track is a CSV with a 'time'"):
        read_pose_track(f, [0.0])


def test_two_avatars_in_one_thread_each_draw_their_own(model, params):
    a = Avatar(model, size=(128, 128))
    b = Avatar(model, size=(160, 96), kind="orthographic")   # made last: its context current
    try:
        first = a.frame(params[1], (20, 0, 0))
        other = b.frame(params[2])
        again = a.frame(params[1], (20, 0, 0))
        assert first.shape == again.shape == (128, 128, 3) and other.shape == (160, 96, 3)
        assert np.array_equal(first, again) and (first.sum(axis=2) > 30).mean() > 0.2
    finally:
        b.release()
        a.release()
