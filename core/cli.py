"""Command-line subcommands of the core library (``workbench train``, ``workbench model``, ...).

``build_parser()`` returns the argparse parser; the GUI package adds its own subcommands (``gui``)
to it, so every subcommand is listed by ``workbench --help``. Errors print one line naming the
file and the problem and exit with status 2; progress goes to stderr.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

__all__ = ["build_parser", "run", "CommandError"]


def _progress(args):
    """The console progress bar of a subcommand, or None with ``-q``."""
    from core.media.progress import console_progress

    return None if args.quiet else console_progress()


class CommandError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


def _cmd_train(args) -> int:
    from core.shape.dataset import load_annotated_folder
    from core.shape.landmarks import get_scheme
    from core.model.face_model import FaceModel

    from core.shape.dataset import project_training_data
    from core.store.project import Project

    scheme = get_scheme(args.scheme) if args.scheme else None
    src = Path(args.source)
    progress = _progress(args)
    project = None
    if Project.is_project(src) or (src / "project.json").exists():
        project = Project.open(src) if Project.is_project(src) else Project.create_from_sample(src)
        scheme = scheme or get_scheme("ibug68")
        images, shapes, names, skipped = project_training_data(
            project, scheme, source=args.talker or "auto")
        if len(images) < 2:
            project.close()
            raise CommandError(f"{src}: needs at least two fully annotated frames, has {len(images)}")
    else:
        if args.output is None:
            raise CommandError("-o MODEL.npz is required when SOURCE is a folder of images")
        data = load_annotated_folder(src, scheme)
        images, shapes, names, scheme = data.images, data.shapes, data.names, data.scheme
        skipped = {"unannotated images": data.skipped} if data.skipped else {}
    sv = args.shape_variance if args.shape_variance is not None else args.variance
    av = args.appearance_variance if args.appearance_variance is not None else args.variance
    try:
        model = FaceModel.train(
            images, shapes, scheme=scheme, shape_variance=sv, appearance_variance=av,
            max_shape_modes=args.max_shape_modes, max_appearance_modes=args.max_appearance_modes,
            resolution=args.resolution, names=names, progress=progress,
            provenance={"source": str(src.resolve()), "command": "workbench train"})
        if args.output:
            model.save(args.output)
        if project is not None:
            row = project.add_model(model, args.name or f"{scheme.name}-{len(images)}-frames")
    finally:
        if project is not None:
            project.close()
    summary = model.summary()
    summary["output"] = str(args.output or "")
    if project is not None:
        summary["project_model"] = row.name
    summary["skipped"] = skipped
    _print_summary(summary, args.json)
    return 0


def _print_summary(summary: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(summary, indent=1))
        return
    print(f"model: {summary.get('output') or summary.get('project_model', '')}")
    print(f"scheme {summary['scheme']}, {summary['n_points']} points, {summary['n_triangles']} "
          f"triangles, trained on {summary['n_frames']} frames")
    for kind in ("shape", "appearance"):
        ratios = np.asarray(summary[f"{kind}_explained"])
        extra = f", {summary['n_pixels']} RGB pixels" if kind == "appearance" else ""
        print(f"{kind}: {len(ratios)} modes, {ratios.sum():.1%} of the variance{extra}")
        cum = np.cumsum(ratios)
        for i, (r, c) in enumerate(zip(ratios, cum)):
            print(f"  mode {i + 1:2d}  {r:7.2%}  (cumulative {c:7.2%})")


def _cmd_model(args) -> int:
    from core.model.face_model import FaceModel

    model = FaceModel.load(args.model)
    summary = model.summary()
    summary["output"] = str(args.model)
    summary["metadata"] = {k: v for k, v in model.metadata.items() if k != "training_poses"}
    _print_summary(summary, args.json)
    return 0


def _cmd_scheme(args) -> int:
    from core.shape.landmarks import get_scheme

    scheme = get_scheme(args.name)
    if args.output:
        scheme.save(args.output)
        print(f"wrote {args.output}")
    else:
        print(json.dumps(scheme.to_dict(), indent=1))
    return 0


def _cmd_sample(args) -> int:
    from core.sample.contact_sheet import contact_sheet
    from core.sample.corpus import SampleError, build_sample

    out = Path(args.directory)
    existing = (out / "project.json").exists()
    if existing and not args.contact_sheet:
        raise CommandError(f"{out} already holds a sample project; choose a new folder")
    if not existing:
        try:
            manifest = build_sample(out, seed=args.seed, limit=args.limit, workers=args.workers,
                                    progress=_progress(args))
        except SampleError as exc:
            raise CommandError(str(exc)) from None
        talker = manifest["sources"][0]["sentences"]
        summary = {"project": str(out), "seed": args.seed, "sentences": len(talker),
                   "train": sum(s["split"] == "train" for s in talker),
                   "held_out": sum(s["split"] == "test" for s in talker),
                   "frames": sum(s["n_frames"] for s in talker),
                   "audio_seconds": round(sum(s["duration"] for s in talker), 2),
                   "annotated_frames": len(manifest["annotated"]),
                   "build_seconds": manifest["build_seconds"],
                   "size_mb": round(manifest["size_bytes"] / 2**20, 2)}
    else:
        summary = {"project": str(out)}
    if args.contact_sheet:
        summary["contact_sheet"] = str(args.contact_sheet)
        summary["contact_tokens"] = contact_sheet(out, args.contact_sheet)
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        for k, v in summary.items():
            if k != "contact_tokens":
                print(f"{k}: {v}")
    return 0


def _register_codebook(project: Path, path: Path, cb) -> None:
    """Keep the codebook in the project store too (arrays by content hash, settings)."""
    from core.store.project import Project

    if not Project.is_project(project):
        return
    import time as _time

    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    with Project.open(project) as p:
        p.add_codebook(f"codebook-{_time.strftime('%Y%m%d-%H%M%S')}", arrays,
                       settings=dict(cb.settings))


def _cmd_codebook(args) -> int:
    from core.speech.alignment import AlignmentFormatError
    from core.synthesis.codebook import CodebookError, build_codebook
    from core.media.video import VideoError
    from core.speech.phones import UnknownPhoneError

    project = Path(args.project)
    out = project / "codebook.npz"
    try:
        cb = build_codebook(project, n_samples=args.samples, shape_weight=args.shape_weight,
                            gamma=args.gamma, v_statistic=args.v_statistic,
                            progress=_progress(args))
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
    for note in cb.notes:
        print(f"note: {note}")
    print((f"{'phoneme':<12}" + "".join(f"{'rank ' + str(r):<19}" for r in (1, 2, 3))).rstrip())
    for row in table:
        cells = "".join(f"{c['phone']:<4} {c['ipa']:<4} {c['score']:.3f}    " for c in row["ranks"])
        print(f"{row['phone']:<4} {row['ipa']:<7}{cells}".rstrip())
    return 0


def _cmd_track(args) -> int:
    from core.tracking.batch import TrackError, run_batch

    settings = {"chunk_frames": args.chunk_frames} if args.chunk_frames else None
    try:
        summary = run_batch(args.project, media=args.media, model=args.model,
                            settings=settings, workers=args.workers, scheduler=args.scheduler,
                            force=args.force, progress=_progress(args))
    except TrackError as exc:
        raise CommandError(str(exc)) from None
    if args.suggest:
        from core.store.project import Project
        from core.tracking.batch import load_track
        from core.tracking.tracker import suggest_frames

        with Project.open(args.project) as project:
            for name, m in summary["media"].items():
                a = load_track(project, name, model=summary["model_id"])
                m["suggested"] = [] if a is None else [
                    {"frame": f, "why": why, "score": round(sc, 3)}
                    for f, why, sc in suggest_frames(a, k=args.suggest, min_gap=3)]
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        tot = summary["totals"]
        print(f"model {summary['model']}: {tot['frames']} frames of {tot['media_tracked']} media "
              f"in {tot['tracking_wall_seconds']} s ({tot['fps']} frames/s, "
              f"{summary['workers']} workers), {tot['flagged_frames']} flagged; skipped "
              f"{tot['media_skipped']} already tracked")
        for name, m in summary["media"].items():
            print(f"  {name:<12} {m['frames']:6d} frames {m['fps']:8.1f} fps  "
                  f"flagged {m['flagged_frames']:4d}  mean error {m['mean_error']}")
            for sg in m.get("suggested", []):
                print(f"      review frame {sg['frame']:5d}: {sg['why']} ({sg['score']:.2f})")
        for e in summary["errors"]:
            print(f"  error: {e['media']} {e['start']}-{e['stop']}: {e['error']}")
    return 1 if summary["errors"] else 0


def _smoothing_arg(text: str):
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


def _cmd_synth(args) -> int:
    from core.speech.alignment import AlignmentFormatError
    from core.synthesis.codebook import CodebookError
    from core.media.video import VideoError
    from core.speech.forced_align import AlignmentFailed
    from core.speech.phones import UnknownPhoneError
    from core.synthesis.render import RenderError, make_video
    from core.speech.sentences import UnknownWordError
    from core.synthesis.unit_selection import SynthError

    try:
        summary = make_video(args.project, args.output, text=args.text, phones=args.phones,
                             audio=args.audio, transcript=args.transcript, n_best=args.n,
                             context=args.context, smoothing=args.smoothing, csv_path=args.csv,
                             background=args.background,
                             progress=_progress(args))
    except (RenderError, SynthError, CodebookError, VideoError, AlignmentFormatError,
            UnknownPhoneError, UnknownWordError, AlignmentFailed, ValueError) as exc:
        raise CommandError(str(exc)) from None
    if args.json:
        print(json.dumps(summary, indent=1))
        return 0
    print(f"wrote {summary['output']}: {summary['frames']} frames at {summary['fps']:g} fps, "
          f"{summary['duration']:.2f} s, {'with' if summary['audio'] else 'no'} audio "
          f"(phones from {summary['source']})")
    print(f"phones: {summary['phones']}")
    for note in summary["notes"]:
        print(f"note: {note}")
    t = summary["ms"]
    print(f"time: input {t['input']:.0f} ms, synthesis {t['synthesis']:.1f} ms, "
          f"render + encode {t['render_and_encode']:.0f} ms")
    return 0


def _cmd_eval(args) -> int:
    from core.synthesis.codebook import CodebookError
    from core.synthesis.evaluate import EvaluationError, evaluate_project

    try:
        ev = evaluate_project(args.project, n_values=tuple(args.n), context=args.context,
                              smoothing=args.smoothing, seed=args.seed,
                              progress=_progress(args))
    except (EvaluationError, CodebookError) as exc:
        raise CommandError(str(exc)) from None
    if args.json:
        print(ev.to_json())
        return 0
    s = ev.settings
    print(f"{s['held_out']} held-out sentences, codebook of {s['train_sentences']} training "
          f"sentences ({s['observations']} observations); context {s['context']}, smoothing "
          f"{s['smoothing']}; parameters in sd units, lm = lip landmark distance / mouth width")
    print(ev.table())
    for n in args.n:
        lost = [f"{b} on {m}" for b in ("random", "viseme", "dominance")
                for m in ("rmse", "r", "lm") if not ev.beats(f"N={n}", b, m)]
        print(f"N={n}: " + ("beats every baseline on RMSE, r and lm" if not lost
                            else "does not beat " + ", ".join(lost)))
    for note in ev.notes:
        print(f"note: {note}")
    return 0


def _cmd_check(args) -> int:
    from core.store.project import Project
    from core.store.check import check_project

    if not Project.is_project(args.project):
        raise CommandError(f"{args.project}: not a project folder (no project.sqlite)")
    with Project.open(args.project) as project:
        report = check_project(project, verify=not args.quick, prune=args.prune,
                               min_age_s=args.min_age,
                               progress=_progress(args))
    d = report.to_dict()
    if args.json:
        print(json.dumps(d, indent=1))
    else:
        print(f"{report.project}: {'ok' if report.ok else 'PROBLEMS FOUND'} "
              f"({report.referenced} array files referenced"
              f"{', content verified' if report.verified else ''})")
        for line in report.sqlite:
            print(f"  database: {line}")
        for m in report.missing:
            print(f"  missing: {m['file']} ({m['what']})")
        for c in report.corrupt:
            print(f"  corrupt: {c['file']} ({c['what']}): {c['problem']}")
        for m in report.media_missing:
            print(f"  media {m['media']!r}: {m['path']} is missing"
                  + (f" ({m['missing_images']} images)" if "missing_images" in m else ""))
        if report.orphans:
            print(f"  {len(report.orphans)} unreferenced files in arrays/, "
                  f"{d['orphan_bytes'] / 1e6:.1f} MB"
                  + (f"; pruned {len(report.pruned)}" if args.prune else
                     " (workbench check --prune deletes those older than "
                     f"{args.min_age:g} s)"))
    return 0 if report.ok else 1


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="workbench",
        description="Talking-face workbench: shape and appearance models, tracking and "
                    "visual speech synthesis (Theobald et al. 2004).")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    t = sub.add_parser("train", help="train a shape + appearance model from annotated images")
    t.add_argument("source", help="a project (its manual and corrected landmarks; the model is "
                                  "stored in it), or a folder of images with .pts / .ljson / "
                                  ".csv files beside them")
    t.add_argument("-o", "--output", help="model file to write (.npz); required for folders")
    t.add_argument("--name", help="name of the model in the project")
    t.add_argument("--talker", help="train on this talker's media only (a media name or "
                                    "sample source; default: the one with the most annotated "
                                    "frames)")
    t.add_argument("--variance", type=float, default=0.95,
                   help="variance fraction kept by both models (default 0.95)")
    t.add_argument("--shape-variance", type=float, help="override --variance for shape")
    t.add_argument("--appearance-variance", type=float, help="override --variance for appearance")
    t.add_argument("--max-shape-modes", type=int)
    t.add_argument("--max-appearance-modes", type=int)
    t.add_argument("--scheme", help="ibug68, mouth38 or a scheme .json (default: by point count)")
    t.add_argument("--resolution", type=float,
                   help="base-shape width in pixels for the appearance (default: native)")
    t.add_argument("--json", action="store_true", help="print the summary as JSON")
    t.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=_cmd_train)
    m = sub.add_parser("model", help="print a model file's summary")
    m.add_argument("model")
    m.add_argument("--json", action="store_true")
    m.set_defaults(func=_cmd_model)
    s = sub.add_parser("scheme", help="print or export a landmark scheme as JSON")
    s.add_argument("name", help="ibug68, mouth38 or a scheme .json")
    s.add_argument("-o", "--output")
    s.set_defaults(func=_cmd_scheme)
    sp = sub.add_parser("sample", help="build the sample project: a synthetic talker with "
                        "ground truth, Festival speech, phone alignments, and a real clip")
    sp.add_argument("directory", help="new folder for the project")
    sp.add_argument("--seed", type=int, default=0)
    sp.add_argument("--limit", type=int, help="only this many sentences (quick builds)")
    sp.add_argument("--workers", type=int, help="rendering processes (default: cores)")
    sp.add_argument("--contact-sheet", metavar="PNG",
                    help="also write a contact sheet of contrasting phones (works on an "
                         "existing project too)")
    sp.add_argument("--json", action="store_true")
    sp.add_argument("-q", "--quiet", action="store_true")
    sp.set_defaults(func=_cmd_sample)
    cb = sub.add_parser("codebook", help="build the synthesis codebook of a sample project "
                        "(PROJECT/codebook.npz) and print the phoneme similarities (Table 1)")
    cb.add_argument("project", help="sample project folder (with project.json)")
    cb.add_argument("--samples", type=int, default=5,
                    help="samples per phone sub-trajectory, N in Eq. 3 (default 5)")
    cb.add_argument("--shape-weight", type=float, default=0.5,
                    help="share of the parameter weights w given to shape (default 0.5)")
    cb.add_argument("--gamma", type=float,
                    help="gamma of Eq. 4 (default: ln 2 / median distance)")
    cb.add_argument("--v-statistic", choices=("variance", "sd", "none"), default="sd",
                    help="context weight v from the sd of the areas (default), their variance "
                         "(the paper's wording), or none (v = 1)")
    cb.add_argument("--json", action="store_true")
    cb.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    cb.set_defaults(func=_cmd_codebook)
    tr = sub.add_parser("track", help="track the project's media with its latest model "
                        "(predicted landmarks and a track per media; resumes what is stored)")
    tr.add_argument("project", help="a project folder (or a sample folder, imported first)")
    tr.add_argument("--media", action="append", metavar="NAME",
                    help="track this media (repeatable; default every media of the "
                         "model's talker)")
    tr.add_argument("--model", help="model name or id (default the latest stored)")
    tr.add_argument("--workers", type=int, default=1,
                    help="parallel processes (default 1; not used with --scheduler)")
    tr.add_argument("--scheduler", metavar="ADDRESS",
                    help="run the tasks on this Dask distributed scheduler instead")
    tr.add_argument("--chunk-frames", type=int,
                    help="frames per task and resume unit (default 1000)")
    tr.add_argument("--force", action="store_true", help="re-track media already tracked")
    tr.add_argument("--suggest", type=int, default=0, metavar="K",
                    help="also list the K frames of each tracked media most worth review")
    tr.add_argument("--json", action="store_true", help="print the summary as JSON")
    tr.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    tr.set_defaults(func=_cmd_track)
    sy = sub.add_parser("synth", help="synthesise a talking-face video (Section 4) from text, "
                        "a phone file, or audio with its transcript")
    sy.add_argument("project", help="sample project folder with codebook.npz and model.npz")
    src = sy.add_mutually_exclusive_group(required=True)
    src.add_argument("--text", help="text to speak (Festival gives the phones and the audio)")
    src.add_argument("--phones", metavar="FILE",
                     help="phones with durations: HTK .lab, TextGrid, .csv or Festival .segs")
    src.add_argument("--transcript", help="words of --audio (pocketsphinx forced alignment)")
    sy.add_argument("--audio", metavar="WAV",
                    help="soundtrack: with --transcript (aligned) or --phones (as it is)")
    sy.add_argument("-o", "--output", required=True, metavar="OUT.mp4")
    sy.add_argument("--n", type=int, default=3, help="N best examples blended (default 3)")
    sy.add_argument("--context", type=int, default=1, help="context width C of Eq. 5 (default 1)")
    sy.add_argument("--smoothing", type=_smoothing_arg, default="gcv",
                    help="gcv (default), off, or a spline weight lam (frames^3)")
    sy.add_argument("--csv", metavar="FILE", help="also write the parameter trajectory as CSV")
    sy.add_argument("--background", metavar="FILE",
                    help="composite the face into this video or image (default: black) at "
                         "the talker's mean pose")
    sy.add_argument("--json", action="store_true")
    sy.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    sy.set_defaults(func=_cmd_synth)
    ev = sub.add_parser("eval", help="objective evaluation on the held-out sentences against "
                        "baselines (random, viseme lookup, Cohen-Massaro)")
    ev.add_argument("project", help="sample project folder with codebook.npz and model.npz")
    ev.add_argument("--n", type=int, nargs="+", default=[1, 3, 5],
                    help="values of N to evaluate (default 1 3 5)")
    ev.add_argument("--context", type=int, default=1)
    ev.add_argument("--smoothing", type=_smoothing_arg, default="gcv")
    ev.add_argument("--seed", type=int, default=0, help="seed of the random baseline")
    ev.add_argument("--json", action="store_true")
    ev.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    ev.set_defaults(func=_cmd_eval)
    ck = sub.add_parser("check", help="check a project store (database, array files, media) "
                        "and optionally delete the array files nothing refers to")
    ck.add_argument("project", help="a project folder")
    ck.add_argument("--prune", action="store_true",
                    help="delete unreferenced array files older than --min-age seconds")
    ck.add_argument("--min-age", type=float, default=3600.0,
                    help="age in seconds an unreferenced file must have to be pruned "
                         "(default 3600: younger ones may belong to a run still writing)")
    ck.add_argument("--quick", action="store_true",
                    help="do not read the array files to verify their content")
    ck.add_argument("--json", action="store_true")
    ck.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    ck.set_defaults(func=_cmd_check)
    p.subcommands = sub  # so the GUI package can add its own (``gui``)
    return p


def run(parser: argparse.ArgumentParser, argv: list[str] | None = None) -> int:
    """Parse and dispatch; user errors become one line on stderr and exit status 2."""
    from core.shape.dataset import DatasetError
    from core.speech.festival import FestivalError
    from core.shape.formats import LandmarkFormatError
    from core.shape.landmarks import SchemeError
    from core.model.face_model import ModelError
    from core.model.model_file import ModelFormatError
    from core.media.progress import Cancelled
    from core.store.records import StoreError

    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except (CommandError, DatasetError, LandmarkFormatError, SchemeError, ModelError,
            ModelFormatError, FestivalError, StoreError, FileNotFoundError, PermissionError) as exc:
        print(f"workbench {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except Cancelled:
        print(f"workbench {args.command}: cancelled", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print(f"workbench {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. piped into head
        return 0


def main(argv: list[str] | None = None) -> int:
    return run(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
