"""Model commands: ``workbench train`` (a model from a project or an image folder),
``workbench model`` (a model file's summary), ``workbench scheme`` (a landmark scheme as JSON).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from workbench.cli.common import CommandError, progress_bar


def add_train(sub) -> None:
    """``workbench train``."""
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
    t.set_defaults(func=cmd_train)


def cmd_train(args) -> int:
    from core.model import FaceModel
    from core.shape import get_scheme, load_annotated_folder, project_training_data
    from core.store import Project

    scheme = get_scheme(args.scheme) if args.scheme else None
    src = Path(args.source)
    progress = progress_bar(args)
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


def add_model(sub) -> None:
    """``workbench model``."""
    m = sub.add_parser("model", help="print a model file's summary")
    m.add_argument("model")
    m.add_argument("--json", action="store_true")
    m.set_defaults(func=cmd_model)


def cmd_model(args) -> int:
    from core.model import FaceModel

    model = FaceModel.load(args.model)
    summary = model.summary()
    summary["output"] = str(args.model)
    summary["metadata"] = {k: v for k, v in model.metadata.items() if k != "training_poses"}
    _print_summary(summary, args.json)
    return 0


def add_scheme(sub) -> None:
    """``workbench scheme``."""
    s = sub.add_parser("scheme", help="print or export a landmark scheme as JSON")
    s.add_argument("name", help="ibug68, mouth38 or a scheme .json")
    s.add_argument("-o", "--output")
    s.set_defaults(func=cmd_scheme)


def cmd_scheme(args) -> int:
    from core.shape import get_scheme

    scheme = get_scheme(args.name)
    if args.output:
        scheme.save(args.output)
        print(f"wrote {args.output}")
    else:
        print(json.dumps(scheme.to_dict(), indent=1))
    return 0
