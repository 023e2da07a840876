"""Objective evaluation of the synthesiser on held-out sentences, with baselines.

Every held-out sentence (split ``test``) is synthesised from the codebook with its own phone
timings (its TextGrid) and compared frame by frame with its original trajectory (the frames
projected onto the model). The held-out sentences never reach the selection: the codebook
builds observations from ``train`` sentences only (checked here: :class:`EvaluationError` if
one is found), every synthesis also passes ``exclude_sentences=(sid,)``, and every chosen
example is checked to come from a training sentence.

Measures (``x`` = parameters in sd units, ``x_m / sqrt(lambda_m)``; means over sentences)
-------------------------------------------------------------------------------------------
``rmse``      per-mode RMSE in sd units, averaged over the ``K`` modes (also ``rmse_p`` shape,
              ``rmse_q`` appearance).
``r``         Pearson correlation per mode, averaged over modes; ``r_p1..r_p3`` the first three
              shape modes (a mode constant over a sentence has no correlation: left out).
``lm``        landmark distance: model landmarks at the synthesised ``p`` vs at the original
              ``p``, both with the original frame's pose; mean over the lip points (outer and
              inner lip; all points if the scheme names none) and frames, divided by that
              frame's original mouth width ``|p54 - p48|`` (the mouth corners).
``lm_truth``  the same against the ground-truth landmarks of the sample talker (when the project
              has them): for the original row this is the model's own reconstruction error.
``dtw``       symmetric dynamic time warping (diagonal steps weigh 2, Sakoe & Chiba) with the
              RMS over modes as local cost, divided by ``n + m``: 0 for identical sequences.
``join``      mean velocity change at the phone boundaries, :func:`join_velocity_jumps`
              (sd per frame); the original row gives natural speech's value at the same joins.
``var``       variance ratio ``sum_m var(synth_m) / sum_m var(orig_m)``: < 1 is over-smoothing.
``r_open``, ``open_err``, ``lip_shape``, ``lip_<class>``  measures that look at the mouth
              whatever the parameters' split (:mod:`core.synthesis.mouth_measures`): the
              inner-lip opening's correlation with the original's and its mean error, the lip
              points' error after aligning the lips by their own similarity, and the lip error
              per phone class (``lip_bilabial``: P B M, where the lips must close), all over the
              mouth width.

The non-speech part: with the codebook's speech space (:mod:`core.synthesis.speech_space`)
every row's parameters are reduced to their speech part, the non-speech part (head turn and
nod, blinks, lighting) at the talker's neutral values: it never comes from the held-out
sentence itself, which would hand every row the original's head motion. ``floor`` is the
original itself so reduced: the best any method can do in that setting.

Rows
----
``random``     random lip movement: per mode, white noise low-pass filtered (2nd-order Butterworth,
               zero phase, 4 Hz: syllable rate) rescaled to the mode's mean and sd over the
               training frames; seeded per sentence.
``viseme``     static viseme lookup: the middle sample of each phoneme's mean representation
               ``P^i`` (codebook) at each phone centre, linearly interpolated, held at the ends.
``dominance``  Cohen-Massaro coarticulation (as :mod:`core.sample.articulation` does for the
               talker's controls, here on the parameters): targets the same middle samples, dominance
               ``D_i(t) = alpha_i exp(-theta |t - c_i|)``, ``F(t) = sum D_i T_i / sum D_i``;
               ``alpha`` by viseme class (:data:`DOMINANCE_ALPHA`: lip closures and lip-tuck
               2.0, rounded 1.5, dental 1.2, open vowels 1.0, tongue and velar consonants 0.6,
               silence 0.5), ``theta`` 14 /s before the centre and 16 /s after; chosen a priori
               (not fitted to these sentences), and not the talker's own values.
``N=1..``      the synthesiser (:func:`core.synthesis.synthesize_parameters`, GCV smoothing).
``search``     the sentence-level search (:mod:`core.synthesis.sentence_search`) at its
               defaults (:data:`core.synthesis.methods.DEFAULTS`: 5 paths, C = 2).
``search + sound``  the search blended with the acoustic predictor's reading of the held-out
               sentence's own sound (:mod:`core.synthesis.sound_blend`; the phones and their
               timing come from that sound already): only with a trained acoustic predictor.
``linear``     baseline: the 15-frame window of one-hot phones through ridge regression to the
               speech part (:func:`core.synthesis.learned.train_linear`, trained here).
``learned``    the project's sliding-window network (:mod:`core.synthesis.learned`).
``floor``      the original's speech part, the non-speech part neutral (see above).
``original, smoothed``  the original trajectory through the same smoothing spline (the paper's
               "original (smoothed)" condition).
``original``   the original itself, re-synthesised through the model: 0 error by construction
               in parameters and ``lm``; its ``lm_truth`` is the model's reconstruction error.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
from scipy.signal import butter, filtfilt

from core.media.progress import CancelFn, ProgressFn, Reporter
from core.synthesis.mouth_measures import mouth_points, mouth_scores
from core.synthesis.speech_space import SYMBOLS, frame_labels
from core.synthesis.unit_selection import resolve_phone, smooth_trajectory, synthesize_parameters

__all__ = ["EvaluationError", "Evaluation", "evaluate", "evaluate_project", "score",
           "random_baseline", "viseme_baseline", "dominance_baseline", "dtw_cost",
           "landmark_track", "join_velocity_jumps", "DOMINANCE_ALPHA", "DOMINANCE_THETA",
           "METRICS"]

#: Cohen-Massaro dominance magnitude per MPEG-4 viseme class (see the module docstring).
DOMINANCE_ALPHA = {"PP": 2.0, "FF": 2.0, "CH": 1.5, "U": 1.5, "O": 1.5, "TH": 1.2,
                   "aa": 1.0, "E": 1.0, "I": 1.0, "RR": 1.0, "DD": 0.6, "nn": 0.6, "SS": 0.6,
                   "kk": 0.6, "sil": 0.5}
#: dominance decay rates (1/s) before and after a phone's centre.
DOMINANCE_THETA = (14.0, 16.0)
METRICS = ("rmse", "rmse_p", "rmse_q", "r", "r_p1", "r_p2", "r_p3", "lm", "lm_truth", "dtw",
           "join", "var", "r_open", "open_err", "lip_shape", "lip_bilabial", "lip_labiodental",
           "lip_rounded", "lip_open", "lip_other")
_LOWER_BETTER = {"rmse", "rmse_p", "rmse_q", "lm", "lm_truth", "dtw", "open_err", "lip_shape",
                 "lip_bilabial", "lip_labiodental", "lip_rounded", "lip_open", "lip_other"}


class EvaluationError(ValueError):
    """The evaluation cannot run (no held-out sentences, a held-out sentence in the codebook)."""


# ------------------------------------------------------------------ measures
def dtw_cost(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric DTW between (n, K) and (m, K), local cost RMS over columns, / (n + m)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    n, m = len(a), len(b)
    c = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).mean(-1))
    D = np.full((n + 1, m + 1), np.inf)
    D[0, 0] = 0.0
    for s in range(2, n + m + 1):                 # anti-diagonals i + j = s (1-based cells)
        i = np.arange(max(1, s - m), min(n, s - 1) + 1)
        j = s - i
        cc = c[i - 1, j - 1]
        D[i, j] = np.minimum(D[i - 1, j - 1] + 2 * cc, np.minimum(D[i - 1, j], D[i, j - 1]) + cc)
    return float(D[n, m] / (n + m))


def join_velocity_jumps(values: np.ndarray, joins: np.ndarray) -> np.ndarray:
    """Velocity change at each join ``j`` (m, K): mean of ``|x[j+1] - 2x[j] + x[j-1]|`` at the
    two frames meeting there (``j - 1`` and ``j``), i.e. the change of the per-frame velocity
    across the boundary (a step of size ``a`` gives ``|a|``). Joins too near an end are dropped.
    """
    X = np.asarray(values, float)
    J = np.asarray(joins, dtype=np.int64)
    J = J[(J >= 2) & (J <= len(X) - 2)]
    acc = np.abs(X[2:] - 2 * X[1:-1] + X[:-2])                  # row i: second difference at i+1
    return (acc[J - 2] + acc[J - 1]) / 2.0


def _lip_points(model) -> tuple[np.ndarray, tuple[int, int]]:
    sch = model.scheme
    if sch is not None:
        names = list(sch.point_names)
        if "mouth_corner_right" in names and "mouth_corner_left" in names:
            lips = [i for g in ("outer_lip", "inner_lip") for i in sch.groups.get(g, ())]
            return (np.array(sorted(lips)) if lips else np.arange(model.n_points),
                    (names.index("mouth_corner_right"), names.index("mouth_corner_left")))
    if model.n_points == 68:
        return np.arange(48, 68), (48, 54)
    raise EvaluationError("the model's scheme names no mouth corners (needed for the mouth width)")


def landmark_track(model, p: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Image landmarks (n, n_points, 2) for shape parameters (n, k), poses (n, 4) (a, b, tx, ty)."""
    shp = model.shape.pca.reconstruct(np.asarray(p, float)).reshape(len(p), -1, 2)
    a, b = 1.0 + poses[:, 0], poses[:, 1]
    A = np.stack([np.stack([a, -b], -1), np.stack([b, a], -1)], -2)       # (n, 2, 2)
    return np.einsum("nij,npj->npi", A, shp) + poses[:, None, 2:4]


