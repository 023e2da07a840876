"""A viewer's session of a viewing test, Qt-free (the Evaluate view and tests drive it).

The viewer enters an ID; :class:`ViewingSession` starts their session (or resumes the stored
one: the same seed and order) and walks the trials in order. Every rating is committed to the
project store the moment it is given (:meth:`ViewingSession.rate`), so a crash or a kill loses
nothing: the session resumes at the first trial with an unrated stimulus. A stimulus already
rated by the viewer is refused by the store, so nothing is rated twice by accident.

A trial is one stimulus (naturalness) or a pair shown A then B (DSCQS, both rated after both
were seen). A break is due before every trial whose index is a positive multiple of
``break_every``.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from core.viewing.design import StimulusSpec, TestDesign, presentation_order, viewer_seed

__all__ = ["ViewingSession", "Trial", "SessionError"]


class SessionError(ValueError):
    """A session that cannot run (stimuli not rendered, a file changed, no such test)."""


@dataclass(frozen=True)
class Trial:
    """Trial ``index`` (0-based) of ``total``: its stimuli (``StimulusRow``, A then B for
    DSCQS) with their files; ``labels`` what the viewer sees (``A``/``B`` or the number)."""

    index: int
    total: int
    stimuli: tuple
    files: tuple
    labels: tuple


class ViewingSession:
    """Viewer ``viewer``'s session of test ``name`` in the open project store ``project``
    (a :class:`core.store.Project` of the calling thread)."""

    def __init__(self, project, name: str, viewer: str, *, check_files: bool = True):
        viewer = str(viewer).strip()
        if not viewer:
            raise SessionError("enter a viewer ID")
        self.project, self.name, self.viewer = project, name, viewer
        self.test = project.get_viewing_test(name)
        self.design = TestDesign.from_dict(self.test.definition["design"])
        self.stimuli = {s.stimulus: s for s in project.stimuli(name)}
        unrendered = [s for s in self.stimuli.values() if not s.sha256]
        if unrendered:
            raise SessionError(f"test {name!r}: {len(unrendered)} of {len(self.stimuli)} "
                               f"stimuli are not rendered yet (render them first: workbench "
                               f"viewing-test render PROJECT {name})")
        directory = Path(project.directory)
        if check_files:
            gone = [s.file for s in self.stimuli.values() if not (directory / s.file).is_file()]
            if gone:
                raise SessionError(f"test {name!r}: stimulus files missing: {', '.join(gone[:3])}"
                                   f"{' ...' if len(gone) > 3 else ''} (render them again)")
        seed = viewer_seed(self.design.seed, viewer)
        specs = [StimulusSpec(s.stimulus, s.condition, s.sentence)
                 for s in self.stimuli.values()]
        self.row = project.start_session(name, viewer, seed,
                                         presentation_order(self.design, specs, seed))
        self.trials: list[list[str]] = self.row.trials
        self.rated = {r.stimulus for r in project.ratings(name, viewer)}
        #: whether the viewer had rated something before (the session resumes)
        self.resumed = bool(self.rated)

    # ------------------------------------------------------------------- where we are
    @property
    def seed(self) -> int:
        return self.row.seed

    def position(self) -> int:
        """Index of the first trial with an unrated stimulus (``len(trials)`` when done)."""
        for i, t in enumerate(self.trials):
            if any(s not in self.rated for s in t):
                return i
        return len(self.trials)

    @property
    def done(self) -> bool:
        return self.position() >= len(self.trials)

    def n_rated(self) -> int:
        return len(self.rated)

    def n_stimuli(self) -> int:
        return sum(len(t) for t in self.trials)

    def current(self) -> Trial | None:
        """The trial to show now, or None when every stimulus is rated."""
        i = self.position()
        if i >= len(self.trials):
            return None
        rows = tuple(self.stimuli[s] for s in self.trials[i])
        files = tuple(Path(self.project.directory) / r.file for r in rows)
        labels = ("A", "B") if len(rows) == 2 else (str(i + 1),)
        return Trial(i, len(self.trials), rows, files, labels)

    def break_due(self, index: int | None = None) -> bool:
        """Whether a break screen comes before trial ``index`` (default the current one)."""
        i = self.position() if index is None else int(index)
        k = self.design.break_every
        return bool(k) and 0 < i < len(self.trials) and i % k == 0

    # --------------------------------------------------------------------- ratings
    def rate(self, stimulus: str, rating: float, replays: int = 0):
        """Commit the viewer's rating (1-50) of ``stimulus`` of the current trial at once."""
        t = self.current()
        if t is None:
            raise SessionError(f"viewer {self.viewer} has rated every stimulus of {self.name!r}")
        if stimulus not in self.trials[t.index]:
            raise SessionError(f"stimulus {stimulus} is not in the current trial "
                               f"({', '.join(self.trials[t.index])})")
        if replays > self.design.replays:
            raise SessionError(f"{replays} replays; the test allows {self.design.replays}")
        row = self.project.add_rating(self.name, self.viewer, stimulus, rating, replays=replays)
        self.rated.add(stimulus)
        return row
