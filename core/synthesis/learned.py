"""A learned synthesiser beside unit selection: the sliding-window predictor of Taylor et al.
2017 ("A deep learning approach for generalized speech animation", ACM TOG 36(4)).

Each output frame ``t`` sees a window of phone labels around it, frames ``t - Wx .. t + Wx``
(:data:`INPUT_FRAMES` each side), one-hot (:func:`core.synthesis.speech_space.
phone_context_features`); a fully connected network maps it to the talker's **speech**
coordinates ``z_S`` (:mod:`core.synthesis.speech_space`) of a window of frames
``t - Wy .. t + Wy`` (:data:`OUTPUT_FRAMES` each side). At synthesis every frame's window is
predicted and the overlapping predictions of each frame are averaged (Taylor et al.'s
"sliding window": coarticulation in, smooth motion out).

The network: scikit-learn's :class:`~sklearn.neural_network.MLPRegressor` (two hidden layers of
:data:`HIDDEN` ReLU units, Adam, L2 penalty, early stopping on 10% of the sentences), trained on
the CPU from the codebook's training sentences. Its weights are stored as plain arrays
(``.npz``, no pickle), and prediction is a few NumPy matrix products: scikit-learn is needed only
to train. The linear baseline (:func:`train_linear`) is the same window through ridge
regression (one layer, no hidden units).
"""
from __future__ import annotations

import io
import json
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.media.atomic import atomic_write_bytes
from core.media.progress import CancelFn, ProgressFn, Reporter
from core.speech.phones import VISEMES
from core.synthesis.speech_space import frame_labels, phone_context_features, ridge_fit

__all__ = ["Predictor", "PredictorError", "train_predictor", "train_linear", "predict_frames",
           "fit_network",
           "INPUT_FRAMES", "OUTPUT_FRAMES", "HIDDEN", "FORMAT"]

FORMAT = "talking-face-workbench sliding-window predictor"
#: frames of phone labels each side of a frame in the input window (7 at 25 fps: 0.28 s).
INPUT_FRAMES = 7
#: frames each side of a frame in the predicted output window.
OUTPUT_FRAMES = 2
#: hidden units per layer.
HIDDEN = (512, 512)
#: L2 penalty of the network's weights.
ALPHA = 1e-3
#: epochs without a better validation error before training stops (the best is kept: on
#: GRID s1 the validation error is lowest after 3 epochs and only rises after).
PATIENCE = 3


class PredictorError(ValueError):
    """A predictor cannot be trained or read (message names the file and the problem)."""


@dataclass(eq=False)
class Predictor:
    """A trained sliding-window predictor.

    Attributes
    ----------
    weights, biases : per layer (d_in, d_out) and (d_out,) float32; ReLU between layers.
    x_mean, x_sd : (d_in,) input standardisation. y_mean, y_sd : (d_out,) output scaling.
    n_speech : speech coordinates per frame. input_frames, output_frames : ``Wx``, ``Wy``.
    kind : ``"mlp"`` or ``"linear"``. info : training figures (time, loss, sentences...).
    """

    weights: list[np.ndarray]
    biases: list[np.ndarray]
    x_mean: np.ndarray
    x_sd: np.ndarray
    y_mean: np.ndarray
    y_sd: np.ndarray
    n_speech: int
    input_frames: int = INPUT_FRAMES
    output_frames: int = OUTPUT_FRAMES
    kind: str = "mlp"
    info: dict = field(default_factory=dict)
    features: str = "rich"

    def predict_windows(self, X: np.ndarray) -> np.ndarray:
        """(n, 2 Wy + 1, n_speech) the predicted window of each frame's inputs (n, d_in)."""
        h = ((X - self.x_mean) / self.x_sd).astype(np.float32)
        for i, (W, b) in enumerate(zip(self.weights, self.biases)):
            h = h @ W + b
            if i < len(self.weights) - 1:
                np.maximum(h, 0.0, out=h)
        Y = h * self.y_sd + self.y_mean
        return Y.reshape(len(X), 2 * self.output_frames + 1, self.n_speech)

    def inputs(self, segments, n: int, fps: float, t0: float = 0.0) -> np.ndarray:
        """(n, d_in) the network's inputs for ``n`` frames from ``t0`` of phone segments."""
        if self.features == "rich":
            return window_features(segments, n, fps, t0, self.input_frames)
        return phone_context_features(frame_labels(segments, n, fps, t0), self.input_frames)

    def predict(self, X: np.ndarray) -> np.ndarray:
        """(n, n_speech) ``z_S`` per frame: the overlapping window predictions averaged."""
        Yw = self.predict_windows(X)
        n, Wy = len(X), self.output_frames
        acc = np.zeros((n, self.n_speech))
        cnt = np.zeros(n)
        for o in range(-Wy, Wy + 1):           # window row o + Wy predicts frame t + o
            lo, hi = max(0, -o), min(n, n - o)
            acc[lo + o:hi + o] += Yw[lo:hi, o + Wy]
            cnt[lo + o:hi + o] += 1
        return acc / np.maximum(cnt, 1)[:, None]

    @property
    def n_parameters(self) -> int:
        return int(sum(W.size + b.size for W, b in zip(self.weights, self.biases)))

    # ------------------------------------------------------------------ files
    def save(self, path) -> None:
        arrays = {"format": np.str_(FORMAT), "x_mean": self.x_mean, "x_sd": self.x_sd,
                  "y_mean": self.y_mean, "y_sd": self.y_sd,
                  "meta": np.str_(json.dumps({
                      "n_speech": self.n_speech, "input_frames": self.input_frames,
                      "output_frames": self.output_frames, "kind": self.kind,
                      "features": self.features,
                      "layers": len(self.weights), "info": self.info}))}
        for i, (W, b) in enumerate(zip(self.weights, self.biases)):
            arrays[f"W{i}"], arrays[f"b{i}"] = W, b
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        atomic_write_bytes(path, buf.getvalue())

    @staticmethod
    def load(path) -> "Predictor":
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                a = {k: z[k] for k in z.files}
        except (OSError, ValueError, zipfile.BadZipFile) as exc:
            raise PredictorError(f"{path}: unreadable predictor ({exc})") from exc
        if str(a.get("format", "")) != FORMAT:
            raise PredictorError(f"{path}: not a sliding-window predictor")
        m = json.loads(str(a["meta"]))
        L = int(m["layers"])
        return Predictor([a[f"W{i}"] for i in range(L)], [a[f"b{i}"] for i in range(L)],
                         a["x_mean"], a["x_sd"], a["y_mean"], a["y_sd"], int(m["n_speech"]),
                         int(m["input_frames"]), int(m["output_frames"]), m["kind"], m["info"],
                         m.get("features", "phones"))