def score(original: np.ndarray, synth: np.ndarray, *, scale: np.ndarray, n_shape: int,
          joins: np.ndarray, lm_original: np.ndarray | None = None,
          lm_synth: np.ndarray | None = None, lm_truth: np.ndarray | None = None,
          lips: np.ndarray | None = None, corners: tuple[int, int] = (48, 54)) -> dict:
    """The measures of one sentence (see the module docstring); raw (n, K) arrays, same n."""
    x, y = np.asarray(synth, float) / scale, np.asarray(original, float) / scale
    err = np.sqrt(((x - y) ** 2).mean(axis=0))
    with np.errstate(invalid="ignore", divide="ignore"):
        xc, yc = x - x.mean(0), y - y.mean(0)
        r = (xc * yc).sum(0) / np.sqrt((xc ** 2).sum(0) * (yc ** 2).sum(0))
    out = {"rmse": float(err.mean()), "rmse_p": float(err[:n_shape].mean()),
           "rmse_q": float(err[n_shape:].mean()) if len(err) > n_shape else math.nan,
           "r": float(np.nanmean(r)) if np.isfinite(r).any() else math.nan,
           "dtw": dtw_cost(x, y), "var": float(x.var(0).sum() / max(y.var(0).sum(), 1e-300))}
    for i in range(3):
        out[f"r_p{i + 1}"] = float(r[i]) if i < n_shape and np.isfinite(r[i]) else math.nan
    jj = join_velocity_jumps(x, joins)
    out["join"] = float(jj.mean()) if jj.size else math.nan
    out["lm"] = out["lm_truth"] = math.nan
    if lm_synth is not None:
        sel = slice(None) if lips is None else lips
        for key, ref in (("lm", lm_original), ("lm_truth", lm_truth)):
            if ref is not None:
                width = np.linalg.norm(ref[:, corners[1]] - ref[:, corners[0]], axis=-1)
                d = np.linalg.norm(lm_synth[:, sel] - ref[:, sel], axis=-1).mean(axis=1)
                out[key] = float(np.mean(d / np.maximum(width, 1e-9)))
    return out


