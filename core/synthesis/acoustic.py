"""A predictor from the acoustics directly: speech features in a sliding window mapped to the
talker's speech coordinates ``z_S`` (:mod:`core.synthesis.speech_space`), no phones needed.

Features (:func:`features`, 16 kHz mono): 13 MFCCs from librosa (25 ms Hann frames every 10 ms,
40 mel bands, ``center=False``, no ``top_db`` clipping, so a slice of the signal gives exactly
the frames of the whole signal: the live stream computes the same numbers as a file) and their
deltas (the regression over +-2 frames). Frame ``k`` covers samples ``[160 k, 160 k + 400)``.

Input window of video frame ``t`` (time ``t / fps``): the feature frames from :data:`PAST`
before its time to :data:`AHEAD` after it (edges repeated), standardised. A look-ahead of
``AHEAD`` frames means a live face is at least ``AHEAD * 10 ms + 20 ms`` (deltas) + 12.5 ms
(half a window) behind the sound: :meth:`AcousticFeatures.lookahead_s`.

The network is the one of :mod:`core.synthesis.learned` (:func:`core.synthesis.learned.
fit_network`: scikit-learn MLP, early stopping on 10% of the sentences), one output frame (the
frame itself, so nothing waits for later windows), stored as arrays
(:class:`core.synthesis.learned.Predictor`, ``features="acoustic"``, the feature settings in
its ``info``) in ``PROJECT/acoustic.npz``. Trained on the talker's own recordings: the audio of
each training sentence of the codebook and its tracked trajectory.

At synthesis the per-frame predictions go through a causal one-pole smoother
(:data:`SMOOTH`, the same in a file and live), then ``from_coords`` (the non-speech part
neutral) and the codebook's 3 sd clamp.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.media.progress import CancelFn, ProgressFn, Reporter

__all__ = ["AcousticFeatures", "features", "train_acoustic", "synthesize_acoustic",
           "predict_acoustic", "load_audio16k", "project_acoustic", "train_project_acoustic",
           "ACOUSTIC_FILE", "RATE", "HOP", "WIN", "PAST", "AHEAD", "SMOOTH", "sentence_audio"]

RATE = 16000        #: Hz
HOP = 160           #: samples between feature frames (10 ms)
WIN = 400           #: samples per feature frame (25 ms)
N_MFCC = 13
N_MELS = 40
DELTA = 2           #: delta regression half-width (frames)
PAST = 20           #: feature frames before a video frame's time in its window (200 ms)
AHEAD = 4           #: feature frames after it (40 ms; + deltas + half a window: 72 ms)
SMOOTH = 0.5        #: causal smoother y_t = a y_{t-1} + (1 - a) x_t
ACOUSTIC_FILE = "acoustic.npz"
HIDDEN = (512, 512)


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


def sentence_audio(directory):
    """``sid -> path`` of each recorded sentence's media (its video with the sound,
    :func:`core.synthesis.sources.sentence_video`); :class:`PredictorError` naming a missing
    one."""
    from core.synthesis.learned import PredictorError
    from core.synthesis.sources import sentence_video

    def audio_of(sid):
        path = sentence_video(directory, sid)
        if path is None:
            raise PredictorError(f"{directory}: no recording of sentence {sid!r} (its audio "
                                 "trains the acoustic predictor)")
        return path

    return audio_of


def _training_data(codebook, ids, audio_of, win: AcousticFeatures, fps: float, rep=None,
                   lo: float = 0.0, hi: float = 1.0):
    sp = codebook.speech
    X, Y = [], []
    for i, sid in enumerate(ids):
        if rep is not None:
            rep.step(lo + (hi - lo) * i / max(len(ids), 1), f"features of {sid}")
        tr = codebook.trajectories[sid]
        x16 = load_audio16k(audio_of(sid))
        times = np.arange(len(tr)) / fps
        X.append(win.windows(features(x16), times))
        Y.append(sp.speech_coords(tr.values).astype(np.float32))
    return np.concatenate(X), np.concatenate(Y)


def train_acoustic(codebook, audio_of, *, past: int = PAST, ahead: int = AHEAD,
                   hidden=HIDDEN, alpha: float = 1e-3, max_epochs: int = 40, seed: int = 0,
                   progress: ProgressFn | None = None, cancel: CancelFn | None = None,
                   sentences=None):
    """Train the acoustic predictor (module docstring) on the codebook's training sentences
    (or ``sentences``); ``audio_of(sid)`` gives each one's audio (a media path, or
    ``(samples, rate)``). Returns a :class:`core.synthesis.learned.Predictor`."""
    from core.synthesis.learned import Predictor, PredictorError, _train_sentences, fit_network

    rep, t0 = Reporter(progress, cancel), time.perf_counter()
    ids = list(sentences) if sentences is not None else _train_sentences(codebook)
    if len(ids) < 2:
        raise PredictorError("the acoustic predictor needs at least 2 training sentences")
    fps = float(codebook.settings.get("fps", 25.0))
    win = AcousticFeatures(past, ahead)
    order = np.random.default_rng(seed).permutation(len(ids))
    n_val = max(1, len(ids) // 10)
    val, fit = [ids[i] for i in order[:n_val]], [ids[i] for i in order[n_val:]]
    X, Y = _training_data(codebook, fit, audio_of, win, fps, rep, 0.0, 0.25)
    Xv, Yv = _training_data(codebook, val, audio_of, win, fps)
    t_feat = time.perf_counter() - t0
    W, b, (xm, xs, ym, ys), history, best = fit_network(
        X, Y, Xv, Yv, hidden=hidden, alpha=alpha, max_epochs=max_epochs, seed=seed,
        reporter=rep.sub(0.25, 1.0))
    info = {"sentences": len(ids), "validation_sentences": len(val), "frames": len(X),
            "epochs": len(history), "validation_mse": history, "best_validation_mse": best,
            "hidden": list(hidden), "alpha": alpha, "feature_seconds": round(t_feat, 2),
            "train_seconds": round(time.perf_counter() - t0, 2), "acoustic": win.to_info()}
    rep.step(1.0, f"trained in {info['train_seconds']} s")
    return Predictor([w.astype(np.float32) for w in W], [v.astype(np.float32) for v in b],
                     xm.astype(np.float32), xs.astype(np.float32), ym, ys,
                     codebook.speech.n_speech, past, 0, "mlp", info, "acoustic")


def causal_smooth(z: np.ndarray, a: float = SMOOTH, state: np.ndarray | None = None):
    """``y_t = a y_{t-1} + (1 - a) z_t`` over rows; returns ``(y, last row)``."""
    y = np.empty_like(np.asarray(z, float))
    prev = None if state is None else np.asarray(state, float)
    for i, row in enumerate(np.asarray(z, float)):
        prev = row if prev is None else a * prev + (1 - a) * row
        y[i] = prev
    return y, prev


def predict_acoustic(predictor, x16: np.ndarray, times: np.ndarray) -> np.ndarray:
    """(n, n_speech) ``z_S`` (unsmoothed) at ``times`` (s) of 16 kHz samples."""
    win = AcousticFeatures.from_info(predictor.info.get("acoustic", {}))
    return predictor.predict(win.windows(features(x16), np.asarray(times, float)))


def clamp_params(codebook, params: np.ndarray, clamp_sd: float = 3.0) -> np.ndarray:
    lim = float(clamp_sd) * np.asarray(codebook.scale, float)
    return np.clip(params, -lim, lim)


def synthesize_acoustic(predictor, codebook, audio, *, rate: int | None = None,
                        fps: float | None = None, smooth: float | None = None,
                        clamp_sd: float | None = 3.0):
    """A :class:`core.synthesis.SynthResult` from speech audio alone (a file, or samples with
    ``rate``): one frame per ``1 / fps`` of the audio, the non-speech part neutral, no phones
    (``segments`` empty), no unit choices."""
    from core.synthesis.learned import PredictorError
    from core.synthesis.unit_selection import (SynthError, SynthResult, clamp_trajectory,
                                               mean_pose)

    if predictor.features != "acoustic":
        raise PredictorError("not an acoustic predictor")
    if predictor.n_speech != codebook.speech.n_speech:
        raise PredictorError(f"the acoustic predictor gives {predictor.n_speech} speech "
                             f"coordinates, the codebook has {codebook.speech.n_speech}: "
                             "retrain it (workbench acoustic PROJECT)")
    fps = float(fps or codebook.settings.get("fps", 25.0))
    x16 = load_audio16k(audio, rate)
    n = int(len(x16) / RATE * fps)
    if n < 1:
        raise SynthError("the audio is shorter than one frame")
    times = np.arange(n) / fps
    a = predictor.info.get("acoustic", {}).get("smooth", SMOOTH) if smooth is None else smooth
    raw = predict_acoustic(predictor, x16, times)
    zs, _ = causal_smooth(raw, float(a))
    sp = codebook.speech
    unsm = sp.from_coords(raw)
    out = sp.from_coords(zs)
    unsm, out, notes = clamp_trajectory(unsm, out, codebook.scale, clamp_sd)
    settings = {"method": "acoustic", "fps": fps, "smooth": float(a), "clamp_sd": clamp_sd,
                "speech_only": True,
                "lookahead_s": AcousticFeatures.from_info(
                    predictor.info.get("acoustic", {})).lookahead_s()}
    return SynthResult(times, out, unsm, [], notes, np.zeros(0, np.int64), fps,
                       int(codebook.n_shape), mean_pose(codebook), None, (), settings)


def project_acoustic(directory, codebook=None):
    """``(predictor or None, note or None)``: ``PROJECT/acoustic.npz`` if trained on the
    project's current codebook (as :func:`core.synthesis.methods.project_predictor`)."""
    from core.synthesis.learned import load_current

    directory = Path(directory)
    path = directory / ACOUSTIC_FILE
    if not path.exists():
        return None, (f"no acoustic predictor in {directory}: train one "
                      "(workbench acoustic PROJECT)")
    return load_current(path, codebook, retrain="workbench acoustic PROJECT",
                        features="acoustic")


def train_project_acoustic(directory, *, progress=None, cancel=None, **kwargs):
    """Train on ``PROJECT/codebook.npz``'s training sentences and their recordings in the
    project store; save ``PROJECT/acoustic.npz`` (atomically). Returns ``(predictor, path)``."""
    from core.synthesis.codebook import Codebook, _sha256
    from core.synthesis.learned import PredictorError

    directory = Path(directory)
    cb_file = directory / "codebook.npz"
    if not cb_file.exists():
        raise PredictorError(f"{directory}: no codebook.npz (workbench codebook PROJECT)")
    codebook = Codebook.load(cb_file)
    if getattr(codebook, "speech", None) is None:
        raise PredictorError("the codebook has no speech space; rebuild it "
                             "(workbench codebook PROJECT)")
    pred = train_acoustic(codebook, sentence_audio(directory), progress=progress,
                          cancel=cancel, **kwargs)
    pred.info["codebook_sha256"] = _sha256(cb_file)
    path = directory / ACOUSTIC_FILE
    pred.save(path)
    return pred, path
