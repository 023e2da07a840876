"""Unit selection that plans the whole sentence: a Viterbi search over every phone's candidates.

The paper chooses each phone's examples on their own (Eq. 5). Concatenative speech synthesis
(Hunt & Black 1996) and sample-based faces (Cosatto & Graf 2000) choose the sequence instead:
the path through one candidate per target phone that minimises the sum of target costs and
join costs, found by dynamic programming.

Symbols
-------
``delta_j``   Eq. 5's context similarity of candidate ``j`` (in [0, 1] for C = 1).
``T_j``       target cost: ``(1 - delta_j / delta_max) + w_dur |log(d_j / d)|``, the paper's
              context cost and the duration mismatch (the time warp stretches a unit by
              ``d / d_j``).
``J_ij``      join cost of candidate ``i`` of one phone followed by ``j`` of the next: 0 when
              ``j`` is the next phone token of ``i``'s own recording (the two were contiguous:
              diphones, whole words, whole phrases of GRID's 51 words come out as recorded);
              otherwise ``w_join`` plus the mismatch of the speech part at the boundary: the
              RMS over the speech directions (unit variance each) of the end of ``i`` minus the
              start of ``j``, and ``w_vel`` times that of their velocities (sd per second
              times the target phone's duration, so a stretched unit moves slower).
``M``         candidates per phone: the best ``M`` by target cost (:data:`CANDIDATES`).
The path: ``min sum_k T_{j_k} + sum_k J_{j_k j_{k+1}}``, O(G M^2) for G phones.
"""
from __future__ import annotations

import numpy as np

__all__ = ["search_units", "search_paths", "best_path", "join_costs", "USED_PENALTY", "unit_boundaries", "CANDIDATES", "W_DURATION", "W_JOIN", "W_VELOCITY"]

#: candidates per target phone kept for the search.
CANDIDATES = 40
#: weight of the duration mismatch in the target cost.
W_DURATION = 1.0
#: cost of a join between units that were not contiguous in one recording.
W_JOIN = 0.4
#: weight of the velocity mismatch at a join.
W_VELOCITY = 0.1
#: weight of the mismatch of where in the utterance the phone is (0 = first, 1 = last): the
#: prosody of a sentence's start, middle and end (declination, final lengthening).
W_POSITION = 0.0
#: target cost added to a unit once a path used it (:func:`search_paths`).
USED_PENALTY = 1.0


def relative_positions(codebook) -> np.ndarray:
    """(n_obs,) each observation's centre as a fraction of its sentence's speech."""
    from core.speech.phones import SILENCE

    obs = codebook.observations
    out = np.zeros(len(obs))
    for sid in np.unique(obs.sentence):
        rows = np.flatnonzero(obs.sentence == sid)
        speech = [g for g in codebook.alignments[str(sid)].phones if g.phone != SILENCE]
        if not speech:
            continue
        a, b = speech[0].start, speech[-1].end
        c = (obs.start[rows] + obs.end[rows]) / 2
        out[rows] = np.clip((c - a) / max(b - a, 1e-6), 0.0, 1.0)
    return out


def unit_boundaries(codebook, speech) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per observation: speech coordinates ``z_S`` at its start and end (n_obs, d) and their
    velocities (n_obs, d) per second, from each sentence's trajectory (one pass per sentence)."""
    obs = codebook.observations
    n, d = len(obs), speech.n_speech
    zs0, zs1, v0, v1 = (np.zeros((n, d)) for _ in range(4))
    for sid in np.unique(obs.sentence):
        rows = np.flatnonzero(obs.sentence == sid)
        tr = codebook.trajectories[str(sid)]
        z = speech.speech_coords(tr.values)
        t = tr.times
        vel = np.gradient(z, t, axis=0) if len(t) > 1 else np.zeros_like(z)
        for key, out, src in ((obs.start, zs0, z), (obs.end, zs1, z), (obs.start, v0, vel),
                              (obs.end, v1, vel)):
            out[rows] = np.stack([np.interp(key[rows], t, src[:, m]) for m in range(d)], 1)
    return zs0, zs1, v0, v1


