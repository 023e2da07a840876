"""The project store: a folder holding ``project.sqlite`` and ``arrays/``.

``project.sqlite`` (SQLite, WAL journal, foreign keys on) holds media, landmarks, alignments,
models, tracks and codebooks; ``arrays/<sha256>.npz`` holds large arrays named by the SHA-256
of their content (:func:`arrays_hash`), written atomically, stored once. Media paths are kept
relative to the project folder when inside it, else absolute.

Durability: every public write is one transaction, committed before the call returns.
``synchronous=FULL``: in WAL mode each commit fsyncs the log, so a killed process *or* a power
cut loses at most the edit in flight (``NORMAL`` survives a killed process but may roll back
the last commits on power loss). The price is one fsync per commit (0.1-10 ms, by disk); bulk
writes batch :data:`CHUNK` rows per transaction.

Threads and processes: a :class:`Project` belongs to the thread that opened it (sqlite3
enforces this). A worker opens its own: ``Project.open(directory)`` in the worker process, or
``project.reopen()`` called *from* the worker thread. WAL lets readers run beside one writer;
writers wait up to :data:`BUSY_TIMEOUT_S` for each other.

Schema: version :data:`SCHEMA_VERSION` in table ``meta``; ``MIGRATIONS[n]`` upgrades version n
to n + 1, all pending ones applied in one transaction on open; version 0 is the bare ``meta``
table :meth:`Project.create` starts from, so every new project runs the migrations. Landmark
kinds: ``user`` (provenance ``manual`` / ``corrected`` / ``accepted``: a proposal accepted as
it is), ``predicted`` (``predicted``: tracking), ``detected`` (``detected``: automatic
proposals, until the user accepts or corrects them) and ``truth`` (``ground_truth``: the
synthetic sample's truth, never shown as a user annotation);
``points`` (n, 2) little-endian float64 x, y in 0-based pixels, NaN = unplaced; ``flags``
(n,) uint8, :data:`OCCLUDED` | :data:`FIXED`. Times (``added``, ``updated``, ``created``) are
Unix seconds. Media, arrays, models, tracks, codebooks, alignments and the sample importer are
in :mod:`core.store.content` (mixed into :class:`Project`).
"""
from __future__ import annotations

import contextlib
import os
import sqlite3
import time
from collections import OrderedDict
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import numpy as np

from core.store.content import ProjectContent
from core.store.faces import FaceStore
from core.store.viewing_tests import ViewingTestStore
from core.store.records import Media, StoreError

__all__ = ["Project", "LandmarkSet", "FORMAT", "SCHEMA_VERSION", "MIGRATIONS", "OCCLUDED", "FIXED",
           "DB_NAME", "ARRAYS_DIR", "KINDS", "PROVENANCE_KIND", "BUSY_TIMEOUT_S", "CHUNK"]

SCHEMA_VERSION = 3
DB_NAME, ARRAYS_DIR = "project.sqlite", "arrays"
FORMAT = "talking-face-workbench project"
OCCLUDED, FIXED = 1, 2
KINDS = ("user", "predicted", "truth", "detected")
PROVENANCE_KIND = {"manual": "user", "corrected": "user", "accepted": "user",
                   "predicted": "predicted", "ground_truth": "truth", "detected": "detected"}
BUSY_TIMEOUT_S = 10.0
CHUNK = 2000  # rows per transaction in bulk landmark writes
_LM_COLS = "media_id, frame, kind, provenance, scheme, n_points, points, flags, updated, source"


# ------------------------------------------------------------------------------- rows
@dataclass(frozen=True, eq=False)
class LandmarkSet:
    """Landmarks of one frame: ``points`` (n, 2) float64 x, y pixels (NaN rows unplaced),
    ``flags`` (n,) uint8 bitmask (OCCLUDED=1, FIXED=2), ``updated`` Unix seconds."""

    points: np.ndarray
    flags: np.ndarray
    provenance: str
    scheme: str
    updated: float
    kind: str = "user"
    source: str = ""
    media_id: int = -1
    frame: int = -1


