"""Tests for core.media.video: writing H.264/AAC mp4, probing, audio, exact random frame access."""
from __future__ import annotations

import os
import wave

import av
import cv2
import numpy as np
import pytest

from core.media import (Cancelled, VideoError, VideoReader, probe, read_audio, write_video,
                        write_wav)

RATE = 16000


def tone(seconds=2.0, freq=440.0, rate=RATE, amp=0.5):
    t = np.arange(int(round(seconds * rate))) / rate
    return (amp * np.sin(2 * np.pi * freq * t)).astype(np.float32)


def grey_frames(n, h=48, w=64):
    for i in range(n):
        yield np.full((h, w, 3), (i * 5) % 256, np.uint8)


N_BITS = 8


def coded_frame(i, h=64, w=128):
    """A frame whose top row of 16x16 blocks spells ``i`` in binary (white = 1), over a
    moving gradient so that the encoder makes real P/B-frames."""
    yy, xx = np.mgrid[:h, :w]
    f = np.stack([(xx * 2 + i * 3) % 256, (yy * 3 + i) % 256, (xx + yy + 2 * i) % 256], -1)
    f = (f // 2 + 64).astype(np.uint8)
    for b in range(N_BITS):
        f[:16, b * 16:(b + 1) * 16] = 255 if (i >> b) & 1 else 0
    return f


def decode_index(frame):
    return sum(1 << b for b in range(N_BITS) if frame[2:14, b * 16 + 2:b * 16 + 14].mean() > 128)


def plain_decode(path):
    """Sequential full decode with bare PyAV (independent of VideoReader)."""
    with av.open(str(path)) as c:
        return [f.to_ndarray(format="rgb24") for f in c.decode(c.streams.video[0])]


def leftovers(folder):
    return [p.name for p in folder.iterdir() if p.name.endswith(".tmp")]


# -------------------------------------------------------------------------------- probe, audio
def test_probe_and_audio_tone(tmp_path):
    path = tmp_path / "a.mp4"
    info = write_video(path, grey_frames(50), 25, audio=tone(2.0), audio_rate=RATE)
    assert info == probe(path)
    assert (info.n_frames, info.fps, info.width, info.height) == (50, 25.0, 64, 48)
    assert info.duration == pytest.approx(2.0)
    assert info.has_audio and info.audio_rate == RATE
    assert info.video_codec == "h264" and info.audio_codec == "aac"
    assert abs(info.audio_duration - 2.0) <= 0.040

    samples, rate = read_audio(path)
    assert rate == RATE and samples.dtype == np.float32 and samples.ndim == 1
    assert abs(len(samples) / rate - 2.0) <= 0.040
    spec = np.abs(np.fft.rfft(samples * np.hanning(len(samples))))
    peak = np.fft.rfftfreq(len(samples), 1 / rate)[np.argmax(spec)]
    assert abs(peak - 440.0) <= 2.0
    assert 0.35 < np.abs(samples[2000:-2000]).max() < 0.65


def test_audio_from_wav_path_and_resampled_rate(tmp_path):
    wav = tmp_path / "voice.wav"
    write_wav(wav, tone(1.0, 300.0), RATE)
    info = write_video(tmp_path / "w.mp4", grey_frames(25), 25, audio=wav)
    assert info.has_audio and info.audio_rate == RATE
    assert abs(info.audio_duration - 1.0) <= 0.040
    # 21000 Hz is not an AAC rate: resampled to 48 kHz, same duration and pitch
    info = write_video(tmp_path / "r.mp4", grey_frames(25), 25, audio=tone(1.0, 300.0, 21000),
                       audio_rate=21000)
    assert info.audio_rate == 48000 and abs(info.audio_duration - 1.0) <= 0.040
    s, r = read_audio(tmp_path / "r.mp4")
    assert r == 48000
    peak = np.fft.rfftfreq(len(s), 1 / r)[np.argmax(np.abs(np.fft.rfft(s)))]
    assert abs(peak - 300.0) <= 3.0


def test_no_audio(tmp_path):
    path = tmp_path / "silent.mp4"
    info = write_video(path, grey_frames(10), 25)
    assert not info.has_audio and info.audio_rate is None and info.audio_duration == 0.0
    with pytest.raises(VideoError, match="silent.mp4.*no audio"):
        read_audio(path)


def test_wav_round_trip(tmp_path):
    x = tone(0.5, 1000.0, 22050, amp=0.8)
    x[10] = 3.0  # clipped to full scale
    path = tmp_path / "t.wav"
    write_wav(path, x, 22050)
    with wave.open(str(path), "rb") as w:
        assert (w.getnchannels(), w.getsampwidth(), w.getframerate()) == (1, 2, 22050)
        back = np.frombuffer(w.readframes(w.getnframes()), "<i2") / 32767.0
    assert len(back) == len(x)
    assert back[10] == 1.0
    x[10] = 1.0
    np.testing.assert_allclose(back, x, atol=1 / 32767)
    assert leftovers(tmp_path) == []
    s, r = read_audio(path)  # read_audio reads plain audio files too
    assert r == 22050 and np.allclose(s, x, atol=2e-4)


# ------------------------------------------------------------------------------ random access
@pytest.mark.parametrize("gop", [1, 2, 3, 7, 250])
def test_random_access_is_exact(tmp_path, gop):
    n = 120
    path = tmp_path / f"coded_{gop}.mp4"
    write_video(path, (coded_frame(i) for i in range(n)), 25, keyframe_interval=gop, n_frames=n)
    reference = plain_decode(path)
    assert len(reference) == n
    assert [decode_index(f) for f in reference] == list(range(n))
    order = np.random.default_rng(gop).permutation(n).tolist() + [0, n - 1, 5, 5, 4]
    with VideoReader(path) as reader:
        assert len(reader) == n and reader.info.n_frames == n
        for i in order:
            f = reader.frame(i)
            assert f.shape == (64, 128, 3) and f.dtype == np.uint8
            assert decode_index(f) == i
            assert np.array_equal(f, reference[i]), i
        assert np.array_equal(reader.frame(-1), reference[-1])
        seq = list(reader.iter_frames())
        assert all(np.array_equal(a, b) for a, b in zip(seq, reference)) and len(seq) == n
        part = list(reader.iter_frames(30, 40))
        assert all(np.array_equal(a, reference[30 + k]) for k, a in enumerate(part))


def test_sequential_reads_do_not_seek(tmp_path):
    path = tmp_path / "seq.mp4"
    write_video(path, (coded_frame(i) for i in range(100)), 25, keyframe_interval=25)
    with VideoReader(path) as reader:
        reader.frame(40)
        seeks = reader.n_seeks
        for i in range(41, 100):  # crosses keyframes at 50 and 75: still no seek
            assert decode_index(reader.frame(i)) == i
        assert reader.n_seeks == seeks
        reader.frame(10)  # backwards: must seek
        assert reader.n_seeks == seeks + 1
        reader.frame(90)  # far ahead (another GOP): seeks instead of decoding 80 frames
        assert reader.n_seeks == seeks + 2


def test_out_of_range_and_closed(tmp_path):
    path = tmp_path / "short.mp4"
    write_video(path, grey_frames(10), 25)
    reader = VideoReader(path)
    for bad in (10, 11, -11, 1.5):
        with pytest.raises(VideoError, match=rf"{bad}.*10 frames"):
            reader.frame(bad)
    reader.close()
    with pytest.raises(VideoError, match="closed"):
        reader.frame(0)


def test_opencv_reads_the_file(tmp_path):
    path = tmp_path / "cv.mp4"
    write_video(path, (coded_frame(i) for i in range(37)), 25, audio=tone(1.5), audio_rate=RATE)
    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened()
    n = 0
    while True:
        ok, bgr = cap.read()
        if not ok:
            break
        assert bgr.shape == (64, 128, 3) and decode_index(bgr[:, :, ::-1]) == n
        n += 1
    cap.release()
    assert n == 37


def test_odd_size_is_padded_by_edge_replication(tmp_path):
    yy, xx = np.mgrid[:49, :65]  # odd both ways; smooth content (4:2:0 chroma blurs edges)
    frames = [np.stack([xx * 3 + i, yy * 4, (xx + yy) * 2], -1).astype(np.uint8) for i in range(5)]
    info = write_video(tmp_path / "odd.mp4", frames, 25, crf=0)
    assert (info.width, info.height) == (66, 50)
    with VideoReader(tmp_path / "odd.mp4") as reader:
        f = reader.frame(2).astype(int)
    assert np.abs(f[:49, :65] - frames[2]).mean() < 4
    assert np.abs(f[49, :65] - frames[2][48]).mean() < 4  # bottom row repeats the last row
    assert np.abs(f[:49, 65] - frames[2][:, 64]).mean() < 4


# ----------------------------------------------------------------------------------- failures
@pytest.mark.parametrize("kind", ["random", "empty", "text", "missing", "truncated", "folder"])
def test_unreadable_files(tmp_path, kind):
    path = tmp_path / f"bad_{kind}.mp4"
    if kind == "random":
        path.write_bytes(np.random.default_rng(3).bytes(20000))
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "text":
        path.write_text("this is not a video\n" * 50)
    elif kind == "truncated":
        good = tmp_path / "good.mp4"
        write_video(good, grey_frames(30), 25)
        path.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    elif kind == "folder":
        path.mkdir()
    for fn in (probe, VideoReader, read_audio):
        with pytest.raises(VideoError, match=f"bad_{kind}.mp4"):
            fn(path)


@pytest.mark.parametrize("seed", range(6))
def test_random_bytes_never_raise_raw_av_errors(tmp_path, seed):
    path = tmp_path / "noise.mp4"
    path.write_bytes(np.random.default_rng(seed).bytes(4000 + 3000 * seed))
    with pytest.raises(VideoError, match="noise.mp4"):
        VideoReader(path)


def test_audio_only_file_has_no_video_stream(tmp_path):
    wav = tmp_path / "speech.wav"
    write_wav(wav, tone(0.2), RATE)
    with pytest.raises(VideoError, match="speech.wav: has no video stream"):
        probe(wav)


def test_inconsistent_size_leaves_no_file(tmp_path):
    path = tmp_path / "out.mp4"
    frames = [np.zeros((100, 100, 3), np.uint8)] * 3 + [np.zeros((90, 100, 3), np.uint8)]
    with pytest.raises(VideoError, match="frame 3 is 100x90 but the video is 100x100"):
        write_video(path, frames, 25)
    assert not path.exists() and leftovers(tmp_path) == []
    # an existing file is kept intact by a failed overwrite
    write_video(path, grey_frames(5), 25)
    before = path.read_bytes()
    with pytest.raises(VideoError, match="frame 1 has dtype float64"):
        write_video(path, [np.zeros((48, 64, 3), np.uint8), np.zeros((48, 64, 3))], 25)
    assert path.read_bytes() == before and leftovers(tmp_path) == []
    with pytest.raises(VideoError, match="frame 0 has shape"):
        write_video(path, [np.zeros((48, 64), np.uint8)], 25)
    with pytest.raises(VideoError, match="no frames"):
        write_video(tmp_path / "none.mp4", [], 25)
    assert not (tmp_path / "none.mp4").exists()


def test_cancel_and_progress(tmp_path):
    path = tmp_path / "cancelled.mp4"
    seen = []
    with pytest.raises(Cancelled):
        write_video(path, grey_frames(40), 25, audio=tone(1.6), audio_rate=RATE, n_frames=40,
                    progress=lambda f, m: seen.append(f), cancel=lambda: len(seen) >= 20)
    assert len(seen) == 20 and not path.exists() and leftovers(tmp_path) == []

    fractions = []
    write_video(path, list(grey_frames(20)), 25, progress=lambda f, m: fractions.append(f))
    assert fractions == sorted(fractions) and fractions[-1] == 1.0 and len(fractions) >= 20
    assert path.exists() and os.listdir(tmp_path) == ["cancelled.mp4"]


GRID = os.path.join(os.path.dirname(__file__), "..", "sample_data", "grid-s1")


@pytest.mark.parametrize("clip", ["bbaf3s", "bbal7s", "swwv6n"])
def test_random_access_is_exact_on_grid_mpeg1(clip):
    """GRID's MPEG-1 program streams (a real talker; GRID corpus, CC BY 4.0): a seek to a
    keyframe's exact timestamp lands one GOP late, so frames 0-11 were once undecodable. Every
    frame read in a shuffled order equals the sequential decode."""
    path = os.path.join(GRID, f"{clip}.mpg")
    with av.open(path) as c:
        seq = [f.to_ndarray(format="rgb24") for f in c.decode(c.streams.video[0])]
    order = np.random.default_rng(0).permutation(len(seq))
    with VideoReader(path) as r:
        assert len(r) == len(seq) >= 74
        for i in [0, 11, 12, len(seq) - 1, *order]:
            assert np.array_equal(r.frame(int(i)), seq[i]), f"{clip} frame {i}"
