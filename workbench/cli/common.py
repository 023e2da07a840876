"""What every command shares: the user-facing error, the console progress bar, opening a
project store."""
from __future__ import annotations

__all__ = ["CommandError", "progress_bar", "open_store"]


class CommandError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


def progress_bar(args):
    """The console progress bar of a subcommand, or None with ``-q``."""
    from core.media import console_progress

    return None if args.quiet else console_progress()


def open_store(path, hint: str = ""):
    """The project store at ``path`` (a :class:`core.store.Project`, to use in a ``with``);
    :class:`CommandError` if ``path`` is not one (``hint`` says how to make one)."""
    from core.store import Project

    if not Project.is_project(path):
        raise CommandError(f"{path}: not a project folder (no project.sqlite){hint}")
    return Project.open(path)
