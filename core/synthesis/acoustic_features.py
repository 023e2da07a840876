"""Speech features of the acoustic predictor (:mod:`core.synthesis.acoustic`), apart from its
training so that what only reads them (the live stream, the sound blend of
:mod:`core.synthesis.sound_blend`) need not import it.

13 MFCCs from librosa (25 ms Hann frames every 10 ms, 40 mel bands, ``center=False``, no
``top_db`` clipping, so a slice of the signal gives exactly the frames of the whole signal: the
live stream computes the same numbers as a file) and their deltas (the regression over +-2
frames), at 16 kHz mono. Frame ``k`` covers samples ``[160 k, 160 k + 400)``. A video frame's
window: the feature frames from :data:`PAST` before its time to :data:`AHEAD` after it (edges
repeated).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["AcousticFeatures", "features", "load_audio16k", "predict_acoustic", "RATE", "HOP",
           "WIN", "N_MFCC", "N_MELS", "DELTA", "PAST", "AHEAD", "SMOOTH"]

RATE = 16000        #: Hz
HOP = 160           #: samples between feature frames (10 ms)
WIN = 400           #: samples per feature frame (25 ms)
N_MFCC = 13
N_MELS = 40
DELTA = 2           #: delta regression half-width (frames)
PAST = 20           #: feature frames before a video frame's time in its window (200 ms)
AHEAD = 4           #: feature frames after it (40 ms; + deltas + half a window: 72 ms)
SMOOTH = 0.5        #: causal smoother y_t = a y_{t-1} + (1 - a) x_t


def load_audio16k(audio, rate: int | None = None) -> np.ndarray:
    """Mono float32 samples at 16 kHz from a wav / audio / video file or ``(samples, rate)``."""
    from fractions import Fraction

    from scipy.signal import resample_poly

    if isinstance(audio, (str, Path)):
        from core.media.video import read_audio

        x, rate = read_audio(audio)
    else:
        x = audio
        if rate is None:
            raise ValueError("rate= is needed with samples")
    x = np.asarray(x, np.float64)
    if x.ndim == 2:
        x = x.mean(axis=1)
    if int(rate) != RATE:
        f = Fraction(RATE, int(rate))
        x = resample_poly(x, f.numerator, f.denominator)
    return x.astype(np.float32)


_MEL = None


def _mfcc(x: np.ndarray) -> np.ndarray:
    """(K, 13) MFCCs of the complete 25 ms frames of ``x`` (16 kHz), frame k at 160 k."""
    import librosa

    if len(x) < WIN:
        return np.zeros((0, N_MFCC), np.float32)
    global _MEL
    if _MEL is None:
        _MEL = librosa.filters.mel(sr=RATE, n_fft=WIN, n_mels=N_MELS, htk=True)
    spec = np.abs(librosa.stft(np.asarray(x, np.float32), n_fft=WIN, hop_length=HOP,
                               win_length=WIN, center=False)) ** 2
    S = _MEL @ spec          # = librosa.feature.melspectrogram(..., htk=True), its basis kept
    m = librosa.feature.mfcc(S=librosa.power_to_db(S, top_db=None), n_mfcc=N_MFCC)
    return m.T.astype(np.float32)


def _deltas(c: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """Deltas of rows ``lo..hi-1`` of ``c`` (K, d), edges repeated."""
    K = len(c)
    idx = np.arange(lo, hi)
    d = np.zeros((hi - lo, c.shape[1]), np.float32)
    for n in range(1, DELTA + 1):
        d += n * (c[np.minimum(idx + n, K - 1)] - c[np.maximum(idx - n, 0)])
    return d / (2 * sum(n * n for n in range(1, DELTA + 1)))


def features(x16: np.ndarray) -> np.ndarray:
    """(K, 26) MFCCs and deltas of 16 kHz samples (module docstring)."""
    c = _mfcc(x16)
    return np.concatenate([c, _deltas(c, 0, len(c))], axis=1) if len(c) else \
        np.zeros((0, 2 * N_MFCC), np.float32)


@dataclass(frozen=True)
class AcousticFeatures:
    """The window settings of an acoustic predictor (stored in its ``info``)."""

    past: int = PAST
    ahead: int = AHEAD

    def centre(self, t: np.ndarray) -> np.ndarray:
        """Feature frame index whose 25 ms window is centred nearest time ``t`` (s)."""
        return np.round((np.asarray(t, float) * RATE - WIN / 2) / HOP).astype(np.int64)

    def lookahead_s(self) -> float:
        """Sound after a frame's time needed before that frame can be computed (s)."""
        return (self.ahead + DELTA) * HOP / RATE + WIN / 2 / RATE

    def windows(self, F: np.ndarray, times: np.ndarray) -> np.ndarray:
        """(n, (past + ahead + 1) * 26) the stacked feature windows of frames at ``times``."""
        n = len(times)
        if len(F) == 0:
            return np.zeros((n, (self.past + self.ahead + 1) * F.shape[1]), np.float32)
        k = self.centre(times)[:, None] + np.arange(-self.past, self.ahead + 1)[None]
        return F[np.clip(k, 0, len(F) - 1)].reshape(n, -1)

    def to_info(self) -> dict:
        return {"rate": RATE, "hop": HOP, "win": WIN, "n_mfcc": N_MFCC, "n_mels": N_MELS,
                "delta": DELTA, "past": self.past, "ahead": self.ahead, "smooth": SMOOTH}

    @staticmethod
    def from_info(info: dict) -> "AcousticFeatures":
        return AcousticFeatures(int(info.get("past", PAST)), int(info.get("ahead", AHEAD)))


def predict_acoustic(predictor, x16: np.ndarray, times: np.ndarray) -> np.ndarray:
    """(n, n_speech) ``z_S`` (unsmoothed) at ``times`` (s) of 16 kHz samples."""
    win = AcousticFeatures.from_info(predictor.info.get("acoustic", {}))
    return predictor.predict(win.windows(features(x16), np.asarray(times, float)))
