"""Synthesis commands: ``workbench codebook`` (the codebook and Table 1), ``workbench synth``
(a video from text, phones or audio), ``workbench eval`` (held-out sentences against baselines).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from workbench.cli.common import CommandError, progress_bar


def add_codebook(sub) -> None:
    """``workbench codebook``."""
    cb = sub.add_parser("codebook", help="build the synthesis codebook of a sample project "
                        "(PROJECT/codebook.npz) and print the phoneme similarities (Table 1)")
    cb.add_argument("project", help="sample project folder (with project.json), or a project "
                    "of imported recordings with --talker")
    cb.add_argument("--talker", help="build it from this talker's recordings in the project "
                    "store: their tracked landmarks, stored alignments and split (default for "
                    "a project of imported recordings: the talker with the most annotated "
                    "frames); the codebook replaces PROJECT/codebook.npz")
    cb.add_argument("--model", help="with --talker: model name or id (default the latest)")
    cb.add_argument("--landmarks", choices=("auto", "tracked", "user", "truth"),
                    default="auto",
                    help="the tracker's landmarks wherever every frame of a sentence is "
                         "tracked (auto, the default; a sample's other sentences from its "
                         "ground truth), only tracked ones, the user's (a talker), or a "
                         "sample's ground truth (truth)")
    cb.add_argument("--samples", type=int, default=5,
                    help="samples per phone sub-trajectory, N in Eq. 3 (default 5)")
    cb.add_argument("--shape-weight", type=float, default=0.5,
                    help="share of the parameter weights w given to shape (default 0.5)")
    cb.add_argument("--gamma", type=float,
                    help="gamma of Eq. 4 (default: ln 2 / median distance)")
    cb.add_argument("--v-statistic", choices=("variance", "sd", "none"), default="none",
                    help="context weight v of Eq. 3: none (v = 1, the default on the speech "
                         "part), from the sd of the areas, or their variance (the paper's "
                         "wording)")
    cb.add_argument("--json", action="store_true")
    cb.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    cb.set_defaults(func=cmd_codebook)


def _register_codebook(project: Path, path: Path, cb) -> None:
    """Keep the codebook in the project store too (arrays by content hash, settings)."""
    from core.store import Project

    if not Project.is_project(project):
        return
    import time as _time

    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    with Project.open(project) as p:
        p.add_codebook(f"codebook-{_time.strftime('%Y%m%d-%H%M%S')}", arrays,
                       settings=dict(cb.settings))


def cmd_codebook(args) -> int:
    from core.media import VideoError
    from core.speech import AlignmentFormatError, UnknownPhoneError
    from core.synthesis import CodebookError

    project = Path(args.project)
    out = project / "codebook.npz"
    common = dict(n_samples=args.samples, shape_weight=args.shape_weight, gamma=args.gamma,
                  v_statistic=args.v_statistic, progress=progress_bar(args))
    try:
        from core.synthesis import build_project_codebook

        cb = build_project_codebook(project, talker=args.talker, model=args.model,
                                    landmarks=args.landmarks, **common)
        cb.save(out)
    except (CodebookError, AlignmentFormatError, UnknownPhoneError, VideoError) as exc:
        raise CommandError(str(exc)) from None
    _register_codebook(project, out, cb)
    summary, table = cb.summary(), cb.table(3)
    if args.json:
        print(json.dumps({"codebook": str(out), **summary, "table": table}, indent=1))
        return 0
    print(f"codebook: {out}")
    print(f"{summary['sentences']} sentences ({summary['train']} train), {summary['frames']} "
          f"frames, {summary['observations']} observations, {summary['phonemes']} phonemes; "
          f"{summary['parameters']['shape']} shape + {summary['parameters']['appearance']} "
          f"appearance parameters; gamma {cb.gamma:.4g}")
    if cb.speech is not None:
        print(f"phonemes compared on the speech part: {cb.speech.n_speech} of "
              f"{len(cb.speech.r2)} directions, those the phone context predicts at least "
              f"{cb.speech.threshold:.0%} of (head pose, blinks and lighting left out)")
    for note in cb.notes:
        print(f"note: {note}")
    print((f"{'phoneme':<12}" + "".join(f"{'rank ' + str(r):<19}" for r in (1, 2, 3))).rstrip())
    for row in table:
        cells = "".join(f"{c['phone']:<4} {c['ipa']:<4} {c['score']:.3f}    " for c in row["ranks"])
        print(f"{row['phone']:<4} {row['ipa']:<7}{cells}".rstrip())
    return 0


def add_predictor(sub) -> None:
    """``workbench predictor``."""
    pr = sub.add_parser("predictor", help="train the learned sliding-window synthesiser "
                        "(Taylor et al. 2017) on the codebook's training sentences and store "
                        "it in the project (PROJECT/predictor.npz)")
    pr.add_argument("project", help="a project folder with codebook.npz")
    pr.add_argument("--epochs", type=int, default=60, help="at most this many epochs "
                    "(training stops earlier when the validation error stops falling)")
    pr.add_argument("--seed", type=int, default=0)
    pr.add_argument("--json", action="store_true")
    pr.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    pr.set_defaults(func=cmd_predictor)


def cmd_predictor(args) -> int:
    from core.synthesis import CodebookError
    from core.synthesis.learned import PredictorError
    from core.synthesis.methods import train_project_predictor

    try:
        pred, path = train_project_predictor(args.project, max_epochs=args.epochs,
                                             seed=args.seed, progress=progress_bar(args))
    except (CodebookError, PredictorError) as exc:
        raise CommandError(str(exc)) from None
    return _report_trained(args, pred, path)


def _report_trained(args, pred, path) -> int:
    """What ``workbench predictor`` and ``workbench acoustic`` print about the stored network
    (``--json``: its info as JSON)."""
    info = {"predictor": str(path), "parameters": pred.n_parameters,
            "bytes": path.stat().st_size, **pred.info}
    if args.json:
        print(json.dumps(info, indent=1))
        return 0
    print(f"wrote {path}: {pred.n_parameters:,} weights ({path.stat().st_size / 1e6:.1f} MB), "
          f"trained on {info['sentences']} sentences ({info['frames']} frames) in "
          f"{info['train_seconds']:.0f} s, {info['epochs']} epochs, validation error "
          f"{info['best_validation_mse']:.4f}")
    snd = info.get("sound")
    if snd and snd.get("sentences"):
        print(f"a recording's search face blends it {snd['speech']:g} in phones and "
              f"{snd['silence']:g} in silence (chosen on {snd['sentences']} held-back training "
              f"sentences: speech error {snd['mse_phones_only']:.4f} -> {snd['mse']:.4f})")
    return 0


def smoothing_arg(text: str):
    """``gcv`` | ``off`` | a float lam (frames^3) for ``--smoothing``."""
    if text in ("gcv", "off"):
        return text
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected gcv, off or a number, got {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"the smoothing weight must be >= 0, got {text}")
    return value


def add_synth(sub) -> None:
    """``workbench synth``."""
    sy = sub.add_parser("synth", help="synthesise a talking-face video (Section 4) from text, "
                        "a phone file, or audio with its transcript")
    sy.add_argument("project", help="a project folder with codebook.npz (workbench codebook) "
                    "and its model")
    src = sy.add_mutually_exclusive_group()
    src.add_argument("--text", help="text to speak (Festival gives the phones and the audio)")
    src.add_argument("--phones", metavar="FILE",
                     help="phones with durations: HTK .lab, TextGrid, .csv or Festival .segs")
    src.add_argument("--transcript", help="words of --audio (pocketsphinx forced alignment)")
    sy.add_argument("--audio", metavar="WAV",
                    help="soundtrack: with --transcript (aligned) or --phones (as it is); "
                         "alone, the face comes from the sound itself (--from)")
    sy.add_argument("--from", dest="audio_route", choices=("acoustic", "phones"),
                    default=None, help="--audio without a transcript: the acoustic predictor "
                    "(workbench acoustic PROJECT; the default, the better on GRID s1's held-out "
                    "sentences) or phones recognised by pocketsphinx, then --method")
    sy.add_argument("--grammar", metavar="JSGF",
                    help="with --from phones: recognise words of this JSGF grammar (a file, "
                         "or 'grid' for GRID's) and align them, instead of free phone decoding")
    sy.add_argument("-o", "--output", required=True, metavar="OUT.mp4")
    sy.add_argument("--method", choices=("unit", "learned"), default="unit",
                    help="unit selection from the codebook (default) or the learned "
                         "sliding-window predictor (workbench predictor PROJECT trains it)")
    sy.add_argument("--selection", choices=("search", "paper"), default="search",
                    help="unit selection: plan the whole sentence (search, default: target and "
                         "join costs, contiguous recorded units preferred) or the paper's "
                         "phone-by-phone choice (Eq. 5)")
    sy.add_argument("--no-sound-blend", action="store_true",
                    help="with --audio and its words or phones: the search's face from the "
                         "phones alone, not blended with what the acoustic predictor hears in "
                         "the recording (the default when the project has one)")
    sy.add_argument("--n", type=int, help="N best examples (search: paths) blended "
                    "(default 3 phone by phone, 5 paths for the search)")
    sy.add_argument("--context", type=int, help="context width C of Eq. 5 (default 1 phone by "
                    "phone, 2 for the search)")
    sy.add_argument("--smoothing", type=smoothing_arg, default="gcv",
                    help="gcv (default), off, or a spline weight lam (frames^3)")
    sy.add_argument("--csv", metavar="FILE", help="also write the parameter trajectory as CSV")
    sy.add_argument("--background", metavar="FILE",
                    help="composite the face into this video or image at the talker's mean "
                         "pose (default: a talker's own video, else black)")
    sy.add_argument("--backdrop", metavar="SENTENCE",
                    help="a talker's codebook: composite into this recorded sentence's video "
                         "(default: the shortest training sentence long enough)")
    sy.add_argument("--on-black", action="store_true",
                    help="the face patch on black, as in the paper's viewing tests")
    sy.add_argument("--renderer", choices=("mouth", "mouth-model", "whole-face"),
                    default="mouth",
                    help="into video: mouth (default) replaces only the region speech moves, "
                         "with the talker's recorded mouth samples (a new face: its model's "
                         "pixels); mouth-model the region with the model's pixels; "
                         "whole-face the whole face, as before. On black: the whole face")
    sy.add_argument("--feather", type=float, default=3.0, metavar="PX",
                    help="soft edge of the composited face in pixels (default 3; 0 = hard)")
    sy.add_argument("--face", metavar="NAME",
                    help="a stored face (workbench face add) speaks instead of the talker: "
                         "the talker's offsets on its mean, in its own picture")
    sy.add_argument("--face-appearance", choices=("full", "mouth", "none"), default="full",
                    help="with --face: add the talker's appearance changes everywhere (full, "
                         "default), only in the mouth region (mouth: keeps the face's skin), "
                         "or not at all (none: shape only)")
    sy.add_argument("--mouth-scale", action="store_true",
                    help="with --face: scale the lip movements by the ratio of mouth widths")
    sy.add_argument("--match-opening", action="store_true",
                    help="with --face: start from the talker's mean mouth opening (a face "
                         "made from closed-mouth frames otherwise crosses its lips on "
                         "closures)")
    sy.add_argument("--face-backdrop", choices=("auto", "still", "video"), default="auto",
                    help="with --face: its video with its head motion (auto when it has one) "
                         "or its still frame")
    sy.add_argument("--json", action="store_true")
    sy.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    sy.set_defaults(func=cmd_synth)


def _synth_errors() -> tuple:
    """What a synthesis reports to the user as one line (bad input, missing parts)."""
    from core.faces import FaceError
    from core.media import VideoError
    from core.speech import (AlignmentFailed, AlignmentFormatError, UnknownPhoneError,
                             UnknownWordError)
    from core.synthesis import CodebookError, RenderError, SynthError

    return (FaceError, RenderError, SynthError, CodebookError, VideoError, AlignmentFormatError,
            UnknownPhoneError, UnknownWordError, AlignmentFailed, ValueError)


def _print_summary(args, summary: dict, where: str, phones: bool) -> int:
    if args.json:
        print(json.dumps(summary, indent=1))
        return 0
    print(f"wrote {summary['output']}: {summary['frames']} frames at {summary['fps']:g} fps, "
          f"{summary['duration']:.2f} s, {'with' if summary['audio'] else 'no'} audio "
          f"(phones from {summary['source']}); {where}")
    if phones:
        print(f"phones: {summary['phones']}")
    for note in summary["notes"]:
        print(f"note: {note}")
    t = summary["ms"]
    print(f"time: input {t['input']:.0f} ms, synthesis {t['synthesis']:.1f} ms, "
          f"render + encode {t['render_and_encode']:.0f} ms")
    return 0


def cmd_synth(args) -> int:
    from core.synthesis import make_video

    if args.text is None and args.phones is None and args.transcript is None:
        if args.audio is None:
            raise CommandError("give --text, --phones, --transcript with --audio, or --audio "
                               "alone")
        return _synth_audio_only(args)
    if args.audio_route or args.grammar:
        raise CommandError("--from and --grammar are for --audio without a transcript")
    if args.face is not None:
        return _synth_face(args)
    try:
        summary = make_video(args.project, args.output, text=args.text, phones=args.phones,
                             audio=args.audio, transcript=args.transcript, n_best=args.n,
                             context=args.context, smoothing=args.smoothing, csv_path=args.csv,
                             background=args.background, backdrop=args.backdrop,
                             on_black=args.on_black, feather=args.feather,
                             method=args.method, selection=args.selection,
                             renderer=args.renderer, sound_blend=not args.no_sound_blend,
                             progress=progress_bar(args))
    except _synth_errors() as exc:
        raise CommandError(str(exc)) from None
    return _print_summary(args, summary, f"the face on {summary['composited_into']}", True)


def _synth_audio_only(args) -> int:
    """``workbench synth --audio FILE`` without words: :func:`core.synthesis.audio_driven.
    make_audio_video`."""
    from core.synthesis.audio_driven import make_audio_video

    if args.face is not None:
        raise CommandError("--face needs words or phones; leave it out with --audio alone")
    route = args.audio_route or ("phones" if args.grammar else "acoustic")
    try:
        summary = make_audio_video(args.project, args.output, args.audio, route=route,
                                   grammar=args.grammar, method=args.method,
                                   selection=args.selection, n_best=args.n,
                                   context=args.context, smoothing=args.smoothing,
                                   csv_path=args.csv, background=args.background,
                                   backdrop=args.backdrop, on_black=args.on_black,
                                   feather=args.feather, renderer=args.renderer,
                                   progress=progress_bar(args))
    except _synth_errors() as exc:
        raise CommandError(str(exc)) from None
    return _print_summary(args, summary, f"the face on {summary['composited_into']}",
                          bool(summary["phones"]))


def add_acoustic(sub) -> None:
    """``workbench acoustic``."""
    ac = sub.add_parser("acoustic", help="train the acoustic predictor (speech features to the "
                        "talker's speech parameters, for synth --audio without words, "
                        "workbench live, and to blend the search with a recording's sound) "
                        "on the codebook's training sentences and their recordings; stored "
                        "as PROJECT/acoustic.npz")
    ac.add_argument("project", help="a project folder with codebook.npz and the recordings")
    ac.add_argument("--epochs", type=int, default=40)
    ac.add_argument("--seed", type=int, default=0)
    ac.add_argument("--json", action="store_true")
    ac.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    ac.set_defaults(func=cmd_acoustic)


def cmd_acoustic(args) -> int:
    from core.media import VideoError
    from core.synthesis import CodebookError
    from core.synthesis.acoustic import train_project_acoustic
    from core.synthesis.learned import PredictorError

    try:
        pred, path = train_project_acoustic(args.project, max_epochs=args.epochs,
                                            seed=args.seed, progress=progress_bar(args))
    except (CodebookError, PredictorError, VideoError) as exc:
        raise CommandError(str(exc)) from None
    return _report_trained(args, pred, path)


def _synth_face(args) -> int:
    """``workbench synth --face NAME``: :func:`core.faces.make_face_video`."""
    from core.faces import make_face_video

    if args.method != "unit" or args.selection != "search":
        raise CommandError("--face speaks with unit selection by the sentence-level search; "
                           "leave out --method and --selection")
    if args.background or args.backdrop or args.on_black:
        raise CommandError("--face composites into the face's own picture: leave out "
                           "--background, --backdrop and --on-black")
    try:
        summary = make_face_video(args.project, args.face, args.output, text=args.text,
                                  phones=args.phones, audio=args.audio,
                                  transcript=args.transcript, n_best=args.n,
                                  context=args.context, smoothing=args.smoothing,
                                  csv_path=args.csv, appearance=args.face_appearance,
                                  mouth_scale=args.mouth_scale,
                                  match_opening=args.match_opening,
                                  backdrop=args.face_backdrop,
                                  feather=args.feather, renderer=args.renderer,
                                  sound_blend=not args.no_sound_blend,
                                  progress=progress_bar(args))
    except _synth_errors() as exc:
        raise CommandError(str(exc)) from None
    return _print_summary(args, summary, f"the talker's motion on face {summary['face']} "
                          f"({summary['appearance']} appearance, in its {summary['backdrop']})",
                          False)


def add_eval(sub) -> None:
    """``workbench eval``."""
    ev = sub.add_parser("eval", help="objective evaluation on the held-out sentences against "
                        "baselines (random, viseme lookup, Cohen-Massaro)")
    ev.add_argument("project", help="a project folder with codebook.npz (workbench codebook) "
                    "and its model")
    ev.add_argument("--n", type=int, nargs="+", default=[1, 3, 5],
                    help="values of N to evaluate (default 1 3 5)")
    ev.add_argument("--context", type=int, default=1)
    ev.add_argument("--smoothing", type=smoothing_arg, default="gcv")
    ev.add_argument("--seed", type=int, default=0, help="seed of the random baseline")
    ev.add_argument("--no-search", action="store_true",
                    help="leave out the sentence-level search's row")
    ev.add_argument("--json", action="store_true")
    ev.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    ev.set_defaults(func=cmd_eval)


def cmd_eval(args) -> int:
    from core.synthesis import CodebookError, EvaluationError, evaluate_project

    try:
        ev = evaluate_project(args.project, n_values=tuple(args.n), context=args.context,
                              smoothing=args.smoothing, seed=args.seed,
                              search=not args.no_search, progress=progress_bar(args))
    except (EvaluationError, CodebookError) as exc:
        raise CommandError(str(exc)) from None
    if args.json:
        print(ev.to_json())
        return 0
    s = ev.settings
    print(f"{s['held_out']} held-out sentences, codebook of {s['train_sentences']} training "
          f"sentences ({s['observations']} observations); context {s['context']}, smoothing "
          f"{s['smoothing']}; parameters in sd units, lm = lip landmark distance / mouth width")
    if s.get("non_speech") == "neutral":
        print("every row's non-speech part (head pose, blinks, lighting) at the talker's "
              "neutral values; floor = the original's speech part (the best any method can "
              "do); r_open = inner-lip opening correlation, lip_shape = lip error after "
              "aligning the lips (mouth widths)")
    print(ev.table())
    measures = [m for m in ("rmse", "r", "lm", "dtw", "r_open", "lip_shape")
                if all(m in r for r in ev.rows.values())]
    for name in [f"N={n}" for n in args.n] + [m for m in ("search", "search + sound", "learned")
                                              if m in ev.rows]:
        lost = [f"{b} on {m}" for b in ("random", "viseme", "dominance", "linear")
                if b in ev.rows for m in measures if not ev.beats(name, b, m)]
        print(f"{name}: " + (f"beats every baseline on {', '.join(measures)}" if not lost
                             else "does not beat " + ", ".join(lost)))
    for note in ev.notes:
        print(f"note: {note}")
    return 0