# ------------------------------------------------------------------ inputs
_VISEME_ROW = {p: i for i, cls in enumerate(VISEMES.values()) for p in cls}


def load_current(path, codebook=None, *, retrain: str, features: str | None = None):
    """``(predictor or None, note or None)``: the network stored at ``path`` (a project's
    ``predictor.npz`` or ``acoustic.npz``) if it is still the project's: trained on the
    ``codebook.npz`` beside it (the SHA-256 recorded at training) and on ``codebook``'s speech
    space, of the kind ``features`` (None: any); else a note saying why not and the command
    that retrains it (``retrain``)."""
    from core.synthesis.codebook import _sha256

    path = Path(path)
    try:
        pred = Predictor.load(path)
    except PredictorError as exc:
        return None, str(exc)
    if features is not None and pred.features != features:
        return None, f"{path}: not an {features} predictor"
    cb_file = path.parent / "codebook.npz"
    want = pred.info.get("codebook_sha256")
    if cb_file.exists() and want and want != _sha256(cb_file):
        return None, f"{path.name} was trained on an earlier codebook: retrain it ({retrain})"
    if codebook is not None and getattr(codebook, "speech", None) is not None \
            and pred.n_speech != codebook.speech.n_speech:
        return None, f"{path.name} does not match the codebook's speech space: retrain it"
    return pred, None


def window_features(segments, n: int, fps: float, t0: float = 0.0,
                    width: int = INPUT_FRAMES) -> np.ndarray:
    """(n, d) float32 inputs of frames ``t0 + i / fps`` of phone ``segments``: the one-hot
    phones and MPEG-4 viseme classes of the ``2 width + 1`` frames around each frame, and for
    the frame itself where it is in its phone (fraction elapsed), the phone's duration (s,
    at most 0.5) and its distance to speech in silence (frames before the next phone and
    since the last, at most 25, over 25)."""
    from core.synthesis.speech_space import SYMBOLS, silence_distances

    lab = frame_labels(segments, n, fps, t0)
    ph = phone_context_features(lab, width)
    vis = np.array([_VISEME_ROW[p] for p in SYMBOLS])[lab]
    pad = np.concatenate([np.zeros(width, np.int64), vis, np.zeros(width, np.int64)])
    V = np.zeros((n, 2 * width + 1, len(VISEMES)), np.float32)
    for k in range(2 * width + 1):
        V[np.arange(n), k, pad[k:k + n]] = 1.0
    t = float(t0) + np.arange(n) / float(fps)
    segs = list(segments.phones if hasattr(segments, "phones") else segments)
    starts = np.array([g.start for g in segs]) if segs else np.zeros(1)
    ends = np.array([g.end for g in segs]) if segs else np.ones(1)
    k = np.clip(np.searchsorted(ends, t, side="right"), 0, len(ends) - 1)
    dur = np.maximum(ends[k] - starts[k], 1e-3)
    phase = np.clip((t - starts[k]) / dur, 0.0, 1.0)
    before, after = silence_distances(lab)[:2]
    sil = np.stack([np.minimum(before, 25.0) / 25.0, np.minimum(after, 25.0) / 25.0], 1)
    extra = np.column_stack([phase, np.minimum(dur, 0.5), sil]).astype(np.float32)
    return np.concatenate([ph, V.reshape(n, -1), extra], axis=1)