# ----------------------------------------------------------------------- schema, migrations
_V1 = """
CREATE TABLE media (id INTEGER PRIMARY KEY AUTOINCREMENT, name TEXT NOT NULL UNIQUE,
  kind TEXT NOT NULL CHECK (kind IN ('video', 'images')), path TEXT NOT NULL,
  n_frames INTEGER NOT NULL CHECK (n_frames >= 0), fps REAL, width INTEGER, height INTEGER,
  added REAL NOT NULL, attributes TEXT NOT NULL DEFAULT '{}');
CREATE TABLE image_files (media_id INTEGER NOT NULL REFERENCES media(id) ON DELETE CASCADE,
  frame INTEGER NOT NULL CHECK (frame >= 0), file TEXT NOT NULL,
  PRIMARY KEY (media_id, frame)) WITHOUT ROWID;
CREATE TABLE landmarks (id INTEGER PRIMARY KEY,
  media_id INTEGER NOT NULL REFERENCES media(id) ON DELETE CASCADE,
  frame INTEGER NOT NULL CHECK (frame >= 0),
  kind TEXT NOT NULL CHECK (kind IN ('user', 'predicted', 'truth')),
  provenance TEXT NOT NULL CHECK ((kind = 'user' AND provenance IN ('manual', 'corrected'))
    OR (kind = 'predicted' AND provenance = 'predicted')
    OR (kind = 'truth' AND provenance = 'ground_truth')),
  scheme TEXT NOT NULL, n_points INTEGER NOT NULL CHECK (n_points > 0),
  points BLOB NOT NULL CHECK (length(points) = 16 * n_points),
  flags BLOB NOT NULL CHECK (length(flags) = n_points),
  updated REAL NOT NULL, source TEXT NOT NULL DEFAULT '',
  UNIQUE (media_id, kind, frame));
-- (media_id, kind, frame): the unique key is also the covering index of annotated_frames
CREATE TABLE models (id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE,
  file_hash TEXT NOT NULL CHECK (length(file_hash) = 64), created REAL NOT NULL,
  metadata TEXT NOT NULL DEFAULT '{}');
CREATE TABLE tracks (id INTEGER PRIMARY KEY,
  media_id INTEGER NOT NULL REFERENCES media(id) ON DELETE CASCADE,
  model_id INTEGER REFERENCES models(id) ON DELETE SET NULL, created REAL NOT NULL,
  settings TEXT NOT NULL DEFAULT '{}', arrays_hash TEXT NOT NULL CHECK (length(arrays_hash) = 64));
CREATE INDEX tracks_by_media ON tracks(media_id);
CREATE INDEX tracks_by_model ON tracks(model_id);
CREATE TABLE alignments (id INTEGER PRIMARY KEY,
  media_id INTEGER NOT NULL UNIQUE REFERENCES media(id) ON DELETE CASCADE,
  phones TEXT NOT NULL, words TEXT NOT NULL DEFAULT '[]', source TEXT NOT NULL DEFAULT '',
  updated REAL NOT NULL);
CREATE TABLE codebooks (id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE,
  arrays_hash TEXT NOT NULL CHECK (length(arrays_hash) = 64),
  settings TEXT NOT NULL DEFAULT '{}', created REAL NOT NULL)
"""


def _v0_to_v1(conn: sqlite3.Connection) -> None:
    """Version 0 (a bare ``meta`` table) -> 1: every table. Statement by statement, because
    ``executescript`` would commit the migration transaction."""
    for stmt in _V1.split(";"):
        conn.execute(stmt)


