"""Viewing tests in the project store (paper Section 5): a test's stored, versioned definition,
its rendered stimuli, each viewer's session (seed and presentation order) and every rating,
committed the moment it is given. Mixed into :class:`core.store.project.Project`; designing,
rendering and analysing tests belong to :mod:`core.viewing`.

A viewer's rating of a stimulus is the table's primary key: a stimulus cannot be rated twice
by the same viewer (:meth:`ViewingTestStore.add_rating` refuses it by name). Stimulus files
are stored relative to the project folder.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field

from core.store.records import StoreError

__all__ = ["ViewingTestRow", "StimulusRow", "SessionRow", "RatingRow", "ViewingTestStore",
           "DESIGNS"]

DESIGNS = ("dscqs", "naturalness")


@dataclass(frozen=True)
class ViewingTestRow:
    """A stored test: ``design`` in :data:`DESIGNS`; ``version`` counts redefinitions;
    ``definition`` the JSON of :class:`core.viewing.design.TestDesign`."""

    id: int
    name: str
    design: str
    version: int
    definition: dict = field(compare=False)
    created: float = 0.0


@dataclass(frozen=True)
class StimulusRow:
    """One stimulus: ``file`` relative to the project folder; ``sha256`` and ``rendered``
    (Unix seconds) empty / None until it is rendered."""

    stimulus: str
    condition: str
    sentence: str
    file: str
    sha256: str = ""
    rendered: float | None = None


@dataclass(frozen=True)
class SessionRow:
    """A viewer's session: ``trials`` the presentation order, a list of trials, each a list
    of stimulus IDs (one for naturalness, A then B for DSCQS), drawn from ``seed``."""

    viewer: str
    seed: int
    trials: list = field(compare=False)
    started: float = 0.0


@dataclass(frozen=True)
class RatingRow:
    """One rating (1-50), the replays the viewer used, when (Unix seconds), and ``source``:
    ``session`` or ``import:<file>``."""

    viewer: str
    stimulus: str
    rating: float
    replays: int
    rated: float
    source: str


class ViewingTestStore:
    """Store methods of viewing tests (needs the host's ``_q``, ``_tx`` and ``directory``)."""

    # ----------------------------------------------------------------- definitions
    def add_viewing_test(self, name: str, design: str, definition: dict,
                         stimuli: list[StimulusRow], *, replace: bool = False
                         ) -> ViewingTestRow:
        """Store a test and its (not yet rendered) stimuli. ``replace`` redefines a test of
        the same name (version + 1) only while nobody has rated it."""
        name = str(name).strip()
        if not name:
            raise StoreError(f"{self.directory}: a viewing test needs a name")
        if design not in DESIGNS:
            raise StoreError(f"unknown viewing-test design {design!r} (have {', '.join(DESIGNS)})")
        version = 1
        old = self._q("SELECT id, version FROM viewing_tests WHERE name = ?", (name,))
        if old:
            if not replace:
                raise StoreError(f"{self.directory}: a viewing test named {name!r} already "
                                 "exists (choose another name, or replace it)")
            n = self._q("SELECT count(*) FROM viewing_ratings WHERE test_id = ?", (old[0][0],))
            if n[0][0]:
                raise StoreError(f"{self.directory}: viewing test {name!r} has {n[0][0]} "
                                 "ratings; it cannot be redefined (choose a new name)")
            version = old[0][1] + 1
        ids = [s.stimulus for s in stimuli]
        if len(set(ids)) != len(ids):
            raise StoreError(f"viewing test {name!r}: stimulus IDs are not unique")
        with self._tx() as c:
            if old:
                c.execute("DELETE FROM viewing_tests WHERE id = ?", (old[0][0],))
            cur = c.execute("INSERT INTO viewing_tests (name, design, version, definition, "
                            "created) VALUES (?, ?, ?, ?, ?)",
                            (name, design, version, json.dumps(definition), time.time()))
            tid = cur.lastrowid
            c.executemany("INSERT INTO viewing_stimuli (test_id, stimulus, condition, sentence,"
                          " file, sha256, rendered) VALUES (?, ?, ?, ?, ?, ?, ?)",
                          [(tid, s.stimulus, s.condition, s.sentence, s.file, s.sha256,
                            s.rendered) for s in stimuli])
        return self.get_viewing_test(name)

    def viewing_tests(self) -> list[ViewingTestRow]:
        """Every stored viewing test, by name."""
        return [ViewingTestRow(r[0], r[1], r[2], r[3], json.loads(r[4]), r[5]) for r in
                self._q("SELECT id, name, design, version, definition, created FROM "
                        "viewing_tests ORDER BY name")]

    def get_viewing_test(self, name: str) -> ViewingTestRow:
        """The test named ``name``; :class:`StoreError` listing the stored ones if absent."""
        rows = self._q("SELECT id, name, design, version, definition, created FROM "
                       "viewing_tests WHERE name = ?", (str(name),))
        if rows:
            r = rows[0]
            return ViewingTestRow(r[0], r[1], r[2], r[3], json.loads(r[4]), r[5])
        have = ", ".join(t.name for t in self.viewing_tests()) or "none"
        raise StoreError(f"{self.directory}: no viewing test named {name!r} (stored: {have})")

    def remove_viewing_test(self, name: str) -> None:
        """Delete a test with its stimuli rows, sessions and ratings (files stay)."""
        tid = self.get_viewing_test(name).id
        with self._tx() as c:
            c.execute("DELETE FROM viewing_ratings WHERE test_id = ?", (tid,))
            c.execute("DELETE FROM viewing_tests WHERE id = ?", (tid,))

    # -------------------------------------------------------------------- stimuli
    def stimuli(self, name: str) -> list[StimulusRow]:
        """The test's stimuli, by ID."""
        tid = self.get_viewing_test(name).id
        return [StimulusRow(*r) for r in self._q(
            "SELECT stimulus, condition, sentence, file, sha256, rendered FROM viewing_stimuli "
            "WHERE test_id = ? ORDER BY stimulus", (tid,))]

    def set_stimulus_rendered(self, name: str, stimulus: str, sha256: str) -> None:
        """Record that a stimulus's file is rendered (its content hash, now)."""
        tid = self.get_viewing_test(name).id
        with self._tx() as c:
            n = c.execute("UPDATE viewing_stimuli SET sha256 = ?, rendered = ? WHERE test_id = ?"
                          " AND stimulus = ?", (sha256, time.time(), tid, stimulus)).rowcount
        if not n:
            raise StoreError(f"viewing test {name!r} has no stimulus {stimulus!r}")

    # ------------------------------------------------------------------- sessions
    def start_session(self, name: str, viewer: str, seed: int, trials: list) -> SessionRow:
        """A viewer's session: the stored one if the viewer started before (resume), else a
        new one with this seed and order."""
        viewer = str(viewer).strip()
        if not viewer:
            raise StoreError("a viewer needs an ID")
        tid = self.get_viewing_test(name).id
        with self._tx() as c:
            c.execute("INSERT OR IGNORE INTO viewing_sessions (test_id, viewer, seed, trials, "
                      "started) VALUES (?, ?, ?, ?, ?)",
                      (tid, viewer, int(seed), json.dumps(trials), time.time()))
        return self.get_session(name, viewer)

    def get_session(self, name: str, viewer: str) -> SessionRow | None:
        """The viewer's session of the test, or None if they have not started it."""
        tid = self.get_viewing_test(name).id
        rows = self._q("SELECT viewer, seed, trials, started FROM viewing_sessions WHERE "
                       "test_id = ? AND viewer = ?", (tid, str(viewer)))
        return SessionRow(rows[0][0], rows[0][1], json.loads(rows[0][2]), rows[0][3]) \
            if rows else None

    def sessions(self, name: str) -> list[SessionRow]:
        """Every viewer's session of the test, by start time."""
        tid = self.get_viewing_test(name).id
        return [SessionRow(r[0], r[1], json.loads(r[2]), r[3]) for r in self._q(
            "SELECT viewer, seed, trials, started FROM viewing_sessions WHERE test_id = ? "
            "ORDER BY started, viewer", (tid,))]

    # -------------------------------------------------------------------- ratings
    def add_rating(self, name: str, viewer: str, stimulus: str, rating: float, *,
                   replays: int = 0, source: str = "session") -> RatingRow:
        """Commit one rating at once; :class:`StoreError` if the viewer already rated the
        stimulus, the stimulus is not the test's, or the rating is outside 1-50."""
        rating = float(rating)
        if not (1.0 <= rating <= 50.0):
            raise StoreError(f"rating {rating:g} is outside 1-50")
        tid = self.get_viewing_test(name).id
        if not self._q("SELECT 1 FROM viewing_stimuli WHERE test_id = ? AND stimulus = ?",
                       (tid, stimulus)):
            raise StoreError(f"viewing test {name!r} has no stimulus {stimulus!r}")
        if self._q("SELECT 1 FROM viewing_ratings WHERE test_id = ? AND viewer = ? AND "
                   "stimulus = ?", (tid, viewer, stimulus)):
            raise StoreError(f"viewer {viewer} has already rated stimulus {stimulus} of "
                             f"{name!r}")
        now = time.time()
        with self._tx() as c:
            c.execute("INSERT INTO viewing_ratings (test_id, viewer, stimulus, rating, replays, "
                      "rated, source) VALUES (?, ?, ?, ?, ?, ?, ?)",
                      (tid, viewer, stimulus, rating, int(replays), now, source))
        return RatingRow(viewer, stimulus, rating, int(replays), now, source)

    def add_ratings(self, name: str, rows: list[RatingRow]) -> int:
        """Commit many ratings in one transaction (an import: all or none); returns the count.
        Refuses, naming it, a rating that is already stored."""
        tid = self.get_viewing_test(name).id
        with self._tx() as c:
            for r in rows:
                if c.execute("SELECT 1 FROM viewing_ratings WHERE test_id = ? AND viewer = ? "
                             "AND stimulus = ?", (tid, r.viewer, r.stimulus)).fetchone():
                    raise StoreError(f"viewer {r.viewer} has already rated stimulus "
                                     f"{r.stimulus} of {name!r}; nothing imported")
                c.execute("INSERT INTO viewing_ratings (test_id, viewer, stimulus, rating, "
                          "replays, rated, source) VALUES (?, ?, ?, ?, ?, ?, ?)",
                          (tid, r.viewer, r.stimulus, float(r.rating), int(r.replays),
                           r.rated, r.source))
        return len(rows)

    def ratings(self, name: str, viewer: str | None = None) -> list[RatingRow]:
        """The test's ratings (of one viewer if given), in the order they were given."""
        tid = self.get_viewing_test(name).id
        sql = ("SELECT viewer, stimulus, rating, replays, rated, source FROM viewing_ratings "
               "WHERE test_id = ?")
        args: tuple = (tid,)
        if viewer is not None:
            sql, args = sql + " AND viewer = ?", (tid, str(viewer))
        return [RatingRow(*r) for r in self._q(sql + " ORDER BY rated, viewer", args)]