def _rms_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(m, k) RMS over columns of the difference of every row of ``a`` (m, d) and ``b`` (k, d),
    by ``|a|^2 + |b|^2 - 2 a.b`` (one matrix product)."""
    d2 = (a * a).sum(1)[:, None] + (b * b).sum(1)[None] - 2.0 * (a @ b.T)
    return np.sqrt(np.maximum(d2, 0.0) / max(a.shape[1], 1))


def join_costs(candidates: list[np.ndarray], durations: np.ndarray, *, sentence: np.ndarray,
               token: np.ndarray, bounds, w_join: float = W_JOIN,
               w_vel: float = W_VELOCITY) -> list[np.ndarray]:
    """``J`` between every pair of consecutive phones' candidates: (m_{k-1}, m_k) each
    (module docstring), computed once per sentence for every path."""
    zs0, zs1, v0, v1 = bounds
    out = []
    for k in range(1, len(candidates)):
        a, b = candidates[k - 1], candidates[k]
        d = max(float(durations[k]), 1e-3)
        J = w_join + _rms_distance(zs1[a], zs0[b]) + w_vel * d * _rms_distance(v1[a], v0[b])
        contiguous = (sentence[a][:, None] == sentence[b][None]) & \
            (token[a][:, None] + 1 == token[b][None])
        J[contiguous] = 0.0
        out.append(J)
    return out


def search_paths(candidates: list[np.ndarray], target_costs: list[np.ndarray],
                 durations: np.ndarray, *, n_paths: int, sentence: np.ndarray,
                 token: np.ndarray, bounds, w_join: float = W_JOIN,
                 w_vel: float = W_VELOCITY) -> list[list[int]]:
    """``n_paths`` distinct paths, best first: after each search, the units it used cost
    :data:`USED_PENALTY` more as targets, so the next path is the best one through other
    recordings where they are nearly as good (blending a few whole paths averages out one
    recording's idiosyncrasies while each path keeps its recorded transitions)."""
    joins = join_costs(candidates, durations, sentence=sentence, token=token, bounds=bounds,
                       w_join=w_join, w_vel=w_vel)
    costs = [np.asarray(c, float).copy() for c in target_costs]
    paths = []
    for _ in range(max(1, int(n_paths))):
        path = best_path(costs, joins)
        paths.append([int(candidates[k][j]) for k, j in enumerate(path)])
        for k, j in enumerate(path):
            costs[k][j] += USED_PENALTY
    return paths


def best_path(target_costs: list[np.ndarray], joins: list[np.ndarray]) -> list[int]:
    """Viterbi: the candidate index per phone minimising the target costs (m_k,) plus the
    join costs (m_{k-1}, m_k) along the path."""
    cost = np.asarray(target_costs[0], float).copy()
    back = []
    for k, J in enumerate(joins, start=1):
        tot = cost[:, None] + J
        arg = np.argmin(tot, axis=0)
        back.append(arg)
        cost = tot[arg, np.arange(J.shape[1])] + target_costs[k]
    path = [int(np.argmin(cost))]
    for arg in reversed(back):
        path.append(int(arg[path[-1]]))
    return path[::-1]


def search_units(candidates: list[np.ndarray], target_costs: list[np.ndarray],
                 durations: np.ndarray, *, sentence: np.ndarray, token: np.ndarray,
                 bounds: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                 w_join: float = W_JOIN, w_vel: float = W_VELOCITY) -> list[int]:
    """The best path: one observation index per target phone (module docstring).

    Parameters
    ----------
    candidates : per target phone (m_k,) int observation indices.
    target_costs : per target phone (m_k,) float ``T_j``.
    durations : (G,) target phone durations (s).
    sentence, token : (n_obs,) each observation's recording and phone index in it.
    bounds : :func:`unit_boundaries` of the codebook.
    """
    joins = join_costs(candidates, durations, sentence=sentence, token=token, bounds=bounds,
                       w_join=w_join, w_vel=w_vel)
    path = best_path([np.asarray(c, float) for c in target_costs], joins)
    return [int(candidates[k][j]) for k, j in enumerate(path)]
