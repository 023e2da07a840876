"""A held-out sentence beside its original, for the README (issue 21).

``python scripts/speech_figure.py PROJECT SENTENCE OUT.png [--frames 8]``: top row, frames of
the recording; bottom row, the synthesis of the same words (the sentence-level search, the
sentence itself excluded from the codebook) composited into the same frames with their own
head pose, blinks and lighting; underneath, the inner-lip opening over the sentence (the
original in blue, the synthesis in orange, the learned predictor in green if the project has
one) with the phone tier. Drawn with OpenCV (no plotting library needed).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv=None) -> int:
    from core.synthesis.composite import talker_backdrop
    from core.synthesis.evaluation import landmark_track
    from core.synthesis.methods import project_predictor, synthesize
    from core.synthesis.mouth_measures import inner_opening, mouth_points
    from core.synthesis.render import render_frames
    from core.synthesis.sources import synthesis_inputs

    ap = argparse.ArgumentParser()
    ap.add_argument("project")
    ap.add_argument("sentence")
    ap.add_argument("out")
    ap.add_argument("--frames", type=int, default=8)
    a = ap.parse_args(argv)
    inp = synthesis_inputs(a.project)
    cb, model = inp.codebook, inp.model
    segs = list(cb.alignments[a.sentence].phones)
    res = synthesize(cb, segs, exclude_sentences=(a.sentence,))
    bd = talker_backdrop(a.project, cb, len(res), sentence=a.sentence)
    bgs, poses = bd.for_frames(len(res))
    x = bd.own_motion(cb, res.params)
    synth = list(render_frames(model, x, n_shape=cb.n_shape, pose=poses, background=bgs,
                               feather=3.0))
    pick = np.linspace(len(res) * 0.2, len(res) * 0.8, a.frames).astype(int)
    lm = landmark_track(model, cb.trajectories[a.sentence].values[:, :cb.n_shape],
                        cb.poses[a.sentence])
    lo, hi = lm.reshape(-1, 2).min(0).astype(int) - 8, lm.reshape(-1, 2).max(0).astype(int) + 8
    crop = lambda f: cv2.resize(np.ascontiguousarray(f[lo[1]:hi[1], lo[0]:hi[0]]), None,
                                fx=1.5, fy=1.5)
    top = np.hstack([crop(bgs[i]) for i in pick])
    bottom = np.hstack([crop(synth[i]) for i in pick])
    W = top.shape[1]
    plot = np.full((220, W, 3), 255, np.uint8)
    mp = mouth_points(model.scheme, model.n_points)
    poses_o = cb.poses[a.sentence]
    n = min(len(res), len(poses_o))
    width = np.linalg.norm(lm[:n, mp.corners[1]] - lm[:n, mp.corners[0]], axis=-1)
    curves = [(inner_opening(lm[:n], mp, width), (200, 90, 30))]
    curves.append((inner_opening(landmark_track(model, x[:n, :cb.n_shape], poses_o[:n]), mp,
                                 width), (30, 130, 240)))
    pred = project_predictor(a.project, cb)[0]
    if pred is not None:
        y = synthesize(cb, segs, method="learned", predictor=pred).params
        curves.append((inner_opening(landmark_track(model, y[:n, :cb.n_shape], poses_o[:n]),
                                     mp, width), (60, 160, 60)))
    top_v = max(c.max() for c, _ in curves) * 1.1
    xs = np.linspace(10, W - 10, n)
    for c, colour in curves:
        pts = np.stack([xs, 190 - c / top_v * 170], 1).astype(np.int32)
        cv2.polylines(plot, [pts], False, colour[::-1], 2, cv2.LINE_AA)
    for s in segs:
        xi = int(10 + (s.start * cb.settings.get("fps", 25.0)) / max(n - 1, 1) * (W - 20))
        cv2.line(plot, (xi, 195), (xi, 215), (150, 150, 150), 1)
        cv2.putText(plot, s.phone.lower(), (xi + 2, 212), cv2.FONT_HERSHEY_SIMPLEX, 0.35,
                    (80, 80, 80), 1, cv2.LINE_AA)
    for i in pick:                                    # where the pictures are
        xi = int(10 + i / max(n - 1, 1) * (W - 20))
        cv2.line(plot, (xi, 5), (xi, 15), (0, 0, 0), 1)
    img = np.vstack([top, bottom, plot])
    words = " ".join(w.word for w in cb.alignments[a.sentence].words)
    banner = np.full((28, W, 3), 255, np.uint8)
    cv2.putText(banner, f"{a.sentence} '{words}': recording (top), synthesis (bottom); "
                "opening: recording blue, search orange, learned green. GRID corpus, "
                "Cooke et al. 2006, CC BY 4.0", (6, 19), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                (0, 0, 0), 1, cv2.LINE_AA)
    img = np.vstack([banner, img])
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(a.out, cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
