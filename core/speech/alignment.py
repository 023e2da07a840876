"""Phone alignments: segments of phones and words on a time axis, and their file formats.

:class:`Segment` (a phone) and :class:`Word` are shared by Festival synthesis, forced alignment
and the alignment file formats.  An :class:`Alignment` is a contiguous sequence of phone
segments on a time axis starting at 0 s, plus optional word spans.

Formats (:func:`read_alignment` / :func:`write_alignment` choose by extension)
------------------------------------------------------------------------------
``.TextGrid``  Praat, via praatio: interval tiers ``words`` and ``phones`` (``SIL`` as ``sil``,
               word gaps as empty intervals; zero-length segments cannot be stored and are
               skipped).  Tiers are found by name: ``phones``/``phone``/``phonemes``/
               ``segments`` and ``words``/``word``, also MFA's ``speaker - phones``.
``.lab``       HTK: ``start end label [score ...]``, integer times in 100 ns units; extra
               columns ignored; only the first alternative (up to ``///``); no MLFs.
``.csv``       header ``start,end,phone``, then one row per phone, seconds.
``.segs``      Festival, read only (:func:`core.festival.read_segs`); words from a sibling
               ``.words`` file.  ``.lab`` and ``.csv`` hold phones only.

Readers fill gaps (and a gap before the first phone) and empty labels with ``SIL``, snap
boundaries that differ by at most :data:`TOLERANCE`, and raise :class:`AlignmentFormatError`
(file and line) for overlaps, start > end, bad times or binary data;
:class:`core.phones.UnknownPhoneError` (path, line) for labels that do not normalise.
Writers are atomic (:func:`core.atomic.atomic_write_text`).
"""
from __future__ import annotations

import bisect
import csv
import io
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from core.atomic import atomic_write_text
from core.phones import PHONES, SILENCE, normalise

__all__ = [
    "Segment", "Word", "Alignment", "AlignmentError", "AlignmentFormatError", "TOLERANCE",
    "read_alignment", "write_alignment", "read_textgrid", "write_textgrid", "read_lab",
    "write_lab", "read_csv_alignment", "write_csv_alignment", "read_segs_alignment",
]

