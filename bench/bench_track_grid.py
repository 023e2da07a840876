"""Batch tracking at scale: all 390 GRID s1 clips (29,248 frames; GRID corpus, Cooke et al.
2006, CC BY 4.0) tracked by :func:`core.tracking.run_batch` as ``workbench track`` does.

Run from the repository root: ``python -m bench.bench_track_grid [--subset N]``. The project
holds the 390 clips in name order (as ``workbench import`` adds them) with the user landmarks
and the model of :func:`bench.grid_fixture.grid_training_project` (dlib's proposals on one
frame of each of 80 training clips outside sample_data/grid-s1-reference, accepted; the model
``ibug68-80-frames``, id 1) and 10% held out (``assign_split``, seed 0), as the study project
``/tmp/gridbase`` was built. It is cached in ``$TMPDIR/workbench-bench-track-grid``
(``fixture.json`` records its recipe); every run tracks a fresh copy of it. Prints JSON lines:

* ``track_grid_1_worker_subset``: the baseline, one worker in this process on the first
  ``--subset`` (default 40) clips.
* ``track_grid_2_workers``: every clip, a process pool of 2 workers.
* ``track_grid_dask_local_2_workers``: every clip, a Dask LocalCluster of 2 single-threaded
  worker processes started for the run (skipped when distributed is missing).

``python -m bench.bench_track_grid --compare [--subset N] [--all]`` (issue #23) measures
today's code (``core/`` at :data:`bench._fit_baseline.BASELINE_COMMIT`, run in a subprocess
with that ``core`` first on ``sys.path``; its worker processes inherit it) against this
checkout's, both with 2 workers, in the same run: ``track_grid_compare_subset`` on the first
``--subset`` (default 60) clips, baseline and new interleaved twice; with ``--all`` also
``track_grid_compare_all`` on all 390 clips (once each: minutes). Each has both runs' fps,
flagged frames and ``ratio``, the median over the interleaved pairs of new / baseline fps;
``worker_cpu_seconds`` (the CPU time of the run's worker processes: start-up, fitter building
and tracking) and ``cpu_ratio``, the median of baseline / new CPU seconds over the pairs, which
the load of other programs on the shared cores moves far less than wall-clock fps.

Each figure: ``median`` = wall seconds of the tracking phase, ``fps`` (frames / those
seconds), ``wall_seconds`` of the whole run (planning, threshold learning, start-up included),
``threshold_seconds`` (the learning before tracking), ``fps_ratio_vs_1_worker`` (against the
baseline of the same run), errors, and the machine's 1-minute load average (the cores are
shared: speeds move with the load). The 2-worker goal of issue #13 is >= 250 frames/s.
"""
from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

from bench._harness import report

N_CLIPS = 390
_VERSION = 2


def _project() -> Path:
    """The cached 390-clip project (module docstring): every clip added in name order (as
    ``workbench import`` does), the fixture's user landmarks and model copied in, the split."""
    from bench.grid_fixture import grid_dir, grid_training_project
    from core.store import Project, assign_split

    clips = sorted(grid_dir().glob("*.mpg"))
    root = Path(tempfile.gettempdir()) / "workbench-bench-track-grid"
    recipe = {"version": _VERSION, "clips": len(clips), "grid_dir": str(grid_dir())}
    stamp = root / "fixture.json"
    if stamp.is_file() and json.loads(stamp.read_text()) == recipe:
        return root
    partial = root.with_name(root.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    with Project.open(grid_training_project()) as train, Project.create(partial) as p:
        for c in clips:
            p.add_video(c, c.stem, attributes={"source": "s1", "recording": True})
        names = {m.id: m.name for m in train.media()}
        for r in train.iter_landmarks(kind="user"):
            p.set_landmarks(names[r.media_id], r.frame, r.points, flags=r.flags,
                            provenance=r.provenance, scheme=r.scheme, source=r.source)
        row = train.models()[0]
        p.add_model(train.load_model(row), row.name)
        assign_split(p, "s1", 0.1, seed=0)
    stamp = partial / "fixture.json"
    stamp.write_text(json.dumps(recipe))
    shutil.rmtree(root, ignore_errors=True)
    partial.rename(root)
    return root


def _fresh(root: Path, tag: str) -> Path:
    d = Path(tempfile.gettempdir()) / f"workbench-bench-track-grid-{tag}"
    shutil.rmtree(d, ignore_errors=True)
    shutil.copytree(root, d)
    return d


def _run(root: Path, tag: str, **kw) -> dict:
    from core.tracking import run_batch

    d = _fresh(root, tag)
    try:
        return run_batch(d, **kw)
    finally:
        shutil.rmtree(d, ignore_errors=True)


def _report(name: str, s: dict, base_fps: float | None, **extra) -> None:
    tot = s["totals"]
    learn = tot["wall_seconds"] - tot["tracking_wall_seconds"]
    report(name, [tot["tracking_wall_seconds"]], unit="s", fps=tot["fps"],
           frames=tot["frames"], media=tot["media_tracked"], workers=s["workers"],
           wall_seconds=tot["wall_seconds"], threshold_seconds=round(learn, 2),
           fps_ratio_vs_1_worker=round(tot["fps"] / base_fps, 3) if base_fps else None,
           flagged_frames=tot["flagged_frames"], errors=len(s["errors"]),
           load_avg_1min=round(os.getloadavg()[0], 2), **extra)


def _one(argv: list[str]) -> None:
    """One run (``--one TAG --workers W [--subset N]``) with whatever ``core`` is imported."""
    import core.fitting.fitter as fitter_module
    tag = argv[argv.index("--one") + 1]
    workers = int(argv[argv.index("--workers") + 1])
    root = _project()
    from core.store import Project
    with Project.open(root) as p:
        names = [m.name for m in p.media()]
    if "--subset" in argv:
        names = names[: int(argv[argv.index("--subset") + 1])]
    import resource
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    s = _run(root, tag, media=names, workers=workers)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)       # the pool's workers, joined
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    _report(f"track_grid_{tag}", s, None, clips=len(names), core=fitter_module.__file__,
            worker_cpu_seconds=round(cpu, 2))


