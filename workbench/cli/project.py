"""Project commands: ``workbench sample`` (build the sample project) and ``workbench check``
(a project store's integrity, pruning what nothing refers to).
"""
from __future__ import annotations

import json
from pathlib import Path

from workbench.cli.common import CommandError, open_store, progress_bar


def add_sample(sub) -> None:
    """``workbench sample``."""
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
    sp.set_defaults(func=cmd_sample)


def cmd_sample(args) -> int:
    from core.sample import SampleError, build_sample, contact_sheet

    out = Path(args.directory)
    existing = (out / "project.json").exists()
    if existing and not args.contact_sheet:
        raise CommandError(f"{out} already holds a sample project; choose a new folder")
    if not existing:
        try:
            manifest = build_sample(out, seed=args.seed, limit=args.limit, workers=args.workers,
                                    progress=progress_bar(args))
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


def add_check(sub) -> None:
    """``workbench check``."""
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
    ck.set_defaults(func=cmd_check)


def cmd_check(args) -> int:
    from core.store import check_project

    with open_store(args.project) as project:
        report = check_project(project, verify=not args.quick, prune=args.prune,
                               min_age_s=args.min_age,
                               progress=progress_bar(args))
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