# ------------------------------------------------------------------ baselines
def _frames(segments, fps: float) -> np.ndarray:
    t0, t1 = segments[0].start, segments[-1].end
    return t0 + np.arange(int(round((t1 - t0) * fps))) / float(fps)


def _targets(codebook, segments) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Phone centres (g,), raw targets (g, K) = middle sample of each phoneme's ``P^i``."""
    mid = codebook.means.shape[1] // 2
    used = [resolve_phone(codebook, s.phone)[0] for s in segments]
    T = np.stack([codebook.means[codebook.index(u), mid] for u in used]) * codebook.scale
    c = np.array([(s.start + s.end) / 2 for s in segments])
    return c, T, used


def random_baseline(codebook, n: int, fps: float = 25.0, seed: int = 0,
                    cutoff: float = 4.0) -> np.ndarray:
    """(n, K) raw random lip movement with the training frames' per-mode mean and sd."""
    train = [codebook.trajectories[s].values for s, sp in zip(codebook.sentences, codebook.splits)
             if sp == "train"]
    X = np.concatenate(train) / codebook.scale
    rng = np.random.default_rng(seed)
    pad = int(fps)
    noise = rng.normal(size=(n + 2 * pad, X.shape[1]))
    b, a = butter(2, min(cutoff / (fps / 2.0), 0.99))
    z = filtfilt(b, a, noise, axis=0)[pad:pad + n]
    z = (z - z.mean(0)) / np.maximum(z.std(0), 1e-12)
    return (X.mean(0) + z * X.std(0)) * codebook.scale


