"""Live: the talker's face speaking with sound as it arrives, frame by frame (no Qt).

:class:`LiveFace` takes 16 kHz samples in chunks (:meth:`LiveFace.push`, with the wall time
they arrived) and gives each video frame as soon as the sound it needs is in: frame ``t``
(time ``t / fps`` of the stream) needs the acoustic predictor's look-ahead
(:meth:`core.synthesis.acoustic.AcousticFeatures.lookahead_s`, 72 ms by default) after its
time. The features are computed incrementally, only for the new 10 ms frames (the MFCCs of a
slice are exactly the whole signal's: :mod:`core.synthesis.acoustic`), so the stream gives the
numbers a file gives. Each frame: one network evaluation, the causal smoother, the speech
coordinates to parameters (the non-speech part neutral), the 3 sd clamp, and the face drawn at
the talker's mean pose on black (:func:`core.synthesis.render.render_frames`).

Latency of a frame: the wall time it was drawn minus the wall time the sound at the frame's
time arrived. Here that is ``drawn - arrival of the sample that completed it + look-ahead``:
what the program adds after the sound reached it; the sound device's own buffering comes on top
(measured end to end through a PulseAudio null sink by ``bench/bench_audio_driven.py``).

:meth:`LiveFace.record` writes what was shown, with the sound, to an mp4.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from core.synthesis.acoustic_features import (DELTA, HOP, RATE, SMOOTH, WIN, AcousticFeatures,
                                              _deltas, _mfcc)

__all__ = ["LiveFace", "LiveFrame"]


@dataclass
class LiveFrame:
    """One frame: ``index``, ``params`` (K,) raw, ``image`` (H, W, 3) uint8 or None,
    ``ready`` wall time its sound was in, ``computed`` wall time the image was done."""

    index: int
    params: np.ndarray
    image: np.ndarray | None
    ready: float
    computed: float
    drawn: float | None = None


@dataclass(eq=False)
class LiveFace:
    """The streaming synthesiser (module docstring).

    ``predictor``: an acoustic :class:`core.synthesis.learned.Predictor`; ``codebook`` with its
    speech space; ``model`` the talker's face model (None: parameters only, no images);
    ``size`` (H, W) of the frames (None: the landmarks' extent of the neutral face, padded).
    """

    predictor: object
    codebook: object
    model: object = None
    fps: float = 25.0
    size: tuple | None = None
    render: bool = True
    keep_frames: bool = False
    samples: list = field(default_factory=list)
    n_samples: int = 0
    frames: list = field(default_factory=list)

    def __post_init__(self):
        from core.synthesis.unit_selection import mean_pose

        if getattr(self.predictor, "features", None) != "acoustic":
            raise ValueError("live synthesis needs the acoustic predictor "
                             "(workbench acoustic PROJECT trains it)")
        sp = self.codebook.speech
        if sp is None or self.predictor.n_speech != sp.n_speech:
            raise ValueError("the acoustic predictor does not match the codebook's speech "
                             "space: retrain it (workbench acoustic PROJECT)")
        info = self.predictor.info.get("acoustic", {})
        self.win = AcousticFeatures.from_info(info)
        self.smooth = float(info.get("smooth", SMOOTH))
        self.lookahead = self.win.lookahead_s()
        self._buf = np.zeros(0, np.float32)      # samples not yet fully used by MFCC frames
        self._buf_start = 0                      # stream index of _buf[0]
        self._c = np.zeros((0, 13), np.float32)  # MFCC rows so far
        self._state = None
        self._arrivals: list[tuple[int, float]] = []   # (stream samples so far, wall time)
        self.next_index = 0
        self.pose = mean_pose(self.codebook)
        self.lim = 3.0 * np.asarray(self.codebook.scale, float)
        if self.render and self.model is not None and self.size is None:
            from core.synthesis.render import _extent

            p0 = sp.from_coords(np.zeros((1, sp.n_speech)))
            self.size = _extent(self.model, p0, self.codebook.n_shape,
                                np.asarray(self.pose, float)[None])
        if self.model is not None:
            # parameters are affine in z_S (the non-speech part fixed): the appearance image
            # of a frame is a base plus n_speech images, not 41 modes' worth of products
            k = self.codebook.n_shape
            P0 = sp.from_coords(np.zeros((1, sp.n_speech)))[0]
            J = sp.from_coords(np.eye(sp.n_speech)) - P0
            pca = self.model.appearance.pca
            self._p0, self._J = P0, J
            self._app0 = pca.reconstruct(P0[k:]).astype(np.float32)
            self._appJ = (J[:, k:] @ pca.components).astype(np.float32)

    def warm_up(self) -> float:
        """Run every step of a frame once on silence (librosa's import and first call, the
        network, the drawing) without touching the stream; returns the seconds it took. Call
        it before the sound starts: the first frame otherwise stalls the caller for seconds
        (librosa's import under load), while the sound device's buffer fills with a backlog
        a live source never catches up on."""
        t0 = time.perf_counter()
        c = _mfcc(np.zeros(WIN + 4 * HOP, np.float32))
        w = self.win
        n = w.past + w.ahead + 1
        F = np.concatenate([np.repeat(c[:1], n, 0), np.zeros((n, c.shape[1]), np.float32)], 1)
        z = self.predictor.predict(F.reshape(1, -1))[0]
        if self.render and self.model is not None:
            params = self.codebook.speech.from_coords(z[None])[0]
            self._draw(np.clip(params, -self.lim, self.lim), z)
        return time.perf_counter() - t0

    # ------------------------------------------------------------------ input
    def push(self, x16: np.ndarray, arrived: float | None = None) -> None:
        """Append 16 kHz float samples that arrived at wall time ``arrived`` (now)."""
        x16 = np.asarray(x16, np.float32).ravel()
        if not len(x16):
            return
        self.samples.append(x16)
        self.n_samples += len(x16)
        self._arrivals.append((self.n_samples, time.time() if arrived is None else arrived))
        self._buf = np.concatenate([self._buf, x16])
        k_have = len(self._c)
        k_avail = (self.n_samples - WIN) // HOP + 1 if self.n_samples >= WIN else 0
        if k_avail > k_have:
            lo = k_have * HOP - self._buf_start
            hi = (k_avail - 1) * HOP + WIN - self._buf_start
            new = _mfcc(self._buf[lo:hi])
            self._c = np.concatenate([self._c, new[:k_avail - k_have]])
            keep_from = k_avail * HOP - self._buf_start
            self._buf = self._buf[keep_from:]
            self._buf_start += keep_from

    def _frame_ready(self, t: int) -> bool:
        kc = int(self.win.centre(np.array([t / self.fps]))[0])
        return kc + self.win.ahead + DELTA < len(self._c)

    def _arrival_of(self, t: int) -> float:
        """Wall time the last sample frame ``t`` needs arrived."""
        kc = int(self.win.centre(np.array([t / self.fps]))[0])
        need = (kc + self.win.ahead + DELTA) * HOP + WIN
        for n, w in self._arrivals:
            if n >= need:
                return w
        return self._arrivals[-1][1]

    # ------------------------------------------------------------------ output
    def available(self) -> int:
        """Frames whose sound is in and that have not been taken yet."""
        n = 0
        while self._frame_ready(self.next_index + n):
            n += 1
        return n

    def _window(self, t: int) -> np.ndarray:
        w = self.win
        kc = int(w.centre(np.array([t / self.fps]))[0])
        k = np.clip(np.arange(kc - w.past, kc + w.ahead + 1), 0, None)
        lo, hi = int(k.min()), int(k.max()) + 1
        d = _deltas(self._c, lo, hi)
        F = np.concatenate([self._c[lo:hi], d], axis=1)
        return F[k - lo].reshape(1, -1)

    def next_frame(self) -> LiveFrame | None:
        """The next frame if its sound is in (None otherwise), image drawn when rendering."""
        t = self.next_index
        if not self._frame_ready(t):
            return None
        ready = self._arrival_of(t)
        z = self.predictor.predict(self._window(t))[0]
        self._state = z if self._state is None else \
            self.smooth * self._state + (1 - self.smooth) * z
        params = np.clip(self.codebook.speech.from_coords(self._state[None])[0], -self.lim,
                         self.lim)
        image = None
        if self.render and self.model is not None:
            image = self._draw(params, self._state)
        fr = LiveFrame(t, params, image, ready, time.time())
        self.next_index += 1
        if self.keep_frames:
            self.frames.append(fr)
        return fr

    def _draw(self, params: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The face of ``params`` (as :func:`core.synthesis.render.render_frames` on black)."""
        from core.synthesis.evaluation import landmark_track

        k = self.codebook.n_shape
        if np.allclose(params, self._p0 + z @ self._J):       # not clamped: the fast route
            app = self._app0 + z.astype(np.float32) @ self._appJ
        else:
            app = self.model.appearance.pca.reconstruct(params[k:])
        pts = landmark_track(self.model, params[None, :k], np.asarray(self.pose, float)[None])
        img, _ = self.model.appearance.warp.from_base(app.reshape(-1, 3), pts[0], self.size)
        return (np.clip(img, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)

    def skip(self) -> int:
        """Drop every frame that is ready but the newest (catching up); returns how many."""
        n = self.available()
        for _ in range(max(n - 1, 0)):
            self.next_frame_params_only()
        return max(n - 1, 0)

    def next_frame_params_only(self):
        render, self.render = self.render, False
        try:
            return self.next_frame()
        finally:
            self.render = render

    # ------------------------------------------------------------------ recording
    def audio(self) -> np.ndarray:
        """Every sample pushed so far (16 kHz float32)."""
        return np.concatenate(self.samples) if self.samples else np.zeros(0, np.float32)

    def record(self, path, frames=None) -> object:
        """Write the frames shown (``frames``, default the kept ones) with the sound heard to
        an H.264 + AAC mp4; returns its :class:`core.media.VideoInfo`."""
        from core.media.video import write_video

        frames = self.frames if frames is None else frames
        imgs = [f.image for f in frames if f.image is not None]
        if not imgs:
            raise ValueError("nothing was shown to record")
        n = len(imgs)
        sound = self.audio()[:int(round(n / self.fps * RATE))]
        return write_video(path, iter(imgs), self.fps, audio=sound, audio_rate=RATE,
                           n_frames=n)
