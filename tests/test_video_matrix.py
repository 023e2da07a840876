"""Frame-exact random access in every container a user brings (issue: your own recordings).

Each case is encoded here with PyAV (FFmpeg): MPEG-1 and MPEG-2 program streams (GRID's format,
the second with B-frames), H.264 in mp4 (B-frames), in MPEG-TS and with variable frame rate,
HEVC in mov, MJPEG and XVID (MPEG-4 part 2) in avi, VP9 in webm, FFV1 in mkv, and a phone-style
mp4 with a 90-degree display rotation. For every case, :meth:`VideoReader.frame` in a shuffled
order returns exactly the pictures of a sequential decode. Files that FFmpeg opens but that are
not video (text through its tty demuxer, a still image renamed ``.mp4``, audio only) are refused
with one line naming the file.
"""
from __future__ import annotations

import shutil
from fractions import Fraction

import av
import numpy as np
import pytest

from core.media import VideoError, VideoReader, probe

W, H, N = 96, 64, 40


def _picture(i: int) -> np.ndarray:
    """Frame ``i``: a gradient, a block that moves with ``i`` and noise (so codecs must code)."""
    y, x = np.mgrid[0:H, 0:W]
    img = np.stack([(x * 2 + i * 3) % 256, (y * 3) % 256, ((x + y) * 2) % 256], -1)
    img[8:24, (4 + 2 * i) % (W - 16):(4 + 2 * i) % (W - 16) + 16] = (250, 250, 40)
    rng = np.random.default_rng(i)
    return np.clip(img + rng.integers(-12, 12, img.shape), 0, 255).astype(np.uint8)


CASES = {  # name: (file suffix, codec, pix_fmt, options, extra)
    "mpeg1-ps": (".mpg", "mpeg1video", "yuv420p", {"g": "12"}, {"audio": "mp2"}),
    "mpeg2-ps-bframes": (".mpg", "mpeg2video", "yuv420p", {"g": "12", "bf": "2"}, {}),
    "h264-mp4-bframes": (".mp4", "libx264", "yuv420p", {"g": "10", "bf": "2"}, {"audio": "aac"}),
    "h264-mpegts": (".ts", "libx264", "yuv420p", {"g": "10", "bf": "2"}, {}),
    "h264-mp4-vfr": (".mp4", "libx264", "yuv420p", {"g": "10"}, {"vfr": True}),
    "h264-mp4-rotated": (".mp4", "libx264", "yuv420p", {"g": "10"}, {"rotate": 90}),
    "hevc-mov": (".mov", "libx265", "yuv420p", {"g": "10", "x265-params": "log-level=none"}, {}),
    "mjpeg-avi": (".avi", "mjpeg", "yuvj420p", {}, {}),
    "xvid-avi": (".avi", "mpeg4", "yuv420p", {"g": "10", "bf": "1"}, {"tag": "XVID"}),
    "vp9-webm": (".webm", "libvpx-vp9", "yuv420p", {"g": "10", "deadline": "realtime"},
                 {"audio": "libopus"}),
    "ffv1-mkv": (".mkv", "ffv1", "yuv444p", {"g": "10"}, {}),
}


def _encode(path, codec, pix_fmt, options, extra) -> None:
    with av.open(str(path), "w") as out:
        vs = out.add_stream(codec, rate=25, options=options)
        vs.width, vs.height, vs.pix_fmt = W, H, pix_fmt
        if extra.get("tag"):
            vs.codec_context.codec_tag = extra["tag"]
        if extra.get("rotate"):
            vs.set_display_rotation(extra["rotate"])
        if extra.get("vfr"):
            vs.codec_context.time_base = Fraction(1, 1000)
        aus = out.add_stream(extra["audio"], rate=48000) if extra.get("audio") else None
        t = 0
        for i in range(N):
            fr = av.VideoFrame.from_ndarray(_picture(i), format="rgb24")
            if extra.get("vfr"):
                fr.pts, fr.time_base = t, Fraction(1, 1000)
                t += (40, 20, 80, 40, 33)[i % 5]      # irregular frame durations, ms
            for pkt in vs.encode(fr):
                out.mux(pkt)
        for pkt in vs.encode():
            out.mux(pkt)
        if aus is not None:
            n = aus.codec_context.frame_size or 1024
            for k in range(0, int(48000 * N / 25), n):
                samples = (0.1 * np.sin(np.arange(k, k + n) * 0.05)).astype(np.float32)
                af = av.AudioFrame.from_ndarray(samples[None, :], format="flt", layout="mono")
                af.sample_rate, af.pts = 48000, k
                for pkt in aus.encode(af):
                    out.mux(pkt)
            for pkt in aus.encode():
                out.mux(pkt)