def viseme_baseline(codebook, segments, fps: float = 25.0) -> np.ndarray:
    """(n, K) raw: phoneme-mean middle samples at the phone centres, linearly interpolated."""
    c, T, _ = _targets(codebook, segments)
    keep = np.concatenate([[True], np.diff(c) > 0])
    t = _frames(segments, fps)
    return np.stack([np.interp(t, c[keep], T[keep, k]) for k in range(T.shape[1])], axis=1)


def dominance_baseline(codebook, segments, fps: float = 25.0, alpha: dict | None = None,
                       theta: tuple[float, float] = DOMINANCE_THETA) -> np.ndarray:
    """(n, K) raw: Cohen-Massaro dominance-weighted targets (see the module docstring)."""
    from core.speech.phones import viseme_of

    alpha = DOMINANCE_ALPHA if alpha is None else alpha
    c, T, used = _targets(codebook, segments)
    a = np.array([alpha[viseme_of(s.phone)] for s in segments])
    t = _frames(segments, fps)[:, None]
    d = t - c[None]
    D = a[None] * np.exp(-np.where(d < 0, theta[0], theta[1]) * np.abs(d))    # (n, g)
    return (D @ T) / np.maximum(D.sum(1, keepdims=True), 1e-300)


# ------------------------------------------------------------------ the evaluation
@dataclass
class Evaluation:
    """Rows (method -> mean measures), per-sentence measures, notes, settings."""

    rows: dict[str, dict]
    per_sentence: dict[str, dict[str, dict]]
    sentences: list[str]
    notes: list[str] = field(default_factory=list)
    settings: dict = field(default_factory=dict)

    def beats(self, method: str, baseline: str, metric: str) -> bool:
        """Whether ``method`` is better than ``baseline`` on ``metric`` (lower or higher)."""
        a, b = self.rows[method][metric], self.rows[baseline][metric]
        return a < b if metric in _LOWER_BETTER else a > b

    def to_dict(self) -> dict:
        clean = lambda d: {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                           for k, v in d.items()}
        return {"sentences": self.sentences, "settings": self.settings, "notes": self.notes,
                "rows": {m: clean(r) for m, r in self.rows.items()},
                "per_sentence": {m: {s: clean(r) for s, r in d.items()}
                                 for m, d in self.per_sentence.items()}}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1)

    def table(self) -> str:
        """The table as text: one row per method, the measures as columns."""
        cols = [("rmse", "RMSE"), ("r", "r"), ("r_p1", "r p1"), ("r_p2", "r p2"),
                ("r_p3", "r p3"), ("lm", "lm/mw"), ("lm_truth", "truth/mw"), ("dtw", "DTW"),
                ("join", "join"), ("var", "var"), ("r_open", "r_open"),
                ("open_err", "open_err"), ("lip_shape", "lip_shape"),
                ("lip_bilabial", "lip_PBM")]
        w = max(len(m) for m in self.rows) + 2
        width = {k: max(9, len(h) + 1) for k, h in cols}
        digits = {"lip_shape": 4}       # its goal and the floor differ in the fourth place
        lines = [f"{'method':<{w}}" + "".join(f"{h:>{width[k]}}" for k, h in cols)]
        for m, row in self.rows.items():
            lines.append(f"{m:<{w}}" + "".join(
                f"{row[k]:>{width[k]}.{digits.get(k, 3)}f}" if math.isfinite(row[k])
                else f"{'-':>{width[k]}}" for k, _ in cols))
        return "\n".join(lines)


def _segments_of(codebook, sid: str, project: Path | None, entry: dict | None):
    from core.speech.alignment_files import read_textgrid

    if project is not None and entry is not None and entry.get("textgrid"):
        path = project / entry["textgrid"]
        if path.exists():
            return list(read_textgrid(path).phones)
    return list(codebook.alignments[sid].phones)


def _length_note(lengths: dict, n_tests: int) -> str:
    """One note for the held-out sentences whose synthesis (the phones' span) and tracked
    original differ in length: ``lengths`` sid -> (original frames, synthesis frames)."""
    diffs = sorted({s - o for o, s in lengths.values()})
    sid, (o, s) = next(iter(sorted(lengths.items())))
    return (f"{len(lengths)} of {n_tests} held-out sentences: the synthesis (the phones' span) "
            f"and the tracked original differ by {', '.join(f'{d:+d}' for d in diffs)} "
            f"frames, each compared over the shorter (e.g. {sid}: {o} original frames, "
            f"synthesis {s})")