_LANDMARKS_V2 = """
CREATE TABLE landmarks_v2 (id INTEGER PRIMARY KEY,
  media_id INTEGER NOT NULL REFERENCES media(id) ON DELETE CASCADE,
  frame INTEGER NOT NULL CHECK (frame >= 0),
  kind TEXT NOT NULL CHECK (kind IN ('user', 'predicted', 'truth', 'detected')),
  provenance TEXT NOT NULL CHECK (
    (kind = 'user' AND provenance IN ('manual', 'corrected', 'accepted'))
    OR (kind = 'predicted' AND provenance = 'predicted')
    OR (kind = 'truth' AND provenance = 'ground_truth')
    OR (kind = 'detected' AND provenance = 'detected')),
  scheme TEXT NOT NULL, n_points INTEGER NOT NULL CHECK (n_points > 0),
  points BLOB NOT NULL CHECK (length(points) = 16 * n_points),
  flags BLOB NOT NULL CHECK (length(flags) = n_points),
  updated REAL NOT NULL, source TEXT NOT NULL DEFAULT '',
  UNIQUE (media_id, kind, frame))
"""


def _v1_to_v2(conn: sqlite3.Connection) -> None:
    """1 -> 2: landmark kind ``detected`` (automatic proposals, provenance ``detected``) and
    user provenance ``accepted`` (a proposal the user accepted as it is). SQLite cannot change
    a CHECK constraint, so the table is rebuilt and its rows copied."""
    conn.execute(_LANDMARKS_V2)
    conn.execute("INSERT INTO landmarks_v2 SELECT * FROM landmarks")
    conn.execute("DROP TABLE landmarks")
    conn.execute("ALTER TABLE landmarks_v2 RENAME TO landmarks")


_V3 = """
CREATE TABLE faces (id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE,
  arrays_hash TEXT NOT NULL CHECK (length(arrays_hash) = 64), source TEXT NOT NULL DEFAULT '',
  settings TEXT NOT NULL DEFAULT '{}', created REAL NOT NULL);
CREATE TABLE viewing_tests (id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE,
  design TEXT NOT NULL CHECK (design IN ('dscqs', 'naturalness')),
  version INTEGER NOT NULL CHECK (version >= 1), definition TEXT NOT NULL,
  created REAL NOT NULL);
CREATE TABLE viewing_stimuli (test_id INTEGER NOT NULL REFERENCES viewing_tests(id)
  ON DELETE CASCADE, stimulus TEXT NOT NULL, condition TEXT NOT NULL, sentence TEXT NOT NULL,
  file TEXT NOT NULL, sha256 TEXT NOT NULL DEFAULT '', rendered REAL,
  PRIMARY KEY (test_id, stimulus)) WITHOUT ROWID;
CREATE TABLE viewing_sessions (test_id INTEGER NOT NULL REFERENCES viewing_tests(id)
  ON DELETE CASCADE, viewer TEXT NOT NULL, seed INTEGER NOT NULL, trials TEXT NOT NULL,
  started REAL NOT NULL, PRIMARY KEY (test_id, viewer)) WITHOUT ROWID;
CREATE TABLE viewing_ratings (test_id INTEGER NOT NULL, viewer TEXT NOT NULL,
  stimulus TEXT NOT NULL, rating REAL NOT NULL CHECK (rating >= 1 AND rating <= 50),
  replays INTEGER NOT NULL DEFAULT 0, rated REAL NOT NULL, source TEXT NOT NULL DEFAULT 'session',
  PRIMARY KEY (test_id, viewer, stimulus),
  FOREIGN KEY (test_id, stimulus) REFERENCES viewing_stimuli(test_id, stimulus)
    ON DELETE CASCADE) WITHOUT ROWID
"""


def _v2_to_v3(conn: sqlite3.Connection) -> None:
    """2 -> 3: named target faces (:mod:`core.store.faces`) and viewing tests with their
    stimuli, viewers' sessions and ratings (:mod:`core.store.viewing_tests`); a viewer's
    rating of a stimulus is its primary key, so nothing is rated twice."""
    for stmt in _V3.split(";"):
        conn.execute(stmt)


#: ``MIGRATIONS[n](conn)`` upgrades schema version n to n + 1 inside the open transaction.
MIGRATIONS: list[Callable[[sqlite3.Connection], None]] = [_v0_to_v1, _v1_to_v2, _v2_to_v3]
assert len(MIGRATIONS) == SCHEMA_VERSION


