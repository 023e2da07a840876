"""What changed in a project since the last look: one cheap stamp per kind of content, so a
window can notice writes made by its own jobs *and* by other processes (the command line).

:class:`ChangeWatcher` first compares a gate -- SQLite's ``PRAGMA data_version`` (changes when
another connection commits), this connection's ``total_changes`` (its own commits) and the
stat of ``PROJECT/codebook.npz``, ``PROJECT/predictor.npz`` and ``PROJECT/acoustic.npz`` (the
synthesis codebook and the two trained predictors are files). While the gate holds, a poll
costs one PRAGMA and three ``stat``; when it moves, a few aggregate queries (counts, max ids
and times, all on small tables or indexes) say which kinds changed:

``media``, ``landmarks`` (rows added or removed: in-place edits of a frame are announced by
the editor itself), ``model``, ``tracks``, ``codebook``, ``predictors`` (the learned and the
acoustic predictor: a retrained one changes no codebook, so a view need not re-read the
codebook and drop what it shows), ``faces``, ``viewing_tests`` (tests, rendered stimuli,
sessions and ratings).

No Qt here: the workbench's session polls it on a timer and emits one signal.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["KINDS", "ChangeWatcher", "stamps", "CODEBOOK_FILE"]

KINDS = ("media", "landmarks", "model", "tracks", "codebook", "predictors", "faces",
         "viewing_tests")
CODEBOOK_FILE = "codebook.npz"
#: the trained predictors beside it (the learned one, the acoustic one): the ``predictors`` kind.
PREDICTOR_FILES = ("predictor.npz", "acoustic.npz")

_QUERIES = {
    "media": "SELECT count(*), coalesce(max(id), 0), max(added) FROM media",
    "landmarks": "SELECT count(*), coalesce(max(id), 0) FROM landmarks",
    "model": "SELECT count(*), coalesce(max(id), 0), max(created) FROM models",
    "tracks": "SELECT count(*), coalesce(max(id), 0), max(created) FROM tracks",
    "codebook": "SELECT count(*), coalesce(max(id), 0), max(created) FROM codebooks",
    "faces": "SELECT count(*), coalesce(max(id), 0), max(created) FROM faces",
    "viewing_tests": "SELECT (SELECT count(*) FROM viewing_tests), "
                     "(SELECT coalesce(sum(version), 0) FROM viewing_tests), "
                     "(SELECT count(*) FROM viewing_stimuli WHERE sha256 != ''), "
                     "(SELECT count(*) FROM viewing_sessions), "
                     "(SELECT count(*) FROM viewing_ratings)",
}


def _file_stamp(path: Path) -> tuple:
    try:
        st = path.stat()
    except OSError:
        return (None,)
    return (st.st_mtime_ns, st.st_size, st.st_ino)


def stamps(project) -> dict[str, tuple]:
    """``{kind: stamp}`` for every kind of :data:`KINDS`: equal stamps, same content (as far
    as the module docstring says)."""
    out: dict[str, tuple] = {}
    for kind, sql in _QUERIES.items():
        try:
            out[kind] = tuple(project._q(sql)[0])
        except Exception:                     # an older store without the table
            out[kind] = (None,)
    # a rename or a new split changes no count: the names and attributes, hashed
    rows = project._q("SELECT id, name, n_frames, attributes FROM media ORDER BY id")
    digest = hashlib.sha1(repr(rows).encode()).hexdigest()
    out["media"] = out["media"] + (digest,)
    d = Path(project.directory)
    out["codebook"] = out["codebook"] + _file_stamp(d / CODEBOOK_FILE)
    out["predictors"] = tuple(x for f in PREDICTOR_FILES for x in _file_stamp(d / f))
    return out


class ChangeWatcher:
    """Polls one open :class:`core.store.Project` (from the thread that owns it).

    ``poll()`` returns the frozenset of kinds that changed since the previous poll (the first
    poll after construction returns an empty set: it is the baseline)."""

    def __init__(self, project):
        self.project = project
        self._gate = self._gate_now()
        self._stamps = stamps(project)

    def _gate_now(self) -> tuple:
        p = self.project
        conn = getattr(p, "_conn", None)
        if conn is None:
            return (object(),)                 # unknown: always look
        version = conn.execute("PRAGMA data_version").fetchone()[0]
        return (version, conn.total_changes,
                *(_file_stamp(Path(p.directory) / f) for f in (CODEBOOK_FILE,) + PREDICTOR_FILES))

    def poll(self) -> frozenset[str]:
        """The kinds changed since the last poll (empty: nothing, or the project is closed)."""
        if getattr(self.project, "_conn", None) is None:
            return frozenset()
        gate = self._gate_now()
        if gate == self._gate:
            return frozenset()
        self._gate = gate
        new = stamps(self.project)
        changed = frozenset(k for k in KINDS if new.get(k) != self._stamps.get(k))
        self._stamps = new
        return changed
