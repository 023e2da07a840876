"""Visual speech synthesis from a codebook (paper Section 4): a parameter trajectory per frame.

For each target phone of an utterance (phones with durations, from an alignment file, Festival or
a forced alignment), the codebook observations of that phone are scored by the similarity of
their context to the target's (Eq. 5), the ``N`` best are taken, each sub-trajectory is warped
linearly in normalised time to the target duration, the warped trajectories are blended by a
similarity-weighted average, the blended phones are concatenated and sampled at the frame rate,
a cubic smoothing spline is fitted per parameter over the whole utterance, and the parameters
are clipped to the model's legal range.

Symbols (paper -> code)
-----------------------
``S``            ``codebook.S``, the phoneme similarity matrix (Eq. 4), rows ``codebook.phonemes``.
``C``            ``context``, the context width (the paper uses 1: triphones).
``l_ij, r_ij``   the ``i``-th phone to the left / right (``i = 1`` nearest) of codebook
                 observation ``j``; the target's are ``l_i, r_i``.
``delta_j``      Eq. 5, :func:`context_similarity`: ``delta_j = sum_{i=1..C} S[l_ij, l_i] / (i + 1)
                 + sum_{i=1..C} S[r_ij, r_i] / (i + 1)``.
                 The nearest neighbours weigh 1/2, the next 1/3, ...; with ``C = 1``
                 ``delta_j = (S[l_1j, l_1] + S[r_1j, r_1]) / 2`` lies in [0, 1] and is 1 for an
                 exact triphone match. Only the context enters: the centre phone is the same for
                 every candidate. Beyond an utterance's ends the context is ``SIL`` (as in the
                 codebook). A context phone that is not in ``S`` has similarity 0 to everything.
``N``            ``n_best``: the observations with the largest ``delta_j``. Ties (frequent: many
                 tokens share a triphone) are broken by the closer duration,
                 ``|log(d_obs / d_target)|``, then by codebook order -- the paper leaves ties open.
``x_j(tau)``     observation ``j``'s sub-trajectory of its sentence's Hermite trajectory ``X``,
                 ``tau`` in [0, 1]: ``x_j(tau) = X(start_j + tau (end_j - start_j))``. A target
                 frame at ``t`` in a phone ``[a, b)`` reads ``tau = (t - a) / (b - a)`` (linear
                 warping to the target duration).
``weights``      ``delta_j / sum delta`` over the ``N`` chosen ("proportional to the
                 similarity"); equal weights if every ``delta`` is 0.
``lambda``       the smoothing spline's ``lam`` (:func:`scipy.interpolate.make_smoothing_spline`)
                 with time in **frames**: ``smoothing="gcv"`` chooses it per parameter by
                 generalised cross-validation (:func:`gcv_lambda`, the criterion scipy's
                 ``lam=None`` minimises, computed in closed form: scipy's own search costs ~17 ms
                 per parameter), a float fixes it for every parameter, ``None`` / ``"off"``
                 switches smoothing off.

Frames: ``n = round(duration * fps)`` at ``t_k = t_0 + k / fps`` (the codebook's convention),
each belonging to the phone covering it. Parameters are raw ``(p, q)`` (first ``n_shape`` are
shape), clipped to ``+-clamp_sd`` standard deviations (``codebook.scale``).

A target phone without a usable observation (not in the codebook, or only in excluded
sentences) falls back to the most similar phoneme by ``S`` that has one; a phoneme not in ``S``
at all falls back to a phoneme of the same MPEG-4 viseme class, else silence. Each fallback is
recorded in ``SynthResult.notes``.
"""
from __future__ import annotations

import functools
import math
import weakref
from dataclasses import dataclass, field
from typing import NamedTuple, Sequence

import numpy as np
from scipy.interpolate import make_smoothing_spline

from core.speech.alignment import Alignment, Segment
from core.speech.phones import PHONES, SILENCE, VISEMES, normalise, viseme_of

__all__ = ["SynthError", "Example", "Choice", "SynthResult", "synthesize_parameters",
           "context_similarity", "smooth_trajectory", "gcv_lambda",
           "resolve_phone", "LAMBDA_GRID"]

#: log-spaced ``lam`` values (frames^3) searched by :func:`gcv_lambda` before refinement.
LAMBDA_GRID = np.logspace(-3, 5, 65)


class SynthError(ValueError):
    """The input cannot be synthesised (no phones, bad options, an empty codebook)."""


