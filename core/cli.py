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


class CommandError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


def _cmd_train(args) -> int:
    from .dataset import load_annotated_folder
    from .landmarks import get_scheme
    from .model import FaceModel
    from .progress import console_progress

    from .dataset import project_training_data
    from .store import Project

    scheme = get_scheme(args.scheme) if args.scheme else None
    src = Path(args.source)
    progress = None if args.quiet else console_progress()
    project = None
    if Project.is_project(src) or (src / "project.json").exists():
        project = Project.open(src) if Project.is_project(src) else Project.create_from_sample(src)
        scheme = scheme or get_scheme("ibug68")
        images, shapes, names, skipped = project_training_data(project, scheme)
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
    from .model import FaceModel

    model = FaceModel.load(args.model)
    summary = model.summary()
    summary["output"] = str(args.model)
    summary["metadata"] = {k: v for k, v in model.metadata.items() if k != "training_poses"}
    _print_summary(summary, args.json)
    return 0


def _cmd_scheme(args) -> int:
    from .landmarks import get_scheme

    scheme = get_scheme(args.name)
    if args.output:
        scheme.save(args.output)
        print(f"wrote {args.output}")
    else:
        print(json.dumps(scheme.to_dict(), indent=1))
    return 0


def _cmd_sample(args) -> int:
    from .contact import contact_sheet
    from .progress import console_progress
    from .sample import SampleError, build_sample

    out = Path(args.directory)
    existing = (out / "project.json").exists()
    if existing and not args.contact_sheet:
        raise CommandError(f"{out} already holds a sample project; choose a new folder")
    if not existing:
        try:
            manifest = build_sample(out, seed=args.seed, limit=args.limit, workers=args.workers,
                                    progress=None if args.quiet else console_progress())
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
    from .store import Project

    if not Project.is_project(project):
        return
    import time as _time

    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    with Project.open(project) as p:
        p.add_codebook(f"codebook-{_time.strftime('%Y%m%d-%H%M%S')}", arrays,
                       settings=dict(cb.settings))


def _cmd_codebook(args) -> int:
    from .alignment import AlignmentFormatError
    from .codebook import CodebookError, build_codebook
    from .export import VideoError
    from .phones import UnknownPhoneError
    from .progress import console_progress

    project = Path(args.project)
    out = project / "codebook.npz"
    try:
        cb = build_codebook(project, n_samples=args.samples, shape_weight=args.shape_weight,
                            gamma=args.gamma, v_statistic=args.v_statistic,
                            progress=None if args.quiet else console_progress())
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
    p.subcommands = sub  # so the GUI package can add its own (``gui``)
    return p


def run(parser: argparse.ArgumentParser, argv: list[str] | None = None) -> int:
    """Parse and dispatch; user errors become one line on stderr and exit status 2."""
    from .dataset import DatasetError
    from .festival import FestivalError
    from .formats import LandmarkFormatError
    from .landmarks import SchemeError
    from .model import ModelError
    from .model_io import ModelFormatError
    from .progress import Cancelled
    from .store_import import StoreError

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