def _sqlite_library():
    """The SQLite library Python's ``sqlite3`` module runs on (ctypes), or None."""
    import ctypes
    import _sqlite3
    try:
        lib = ctypes.CDLL(_sqlite3.__file__)        # resolves the symbols it links to
        lib.sqlite3_db_filename.restype = ctypes.c_char_p
        lib.sqlite3_db_filename.argtypes = [ctypes.c_void_p, ctypes.c_char_p]
        lib.sqlite3_file_control.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int,
                                             ctypes.c_void_p]
        return lib
    except (OSError, AttributeError):
        return None


_SQLITE = _sqlite_library()
_FCNTL_PERSIST_WAL = 10                    # SQLITE_FCNTL_PERSIST_WAL


def _persist_wal(conn: sqlite3.Connection, db: Path) -> bool:
    """Keep ``project.sqlite-wal`` and ``-shm`` when this connection closes last.

    SQLite's WAL index (``-shm``) is shared through POSIX advisory locks, and POSIX drops
    *every* lock a process holds on a file when the process closes *any* descriptor of it. A
    process that merely reads one of the project's files (Qt's file dialogs sniff the content
    of the files they list to choose an icon; a backup or a hash would do the same) silently
    loses its locks while its connection stays open; the next process to close its own
    connection then believes it is the last one, checkpoints and deletes the ``-wal`` and
    ``-shm`` files under the first, whose next statement fails with "disk I/O error" (issue
    25). With ``SQLITE_FCNTL_PERSIST_WAL`` set the last connection still checkpoints but
    deletes nothing, so the WAL index another process has mapped stays the file it is. Python
    exposes no ``file_control``: the ``sqlite3*`` handle is read from the connection object
    (CPython's layout: right after the object header) and used only if SQLite names this
    database as its file. Returns whether it was set."""
    import ctypes
    if _SQLITE is None:
        return False
    try:
        handle = ctypes.c_void_p.from_address(id(conn) + object.__basicsize__).value
        name = _SQLITE.sqlite3_db_filename(handle, b"main") if handle else None
        if not name or Path(os.fsdecode(name)).resolve() != db.resolve():
            return False
        on = ctypes.c_int(1)
        return _SQLITE.sqlite3_file_control(handle, b"main", _FCNTL_PERSIST_WAL,
                                            ctypes.byref(on)) == 0
    except (OSError, ValueError, AttributeError):
        return False


@lru_cache(maxsize=64)
def _scheme_points(scheme: str) -> int:
    from core.shape.landmarks import SchemeError, get_scheme
    try:
        return get_scheme(scheme).n_points
    except (SchemeError, OSError, ValueError) as exc:
        raise StoreError(f"unknown landmark scheme {scheme!r}: {exc}") from None


def _lm_from_row(r) -> LandmarkSet:
    n = r[5]
    pts = np.frombuffer(r[6], "<f8").reshape(n, 2).astype(np.float64)
    return LandmarkSet(pts, np.frombuffer(r[7], np.uint8).copy(), r[3], r[4], r[8], r[2], r[9],
                       r[0], r[1])


