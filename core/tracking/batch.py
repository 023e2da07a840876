"""Tracking the media of a project (:mod:`core.tracking.tracker` does the per-frame work):
thresholds learned from its annotated frames (:mod:`core.tracking.learn`), results stored
chunk by chunk, whole videos and chunks of long ones in parallel processes or on a Dask cluster,
and resuming what was stored.

Storage: each chunk writes its predicted landmark sets (``set_many_landmarks``, provenance
``predicted``, source ``track:model=<id>``, every frame -- annotated ones with the user's
points; the store never touches the user sets) and *then* one track row (``add_track``: the
arrays of :meth:`core.tracking.TrackResult.arrays`; settings JSON: model id and name, the chunk's
``start`` / ``stop``, thresholds, tracker settings, seconds). The track row is the commit
marker: a chunk killed before it is written is tracked again.

Chunks: a media of more than 1.5 x ``chunk_frames`` frames is cut into chunks of about
``chunk_frames``, a boundary within a quarter chunk of an annotated frame moved onto it. A
chunk starts from the stored predicted landmarks of the frame before it (this model's, from an
earlier chunk or run), else the nearest annotated frame, else the mean shape at the mean pose
of the project's annotated frames (so parallel chunks may differ slightly from a serial run).

Resume: the granularity is the chunk. A media whose track rows *of the same model* cover every
frame is skipped (``force`` re-tracks it); otherwise only the ranges no track row covers are
tracked. Cancelling stops at the next finished chunk (the next frame with one worker); running
chunks finish and are stored, the others never start.

Workers: ``workers`` > 1 runs a ``ProcessPoolExecutor`` (spawned processes, so a script calling
it needs the ``if __name__ == "__main__":`` guard); ``scheduler`` the
same tasks on a Dask cluster (``distributed.Client(address)``; its workers must see the project
folder at the same path). Each task opens its own :class:`core.store.Project` (SQLite WAL, busy
timeouts) and writes its own results; a process keeps its model and fitter between tasks.
"""
from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Mapping

import numpy as np

from core.fitting.fitter import AAMFitter
from core.media.progress import CancelFn, Cancelled, ProgressFn, Reporter
from core.model.face_model import FaceModel
from core.shape.dataset import media_source
from core.tracking.learn import _annotated_rows, learn_thresholds, model_sources
from core.tracking.tracker import (CHECKS, FAILED, FLAG_NAMES, Thresholds, Tracker, TrackSettings,
                                   mean_pose_start)

__all__ = ["track_media", "track_range", "TrackSummary", "load_track", "run_batch", "run_chunk",
           "plan_chunks", "coverage", "TrackError"]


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


def _fallback(project, model: FaceModel, media) -> np.ndarray:
    """Mean shape at the mean pose of the annotated frames of the other media of the same
    talker, else of the model's talkers, else of the model's training frames."""
    for sources in ({media_source(media)}, model_sources(project, model)):
        shapes = [p for m, _, p in _annotated_rows(model, project, sources=sources or set())
                  if m.id != media.id]
        if shapes:
            return mean_pose_start(model, shapes)
    return mean_pose_start(model)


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


def track_range(project, tracker: Tracker, model_row, media, start: int = 0,
                stop: int | None = None, *, progress: ProgressFn | None = None,
                cancel: CancelFn | None = None) -> TrackSummary:
    """Track frames ``[start, stop)`` of ``media`` chunk by chunk, storing each chunk as it
    finishes (module docstring); a serial run starts each chunk from the previous one."""
    from core.store.records import Media
    m = media if isinstance(media, Media) else project.get_media(media)
    stop = m.n_frames if stop is None else min(int(stop), m.n_frames)
    rep = Reporter(progress, cancel)
    model, tag = tracker.model, _tag(model_row)
    ann = {f: p for _, f, p in _annotated_rows(model, project, m, complete=False)}
    fallback = _fallback(project, model, m)
    scheme = model.scheme.name if model.scheme is not None else "ibug68"
    chunks = plan_chunks(start, stop, sorted(ann), tracker.settings.chunk_frames)
    summary, initial = TrackSummary(m.name), None
    for j, (a, b) in enumerate(chunks):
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
        err = res.error[~res.annotated & np.isfinite(res.error)]
        flagged = {name: int(((res.flags & bit) > 0).sum()) for bit, name in FLAG_NAMES.items()}
        flagged["annotated"] = int(res.annotated.sum())
        summary.add(TrackSummary(
            m.name, len(res.frames), res.seconds, flagged,
            int(((res.flags & (CHECKS | FAILED)) > 0).sum()), float(err.sum()), len(err),
            [[a, b]], [row.id]))
    return summary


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


