"""Recording commands: ``workbench import`` (videos with their alignments or transcripts into a
project) and ``workbench media`` (list, rename or remove a project's media)."""
from __future__ import annotations

import json
from pathlib import Path

from workbench.cli.common import CommandError, open_store, progress_bar


def add_import(sub) -> None:
    """``workbench import``."""
    im = sub.add_parser("import", help="import recordings (video with audio) with their "
                        "alignments or transcripts into a project (created if new)")
    im.add_argument("project", help="the project folder (created if it does not exist)")
    im.add_argument("paths", nargs="+", metavar="PATH",
                    help="video files, or folders searched for them")
    im.add_argument("--talker", help="who speaks in them (default: the name of the folder "
                    "they are in)")
    im.add_argument("--transcripts", metavar="DIR",
                    help="look for alignments and transcripts (same stem) here too")
    im.add_argument("--held-out", type=float, default=0.10, metavar="SHARE",
                    help="share of the talker's sentences held out for evaluation, never used "
                         "for training or the codebook (default 0.10; recordings already "
                         "split keep theirs; change it with workbench split --reset)")
    im.add_argument("--workers", type=int, help="alignment processes (default: the cores)")
    im.add_argument("--without-speech", action="store_true",
                    help="import a recording whose alignment or transcript fails (unreadable, "
                         "longer than the video, no path found) without speech, instead of "
                         "not importing it")
    im.add_argument("--dry-run", action="store_true",
                    help="list what would be imported and how, change nothing")
    im.add_argument("--json", action="store_true")
    im.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    im.set_defaults(func=cmd_import)


def cmd_import(args) -> int:
    from core.store import Project, find_recordings, import_recordings

    recordings = find_recordings(args.paths, args.transcripts)
    if args.dry_run:
        plan = [{"name": r.name, "video": str(r.video), "speech": str(r.speech or ""),
                 "plan": r.plan} for r in recordings]
        if args.json:
            print(json.dumps(plan, indent=1))
        for p in [] if args.json else plan:
            print(f"{p['name']:<16} {p['plan']}")
        return 0
    d = Path(args.project)
    if Project.is_project(d):
        project = Project.open(d)
    elif (d / "project.json").exists():   # a sample folder: its own content first
        project = Project.create_from_sample(d)
    else:
        project = Project.create(d)
    with project:
        report = import_recordings(project, recordings, talker=args.talker,
                                   workers=args.workers, held_out=args.held_out,
                                   without_speech=args.without_speech,
                                   progress=progress_bar(args))
    out = report.to_dict()
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        print(f"{d}: {report.summary()}, in {out['seconds']:.1f} s ({out['workers']} "
              "workers)")
        if out["held_out"]:
            print(f"held out for evaluation (talker {out['talker']}): {len(out['held_out'])} "
                  f"sentences: {' '.join(out['held_out'])}")
        for r in report.results:
            if r.error:
                print(f"  not imported: {r.name}: {r.error}")
            elif r.without_speech:
                print(f"  without speech: {r.name}: {r.note.split(': ', 1)[-1]}")
            elif r.note:
                print(f"  note: {r.name}: {r.note}")
    return 1 if report.failed else 0


def add_media(sub) -> None:
    """``workbench media``."""
    me = sub.add_parser("media", help="list a project's media, or rename or remove one")
    me.add_argument("project", help="a project folder")
    g = me.add_mutually_exclusive_group()
    g.add_argument("--rename", nargs=2, metavar=("NAME", "NEW_NAME"))
    g.add_argument("--remove", metavar="NAME",
                   help="remove a media with its landmarks, tracks and alignment")
    me.add_argument("--yes", action="store_true", help="remove without asking")
    me.add_argument("--json", action="store_true")
    me.set_defaults(func=cmd_media)


def cmd_media(args) -> int:
    import sys

    with open_store(args.project) as project:
        if args.rename:
            m = project.rename_media(*args.rename)
            print(f"renamed {args.rename[0]!r} to {m.name!r}")
            return 0
        if args.remove:
            goes = {k: v for k, v in project.media_dependents(args.remove).items() if v}
            what = ", ".join(f"{v} {k}" for k, v in goes.items()) or "nothing else"
            if not args.yes:
                if not sys.stdin.isatty():
                    raise CommandError(f"removing {args.remove!r} also removes {what}; "
                                       "add --yes to confirm")
                if input(f"remove {args.remove!r} and {what}? [y/N] ").strip().lower() != "y":
                    print("nothing removed")
                    return 1
            project.remove_media(args.remove)
            print(f"removed {args.remove!r} and {what}")
            return 0
        rows = [{"name": m.name, "kind": m.kind, "frames": m.n_frames, "fps": m.fps,
                 "size": [m.width, m.height], "talker": m.attributes.get("source", ""),
                 "split": m.attributes.get("split", ""),
                 "alignment": project.alignment_source(m.id) or "", "path": m.path}
                for m in project.media()]
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        for r in rows:
            print(f"{r['name']:<16} {r['kind']:<6} {r['frames']:6d} frames  "
                  f"{r['size'][0]}x{r['size'][1]}  talker {r['talker'] or '-':<10} "
                  f"{r['split'] or '-':<5} "
                  f"alignment {r['alignment'] or '-'}")
    return 0


