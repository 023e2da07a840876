"""Speech, not pose (issue 21): every synthesiser on held-out sentences of a real talker and of
the synthetic one, their speed, the predictor's training time, Table 1 from the speech part,
and whether a face composited into a recording keeps the recording's head pose, blinks and
colour. JSON lines.

``python -m bench.bench_speech [--project DIR] [--no-sample] [--no-train]``

The real talker is a GRID s1 project built as the README's "A real talker end to end" does
(import ``/work/shared/grid-s1`` or ``$GRID_S1_DIR``, 80 dlib proposals accepted, train, track
every frame, codebook, predictor, acoustic predictor), cached in ``$TMPDIR/workbench-bench-grid-speech`` (a few
minutes the first time), or ``--project`` (an existing one, read as it is; its predictor is
retrained only with ``--train``). GRID corpus: Cooke et al. 2006, CC BY 4.0.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

GRID = Path(os.environ.get("GRID_S1_DIR", "/work/shared/grid-s1"))
ROWS_KEYS = ("rmse", "r", "lm", "dtw", "r_open", "open_err", "lip_shape", "lip_bilabial",
             "lip_labiodental", "lip_rounded", "lip_open", "var")


#: the synthesis rows the goals name (beside the paper's N = 1, 3, 5).
SYNTH_ROWS = ("search", "search + sound", "learned")


def _emit(**fig) -> None:
    print(json.dumps(fig), flush=True)


def _cli(*args) -> None:
    from workbench.cli import main

    code = main([str(a) for a in args])
    if code:
        raise RuntimeError(f"workbench {' '.join(map(str, args))} exited {code}")


def grid_project(project: Path | None) -> Path:
    """The GRID s1 project: ``project`` as given, else the cached one (built if missing)."""
    if project is not None:
        return project
    d = Path(tempfile.gettempdir()) / "workbench-bench-grid-speech"
    if (d / "predictor.npz").exists() and (d / "acoustic.npz").exists():
        return d
    if (d / "predictor.npz").exists():      # cached before the acoustic predictor
        _cli("acoustic", d, "-q")
        return d
    _cli("import", d, GRID, "--talker", "s1", "-q")
    _cli("propose", d, "--talker", "s1", "--frames", "80", "--accept")
    _cli("train", d, "--talker", "s1", "-q")
    _cli("track", d, "--workers", "2", "-q")
    _cli("codebook", d, "-q")
    _cli("predictor", d, "-q")
    _cli("acoustic", d, "-q")
    return d


def evaluation_rows(directory: Path, data: str) -> None:
    from core.synthesis import evaluate_project

    t0 = time.perf_counter()
    ev = evaluate_project(directory, n_values=(1, 3, 5))
    secs = time.perf_counter() - t0
    for name, row in ev.rows.items():
        _emit(name="eval", data=data, method=name, sentences=len(ev.sentences),
              **{k: (None if not np.isfinite(row[k]) else round(row[k], 4)) for k in ROWS_KEYS})
    best = max((m for m in ev.rows if m.startswith("N=") or m in SYNTH_ROWS),
               key=lambda m: ev.rows[m]["r_open"])
    beats = {m: all(ev.beats(m, b, k) for b in ("viseme", "dominance")
                    for k in ("rmse", "r", "lm", "dtw", "r_open", "lip_shape"))
             for m in ev.rows if m.startswith("N=") or m in SYNTH_ROWS}
    _emit(name="eval_summary", data=data, best=best, best_r_open=round(ev.rows[best]["r_open"], 4),
          best_lip_shape=round(min(ev.rows[m]["lip_shape"] for m in beats), 5),
          beats_viseme_and_dominance_on_every_measure=beats, seconds=round(secs, 1),
          notes=[n for n in ev.notes if "learned" in n])


def synthesis_speed(directory: Path) -> None:
    from core.synthesis.methods import project_predictor, synthesize
    from core.synthesis.sources import synthesis_inputs

    cb = synthesis_inputs(directory).codebook
    pred = project_predictor(directory, cb)[0]
    sid = max((s for s, sp in zip(cb.sentences, cb.splits) if sp == "test"),
              key=lambda s: cb.alignments[s].phones[-1].end)
    segs = list(cb.alignments[sid].phones)
    runs = {"paper N=3 (baseline)": lambda: synthesize(cb, segs, selection="paper",
                                                        exclude_sentences=(sid,)),
            "search": lambda: synthesize(cb, segs, exclude_sentences=(sid,))}
    if pred is not None:
        runs["learned"] = lambda: synthesize(cb, segs, method="learned", predictor=pred)
    from core.synthesis.acoustic import load_audio16k, project_acoustic, sentence_audio
    from core.synthesis.sound_blend import blend_with_sound

    acoustic = project_acoustic(directory, cb)[0]
    if acoustic is not None and "sound" in acoustic.info:   # the sound decoded once, as a
        x16 = load_audio16k(sentence_audio(directory)(sid))  # view holds it
        runs["search + sound"] = lambda: blend_with_sound(
            synthesize(cb, segs, exclude_sentences=(sid,)), cb, acoustic, x16, rate=16000)
    times = {k: [] for k in runs}
    for fn in runs.values():
        fn()                                            # warm the indexes
    for _ in range(15):                                  # interleaved: same noise for each
        for k, fn in runs.items():
            t0 = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t0)
    base = statistics.median(times["paper N=3 (baseline)"])
    for k, v in times.items():
        _emit(name="synthesis_ms", method=k, utterance_s=round(segs[-1].end - segs[0].start, 2),
              median_ms=round(statistics.median(v) * 1e3, 2),
              ratio_to_paper=round(statistics.median(v) / base, 2))


def train_time(directory: Path) -> None:
    from core.synthesis.methods import train_project_predictor

    t0 = time.perf_counter()
    pred, path = train_project_predictor(directory)
    _emit(name="predictor_training", seconds=round(time.perf_counter() - t0, 1),
          sentences=pred.info["sentences"], frames=pred.info["frames"],
          epochs=pred.info["epochs"], weights=pred.n_parameters,
          megabytes=round(path.stat().st_size / 1e6, 2))


def table1(directory: Path) -> None:
    from core.synthesis.sources import synthesis_inputs

    cb = synthesis_inputs(directory).codebook
    counts = {p: int((cb.observations.phone == p).sum()) for p in cb.phonemes}
    for ph in ("P", "B", "M", "F", "V", "T", "D"):
        if ph in cb.phonemes:
            _emit(name="table1", phone=ph, observations=counts[ph],
                  nearest=[(q, round(s, 3)) for q, s in cb.most_similar(ph, 3)],
                  compared=cb.settings.get("compare"))


def composite_checks(directory: Path) -> None:
    """A held-out sentence synthesised into another recording: the landmarks outside the
    mouth and jaw (brows, eyes, nose) against the recording's own track, the eyes' opening
    (blinks), and the face box's red minus blue frame to frame, for the speech-only synthesis
    with the recording's own non-speech part (the whole face drawn, and the default renderer in
    video: the speech region with recorded mouth samples) and for the paper's (every parameter
    from the units), beside the recording itself."""
    from core.synthesis.composite import talker_backdrop
    from core.synthesis.evaluation import landmark_track
    from core.synthesis.methods import synthesize
    from core.synthesis.render import render_frames
    from core.synthesis.sources import synthesis_inputs
    from core.synthesis.unit_selection import synthesize_parameters

    from core.synthesis.mouth_region import speech_region
    from core.synthesis.mouth_samples import mouth_samples

    inp = synthesis_inputs(directory)
    cb, model = inp.codebook, inp.model
    region = speech_region(model, cb)
    tests = [s for s, sp in zip(cb.sentences, cb.splits) if sp == "test"][:5]
    upper, eyes = np.arange(17, 48), (np.array([37, 38, 43, 44]), np.array([41, 40, 47, 46]))
    out = {"speech only, own motion": [], "paper, all parameters": [],
           "speech only, own motion, mouth renderer": []}
    rb = {k: [] for k in list(out) + ["recording"]}
    for sid in tests:
        segs = list(cb.alignments[sid].phones)
        new = synthesize(cb, segs, exclude_sentences=(sid,)).params
        old = synthesize_parameters(cb, segs, exclude_sentences=(sid,), method="paper",
                                    speech_only=False, rest_silence=False).params
        bd = talker_backdrop(directory, cb, len(new))
        bgs, poses = bd.for_frames(len(new))
        own = bd.params[bd.index(len(new))]
        lm_own = landmark_track(model, own[:, :cb.n_shape], poses)
        box = np.r_[lm_own.reshape(-1, 2).min(0), lm_own.reshape(-1, 2).max(0)].astype(int)

        def redblue(frames):
            f = np.asarray(frames, float)[:, box[1]:box[3], box[0]:box[2]]
            return f[..., 0].mean((1, 2)) - f[..., 2].mean((1, 2))

        rb["recording"].append(redblue(bgs))
        mine = bd.own_motion(cb, new)
        for key, x in (("speech only, own motion", mine), ("paper, all parameters", old),
                       ("speech only, own motion, mouth renderer", mine)):
            lm = landmark_track(model, x[:, :cb.n_shape], poses)
            eye = lambda L: np.linalg.norm(L[:, eyes[0]] - L[:, eyes[1]], axis=-1).mean(1)
            out[key].append((np.linalg.norm(lm[:, upper] - lm_own[:, upper], axis=-1).mean(),
                             np.corrcoef(eye(lm), eye(lm_own))[0, 1]))
            mouth = key.endswith("mouth renderer")   # the default in video (issue 22)
            frames = list(render_frames(
                model, x, n_shape=cb.n_shape, pose=poses, background=bgs, feather=3.0,
                renderer="mouth" if mouth else "whole-face", region=region if mouth else None,
                samples=mouth_samples(directory, cb, model, x, exclude=(sid,)) if mouth
                else None))
            rb[key].append(redblue(frames))
    for key, v in out.items():
        a = np.array(v)
        steps = np.concatenate([np.abs(np.diff(r)) for r in rb[key]])
        _emit(name="composite", synthesis=key, sentences=len(tests),
              upper_face_px_from_recording=round(float(a[:, 0].mean()), 3),
              eye_opening_r_with_recording=round(float(np.nanmean(a[:, 1])), 3),
              red_minus_blue_step_max=round(float(steps.max()), 2),
              red_minus_blue_range=round(float(np.mean([np.ptp(r) for r in rb[key]])), 2))
    steps = np.concatenate([np.abs(np.diff(r)) for r in rb["recording"]])
    _emit(name="composite", synthesis="the recording itself", sentences=len(tests),
          red_minus_blue_step_max=round(float(steps.max()), 2),
          red_minus_blue_range=round(float(np.mean([np.ptp(r) for r in rb["recording"]])), 2))


def sample_project() -> Path:
    d = Path(tempfile.gettempdir()) / "workbench-bench-sample-speech"
    if (d / "predictor.npz").exists() and (d / "acoustic.npz").exists():
        return d
    _cli("sample", d)
    _cli("train", d, "-o", d / "model.npz", "-q")
    _cli("codebook", d, "-q")
    _cli("predictor", d, "-q")
    _cli("acoustic", d, "-q")
    return d


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="bench_speech")
    ap.add_argument("--project", type=Path)
    ap.add_argument("--no-sample", action="store_true")
    ap.add_argument("--train", action="store_true", help="retrain the predictor (timed)")
    args = ap.parse_args(argv if argv is not None else [])
    if GRID.is_dir() or args.project:
        d = grid_project(args.project)
        if args.train:
            train_time(d)
        evaluation_rows(d, "GRID s1")
        synthesis_speed(d)
        table1(d)
        composite_checks(d)
    else:
        _emit(name="eval", skipped=f"no GRID s1 clips at {GRID} (set GRID_S1_DIR)")
    if not args.no_sample:
        s = sample_project()
        evaluation_rows(s, "synthetic talker")


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
