"""Issue 21 experiment: the learned sliding-window network with the utterance's own acoustic
features beside its phone window, scored on the codebook's held-out sentences.

Run from the repository root on a built project (codebook, tracks, recordings with sound)::

    python scripts/audio_context_experiment.py /work/proj/grid [--past 20] [--ahead 10] [--blend]

Inputs per video frame: :func:`core.synthesis.learned.window_features` (the 15 frames of phone
labels, visemes, phase, duration, distance to silence) and, unless ``--phones-only``, the
acoustic predictor's features (:func:`core.synthesis.acoustic.features`: 13 MFCCs and deltas
every 10 ms) from ``--past`` feature frames before the frame's time to ``--ahead`` after it.
The network, its early stopping (35 of the training sentences) and the 5-frame output window
are the learned predictor's (:func:`core.synthesis.learned.fit_network`). Scores: ``r_open``,
``open_err`` and ``lip_shape`` of :mod:`core.synthesis.mouth_measures` on the held-out
sentences, the non-speech part neutral (as ``workbench eval``). With ``--blend``, also the
average of the network's speech part and the sentence-level search's.

Measured 2026-12-22 on GRID s1 (GRID corpus, Cooke et al. 2006, CC BY 4.0; 39 held-out
sentences, the README's project): phones only 0.877 / 0.0123 (the README's learned row);
with the acoustic window 0.894-0.898 / 0.0118-0.0119 (the window of the lowest validation
error, -200 / +100 ms: 0.897 / 0.0118); the plain average with the search 0.901 / 0.0117.
It needs the real audio of the utterance (not Festival's voice), so it is not a text-to-face
method; it is not part of the workbench.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from core.synthesis import acoustic as AC
from core.synthesis import learned as L
from core.synthesis.evaluation import landmark_track
from core.synthesis.mouth_measures import mouth_points, mouth_scores
from core.synthesis.sources import sentence_videos, synthesis_inputs
from core.synthesis.unit_selection import _segments, clamp_trajectory, talker_silence

KEYS = ("r_open", "open_err", "lip_shape")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("project", type=Path)
    ap.add_argument("--past", type=int, default=20, help="feature frames (10 ms) before")
    ap.add_argument("--ahead", type=int, default=10, help="feature frames (10 ms) after")
    ap.add_argument("--phones-only", action="store_true")
    ap.add_argument("--blend", action="store_true")
    args = ap.parse_args()
    inp = synthesis_inputs(args.project)
    cb, model = inp.codebook, inp.model
    fps, sp = float(cb.settings.get("fps", 25.0)), cb.speech
    train = L._train_sentences(cb)
    tests = [s for s, x in zip(cb.sentences, cb.splits) if x == "test"]
    videos = sentence_videos(args.project, train + tests)
    win = AC.AcousticFeatures(args.past, args.ahead)
    audio = not args.phones_only
    cache: dict[str, np.ndarray] = {}

    def inputs(sid: str, n: int) -> np.ndarray:
        X = L.window_features(cb.alignments[sid], n, fps, 0.0, L.INPUT_FRAMES)
        if not audio:
            return X
        if sid not in cache:
            cache[sid] = AC.features(AC.load_audio16k(videos[sid]))
        return np.concatenate([X, win.windows(cache[sid], np.arange(n) / fps)], axis=1)

    def data(ids, Wy=L.OUTPUT_FRAMES):
        X, Y = [], []
        for sid in ids:
            z = sp.speech_coords(cb.trajectories[sid].values)
            X.append(inputs(sid, len(z)))
            zp = np.concatenate([np.repeat(z[:1], Wy, 0), z, np.repeat(z[-1:], Wy, 0)])
            Y.append(np.concatenate([zp[k:k + len(z)] for k in range(2 * Wy + 1)], axis=1))
        return np.concatenate(X), np.concatenate(Y)

    order = np.random.default_rng(0).permutation(len(train))
    n_val = max(1, len(train) // 10)
    val, fit = [train[i] for i in order[:n_val]], [train[i] for i in order[n_val:]]
    t0 = time.perf_counter()
    (X, Y), (Xv, Yv) = data(fit), data(val)
    W, b, (xm, xs, ym, ys), hist, best = L.fit_network(X, Y, Xv, Yv, hidden=L.HIDDEN,
                                                       alpha=L.ALPHA, max_epochs=60, seed=0)
    net = L.Predictor([w.astype(np.float32) for w in W], [v.astype(np.float32) for v in b],
                      xm.astype(np.float32), xs.astype(np.float32), ym, ys, sp.n_speech,
                      L.INPUT_FRAMES, L.OUTPUT_FRAMES, "mlp", {}, "rich")
    print(f"trained in {time.perf_counter() - t0:.1f} s, {len(hist)} epochs, "
          f"validation error {best:.4f}")
    mp = mouth_points(model.scheme, model.n_points)
    weights = (1.0, 0.5, 0.0) if args.blend else (1.0,)
    scores = {w: [] for w in weights}
    for sid in tests:
        segs = _segments(cb.alignments[sid])
        orig, poses = cb.trajectories[sid].values, cb.poses[sid]
        n = int(round((segs[-1].end - segs[0].start) * fps))
        times = segs[0].start + np.arange(n) / fps
        zs = talker_silence(sp, segs, times, np.clip(net.predict(inputs(sid, n)), -3, 3))
        out = sp.from_coords(zs)
        out = sp.speech_part(clamp_trajectory(out, out, cb.scale, 3.0)[0])
        search = None
        if args.blend:
            from core.synthesis.methods import synthesize
            search = sp.speech_part(synthesize(cb, segs, selection="search", smoothing="gcv",
                                               fps=fps, exclude_sentences=(sid,)).params)
        m = min(len(orig), len(out), len(search) if search is not None else len(out))
        lm_o = landmark_track(model, orig[:m, :cb.n_shape], poses[:m])
        for w in weights:
            vals = out[:m] if search is None else w * out[:m] + (1 - w) * search[:m]
            lm_s = landmark_track(model, vals[:, :cb.n_shape], poses[:m])
            scores[w].append(mouth_scores(lm_s, lm_o, mp))
    for w, rows in scores.items():
        label = "network" if w == 1.0 else "search" if w == 0.0 else f"{w} network + search"
        print(label, {k: round(float(np.nanmean([r[k] for r in rows])), 4) for k in KEYS})


if __name__ == "__main__":
    main()