class Example(NamedTuple):
    """One codebook observation used for a target phone.

    ``context`` is ``(left phones nearest first, right phones nearest first)``, ``C`` each.
    """

    sentence: str
    token: int
    start: float
    end: float
    context: tuple[tuple[str, ...], tuple[str, ...]]
    weight: float


@dataclass
class Choice:
    """The unit selection for one target phone.

    Attributes
    ----------
    target : the phone asked for. used : the phone whose observations were used (differs on a
    fallback). start, end : the target's span (s). examples : the ``N`` chosen, best first.
    deltas : their Eq. 5 similarities. frames : (first, stop) frame indices of the phone.
    """

    target: str
    used: str
    start: float
    end: float
    examples: list[Example]
    deltas: list[float]
    frames: tuple[int, int]


@dataclass(eq=False)
class SynthResult:
    """A synthesised parameter trajectory.

    Attributes
    ----------
    times : (n,) frame times (s). params : (n, K) smoothed, clipped raw ``(p, q)``.
    unsmoothed : (n, K) the concatenation before smoothing (clipped). choices : one per phone.
    notes : fallbacks and caveats. joins : (m,) int, first frame of every phone after the first
    (frame indices where two units meet). fps. n_shape : ``k`` (columns ``:k`` are ``p``).
    pose : (4,) Matthews-Baker ``(a, b, tx, ty)``, the mean pose of the codebook's training
    frames (where the talker usually is). lam : (K,) smoothing ``lam`` per parameter (frames^3)
    or None. segments : the target phones. settings : the options used.
    """

    times: np.ndarray
    params: np.ndarray
    unsmoothed: np.ndarray
    choices: list[Choice]
    notes: list[str]
    joins: np.ndarray
    fps: float
    n_shape: int
    pose: np.ndarray
    lam: np.ndarray | None = None
    segments: tuple[Segment, ...] = ()
    settings: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.times)

    @property
    def p(self) -> np.ndarray:
        """(n, k) shape parameters (Eq. 1)."""
        return self.params[:, :self.n_shape]

    @property
    def q(self) -> np.ndarray:
        """(n, l) appearance parameters (Eq. 2)."""
        return self.params[:, self.n_shape:]

    @property
    def duration(self) -> float:
        return len(self.times) / self.fps

    def summary(self) -> dict:
        """JSON-serialisable description (frames, phones, fallbacks, the selections)."""
        return {"frames": len(self), "fps": self.fps, "duration": round(self.duration, 4),
                "phones": len(self.choices), "notes": list(self.notes), "settings": self.settings,
                "lam": None if self.lam is None else [float(v) for v in self.lam],
                "choices": [{"target": c.target, "used": c.used, "start": c.start, "end": c.end,
                             "frames": list(c.frames),
                             "examples": [{"sentence": e.sentence, "token": e.token,
                                           "start": e.start, "end": e.end,
                                           "left": list(e.context[0]), "right": list(e.context[1]),
                                           "weight": e.weight, "delta": d}
                                          for e, d in zip(c.examples, c.deltas)]}
                            for c in self.choices]}


# ------------------------------------------------------------------ Eq. 5
def context_similarity(S: np.ndarray, left: np.ndarray, right: np.ndarray,
                       target_left: Sequence[int], target_right: Sequence[int]) -> np.ndarray:
    """Eq. 5: ``delta_j`` (n_obs,) for every codebook context against the target's.

    Parameters
    ----------
    S : (P, P) phoneme similarities (Eq. 4); indices ``< 0`` or ``>= P`` mean "not in S" and
        count as similarity 0.
    left, right : (n_obs, C) int, row ``j`` = indices of ``l_1j .. l_Cj`` / ``r_1j .. r_Cj``.
    target_left, target_right : (C,) int, ``l_1 .. l_C`` / ``r_1 .. r_C`` of the target.
    """
    S = np.asarray(S, float)
    P = len(S)
    Sx = np.zeros((P + 1, P + 1))
    Sx[:P, :P] = S

    def idx(a):
        a = np.asarray(a, dtype=np.int64)
        return np.where((a < 0) | (a >= P), P, a)

    L, R, tl, tr = idx(left), idx(right), idx(target_left), idx(target_right)
    C = L.shape[1] if L.ndim == 2 else 0
    if tl.shape != (C,) or tr.shape != (C,) or R.shape != L.shape:
        raise SynthError(f"context arrays disagree: {L.shape}, {R.shape}, {tl.shape}, {tr.shape}")
    w = 1.0 / (np.arange(1, C + 1) + 1.0)                     # 1 / (i + 1), i = 1..C
    return (Sx[L, tl[None]] * w).sum(axis=1) + (Sx[R, tr[None]] * w).sum(axis=1)


