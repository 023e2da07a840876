"""Phone alignments: segments of phones and words on a time axis.

:class:`Segment` (a phone) and :class:`Word` are shared by Festival synthesis, forced alignment
and the alignment file formats (:mod:`core.speech.alignment_files`).  An :class:`Alignment` is a
contiguous sequence of phone segments on a time axis starting at 0 s, plus optional word spans.
"""
from __future__ import annotations

import bisect
import math
import os
from dataclasses import dataclass, field

import numpy as np

from core.speech.phones import PHONES

__all__ = ["Segment", "Word", "Alignment", "AlignmentError", "AlignmentFormatError", "TOLERANCE"]

#: Boundary tolerance in seconds (1 ms): gaps / overlaps up to this are snapped, not errors.
TOLERANCE = 1e-3
_PHONE_SET = frozenset(PHONES)


@dataclass(frozen=True)
class Segment:
    """One phone with its time span.

    Attributes
    ----------
    start, end : float
        Seconds from the start of the utterance; ``start <= end``.
    phone : str
        The phone normalised onto :data:`core.speech.phones.PHONES`.
    label : str
        The raw label (``"ax"``, ``"pau"``...); defaults to ``phone``.
    """

    start: float
    end: float
    phone: str
    label: str = field(default="")

    def __post_init__(self) -> None:
        if not self.label:
            object.__setattr__(self, "label", self.phone)

    @property
    def duration(self) -> float:
        """``end - start`` in seconds."""
        return self.end - self.start



@dataclass(frozen=True)
class Word:
    """One word with its time span (seconds)."""

    start: float
    end: float
    word: str

    @property
    def duration(self) -> float:
        return self.end - self.start


# ----------------------------------------------------------------------------- errors
class AlignmentError(ValueError):
    """An :class:`Alignment` breaking :meth:`Alignment.validate`'s rules.

    Attributes: ``tier`` ('phones' or 'words'), ``index`` (0-based), ``problem`` (str).
    """

    def __init__(self, tier: str, index: int, problem: str) -> None:
        self.tier, self.index, self.problem = tier, index, problem
        super().__init__(f"{tier} #{index}: {problem}")


class AlignmentFormatError(ValueError):
    """A malformed alignment file: ``path``, ``line`` (1-based or None) and ``problem``."""

    def __init__(self, path: str | os.PathLike, line: int | None, problem: str) -> None:
        self.path, self.line, self.problem = os.fspath(path), line, problem
        where = f"{self.path}, line {line}" if line is not None else self.path
        super().__init__(f"{where}: {problem}")


# ----------------------------------------------------------------------------- Alignment
@dataclass(frozen=True)
class Alignment:
    """Phone segments (contiguous, in time order) and optional words of one utterance.

    Attributes
    ----------
    phones : tuple of Segment
        Phones on :data:`core.speech.phones.PHONES`, each starting where the previous one ends
        (checked by :meth:`validate`, not on construction).
    words : tuple of Word
        Word spans in time order, possibly with gaps (silences) between them.
    """

    phones: tuple[Segment, ...]
    words: tuple[Word, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "phones", tuple(self.phones))
        object.__setattr__(self, "words", tuple(self.words))

    @property
    def duration(self) -> float:
        """End time (s) of the last phone or word; the time axis starts at 0."""
        return max([s.end for s in self.phones[-1:]] + [w.end for w in self.words[-1:]],
                   default=0.0)

    def validate(self, tolerance: float = TOLERANCE) -> "Alignment":
        """Check the alignment and return it unchanged.

        Rules: times finite and ``>= 0``; ``start <= end``; each phone starts where the
        previous one ends (within ``tolerance`` s: no gap, no overlap); phones are in
        :data:`core.speech.phones.PHONES`; words do not overlap and lie within the phones' span.

        Raises
        ------
        AlignmentError
            Naming the tier, the index and the problem.
        """
        prev = None
        for i, s in enumerate(self.phones):
            _check_span("phones", i, s.start, s.end)
            if s.phone not in _PHONE_SET:
                raise AlignmentError("phones", i,
                                     f"phone {s.phone!r} is not in core.speech.phones.PHONES")
            if prev is not None and abs(s.start - prev) > tolerance:
                raise AlignmentError("phones", i, f"{'gap' if s.start > prev else 'overlap'}: "
                                     f"starts at {s.start:.6f} s, previous ends at {prev:.6f} s")
            prev = s.end
        lo = self.phones[0].start if self.phones else 0.0
        hi = self.phones[-1].end if self.phones else math.inf
        prev = -math.inf
        for i, w in enumerate(self.words):
            _check_span("words", i, w.start, w.end)
            if w.start < prev - tolerance:
                raise AlignmentError("words", i, f"starts at {w.start:.6f} s, before the "
                                     f"previous word ends ({prev:.6f} s)")
            if w.start < lo - tolerance or w.end > hi + tolerance:
                raise AlignmentError("words", i, f"[{w.start:.6f}, {w.end:.6f}] s lies outside "
                                     f"the phones [{lo:.6f}, {hi:.6f}] s")
            prev = w.end
        return self

    def phone_at(self, t: float) -> Segment | None:
        """The phone covering ``t`` (s), ``[start, end)`` (the last also at its end), or None."""
        if not self.phones or t < self.phones[0].start or t > self.phones[-1].end:
            return None
        starts = [s.start for s in self.phones]
        return self.phones[max(bisect.bisect_right(starts, t) - 1, 0)]

    def phone_centres(self) -> np.ndarray:
        """Mid-times of the phones, ``(start + end) / 2``; shape ``(n_phones,)``, seconds."""
        return np.array([(s.start + s.end) / 2.0 for s in self.phones], dtype=float)


def _check_span(tier: str, i: int, start: float, end: float) -> None:
    if not (math.isfinite(start) and math.isfinite(end)):
        raise AlignmentError(tier, i, f"non-finite time ({start}, {end})")
    if start < 0:
        raise AlignmentError(tier, i, f"negative start time {start}")
    if end < start:
        raise AlignmentError(tier, i, f"start {start:.6f} s is after end {end:.6f} s")
