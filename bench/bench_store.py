"""Project-store benchmarks: opening a 34,000-frame project, committing one edit, reading 1,000
annotations.

The project is built once and cached in the temp folder, keyed by the parameters and the schema
version: one media of 34,000 frames inserted with :meth:`core.store.Project.add_media_record`
(no video file: the figures are about the database), 1,000 user-annotated frames (68 points,
provenance ``manual``) and 34,000 predicted frames. Baseline measured in the same run: reading
the same 1,000 annotations from 1,000 ``.pts`` files with :func:`core.shape.read_pts`.
"""
from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from bench._harness import report, time_call
from core.shape import read_pts, write_pts
from core.store import SCHEMA_VERSION, Project

N_FRAMES, N_USER, N_POINTS, SEED = 34_000, 1_000, 68, 0
KEY = f"v{SCHEMA_VERSION}-{N_FRAMES}-{N_USER}-{N_POINTS}-{SEED}"


def _shape(rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(0, 255, (N_POINTS, 2)).round(3)


def build(root: Path) -> Path:
    """The cached benchmark project (built unless a complete one for ``KEY`` is there)."""
    d = root / f"tfw-bench-store-{KEY}"
    if Project.is_project(d):
        with Project.open(d) as p:
            if p.get_meta("bench") == KEY:
                return d
    shutil.rmtree(d, ignore_errors=True)
    tmp = Path(tempfile.mkdtemp(prefix=".tfw-bench-store-", dir=root))
    rng = np.random.default_rng(SEED)
    user_frames = np.sort(rng.choice(N_FRAMES, N_USER, replace=False))
    with Project.create(tmp / "p") as p:
        m = p.add_media_record("long", kind="video", path=tmp / "p" / "long.mp4",
                               n_frames=N_FRAMES, fps=25.0, width=720, height=576)
        p.set_many_landmarks(((m.id, int(f), _shape(rng)) for f in user_frames),
                             provenance="manual", source="bench")
        p.set_many_landmarks(((m.id, f, _shape(rng)) for f in range(N_FRAMES)),
                             provenance="predicted", source="bench")
        pts_dir = tmp / "p" / "pts"
        pts_dir.mkdir()
        for s in p.iter_landmarks(m.id):
            write_pts(pts_dir / f"frame{s.frame:05d}.pts", s.points)
        p.set_meta("bench", KEY)
    os.replace(tmp / "p", d)
    tmp.rmdir()
    return d


def main() -> None:
    t0 = time.perf_counter()
    d = build(Path(tempfile.gettempdir()))
    build_s = time.perf_counter() - t0
    db_mb = sum(f.stat().st_size for f in d.glob("project.sqlite*")) / 1e6
    pts_files = sorted((d / "pts").glob("*.pts"))
    with Project.open(d) as p:
        mid = p.get_media("long").id
        probe_frame = int(p.annotated_frames(mid)[N_USER // 2])

    def open_project():
        with Project.open(d) as p:
            media = p.media()
            frames = p.annotated_frames(media[0].id)
            assert len(frames) == N_USER
            assert p.get_landmarks(media[0].id, probe_frame) is not None

    def read_pts_files():
        return [read_pts(f) for f in pts_files]

    baseline = time_call(read_pts_files, runs=5, warmup=1)
    base_ms = round(float(np.median(baseline)) * 1e3, 2)
    common = {"n_frames": N_FRAMES, "user_frames": N_USER, "predicted_frames": N_FRAMES,
              "n_points": N_POINTS, "db_mb": round(db_mb, 1), "build_or_cache_s": round(build_s, 2)}
    t_open = time_call(open_project, runs=20, warmup=2)
    report("open_project_34k", t_open, unit="ms", goal=1000.0,
           baseline_read_1000_pts_ms=base_ms, **common)

    with Project.open(d) as p:
        t_read = time_call(lambda: p.landmarks_array(mid, "user"), runs=20, warmup=2)
        report("read_1000_annotations_store", t_read, unit="ms", baseline_read_1000_pts_ms=base_ms,
               speedup_vs_pts=round(base_ms / (float(np.median(t_read)) * 1e3), 1), **common)
        rng = np.random.default_rng(1)
        user_frames = p.annotated_frames(mid)
        edits = iter(rng.choice(user_frames, 10_000))
        t_edit = time_call(lambda: p.set_landmarks(mid, int(next(edits)), _shape(rng),
                                                   provenance="corrected", source="bench"),
                           runs=200, warmup=5)
    report("set_landmarks_commit", t_edit, unit="ms", synchronous="FULL", journal="WAL",
           **common)


if __name__ == "__main__":
    main()