# --------------------------------------------------------------------------------- Project
class Project(ProjectContent, FaceStore, ViewingTestStore):
    """An open project folder. Use :meth:`create`, :meth:`open` or :meth:`create_from_sample`;
    close with :meth:`close` or a ``with`` block."""

    def __init__(self, directory: Path, conn: sqlite3.Connection):  # use create()/open()
        self.directory = directory
        self.db_path = directory / DB_NAME
        self.arrays_dir = directory / ARRAYS_DIR
        self._conn = conn
        self._readers: OrderedDict[int, Any] = OrderedDict()
        self._frames: dict[int, tuple[str, int]] = {}
        self._sizes: dict[int, tuple] = {}

    # ------------------------------------------------------------------ lifecycle
    @classmethod
    def create(cls, directory: str | os.PathLike) -> "Project":
        """Create a project in ``directory`` (made if absent; refused if not empty)."""
        d = Path(directory).resolve()
        if (d / DB_NAME).exists():
            raise StoreError(f"{d}: already a project; open it with Project.open")
        if d.exists() and (not d.is_dir() or any(d.iterdir())):
            raise StoreError(f"{d}: {'not a folder' if not d.is_dir() else 'folder is not empty'}"
                             "; choose a new or empty folder for the project")
        return cls._create_in(d)

    @classmethod
    def _create_in(cls, d: Path) -> "Project":
        """Create ``project.sqlite`` and ``arrays/`` in ``d`` whatever else it holds."""
        try:
            (d / ARRAYS_DIR).mkdir(parents=True, exist_ok=True)
            conn = cls._connect(d / DB_NAME, "rwc")
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute("BEGIN IMMEDIATE")
            conn.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
            conn.executemany("INSERT INTO meta VALUES (?, ?)", [
                ("format", FORMAT), ("schema_version", "0"), ("created", repr(time.time()))])
            conn.execute("COMMIT")
            conn.close()
        except (OSError, sqlite3.Error) as exc:
            raise StoreError(f"{d}: cannot create a project: {exc}") from None
        return cls.open(d)

    @classmethod
    def open(cls, directory: str | os.PathLike) -> "Project":
        """Open an existing project, applying pending migrations in one transaction.

        Raises :class:`StoreError` naming the path if it is missing, not a project, corrupt or
        written by a newer version of the program."""
        d = Path(directory).resolve()
        db = d / DB_NAME
        if not d.is_dir():
            raise StoreError(f"{d}: no such project folder")
        if not db.is_file():
            raise StoreError(f"{d}: not a workbench project (no {DB_NAME})")
        conn = cls._connect(db, "rw")
        try:
            row = conn.execute("SELECT value FROM meta WHERE key = 'format'").fetchone()
            if row is None or row[0] != FORMAT:
                raise StoreError(f"{db}: an SQLite database but not a workbench project")
            if conn.execute("PRAGMA journal_mode=WAL").fetchone()[0].lower() != "wal":
                raise StoreError(f"{db}: the file system does not support SQLite's WAL journal")
            _migrate(conn, db)
            (d / ARRAYS_DIR).mkdir(exist_ok=True)
        except sqlite3.Error as exc:
            conn.close()
            what = "not a workbench project" if "no such table" in str(exc) else "corrupt"
            raise StoreError(f"{db}: {what} ({exc})") from None
        except BaseException:
            conn.close()
            raise
        return cls(d, conn)

    @staticmethod
    def _connect(db: Path, mode: str) -> sqlite3.Connection:
        try:
            conn = sqlite3.connect(f"{db.as_uri()}?mode={mode}", uri=True, isolation_level=None,
                                   timeout=BUSY_TIMEOUT_S)
            conn.execute("PRAGMA foreign_keys=ON")
            conn.execute("PRAGMA synchronous=FULL")
        except sqlite3.Error as exc:
            raise StoreError(f"{db}: cannot open the project database ({exc})") from None
        _persist_wal(conn, db)
        return conn

    @staticmethod
    def is_project(directory: str | os.PathLike) -> bool:
        """Whether ``directory`` holds a ``project.sqlite`` (not checked further)."""
        return (Path(directory) / DB_NAME).is_file()

    def reopen(self) -> "Project":
        """A new connection to this project for the *calling* thread (e.g. a worker)."""
        return Project.open(self.directory)

    def close(self) -> None:
        """Close open videos and the database (idempotent)."""
        self._close_readers()
        if self._conn is not None:
            with contextlib.suppress(sqlite3.Error):
                self._conn.execute("PRAGMA optimize")
            self._conn.close()
            self._conn = None

    def __enter__(self) -> "Project":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Project({str(self.directory)!r})"

    @contextlib.contextmanager
    def _tx(self) -> Iterator[sqlite3.Connection]:
        """One write transaction (joins an enclosing one); sqlite errors become StoreError."""
        conn = self._conn
        if conn is None:
            raise StoreError(f"{self.directory}: project is closed")
        if conn.in_transaction:
            yield conn
            return
        try:
            conn.execute("BEGIN IMMEDIATE")
            try:
                yield conn
                conn.execute("COMMIT")
            except BaseException:
                if conn.in_transaction:  # never leave a transaction open (nor mask the error)
                    conn.execute("ROLLBACK")
                self._frames.clear()  # media rows of the transaction are gone
                raise
        except sqlite3.Error as exc:
            raise StoreError(f"{self.db_path}: {exc}") from None

    def _q(self, sql: str, args: tuple = ()) -> list:
        if self._conn is None:
            raise StoreError(f"{self.directory}: project is closed")
        try:
            return self._conn.execute(sql, args).fetchall()
        except sqlite3.Error as exc:
            raise StoreError(f"{self.db_path}: {exc}") from None

    def get_meta(self, key: str) -> str | None:
        """A value of the ``meta`` table (``schema_version``, ``format``, ``sample``...)."""
        rows = self._q("SELECT value FROM meta WHERE key = ?", (key,))
        return rows[0][0] if rows else None

    def set_meta(self, key: str, value: str) -> None:
        """Set a ``meta`` value (do not touch ``schema_version`` or ``format``)."""
        with self._tx() as c:
            c.execute("INSERT INTO meta VALUES (?, ?) ON CONFLICT(key) DO UPDATE SET "
                      "value = excluded.value", (key, str(value)))

    @property
    def schema_version(self) -> int:
        return int(self.get_meta("schema_version"))

    # ------------------------------------------------------------------ landmarks
    def _media_frames(self, media) -> tuple[int, str, int]:
        if isinstance(media, (int, np.integer)) and int(media) in self._frames:
            return (int(media), *self._frames[int(media)])
        m = self.get_media(media)
        self._frames[m.id] = (m.name, m.n_frames)
        return m.id, m.name, m.n_frames

    def _frame_size(self, mid: int) -> tuple:
        """(width, height) of a media's frames, pixels (None if unknown), cached."""
        if mid not in self._sizes:
            rows = self._q("SELECT width, height FROM media WHERE id = ?", (mid,))
            self._sizes[mid] = tuple(rows[0]) if rows else (None, None)
        return self._sizes[mid]

    def _row(self, media, frame, points, flags, provenance, scheme, source, now) -> tuple:
        mid, name, n_frames = self._media_frames(media)
        where = f"{self.directory}: media {name!r} frame {frame}"
        kind = PROVENANCE_KIND.get(provenance)
        if kind is None:
            raise StoreError(f"{where}: provenance {provenance!r} is not one of "
                             f"{', '.join(PROVENANCE_KIND)}")
        if not 0 <= int(frame) < n_frames:
            raise StoreError(f"{where}: frame out of range (the media has {n_frames} frames)")
        try:
            pts = np.array(points, dtype="<f8")
        except (TypeError, ValueError) as exc:
            raise StoreError(f"{where}: points are not numbers ({exc})") from None
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise StoreError(f"{where}: points must have shape (n, 2), not {pts.shape}")
        n = _scheme_points(scheme)
        if len(pts) != n:
            raise StoreError(f"{where}: {len(pts)} points, but scheme {scheme!r} has {n}")
        if np.isinf(pts).any():
            raise StoreError(f"{where}: infinite coordinates (use NaN for an unplaced point)")
        pts[np.isnan(pts).any(axis=1)] = np.nan
        w, h = self._frame_size(mid)
        if w and h:  # a point may stray off the frame a little, not by a frame's size
            fin = pts[np.isfinite(pts).all(axis=1)]
            far = (fin[:, 0] < -w) | (fin[:, 0] > 2 * w) | (fin[:, 1] < -h) | (fin[:, 1] > 2 * h)
            if far.any():
                x, y = fin[far][0]
                raise StoreError(f"{where}: {int(far.sum())} points lie far outside the {w}x{h} "
                                 f"frame (e.g. x={x:g}, y={y:g})")
        fl = np.zeros(n, np.uint8) if flags is None else np.asarray(flags)
        if fl.shape != (n,) or not (np.issubdtype(fl.dtype, np.integer) or fl.dtype == bool):
            raise StoreError(f"{where}: flags must be {n} integers, got {fl.dtype} {fl.shape}")
        if ((fl.astype(np.int64) & ~(OCCLUDED | FIXED)) != 0).any():
            raise StoreError(f"{where}: flags hold bits other than OCCLUDED=1 and FIXED=2")
        return (mid, int(frame), kind, provenance, scheme, n, pts.tobytes(),
                fl.astype(np.uint8).tobytes(), now, source)

    _UPSERT = (f"INSERT INTO landmarks ({_LM_COLS}) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?) "
               "ON CONFLICT(media_id, kind, frame) DO UPDATE SET provenance = excluded.provenance, "
               "scheme = excluded.scheme, n_points = excluded.n_points, points = excluded.points, "
               "flags = excluded.flags, updated = excluded.updated, source = excluded.source")

    def set_landmarks(self, media_id: int | str | Media, frame: int, points: np.ndarray, *,
                      flags: np.ndarray | None = None, provenance: str = "manual",
                      scheme: str = "ibug68", source: str = "") -> None:
        """Store (replace) one frame's landmarks of one kind, committed before returning.

        Parameters
        ----------
        media_id : media id, name or :class:`Media`.
        frame : 0-based frame index, ``0 <= frame < n_frames``.
        points : (n, 2) float, x then y in 0-based pixels; NaN rows are unplaced points;
            ``n`` must equal ``get_scheme(scheme).n_points``.
        flags : (n,) uint8 bitmask of OCCLUDED (1) and FIXED (2); default all 0.
        provenance : ``manual`` / ``corrected`` write the ``user`` kind, ``predicted`` the
            ``predicted`` kind (never touching user landmarks), ``ground_truth`` ``truth``.

        Raises
        ------
        StoreError
            Naming the media and frame: wrong point count, frame out of range, bad flags.
        """
        row = self._row(media_id, frame, points, flags, provenance, scheme, source, time.time())
        with self._tx() as c:
            c.execute(self._UPSERT, row)

    def set_many_landmarks(self, rows: Iterable[tuple], *, provenance: str = "predicted",
                           scheme: str = "ibug68", source: str = "", chunk: int = CHUNK) -> int:
        """Bulk :meth:`set_landmarks` (tracking, imports); returns the number of rows written.

        Parameters
        ----------
        rows : iterable of ``(media, frame, points (n, 2) float px[, flags (n,) uint8])``.
        chunk : rows per transaction. Each chunk is validated before it is written, so a bad
            row leaves the earlier chunks committed and its own chunk unwritten.
        """
        total, batch, now = 0, [], time.time()

        def flush():
            with self._tx() as c:
                c.executemany(self._UPSERT, batch)
        for r in rows:
            batch.append(self._row(r[0], r[1], r[2], r[3] if len(r) > 3 else None, provenance,
                                   scheme, source, now))
            if len(batch) >= chunk:
                flush()
                total, batch = total + len(batch), []
        if batch:
            flush()
        return total + len(batch)

    def get_landmarks(self, media_id: int | str | Media, frame: int,
                      kind: str = "user") -> LandmarkSet | None:
        """The landmarks of one frame and kind (``user``, ``predicted``, ``truth``), or None."""
        mid = self._media_frames(media_id)[0]
        rows = self._q(f"SELECT {_LM_COLS} FROM landmarks WHERE media_id = ? AND kind = ? "
                       "AND frame = ?", (mid, kind, int(frame)))
        return _lm_from_row(rows[0]) if rows else None

    def best_landmarks(self, media_id: int | str | Media, frame: int) -> LandmarkSet | None:
        """The user landmarks of a frame if any, else the predicted ones, else None."""
        mid = self._media_frames(media_id)[0]
        rows = self._q(f"SELECT {_LM_COLS} FROM landmarks WHERE media_id = ? AND frame = ? AND "
                       "kind IN ('user', 'predicted') ORDER BY kind = 'user' DESC LIMIT 1",
                       (mid, int(frame)))
        return _lm_from_row(rows[0]) if rows else None

    def delete_landmarks(self, media_id: int | str | Media, frame: int, kind: str = "user") -> bool:
        """Delete one frame's landmarks of ``kind``; whether there were any."""
        mid = self._media_frames(media_id)[0]
        with self._tx() as c:
            return c.execute("DELETE FROM landmarks WHERE media_id = ? AND kind = ? AND frame = ?",
                             (mid, kind, int(frame))).rowcount > 0

    def annotated_frames(self, media_id: int | str | Media, kind: str = "user") -> np.ndarray:
        """Sorted (k,) int64 frame indices having landmarks of ``kind`` (one index-only query)."""
        mid = self._media_frames(media_id)[0]
        rows = self._q("SELECT frame FROM landmarks WHERE media_id = ? AND kind = ? ORDER BY frame",
                       (mid, kind))
        return np.array([r[0] for r in rows], dtype=np.int64)

    def iter_landmarks(self, media_id: int | str | Media | None = None,
                       kind: str = "user") -> Iterator[LandmarkSet]:
        """Every landmark set of ``kind`` (of one media, or all) by media id then frame.
        Reads in batches: do not write to this project while iterating."""
        if self._conn is None:
            raise StoreError(f"{self.directory}: project is closed")
        sql, args = f"SELECT {_LM_COLS} FROM landmarks WHERE kind = ?", (kind,)
        if media_id is not None:
            sql, args = sql + " AND media_id = ?", (kind, self._media_frames(media_id)[0])
        cur = self._conn.execute(sql + " ORDER BY media_id, frame", args)
        while batch := cur.fetchmany(500):
            yield from map(_lm_from_row, batch)

    def landmarks_array(self, media_id: int | str | Media,
                        kind: str = "user") -> tuple[np.ndarray, np.ndarray]:
        """``frames`` (k,) int64 sorted and ``points`` (k, n, 2) float64 of one media and kind."""
        mid, name, _ = self._media_frames(media_id)
        rows = self._q("SELECT frame, n_points, points FROM landmarks WHERE media_id = ? AND "
                       "kind = ? ORDER BY frame", (mid, kind))
        if len({r[1] for r in rows}) > 1:
            raise StoreError(f"{self.directory}: media {name!r}: {kind} landmarks mix point counts")
        n = rows[0][1] if rows else 0
        pts = np.frombuffer(b"".join(r[2] for r in rows), "<f8").reshape(len(rows), n, 2)
        return np.array([r[0] for r in rows], dtype=np.int64), pts.astype(np.float64)


def _migrate(conn: sqlite3.Connection, db: Path) -> None:
    """Apply ``MIGRATIONS[v:SCHEMA_VERSION]`` in one transaction; refuse a newer database."""
    def version() -> int:
        row = conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
        if row is None or not str(row[0]).isdigit():
            raise StoreError(f"{db}: corrupt project (no valid schema_version in meta)")
        return int(row[0])
    if version() > SCHEMA_VERSION:
        raise StoreError(f"{db}: schema version {version()} is newer than this program reads "
                         f"({SCHEMA_VERSION}); update the workbench")
    if version() == SCHEMA_VERSION:
        return
    conn.execute("BEGIN IMMEDIATE")
    try:
        for n in range(version(), SCHEMA_VERSION):  # re-read under the write lock
            try:
                MIGRATIONS[n](conn)
            except Exception as exc:
                raise StoreError(f"{db}: migration from schema version {n} to {n + 1} failed "
                                 f"({type(exc).__name__}: {exc}); the project is unchanged") from exc
            conn.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(n + 1),))
        conn.execute("COMMIT")
    except BaseException:
        if conn.in_transaction:
            conn.execute("ROLLBACK")
        raise
