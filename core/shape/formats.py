"""Landmark file formats: iBUG ``.pts``, menpo / landmarker.io LJSON and CSV.

In memory a landmark set is always ``points : (n_points, 2) float64``, x (column)
then y (row), in 0-based pixels; a missing point is NaN in both coordinates.
A malformed file raises :class:`LandmarkFormatError` naming the file (and the line
where meaningful); bad in-memory arguments raise plain ``ValueError``.
Every save goes through :func:`core.media.atomic_write_text` (atomic replace).
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.media.atomic import atomic_write_text

__all__ = ["LANDMARK_EXTENSIONS", "LandmarkFormatError", "LandmarkGroup", "check_point_count",
           "read_csv", "read_landmarks", "read_ljson", "read_pts",
           "write_csv", "write_landmarks", "write_ljson", "write_pts"]

#: Extensions understood by :func:`read_landmarks` / :func:`write_landmarks`.
LANDMARK_EXTENSIONS: tuple[str, ...] = (".pts", ".ljson", ".json", ".csv")

_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_NEWLINE = re.compile(r"\r\n|\r|\n")
PathLike = str | os.PathLike


class LandmarkFormatError(ValueError):
    """A landmark file (or set) is malformed: ``path`` (str or None), ``line`` (1-based int,
    or None when no single line is to blame) and ``problem`` (str)."""

    def __init__(self, path: PathLike | None, line: int | None, problem: str):
        super().__init__(path, line, problem)
        self.path = None if path is None else os.fspath(path)
        self.line, self.problem = line, problem

    def __str__(self) -> str:
        where = [] if self.path is None else [str(self.path)]
        where += [] if self.line is None else [f"line {self.line}"]
        return f"{', '.join(where)}: {self.problem}" if where else self.problem


@dataclass(frozen=True, eq=False)
class LandmarkGroup:
    """One named landmark group (an LJSON group); arrays are copied and made read-only.

    Parameters
    ----------
    points : (n_points, 2) float, x then y, 0-based pixels; NaN rows are missing points.
    connectivity : (n_edges, 2) int, pairs of indices into ``points`` (default: none).
    labels : dict[str, (k,) int], label -> indices into ``points``, insertion order kept
        (a boolean mask of length n_points is accepted and converted to indices).
    """

    points: np.ndarray
    connectivity: np.ndarray = field(default_factory=lambda: np.empty((0, 2), np.int64))
    labels: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self):
        pts = _as_points(self.points)
        n = len(pts)
        conn = np.asarray(self.connectivity)
        if conn.size and (conn.ndim != 2 or conn.shape[1] != 2):
            raise ValueError(f"connectivity must have shape (n_edges, 2), got {conn.shape}")
        edges = _as_indices(conn, n, "connectivity").reshape(-1, 2)
        labels = {}
        for name, idx in dict(self.labels).items():
            arr = np.asarray(idx)
            if arr.dtype == bool and arr.shape == (n,):
                arr = np.flatnonzero(arr)
            labels[str(name)] = _as_indices(arr, n, f"label {name!r}").reshape(-1)
        for arr in (pts, edges, *labels.values()):
            arr.flags.writeable = False
        for name, value in (("points", pts), ("connectivity", edges), ("labels", labels)):
            object.__setattr__(self, name, value)


def check_point_count(points, expected: int, path: PathLike | None = None,
                      scheme: str | None = None) -> None:
    """Raise LandmarkFormatError unless ``points`` ((n_points, 2) array-like) has ``expected``
    rows, e.g. ``faces/img01.pts: landmark set has 66 points, the scheme 'ibug68' expects 68``;
    ``path`` and ``scheme`` (e.g. ``"ibug68"``) only feed the message."""
    n = int(np.shape(points)[0]) if np.ndim(points) else 0
    if n != expected:
        want = f"the scheme {scheme!r} expects {expected}" if scheme else f"expected {expected}"
        raise LandmarkFormatError(path, None, f"landmark set has {n} points, {want}")


# --------------------------------------------------------------------------- helpers
def _refuse(bad: bool, path, line: int | None, problem: str) -> None:
    if bad:
        raise LandmarkFormatError(path, line, problem)


def _as_points(points, name: str = "points") -> np.ndarray:
    """Copy to (n, 2) float64; refuse inf; a row with any NaN becomes all-NaN."""
    try:
        arr = np.array(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an (n, 2) array of numbers: {exc}") from exc
    arr = arr.reshape(0, 2) if arr.size == 0 else arr
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (n, 2), got {arr.shape}")
    bad = np.flatnonzero(np.isinf(arr).any(axis=1))
    if bad.size:
        raise ValueError(f"{name} are infinite at point indices {_list_indices(bad)}")
    arr[np.isnan(arr).any(axis=1)] = np.nan
    return arr


def _as_indices(values, n: int, name: str) -> np.ndarray:
    arr = np.asarray(values)
    if arr.size == 0:
        return np.empty(arr.shape, np.int64)
    if not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name} must hold integer point indices, got dtype {arr.dtype}")
    if arr.min() < 0 or arr.max() >= n:
        raise ValueError(f"{name} has point indices outside 0..{n - 1}")
    return arr.astype(np.int64)


def _list_indices(idx) -> str:
    shown = ", ".join(str(int(i)) for i in idx[:20])
    return shown + (f", ... ({len(idx)} in all)" if len(idx) > 20 else "")


_num = float.__repr__  # shortest decimal text that reads back to exactly the same float


def _parse_number(token: str) -> float | None:
    """Strict decimal (no 'nan', 'inf', '1_0'); None unless a finite number."""
    value = float(token) if _NUMBER.fullmatch(token) else math.inf
    return value if math.isfinite(value) else None


def _read_text(path: PathLike) -> str:
    """Read UTF-8 text (a BOM is dropped), refusing unreadable, binary and empty files."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise LandmarkFormatError(path, None, f"cannot read file: {exc.strerror or exc}") from exc
    if b"\x00" in data:
        line = data[:data.index(b"\x00")].count(b"\n") + 1
        raise LandmarkFormatError(path, line, "contains NUL bytes: a binary file, not landmarks")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise LandmarkFormatError(path, line, "not UTF-8 text (binary data?)") from exc
    _refuse(not text.strip(), path, None, "file is empty")
    return text


