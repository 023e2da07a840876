"""``workbench viewing-test``: the paper's viewing tests (Section 5) on the command line --
define a test and render its stimuli (``create``, ``render``), list them (``list``), import
ratings collected elsewhere (``import-ratings``) and print or export the tables
(``report``). Viewers rate in the workbench's Evaluate view."""
from __future__ import annotations

import argparse
from pathlib import Path

from workbench.cli.common import CommandError, open_store, progress_bar

__all__ = ["add_viewing_test"]


def add_viewing_test(sub) -> None:
    """``workbench viewing-test create|render|list|import-ratings|report``."""
    vt = sub.add_parser("viewing-test", help="viewing tests (the paper's DSCQS and naturalness "
                        "experiments): define, render stimuli, import ratings, report Tables 2-5")
    vsub = vt.add_subparsers(dest="action", metavar="ACTION", required=True)

    c = vsub.add_parser("create", help="define a test on the project's held-out sentences and "
                        "render its stimuli (mp4 with sound) into PROJECT/viewing/NAME")
    c.add_argument("project")
    c.add_argument("name")
    c.add_argument("--design", choices=("dscqs", "naturalness"), required=True,
                   help="dscqs: original projected into the model, unsmoothed vs smoothed, "
                        "shown as pairs (Section 5.1); naturalness: random, N=1, 3, 5 and the "
                        "original (smoothed), all shuffled (Section 5.2)")
    c.add_argument("--sentences", nargs="+", metavar="ID",
                   help="held-out sentences to show (default all, or --count of them)")
    c.add_argument("--count", type=int, help="draw this many held-out sentences (with --seed)")
    c.add_argument("--conditions", nargs="+", metavar="C",
                   help="override the design's conditions (naturalness: random, N=k, original, "
                        "search, learned)")
    c.add_argument("--audio", choices=("original", "festival"), default="original",
                   help="the sentence's own recorded sound (default, as the paper) or "
                        "Festival speaking its words (every condition on Festival's timing)")
    c.add_argument("--face", choices=("black", "video"), default="black",
                   help="the face patch on black (default, as the paper) or composited into "
                        "the talker's recorded video")
    c.add_argument("--replays", type=int, default=1, help="replays allowed (default 1)")
    c.add_argument("--break-every", type=int, default=10,
                   help="a break screen every K trials (default 10; 0: none)")
    c.add_argument("--seed", type=int, default=0,
                   help="seed of the stimulus IDs and (with each viewer's ID) their orders")
    c.add_argument("--replace", action="store_true",
                   help="redefine a test of that name nobody has rated yet (version + 1)")
    c.add_argument("--no-render", action="store_true", help="define only; render later")
    c.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    c.set_defaults(func=cmd_create)

    r = vsub.add_parser("render", help="render the stimuli not rendered yet (resumes)")
    r.add_argument("project")
    r.add_argument("name")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_render)

    ls = vsub.add_parser("list", help="the project's viewing tests with their ratings so far")
    ls.add_argument("project")
    ls.set_defaults(func=cmd_list)

    im = vsub.add_parser("import-ratings", help="import ratings collected elsewhere: a CSV "
                         "with columns viewer, stimulus, condition, sentence, rating (1-50); "
                         "all rows or none")
    im.add_argument("project")
    im.add_argument("name")
    im.add_argument("csv", type=Path)
    im.set_defaults(func=cmd_import)

    rp = vsub.add_parser("report", help="print Table 2 (DSCQS) or Tables 3-5 (naturalness) "
                         "with Dunn-Holm pairs; export the ratings and a one-page report")
    rp.add_argument("project")
    rp.add_argument("name")
    rp.add_argument("--json", action="store_true", help="the tables as JSON")
    rp.add_argument("--csv", type=Path, metavar="FILE", help="write the raw ratings as CSV")
    rp.add_argument("--html", type=Path, metavar="FILE",
                    help="write a one-page HTML report (tables, plot, the paper's tables)")
    rp.add_argument("--paper", action="store_true",
                    help="also print the paper's tables in the same layout")
    rp.set_defaults(func=cmd_report)


