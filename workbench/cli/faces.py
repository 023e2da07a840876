"""``workbench face``: new faces animated with the talker's codebook (the paper's future work):
``face add`` (a person from an image or a video), ``face list``, ``face remove``."""
from __future__ import annotations

import json
from pathlib import Path

from workbench.cli.common import CommandError, open_store, progress_bar

__all__ = ["add_face"]


def add_face(sub) -> None:
    """``workbench face add|list|remove``."""
    fa = sub.add_parser("face", help="new faces for the talker's codebook to animate: add one "
                        "from an image or a video, list or remove them")
    verbs = fa.add_subparsers(dest="face_command", metavar="ACTION")
    ad = verbs.add_parser("add", help="make a named face from an image or a video: its mean "
                          "shape and appearance in the talker's model (landmarks: dlib's "
                          "proposals, research use only, or --landmarks)")
    ad.add_argument("project", help="a project with codebook.npz and its model (a sample "
                    "folder or a project of imported recordings)")
    ad.add_argument("name", help="the face's name (workbench synth --face NAME)")
    ad.add_argument("source", metavar="IMAGE_OR_VIDEO", nargs="?",
                    help="the person's photo or video (or --media)")
    ad.add_argument("--media", metavar="MEDIA",
                    help="instead of a file: a media of the project, from your landmarks on "
                         "its frames (placed or corrected in the Annotate view)")
    ad.add_argument("--frames", type=int, nargs="+", metavar="N",
                    help="0-based frames of a video the mean comes from (default: 5 evenly "
                         "spaced frames; with --media every frame with your landmarks)")
    ad.add_argument("--landmarks", nargs="+", metavar="FILE",
                    help="the user's corrected landmarks (.pts, .ljson or .csv, iBUG-68 or the "
                         "model's scheme), one file per frame, instead of dlib's")
    ad.add_argument("--no-track", action="store_true",
                    help="for a video: skip the landmarks of every frame (no head motion; the "
                         "face is composited into its first frame)")
    ad.add_argument("--replace", action="store_true", help="replace a face of the same name")
    ad.add_argument("--json", action="store_true")
    ad.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    ad.set_defaults(func=cmd_face_add)
    ls = verbs.add_parser("list", help="the project's faces")
    ls.add_argument("project")
    ls.add_argument("--json", action="store_true")
    ls.set_defaults(func=cmd_face_list)
    rm = verbs.add_parser("remove", help="remove a face")
    rm.add_argument("project")
    rm.add_argument("name")
    rm.set_defaults(func=cmd_face_remove)
    fa.set_defaults(func=lambda args: (fa.print_help(), 0)[1])


def _store(directory: Path):
    """The project store of ``directory`` (a sample folder gets its store, as the GUI does)."""
    from core.store import Project

    if not Project.is_project(directory) and (directory / "project.json").exists():
        return Project.create_from_sample(directory)
    return open_store(directory, " (faces live in a project: workbench import or sample)")


def cmd_face_add(args) -> int:
    from core.faces import FaceError, face_from_file, face_from_media, save_face
    from core.shape import PROPOSAL_LICENCE
    from core.synthesis import SourceError, synthesis_inputs

    d = Path(args.project)
    if (args.source is None) == (args.media is None):
        raise CommandError("give the person's IMAGE_OR_VIDEO or --media MEDIA (one of them)")
    if args.media is not None and args.landmarks:
        raise CommandError("--media takes the landmarks stored for the media; leave out "
                           "--landmarks")
    try:
        model = synthesis_inputs(d).model
    except SourceError as exc:
        raise CommandError(f"{exc} (a face is made in the codebook's model)") from None
    with _store(d) as project:
        if not args.replace and any(f.name == args.name for f in project.faces()):
            raise CommandError(f"{d}: a face named {args.name!r} already exists (--replace)")
        try:
            if args.media is not None:
                face = face_from_media(model, project, args.media, name=args.name,
                                       frames=args.frames, track=not args.no_track,
                                       progress=progress_bar(args))
            else:
                face = face_from_file(model, args.source, name=args.name, frames=args.frames,
                                      landmarks=args.landmarks, track=not args.no_track,
                                      progress=progress_bar(args))
        except (FaceError, RuntimeError) as exc:
            raise CommandError(str(exc)) from None
        row = save_face(project, face, replace=args.replace)
    out = {"name": row.name, "source": row.source, "frames": face.frames.tolist(),
           "landmarks": face.settings["landmarks"], "video": face.settings["video"],
           "tracked_frames": int(len(face.track)), "notes": face.settings["notes"],
           "carried": _carried(model, face)}
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    print(f"face {row.name}: from {row.source}, frame(s) {' '.join(map(str, out['frames']))} "
          f"({'dlib proposals' if out['landmarks'] == 'dlib' else 'your landmarks'})"
          + (f", head pose on {out['tracked_frames']} frames" if out["tracked_frames"] else ""))
    c = out["carried"]
    print(f"its mean against the talker's: scale {c['scale']:.3f}, rotation "
          f"{c['rotation_deg']:.2f} deg, mouth width ratio {c['mouth_ratio']:.3f}")
    if out["landmarks"] == "dlib":
        print(f"note: {PROPOSAL_LICENCE}: research use only")
    for n in out["notes"]:
        print(f"note: {n}")
    return 0


def _carried(model, face) -> dict:
    import numpy as np

    from core.faces import displaced_model

    d = displaced_model(model, face, mouth_scale=True).metadata["displaced"]
    return {"scale": round(d["carried_scale"], 4),
            "rotation_deg": round(float(np.degrees(d["carried_rotation"])), 3),
            "mouth_ratio": round(d["mouth_ratio"], 4)}


def cmd_face_list(args) -> int:
    from core.faces import face_summary

    d = Path(args.project)
    with _store(d) as project:
        rows = [face_summary(r) for r in project.faces()]
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    if not rows:
        print(f"{d}: no faces (workbench face add {d} NAME IMAGE_OR_VIDEO)")
    for r in rows:
        print(f"{r['name']:<16} {r['frames']} frame(s), {r['landmarks']} landmarks, "
              f"{'video' if r['video'] else 'image'} {r['source']}")
    return 0


def cmd_face_remove(args) -> int:
    d = Path(args.project)
    with _store(d) as project:
        project.remove_face(args.name)
    print(f"removed face {args.name} from {d}")
    return 0