#: Boundary tolerance in seconds (1 ms): gaps / overlaps up to this are snapped, not errors.
TOLERANCE = 1e-3
_HTK_PER_S = 10_000_000  # HTK label times are in 100 ns units
_INT_RE = re.compile(r"^[+-]?\d+$")
_PHONE_SET = frozenset(PHONES)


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
        Phones on :data:`core.phones.PHONES`, each starting where the previous one ends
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
        :data:`core.phones.PHONES`; words do not overlap and lie within the phones' span.

        Raises
        ------
        AlignmentError
            Naming the tier, the index and the problem.
        """
        prev = None
        for i, s in enumerate(self.phones):
            _check_span("phones", i, s.start, s.end)
            if s.phone not in _PHONE_SET:
                raise AlignmentError("phones", i, f"phone {s.phone!r} is not in core.phones.PHONES")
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


# ----------------------------------------------------------------------------- helpers
def _read_text(path: Path) -> str:
    """File text; binary junk or bad encodings become AlignmentFormatError with the line."""
    data = path.read_bytes()
    utf16 = data[:2] in (b"\xff\xfe", b"\xfe\xff")  # Praat writes UTF-16 for non-ASCII text
    if b"\x00" in data and not utf16:
        line = data[:data.index(b"\x00")].count(b"\n") + 1
        raise AlignmentFormatError(path, line, "binary data (NUL byte); not a text alignment file")
    try:
        return data.decode("utf-16" if utf16 else "utf-8-sig")
    except UnicodeDecodeError as exc:
        line = None if utf16 else data[:exc.start].count(b"\n") + 1
        raise AlignmentFormatError(path, line, "not UTF-8/UTF-16 text (binary data?)") from None


def _build(path: Path, rows: Sequence[tuple[int | None, float, float, str]],
           words: Iterable[Word] = ()) -> Alignment:
    """Rows ``(line, start, end, label)`` -> validated Alignment (gaps filled with SIL)."""
    if not rows:
        raise AlignmentFormatError(path, None, "no phone segments")
    segs: list[Segment] = []
    prev = 0.0
    for line, start, end, label in rows:
        try:
            _check_span("phones", len(segs), start, end)
        except AlignmentError as exc:
            raise AlignmentFormatError(path, line, exc.problem) from None
        if start < prev - TOLERANCE:
            raise AlignmentFormatError(path, line, f"segment starting at {start:.6f} s overlaps "
                                       f"the previous one (ends at {prev:.6f} s)")
        phone = SILENCE if label == "" else normalise(label, path=path, line=line)
        if start > prev + TOLERANCE:
            segs.append(Segment(prev, start, SILENCE, ""))
        elif segs or start <= TOLERANCE:
            start = prev
        prev = max(end, start)
        segs.append(Segment(start, prev, phone, label))
    try:
        return Alignment(tuple(segs), tuple(words)).validate()
    except AlignmentError as exc:
        raise AlignmentFormatError(path, None, str(exc)) from exc


def _out_label(phone: str) -> str:
    return "sil" if phone == SILENCE else phone


# ----------------------------------------------------------------------------- TextGrid
_PHONE_TIERS = ("phones", "phone", "phonemes", "segments")
_WORD_TIERS = ("words", "word")


def write_textgrid(path: str | os.PathLike, alignment: Alignment) -> None:
    """Write a long-format Praat TextGrid with interval tiers ``words`` and ``phones``."""
    from praatio import textgrid
    from praatio.utilities import textgrid_io

    xmax = alignment.duration
    if xmax <= 0:
        raise ValueError("cannot write an empty alignment to a TextGrid")
    tiers = []
    for name, entries in (
        ("words", [(w.start, w.end, w.word) for w in alignment.words if w.end > w.start]),
        ("phones", [(s.start, s.end, _out_label(s.phone)) for s in alignment.phones
                    if s.end > s.start]),
    ):
        tier = textgrid.IntervalTier(name, entries, 0.0, xmax)  # validates order / overlap
        tiers.append({"class": tier.tierType, "name": name, "xmin": 0.0, "xmax": xmax,
                      "entries": list(tier.entries)})
    text = textgrid_io.getTextgridAsStr({"xmin": 0.0, "xmax": xmax, "tiers": tiers},
                                        "long_textgrid", True, 0.0, xmax, None)
    atomic_write_text(path, text)


def _pick_tier(path: Path, tiers: list[dict], wanted: str | None, names: tuple[str, ...],
               what: str, required: bool) -> int | None:
    found = [t["name"] for t in tiers]
    if wanted is not None:
        if wanted in found:
            return found.index(wanted)
        raise AlignmentFormatError(path, None, f"no tier named {wanted!r}; tiers are {found}")
    for name in names:
        for i, t in enumerate(tiers):
            low = t["name"].strip().lower()
            if t["class"] == "IntervalTier" and (low == name or low.endswith(" - " + name)):
                return i
    if required:
        raise AlignmentFormatError(path, None, f"no {what} tier (looked for interval tiers "
                                   f"named {list(names)}); tiers are {found}")
    return None


def _interval_lines(text: str, tier_index: int) -> list[int]:
    """1-based line numbers of the interval labels (``text = ...``) of a tier (long format)."""
    out: list[int] = []
    inside = False
    for n, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if s.startswith("item ["):
            inside = s.startswith(f"item [{tier_index + 1}]")
        elif inside and s.startswith("text ="):
            out.append(n)
    return out


def read_textgrid(path: str | os.PathLike, phone_tier: str | None = None,
                  word_tier: str | None = None) -> Alignment:
    """Read a Praat TextGrid (long, short or praatio JSON) into an :class:`Alignment`.

    ``phone_tier`` / ``word_tier`` name the tiers exactly; by default they are found by
    common names (module docstring); the word tier is optional unless named.  Praatio's
    errors become :class:`AlignmentFormatError`; unknown labels raise
    :class:`core.phones.UnknownPhoneError` (with the interval's line in long-format files).
    """
    from praatio.utilities import textgrid_io

    path = Path(path)
    text = _read_text(path)
    if "ooTextFile" not in text and not text.lstrip().startswith("{"):
        raise AlignmentFormatError(path, 1, "not a Praat TextGrid (no 'ooTextFile' header)")
    try:
        tg = textgrid_io.parseTextgridStr(text, includeEmptyIntervals=True)
        tiers = [dict(t, entries=list(t["entries"])) for t in tg["tiers"]]
    except Exception as exc:  # praatio raises many kinds on malformed input
        raise AlignmentFormatError(path, None, f"malformed TextGrid "
                                   f"({type(exc).__name__}: {exc})") from exc
    pi = _pick_tier(path, tiers, phone_tier, _PHONE_TIERS, "phone", True)
    wi = _pick_tier(path, tiers, word_tier, _WORD_TIERS, "word", word_tier is not None)
    if tiers[pi]["class"] != "IntervalTier":
        raise AlignmentFormatError(path, None, f"tier {tiers[pi]['name']!r} is not an interval tier")
    entries = tiers[pi]["entries"]
    lines = _interval_lines(text, pi)
    lines = lines if len(lines) == len(entries) else [None] * len(entries)
    try:
        rows = [(n, float(e[0]), float(e[1]), str(e[2]).strip()) for n, e in zip(lines, entries)]
        words = [] if wi is None else [Word(float(e[0]), float(e[1]), str(e[2]).strip())
                                       for e in tiers[wi]["entries"] if str(e[2]).strip()]
    except (TypeError, ValueError, IndexError) as exc:
        raise AlignmentFormatError(path, None, f"malformed interval: {exc}") from exc
    return _build(path, rows, words)


# ----------------------------------------------------------------------------- HTK, CSV, segs
def read_lab(path: str | os.PathLike) -> Alignment:
    """Read an HTK label file: ``start end label [score ...]``, integer times in 100 ns units.

    Lines with fewer than three fields (HTK needs both times), non-integer times, start >
    end, overlaps and MLFs raise :class:`AlignmentFormatError` with the line.
    """
    path = Path(path)
    rows = []
    for n, raw in enumerate(_read_text(path).splitlines(), 1):
        f = raw.split()
        if not f:
            continue
        if f[0] == "#!MLF!#":
            raise AlignmentFormatError(path, n, "HTK master label files (MLF) are not supported; "
                                       "split it into one .lab file per utterance")
        if f[0] in ("///", "."):
            break
        if len(f) < 3:
            raise AlignmentFormatError(path, n, f"expected 'start end label' (HTK needs both "
                                       f"times), got {raw.strip()!r}")
        if not (_INT_RE.match(f[0]) and _INT_RE.match(f[1])):
            raise AlignmentFormatError(path, n, f"times must be integers in 100 ns units, "
                                       f"got {f[0]!r} {f[1]!r}")
        rows.append((n, int(f[0]) / _HTK_PER_S, int(f[1]) / _HTK_PER_S, f[2]))
    return _build(path, rows)


def write_lab(path: str | os.PathLike, alignment: Alignment) -> None:
    """Write the phones as an HTK label file (times rounded to 100 ns; words are not kept)."""
    atomic_write_text(path, "".join(
        f"{round(s.start * _HTK_PER_S)} {round(s.end * _HTK_PER_S)} {_out_label(s.phone)}\n"
        for s in alignment.phones))


def read_csv_alignment(path: str | os.PathLike) -> Alignment:
    """Read a ``start,end,phone`` header, then rows in seconds; extra columns are ignored."""
    path = Path(path)
    reader = csv.reader(io.StringIO(_read_text(path), newline=""))
    rows: list = []
    header = False
    for rec in reader:
        n, joined = reader.line_num, ",".join(rec)
        if not joined.strip(", \t"):
            continue
        if not header:
            if [c.strip().lower() for c in rec[:3]] != ["start", "end", "phone"]:
                raise AlignmentFormatError(path, n, f"expected the header 'start,end,phone', "
                                           f"got {joined!r}")
            header = True
            continue
        try:
            rows.append((n, float(rec[0]), float(rec[1]), rec[2].strip()))
        except (ValueError, IndexError):
            raise AlignmentFormatError(path, n, f"expected 'start,end,phone' with times in "
                                       f"seconds, got {joined!r}") from None
    if not header:
        raise AlignmentFormatError(path, None, "empty file (no 'start,end,phone' header)")
    return _build(path, rows)


def write_csv_alignment(path: str | os.PathLike, alignment: Alignment) -> None:
    """Write the phones as CSV ``start,end,phone`` (seconds to 100 ns; words are not kept)."""
    atomic_write_text(path, "start,end,phone\n" + "".join(
        f"{s.start:.7f},{s.end:.7f},{s.phone}\n" for s in alignment.phones))


def read_segs_alignment(path: str | os.PathLike) -> Alignment:
    """Read a Festival ``.segs`` file (and a sibling ``.words`` file, if present)."""
    from core.festival import SegsFormatError, read_segs, read_words  # festival imports us

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such .segs file: {path}")
    try:
        segs = read_segs(path)
        wpath = path.with_suffix(".words")
        words = read_words(wpath) if wpath.is_file() else []
    except SegsFormatError as exc:
        where = exc.path if exc.line is None else f"{exc.path}, line {exc.line}"
        problem = str(exc).replace(f"malformed .segs file {where}: ", "", 1)
        raise AlignmentFormatError(exc.path, exc.line, problem) from exc
    return _build(path, [(None, g.start, g.end, g.label) for g in segs], words)


# ----------------------------------------------------------------------------- dispatch
_READERS = {".textgrid": read_textgrid, ".lab": read_lab, ".csv": read_csv_alignment,
            ".segs": read_segs_alignment}
_WRITERS = {".textgrid": write_textgrid, ".lab": write_lab, ".csv": write_csv_alignment}


def _by_suffix(path: str | os.PathLike, table: dict):
    ext = Path(path).suffix.lower()
    if ext not in table:
        raise AlignmentFormatError(path, None, f"unknown alignment file extension {ext!r}; "
                                   f"expected one of {sorted(table)}")
    return table[ext]


def read_alignment(path: str | os.PathLike) -> Alignment:
    """Read a .TextGrid, .lab, .csv or .segs file, choosing the format by extension."""
    return _by_suffix(path, _READERS)(path)


def write_alignment(path: str | os.PathLike, alignment: Alignment) -> None:
    """Write ``alignment`` as .TextGrid, .lab or .csv, by ``path``'s extension (atomically)."""
    _by_suffix(path, _WRITERS)(path, alignment)