def _viewing_errors():
    from core.synthesis.sources import SourceError
    from core.viewing import DesignError, RatingsError, SessionError, StimulusError

    return (DesignError, StimulusError, RatingsError, SessionError, SourceError)


def cmd_create(args: argparse.Namespace) -> int:
    from core.synthesis import Codebook
    from core.viewing import TestDesign, create_test, held_out_sentences

    open_store(args.project, " (viewing tests are stored in a project)").close()
    try:
        path = Path(args.project) / "codebook.npz"
        if not path.exists():
            raise CommandError(f"{path} is missing: build it with  workbench codebook "
                               f"{args.project}")
        sentences = args.sentences or held_out_sentences(Codebook.load(path), args.count,
                                                         args.seed)
        design = TestDesign(args.design, list(sentences), args.conditions or [],
                            audio=args.audio, face=args.face, replays=args.replays,
                            break_every=args.break_every, seed=args.seed)
        test = create_test(args.project, args.name, design, replace=args.replace)
    except _viewing_errors() as exc:
        raise CommandError(str(exc)) from None
    n = len(sentences) * len(design.conditions)
    print(f"viewing test {test.name!r} version {test.version}: {args.design}, "
          f"{len(sentences)} sentences x {len(design.conditions)} conditions "
          f"({', '.join(design.conditions)}) = {n} stimuli")
    if args.no_render:
        print(f"render them with:  workbench viewing-test render {args.project} {args.name}")
        return 0
    return cmd_render(args)


def cmd_render(args: argparse.Namespace) -> int:
    from core.viewing import render_stimuli

    try:
        out = render_stimuli(args.project, args.name, progress=progress_bar(args))
    except _viewing_errors() as exc:
        raise CommandError(str(exc)) from None
    print(f"{out['rendered']} stimuli rendered, {out['kept']} already rendered, into "
          f"{Path(args.project) / 'viewing'}")
    return 0


def cmd_list(args: argparse.Namespace) -> int:
    with open_store(args.project, "") as p:
        tests = p.viewing_tests()
        if not tests:
            print("no viewing tests (define one with  workbench viewing-test create)")
        for t in tests:
            stims, ratings = p.stimuli(t.name), p.ratings(t.name)
            rendered = sum(1 for s in stims if s.sha256)
            viewers = {r.viewer for r in ratings}
            print(f"{t.name}: {t.design} v{t.version}, {len(stims)} stimuli ({rendered} "
                  f"rendered), {len(ratings)} ratings from {len(viewers)} viewers")
    return 0


def cmd_import(args: argparse.Namespace) -> int:
    from core.viewing import import_ratings

    with open_store(args.project, "") as p:
        try:
            n = import_ratings(p, args.name, args.csv)
        except _viewing_errors() as exc:
            raise CommandError(str(exc)) from None
    print(f"{n} ratings imported into {args.name!r} from {args.csv}")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from core.viewing import build_report, paper_text, write_html, write_ratings_csv

    with open_store(args.project, "") as p:
        try:
            rep = build_report(p, args.name)
        except _viewing_errors() as exc:
            raise CommandError(str(exc)) from None
    if not rep.ratings:
        raise CommandError(f"viewing test {args.name!r} has no ratings yet")
    print(rep.to_json() if args.json else rep.text())
    if args.paper and not args.json:
        print("\nThe paper's tables (Theobald et al. 2004), same layout:\n"
              + paper_text(rep.design))
    done = []
    if args.csv:
        done.append(f"ratings written to {write_ratings_csv(args.csv, rep.ratings)}")
    if args.html:
        name = Path(args.project).resolve().name
        done.append(f"report written to {write_html(args.html, rep, project_name=name)}")
    if done and not args.json:
        print("\n".join(done))
    return 0