_FITTERS: dict[tuple, tuple[FaceModel, AAMFitter]] = {}


def _model_and_fitter(project, row, s: TrackSettings) -> tuple[FaceModel, AAMFitter]:
    """The stored model and its fitter, kept per process (building a fitter takes ~1 s)."""
    key = (str(project.directory), row.id, row.file_hash, s.algorithm, s.n_levels,
           s.max_iters, s.eps)
    if key not in _FITTERS:
        while len(_FITTERS) >= 2:
            _FITTERS.pop(next(iter(_FITTERS)))
        model = project.load_model(row)
        _FITTERS[key] = (model, s.fitter(model))
    return _FITTERS[key]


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
        fm, fitter = _model_and_fitter(project, row, s)
        if thresholds is None:
            thresholds = learn_thresholds(fm, project, settings=s, fitter=fitter,
                                          progress=_part(rep, 0.0, 0.1))
        tracker = Tracker(fm, s, thresholds, fitter=fitter)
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
def run_chunk(project_dir: str, model_id: int, settings: dict, thresholds: dict, media: str,
              start: int, stop: int, progress: ProgressFn | None = None,
              cancel: CancelFn | None = None) -> dict:
    """One batch task (run in a worker process): track ``[start, stop)`` of ``media`` and
    store it; returns :meth:`TrackSummary.to_dict`. Arguments are plain data (paths, ids)."""
    from core.store.project import Project
    with Project.open(project_dir) as project:
        row = project.get_model(int(model_id))
        s = TrackSettings.coerce(settings)
        fm, fitter = _model_and_fitter(project, row, s)
        tracker = Tracker(fm, s, Thresholds.from_dict(thresholds), fitter=fitter)
        return track_range(project, tracker, row, media, start, stop, progress=progress,
                           cancel=cancel).to_dict()


def _execute(tasks, args, workers: int, scheduler: str | None, rep: Reporter, total: int):
    """Run the tasks; yields (task, summary dict or None, error message or None)."""
    done = [0]

    def note(t):
        done[0] += t[2] - t[1]
        rep.step(done[0] / max(total, 1), f"tracked {t[0]} {t[1]}-{t[2]}")

    if workers <= 1 and not scheduler:              # in this process, per-frame progress
        for t in tasks:
            a, b = done[0] / max(total, 1), (done[0] + t[2] - t[1]) / max(total, 1)
            try:
                yield t, run_chunk(*args, *t, progress=_part(rep, a, b)), None
            except Cancelled:
                raise
            except Exception as exc:              # one task's failure does not stop the rest
                yield t, None, f"{type(exc).__name__}: {exc}"
            note(t)
        return
    if scheduler:
        try:
            from distributed import Client, as_completed
            pool = Client(scheduler, timeout="30s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise TrackError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
        futs = {pool.submit(run_chunk, *args, *t, pure=False): t for t in tasks}
        stop = lambda: pool.cancel(list(futs))             # noqa: E731
    else:
        import multiprocessing
        from concurrent.futures import as_completed

        from core.fitting.blas import pin_process  # one BLAS thread per worker process
        pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=pin_process)
        futs = {pool.submit(run_chunk, *args, *t): t for t in tasks}
        stop = lambda: [f.cancel() for f in futs]          # noqa: E731
    try:
        for fut in as_completed(list(futs)):
            try:
                res, err = fut.result(), None
            except Exception as exc:
                res, err = None, f"{type(exc).__name__}: {exc}"
            yield futs[fut], res, err
            note(futs[fut])
    except BaseException:
        stop()
        raise
    finally:
        pool.close() if scheduler else pool.shutdown(wait=True, cancel_futures=True)


