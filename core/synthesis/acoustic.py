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
from pathlib import Path

import numpy as np

from core.media.progress import CancelFn, ProgressFn, Reporter
from core.synthesis.acoustic_features import (AHEAD, HOP, PAST, RATE, SMOOTH, WIN,
                                              AcousticFeatures, features, load_audio16k,
                                              predict_acoustic)

__all__ = ["AcousticFeatures", "features", "train_acoustic", "synthesize_acoustic",
           "predict_acoustic", "load_audio16k", "project_acoustic", "train_project_acoustic",
           "ACOUSTIC_FILE", "RATE", "HOP", "WIN", "PAST", "AHEAD", "SMOOTH", "sentence_audio"]

ACOUSTIC_FILE = "acoustic.npz"
HIDDEN = (512, 512)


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
                   sentences=None, choose_sound: bool = True):
    """Train the acoustic predictor (module docstring) on the codebook's training sentences
    (or ``sentences``); ``audio_of(sid)`` gives each one's audio (a media path, or
    ``(samples, rate)``). ``choose_sound``: also choose the weights with which the search is
    blended with this predictor for recorded speech (:mod:`core.synthesis.sound_blend`, on the
    validation sentences; ``info["sound"]``). Returns a :class:`core.synthesis.learned.
    Predictor`."""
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
        reporter=rep.sub(0.25, 0.9 if choose_sound else 1.0))
    info = {"sentences": len(ids), "validation_sentences": len(val), "frames": len(X),
            "epochs": len(history), "validation_mse": history, "best_validation_mse": best,
            "hidden": list(hidden), "alpha": alpha, "feature_seconds": round(t_feat, 2),
            "train_seconds": round(time.perf_counter() - t0, 2), "acoustic": win.to_info()}
    pred = Predictor([w.astype(np.float32) for w in W], [v.astype(np.float32) for v in b],
                     xm.astype(np.float32), xs.astype(np.float32), ym, ys,
                     codebook.speech.n_speech, past, 0, "mlp", info, "acoustic")
    if choose_sound:      # core.synthesis.sound_blend: on the sentences early stopping held back
        from core.synthesis.sound_blend import choose_weights

        info["sound"] = choose_weights(codebook, pred, audio_of, val, fps=fps,
                                       progress=rep.sub(0.9, 1.0).step)
    info["train_seconds"] = round(time.perf_counter() - t0, 2)
    rep.step(1.0, f"trained in {info['train_seconds']} s")
    return pred


def causal_smooth(z: np.ndarray, a: float = SMOOTH, state: np.ndarray | None = None):
    """``y_t = a y_{t-1} + (1 - a) z_t`` over rows; returns ``(y, last row)``."""
    y = np.empty_like(np.asarray(z, float))
    prev = None if state is None else np.asarray(state, float)
    for i, row in enumerate(np.asarray(z, float)):
        prev = row if prev is None else a * prev + (1 - a) * row
        y[i] = prev
    return y, prev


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