# ------------------------------------------------------------------ training data
def _training_data(codebook, sentences, Wx: int, Wy: int, rich: bool = True):
    """Inputs (n, d_in) and targets (n, (2 Wy + 1) d) of the training frames."""
    sp, fps = codebook.speech, float(codebook.settings.get("fps", 25.0))
    X, Y = [], []
    for sid in sentences:
        tr = codebook.trajectories[sid]
        z = sp.speech_coords(tr.values)
        if rich:
            X.append(window_features(codebook.alignments[sid], len(tr), fps, 0.0, Wx))
        else:
            X.append(phone_context_features(frame_labels(codebook.alignments[sid], len(tr),
                                                         fps), Wx))
        zp = np.concatenate([np.repeat(z[:1], Wy, 0), z, np.repeat(z[-1:], Wy, 0)])
        Y.append(np.concatenate([zp[k:k + len(z)] for k in range(2 * Wy + 1)], axis=1))
    return np.concatenate(X), np.concatenate(Y)


def _train_sentences(codebook) -> list[str]:
    if getattr(codebook, "speech", None) is None:
        raise PredictorError("the codebook has no speech space; rebuild it "
                             "(workbench codebook PROJECT)")
    ids = [s for s, sp in zip(codebook.sentences, codebook.splits)
           if sp == "train" and s in codebook.alignments]
    if len(ids) < 2:
        raise PredictorError("the codebook has fewer than 2 training sentences")
    return ids


def train_linear(codebook, *, input_frames: int = INPUT_FRAMES, alpha: float = 1e-3
                 ) -> Predictor:
    """The linear baseline: the phone window through ridge regression to ``z_S`` of the frame
    (output window 0)."""
    ids = _train_sentences(codebook)
    X, Y = _training_data(codebook, ids, input_frames, 0, rich=False)
    B, b = ridge_fit(X, Y, alpha)
    d = X.shape[1]
    return Predictor([B.astype(np.float32)], [b.astype(np.float32)], np.zeros(d, np.float32),
                     np.ones(d, np.float32), np.zeros(Y.shape[1]), np.ones(Y.shape[1]),
                     codebook.speech.n_speech, input_frames, 0, "linear",
                     {"sentences": len(ids), "frames": len(X)}, "phones")