def run_batch(project_dir, *, media: list[str] | None = None, model=None,
              settings: TrackSettings | Mapping | None = None, workers: int = 1,
              scheduler: str | None = None, force: bool = False,
              progress: ProgressFn | None = None, cancel: CancelFn | None = None) -> dict:
    """Track media of a project in parallel, resuming what is stored (module docstring).

    ``media``: names (default every media of the model's talkers, :func:`model_sources`).
    Returns the summary: per media ``frames``, ``seconds`` (of fitting), ``fps``, ``flagged``
    counts, ``flagged_frames``, ``mean_error`` (grey levels); ``skipped`` media, task
    ``errors``, ``totals`` (``fps``: frames / wall seconds of the tracking phase, after the
    thresholds were learned)."""
    t0 = time.perf_counter()
    rep = Reporter(progress, cancel)
    project, owned = _open(project_dir)
    try:
        row = _model_row(project, model)
        s = TrackSettings.coerce(settings)
        fm, fitter = _model_and_fitter(project, row, s)
        talkers = model_sources(project, fm)
        targets = [project.get_media(n) for n in media] if media else [
            m for m in project.media() if talkers is None or media_source(m) in talkers]
        thr = learn_thresholds(fm, project, settings=s, fitter=fitter,
                               progress=_part(rep, 0.0, 0.05))
        tasks, skipped = [], []
        for m in targets:
            todo = [(0, m.n_frames)] if force else _ranges(~_tracked_mask(project, m, row.id))
            if not todo:
                skipped.append(m.name)
            ann = project.annotated_frames(m, "user")
            tasks += [(m.name, a, b) for c, d in todo for a, b in plan_chunks(c, d, ann,
                                                                           s.chunk_frames)]
        directory = str(project.directory)
    finally:
        if owned:
            project.close()
    total, t1 = sum(b - a for _, a, b in tasks), time.perf_counter()
    args = (directory, row.id, s.to_dict(), thr.to_dict())
    per: dict[str, TrackSummary] = {}
    errors = []
    for t, res, err in _execute(tasks, args, int(workers or 1), scheduler, rep.sub(0.05, 1.0),
                                total) if tasks else ():
        if err is not None:
            errors.append({"media": t[0], "start": t[1], "stop": t[2], "error": err})
        else:
            per.setdefault(t[0], TrackSummary(t[0])).add(TrackSummary.from_dict(res))
    now = time.perf_counter()
    frames = sum(v.frames for v in per.values())
    err_n = sum(v.error_count for v in per.values())
    rep.step(1.0, f"tracked {frames} frames")
    drop = ("media", "error_sum", "error_count")
    return {"project": directory, "model": row.name, "model_id": row.id,
            "workers": int(workers or 1), "scheduler": scheduler, "thresholds": thr.to_dict(),
            "media": {k: {x: v for x, v in d.to_dict().items() if x not in drop}
                      for k, d in per.items()},
            "skipped": skipped, "errors": errors,
            "totals": {"media_tracked": len(per), "media_skipped": len(skipped),
                       "frames": frames, "wall_seconds": round(now - t0, 3),
                       "tracking_wall_seconds": round(now - t1, 3),
                       "fps": round(frames / (now - t1), 2) if now > t1 else 0.0,
                       "tracking_seconds": round(sum(v.seconds for v in per.values()), 3),
                       "flagged_frames": sum(v.flagged_frames for v in per.values()),
                       "mean_error": round(sum(v.error_sum for v in per.values()) / err_n, 4)
                       if err_n else None}}
