"""Entry point of the ``workbench`` console script: core subcommands plus ``gui``.

Qt is imported only when the ``gui`` subcommand runs, so ``workbench train`` stays light.
"""
from __future__ import annotations

import sys

from core.cli import build_parser, run


def _cmd_gui(args) -> int:
    from .app import run_gui

    return run_gui(args.project, screenshot_dir=args.screenshot, frame=args.frame,
                   media=args.media)


def make_parser():
    parser = build_parser()
    g = parser.subcommands.add_parser("gui", help="open the workbench window")
    g.add_argument("project", nargs="?",
                   help="a project folder (or a sample folder, imported on first open)")
    g.add_argument("--media", metavar="NAME", help="start on this media (default the first)")
    g.add_argument("--frame", type=int, help="start at this frame (0-based)")
    g.add_argument("--screenshot", metavar="DIR",
                   help="render each view offscreen to DIR/<view>.png and exit")
    g.set_defaults(func=_cmd_gui)
    return parser


def main(argv: list[str] | None = None) -> int:
    return run(make_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
