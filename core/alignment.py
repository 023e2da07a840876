"""Phone alignments: segments of phones and words on a time axis.

:class:`Segment` (a phone) and :class:`Word` are shared by Festival synthesis, forced alignment
and the alignment file formats.
"""
from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Segment", "Word"]


@dataclass(frozen=True)
class Segment:
    """One phone with its time span.

    Attributes
    ----------
    start, end : float
        Seconds from the start of the utterance; ``start <= end``.
    phone : str
        The phone normalised onto :data:`core.phones.PHONES`.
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
