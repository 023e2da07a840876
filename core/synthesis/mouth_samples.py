"""Recorded mouth samples for the sample-based renderer (issue 22, part 2).

For each output frame one recorded frame of the talker: among the codebook's training frames
(tracked parameters, head poses, their sentence's video), the ``candidates`` nearest the
synthesised frame in the speech coordinates ``z_S`` (sd units; without a speech space, the
normalised parameters), then a Viterbi path over them minimising

    sum_t |z_S(t) - z_S(sample_t)|^2  +  switch * [sample_t is not the frame after sample_{t-1}]

so runs of consecutive recorded frames are kept where they fit (no texture popping from frame
to frame), and a jump to another recording is paid for (Cosatto & Graf 2000's sample
selection; Video Rewrite's triphone video pieces). One sample per frame: the renderer never
blends two recorded mouths, so teeth and tongue never ghost.

:func:`select_samples` chooses; :func:`load_samples` reads the chosen frames from the
recordings (each sentence's video opened once) with their landmarks from the track.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["SampleChoice", "MouthSamples", "select_samples", "load_samples", "mouth_samples"]

#: a jump to another recorded frame costs this much squared distance (sd units^2): on GRID
#: s1's held-out sentences 0.5 gave a new run every 1.7 frames (mean distance 0.98 sd), 2.0
#: every 2.7 frames (1.08 sd), 8.0 every 3.7 (1.18 sd).
SWITCH_COST = 2.0
CANDIDATES = 12


@dataclass(eq=False)
class SampleChoice:
    """Per output frame the chosen recorded frame: ``sentence`` (n,) str, ``frame`` (n,) int,
    ``distance`` (n,) its speech distance (sd units), ``runs``: the number of recorded runs."""

    sentence: np.ndarray
    frame: np.ndarray
    distance: np.ndarray

    @property
    def runs(self) -> int:
        if not len(self.frame):
            return 0
        cont = (self.sentence[1:] == self.sentence[:-1]) & (self.frame[1:] == self.frame[:-1] + 1)
        return int(1 + (~cont).sum())


@dataclass(eq=False)
class MouthSamples:
    """The recorded samples of an utterance: ``images[i]`` (h, w, 3) uint8 and ``points[i]``
    (n_points, 2) its landmarks for output frame ``i`` (:meth:`get`)."""

    choice: SampleChoice
    images: list
    points: np.ndarray
    notes: list = field(default_factory=list)

    def get(self, i: int):
        img = self.images[i]
        return None if img is None else (img, self.points[i])


class _Database:
    def __init__(self, codebook, exclude=()):
        sids, frames, Z = [], [], []
        sp = getattr(codebook, "speech", None)
        scale = np.asarray(codebook.scale, float) if hasattr(codebook, "scale") else None
        for s, split in zip(codebook.sentences, codebook.splits):
            if split != "train" or s in exclude or s not in codebook.trajectories \
                    or s not in codebook.poses:
                continue
            v = np.asarray(codebook.trajectories[s].values, float)
            m = min(len(v), len(codebook.poses[s]))
            ok = np.isfinite(v[:m]).all(1) & np.isfinite(np.asarray(codebook.poses[s])[:m]).all(1)
            idx = np.flatnonzero(ok)
            if not len(idx):
                continue
            sids.append(np.full(len(idx), s, object))
            frames.append(idx)
            Z.append(self._coords(sp, scale, v[idx]))
        if not Z:
            raise ValueError("the codebook has no tracked training frame to take samples from")
        self.sid = np.concatenate(sids)
        self.frame = np.concatenate(frames)
        self.Z = np.concatenate(Z).astype(np.float32)
        self.sp, self.scale = sp, scale
        # key: (sentence, frame) -> row, to find the next recorded frame
        self.row = {(s, int(f)): i for i, (s, f) in enumerate(zip(self.sid, self.frame))}

    @staticmethod
    def _coords(sp, scale, x):
        if sp is not None:
            return sp.speech_coords(x)
        return x / (scale if scale is not None else np.maximum(x.std(0), 1e-9))

    def coords(self, x):
        return self._coords(self.sp, self.scale, np.asarray(x, float))


_DB_CACHE: dict = {}


def _database(codebook, exclude=()):
    key = (id(codebook), tuple(sorted(exclude)))
    hit = _DB_CACHE.get(key)
    if hit is not None and hit[0] is codebook:
        return hit[1]
    db = _Database(codebook, exclude)
    if len(_DB_CACHE) > 4:
        _DB_CACHE.clear()
    _DB_CACHE[key] = (codebook, db)
    return db


def select_samples(codebook, params: np.ndarray, *, exclude=(), switch: float = SWITCH_COST,
                   candidates: int = CANDIDATES) -> SampleChoice:
    """The recorded frame for each row of ``params`` (n, K) raw (module docstring);
    ``exclude``: sentences not to take samples from (e.g. the one being re-synthesised)."""
    db = _database(codebook, exclude)
    z = db.coords(params).astype(np.float32)                     # (n, d)
    n, c = len(z), min(candidates, len(db.Z))
    if n == 0:
        return SampleChoice(np.zeros(0, object), np.zeros(0, int), np.zeros(0))
    d2 = (z ** 2).sum(1)[:, None] + (db.Z ** 2).sum(1)[None] - 2 * z @ db.Z.T
    d2 = np.maximum(d2, 0)
    cand = np.argpartition(d2, c - 1, axis=1)[:, :c]              # (n, c)
    # also offer the successor of each of the previous frame's candidates: a run continues
    succ = np.full((n, c), -1)
    for t in range(1, n):
        for j, r in enumerate(cand[t - 1]):
            succ[t, j] = db.row.get((db.sid[r], int(db.frame[r]) + 1), -1)
    C = np.concatenate([cand, np.where(succ >= 0, succ, cand)], 1)   # (n, 2c)
    cost_t = np.take_along_axis(d2, C, 1)
    total = cost_t[0].copy()
    back = np.zeros((n, C.shape[1]), int)
    nxt = lambda r: db.row.get((db.sid[r], int(db.frame[r]) + 1), -2)
    for t in range(1, n):
        prev_next = np.array([nxt(r) for r in C[t - 1]])            # (2c,)
        same = prev_next[:, None] == C[t][None, :]                  # (prev, cur)
        trans = total[:, None] + np.where(same, 0.0, switch)
        back[t] = np.argmin(trans, 0)
        total = trans[back[t], np.arange(C.shape[1])] + cost_t[t]
    path = np.zeros(n, int)
    path[-1] = int(np.argmin(total))
    for t in range(n - 1, 0, -1):
        path[t - 1] = back[t, path[t]]
    rows = C[np.arange(n), path]
    return SampleChoice(db.sid[rows], db.frame[rows].astype(int),
                        np.sqrt(np.take_along_axis(d2, rows[:, None], 1)[:, 0]))


def load_samples(directory, codebook, model, choice: SampleChoice, *,
                 frames_cache: dict | None = None) -> MouthSamples:
    """Read the chosen frames (:func:`core.synthesis.sources.sentence_video`) and their
    landmarks (the codebook's tracked shape parameters at the frame's head pose). A sentence
    whose video cannot be read leaves its frames without a sample (model pixels there)."""
    from core.media.video import VideoError, VideoReader
    from core.synthesis.evaluation import landmark_track
    from core.synthesis.sources import sentence_videos

    n, k = len(choice.frame), codebook.n_shape
    images: list = [None] * n
    points = np.full((n, model.n_points, 2), np.nan)
    notes = []
    cache = frames_cache if frames_cache is not None else {}
    order = list(dict.fromkeys(choice.sentence.tolist()))
    videos = sentence_videos(directory, [s for s in order if any(
        (s, int(f)) not in cache for f in choice.frame[choice.sentence == s])])
    for s in order:
        at = np.flatnonzero(choice.sentence == s)
        want = sorted(set(choice.frame[at].tolist()))
        got = {f: cache[(s, f)] for f in want if (s, f) in cache}
        if len(got) < len(want):
            path = videos.get(s)
            if path is None:
                notes.append(f"no video for {s}: model pixels on {len(at)} frames")
                continue
            try:
                with VideoReader(path) as reader:
                    for lo, hi in _runs([f for f in want if f not in got]):
                        for f, img in zip(range(lo, hi), reader.iter_frames(lo, hi)):
                            got[f] = cache[(s, f)] = img
            except VideoError as exc:
                notes.append(f"{path}: {exc}; model pixels on {len(at)} frames")
                continue
        v = np.asarray(codebook.trajectories[s].values, float)
        P = np.asarray(codebook.poses[s], float)
        f_at = choice.frame[at]
        pts = landmark_track(model, v[f_at, :k], P[f_at])
        for j, (i, f) in enumerate(zip(at, f_at)):
            if int(f) in got:
                images[i] = got[int(f)]
                points[i] = pts[j]
    return MouthSamples(choice, images, points, notes)


def _runs(frames: list[int], gap: int = 3) -> list[tuple[int, int]]:
    """``[(start, stop), ...]`` covering sorted ``frames``, joining runs ``gap`` frames apart
    (decoding a few frames is cheaper than another seek)."""
    out: list[list[int]] = []
    for f in frames:
        if out and f - out[-1][1] <= gap:
            out[-1][1] = f + 1
        else:
            out.append([f, f + 1])
    return [(a, b) for a, b in out]


def mouth_samples(directory, codebook, model, params: np.ndarray, *, exclude=()) -> MouthSamples:
    """:func:`select_samples` then :func:`load_samples`."""
    return load_samples(directory, codebook, model,
                        select_samples(codebook, params, exclude=exclude))
