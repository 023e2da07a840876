"""Speech apart from everything else: which part of a talker's parameters the phones move.

A talker's model parameters (Eq. 1-2) mix speech with everything else the recordings vary by:
the head turning and nodding that the similarity alignment leaves in the shape, blinks and
brows, and the lighting of each recording session in the appearance. Phone identity explains
the first and not the rest, so the split is learned from the codebook's training frames and
their phone labels.

Method (a reduced-rank regression on the phone context)
-------------------------------------------------------
``u``  (n, K) training frames in sd units (``x / scale``), centred on their mean ``c``.
``F``  (n, (2W + 1) P) the phone context of each frame: one-hot phone labels of the frames
       ``t - W .. t + W`` (:data:`CONTEXT_FRAMES` = W; silence and the sentence's ends are
       the label ``SIL``). Coarticulation makes a frame depend on its neighbours' phones, so
       a window explains what a frame's own label cannot.
``U_hat``  out-of-fold ridge predictions of ``u`` from ``F`` (:data:`FOLDS` folds by
       sentence, so a sentence is never predicted by a fit that saw it): what the phones
       explain, honestly (in-sample every direction would seem a little explained).
``Sigma_T, Sigma_R``  covariances of ``u`` and of the residual ``u - U_hat``.
``w_j``  the generalised eigenvectors ``(Sigma_T - Sigma_R) w = r2 Sigma_T w``, normalised
       ``W^T Sigma_T W = I``: directions in the parameter space, uncorrelated over the
       training frames, with ``r2_j`` = the share of direction ``j``'s variance the phone
       context predicts (its cross-validated R^2), best first.
``z = W^T (u - c)``  the frame in those coordinates (unit variance each);
       ``u = c + A z`` with ``A = Sigma_T W`` (``A = W^-T``).
Speech = the directions with ``r2_j >= threshold`` (:data:`R2_THRESHOLD`): a direction in
which the phones predict at least that share of the variance. The rest is non-speech.
``u_s = A_S z_S`` (speech part), ``u_n = A_N z_N`` (non-speech part); ``u = c + u_s + u_n``.
Each mode's share of speech is ``sum_{j in S} A_mj^2 / sum_j A_mj^2`` (its variance is
``sum_j A_mj^2`` over the training frames, the z being uncorrelated with unit variance).

Why this and not per-mode shares: the model's PCA modes mix speech and pose (a mode can open
the mouth a little while it turns the head), so thresholding whole modes would either keep
the head turn or lose the opening; the generalised eigen-directions separate them whatever
the modes are. Why not per-frame phone means alone (an LDA on the labels): GRID s1's mouth
anticipates and carries over by 100-200 ms, and a frame's own label explains less than half
of the opening's variance where the 13-frame window explains most of it.

The neutral values: the non-speech part at its training mean (``z_N = 0``, so ``u_n = 0``);
the closed-mouth rest (:attr:`SpeechSpace.rest`, ``z_S``) is the speech part's mean over
silence frames at least :data:`SILENCE_SECONDS` s from any phone; nearer speech, silence
follows the talker's own average silence at that distance before or after speech
(:meth:`SpeechSpace.silence_coords`: GRID s1 opens the mouth to breathe some 0.4 s before a
sentence, which a constant rest would miss).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh

from core.speech.phones import PHONES, SILENCE

__all__ = ["SpeechSpace", "fit_speech_space", "frame_labels", "phone_context_features",
           "ridge_fit", "silence_distances", "CONTEXT_FRAMES", "R2_THRESHOLD", "FOLDS",
           "SILENCE_SECONDS", "SYMBOLS"]

#: frames of phone context on each side of a frame (6 at 25 fps: 0.24 s).
CONTEXT_FRAMES = 6
#: a direction is speech if the phone context predicts at least this share of its variance.
R2_THRESHOLD = 0.2
#: folds (by sentence) of the out-of-fold predictions.
FOLDS = 5
#: the label alphabet: silence then the 39 ARPAbet phones.
SYMBOLS = (SILENCE,) + tuple(p for p in PHONES if p != SILENCE)
_INDEX = {p: i for i, p in enumerate(SYMBOLS)}


def frame_labels(alignment, n: int, fps: float, t0: float = 0.0) -> np.ndarray:
    """(n,) int: the phone (index into :data:`SYMBOLS`) covering each frame
    ``t = t0 + i / fps`` of an Alignment or a list of segments; ``SIL`` (0) outside them."""
    phones = alignment.phones if hasattr(alignment, "phones") else alignment
    out = np.zeros(n, np.int64)
    t = float(t0) + np.arange(n) / float(fps)
    for s in phones:
        sel = (t >= s.start) & (t < s.end)
        out[sel] = _INDEX.get(s.phone, 0)
    return out


def phone_context_features(labels: np.ndarray, width: int = CONTEXT_FRAMES) -> np.ndarray:
    """(n, (2 width + 1) P) float32 one-hot phone labels of frames ``t - width .. t + width``
    (``SIL`` beyond the ends) for labels (n,) of one sentence."""
    n, P = len(labels), len(SYMBOLS)
    pad = np.concatenate([np.zeros(width, np.int64), labels, np.zeros(width, np.int64)])
    F = np.zeros((n, 2 * width + 1, P), np.float32)
    rows = np.arange(n)
    for k in range(2 * width + 1):
        F[rows, k, pad[k:k + n]] = 1.0
    return F.reshape(n, -1)


def ridge_fit(F: np.ndarray, Y: np.ndarray, alpha: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Ridge regression ``Y ~ F B + b`` (``alpha`` times the number of rows on the diagonal,
    intercept unpenalised): returns ``B`` (d, K) and ``b`` (K,)."""
    F64, Y64 = np.asarray(F, float), np.asarray(Y, float)
    fm, ym = F64.mean(0), Y64.mean(0)
    Fc = F64 - fm
    G = Fc.T @ Fc
    G[np.diag_indices_from(G)] += alpha * len(F64)
    B = np.linalg.solve(G, Fc.T @ (Y64 - ym))
    return B, ym - fm @ B


