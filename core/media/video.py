"""Video (+ audio) files: probe, write H.264/AAC mp4, read audio, exact random frame access.

Everything goes through PyAV (FFmpeg). Every failure caused by a file is reported as
:class:`VideoError` whose message starts with the file name; raw ``av`` exceptions never escape.

Conventions
-----------
* Frames are ``(H, W, 3)`` uint8 **RGB** arrays (row = y, column = x).
* H.264 in yuv420p needs an even width and height: :func:`write_video` pads an odd-sized frame
  by **one pixel on the right and/or bottom, replicating the edge** (so a 65x49 input becomes a
  66x50 video; crop ``[:49, :65]`` after reading to get the original back).
* Audio is handled as mono float32 samples in [-1, 1] plus a sample rate in Hz.
* AAC adds encoder priming (1024 samples) and pads the last frame; the mp4 edit list records
  the real duration. ``VideoInfo.audio_duration`` is that edit-list duration (the audio stream's
  duration), and :func:`read_audio` drops the priming (FFmpeg does) and trims the padding to it.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
import wave
from bisect import bisect_right
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Iterable, Iterator, Optional, Union

import av
import numpy as np

from core.media.atomic import FILE_MODE, atomic_open
from core.media.progress import CancelFn, ProgressFn, Reporter

__all__ = ["VideoError", "VideoInfo", "probe", "write_video", "read_audio", "write_wav",
           "VideoReader", "set_decode_threads", "ffmpeg_words"]

_COUNTED = frozenset({"mpeg", "mpegts", "mpegvideo", "mpeg1video", "m2v"})
_MP4_FAMILY = ("mov", "mp4")
#: containers that carry a display matrix (phone rotation); others are not decoded to look
_ROTATABLE = frozenset({"mov", "mp4", "matroska"})
_AAC_RATES = (96000, 88200, 64000, 48000, 44100, 32000, 24000, 22050, 16000, 12000, 11025, 8000,
              7350)
#: decoder threads of the readers opened from now on (None: FFmpeg's choice, a thread per core)
_DECODE_THREADS: Optional[int] = None


def set_decode_threads(n: Optional[int]) -> None:
    """Decode the videos :class:`VideoReader` opens from now on with ``n`` threads (None:
    FFmpeg's choice). Tracking workers, one per core, use 1: a GRID frame (360x288 MPEG-1)
    decodes in 0.17 against 0.21 ms idle, and slice threads handing each frame around cores
    that are busy anyway cost more under load. The frames are the same (decoding is exact)."""
    global _DECODE_THREADS
    _DECODE_THREADS = None if n is None else max(int(n), 1)


def _threads(stream) -> None:
    """Apply :func:`set_decode_threads` to ``stream`` before its decoder opens."""
    if _DECODE_THREADS is not None:
        stream.codec_context.thread_count = _DECODE_THREADS




class VideoError(ValueError):
    """A video or audio file cannot be read or written; the message names the file."""


@dataclass(frozen=True)
class VideoInfo:
    """What :func:`probe` finds in a video file (sizes in pixels, times in seconds)."""

    path: str
    width: int
    height: int
    fps: float                  # average frame rate, frames per second
    n_frames: int               # exact number of video frames
    duration: float             # video duration, n_frames / fps
    has_audio: bool
    audio_rate: Optional[int]   # Hz; None without audio
    audio_duration: float       # without AAC priming/padding; 0.0 without audio
    video_codec: str            # FFmpeg codec name, e.g. "h264"
    audio_codec: Optional[str]  # e.g. "aac"; None without audio
    rotation: int = 0           # display rotation applied to every frame, degrees ccw


# ----------------------------------------------------------------------------------- helpers
#: FFmpeg's messages a user meets, in words ({kind}: "file", or "video file" ...)
_FFMPEG_WORDS = (("Invalid data found", "not a {kind} PyAV/FFmpeg can read: invalid data"),
                 ("No such file", "no such file"),
                 ("Permission denied", "permission denied (cannot read it)"),
                 ("End of file", "not a {kind} PyAV/FFmpeg can read: it ends before its "
                                 "first frame"))


def ffmpeg_words(exc: BaseException, path=None, what: str | None = None) -> str:
    """PyAV/FFmpeg's error ``exc`` in words, without its errno and the file's path (which the
    caller names): "not a file PyAV/FFmpeg can read: invalid data" (``what="video"``: "not
    a video file ...") for "[Errno 1094995529] Invalid data found when processing input:
    '/path/bad.mp4'"."""
    import re

    text = str(exc)
    kind = f"{what} file" if what else "file"
    for known, words in _FFMPEG_WORDS:
        if known in text:
            return words.format(kind=kind)
    if path is not None:
        text = text.replace(f": '{path}'", "").replace(f"{path}: ", "").replace(
            str(path), Path(path).name)
    return re.sub(r"\[Errno -?\d+\]\s*", "", text)


def _open(path, what: str = "video"):
    """Open ``path`` for reading with PyAV, turning every failure into :class:`VideoError`."""
    p = Path(path)
    if not p.exists():
        raise VideoError(f"{p}: no such file")
    if p.is_dir():
        raise VideoError(f"{p}: is a folder, not a {what} file")
    if p.stat().st_size == 0:
        raise VideoError(f"{p}: not a readable {what} (empty file)")
    try:
        return av.open(str(p), "r")
    except (av.FFmpegError, OSError, ValueError, UnicodeDecodeError) as exc:
        raise VideoError(f"{p}: not a readable {what} ({ffmpeg_words(exc, p)})") from exc


#: FFmpeg opens almost anything: text through its tty demuxer as "ansi" video, a still image
#: through an image demuxer. Media is decided by the stream's codec and the demuxer, not by
#: whether FFmpeg opens the file.
_TEXT_CODECS = frozenset({"ansi", "bintext", "xbin", "idf", "tty", "text", "subrip", "ass"})
_IMAGE_DEMUXERS = frozenset({"image2", "image2pipe", "apng", "webp_pipe"})


def _video_stream(container, path):
    """The first video stream; :class:`VideoError` if there is none or if the file is text or
    a still image that FFmpeg presents as video."""
    if not container.streams.video:
        what = " (audio only)" if container.streams.audio else ""
        raise VideoError(f"{path}: has no video stream{what}; not a video")
    vs = container.streams.video[0]
    fmt, codec = container.format.name.split(",")[0], vs.codec_context.name
    if fmt == "tty" or codec in _TEXT_CODECS:
        raise VideoError(f"{path}: a text file, not a video")
    if fmt in _IMAGE_DEMUXERS or fmt.endswith("_pipe"):
        raise VideoError(f"{path}: a still image ({codec}), not a video; import a folder of "
                         "images instead")
    return vs


def _rotation(container, stream) -> int:
    """The display rotation of the video in degrees counter-clockwise (0, 90, 180 or 270), as
    phones record it (a display matrix, read from the first decoded frame); 0 if none."""
    try:
        container.seek(0)
        for fr in container.decode(stream):
            return int(round((getattr(fr, "rotation", 0) or 0) / 90.0)) % 4 * 90
    except av.FFmpegError:
        pass
    return 0


def _rate(stream) -> Optional[Fraction]:
    rates = [r for r in (stream.average_rate, stream.guessed_rate, stream.base_rate) if r]
    return Fraction(rates[0]) if rates else None


def _stream_seconds(stream) -> Optional[float]:
    ok = stream.duration is not None and stream.time_base is not None and stream.duration > 0
    return float(stream.duration * stream.time_base) if ok else None


def _count_packets(container, stream) -> list:
    """Demux (without decoding) all packets of ``stream``: list of (pts, is_keyframe)."""
    return [(pkt.pts if pkt.pts is not None else pkt.dts, bool(pkt.is_keyframe))
            for pkt in container.demux(stream) if pkt.size]  # size 0: the flush packet


def _info(container, path, n_frames: Optional[int] = None) -> VideoInfo:
    vs = _video_stream(container, path)
    rate = _rate(vs)
    if n_frames is None:
        n_frames = vs.frames
        secs = _stream_seconds(vs)
        trusted = (container.format.name.split(",")[0] in _MP4_FAMILY and n_frames > 0
                   and rate is not None and secs is not None
                   and abs(n_frames - secs * float(rate)) < 1.5)
        if not trusted:  # no reliable count in the header: demux packets (no decode)
            n_frames = len(_count_packets(container, vs))
    fps = float(rate) if rate else 0.0
    duration = n_frames / fps if fps else (_stream_seconds(vs) or 0.0)
    fmt = container.format.name.split(",")[0]
    rotation = _rotation(container, vs) if n_frames and fmt in _ROTATABLE else 0
    width, height = int(vs.codec_context.width), int(vs.codec_context.height)
    if rotation in (90, 270):
        width, height = height, width
    audio = container.streams.audio[0] if container.streams.audio else None
    a_rate = int(audio.codec_context.sample_rate) if audio is not None else None
    a_dur = 0.0
    if audio is not None:
        a_dur = _stream_seconds(audio)
        if a_dur is None:  # no duration in the header: sum the packet durations
            container.seek(0)
            a_dur = sum((p.duration or 0) for p in container.demux(audio)) * float(audio.time_base)
    return VideoInfo(path=str(path), width=width, height=height, fps=fps, n_frames=int(n_frames),
                     duration=float(duration), has_audio=audio is not None, audio_rate=a_rate,
                     audio_duration=float(a_dur), video_codec=vs.codec_context.name,
                     audio_codec=audio.codec_context.name if audio is not None else None,
                     rotation=rotation)


def probe(path: Union[str, os.PathLike]) -> VideoInfo:
    """Describe a video file without decoding it (:class:`VideoError` if it is missing,
    unreadable or has no video stream). ``n_frames`` comes from the mp4 sample table when that
    agrees with the stream duration and frame rate, else from counting demuxed packets."""
    container = _open(path)
    try:
        return _info(container, Path(path))
    except av.FFmpegError as exc:
        raise VideoError(f"{path}: not a readable video ({ffmpeg_words(exc, path)})") from exc
    finally:
        container.close()


# ------------------------------------------------------------------------------------- audio
def read_audio(path: Union[str, os.PathLike]) -> tuple[np.ndarray, int]:
    """The audio of a video (or audio) file as mono float32 samples.

    Returns
    -------
    samples : (n_samples,) float32 in [-1, 1], channels averaged; AAC priming and end padding
        removed (trimmed to the stream's edit-list duration).
    rate : sample rate in Hz.

    Raises
    ------
    VideoError
        The file is unreadable or has no audio stream (the message names the file).
    """
    container = _open(path, "audio")
    try:
        if not container.streams.audio:
            raise VideoError(f"{path}: has no audio stream")
        st = container.streams.audio[0]
        rate = int(st.codec_context.sample_rate)
        res = av.AudioResampler(format="flt", layout="mono", rate=rate)
        chunks = []
        for frame in container.decode(st):
            frame.pts = None  # let the resampler run on sample counts, not timestamps
            chunks.extend(f.to_ndarray().reshape(-1) for f in res.resample(frame))
        chunks.extend(f.to_ndarray().reshape(-1) for f in res.resample(None))
        samples = np.concatenate(chunks).astype(np.float32) if chunks else np.zeros(0, np.float32)
        secs = _stream_seconds(st)
        if secs is not None:  # trim AAC end padding to the edit-list duration
            samples = samples[:int(round(secs * rate))]
        return samples, rate
    except av.FFmpegError as exc:
        raise VideoError(f"{path}: cannot decode audio ({exc})") from exc
    finally:
        container.close()


def write_wav(path: Union[str, os.PathLike], samples: np.ndarray, rate: int) -> None:
    """Write ``samples`` ((n,) mono or (n, channels) floats in [-1, 1], clipped) at ``rate`` Hz
    to ``path`` as 16-bit PCM wav, atomically, with the stdlib :mod:`wave`."""
    x = np.asarray(samples, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[1] < 1:
        raise ValueError(f"samples must be (n,) or (n, channels), got shape {x.shape}")
    pcm = np.round(np.clip(np.nan_to_num(x), -1.0, 1.0) * 32767.0).astype("<i2")
    with atomic_open(path, "wb") as fh:
        with wave.open(fh, "wb") as w:
            w.setnchannels(x.shape[1]), w.setsampwidth(2), w.setframerate(int(rate))
            w.writeframes(pcm.tobytes())


# ------------------------------------------------------------------------------------- write
def _check_frame(frame, i: int, size: Optional[tuple[int, int]], path) -> np.ndarray:
    a = np.asarray(frame)
    if a.ndim != 3 or a.shape[2] != 3:
        raise VideoError(f"{path}: frame {i} has shape {a.shape}; expected (H, W, 3) RGB")
    if a.dtype != np.uint8:
        raise VideoError(f"{path}: frame {i} has dtype {a.dtype}; expected uint8")
    if size is not None and a.shape[:2] != size:
        raise VideoError(f"{path}: frame {i} is {a.shape[1]}x{a.shape[0]} but the video is "
                         f"{size[1]}x{size[0]}")
    if a.shape[0] % 2 or a.shape[1] % 2:  # yuv420p: pad right/bottom by one edge pixel
        a = np.pad(a, ((0, a.shape[0] % 2), (0, a.shape[1] % 2), (0, 0)), mode="edge")
    return np.ascontiguousarray(a)


def _audio_input(audio, audio_rate) -> tuple[np.ndarray, int]:
    if isinstance(audio, (str, os.PathLike)):
        return read_audio(audio)
    x = np.asarray(audio, dtype=np.float32)
    if x.ndim != 1:
        raise ValueError(f"audio must be a (n_samples,) mono array, got shape {x.shape}")
    if audio_rate is None or int(audio_rate) <= 0:
        raise ValueError("audio_rate (Hz) is required with an audio array")
    return np.clip(np.nan_to_num(x), -1.0, 1.0), int(audio_rate)


def write_video(path: Union[str, os.PathLike], frames: Iterable[np.ndarray],
                fps: Union[float, Fraction], *,
                audio: Union[None, str, os.PathLike, np.ndarray] = None,
                audio_rate: Optional[int] = None, crf: int = 18, keyframe_interval: int = 25,
                progress: Optional[ProgressFn] = None, cancel: Optional[CancelFn] = None,
                n_frames: Optional[int] = None, preset: str = "veryfast") -> VideoInfo:
    """Write frames (and audio) to an H.264 (libx264, yuv420p) + AAC mp4, atomically.

    Parameters
    ----------
    path : destination ``.mp4``. Written to a temporary file beside it and renamed at the end:
        on any error or cancellation nothing is left under ``path`` (an old file stays).
    frames : iterable of (H, W, 3) uint8 RGB arrays, all the same size; consumed lazily. Odd H
        or W: padded by one pixel on the bottom/right by edge replication.
    fps : frame rate in frames per second (float or Fraction; 29.97 -> 2997/100).
    audio : a path to an audio file (wav...; decoded and averaged to mono) or a (n_samples,)
        float32 mono array in [-1, 1] with ``audio_rate``. ``None``: no audio stream.
    audio_rate : sample rate in Hz of an audio array. Kept if AAC supports it (16 kHz is fine),
        otherwise resampled to 48 kHz.
    crf : x264 constant rate factor (0 lossless .. 51; 18 is visually lossless).
    keyframe_interval : maximum GOP length in frames; bounds the cost of a random seek.
    progress, cancel : see :mod:`core.media.progress`; ``cancel()`` is polled every frame.
    n_frames : expected frame count, for progress (defaults to ``len(frames)`` if it has one).
    preset : x264 preset; ``"veryfast"`` is ~0.7 ms per 256x256 frame on 2 cores. Audio uses
        FFmpeg's native AAC encoder with ``aac_coder=fast`` (2.5x faster than the default
        ``twoloop``; ~69 kbit/s for 16 kHz mono, ample for speech).

    Returns the :class:`VideoInfo` of the written file. Raises :class:`VideoError` if a frame
    has the wrong shape, dtype or size (the message names its index) or there are no frames;
    :class:`core.media.Cancelled` if ``cancel()`` returned True.
    """
    path = Path(path)
    rep = Reporter(progress, cancel)
    if n_frames is None and hasattr(frames, "__len__"):
        n_frames = len(frames)
    rate = Fraction(fps).limit_denominator(1001) if not isinstance(fps, Fraction) else fps
    if rate <= 0:
        raise ValueError(f"fps must be positive, got {fps}")
    samples = None
    if audio is not None:
        samples, a_rate = _audio_input(audio, audio_rate)
        if a_rate not in _AAC_RATES:
            samples, a_rate = _resample(samples, a_rate, 48000), 48000
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    container = None
    try:
        container = av.open(tmp, "w", format="mp4")
        vs = ast = size = None
        a_pos, i = 0, -1
        for i, frame in enumerate(frames):
            rep.step(i / n_frames if n_frames else 0.0, f"frame {i}")
            arr = _check_frame(frame, i, size, path)
            if vs is None:
                size = np.asarray(frame).shape[:2]
                vs = container.add_stream("libx264", rate=rate)
                vs.width, vs.height, vs.pix_fmt = arr.shape[1], arr.shape[0], "yuv420p"
                vs.options = {"crf": str(int(crf)), "g": str(int(keyframe_interval)),
                              "preset": preset}
                if samples is not None:
                    ast = container.add_stream("aac", rate=a_rate, layout="mono",
                                               options={"aac_coder": "fast"})
            vf = av.VideoFrame.from_ndarray(arr, format="rgb24")
            vf.pts = i
            for pkt in vs.encode(vf):
                container.mux(pkt)
            if ast is not None:  # interleave: audio up to the end of this video frame
                end = min(len(samples), int(round((i + 1) / rate * a_rate)))
                a_pos = _encode_audio(container, ast, samples, a_pos, end, a_rate)
        if vs is None:
            raise VideoError(f"{path}: no frames to write")
        rep.step(1.0 if n_frames is None else (i + 1) / max(n_frames, i + 1), "finishing")
        for pkt in vs.encode(None):
            container.mux(pkt)
        if ast is not None:
            _encode_audio(container, ast, samples, a_pos, len(samples), a_rate)
            for pkt in ast.encode(None):
                container.mux(pkt)
        container.close()
        container = None
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, FILE_MODE)  # mkstemp made it 0600; give it normal permissions
        os.replace(tmp, path)
    except av.FFmpegError as exc:
        raise VideoError(f"{path}: cannot write video ({exc})") from exc
    finally:
        if container is not None:
            with contextlib.suppress(Exception):
                container.close()
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
    info = probe(path)
    rep.step(1.0, "done")
    return info


def _resample(samples: np.ndarray, rate: int, new_rate: int) -> np.ndarray:
    res = av.AudioResampler(format="flt", layout="mono", rate=new_rate)
    fr = av.AudioFrame.from_ndarray(samples[None, :], format="flt", layout="mono")
    fr.sample_rate = rate
    out = [f.to_ndarray().reshape(-1) for f in res.resample(fr) + res.resample(None)]
    return np.concatenate(out).astype(np.float32)


def _encode_audio(container, stream, samples, start: int, end: int, rate: int) -> int:
    if end > start:
        fr = av.AudioFrame.from_ndarray(samples[None, start:end], format="flt", layout="mono")
        fr.sample_rate, fr.pts, fr.time_base = rate, start, Fraction(1, rate)
        for pkt in stream.encode(fr):
            container.mux(pkt)
    return max(start, end)


# -------------------------------------------------------------------------------------- read
class VideoReader:
    """Exact random access to the frames of a video file.

    On opening, the video packets are demuxed once (no decoding) to build a frame index ->
    pts table (sorted packet pts, so B-frames are handled) and the list of keyframes.
    ``frame(i)`` seeks to the keyframe at or before frame ``i`` and decodes forward; a request
    for a later frame of the same GOP (e.g. ``i + 1``) continues from the decoder's position
    without seeking. Frames equal those of a sequential full decode.

    Parameters
    ----------
    path : a video file. Raises :class:`VideoError` if it is unreadable or has no video.
    """

    def __init__(self, path: Union[str, os.PathLike]):
        self.path = Path(path)
        self._container = _open(self.path)
        try:
            self._stream = _video_stream(self._container, self.path)
            _threads(self._stream)
            packets = _count_packets(self._container, self._stream)
            if any(p is None for p, _ in packets):
                raise VideoError(f"{self.path}: video packets without timestamps")
            order = sorted(range(len(packets)), key=lambda k: packets[k][0])
            self._pts = [packets[k][0] for k in order]
            self._index = {p: i for i, p in enumerate(self._pts)}
            self._keys = [i for i, k in enumerate(order) if packets[k][1]] or [0]
            self._key_set = frozenset(self._keys)
            self._key_pts = [self._pts[k] for k in self._keys]
            # MPEG program / transport streams: decoded timestamps are not trusted after a seek
            self._counting_container = self._container.format.name.split(",")[0] in _COUNTED
            self.info = _info(self._container, self.path, n_frames=len(self._pts))
            self._quarter_turns = self.info.rotation // 90  # np.rot90 turns counter-clockwise
        except BaseException as exc:
            self._container.close()
            if isinstance(exc, av.FFmpegError):
                raise VideoError(f"{self.path}: not a readable video "
                                 f"({ffmpeg_words(exc, self.path)})") from exc
            raise
        self._decoder: Optional[Iterator] = None
        self._counting: Optional[bool] = None
        self._next = -1  # index of the next frame the decoder will deliver (-1: unknown)
        self.n_seeks = 0  # how many seeks were made (for tests and benchmarks)

    def __len__(self) -> int:
        return len(self._pts)

    def __enter__(self) -> "VideoReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release the file."""
        if self._container is not None:
            self._decoder = None
            self._container.close()
            self._container = None

    def _seek(self, key_pos: int, early: int = 0) -> None:
        """Position the decoder at keyframe number ``key_pos`` (an index into ``_keys``),
        aiming ``early`` ticks before its timestamp (MPEG streams land one GOP late when asked
        for a keyframe's exact pts); ``early < 0`` reopens the file and decodes from its start,
        which no container gets wrong."""
        self.n_seeks += 1
        self._counting = None  # decided by the first frame the seek delivers
        if early < 0:
            self._container.close()
            self._container = _open(self.path)
            self._stream = self._container.streams.video[0]
            _threads(self._stream)
            self._decoder, self._next, self._counting = self._container.decode(self._stream), 0, 0
            return
        target = self._pts[self._keys[key_pos]] - early
        self._container.seek(target, stream=self._stream, backward=True, any_frame=False)
        self._decoder = self._container.decode(self._stream)
        self._next = self._keys[key_pos]

    def frame(self, i: int) -> np.ndarray:
        """Frame ``i`` (0-based, presentation order; negative counts from the end) as an
        (H, W, 3) uint8 RGB array. :class:`VideoError` if ``i`` is out of range (the message
        gives ``i`` and the length) or decoding fails."""
        n = len(self._pts)
        if self._container is None:
            raise VideoError(f"{self.path}: reader is closed")
        if not isinstance(i, (int, np.integer)) or not -n <= i < n:
            raise VideoError(f"{self.path}: frame index {i} out of range for {n} frames")
        i = int(i) % n
        key_pos = bisect_right(self._keys, i) - 1
        try:
            early = 0
            if self._decoder is None or not (self._keys[key_pos] <= self._next <= i):
                self._seek(key_pos)
            while True:
                got = self._decode_until(i)
                if got is not None:
                    return got
                # the seek overshot (timestamp quirks): aim one tick early, then go back one
                # keyframe at a time, then decode from the start of the file
                if early == 0:
                    early = 1
                elif key_pos > 0:
                    key_pos -= 1
                elif early > 0:
                    early = -1
                else:
                    raise VideoError(f"{self.path}: frame {i} could not be decoded")
                self._seek(key_pos, early)
        except av.FFmpegError as exc:
            self._decoder, self._next = None, -1
            raise VideoError(f"{self.path}: cannot decode frame {i} ({exc})") from exc

    def _first_index(self, fr) -> Optional[int]:
        """The frame index of ``fr``, the first picture after a seek; None to skip it.

        Containers whose decoded timestamps are exact (mp4, mkv, webm, avi) give it by its pts.
        MPEG program and transport streams stamp the first pictures after a seek with shifted
        times, so there it is the keyframe nearest to its time, and the frames after it are
        counted, not looked up (leading pictures of an open GOP, which the decoder may emit
        before the keyframe, are skipped)."""
        idx = self._index.get(fr.pts)
        if not self._counting_container and idx is not None:
            self._counting = idx not in self._key_set
            return idx
        if not fr.key_frame:
            return None
        t = fr.pts if fr.pts is not None else 0
        k = bisect_right(self._key_pts, t)
        near = min((j for j in (k - 1, k) if 0 <= j < len(self._keys)),
                   key=lambda j: abs(self._key_pts[j] - t))
        self._counting = True
        return self._keys[near]

    def _decode_until(self, i: int) -> Optional[np.ndarray]:
        """Decode forward to frame ``i``; None if the decoder is already past it or at EOF."""
        for fr in self._decoder:
            if self._counting is None:
                idx = self._first_index(fr)
                if idx is None:
                    continue
            elif self._counting is not False:  # counting (0 after a reopen: from frame 0)
                idx = self._next
                self._counting = True
            else:
                idx = self._index.get(fr.pts)
                if idx is None:
                    continue  # a frame whose timestamp is not in the table (should not happen)
            self._next = idx + 1
            if idx == i:
                rgb = fr.to_ndarray(format="rgb24")  # a strided view when rows are padded
                return np.ascontiguousarray(np.rot90(rgb, self._quarter_turns)
                                            if self._quarter_turns else rgb)
            if idx > i:
                return None
        self._decoder, self._next = None, -1
        return None

    def iter_frames(self, start: int = 0, stop: Optional[int] = None) -> Iterator[np.ndarray]:
        """Yield frames ``start, start + 1, ..., stop - 1`` (one seek at most, then sequential)."""
        stop = len(self) if stop is None else min(int(stop), len(self))
        for i in range(int(start), stop):
            yield self.frame(i)
