"""What every command shares: the user-facing error and the console progress bar."""
from __future__ import annotations

__all__ = ["CommandError", "progress_bar"]


class CommandError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


def progress_bar(args):
    """The console progress bar of a subcommand, or None with ``-q``."""
    from core.media import console_progress

    return None if args.quiet else console_progress()