@dataclass(eq=False)
class SpeechSpace:
    """The speech / non-speech split of a talker's parameters (module docstring).

    Attributes
    ----------
    scale : (K,) sd of each raw parameter (raw = normalised * scale), the codebook's.
    centre : (K,) ``c``, the training frames' mean (normalised units).
    W : (K, K) the directions (columns), ``z = W^T (u - c)``. A : (K, K) ``u - c = A z``.
    r2 : (K,) cross-validated share of each direction's variance the phone context explains.
    n_speech : directions ``0 .. n_speech - 1`` are speech (``r2 >= threshold``).
    rest : (n_speech,) the closed-mouth rest ``z_S`` (silence frames' mean far from speech).
    silence_pre, silence_post : (P, B, n_speech) the talker's own silence: the mean ``z_S``
        of training silence frames ``b`` frames before the next phone starts (``pre``: the
        mouth getting ready, e.g. the breath before a sentence) or after the last one ended
        (``post``), ``b = 0 .. B - 1`` (:data:`SILENCE_SECONDS`), row ``p`` for silences
        next to phone ``SYMBOLS[p]`` (those next to at least :data:`MIN_SILENCES`), row 0
        for any phone; farther away, ``rest``.
    threshold, context_frames, frames : the settings and the number of training frames.
    """

    scale: np.ndarray
    centre: np.ndarray
    W: np.ndarray
    A: np.ndarray
    r2: np.ndarray
    n_speech: int
    rest: np.ndarray
    silence_pre: np.ndarray | None = None
    silence_post: np.ndarray | None = None
    threshold: float = R2_THRESHOLD
    context_frames: int = CONTEXT_FRAMES
    frames: int = 0

    # ------------------------------------------------------------------ coordinates
    def speech_coords(self, x: np.ndarray) -> np.ndarray:
        """(n, n_speech) ``z_S`` of raw parameters (n, K)."""
        u = np.asarray(x, float) / self.scale - self.centre
        return u @ self.W[:, :self.n_speech]

    def other_coords(self, x: np.ndarray) -> np.ndarray:
        """(n, K - n_speech) ``z_N`` of raw parameters (n, K)."""
        u = np.asarray(x, float) / self.scale - self.centre
        return u @ self.W[:, self.n_speech:]

    def from_coords(self, zs: np.ndarray, zn: np.ndarray | None = None) -> np.ndarray:
        """Raw parameters (n, K) from ``z_S`` (n, n_speech) and ``z_N`` (n, K - n_speech);
        ``zn`` None: the non-speech part at its neutral value (0)."""
        zs = np.atleast_2d(np.asarray(zs, float))
        u = self.centre + zs @ self.A[:, :self.n_speech].T
        if zn is not None:
            u = u + np.atleast_2d(np.asarray(zn, float)) @ self.A[:, self.n_speech:].T
        return u * self.scale

    def speech_part(self, x: np.ndarray) -> np.ndarray:
        """Raw (n, K): ``x`` with its non-speech part at the neutral value."""
        return self.from_coords(self.speech_coords(x))

    def with_other(self, x: np.ndarray, other: np.ndarray) -> np.ndarray:
        """Raw (n, K): the speech part of ``x`` (n, K) and the non-speech part of ``other``
        (n, K) (e.g. a recorded video's own track: its head pose, blinks and lighting)."""
        return self.from_coords(self.speech_coords(x), self.other_coords(other))

    def rest_params(self) -> np.ndarray:
        """(K,) raw: the closed-mouth rest with neutral non-speech values."""
        return self.from_coords(self.rest[None])[0]

    def silence_coords(self, before: np.ndarray, after: np.ndarray,
                       next_phone: np.ndarray | None = None,
                       prev_phone: np.ndarray | None = None) -> np.ndarray:
        """(n, n_speech) the talker's own silence ``z_S`` for frames ``before`` (n,) frames
        before the next phone ``next_phone`` (n,) int and ``after`` (n,) frames after the
        previous one ``prev_phone`` (``inf``: none; phones as :data:`SYMBOLS` indices, None:
        any), from the nearer side (:attr:`silence_pre` / :attr:`silence_post`; ``rest``
        beyond)."""
        b, a = np.asarray(before, float), np.asarray(after, float)
        out = np.repeat(self.rest[None], len(b), 0)
        if self.silence_pre is None or not len(b):
            return out
        B = self.silence_pre.shape[-2]
        use_pre = b <= a
        for curve, d, ph, sel in ((self.silence_pre, b, next_phone, use_pre),
                                  (self.silence_post, a, prev_phone, ~use_pre)):
            k = np.flatnonzero(sel & (d < B))
            if curve.ndim == 2:
                out[k] = curve[d[k].astype(int)]
            else:
                row = np.zeros(len(b), np.int64) if ph is None else np.asarray(ph, np.int64)
                out[k] = curve[row[k], d[k].astype(int)]
        return out

    def mode_share(self) -> np.ndarray:
        """(K,) each model parameter's share of variance in the speech directions."""
        A2 = self.A ** 2
        return A2[:, :self.n_speech].sum(1) / np.maximum(A2.sum(1), 1e-300)

    def mode_variance(self) -> np.ndarray:
        """(K,) each model parameter's variance over the training frames, in units of the
        model's own variance (``scale**2``): near 0 for a mode the tracks hardly use (e.g. the
        modes beyond those the tracker fits), whose share of speech then means nothing."""
        return (self.A ** 2).sum(1)

    # ------------------------------------------------------------------ files
    def to_arrays(self, prefix: str = "speech_") -> dict:
        return {prefix + k: np.asarray(v) for k, v in (
            ("scale", self.scale), ("centre", self.centre), ("W", self.W), ("A", self.A),
            ("r2", self.r2), ("n_speech", np.int64(self.n_speech)), ("rest", self.rest),
            ("silence_pre", self.silence_pre if self.silence_pre is not None
             else np.zeros((0, self.n_speech))),
            ("silence_post", self.silence_post if self.silence_post is not None
             else np.zeros((0, self.n_speech))),
            ("threshold", np.float64(self.threshold)),
            ("context_frames", np.int64(self.context_frames)),
            ("frames", np.int64(self.frames)))}

    @staticmethod
    def from_arrays(a: dict, prefix: str = "speech_") -> "SpeechSpace | None":
        if prefix + "W" not in a:
            return None
        g = lambda k: a[prefix + k]
        opt = lambda k: a[prefix + k] if prefix + k in a and len(a[prefix + k]) else None
        return SpeechSpace(g("scale"), g("centre"), g("W"), g("A"), g("r2"), int(g("n_speech")),
                           g("rest"), opt("silence_pre"), opt("silence_post"),
                           float(g("threshold")), int(g("context_frames")), int(g("frames")))

    def summary(self) -> dict:
        share = self.mode_share()
        return {"speech_directions": self.n_speech, "directions": len(self.r2),
                "threshold": self.threshold, "context_frames": self.context_frames,
                "frames": self.frames, "r2": [round(float(v), 4) for v in self.r2],
                "mode_share": [round(float(v), 4) for v in share]}


