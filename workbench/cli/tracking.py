"""``workbench track``: track a project's media with its model, in worker processes or on a
Dask cluster (an existing scheduler, or a LocalCluster started for the run), resuming what is
stored.

Before tracking it prints what it resumes (``N media done, M chunks to go``); media that cannot
be read (missing, not a video, shortened since import) or fail while tracking are named in the
summary (``FAILED ...``) while the others are tracked, and the exit status is then 1.

SIGTERM (``kill``, a session closing) stops it as Ctrl+C does: the running chunks finish and
are stored, the worker processes exit with it (none is left running), the next run resumes.
"""
from __future__ import annotations

import contextlib
import json
import signal
import sys
import threading

from workbench.cli.common import CommandError, progress_bar


def add_track(sub) -> None:
    """``workbench track``."""
    tr = sub.add_parser("track", help="track the project's media with its latest model "
                        "(predicted landmarks and a track per media; resumes what is stored)")
    tr.add_argument("project", help="a project folder (or a sample folder, imported first)")
    tr.add_argument("--media", action="append", metavar="NAME",
                    help="track this media (repeatable; default every media of the "
                         "model's talker)")
    tr.add_argument("--model", help="model name or id (default the latest stored)")
    tr.add_argument("--workers", type=int,
                    help="parallel processes (default 1; with --dask local the cluster's "
                         "workers, default 2; not used with --scheduler)")
    where = tr.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the tasks on this Dask distributed scheduler instead")
    where.add_argument("--dask", choices=["local"],
                       help="run the tasks on a Dask LocalCluster started for the run "
                            "(--workers single-threaded processes)")
    tr.add_argument("--chunk-frames", type=int,
                    help="frames per task and resume unit (default 1000)")
    tr.add_argument("--force", action="store_true", help="re-track media already tracked")
    tr.add_argument("--suggest", type=int, default=0, metavar="K",
                    help="also list the K frames of each tracked media most worth review")
    tr.add_argument("--json", action="store_true", help="print the summary as JSON")
    tr.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    tr.set_defaults(func=cmd_track)


def _say_plan(plan: dict, stream) -> None:
    gone = f"; unreadable: {', '.join(plan['unreadable'])}" if plan["unreadable"] else ""
    part = f" ({plan['partial']} partly)" if plan["partial"] else ""
    print(f"{plan['done']} media done, {plan['chunks']} chunks to go{part}: "
          f"{plan['frames']} frames of {plan['media']} media, thresholds {plan['thresholds']}"
          f"{gone}", file=stream, flush=True)


@contextlib.contextmanager
def _terminate_as_interrupt():
    """SIGTERM raises KeyboardInterrupt in the main thread while the block runs, so the batch's
    clean-up (the pool shut down after its running chunks) runs instead of the process dying
    with its spawned workers left behind."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(_signum, _frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def cmd_track(args) -> int:
    from core.tracking import TrackError, run_batch

    settings = {"chunk_frames": args.chunk_frames} if args.chunk_frames else None
    scheduler = "local" if args.dask == "local" else args.scheduler
    stream = sys.stderr if args.json else sys.stdout
    try:
        with _terminate_as_interrupt():
            summary = run_batch(args.project, media=args.media, model=args.model,
                                settings=settings, workers=args.workers, scheduler=scheduler,
                                force=args.force, progress=progress_bar(args),
                                on_plan=lambda plan: _say_plan(plan, stream))
    except TrackError as exc:
        raise CommandError(str(exc)) from None
    if args.suggest:
        from core.store import Project
        from core.tracking import load_track, suggest_frames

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
              f"{summary['workers']} workers"
              f"{' on ' + summary['scheduler'] if summary['scheduler'] else ''}), "
              f"{tot['flagged_frames']} flagged; skipped {tot['media_skipped']} already "
              f"tracked, {tot['media_failed']} failed")
        for name, m in summary["media"].items():
            print(f"  {name:<12} {m['frames']:6d} frames {m['fps']:8.1f} fps  "
                  f"flagged {m['flagged_frames']:4d}  mean error {m['mean_error']}")
            for sg in m.get("suggested", []):
                print(f"      review frame {sg['frame']:5d}: {sg['why']} ({sg['score']:.2f})")
        for e in summary["errors"]:
            print(f"  FAILED {e['media']} frames {e['start']}-{e['stop']}: {e['error']}")
    if summary["failed"]:
        print(f"{len(summary['failed'])} media failed: {', '.join(summary['failed'])}",
              file=sys.stderr)
    return 1 if summary["errors"] else 0
