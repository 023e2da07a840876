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

Chunks: a media of more than 1.5 x ``chunk_frames`` frames is cut into tasks of about
``chunk_frames``, a boundary within a quarter chunk of an annotated frame moved onto it; a task
is tracked and stored in chunks of about ``store_frames`` (125) cut the same way, each
continuing from the previous chunk's last fit, so a kill loses at most the chunk in hand (a
900-frame clip is one task of 7 stored chunks). A task starts from the stored predicted landmarks of the frame before it (this model's, from an
earlier chunk or run), else the nearest annotated frame, else the mean shape at the mean pose
of the project's annotated frames (so parallel chunks may differ slightly from a serial run).

Resume: the granularity is the stored chunk. A media whose track rows *of the same model* cover every
frame is skipped (``force`` re-tracks it); otherwise only the ranges no track row covers are
tracked, so a run killed at any point (SIGKILL included) and started again ends with every
frame covered by exactly one track row (a chunk killed between its landmarks and its track row
is tracked again and its landmarks overwritten). A resumed run keeps the thresholds of the
latest track row of the model tracked with the same settings instead of learning them again
(``force`` learns them). Cancelling stops at the next finished chunk (the next frame with one
worker); running chunks finish and are stored, the others never start.

Unreadable media: before anything runs, every video to track (and, when the thresholds are
learned, every video of the talker, which learning samples) is opened; a missing, non-video or
shortened file (fewer frames than when it was imported) is reported in ``errors`` by name
without a task, and learning does not see it. A chunk failing later (a decoding error half-way)
is reported likewise; the other media are tracked all the same.