def fit_speech_space(values: list[np.ndarray], labels: list[np.ndarray], scale: np.ndarray, *,
                     threshold: float = R2_THRESHOLD, width: int = CONTEXT_FRAMES,
                     folds: int = FOLDS, alpha: float = 1e-3, fps: float = 25.0,
                     min_speech: int = 1) -> SpeechSpace:
    """Learn the split from training sentences (module docstring).

    Parameters
    ----------
    values : per sentence (n_i, K) raw parameters of its frames.
    labels : per sentence (n_i,) int phone labels (:func:`frame_labels`).
    scale : (K,) sd of each parameter. threshold : ``r2`` of a speech direction.
    width : frames of context each side. folds : out-of-fold folds by sentence.
    alpha : ridge penalty per row. min_speech : at least this many speech directions.
    """
    scale = np.asarray(scale, float)
    U = [np.asarray(v, float) / scale for v in values]
    F = [phone_context_features(l, width) for l in labels]
    u_all = np.concatenate(U)
    c = u_all.mean(0)
    uc = u_all - c
    pred = np.zeros_like(uc)
    bounds = np.cumsum([0] + [len(x) for x in U])
    fold_of = np.arange(len(U)) % max(2, folds)
    F_all = np.concatenate(F)
    for f in range(max(2, folds)):
        tr = np.concatenate([np.arange(bounds[i], bounds[i + 1]) for i in range(len(U))
                             if fold_of[i] != f])
        te = np.concatenate([np.arange(bounds[i], bounds[i + 1]) for i in range(len(U))
                             if fold_of[i] == f] or [np.zeros(0, np.int64)])
        if not len(te):
            continue
        B, b = ridge_fit(F_all[tr], uc[tr], alpha)
        pred[te] = F_all[te] @ B + b
    ST = np.cov(uc, rowvar=False)
    SR = np.cov(uc - pred, rowvar=False)
    ST = (ST + ST.T) / 2 + 1e-9 * np.eye(len(ST))
    ev, Wm = eigh((ST - SR + (ST - SR).T) / 2, ST)
    order = np.argsort(-ev)
    r2, Wm = ev[order], Wm[:, order]
    Wm = Wm / np.sqrt(np.einsum("ij,jk,ki->i", Wm.T, ST, Wm))[None]   # W^T ST W = I
    for j in range(Wm.shape[1]):                                       # sign: largest |A| > 0
        a = ST @ Wm[:, j]
        if a[np.argmax(np.abs(a))] < 0:
            Wm[:, j] = -Wm[:, j]
    A = ST @ Wm
    n_speech = max(int(min_speech), int(np.sum(r2 >= threshold)))
    z = uc @ Wm[:, :n_speech]
    lab = np.concatenate(labels)
    dist = [silence_distances(l) for l in labels]
    before, after, nxt, prv = (np.concatenate([x[i] for x in dist]) for i in range(4))
    B = int(round(SILENCE_SECONDS * fps))
    sil = lab == 0
    far = sil & (np.minimum(before, after) >= B)
    rest = z[far].mean(0) if far.sum() >= 10 else z[sil].mean(0) if sil.any() \
        else np.zeros(n_speech)
    curves = []
    for d, ph, side in ((before, nxt, before <= after), (after, prv, after < before)):
        curve = np.repeat(rest[None, None], len(SYMBOLS), 0).repeat(B, 1)   # (P, B, d)
        for b in range(B):                               # row 0: whatever the phone
            sel = sil & side & (d == b)
            if sel.sum() >= 5:
                curve[0, b] = z[sel].mean(0)
        curve[1:] = curve[0]
        for p in range(1, len(SYMBOLS)):                 # the phone next to the silence
            if np.sum(sil & side & (d == 0) & (ph == p)) < MIN_SILENCES:
                continue
            for b in range(B):
                sel = sil & side & (d == b) & (ph == p)
                if sel.sum() >= 5:
                    curve[p, b] = z[sel].mean(0)
        curves.append(np.stack([_smooth_curve(c) for c in curve]))
    return SpeechSpace(scale, c, Wm, A, r2, n_speech, rest, curves[0], curves[1],
                       float(threshold), int(width), len(u_all))