def evaluate(codebook, model, *, project_dir=None, n_values: Sequence[int] = (1, 3, 5),
             context: int = 1, smoothing="gcv", seed: int = 0, search: bool = True,
             predictor=None, linear: bool = True, acoustic=None, audio_of=None,
             progress: ProgressFn | None = None, cancel: CancelFn | None = None) -> Evaluation:
    """Evaluate on the codebook's held-out sentences (see the module docstring).

    ``project_dir`` (optional) supplies the TextGrids and the ground-truth landmarks.
    ``search``: a row for the sentence-level search (``search``); ``predictor``: a trained
    :class:`core.synthesis.learned.Predictor` for the ``learned`` row; ``linear``: the linear
    sliding-window baseline (``linear``, trained here on the training sentences). These three
    need the codebook's speech space. ``acoustic`` (an acoustic predictor with sound weights)
    and ``audio_of(sid)`` (each held-out sentence's recording): the ``search + sound`` row,
    the search blended with what the sentence's own sound says
    (:mod:`core.synthesis.sound_blend`).
    """
    rep, cb = Reporter(progress, cancel), codebook
    tests = [s for s, sp in zip(cb.sentences, cb.splits) if sp == "test"]
    if not tests:
        raise EvaluationError("the codebook has no held-out (test) sentences")
    leaked = sorted(set(tests) & set(np.unique(cb.observations.sentence).tolist()))
    if leaked:
        raise EvaluationError(f"held-out sentences have observations in the codebook: {leaked}")
    project, entries = (Path(project_dir) if project_dir is not None else None), {}
    if project is not None and (project / "project.json").exists():
        man = json.loads((project / "project.json").read_text(encoding="utf-8"))
        entries = {e["id"]: e for src in man.get("sources", []) for e in src.get("sentences", [])}
    train = {s for s, sp in zip(cb.sentences, cb.splits) if sp == "train"}
    lips, corners = _lip_points(model)
    fps = float(cb.settings.get("fps", 25.0))
    speech = getattr(cb, "speech", None)
    search, linear = search and speech is not None, linear and speech is not None
    lin = None
    if linear:
        from core.synthesis.learned import train_linear

        lin = train_linear(cb)
    from core.synthesis.sound_blend import ROW as SOUND, blend_with_sound, sound_weights

    notes: set[str] = set()
    sound = search and acoustic is not None and audio_of is not None \
        and sound_weights(acoustic) is not None
    if sound:
        try:
            audios = {sid: audio_of(sid) for sid in tests}
        except (OSError, ValueError) as exc:     # PredictorError is a ValueError
            sound = False
            notes.add(f"no '{SOUND}' row: {exc}")
    extra = (["search"] if search else []) + ([SOUND] if sound else []) \
        + (["linear"] if linear else []) \
        + (["learned"] if predictor is not None and speech is not None else [])
    methods = ["random", "viseme", "dominance"] + [f"N={n}" for n in n_values] + extra \
        + ["original, smoothed"] + (["floor"] if speech is not None else []) + ["original"]
    per, lengths = {m: {} for m in methods}, {}
    mp = mouth_points(model.scheme, model.n_points)
    for i, sid in enumerate(tests):
        rep.step(i / len(tests), f"evaluating {sid}")
        segs = _segments_of(cb, sid, project, entries.get(sid))
        orig, poses = cb.trajectories[sid].values, cb.poses[sid]
        runs = {"random": random_baseline(cb, len(_frames(segs, fps)), fps, seed + i),
                "viseme": viseme_baseline(cb, segs, fps),
                "dominance": dominance_baseline(cb, segs, fps)}
        t = _frames(segs, fps)   # joins: the first frame of every phone after the first
        joins = np.unique(np.searchsorted(t, [g.start for g in segs[1:]], side="left"))
        joins = joins[(joins > 0) & (joins < len(t))]
        for n in n_values:
            res = synthesize_parameters(cb, segs, n_best=n, context=context, smoothing=smoothing,
                                        fps=fps, exclude_sentences=(sid,))
            bad = {e.sentence for c in res.choices for e in c.examples} - train
            if bad:
                raise EvaluationError(f"{sid}: synthesis used non-training sentences {bad}")
            notes.update(f"{sid}: {x}" for x in res.notes)
            runs[f"N={n}"] = res.params
        if search:                       # at its own defaults (methods.DEFAULTS)
            from core.synthesis.methods import synthesize

            res = synthesize(cb, segs, selection="search", smoothing=smoothing, fps=fps,
                             exclude_sentences=(sid,))
            if {e.sentence for c in res.choices for e in c.examples} - train:
                raise EvaluationError(f"{sid}: the search used non-training sentences")
            runs["search"] = res.params
            if sound:
                runs[SOUND] = blend_with_sound(res, cb, acoustic, audios[sid]).params
        from core.synthesis.learned import synthesize_learned

        for name, pred in (("linear", lin), ("learned", predictor)):
            if name in methods:
                runs[name] = synthesize_learned(pred, cb, segs, fps=fps,
                                                smoothing=smoothing if name == "linear"
                                                else None).params
        runs["original, smoothed"] = smooth_trajectory(orig, smoothing)[0]
        if speech is not None:   # every row: the same neutral non-speech part
            runs = {k: speech.speech_part(v) for k, v in runs.items()}
            runs["floor"] = speech.speech_part(orig)
        runs["original"] = orig
        m = min(len(orig), *(len(v) for v in runs.values()))
        if any(len(v) != len(orig) for v in runs.values()):
            lengths[sid] = (len(orig), len(runs["viseme"]))
        lm_o = landmark_track(model, orig[:m, :cb.n_shape], poses[:m])
        truth = None
        if project is not None and sid in entries and entries[sid].get("truth"):
            with np.load(project / entries[sid]["truth"], allow_pickle=False) as z:
                t = np.asarray(z["landmarks"], float)[:m]
            if model.scheme is not None and t.shape[1] != model.n_points:
                t = np.stack([model.scheme.from_source(x) for x in t])
            truth = t if t.shape[1] == model.n_points and len(t) == m else None
        labels = frame_labels(segs, m, fps, t0=segs[0].start)
        fph = np.array(SYMBOLS)[labels]
        for name, vals in runs.items():
            lm_s = landmark_track(model, vals[:m, :cb.n_shape], poses[:m])
            per[name][sid] = score(orig[:m], vals[:m], scale=cb.scale, n_shape=cb.n_shape,
                                   joins=joins, lm_original=lm_o, lm_synth=lm_s,
                                   lm_truth=truth, lips=lips, corners=corners)
            per[name][sid].update(mouth_scores(lm_s, lm_o, mp, fph))
    rows = {}
    for name in methods:
        rows[name] = {k: float(np.nanmean([per[name][s][k] for s in tests]))
                      if any(math.isfinite(per[name][s][k]) for s in tests) else math.nan
                      for k in METRICS}
    rep.step(1.0, "done")
    if lengths:
        notes.add(_length_note(lengths, len(tests)))
    if predictor is None and speech is not None:
        notes.add("no learned predictor in the project: no 'learned' row "
                  "(workbench predictor PROJECT trains one)")
    settings = {"n_values": list(n_values), "context": context, "smoothing": smoothing,
                "seed": seed, "fps": fps, "held_out": len(tests),
                "non_speech": "neutral" if speech is not None else "as synthesised",
                "train_sentences": len(train), "observations": len(cb.observations)}
    return Evaluation(rows, per, tests, sorted(notes), settings)


def evaluate_project(project_dir, **kwargs) -> Evaluation:
    """:func:`evaluate` on ``PROJECT/codebook.npz`` and its model
    (:func:`core.synthesis.sources.synthesis_inputs`: a sample's ``model.npz``, or the stored
    model a talker's codebook was built on, whose held-out sentences are compared with their
    tracked originals)."""
    from core.synthesis.sources import SourceError, synthesis_inputs

    from core.synthesis.methods import project_predictor

    why = None
    try:
        inputs = synthesis_inputs(project_dir)
    except SourceError as exc:
        raise EvaluationError(str(exc)) from None
    if "predictor" not in kwargs:
        kwargs["predictor"], why = project_predictor(project_dir, inputs.codebook)
    if "acoustic" not in kwargs and getattr(inputs.codebook, "speech", None) is not None:
        from core.synthesis.acoustic import project_acoustic, sentence_audio

        kwargs["acoustic"], _ = project_acoustic(project_dir, inputs.codebook)
        kwargs["audio_of"] = sentence_audio(project_dir)
    ev = evaluate(inputs.codebook, inputs.model, project_dir=Path(project_dir), **kwargs)
    if kwargs.get("predictor") is None and why:
        ev.notes.append(why)
    return ev
