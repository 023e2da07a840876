"""Why lip_shape stops near the floor: the diagnostics behind README "Speech, not pose".

    python scripts/lip_shape_floor.py PROJECT [--thresholds 0.1 0.05]

On the codebook's held-out sentences, every figure the mean over sentences of the lip points'
error over the mouth width:

* ``floor``, ``search``, ``search + sound``: the evaluation's rows (non-speech part neutral),
  with lip_shape's similarity alignment and, as a diagnostic, with an affine one (which takes
  out the foreshortening of a head turn);
* ``mode k at 0``: the original with shape mode(s) k at their mean and everything else its own
  (how much of the floor one mode is);
* ``--thresholds``: the codebook rebuilt with a looser speech split (``R2_THRESHOLD``), the
  floor and the search's lip_shape on it (slow: a codebook each).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def _affine_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, m) distance of points ``a`` (n, m, 2) to ``b`` after the least-squares affine map
    of each frame of ``a`` onto ``b``."""
    a0, b0 = a - a.mean(1, keepdims=True), b - b.mean(1, keepdims=True)
    out = np.empty(a.shape[:2])
    for i, (x, y) in enumerate(zip(a0, b0)):
        M = np.linalg.lstsq(x, y, rcond=None)[0]
        out[i] = np.linalg.norm(x @ M - y, axis=1)
    return out


def diagnose(project: Path) -> dict:
    from core.synthesis.acoustic import project_acoustic, sentence_audio
    from core.synthesis.evaluation import _segments_of, landmark_track
    from core.synthesis.methods import synthesize
    from core.synthesis.mouth_measures import _width, mouth_points, mouth_scores
    from core.synthesis.sound_blend import blend_with_sound
    from core.synthesis.sources import synthesis_inputs

    inp = synthesis_inputs(project)
    cb, model, sp = inp.codebook, inp.model, inp.codebook.speech
    acoustic, _ = project_acoustic(project, cb)
    audio_of = sentence_audio(project)
    mp = mouth_points(model.scheme, model.n_points)
    tests = [s for s, split in zip(cb.sentences, cb.splits) if split == "test"]
    rows: dict[str, list] = {}
    for sid in tests:
        orig, poses = cb.trajectories[sid].values, cb.poses[sid]
        res = synthesize(cb, _segments_of(cb, sid, project, None), selection="search",
                         fps=25.0, exclude_sentences=(sid,))
        runs = {"floor": sp.speech_part(orig), "search": sp.speech_part(res.params)}
        if acoustic is not None:
            runs["search + sound"] = sp.speech_part(
                blend_with_sound(res, cb, acoustic, audio_of(sid)).params)
        for modes in ([0], [1], [0, 1]):
            x = orig.copy()
            x[:, modes] = 0.0
            runs[f"shape mode {'+'.join(str(k + 1) for k in modes)} at 0"] = x
        m = min(len(orig), *(len(v) for v in runs.values()))
        lm_o = landmark_track(model, orig[:m, :cb.n_shape], poses[:m])
        width = _width(lm_o, mp)
        for name, v in runs.items():
            lm = landmark_track(model, v[:m, :cb.n_shape], poses[:m])
            aff = _affine_error(lm[:, mp.lips], lm_o[:, mp.lips]).mean(1) / width
            rows.setdefault(name, []).append(
                (mouth_scores(lm, lm_o, mp)["lip_shape"], float(aff.mean())))
    return {name: {"lip_shape": round(float(np.mean([v[0] for v in vals])), 4),
                   "affine": round(float(np.mean([v[1] for v in vals])), 4)}
            for name, vals in rows.items()}


def threshold_sweep(project: Path, thresholds) -> list[dict]:
    import core.synthesis.speech_space as speech_space
    from core.synthesis.evaluation import evaluate
    from core.synthesis.sources import synthesis_inputs
    from core.synthesis.talker_codebook import build_project_codebook

    model, out = synthesis_inputs(project).model, []
    default = speech_space.fit_speech_space.__kwdefaults__["threshold"]
    try:
        for t in thresholds:
            speech_space.fit_speech_space.__kwdefaults__["threshold"] = float(t)
            cb = build_project_codebook(project)
            ev = evaluate(cb, model, project_dir=project, n_values=(3,), linear=False)
            out.append({"threshold": float(t), "speech_directions": cb.speech.n_speech,
                        **{m: round(ev.rows[m]["lip_shape"], 4) for m in ("search", "floor")}})
    finally:
        speech_space.fit_speech_space.__kwdefaults__["threshold"] = default
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("project", type=Path)
    ap.add_argument("--thresholds", type=float, nargs="*", default=[])
    args = ap.parse_args()
    out = {"rows": diagnose(args.project)}
    if args.thresholds:
        out["thresholds"] = threshold_sweep(args.project, args.thresholds)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
