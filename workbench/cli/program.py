"""The ``workbench`` program: the parser of every command, in the order ``--help`` lists
them, and the dispatch that turns user errors into one line on stderr (exit status 2)."""
from __future__ import annotations

import argparse
import sys

from workbench.cli import (avatar, faces, gui, models, project, recordings, synthesis, tracking,
                           viewing)
from workbench.cli.common import CommandError

__all__ = ["build_parser", "run", "main"]

#: Each adds one subcommand; the order is the one ``workbench --help`` lists.
COMMANDS = (models.add_train, models.add_model, models.add_scheme, project.add_sample,
            recordings.add_import, recordings.add_media, recordings.add_propose,
            recordings.add_split, synthesis.add_codebook, tracking.add_track,
            synthesis.add_synth, synthesis.add_predictor, avatar.add_avatar, faces.add_face,
            synthesis.add_eval,
            viewing.add_viewing_test, project.add_check, gui.add_gui, gui.add_audio, gui.add_live,
            synthesis.add_acoustic)


def build_parser() -> argparse.ArgumentParser:
    """The ``workbench`` argument parser with every subcommand."""
    p = argparse.ArgumentParser(
        prog="workbench",
        description="Talking-face workbench: shape and appearance models, tracking and "
                    "visual speech synthesis (Theobald et al. 2004).")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for add in COMMANDS:
        add(sub)
    return p


def run(parser: argparse.ArgumentParser, argv: list[str] | None = None) -> int:
    """Parse and dispatch; user errors become one line on stderr and exit status 2."""
    from core.media import Cancelled
    from core.model import ModelError, ModelFormatError
    from core.shape import DatasetError, LandmarkFormatError, SchemeError
    from core.speech import AlignmentFormatError, FestivalError, SegsFormatError
    from core.store import StoreError

    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except (CommandError, DatasetError, LandmarkFormatError, SchemeError, ModelError,
            ModelFormatError, FestivalError, AlignmentFormatError, SegsFormatError, StoreError,
            FileNotFoundError, PermissionError) as exc:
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
    """Run ``workbench`` with ``argv`` (default the process's arguments); the exit status."""
    return run(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
