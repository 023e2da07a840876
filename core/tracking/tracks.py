"""One media's tracks in the project store: a frame range tracked and stored
(:func:`track_range`, :func:`track_media`), the stored tracks read back (:func:`load_track`)
and what they cover (:func:`coverage`), how a media is cut into chunks (:func:`plan_chunks`)
and where each chunk starts. :mod:`core.tracking.batch` runs many of them in parallel; its
docstring describes the storage, the chunks and resuming.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Mapping

import numpy as np

from core.media.progress import CancelFn, ProgressFn, Reporter
from core.model.face_model import FaceModel
from core.shape.dataset import media_source
from core.tracking.learn import _annotated_rows, learn_thresholds, model_sources
from core.tracking.tracker import (CHECKS, FAILED, FLAG_NAMES, Thresholds, Tracker, TrackSettings,
                                   mean_pose_start)

__all__ = ["track_media", "track_range", "TrackSummary", "load_track", "plan_chunks",
           "store_chunks", "coverage", "TrackError"]


class TrackError(ValueError):
    """Tracking cannot start (no model, unknown media, unreachable scheduler...)."""


# ----------------------------------------------------------------------------- one media
@dataclass
class TrackSummary:
    """What tracking one media (or some chunks of it) did: frames tracked, tracking seconds
    (fitting, not storing), counts per flag name (and of annotated frames), ``flagged_frames``
    (any of HIGH_ERROR, OUTLIER, JUMP, FAILED), the error sum / count over the non-annotated
    frames, the chunks ``[start, stop)`` and the track row ids written."""

    media: str
    frames: int = 0
    seconds: float = 0.0
    flagged: dict = field(default_factory=lambda: dict.fromkeys(FLAG_NAMES.values(), 0))
    flagged_frames: int = 0
    error_sum: float = 0.0
    error_count: int = 0
    chunks: list = field(default_factory=list)
    track_ids: list = field(default_factory=list)

    fps = property(lambda self: self.frames / self.seconds if self.seconds > 0 else 0.0)
    mean_error = property(lambda self: self.error_sum / self.error_count
                          if self.error_count else None)

    def add(self, other: "TrackSummary") -> "TrackSummary":
        """Accumulate another summary of the same media (in place)."""
        for f in fields(self)[1:]:
            a, b = getattr(self, f.name), getattr(other, f.name)
            setattr(self, f.name, {k: a.get(k, 0) + b.get(k, 0) for k in {**a, **b}}
                    if isinstance(a, dict) else a + b)
        self.chunks.sort()
        return self

    def to_dict(self) -> dict:
        d = asdict(self)
        me = self.mean_error
        d.update(seconds=round(self.seconds, 4), fps=round(self.fps, 2),
                 mean_error=None if me is None else round(me, 4))
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> "TrackSummary":
        return cls(**{f.name: d[f.name] for f in fields(cls)})


class _Frames:
    """``frame(i)`` / ``len`` of a project media (videos decode sequentially, kept open)."""

    def __init__(self, project, media):
        self.project, self.media = project, media

    def frame(self, i: int) -> np.ndarray:
        return self.project.read_frame(self.media, i)

    def __len__(self) -> int:
        return self.media.n_frames


def _part(rep: Reporter, a: float, b: float) -> ProgressFn | None:
    """A progress callback for the part [a, b] of ``rep`` that also checks its cancel."""
    return rep.sub(a, b).step if rep.progress or rep.cancel else None


def _tag(model_row) -> str:
    return f"track:model={model_row.id}"


def _starts(project, model: FaceModel, media: list) -> dict[str, tuple[dict, np.ndarray]]:
    """Per media name: ({frame: (N, 2) user points, partly placed ones too}, fallback), the
    fallback being the mean shape at the mean pose of the annotated frames of the *other*
    media of the same talker, else of the model's talkers, else of its training frames.
    One pass over the annotations; media without annotations of their own share one mean."""
    rows = _annotated_rows(model, project, complete=False)
    ann: dict[int, dict] = {}
    for m, f, p in rows:
        ann.setdefault(m.id, {})[f] = p
    full = [(m, p) for m, _, p in rows if np.isfinite(p).all()]
    own = {m.id for m, _ in full}
    cache: dict = {}
    theirs = model_sources(project, model) or set()

    def fallback(m) -> np.ndarray:
        for sources in ({media_source(m)}, theirs):
            key = (tuple(sorted(sources)), m.id if m.id in own else None)
            if key not in cache:
                others = [p for o, p in full if o.id != m.id and media_source(o) in sources]
                cache[key] = mean_pose_start(model, others) if others else None
            if cache[key] is not None:
                return cache[key]
        if None not in cache:
            cache[None] = mean_pose_start(model)
        return cache[None]
    return {m.name: (ann.get(m.id, {}), fallback(m)) for m in media}


def plan_chunks(start: int, stop: int, annotated, chunk_frames: int) -> list[tuple[int, int]]:
    """Cut ``[start, stop)`` into chunks of about ``chunk_frames`` (one chunk up to 1.5 x),
    boundaries moved onto an annotated frame within a quarter chunk."""
    chunk = max(int(chunk_frames), 1)
    ann = np.asarray(annotated, np.int64)
    bounds, pos = [int(start)], int(start)
    while stop - pos > 1.5 * chunk:
        nominal = pos + chunk
        near = ann[(np.abs(ann - nominal) <= chunk // 4) & (ann > pos) & (ann < stop)]
        pos = int(near[np.argmin(np.abs(near - nominal))]) if len(near) else nominal
        bounds.append(pos)
    return list(zip(bounds, bounds[1:] + [int(stop)]))


def store_chunks(start: int, stop: int, annotated, settings: TrackSettings) -> list:
    """The chunks ``[a, b)`` a range is tracked and stored in: cut at ``chunk_frames`` (the
    batch's tasks), each cut again at ``store_frames`` (what a kill can lose)."""
    ann = sorted(annotated)
    store = max(1, min(int(getattr(settings, "store_frames", 0) or settings.chunk_frames),
                       int(settings.chunk_frames)))
    return [c for a, b in plan_chunks(start, stop, ann, settings.chunk_frames)
            for c in plan_chunks(a, b, ann, store)]


def track_range(project, tracker: Tracker, model_row, media, start: int = 0,
                stop: int | None = None, *, progress: ProgressFn | None = None,
                cancel: CancelFn | None = None, starts: tuple | None = None,
                resume: bool = False) -> TrackSummary:
    """Track frames ``[start, stop)`` of ``media`` chunk by chunk (:func:`store_chunks`),
    storing each chunk as it finishes (module docstring); each chunk starts from the previous
    one's last fit, or the stored fit of the frame before it. ``starts``: the media's
    :func:`_starts` when the caller has them (batch tasks). ``resume``: leave out the frames
    this model's track rows already cover (a task run again after its worker died)."""
    from core.store.records import Media
    m = media if isinstance(media, Media) else project.get_media(media)
    stop = m.n_frames if stop is None else min(int(stop), m.n_frames)
    rep = Reporter(progress, cancel)
    model, tag = tracker.model, _tag(model_row)
    ann, fallback = starts if starts is not None else _starts(project, model, [m])[m.name]
    scheme = model.scheme.name if model.scheme is not None else "ibug68"
    todo = [(int(start), stop)]
    if resume:
        done = _tracked_mask(project, m, model_row.id)[int(start):stop]
        todo = [(int(start) + a, int(start) + b) for a, b in _ranges(~done)]
    chunks = [c for a, b in todo for c in store_chunks(a, b, ann, tracker.settings)]
    summary, initial = TrackSummary(m.name), None
    for j, (a, b) in enumerate(chunks):
        if j and chunks[j - 1][1] != a:     # a gap (resumed): start from what is stored
            initial = None
        if initial is None and a > 0 and a not in ann:
            prev = project.get_landmarks(m, a - 1, "predicted")
            if prev is not None and prev.source == tag and np.isfinite(prev.points).all():
                initial = prev.points
        res = tracker.track(_Frames(project, m), a, b, ann,
                            _part(rep, j / len(chunks), (j + 1) / len(chunks)),
                            initial=initial, fallback=fallback)
        lm = np.where(np.isfinite(res.landmarks), res.landmarks, np.nan)
        project.set_many_landmarks(((m.id, int(f), p) for f, p in zip(res.frames, lm)),
                                   provenance="predicted", scheme=scheme, source=tag)
        settings = {"model_id": model_row.id, "model_name": model_row.name, "start": a,
                    "stop": b, "seconds": round(res.seconds, 4),
                    "thresholds": tracker.thresholds.to_dict(), **tracker.settings.to_dict()}
        row = project.add_track(m, res.arrays(), model=model_row, settings=settings)
        initial = None if (len(res.flags) == 0 or res.flags[-1] & FAILED) else lm[-1]
        summary.add(chunk_summary(m.name, res.arrays(), res.seconds, a, b, row.id))
    return summary


def chunk_summary(media: str, arrays: Mapping[str, np.ndarray], seconds: float, start: int,
                  stop: int, track_id: int) -> TrackSummary:
    """The :class:`TrackSummary` of one stored chunk from its track arrays (``frames``,
    ``flags``, ``error``, ``annotated``)."""
    flags, error = np.asarray(arrays["flags"]), np.asarray(arrays["error"])
    annotated = np.asarray(arrays["annotated"], bool)
    err = error[~annotated & np.isfinite(error)]
    flagged = {name: int(((flags & bit) > 0).sum()) for bit, name in FLAG_NAMES.items()}
    flagged["annotated"] = int(annotated.sum())
    return TrackSummary(media, len(arrays["frames"]), float(seconds), flagged,
                        int(((flags & (CHECKS | FAILED)) > 0).sum()), float(err.sum()),
                        len(err), [[start, stop]], [track_id])


def stored_chunk(project_dir, model_id: int, media: str, start: int, stop: int) -> dict | None:
    """The summary (:meth:`TrackSummary.to_dict`) of a task ``[start, stop)`` of ``media``
    whose every frame track rows of model ``model_id`` inside it already cover (a task whose
    worker died after storing it, in one or several stored chunks), or None."""
    from core.store.project import Project
    with Project.open(project_dir) as p:
        total, covered = TrackSummary(media), np.zeros(stop - start, bool)
        for t in p.tracks(media):
            st = t.settings
            a, b = st.get("start"), st.get("stop")
            if t.model_id == model_id and a is not None and start <= a and b <= stop:
                covered[a - start:b - start] = True
                total.add(chunk_summary(media, p.get_arrays(t.arrays_hash),
                                        st.get("seconds", 0.0), a, b, t.id))
        return total.to_dict() if covered.all() else None


def _model_row(project, model):
    from core.store.records import ModelRow
    if isinstance(model, ModelRow):
        return model
    if model is None:
        rows = project.models()
        if not rows:
            raise TrackError(f"{project.directory}: no model in the project; train one first "
                             "(workbench train PROJECT)")
        return rows[-1]
    if isinstance(model, str) and model.isdigit() and model not in {m.name for m in
                                                                    project.models()}:
        model = int(model)                          # "--model 3": the id
    return project.get_model(model)


_FITTERS: dict[tuple, list] = {}


def _model_and_fitter(project, row, s: TrackSettings, *, fit: bool = True, retry: bool = False):
    """The stored model and (``fit``) its fitter, (``retry``) its retry fitter or None, kept
    per process (building a fitter takes ~0.5 s, the simultaneous retry fitter ~1 s):
    returns (model, fitter) or (model, fitter, retry fitter)."""
    key = (str(project.directory), row.id, row.file_hash, s.algorithm, s.n_levels,
           s.max_iters, s.eps, s.shape_variance)
    if key not in _FITTERS:
        while len(_FITTERS) >= 2:
            _FITTERS.pop(next(iter(_FITTERS)))
        _FITTERS[key] = [project.load_model(row), None, None, False]
    e = _FITTERS[key]
    if (fit or retry) and e[1] is None:
        e[1] = s.fitter(e[0])
    r = s.retry_algorithm
    if retry and not e[3]:
        e[2], e[3] = (s.fitter(e[0], r) if r and r != s.algorithm else None), True
    return (e[0], e[1], e[2]) if retry else (e[0], e[1])


def _open(project_dir):
    from core.store.project import Project
    if isinstance(project_dir, Project):
        return project_dir, False
    d = Path(project_dir)
    if not Project.is_project(d) and (d / "project.json").exists():
        return Project.create_from_sample(d), True
    return Project.open(d), True


def track_media(project_dir, media_name: str, *, model=None,
                settings: TrackSettings | Mapping | None = None, start: int = 0,
                stop: int | None = None, progress: ProgressFn | None = None,
                cancel: CancelFn | None = None,
                thresholds: Thresholds | None = None) -> TrackSummary:
    """Track one media of a project with its latest (or the named / given) model, learning
    the thresholds first unless given, and store the results chunk by chunk.

    Parameters
    ----------
    project_dir : the project folder (or an open :class:`core.store.Project` of this thread).
    media_name : media name or id.
    model : model name, id or ModelRow (default the latest stored).
    settings : :class:`core.tracking.TrackSettings` or a dict of its fields.
    start, stop : frame range (default the whole media).
    """
    project, owned = _open(project_dir)
    try:
        rep = Reporter(progress, cancel)
        row = _model_row(project, model)
        s = TrackSettings.coerce(settings)
        fm, fitter, retry = _model_and_fitter(project, row, s, retry=True)
        if thresholds is None:
            thresholds = learn_thresholds(fm, project, settings=s, fitter=fitter,
                                          progress=_part(rep, 0.0, 0.1))
        tracker = Tracker(fm, s, thresholds, fitter=fitter, retry_fitter=retry)
        return track_range(project, tracker, row, media_name, start, stop,
                           progress=_part(rep, 0.1, 1.0))
    finally:
        if owned:
            project.close()


_PER_FRAME = ("frames", "landmarks", "p", "q", "error", "mahalanobis", "jump", "flags",
              "converged", "annotated")


def load_track(project, media, model=None) -> dict[str, np.ndarray] | None:
    """The stored track of a media as one set of arrays (frames sorted; where track rows
    overlap the latest wins), for ``model`` (name / id / row; default the model of the latest
    track row). ``thresholds`` is the latest row's. None if there is no track."""
    rows = project.tracks(media)
    if model is not None:
        mid = _model_row(project, model).id
        rows = [r for r in rows if r.model_id == mid]
    elif rows:
        rows = [r for r in rows if r.model_id == rows[-1].model_id]
    if not rows:
        return None
    arrs = [project.get_arrays(r.arrays_hash, verify=False) for r in rows]
    for a in arrs:                          # rows written before the ``annotated`` array
        a.setdefault("annotated", np.zeros(len(a["frames"]), bool))
    cat = {k: np.concatenate([a[k] for a in arrs]) for k in _PER_FRAME}
    fr = cat["frames"]
    last = len(fr) - 1 - np.unique(fr[::-1], return_index=True)[1]
    out = {k: v[last] for k, v in cat.items()}
    out["thresholds"] = arrs[-1].get("thresholds", np.full(3, np.nan))
    return out


def _ranges(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[start, stop)`` runs of True in a boolean array."""
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(np.int8), 0]))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])]


def _tracked_mask(project, media, model_id: int) -> np.ndarray:
    m = project.get_media(media)
    done = np.zeros(m.n_frames, bool)
    for t in project.tracks(m):
        if t.model_id == model_id and "start" in t.settings and "stop" in t.settings:
            done[int(t.settings["start"]):int(t.settings["stop"])] = True
    return done


def coverage(project, media, model_id: int) -> list[tuple[int, int]]:
    """Merged ``[start, stop)`` ranges of the media tracked by model ``model_id``."""
    return _ranges(_tracked_mask(project, media, model_id))


# ----------------------------------------------------------------------------- batch