def _sequential(path) -> list[np.ndarray]:
    with av.open(str(path)) as c:
        frames = []
        for fr in c.decode(c.streams.video[0]):
            rgb = fr.to_ndarray(format="rgb24")
            frames.append(np.rot90(rgb, (fr.rotation or 0) // 90) if fr.rotation else rgb)
    return frames


@pytest.fixture(scope="module")
def videos(tmp_path_factory):
    d = tmp_path_factory.mktemp("matrix")
    paths = {}
    for name, (suffix, codec, pix_fmt, options, extra) in CASES.items():
        paths[name] = d / f"{name}{suffix}"
        _encode(paths[name], codec, pix_fmt, options, extra)
    return paths


@pytest.mark.parametrize("name", list(CASES))
def test_random_access_equals_sequential_decode(videos, name):
    path = videos[name]
    seq = _sequential(path)
    assert len(seq) == N
    order = [0, N - 1, 1, *np.random.default_rng(1).permutation(N), N - 1, 0]
    with VideoReader(path) as r:
        assert len(r) == N and r.info.n_frames == N
        for i in order:
            assert np.array_equal(r.frame(int(i)), seq[i]), f"{name}: frame {i}"
        assert np.array_equal(np.stack(list(r.iter_frames(5, 15))), np.stack(seq[5:15]))
    if CASES[name][4].get("audio"):
        assert probe(path).has_audio


def test_lossless_frames_are_the_pictures_written(videos):
    """FFV1 in 4:4:4 is lossless up to the RGB <-> YUV rounding: a check on the pictures
    themselves, not only on agreement between two ways of decoding."""
    with VideoReader(videos["ffv1-mkv"]) as r:
        for i in (0, 17, N - 1):
            assert np.abs(r.frame(i).astype(int) - _picture(i)).max() <= 3


def test_rotated_phone_video_is_shown_upright(videos):
    """A 90-degree display matrix (a phone held upright): frames and sizes come back as shown."""
    info = probe(videos["h264-mp4-rotated"])
    assert (info.rotation, info.width, info.height) == (90, H, W)
    with VideoReader(videos["h264-mp4-rotated"]) as r:
        f = r.frame(3)
        assert f.shape == (W, H, 3)
        # the moving yellow block is near the top of the unrotated picture: counter-clockwise
        # it ends up near the left edge
        yellow = (f[..., 0] > 200) & (f[..., 1] > 200) & (f[..., 2] < 120)
        assert yellow.any() and np.nonzero(yellow)[1].max() < 30


@pytest.mark.parametrize("kind", ["text", "image", "audio"])
def test_inputs_that_are_not_video_are_refused(tmp_path, kind):
    from PIL import Image

    if kind == "text":
        path = tmp_path / "notes.txt"
        path.write_text("A transcript, not a video.\n" * 40)
        expected = "a text file, not a video"
    elif kind == "image":
        png = tmp_path / "face.png"
        Image.fromarray(_picture(0)).save(png)
        path = tmp_path / "face.mp4"
        shutil.copy(png, path)
        expected = "a still image"
    else:
        path = tmp_path / "speech.wav"
        with av.open(str(path), "w") as out:
            s = out.add_stream("pcm_s16le", rate=16000)
            af = av.AudioFrame.from_ndarray(np.zeros((1, 1600), np.int16), format="s16",
                                            layout="mono")
            af.sample_rate = 16000
            for pkt in s.encode(af):
                out.mux(pkt)
        expected = "has no video stream"
    for opener in (probe, VideoReader):
        with pytest.raises(VideoError) as info:
            opener(path)
        msg = str(info.value)
        assert msg.startswith(str(path)) and expected in msg and "\n" not in msg