def _compare(argv: list[str]) -> None:
    from bench._fit_baseline import BASELINE_COMMIT, baseline_core, run_with_core
    old_core = baseline_core()
    subset = int(argv[argv.index("--subset") + 1]) if "--subset" in argv else 60
    plans = [("subset", ["--subset", str(subset)], 2)]
    if "--all" in argv:
        plans.append(("all", [], 1))
    for label, extra, repeats in plans:
        runs = {"baseline": [], "new": []}
        for _ in range(repeats):
            for kind, core_root in (("baseline", old_core), ("new", None)):
                out = run_with_core(core_root, "bench.bench_track_grid",
                                    ["--one", f"{kind}-{label}", "--workers", "2"] + extra)
                runs[kind].append(out[-1])
        med = {k: float(np.median([r["fps"] for r in v])) for k, v in runs.items()}
        pair_ratios = [n["fps"] / b["fps"] for b, n in zip(runs["baseline"], runs["new"])]
        cpu = {k: [r.get("worker_cpu_seconds") for r in v] for k, v in runs.items()}
        cpu_ratios = [b / n for b, n in zip(cpu["baseline"], cpu["new"]) if b and n]
        flagged = {k: [r["flagged_frames"] for r in v] for k, v in runs.items()}
        print(json.dumps({
            "name": f"track_grid_compare_{label}", "unit": "frames/s", "workers": 2,
            "clips": runs["new"][0]["media"], "frames": runs["new"][0]["frames"],
            "baseline_commit": BASELINE_COMMIT[:10], "fps_baseline": [r["fps"] for r in
                                                                       runs["baseline"]],
            "fps_new": [r["fps"] for r in runs["new"]], "median_fps_baseline": med["baseline"],
            "median_fps_new": med["new"],
            "ratio": round(float(np.median(pair_ratios)), 3),
            "pair_ratios": [round(r, 3) for r in pair_ratios],
            "worker_cpu_seconds_baseline": cpu["baseline"], "worker_cpu_seconds_new": cpu["new"],
            "cpu_ratio": round(float(np.median(cpu_ratios)), 3) if cpu_ratios else None,
            "flagged_baseline": flagged["baseline"], "flagged_new": flagged["new"],
            "flagged_no_more": max(flagged["new"]) <= min(flagged["baseline"]),
            "goal": "ratio >= 2.5, flagged frames no more than the baseline's",
            "load_avg_1min": round(os.getloadavg()[0], 2)}), flush=True)


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if "--one" in argv:
        return _one(argv)
    if "--compare" in argv:
        return _compare(argv)
    subset = int(argv[argv.index("--subset") + 1]) if "--subset" in argv else 40
    root = _project()
    from core.store import Project
    with Project.open(root) as p:
        names = [m.name for m in p.media()]
    if len(names) != N_CLIPS:
        print(json.dumps({"name": "track_grid", "skipped": f"{len(names)} clips, not "
                          f"{N_CLIPS}"}), flush=True)
    base = _run(root, "1", media=names[:subset], workers=1)
    _report("track_grid_1_worker_subset", base, None, clips=subset)
    two = _run(root, "2", workers=2)
    _report("track_grid_2_workers", two, base["totals"]["fps"])
    try:
        import distributed  # noqa: F401
    except ImportError:
        print(json.dumps({"name": "track_grid_dask_local_2_workers",
                          "skipped": "distributed is not installed"}), flush=True)
        return
    dask = _run(root, "dask", workers=2, scheduler="local")
    _report("track_grid_dask_local_2_workers", dask, base["totals"]["fps"])


if __name__ == "__main__":
    main()