def train_predictor(codebook, *, input_frames: int = INPUT_FRAMES,
                    output_frames: int = OUTPUT_FRAMES, hidden=HIDDEN, alpha: float = ALPHA,
                    max_epochs: int = 60, seed: int = 0, features: str = "rich",
                    progress: ProgressFn | None = None,
                    cancel: CancelFn | None = None) -> Predictor:
    """Train the sliding-window network on the codebook's training sentences (module
    docstring). ``progress`` reports each epoch; ``cancel`` stops between epochs."""
    rep, t0 = Reporter(progress, cancel), time.perf_counter()
    ids = _train_sentences(codebook)
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(ids))
    n_val = max(1, len(ids) // 10)
    val, fit = [ids[i] for i in order[:n_val]], [ids[i] for i in order[n_val:]]
    rep.step(0.0, f"windows of {len(ids)} sentences")
    rich = features == "rich"
    X, Y = _training_data(codebook, fit, input_frames, output_frames, rich)
    Xv, Yv = _training_data(codebook, val, input_frames, output_frames, rich)
    W, b, (xm, xs, ym, ys), history, best = fit_network(X, Y, Xv, Yv, hidden=hidden,
                                                        alpha=alpha, max_epochs=max_epochs,
                                                        seed=seed, reporter=rep)
    info = {"sentences": len(ids), "validation_sentences": len(val), "frames": len(X),
            "epochs": len(history), "validation_mse": history, "best_validation_mse": best,
            "hidden": list(hidden), "alpha": alpha,
            "train_seconds": round(time.perf_counter() - t0, 2)}
    rep.step(1.0, f"trained in {info['train_seconds']} s")
    return Predictor([w.astype(np.float32) for w in W], [v.astype(np.float32) for v in b],
                     xm.astype(np.float32), xs.astype(np.float32), ym, ys,
                     codebook.speech.n_speech, input_frames, output_frames, "mlp", info,
                     "rich" if rich else "phones")


def fit_network(X: np.ndarray, Y: np.ndarray, Xv: np.ndarray, Yv: np.ndarray, *,
                hidden=HIDDEN, alpha: float = ALPHA, max_epochs: int = 60, seed: int = 0,
                reporter: Reporter | None = None, patience: int | None = None):
    """The network of :func:`train_predictor` fitted to any inputs ``X`` (n, d_in) and targets
    ``Y`` (n, d_out), early-stopped on ``(Xv, Yv)``: ``(weights, biases, (x_mean, x_sd,
    y_mean, y_sd), validation history, best validation error)`` (standardised units).
    Shared by the phone-window predictor and the acoustic one
    (:mod:`core.synthesis.acoustic`)."""
    import warnings

    from sklearn.exceptions import ConvergenceWarning
    from sklearn.neural_network import MLPRegressor

    rep = reporter or Reporter(None, None)
    patience = PATIENCE if patience is None else int(patience)
    xm, xs = X.mean(0), X.std(0) + 1e-3
    ym, ys = Y.mean(0), Y.std(0) + 1e-6
    Xn, Yn = ((X - xm) / xs).astype(np.float32), ((Y - ym) / ys).astype(np.float32)
    Xvn, Yvn = ((Xv - xm) / xs).astype(np.float32), ((Yv - ym) / ys).astype(np.float32)
    net = MLPRegressor(hidden_layer_sizes=tuple(hidden), activation="relu", alpha=alpha,
                       batch_size=256, learning_rate_init=1e-3, max_iter=1, shuffle=True,
                       random_state=seed, warm_start=True)
    best, best_state, stall, history = np.inf, None, 0, []
    for epoch in range(max_epochs):
        rep.step(epoch / max_epochs, f"epoch {epoch + 1}/{max_epochs}"
                 + (f", validation error {best:.4f}" if np.isfinite(best) else ""))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            net.fit(Xn, Yn)
        err = float(np.mean((net.predict(Xvn) - Yvn) ** 2))
        history.append(round(err, 5))
        if err < best - 1e-4:
            best, stall = err, 0
            best_state = ([w.copy() for w in net.coefs_], [b.copy() for b in net.intercepts_])
        else:
            stall += 1
            if stall >= patience:
                break
    W, b = best_state
    return W, b, (xm, xs, ym, ys), history, best


def predict_frames(predictor: Predictor, codebook, segments, times: np.ndarray,
                   fps: float) -> np.ndarray:
    """(n, n_speech) ``z_S`` for frames at ``times`` (n,) of phone ``segments``."""
    if predictor.n_speech != codebook.speech.n_speech:
        raise PredictorError(f"the predictor gives {predictor.n_speech} speech coordinates, the "
                             f"codebook has {codebook.speech.n_speech}: retrain it")
    t0 = float(times[0]) if len(times) else 0.0
    return predictor.predict(predictor.inputs(segments, len(times), fps, t0))


def synthesize_learned(predictor: Predictor, codebook, segments, *, fps: float = 25.0,
                       smoothing=None, rest_silence: bool = True,
                       clamp_sd: float | None = 3.0):
    """A :class:`core.synthesis.SynthResult` from the predictor: ``z_S`` per frame, the
    non-speech part at the talker's neutral values, silence at the closed-mouth rest
    (as :func:`core.synthesis.synthesize_parameters`), no unit choices."""
    from core.synthesis.unit_selection import (SynthResult, _segments, clamp_trajectory,
                                               mean_pose, smooth_trajectory, talker_silence)

    segs = _segments(segments)
    t0, t1 = segs[0].start, segs[-1].end
    n = int(round((t1 - t0) * fps))
    times = t0 + np.arange(n) / float(fps)
    sp = codebook.speech
    zs = predict_frames(predictor, codebook, segs, times, fps) if n else \
        np.zeros((0, sp.n_speech))
    if clamp_sd is not None:          # the speech coordinates have unit variance in training
        zs = np.clip(zs, -float(clamp_sd), float(clamp_sd))
    if rest_silence and n:
        zs = talker_silence(sp, segs, times, zs)
    out = sp.from_coords(zs) if n else np.zeros((0, len(codebook.scale)))
    smoothed, lam = smooth_trajectory(out, smoothing)
    out, smoothed, notes = clamp_trajectory(out, smoothed, codebook.scale, clamp_sd)
    ends = np.array([s.end for s in segs])
    owner = np.minimum(np.searchsorted(ends, times, side="right"), len(segs) - 1)
    joins = np.flatnonzero(np.diff(owner)) + 1
    settings = {"method": "learned", "kind": predictor.kind, "fps": float(fps),
                "smoothing": smoothing if isinstance(smoothing, (str, type(None))) else
                float(smoothing), "rest_silence": rest_silence, "clamp_sd": clamp_sd,
                "speech_only": True}
    return SynthResult(times, smoothed, out, [], notes, joins.astype(np.int64), float(fps),
                       int(codebook.n_shape), mean_pose(codebook), lam, tuple(segs), settings)