def add_propose(sub) -> None:
    """``workbench propose``."""
    pr = sub.add_parser("propose", help="propose iBUG-68 landmarks on frames with dlib's "
                        "detector and 68-point predictor (stored as 'detected' until accepted; "
                        "the predictor's training data excludes commercial use)")
    pr.add_argument("project", help="a project folder")
    pr.add_argument("--media", action="append", metavar="NAME",
                    help="only this media (repeatable; default every media)")
    pr.add_argument("--talker", help="only the media of this talker")
    pr.add_argument("--frames", type=int, default=20,
                    help="how many frames, spread over the recordings (default 20)")
    pr.add_argument("--frame", type=int, action="append", metavar="N",
                    help="propose on this frame (1-based, as the GUI counts; repeatable) of "
                         "each --media instead")
    pr.add_argument("--held-out", action="store_true",
                    help="also propose on the held-out recordings (left out by default: they "
                         "never train; --media names them explicitly)")
    pr.add_argument("--accept", action="store_true",
                    help="store them as the user's (provenance 'accepted'), so training uses "
                         "them; frames the user annotated are left alone")
    pr.add_argument("--json", action="store_true")
    pr.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    pr.set_defaults(func=cmd_propose)


def cmd_propose(args) -> int:
    from core.shape import media_source, proposals_available
    from core.store import propose_frames, spanning_frames

    ok, why = proposals_available()
    if not ok:
        raise CommandError(why)
    with open_store(args.project) as project:
        media = [project.get_media(n) for n in args.media] if args.media else project.media()
        if args.talker:
            media = [m for m in media if media_source(m) == args.talker]
        if not args.media and not args.held_out:   # held-out sentences never train
            media = [m for m in media if (m.attributes or {}).get("split") != "test"]
        if not media:
            raise CommandError(f"{args.project}: no media to propose on"
                               + (f" for talker {args.talker!r}" if args.talker else ""))
        if args.frame:
            frames = [(m, f - 1) for m in media for f in args.frame]
            bad = [(m.name, f + 1) for m, f in frames if not 0 <= f < m.n_frames]
            if bad:
                raise CommandError(f"{bad[0][0]}: no frame {bad[0][1]} (it has frames 1 to "
                                   f"{project.get_media(bad[0][0]).n_frames})")
        else:
            frames = spanning_frames(media, args.frames)
        report = propose_frames(project, frames, accept=args.accept, progress=progress_bar(args))
    d = report.to_dict()
    if args.json:
        print(json.dumps(d, indent=1))
        return 0
    kind = "accepted as annotations" if args.accept else "stored as proposals (detected)"
    print(f"{len(report.proposed)} frames {kind}, {report.ms_per_frame:.0f} ms per frame; "
          f"no face on {len(report.no_face)}; {len(report.kept_user)} user annotations kept")
    for name, f in report.no_face:
        print(f"  no face: {name} frame {f + 1}")
    return 0


def add_split(sub) -> None:
    """``workbench split``."""
    sp = sub.add_parser("split", help="hold out a share of a talker's sentences for evaluation "
                        "(stored; never used for training or the codebook)")
    sp.add_argument("project", help="a project folder")
    sp.add_argument("--talker", required=True, help="whose recordings")
    sp.add_argument("--held-out", type=float, default=0.10, metavar="SHARE",
                    help="share of the sentences held out (default 0.10)")
    sp.add_argument("--seed", type=int, default=0, help="seed of the draw (default 0)")
    sp.add_argument("--reset", action="store_true",
                    help="draw again for recordings that already have a split")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_split)


def cmd_split(args) -> int:
    from core.store import assign_split

    with open_store(args.project) as project:
        try:
            s = assign_split(project, args.talker, args.held_out, seed=args.seed,
                             reset=args.reset)
        except ValueError as exc:
            raise CommandError(str(exc)) from None
    if args.json:
        print(json.dumps(s.to_dict(), indent=1))
    else:
        print(f"talker {s.talker}: {len(s.train)} train, {len(s.test)} held out "
              f"({s.newly_assigned} newly assigned): {' '.join(s.test)}")
    return 0