# ------------------------------------------------------------------ the codebook, indexed
class _Index:
    """Per (codebook, C): context phone indices of every observation, grouped by phone."""

    def __init__(self, cb, C: int):
        o, row = cb.observations, {p: i for i, p in enumerate(cb.phonemes)}
        n = len(o)
        self.P = len(cb.phonemes)
        self.row = row
        width = o.left.shape[1] if o.left.ndim == 2 else 0
        if C <= width:
            left, right = o.left[:, :C], o.right[:, :C]
        else:  # wider than stored: read the context from the sentences' alignments
            left, right = np.full((n, C), SILENCE, object), np.full((n, C), SILENCE, object)
            for j in range(n):
                ph = [s.phone for s in cb.alignments[str(o.sentence[j])].phones]
                k = int(o.token[j])
                left[j, :min(k, C)] = ph[max(k - C, 0):k][::-1]
                right[j, :min(len(ph) - k - 1, C)] = ph[k + 1:k + 1 + C]
        look = np.vectorize(lambda p: row.get(str(p), self.P), otypes=[np.int64])
        self.left = look(left) if n and C else np.zeros((n, C), np.int64)
        self.right = look(right) if n and C else np.zeros((n, C), np.int64)
        self.names_left, self.names_right = np.asarray(left, str), np.asarray(right, str)
        self.by_phone = {p: np.flatnonzero(o.phone == p) for p in cb.phonemes}
        self.duration = np.maximum(np.asarray(o.end, float) - np.asarray(o.start, float), 0.0)
        self.pose = mean_pose(cb)


def mean_pose(cb) -> np.ndarray:
    """(4,) Matthews-Baker ``(a, b, tx, ty)``: the mean pose over the codebook's training
    frames (all frames if none is marked training): where a synthesised face is drawn."""
    train = [s for s, sp in zip(cb.sentences, cb.splits) if sp == "train"]
    poses = [cb.poses[s] for s in train if s in cb.poses and len(cb.poses[s])]
    if not poses:
        poses = [v for v in cb.poses.values() if len(v)]
    return np.concatenate(poses).mean(axis=0) if poses else np.zeros(4)


_INDEX: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _index(cb, C: int) -> _Index:
    per = _INDEX.setdefault(cb, {})
    if C not in per:
        per[C] = _Index(cb, C)
    return per[C]


def _fallback(cb, ix: _Index, phone: str, allowed: np.ndarray) -> tuple[str, str | None]:
    """The phone to use for ``phone`` and, on a fallback, why."""
    def usable(p):
        return p in ix.by_phone and bool(allowed[ix.by_phone[p]].any())

    if usable(phone):
        return phone, None
    where = "in the codebook" if phone not in ix.by_phone else "outside the excluded sentences"
    if phone in ix.row:
        i = ix.row[phone]
        for j in np.argsort(-cb.S[i], kind="stable"):
            q = cb.phonemes[j]
            if q != phone and usable(q):
                return q, (f"{phone} has no observation {where}; used {q}, the most similar "
                           f"phoneme by S (S = {cb.S[i, j]:.3f})")
    vis = viseme_of(phone)
    for q in VISEMES[vis]:
        if q != phone and usable(q):
            return q, (f"{phone} has no observation {where} and no row in S; used {q}, of the "
                       f"same viseme class '{vis}'")
    for q in (SILENCE,) + PHONES:
        if usable(q):
            return q, f"{phone} has no observation {where}; no similar phoneme either, used {q}"
    raise SynthError("the codebook has no usable observation at all")


def resolve_phone(codebook, phone: str, exclude_sentences: Sequence[str] = ()
                  ) -> tuple[str, str | None]:
    """The phoneme synthesis uses for ``phone`` and the fallback note (None if no fallback)."""
    ix = _index(codebook, 1)
    obs = codebook.observations
    allowed = ~np.isin(obs.sentence, np.asarray(list(exclude_sentences), dtype=str))
    return _fallback(codebook, ix, normalise(phone), allowed)