Workers: ``workers`` > 1 runs a ``ProcessPoolExecutor`` (spawned processes, so a script calling
it needs the ``if __name__ == "__main__":`` guard), started before the thresholds are learned so
that spawning and building the fitters overlap the learning; ``scheduler`` the same tasks on a
Dask cluster (``distributed.Client(address)``; its workers must see the project folder at the
same path), ``scheduler="local"`` on a ``distributed.LocalCluster`` of ``workers`` (default 2)
single-threaded processes started for the run. Each worker process limits BLAS and OpenCV to
one thread (:func:`core.fitting.blas.pin_process`) and decodes video on one
(:func:`core.media.video.set_decode_threads`). Each task opens its own :class:`core.store.Project`
(SQLite WAL, busy timeouts) and writes its own results; a process keeps its model, fitter and
retry fitter between tasks, and gets each media's start shapes (annotated frames, fallback)
from the planning process with the task.
"""
from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from typing import Callable, Mapping

from core.media.progress import CancelFn, Cancelled, ProgressFn, Reporter
from core.shape.dataset import media_source
from core.tracking.learn import learn_thresholds, model_sources
from core.tracking.tracker import Thresholds, Tracker, TrackSettings
from core.tracking.tracks import (TrackError, TrackSummary, _model_and_fitter, _model_row, _open,
                                  _part, _ranges, _starts, _tracked_mask, coverage, load_track,
                                  plan_chunks, stored_chunk, track_media, track_range)

#: Dask's nannies set MALLOC_TRIM_THRESHOLD_=65536 in their workers' environment; setting it
#: at all turns off glibc's dynamic mmap threshold, so every array above 128 KiB is a fresh
#: mmap whose pages are faulted in and zeroed again: half the CPU time in the kernel, 150
#: instead of 230 frames/s. A LocalCluster started here leaves it unset; on any cluster each
#: worker also fixes the thresholds itself (:func:`_heap_arrays`).
_TRIM_KEY = "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_"
_DASK_TRIM = "65536"


def _drop_dask_trim() -> None:
    """Remove the MALLOC_TRIM_THRESHOLD_ an earlier Dask nanny of this process left in its
    environment (nannies ``os.environ.update`` it before spawning), so workers spawned now
    (Dask's or the process pool's) do not inherit it; a value the user set is kept."""
    import os
    if os.environ.get("MALLOC_TRIM_THRESHOLD_") == _DASK_TRIM:
        del os.environ["MALLOC_TRIM_THRESHOLD_"]

__all__ = ["track_media", "track_range", "TrackSummary", "load_track", "run_batch", "run_chunk",
           "plan_chunks", "coverage", "TrackError"]


def run_chunk(project_dir: str, model_id: int, settings: dict, thresholds: dict, media: str,
              start: int, stop: int, progress: ProgressFn | None = None,
              cancel: CancelFn | None = None, starts: tuple | None = None,
              resume: bool = True) -> dict:
    """One batch task (run in a worker process): track ``[start, stop)`` of ``media`` and
    store it; returns :meth:`TrackSummary.to_dict`. Arguments are plain data (paths, ids,
    ``starts``: ({frame: points}, fallback) of the media, looked up when None). ``resume``:
    skip the store chunks already stored (False when the run is forced)."""
    from core.store.project import Project
    with Project.open(project_dir) as project:
        row = project.get_model(int(model_id))
        s = TrackSettings.coerce(settings)
        fm, fitter, retry = _model_and_fitter(project, row, s, retry=True)
        tracker = Tracker(fm, s, Thresholds.from_dict(thresholds), fitter=fitter,
                          retry_fitter=retry)
        return track_range(project, tracker, row, media, start, stop, progress=progress,
                           cancel=cancel, starts=starts, resume=resume).to_dict()


def _pin_worker() -> None:
    """A worker process's threads: one for BLAS and OpenCV (:func:`pin_process`), one for
    decoding video (:func:`core.media.video.set_decode_threads`): one worker per core."""
    from core.fitting.blas import pin_process
    from core.media.video import set_decode_threads
    pin_process()
    set_decode_threads(1)


def _warm(project_dir: str, model_id: int, settings: dict) -> None:
    """Worker start-up: one BLAS, OpenCV and decoding thread, the model and both fitters
    built (while the planning process learns the thresholds)."""
    from core.store.project import Project
    _pin_worker()
    with Project.open(project_dir) as project:
        _model_and_fitter(project, project.get_model(int(model_id)),
                          TrackSettings.coerce(settings), retry=True)


_MALLOPT_DONE = False
#: how many times a broken process pool is replaced in one run (:meth:`_Workers._run_pool`).
POOL_RESTARTS = 2


def _heap_arrays() -> None:
    """Undo the effect of MALLOC_TRIM_THRESHOLD_ in a Dask worker we did not start (see
    :data:`_TRIM_KEY`): glibc's ``mallopt`` fixes the mmap threshold at 32 MiB (the dynamic
    threshold's ceiling) and the trim threshold at 64 MiB, so per-frame arrays come from the
    heap and are reused. Once per process; nothing where libc has no mallopt."""
    global _MALLOPT_DONE
    if _MALLOPT_DONE:
        return
    _MALLOPT_DONE = True
    import ctypes
    import ctypes.util
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        m_trim_threshold, m_mmap_threshold = -1, -3
        libc.mallopt(m_mmap_threshold, 32 << 20)
        libc.mallopt(m_trim_threshold, 64 << 20)
    except (OSError, AttributeError):
        pass


def _dask_chunk(*args) -> dict:
    """:func:`run_chunk` on a Dask worker: BLAS limited to one thread and heap allocation as
    in a process-pool worker first."""
    _pin_worker()
    _heap_arrays()
    return run_chunk(*args)


class _Workers:
    """Where the tasks run: this process (``workers`` <= 1), a spawned process pool, a Dask
    scheduler, or (``scheduler="local"``) a LocalCluster started here. Started (and warmed,
    :func:`_warm`) on construction; :meth:`run` yields (task, summary or None, error or None)."""

    def __init__(self, workers: int, scheduler: str | None, warm: tuple):
        self.workers, self.scheduler, self.cluster, self.pool = workers, scheduler, None, None
        if scheduler:
            try:
                from distributed import Client
                if scheduler == "local":             # its workers: no statistical profiler
                    import logging

                    import dask
                    from distributed import LocalCluster
                    _drop_dask_trim()
                    with dask.config.set({"distributed.worker.profile.enabled": False,
                                          _TRIM_KEY: None}):
                        self.cluster = LocalCluster(
                            n_workers=max(workers, 1), processes=True, threads_per_worker=1,
                            dashboard_address=None, silence_logs=logging.ERROR)
                    self.pool = Client(self.cluster)
                else:
                    self.pool = Client(scheduler, timeout="30s")
            except (OSError, TimeoutError, ValueError, ImportError) as exc:
                self.close()
                what = ("start a Dask LocalCluster" if scheduler == "local" else
                        f"reach the Dask scheduler {scheduler}")
                raise TrackError(f"cannot {what}: {exc}") from None
            self.warming = [self.pool.submit(_warm, *warm, workers=[w], pure=False,
                                             allow_other_workers=False)
                            for w in self.pool.scheduler_info()["workers"]]
        elif workers > 1:
            self._warm_args = warm
            self._new_pool()

    def _new_pool(self) -> None:
        """A spawned process pool of ``workers``, each warmed (:func:`_warm`)."""
        import multiprocessing

        _drop_dask_trim()                   # one BLAS / OpenCV / decoding thread per worker
        self.pool = ProcessPoolExecutor(self.workers, initializer=_pin_worker,
                                        mp_context=multiprocessing.get_context("spawn"))
        self.warming = [self.pool.submit(_warm, *self._warm_args) for _ in range(self.workers)]

    @property
    def address(self) -> str | None:
        return self.cluster.scheduler_address if self.cluster is not None else self.scheduler

    def run(self, tasks, args, starts, rep: Reporter, total: int, resume: bool = True):
        done = [0]

        def note(t):
            done[0] += t[2] - t[1]
            rep.step(done[0] / max(total, 1), f"tracked {t[0]} {t[1]}-{t[2]}")

        if self.pool is None:                        # in this process, per-frame progress
            for t in tasks:
                a, b = done[0] / max(total, 1), (done[0] + t[2] - t[1]) / max(total, 1)
                try:
                    yield t, run_chunk(*args, *t, progress=_part(rep, a, b),
                                       starts=starts[t[0]], resume=resume), None
                except Cancelled:
                    raise
                except Exception as exc:          # one task's failure does not stop the rest
                    yield t, None, f"{type(exc).__name__}: {exc}"
                note(t)
            return
        if not self.scheduler:
            yield from self._run_pool(tasks, args, starts, note,
                                      lambda m: rep.step(done[0] / max(total, 1), m), resume)
            return
        from distributed import as_completed
        futs = {self.pool.submit(_dask_chunk, *args, *t, None, None, starts[t[0]], resume,
                                 pure=False): t for t in tasks}
        try:
            for fut in as_completed(list(futs)):
                try:
                    res, err = fut.result(), None
                except Exception as exc:
                    res, err = None, f"{type(exc).__name__}: {exc}"
                yield futs[fut], res, err
                note(futs[fut])
        except BaseException:
            self.pool.cancel(list(futs))
            raise

    def _run_pool(self, tasks, args, starts, note, say, resume: bool = True):
        """The process pool's :meth:`run`. A worker that dies (killed, out of memory, a
        crash) breaks the whole pool: of the tasks lost with it, those a worker stored before
        the break are taken from the store, the others run again on a new pool, up to
        :data:`POOL_RESTARTS` times, then reported as errors."""
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        pending, restarts = list(tasks), 0
        while pending:
            futs, lost = {}, []
            for t in pending:
                try:
                    futs[self.pool.submit(run_chunk, *args, *t, starts=starts[t[0]],
                                          resume=resume)] = t
                except BrokenProcessPool:
                    lost.append(t)
            try:
                for fut in as_completed(list(futs)):
                    try:
                        res, err = fut.result(), None
                    except BrokenProcessPool:
                        lost.append(futs[fut])
                        continue
                    except Exception as exc:
                        res, err = None, f"{type(exc).__name__}: {exc}"
                    yield futs[fut], res, err
                    note(futs[fut])
            except BaseException:
                for f in futs:
                    f.cancel()
                raise
            kept = []                # a lost task whose worker stored it before the pool broke
            for t in lost:
                res = stored_chunk(args[0], args[1], *t)
                if res is None:
                    kept.append(t)
                else:
                    yield t, res, None
                    note(t)
            lost = kept
            if not lost:
                return
            restarts += 1
            if restarts > POOL_RESTARTS:
                for t in lost:
                    yield t, None, (f"a worker process died while tracking it ({restarts} "
                                    "times: killed, out of memory or crashed)")
                    note(t)
                return
            say(f"a worker process died: {len(lost)} chunks again on a new pool")
            self.pool.shutdown(wait=False, cancel_futures=True)
            self._new_pool()
            pending = lost

    def close(self) -> None:
        if self.scheduler and self.pool is not None:
            self.pool.close()
        elif self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
        if self.cluster is not None:
            self.cluster.close()
        self.pool = self.cluster = None


def _unreadable(project, media) -> dict[int, str]:
    """{media id: why} of the videos that cannot be tracked: missing or unreadable files, or
    fewer frames than when imported (truncated or replaced since)."""
    from core.media.video import VideoError, VideoReader
    bad = {}
    for m in media:
        if m.kind != "video":
            continue
        try:
            with VideoReader(project.media_path(m)) as r:
                n = len(r)
        except (VideoError, OSError, ValueError) as exc:
            bad[m.id] = str(exc)
            continue
        if n < m.n_frames:
            bad[m.id] = (f"{project.media_path(m)}: {n} frames in the file, {m.n_frames} when "
                         "it was imported (truncated or replaced since?)")
    return bad


class _Without:
    """The project without some media (unreadable ones: threshold learning must not read
    them); every other attribute is the project's."""

    def __init__(self, project, ids):
        self._project, self._ids = project, set(ids)

    def media(self):
        return [m for m in self._project.media() if m.id not in self._ids]

    def __getattr__(self, name):
        return getattr(self._project, name)