# --------------------------------------------------------------------------- iBUG .pts
def read_pts(path: PathLike) -> np.ndarray:
    """Read iBUG ``.pts`` (``version: 1``, ``n_points: N``, ``{``, N lines ``x y``, ``}``).

    Tolerates any whitespace, CRLF/CR, blank lines, a BOM, no final newline; other
    ``key: value`` header lines are ignored. Returns ``points : (n_points, 2) float64``,
    x then y, 0-based pixels (the file is 1-based: 1 is subtracted).
    """
    n_points = n_line = None
    points, state, last = [], "header", 0
    for number, raw in enumerate(_NEWLINE.split(_read_text(path)), start=1):
        text = raw.strip()
        if not text:
            continue
        _refuse(state == "done", path, number, f"unexpected content after '}}': {text!r}")
        last = number
        parts = text.split()
        if state == "body":
            if text == "}":
                state = "done"
                continue
            xy = [_parse_number(p) for p in parts]
            _refuse(len(parts) != 2 or None in xy, path, number, f"expected two numbers 'x y', got {text!r}")
            points.append((xy[0] - 1.0, xy[1] - 1.0))
        elif text == "{":
            _refuse(n_points is None, path, number, "missing header: no 'n_points:' line before '{'")
            state = "body"
        else:
            key, sep, value = (s.strip() for s in text.partition(":"))
            point_like = len(parts) == 2 and None not in map(_parse_number, parts) and n_points is not None
            _refuse(not sep, path, number, "missing '{' before the first point" if point_like
                    else f"expected a header line 'key: value' or '{{', got {text!r}")
            if key.lower() == "n_points":
                _refuse(n_points is not None, path, number, f"duplicate n_points (first on line {n_line})")
                _refuse(not re.fullmatch(r"\d+", value), path, number,
                        f"n_points must be a non-negative integer, got {value!r}")
                n_points, n_line = int(value), number
    _refuse(state == "header", path, None,
            "missing '{'" if n_points is not None else "missing header: no 'n_points:' line")
    _refuse(state == "body", path, last, "missing closing '}'")
    _refuse(len(points) != n_points, path, n_line,
            f"n_points says {n_points} but the file lists {len(points)} points")
    return np.array(points, dtype=np.float64).reshape(-1, 2)