# ------------------------------------------------------------------ smoothing
@functools.lru_cache(maxsize=4)
def _penalty_eigen(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Eigenpairs of the natural cubic spline penalty ``K = Q R^-1 Q^T`` on knots 0..n-1."""
    Q = np.zeros((n, n - 2))
    j = np.arange(n - 2)
    Q[j, j], Q[j + 1, j], Q[j + 2, j] = 1.0, -2.0, 1.0
    R = np.diag(np.full(n - 2, 2.0 / 3.0)) + np.diag(np.full(n - 3, 1.0 / 6.0), 1) \
        + np.diag(np.full(n - 3, 1.0 / 6.0), -1)
    K = Q @ np.linalg.solve(R, Q.T)
    d, U = np.linalg.eigh((K + K.T) / 2)
    return np.clip(d, 0.0, None), U


def _gcv(lams: np.ndarray, d: np.ndarray, z2: np.ndarray) -> np.ndarray:
    """GCV for ``lams`` (..., G) per column: ``n |(I - A) y|^2 / tr(I - A)^2``; z2 (n, K)."""
    r = lams[..., None] * d / (1.0 + lams[..., None] * d)       # eigenvalues of I - A
    if lams.ndim == 1:                                          # (G, n) -> (G, K)
        return len(d) * (r ** 2 @ z2) / (r.sum(-1) ** 2)[:, None]
    num = np.einsum("kgn,nk->kg", r ** 2, z2)                   # (K, G, n) -> (K, G)
    return len(d) * num / r.sum(-1) ** 2


def gcv_lambda(values: np.ndarray) -> np.ndarray:
    """Per column of ``values`` (n, K) sampled at frames 0..n-1: the GCV-optimal ``lam``.

    The criterion is scipy's (``make_smoothing_spline(lam=None)``, Craven & Wahba):
    ``GCV(lam) = (1/n) |y - f_lam|^2 / (1 - tr A(lam) / n)^2`` with ``f_lam = A(lam) y``,
    ``A = (I + lam K)^-1``. In the eigenbasis of ``K`` both terms are sums, so the whole
    :data:`LAMBDA_GRID` is scored for every column at once, then refined on a finer grid
    around each minimum. O(n^3) once per length ``n`` (cached), O(n K G) per call.
    """
    Y = np.asarray(values, float)
    d, U = _penalty_eigen(len(Y))
    z2 = (U.T @ Y) ** 2
    g = _gcv(LAMBDA_GRID, d, z2)                                 # (G, K)
    best = np.argmin(g, axis=0)
    step = math.log10(LAMBDA_GRID[1] / LAMBDA_GRID[0])
    fine = 10.0 ** (np.log10(LAMBDA_GRID[best])[:, None] + np.linspace(-step, step, 17)[None])
    gf = _gcv(fine, d, z2)                                       # (K, 17)
    return fine[np.arange(len(best)), np.argmin(gf, axis=1)]


def smooth_trajectory(values: np.ndarray, smoothing="gcv") -> tuple[np.ndarray, np.ndarray | None]:
    """Cubic smoothing spline through each column of ``values`` (n, K) at frames 0..n-1.

    ``smoothing``: ``"gcv"`` (``lam`` per column by :func:`gcv_lambda`), a float ``lam``
    (frames^3, the same for every column; 0 interpolates), or ``None`` / ``"off"``. Returns the
    smoothed values and the ``lam`` used per column (None when not smoothed: off, or fewer than
    5 frames, which a smoothing spline cannot take).
    """
    Y = np.asarray(values, float)
    if smoothing is None or smoothing == "off" or len(Y) < 5 or Y.shape[1] == 0:
        return Y.copy(), None
    if isinstance(smoothing, str):
        if smoothing != "gcv":
            raise SynthError(f"smoothing must be 'gcv', 'off', None or a float, got {smoothing!r}")
        lam = gcv_lambda(Y)
    else:
        if not float(smoothing) >= 0:
            raise SynthError(f"smoothing lam must be >= 0, got {smoothing}")
        lam = np.full(Y.shape[1], float(smoothing))
    return _fit(Y, lam), lam


#: above this many frames the per-column fits use scipy directly (no n x n eigenbasis).
_EIGEN_MAX = 1500


def _fit(Y: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Smoothing-spline values at the knots for ``lam`` per column.

    One ``lam`` for all: :func:`scipy.interpolate.make_smoothing_spline` on the whole array.
    Several (GCV): ``f = U diag(1 / (1 + lam d)) U^T y`` in the penalty's eigenbasis, the same
    solution (scipy 1.17 rejects an array ``lam``, and ~1 ms per column would be most of the
    synthesis time); past ``_EIGEN_MAX`` frames, scipy column by column.
    """
    x = np.arange(len(Y), dtype=float)
    if np.all(lam == lam[0]):
        return make_smoothing_spline(x, Y, lam=float(lam[0]))(x)
    if len(Y) > _EIGEN_MAX:
        return np.stack([make_smoothing_spline(x, Y[:, k], lam=float(lam[k]))(x)
                         for k in range(Y.shape[1])], axis=1)
    d, U = _penalty_eigen(len(Y))
    return U @ ((U.T @ Y) / (1.0 + lam[None, :] * d[:, None]))


# ------------------------------------------------------------------ synthesis
def _segments(segments) -> list[Segment]:
    if isinstance(segments, Alignment):
        segments = segments.phones
    segs = [Segment(s.start, s.end, s.phone if s.phone in PHONES else normalise(s.phone), s.label)
            if isinstance(s, Segment) else Segment(float(s[0]), float(s[1]), normalise(s[2]))
            for s in segments]
    if not segs:
        raise SynthError("no phones to synthesise")
    for i, s in enumerate(segs):
        if not (math.isfinite(s.start) and math.isfinite(s.end)) or s.end < s.start:
            raise SynthError(f"phone #{i} {s.phone}: bad span [{s.start}, {s.end}]")
        if i and s.start < segs[i - 1].start:
            raise SynthError(f"phone #{i} {s.phone} starts before the previous phone")
    return segs


#: selection methods: the paper's per-phone choice (Eq. 5) or the sentence-level search.
METHODS = ("paper", "search")
#: a silence frame this far (s) from speech takes the talker's own silence fully.
REST_RAMP = 0.08


def synthesize_parameters(codebook, segments, *, n_best: int = 3, context: int = 1,
                          smoothing="gcv", fps: float = 25.0,
                          exclude_sentences: Sequence[str] = (),
                          clamp_sd: float | None = 3.0, method: str = "paper",
                          speech_only: bool = True, rest_silence: bool = True) -> SynthResult:
    """Synthesise the parameter trajectory of an utterance (Section 4).

    Parameters
    ----------
    codebook : :class:`core.synthesis.Codebook`.
    segments : the target phones with durations: an Alignment, a list of Segment, or
        ``(start, end, label)`` rows (labels normalised).
    n_best : ``N``, examples blended per phone (the paper tries 1, 3, 5).
    context : ``C``, the context width of Eq. 5 (1 = triphones; any ``C >= 0``).
    smoothing : ``"gcv"`` (default), a float ``lam`` (frames^3), or ``None`` / ``"off"``.
    fps : output frame rate.
    exclude_sentences : sentence ids whose observations may not be used (leave-one-out).
    clamp_sd : clip each parameter to ``+-clamp_sd`` sd (None: no clipping).
    method : ``"paper"`` (each phone's ``N`` best by Eq. 5, blended) or ``"search"`` (one unit
        per phone on each of the ``n_best`` best paths over the sentence, blended with equal
        weights, :mod:`core.synthesis.sentence_search`).
    speech_only : with the codebook's speech space (:mod:`core.synthesis.speech_space`), keep
        only the units' speech part; the non-speech part (head pose, blinks, lighting) rests at
        the talker's neutral values (a backdrop's own track replaces it when composited).
    rest_silence : silence rests at the talker's closed-mouth rest, reached :data:`REST_RAMP`
        s away from speech (needs the speech space).
    """
    if method not in METHODS:
        raise SynthError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if n_best < 1 or context < 0 or not fps > 0:
        raise SynthError(f"need n_best >= 1, context >= 0 and fps > 0 "
                         f"(got {n_best}, {context}, {fps})")
    segs = _segments(segments)
    cb, C = codebook, int(context)
    ix = _index(cb, C)
    obs = cb.observations
    allowed = ~np.isin(obs.sentence, np.asarray(list(exclude_sentences), dtype=str)) \
        if len(exclude_sentences) else np.ones(len(obs), bool)
    t0, t1 = segs[0].start, segs[-1].end
    n = int(round((t1 - t0) * fps))
    times = t0 + np.arange(n) / float(fps)
    ends = np.array([s.end for s in segs])
    owner = np.minimum(np.searchsorted(ends, times, side="right"), len(segs) - 1)
    bounds = np.searchsorted(owner, np.arange(len(segs) + 1), side="left")
    K = len(cb.scale)
    out = np.zeros((n, K))
    phones = [s.phone for s in segs]
    pad = [SILENCE] * C + phones + [SILENCE] * C
    choices, notes, fell = [], [], {}
    speech = getattr(cb, "speech", None)
    picks = _search(cb, ix, segs, pad, C, allowed, speech, n_best) if method == "search" \
        else None
    for k, seg in enumerate(segs):
        used, why = _fallback(cb, ix, seg.phone, allowed)
        if why is not None:
            fell.setdefault(why, 0)
            fell[why] += 1
        cand = ix.by_phone[used]
        cand = cand[allowed[cand]]
        tl = [ix.row.get(p, ix.P) for p in pad[k:k + C][::-1]]
        tr = [ix.row.get(p, ix.P) for p in pad[k + C + 1:k + 2 * C + 1]]
        dur = max(seg.end - seg.start, 1e-6)
        if picks is not None:            # a unit on several paths: once, their weights summed
            chosen, count = np.unique([path[k] for path in picks], return_counts=True)
            first = np.argsort([next(i for i, p in enumerate(picks) if p[k] == j)
                                for j in chosen])
            chosen, wts = chosen[first], count[first] / len(picks)
            dsel = context_similarity(cb.S, ix.left[chosen], ix.right[chosen], tl, tr)
        else:
            delta = context_similarity(cb.S, ix.left[cand], ix.right[cand], tl, tr)
            mismatch = np.abs(np.log(np.maximum(ix.duration[cand], 1e-6) / dur))
            order = np.lexsort((np.arange(len(cand)), mismatch, -np.round(delta, 12)))[:n_best]
            chosen, dsel = cand[order], delta[order]
            wts = dsel / dsel.sum() if dsel.sum() > 0 else np.full(len(dsel), 1.0 / len(dsel))
        f0, f1 = int(bounds[k]), int(bounds[k + 1])
        if f1 > f0:
            tau = np.clip((times[f0:f1] - seg.start) / dur, 0.0, 1.0)
            for j, w in zip(chosen, wts):
                a, b = float(obs.start[j]), float(obs.end[j])
                out[f0:f1] += w * cb.trajectories[str(obs.sentence[j])](a + tau * (b - a))
        examples = [Example(str(obs.sentence[j]), int(obs.token[j]), float(obs.start[j]),
                            float(obs.end[j]), (tuple(map(str, ix.names_left[j])),
                                                tuple(map(str, ix.names_right[j]))),
                            float(w)) for j, w in zip(chosen, wts)]
        choices.append(Choice(seg.phone, used, seg.start, seg.end, examples,
                              [float(d) for d in dsel], (f0, f1)))
    for why, count in fell.items():
        notes.append(why + (f" ({count} tokens)" if count > 1 else ""))
    if speech is not None and speech_only and n:
        zs = speech.speech_coords(out)
        if rest_silence:
            zs = talker_silence(speech, segs, times, zs)
        out = speech.from_coords(zs)
    smoothed, lam = smooth_trajectory(out, smoothing)
    if lam is None and smoothing not in (None, "off") and n < 5:
        notes.append(f"only {n} frames: not smoothed (a smoothing spline needs 5)")
    out, smoothed, clip_notes = clamp_trajectory(out, smoothed, cb.scale, clamp_sd)
    notes += clip_notes
    joins = np.unique(bounds[1:-1])
    joins = joins[(joins > 0) & (joins < n)]
    settings = {"n_best": n_best, "context": C, "fps": float(fps),
                "clamp_sd": clamp_sd, "method": method,
                "speech_only": bool(speech is not None and speech_only),
                "rest_silence": bool(speech is not None and speech_only and rest_silence),
                "smoothing": smoothing if isinstance(smoothing, (str, type(None))) else
                float(smoothing), "exclude_sentences": list(exclude_sentences)}
    return SynthResult(times, smoothed, out, choices, notes, joins.astype(np.int64), float(fps),
                       int(cb.n_shape), ix.pose.copy(), lam, tuple(segs), settings)


def clamp_trajectory(out: np.ndarray, smoothed: np.ndarray, scale, clamp_sd: float | None):
    """``(out, smoothed, notes)``: both (n, K) raw trajectories clipped to ``+-clamp_sd`` sd of
    ``scale`` (K,) (None: as they are), and a note of how many values of ``smoothed`` were
    clipped (every synthesiser's last step)."""
    if clamp_sd is None:
        return out, smoothed, []
    lim = float(clamp_sd) * np.asarray(scale, float)
    clipped = int(np.sum(np.abs(smoothed) > lim))
    notes = [f"{clipped} parameter values clipped to +-{clamp_sd:g} sd"] if clipped else []
    return np.clip(out, -lim, lim), np.clip(smoothed, -lim, lim), notes


def talker_silence(speech, segs: list[Segment], times: np.ndarray, zs: np.ndarray
                   ) -> np.ndarray:
    """(n, d) ``zs`` (n, d) with the silence frames at the talker's own silence
    (:meth:`core.synthesis.speech_space.SpeechSpace.silence_coords`: the average posture at
    that distance before or after speech, the closed-mouth rest far from it), blended with
    the units' values over the :data:`REST_RAMP` s next to a phone."""
    from core.synthesis.speech_space import frame_labels, silence_distances

    if not len(times):
        return zs
    fps = 1.0 / float(times[1] - times[0]) if len(times) > 1 else 25.0
    lab = frame_labels(segs, len(times), fps, t0=float(times[0]))
    sil = lab == 0
    if not sil.any():
        return zs
    before, after, nxt, prv = silence_distances(lab)
    target = speech.silence_coords(before, after, nxt, prv)
    ramp = max(REST_RAMP * fps, 1e-9)
    a = np.where(sil, np.clip((np.minimum(before, after) + 1.0) / ramp, 0.0, 1.0), 0.0)
    return a[:, None] * target + (1.0 - a[:, None]) * zs


def _search(cb, ix: _Index, segs, pad, C: int, allowed: np.ndarray, speech,
            n_paths: int) -> list[list[int]]:
    """``n_paths`` paths of one observation per target phone (:mod:`sentence_search`)."""
    from core.synthesis.sentence_search import (CANDIDATES, W_DURATION, search_paths,
                                                unit_boundaries)

    if speech is None:
        raise SynthError("the sentence-level search needs the codebook's speech space; "
                         "rebuild the codebook (workbench codebook PROJECT)")
    if not hasattr(ix, "bounds"):
        ix.bounds = unit_boundaries(cb, speech)
    from core.synthesis.sentence_search import W_POSITION, relative_positions

    dmax = float(sum(2.0 / (i + 1.0) for i in range(1, C + 1))) or 1.0
    if not hasattr(ix, "position"):
        ix.position = relative_positions(cb)
    target_pos = _positions(segs)
    cands, costs = [], []
    for k, seg in enumerate(segs):
        used, _ = _fallback(cb, ix, seg.phone, allowed)
        cand = ix.by_phone[used]
        cand = cand[allowed[cand]]
        tl = [ix.row.get(p, ix.P) for p in pad[k:k + C][::-1]]
        tr = [ix.row.get(p, ix.P) for p in pad[k + C + 1:k + 2 * C + 1]]
        delta = context_similarity(cb.S, ix.left[cand], ix.right[cand], tl, tr)
        dur = max(seg.end - seg.start, 1e-6)
        mismatch = np.abs(np.log(np.maximum(ix.duration[cand], 1e-6) / dur))
        T = (1.0 - delta / dmax) + W_DURATION * mismatch \
            + W_POSITION * np.abs(ix.position[cand] - target_pos[k])
        keep = np.argsort(T, kind="stable")[:CANDIDATES]
        cands.append(cand[keep])
        costs.append(T[keep])
    o = cb.observations
    if not hasattr(ix, "sent_code"):
        _, ix.sent_code = np.unique(o.sentence, return_inverse=True)
    return search_paths(cands, costs, np.array([s.end - s.start for s in segs]),
                        n_paths=n_paths, sentence=ix.sent_code, token=np.asarray(o.token),
                        bounds=ix.bounds)


def _positions(segs) -> np.ndarray:
    """(G,) each phone's centre as a fraction of the utterance's speech (first phone's start
    0, last phone's end 1; silences clipped to [0, 1])."""
    speech = [g for g in segs if g.phone != SILENCE]
    a, b = (speech[0].start, speech[-1].end) if speech else (segs[0].start, segs[-1].end)
    c = np.array([(g.start + g.end) / 2 for g in segs])
    return np.clip((c - a) / max(b - a, 1e-6), 0.0, 1.0)
