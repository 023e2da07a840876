"""Alignment files: phone and word alignments read from and written to disk.

The in-memory types (:class:`~core.speech.alignment.Segment`, ``Word``, ``Alignment``) are in
:mod:`core.speech.alignment`; this module reads and writes them.

Formats (:func:`read_alignment` / :func:`write_alignment` choose by extension)
------------------------------------------------------------------------------
``.TextGrid``  Praat, via praatio: interval tiers ``words`` and ``phones`` (``SIL`` as ``sil``,
               word gaps as empty intervals; zero-length segments cannot be stored and are
               skipped).  Tiers are found by name: ``phones``/``phone``/``phonemes``/
               ``segments`` and ``words``/``word``, also MFA's ``speaker - phones``.
``.lab``       HTK: ``start end label [score ...]``, integer times in 100 ns units; extra
               columns ignored; only the first alternative (up to ``///``); no MLFs.
``.csv``       header ``start,end,phone``, then one row per phone, seconds.
``.segs``      Festival, read only (:func:`read_segs`); words from a sibling
               ``.words`` file.  ``.lab`` and ``.csv`` hold phones only.
``.align``     GRID corpus, read only, words only (:func:`read_grid_align`): their phones
               come from forced alignment within the word spans
               (:func:`core.speech.word_spans.align_within_words`).

Readers fill gaps (and a gap before the first phone) and empty labels with ``SIL``, snap
boundaries that differ by at most :data:`TOLERANCE`, and raise :class:`AlignmentFormatError`
(file and line) for overlaps, start > end, bad times or binary data;
:class:`core.speech.UnknownPhoneError` (path, line) for labels that do not normalise.
Writers are atomic (:func:`core.media.atomic_write_text`).
"""
from __future__ import annotations

import csv
import io
import os
import re
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from core.media.atomic import atomic_write_text
from core.speech.alignment import (TOLERANCE, Alignment, AlignmentError, AlignmentFormatError,
                                   Segment, Word, _check_span)
from core.speech.phones import SILENCE, normalise

_HTK_PER_S = 10_000_000  # HTK label times are in 100 ns units
_INT_RE = re.compile(r"^[+-]?\d+$")

__all__ = [
    "read_alignment", "write_alignment", "read_textgrid", "write_textgrid", "read_lab",
    "write_lab", "read_csv_alignment", "write_csv_alignment", "read_segs_alignment",
    "read_segs", "read_words", "SegsFormatError", "read_grid_align",
]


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
    :class:`core.speech.UnknownPhoneError` (with the interval's line in long-format files).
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


# ----------------------------------------------------------------------------- HTK, CSV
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


# ----------------------------------------------------------------------------- Festival .segs
class SegsFormatError(ValueError):
    """A malformed Festival ``.segs`` file; ``path`` and ``line`` say where."""

    def __init__(self, path: str | os.PathLike, line: int | None, problem: str) -> None:
        self.path = os.fspath(path)
        self.line = line
        where = f"{self.path}, line {line}" if line is not None else self.path
        super().__init__(f"malformed .segs file {where}: {problem}")


def read_words(path: str | os.PathLike) -> list[Word]:
    """Word timings written by :func:`core.speech.festival.synthesize_many`: ``start end word`` per line (seconds)."""
    words = []
    for n, line in enumerate(Path(path).read_text(encoding="utf-8").splitlines(), 1):
        parts = line.split(None, 2)
        if not parts:
            continue
        try:
            words.append(Word(float(parts[0]), float(parts[1]), parts[2].strip()))
        except (ValueError, IndexError):
            raise SegsFormatError(path, n, f"expected 'start end word', got {line!r}") from None
    return words


def read_segs(path: str | os.PathLike) -> list[Segment]:
    """Parse a Festival ``.segs`` file (header up to a ``#`` line, then ``end_time 100 phone``).

    Returns
    -------
    list of Segment
        Times exactly as in the file (each segment starts where the previous one ended, the
        first at 0); phones normalised, raw labels kept in ``label``.

    Raises
    ------
    SegsFormatError
        No ``#`` line, not three fields, a bad number or a decreasing time (names file, line).
    core.speech.phones.UnknownPhoneError
        A label that does not normalise (``path`` and ``line`` set).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise SegsFormatError(path, None, f"cannot read it: {exc}") from exc
    lines = text.splitlines()
    try:
        body_start = next(i for i, ln in enumerate(lines) if ln.strip() == "#") + 1
    except StopIteration:
        raise SegsFormatError(path, None, "no header terminator line '#'") from None
    segments: list[Segment] = []
    prev_end = 0.0
    for lineno, raw in enumerate(lines[body_start:], start=body_start + 1):
        if not raw.strip():
            continue
        fields = raw.split()
        if len(fields) != 3:
            raise SegsFormatError(path, lineno,
                                  f"expected 'end_time 100 phone', got {raw.strip()!r}")
        try:
            end = float(fields[0])
            int(fields[1])
        except ValueError:
            raise SegsFormatError(path, lineno, f"bad number in {raw.strip()!r}") from None
        if not np.isfinite(end) or end < prev_end:
            raise SegsFormatError(path, lineno,
                                  f"end time {fields[0]} is before the previous end {prev_end}")
        phone = normalise(fields[2], path=path, line=lineno)
        segments.append(Segment(prev_end, end, phone, fields[2]))
        prev_end = end
    return segments


def read_segs_alignment(path: str | os.PathLike) -> Alignment:
    """Read a Festival ``.segs`` file (and a sibling ``.words`` file, if present)."""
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


# ----------------------------------------------------------------------------- GRID .align
_GRID_PER_S = 25000  # GRID .align times are in 1/25000 s (1000 units = one 25 fps frame)
_GRID_PAUSES = frozenset({"sil", "sp"})


def read_grid_align(path: str | os.PathLike) -> tuple[list[Word], float]:
    """A GRID corpus ``.align`` file: ``start end word`` per line in 1/25000 s (CRLF line ends
    as distributed); ``sil`` and ``sp`` mark silence and short pauses.

    Returns
    -------
    words : list of Word
        The spoken words (pauses dropped), seconds, in file order.
    end : float
        The end of the last interval, seconds (the span the file covers).

    Raises
    ------
    AlignmentFormatError
        Not three fields, a bad time, start > end, overlapping or unordered intervals, or no
        word at all (names file and line).
    """
    path = Path(path)
    words: list[Word] = []
    prev = 0
    for n, line in enumerate(_read_text(path).splitlines(), 1):
        f = line.split()
        if not f:
            continue
        if len(f) != 3 or not (_INT_RE.match(f[0]) and _INT_RE.match(f[1])):
            raise AlignmentFormatError(path, n, f"expected 'start end word' with integer times "
                                       f"in 1/25000 s, got {line.strip()!r}")
        start, end = int(f[0]), int(f[1])
        if start > end:
            raise AlignmentFormatError(path, n, f"start {start} is after end {end}")
        if start < prev:
            raise AlignmentFormatError(path, n, f"interval starting at {start} overlaps the "
                                       f"previous one (ends at {prev})")
        prev = end
        if f[2].lower() not in _GRID_PAUSES:
            words.append(Word(start / _GRID_PER_S, end / _GRID_PER_S, f[2].lower()))
    if not words:
        raise AlignmentFormatError(path, None, "no words (only silence)")
    return words, prev / _GRID_PER_S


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