def write_pts(path: PathLike, points) -> None:
    """Write ``points : (n_points, 2) float`` (x then y, 0-based pixels) as iBUG ``.pts``.

    1 is added (1-based on disk); numbers use shortest exact round-trip form. Raises
    ``ValueError`` naming the indices if any point is NaN (``.pts`` cannot say "missing").
    """
    pts = _as_points(points)
    missing = np.flatnonzero(np.isnan(pts[:, 0]))
    if missing.size:
        raise ValueError(f"cannot write {os.fspath(path)}: .pts has no missing-point value, "
                         f"but point indices {_list_indices(missing)} are missing (NaN)")
    body = "".join(f"{_num(x + 1.0)} {_num(y + 1.0)}\n" for x, y in pts)
    atomic_write_text(path, f"version: 1\nn_points: {len(pts)}\n{{\n{body}}}\n")


# --------------------------------------------------------------------------- LJSON
def _short(value) -> str:
    text = "an object" if isinstance(value, dict) else json.dumps(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _is_real(v) -> bool:  # a finite JSON number (int/float comparison is exact, even for huge ints)
    return not isinstance(v, bool) and isinstance(v, (int, float)) and abs(v) <= sys.float_info.max


@dataclass
class _LJSON:
    """Validating walker over a decoded LJSON document; messages name a JSON path."""

    path: PathLike

    def check(self, ok, where: str, problem: str):
        _refuse(not ok, self.path, None, f"{where}: {problem}" if where else problem)

    def get(self, obj, key, where, kind, what):
        self.check(isinstance(obj, dict), where, f"expected a JSON object, got {_short(obj)}")
        self.check(key in obj, where, f"missing key {key!r}")
        self.check(isinstance(obj[key], kind), f"{where}.{key}".lstrip("."),
                   f"expected {what}, got {_short(obj[key])}")
        return obj[key]

    def points(self, items, where, v1=False) -> np.ndarray:
        """[[y, x] | [null, null] | null, ...] -> (n, 2) x, y; NaN for missing."""
        out = np.full((len(items), 2), np.nan)
        for k, item in enumerate(items):
            w = f"{where}[{k}]"
            if v1:
                item, w = self.get(item, "point", w, (list, type(None)), "[y, x]"), w + ".point"
            if item is None or item == [None, None]:
                continue
            ok = isinstance(item, list) and len(item) == 2 and all(map(_is_real, item))
            self.check(ok, w, f"expected a point pair [y, x] of finite numbers, or null, got {_short(item)}")
            out[k] = item[1], item[0]
        return out

    def indices(self, values, n, where, pair=False) -> list[int]:
        want = "a pair of point indices [a, b]" if pair else "a list of point indices"
        self.check(isinstance(values, list) and (len(values) == 2 or not pair), where,
                   f"expected {want}, got {_short(values)}")
        for v in values:
            self.check(not isinstance(v, bool) and isinstance(v, int), where,
                       f"point index must be an integer, got {_short(v)}")
            self.check(0 <= v < n, where, f"point index {v} out of range for {n} points")
        return values

    def edges(self, conn, n, where) -> np.ndarray:
        self.check(isinstance(conn, (list, type(None))), where,
                   f"expected a list of pairs, got {_short(conn)}")
        rows = [self.indices(e, n, f"{where}[{k}]", pair=True) for k, e in enumerate(conn or [])]
        return np.array(rows, dtype=np.int64).reshape(-1, 2)

    def labels(self, labels, n, where) -> dict[str, np.ndarray]:
        self.check(isinstance(labels, (list, type(None))), where, f"expected a list, got {_short(labels)}")
        out: dict[str, np.ndarray] = {}
        for k, lab in enumerate(labels or []):
            w = f"{where}[{k}]"
            name, mask = self.get(lab, "label", w, str, "a string"), self.get(lab, "mask", w, list, "a list")
            self.check(name not in out, w, f"duplicate label {name!r}")
            out[name] = np.array(self.indices(mask, n, f"{w}.mask"), dtype=np.int64)
        return out

    def group(self, g, where) -> LandmarkGroup:
        """A v2 document or a v3 group: {"landmarks": {"points", "connectivity"}, "labels"}."""
        w = f"{where}.landmarks".lstrip(".")
        lms = self.get(g, "landmarks", where, dict, "a JSON object")
        pts = self.points(self.get(lms, "points", w, list, "a list"), f"{w}.points")
        edges = self.edges(lms.get("connectivity"), len(pts), f"{w}.connectivity")
        labels = self.labels(g.get("labels"), len(pts), f"{where}.labels".lstrip("."))
        return LandmarkGroup(pts, edges, labels)

    def v1(self, doc) -> dict[str, LandmarkGroup]:
        """Flatten v1 groups into one group "LJSON" labelled by the v1 group labels (as menpo)."""
        chunks, edges, labels, offset = [np.empty((0, 2))], [np.empty((0, 2), np.int64)], {}, 0
        for k, g in enumerate(self.get(doc, "groups", "", list, "a list")):
            w = f"groups[{k}]"
            name = self.get(g, "label", w, str, "a string")
            self.check(name not in labels, w, f"duplicate label {name!r}")
            pts = self.points(self.get(g, "landmarks", w, list, "a list"), f"{w}.landmarks", v1=True)
            edges.append(self.edges(g.get("connectivity"), len(pts), f"{w}.connectivity") + offset)
            labels[name] = np.arange(offset, offset + len(pts))
            chunks.append(pts)
            offset += len(pts)
        return {"LJSON": LandmarkGroup(np.vstack(chunks), np.vstack(edges), labels)}


def _reject_constant(name: str):
    raise ValueError(f"{name} is not valid JSON")


def read_ljson(path: PathLike) -> dict[str, LandmarkGroup]:
    """Read a menpo / landmarker.io LJSON file, version 1, 2 or 3.

    Points on disk are ``[y, x]``; ``null`` or ``[null, null]`` is a missing point. v1
    groups are flattened into one group ``"LJSON"`` whose labels are the v1 group labels
    (connectivity offset accordingly, as menpo does); v2 gives one group ``"LJSON"``; v3
    gives its named groups in file order. No ``"version"`` but a ``"groups"`` list = v1.
    Returns ``dict[str, LandmarkGroup]`` (points (n_points, 2) x then y, 0-based pixels).
    """
    text = _read_text(path)
    try:
        doc = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise LandmarkFormatError(path, exc.lineno, f"invalid JSON: {exc.msg} (column {exc.colno})") from exc
    except (ValueError, RecursionError) as exc:
        raise LandmarkFormatError(path, None, f"invalid JSON: {exc}") from exc
    walk = _LJSON(path)
    walk.check(isinstance(doc, dict), "", f"expected a JSON object at the top level, got {_short(doc)}")
    walk.check("version" in doc or isinstance(doc.get("groups"), list), "", "missing key 'version'")
    version = doc.get("version", 1)
    walk.check(type(version) is int and version in (1, 2, 3), "version",
               f"unknown LJSON version {_short(version)}; expected 1, 2 or 3")
    if version == 1:
        return walk.v1(doc)
    if version == 2:
        return {"LJSON": walk.group(doc, "")}
    groups = walk.get(doc, "groups", "", dict, "a JSON object")
    return {name: walk.group(g, f"groups[{name!r}]") for name, g in groups.items()}


def _block(rows: list[str], indent: int) -> str:
    pad = " " * indent
    return "[" + "".join(f"\n{pad}  {r}," for r in rows).rstrip(",") + (f"\n{pad}]" if rows else "]")


def write_ljson(path: PathLike, groups) -> None:
    """Write LJSON v3, one ``[y, x]`` per line, missing (NaN) points as ``[null, null]``.

    ``groups`` is a dict[str, LandmarkGroup or (n_points, 2) array], or one (n_points, 2)
    array (x then y, 0-based pixels), which becomes group ``"LJSON"``.
    """
    groups = groups if isinstance(groups, Mapping) else {"LJSON": groups}
    parts = []
    for name, g in groups.items():
        if not isinstance(name, str):
            raise ValueError(f"LJSON group names must be strings, got {name!r}")
        g = g if isinstance(g, LandmarkGroup) else LandmarkGroup(g)
        pts = ["[null, null]" if np.isnan(x) else json.dumps([float(y), float(x)]) for x, y in g.points]
        conn = [json.dumps([int(a), int(b)]) for a, b in g.connectivity]
        labels = [json.dumps({"label": k, "mask": [int(i) for i in v]}) for k, v in g.labels.items()]
        parts.append(f'    {json.dumps(name)}: {{\n      "landmarks": {{\n'
                     f'        "points": {_block(pts, 8)},\n        "connectivity": {_block(conn, 8)}\n'
                     f'      }},\n      "labels": {_block(labels, 6)}\n    }}')
    body = "{\n" + ",\n".join(parts) + "\n  }" if parts else "{}"
    atomic_write_text(path, f'{{\n  "version": 3,\n  "groups": {body}\n}}\n')


# --------------------------------------------------------------------------- CSV
_CSV_HEADER = ["index", "name", "x", "y"]


def read_csv(path: PathLike) -> np.ndarray:
    """Read CSV: header ``index,name,x,y`` (indices 0, 1, ... in order, name may be empty),
    or two columns ``x,y`` with or without that header; both cells empty = missing point.
    Returns ``points : (n_points, 2) float64``, x then y, 0-based pixels, NaN = missing.
    """
    reader = csv.reader(io.StringIO(_read_text(path), newline=""), strict=True)
    rows = []
    try:
        for row in reader:
            cells = [c.strip() for c in row]
            if cells not in ([], [""]):
                rows.append((reader.line_num, cells))
    except csv.Error as exc:
        raise LandmarkFormatError(path, reader.line_num, f"bad CSV: {exc}") from exc
    first_line, first = rows[0]  # _read_text refused empty files
    header = [c.lower() for c in first]
    if header in (_CSV_HEADER, ["x", "y"]):
        rows = rows[1:]
    elif len(first) != 2:
        raise LandmarkFormatError(path, first_line, "expected a header 'index,name,x,y' or two "
                                                    f"columns 'x,y', got {','.join(first)!r}")
    n_cols = 4 if header == _CSV_HEADER else 2
    out = np.full((len(rows), 2), np.nan)
    for k, (line, cells) in enumerate(rows):
        _refuse(len(cells) != n_cols, path, line,
                f"expected {n_cols} columns '{','.join(_CSV_HEADER[-n_cols:])}', got {len(cells)}")
        _refuse(n_cols == 4 and cells[0] != str(k), path, line, f"expected index {k}, got {cells[0]!r}")
        if cells[-2:] == ["", ""]:
            continue
        _refuse("" in cells[-2:], path, line, "x and y must both be empty (missing point) or both numbers")
        for axis, cell in enumerate(cells[-2:]):
            value = _parse_number(cell)
            _refuse(value is None, path, line, f"{'xy'[axis]} is not a finite number: {cell!r}")
            out[k, axis] = value
    return out


def write_csv(path: PathLike, points, names: Sequence[str] | None = None) -> None:
    """Write ``index,name,x,y`` CSV from ``points : (n_points, 2) float`` (x then y, 0-based
    pixels; NaN rows get empty x, y) and optional ``names`` (n_points strings)."""
    pts = _as_points(points)
    names = [""] * len(pts) if names is None else [str(s) for s in names]
    if len(names) != len(pts):
        raise ValueError(f"got {len(names)} names for {len(pts)} points")
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(_CSV_HEADER)
    for k, ((x, y), name) in enumerate(zip(pts, names)):
        writer.writerow([k, name, *(["", ""] if np.isnan(x) else [_num(x), _num(y)])])
    atomic_write_text(path, buf.getvalue())


# --------------------------------------------------------------------------- dispatch
def _extension(path: PathLike) -> str:
    ext = Path(path).suffix.lower()
    _refuse(ext not in LANDMARK_EXTENSIONS, path, None,
            f"unknown landmark file extension {ext or '(none)'!r}; expected {', '.join(LANDMARK_EXTENSIONS)}")
    return ext


def read_landmarks(path: PathLike, group: str | None = None) -> np.ndarray:
    """Read a ``.pts``, ``.ljson`` / ``.json`` or ``.csv`` file, chosen by extension.

    ``group`` picks an LJSON group (default: the first). Returns ``points : (n_points, 2)
    float64`` (a writable copy), x then y, 0-based pixels, NaN = missing.
    """
    ext = _extension(path)
    if ext in (".ljson", ".json"):
        groups = read_ljson(path)
        _refuse(not groups, path, None, "contains no landmark groups")
        group = next(iter(groups)) if group is None else group
        _refuse(group not in groups, path, None,
                f"has no landmark group {group!r} (it has {', '.join(map(repr, groups))})")
        return np.array(groups[group].points)
    if group is not None:
        raise ValueError(f"group= only applies to LJSON files, not {os.fspath(path)}")
    return read_pts(path) if ext == ".pts" else read_csv(path)


def write_landmarks(path: PathLike, points) -> None:
    """Write ``points`` ((n_points, 2) x then y, 0-based pixels) in the format named by the
    extension; for LJSON ``points`` may also be a dict of :class:`LandmarkGroup`."""
    ext = _extension(path)
    writer = {".pts": write_pts, ".csv": write_csv}.get(ext, write_ljson)
    writer(path, points)
