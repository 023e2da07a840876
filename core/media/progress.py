"""Progress reporting and cancellation shared by long-running core work.

Long jobs (training, tracking, building a codebook, rendering) take an optional
``progress(fraction, message)`` callback and an optional ``cancel()`` predicate; when ``cancel()``
returns True the job raises :class:`Cancelled` at the next safe point, leaving nothing half-saved.
"""
from __future__ import annotations

import sys
from typing import Callable, Optional

ProgressFn = Callable[[float, str], None]
CancelFn = Callable[[], bool]

__all__ = ["Cancelled", "ProgressFn", "CancelFn", "Reporter", "console_progress"]


class Cancelled(Exception):
    """The user cancelled a long-running job."""


class Reporter:
    """Wraps optional callbacks; ``step(fraction, msg)`` reports and checks for cancellation."""

    def __init__(self, progress: Optional[ProgressFn] = None, cancel: Optional[CancelFn] = None,
                 start: float = 0.0, end: float = 1.0):
        self.progress, self.cancel, self.start, self.end = progress, cancel, start, end

    def step(self, fraction: float, message: str = "") -> None:
        if self.cancel is not None and self.cancel():
            raise Cancelled(message or "cancelled")
        if self.progress is not None:
            self.progress(self.start + (self.end - self.start) * min(max(fraction, 0.0), 1.0), message)

    def sub(self, start: float, end: float) -> "Reporter":
        """A reporter for the part ``[start, end]`` of this one's range."""
        span = self.end - self.start
        return Reporter(self.progress, self.cancel, self.start + span * start, self.start + span * end)


def console_progress(stream=None, width: int = 30) -> ProgressFn:
    """A text progress bar for the command line (redraws in place on a terminal).

    ``stream`` defaults to the ``sys.stderr`` of the moment of each call.
    """
    last = [-1]

    def show(fraction: float, message: str) -> None:
        out = stream or sys.stderr
        tty = hasattr(out, "isatty") and out.isatty()
        pct = int(round(fraction * 100))
        if pct == last[0] and fraction < 1.0:
            return
        last[0] = pct
        filled = int(round(fraction * width))
        bar = "#" * filled + "-" * (width - filled)
        line = f"[{bar}] {pct:3d}% {message}"
        if tty:
            out.write("\r" + line[:100].ljust(100) + ("\n" if fraction >= 1.0 else ""))
        elif pct % 10 == 0 or fraction >= 1.0:
            out.write(line + "\n")
        out.flush()

    return show