#: the talker's own silence is modelled up to this far (s) from speech; beyond: the rest.
SILENCE_SECONDS = 1.0


#: a phone next to at least this many silences gets its own silence curve.
MIN_SILENCES = 15


def silence_distances(labels: np.ndarray) -> tuple[np.ndarray, ...]:
    """For labels (n,) of one sentence (0 = silence): frames until the next phone starts and
    since the last one ended (n,) float (0 at the frame next to it; ``inf`` where there is
    none), and that next and previous phone (n,) int (0 where there is none)."""
    lab = np.asarray(labels)
    n = len(lab)
    idx = np.arange(n)
    speech = np.flatnonzero(lab != 0)
    before, after = np.full(n, np.inf), np.full(n, np.inf)
    nph, pph = np.zeros(n, np.int64), np.zeros(n, np.int64)
    if len(speech):
        nxt = np.searchsorted(speech, idx, side="left")
        ok = nxt < len(speech)
        before[ok] = speech[nxt[ok]] - idx[ok] - 1
        nph[ok] = lab[speech[nxt[ok]]]
        prv = np.searchsorted(speech, idx, side="right") - 1
        ok = prv >= 0
        after[ok] = idx[ok] - speech[prv[ok]] - 1
        pph[ok] = lab[speech[prv[ok]]]
    return before, after, nph, pph


def _smooth_curve(curve: np.ndarray) -> np.ndarray:
    """A 3-frame moving average along a silence curve (B, d), ends kept."""
    if len(curve) < 3:
        return curve
    out = curve.copy()
    out[1:-1] = (curve[:-2] + curve[1:-1] + curve[2:]) / 3.0
    return out