def _stored_thresholds(project, row, s: TrackSettings) -> Thresholds | None:
    """The thresholds of the latest track row of model ``row`` tracked with the settings ``s``
    (``chunk_frames`` and ``store_frames`` aside), or None."""
    want = {k: v for k, v in s.to_dict().items() if k not in ("chunk_frames", "store_frames")}
    for t in reversed(project.tracks()):
        if t.model_id == row.id and "thresholds" in t.settings and all(
                t.settings.get(k) == v for k, v in want.items()):
            return Thresholds.from_dict(t.settings["thresholds"])
    return None


def run_batch(project_dir, *, media: list[str] | None = None, model=None,
              settings: TrackSettings | Mapping | None = None, workers: int = 1,
              scheduler: str | None = None, force: bool = False,
              progress: ProgressFn | None = None, cancel: CancelFn | None = None,
              on_plan: Callable[[dict], None] | None = None,
              on_chunk: Callable[[str, int, int, str], None] | None = None) -> dict:
    """Track media of a project in parallel, resuming what is stored (module docstring).

    ``media``: names (default every media of the model's talkers, :func:`model_sources`).
    ``scheduler``: a Dask scheduler address, or "local" for a LocalCluster of ``workers``.
    ``on_plan``: called before any tracking with the plan: ``media`` (to consider), ``done``
    (media already tracked), ``partial`` (media partly tracked), ``chunks`` and ``frames`` to
    go, ``unreadable`` (names), ``thresholds`` ("stored" or "learned"). ``on_chunk(media,
    start, stop, error)``: called as each task ends (error "" if it was stored), and for each
    unreadable media (progress per clip in the GUI).
    Returns the summary: per media ``frames``, ``seconds`` (of fitting), ``fps``, ``flagged``
    counts, ``flagged_frames``, ``mean_error`` (grey levels); ``skipped`` media, task
    ``errors`` (media, start, stop, error), ``failed`` (names of the media with an error),
    ``totals`` (``fps``: frames / wall seconds of the tracking phase, after the thresholds
    were learned)."""
    t0 = time.perf_counter()
    rep = Reporter(progress, cancel)
    workers = int(workers or (2 if scheduler == "local" else 1))
    project, owned = _open(project_dir)
    runner = None
    try:
        row = _model_row(project, model)
        s = TrackSettings.coerce(settings)
        fm, _ = _model_and_fitter(project, row, s, fit=False)
        talkers = model_sources(project, fm)
        targets = [project.get_media(n) for n in media] if media else [
            m for m in project.media() if talkers is None or media_source(m) in talkers]
        tasks, skipped, partial = [], [], 0
        for m in targets:
            todo = [(0, m.n_frames)] if force else _ranges(~_tracked_mask(project, m, row.id))
            if not todo:
                skipped.append(m.name)
            partial += bool(todo) and todo != [(0, m.n_frames)]
            ann = project.annotated_frames(m, "user")
            tasks += [(m.name, a, b) for c, d in todo for a, b in plan_chunks(c, d, ann,
                                                                           s.chunk_frames)]
        thr = None if force else _stored_thresholds(project, row, s)
        names = {t[0] for t in tasks}
        check = {m.id: m for m in targets if m.name in names}
        if thr is None:                             # learning samples the talker's videos
            check.update({m.id: m for m in project.media()
                          if talkers is None or media_source(m) in talkers})
        bad = _unreadable(project, check.values())
        errors = [{"media": m.name, "start": 0, "stop": m.n_frames, "error": bad[m.id]}
                  for m in targets if m.id in bad]
        tasks = [t for t in tasks if t[0] not in {e["media"] for e in errors}]
        starts = _starts(project, fm, [m for m in targets if m.id not in bad and
                                       m.name in names])
        if on_plan is not None:
            on_plan({"media": len(targets), "done": len(skipped), "partial": partial,
                     "chunks": len(tasks), "frames": sum(b - a for _, a, b in tasks),
                     "unreadable": [e["media"] for e in errors],
                     "thresholds": "stored" if thr is not None else "learned"})
        directory = str(project.directory)
        if tasks:
            runner = _Workers(workers, scheduler, (directory, row.id, s.to_dict()))
        if thr is None:
            _, fitter = _model_and_fitter(project, row, s)
            thr = learn_thresholds(fm, _Without(project, bad), settings=s, fitter=fitter,
                                   progress=_part(rep, 0.0, 0.05))
    except BaseException:
        if runner is not None:
            runner.close()
        raise
    finally:
        if owned:
            project.close()
    for e in errors if on_chunk is not None else ():
        on_chunk(e["media"], e["start"], e["stop"], e["error"])
    total, t1 = sum(b - a for _, a, b in tasks), time.perf_counter()
    args = (directory, row.id, s.to_dict(), thr.to_dict())
    per: dict[str, TrackSummary] = {}
    try:
        for t, res, err in runner.run(tasks, args, starts, rep.sub(0.05, 1.0), total,
                                      resume=not force) \
                if tasks else ():
            if err is not None:
                errors.append({"media": t[0], "start": t[1], "stop": t[2], "error": err})
            else:
                per.setdefault(t[0], TrackSummary(t[0])).add(TrackSummary.from_dict(res))
            if on_chunk is not None:
                on_chunk(t[0], t[1], t[2], err or "")
        address = runner.address if runner is not None else scheduler
    finally:
        if runner is not None:
            runner.close()
    now = time.perf_counter()
    frames = sum(v.frames for v in per.values())
    err_n = sum(v.error_count for v in per.values())
    rep.step(1.0, f"tracked {frames} frames")
    drop = ("media", "error_sum", "error_count")
    failed = sorted({e["media"] for e in errors})
    return {"project": directory, "model": row.name, "model_id": row.id,
            "workers": workers, "scheduler": address, "thresholds": thr.to_dict(),
            "media": {k: {x: v for x, v in d.to_dict().items() if x not in drop}
                      for k, d in per.items()},
            "skipped": skipped, "errors": errors, "failed": failed,
            "totals": {"media_tracked": len(per), "media_skipped": len(skipped),
                       "media_failed": len(failed), "chunks": len(tasks), "frames": frames,
                       "wall_seconds": round(now - t0, 3),
                       "tracking_wall_seconds": round(now - t1, 3),
                       "fps": round(frames / (now - t1), 2) if now > t1 else 0.0,
                       "tracking_seconds": round(sum(v.seconds for v in per.values()), 3),
                       "flagged_frames": sum(v.flagged_frames for v in per.values()),
                       "mean_error": round(sum(v.error_sum for v in per.values()) / err_n, 4)
                       if err_n else None}}
