"""Which model a media's track came from, and which recordings a codebook leaves out and why.

Every predicted landmark set names the model that tracked it (``source = track:model=<id>``,
:mod:`core.tracking.batch`) and every track row its ``model_id``; the store keeps one predicted
set per frame, so re-tracking with a new model replaces the old model's sets frame by frame.
:func:`track_states` says per media whether the current model tracked every frame
(``current``), some (``partial``), none but an older model did (``stale``: retraining made a
new model and this media was not tracked again), or nothing did (``untracked``).
:func:`left_out_recordings` lists a talker's recordings a codebook built from the current
model's tracks leaves out (or only projects), each with a reason and a message that says what
is true and what to do: ``stale``, ``untracked``, ``partial``, ``held out``, ``no alignment``.
"""
from __future__ import annotations

import re
from dataclasses import asdict, dataclass

__all__ = ["TrackState", "LeftOut", "track_states", "left_out_recordings", "REASONS"]

REASONS = ("stale", "untracked", "partial", "held out", "no alignment", "unfitted")
_TAG = re.compile(r"^track:model=(\d+)$")


@dataclass(frozen=True)
class TrackState:
    """A media's track against model ``model_id``: ``state`` (``current``, ``partial``,
    ``stale``, ``untracked``), the frames this model tracked, the media's frames, and the
    other models whose predicted sets it still holds (id: frames)."""

    name: str
    state: str
    frames: int
    n_frames: int
    model_id: int
    others: dict

    @property
    def stale(self) -> bool:
        return self.state == "stale"

    def describe(self) -> str:
        """What is true of this track, for a status line."""
        if self.state == "current":
            return f"tracked by the current model (id {self.model_id})"
        older = ", ".join(f"id {k}" for k in sorted(self.others))
        if self.state == "stale":
            return f"tracked by an older model ({older}); re-track"
        if self.state == "partial":
            rest = f"; the others by {older}" if self.others else ""
            return (f"{self.frames} of {self.n_frames} frames tracked by the current model "
                    f"(id {self.model_id}){rest}; track the rest")
        return "not tracked; track it"


@dataclass(frozen=True)
class LeftOut:
    """A recording a codebook leaves out of its observations: ``reason`` (one of
    :data:`REASONS`), ``message`` (what is true, what to do), the older ``model_ids`` that
    tracked it, and whether re-tracking would bring it in (``retrack``)."""

    name: str
    reason: str
    message: str
    model_ids: tuple = ()
    retrack: bool = False

    def to_dict(self) -> dict:
        return asdict(self)


def _counts(project, media_ids=None) -> dict[int, dict[int, int]]:
    """media id -> {model id: predicted sets of that model} (one grouped query; over the
    media ``media_ids`` only when given: one recording's state is asked at every edit in the
    Track view, and the whole table of a 390-clip project takes ~30 ms to group)."""
    out: dict[int, dict[int, int]] = {}
    where, args = "kind = 'predicted'", ()
    if media_ids is not None:
        ids = sorted({int(i) for i in media_ids})
        where += f" AND media_id IN ({', '.join('?' * len(ids))})" if ids else " AND 0"
        args = tuple(ids)
    for mid, source, n in project._q("SELECT media_id, source, COUNT(*) FROM landmarks WHERE "
                                     f"{where} GROUP BY media_id, source", args):
        m = _TAG.match(source or "")
        if m:
            out.setdefault(mid, {})[int(m.group(1))] = int(n)
    return out


def track_states(project, model_id: int, media=None) -> dict[str, TrackState]:
    """Per media name (``media``: media rows, names or ids; default every media), its
    :class:`TrackState` against model ``model_id``."""
    rows = project.media() if media is None else [project.get_media(m) for m in media]
    counts = _counts(project, None if media is None else [m.id for m in rows])
    out = {}
    for m in rows:
        c = dict(counts.get(m.id, {}))
        mine = c.pop(int(model_id), 0)
        state = ("current" if mine >= m.n_frames else "partial" if mine else
                 "stale" if c else "untracked")
        out[m.name] = TrackState(m.name, state, mine, m.n_frames, int(model_id), c)
    return out


def left_out_recordings(project, talker: str, model_id: int | None = None, *,
                        landmarks: str = "tracked") -> list[LeftOut]:
    """The recordings of ``talker`` (media whose ``source`` it is) that a codebook of model
    ``model_id`` (default the latest stored) from its ``tracked`` landmarks (or the ``user``
    ones) leaves out of its observations, in media order: no alignment, untracked, partly
    tracked, stale (tracked by an older model: re-track), and the held-out ones (projected
    for evaluation, never observed)."""
    from core.shape.dataset import media_source

    if model_id is None:
        models = project.models()
        model_id = models[-1].id if models else -1
    media = [m for m in project.media() if media_source(m) == talker]
    states = track_states(project, model_id, media) if landmarks == "tracked" else {}
    aligned = {mid for (mid,) in project._q("SELECT media_id FROM alignments")}
    out = []
    for m in media:
        st = states.get(m.name)
        if m.id not in aligned:
            out.append(LeftOut(m.name, "no alignment", "no alignment (import it with a phone "
                               "file, word times or a transcript)"))
        elif landmarks == "user":
            n = len(project.annotated_frames(m, "user"))
            if n < m.n_frames:
                out.append(LeftOut(m.name, "partial", f"user landmarks on {n} of "
                                   f"{m.n_frames} frames"))
                continue
        elif st.state != "current":
            reason = {"stale": "stale", "partial": "partial"}.get(st.state, "untracked")
            out.append(LeftOut(m.name, reason, st.describe(), tuple(sorted(st.others)), True))
            continue
        if m.id in aligned and str(m.attributes.get("split", "train")) == "test":
            out.append(LeftOut(m.name, "held out", "held out for evaluation: projected, "
                               "never observed"))
    return out
