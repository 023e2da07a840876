"""Recordings in, on real video: importing the GRID corpus's speaker s1 (``../shared/grid-s1``,
390 sentences, 29,248 frames; CC BY 4.0) with its ``.align`` files, and reading its frames.

* ``import_grid_s1``: seconds for :func:`core.store.import_recordings` of all 390 clips with
  2 alignment workers (probe, add, forced alignment within the word spans, store), goal well
  under 120 s; with the count aligned and the runs that fell back to even phones.
* ``grid_random_read``: ms per :meth:`core.media.VideoReader.frame` in a shuffled order over 40
  clips, against a sequential decode of the same clips (baseline, same run), with the number of
  frames that differ from it (must be 0).
* ``proposal_ms``: ms per frame of dlib's detector + 68-point predictor on the 40 hand-corrected
  reference frames (``sample_data/grid-s1-reference``), and its point error against them (if the
  ``proposals`` extra is installed). The reference started from dlib's proposals, corrected
  point by point, so points dlib placed within the annotator's ~1 px were left: the error is a
  lower bound of dlib's.

Run: ``python -m bench.bench_import``. Without ``../shared/grid-s1`` the shipped 30 clips in
``sample_data/grid-s1`` are used (and the figure says so).
"""
from __future__ import annotations

import random
import shutil
import tempfile
import time
from pathlib import Path

import av
import numpy as np

from bench._harness import report
from core.media import VideoReader
from core.shape import proposals_available
from core.store import Project, find_recordings, import_recordings

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "grid-s1"
SHIPPED = ROOT / "sample_data" / "grid-s1"
GRID = SHARED if SHARED.is_dir() else SHIPPED
REFERENCE = ROOT / "sample_data" / "grid-s1-reference"


def bench_import() -> None:
    recs = find_recordings([GRID])
    d = Path(tempfile.mkdtemp(prefix="tfw-bench-import-"))
    try:
        t0 = time.perf_counter()
        with Project.create(d / "p") as p:
            rep = import_recordings(p, recs, talker="s1", workers=2)
            n_frames = sum(m.n_frames for m in p.media())
        s = time.perf_counter() - t0
    finally:
        shutil.rmtree(d, ignore_errors=True)
    fallbacks = sum(1 for r in rep.results if r.note)
    report("import_grid_s1", [s], unit="s", clips=len(recs), frames=n_frames,
           aligned=sum(r.aligned for r in rep.results), failed=len(rep.failed),
           clips_with_even_fallback=fallbacks, workers=2, goal_s=120, data=str(GRID.name))


def bench_reads() -> None:
    rng = random.Random(0)
    clips = sorted(GRID.glob("*.mpg"))
    clips = rng.sample(clips, min(40, len(clips)))
    seq_t, rand_t, bad = [], [], 0
    for c in clips:
        t0 = time.perf_counter()
        with av.open(str(c)) as con:
            seq = [f.to_ndarray(format="rgb24") for f in con.decode(con.streams.video[0])]
        seq_t.append((time.perf_counter() - t0) / len(seq))
        with VideoReader(c) as r:
            order = list(range(len(r)))
            rng.shuffle(order)
            for i in order:
                t0 = time.perf_counter()
                f = r.frame(i)
                rand_t.append(time.perf_counter() - t0)
                bad += not np.array_equal(f, seq[i])
    report("grid_random_read", rand_t, clips=len(clips), reads=len(rand_t), mismatches=bad,
           baseline_sequential_ms=round(float(np.median(seq_t)) * 1e3, 3),
           ratio_vs_sequential=round(float(np.median(rand_t) / np.median(seq_t)), 2))


def bench_proposals() -> None:
    """dlib's proposals on the 40 hand-corrected reference frames: ms per frame and the point
    error against the corrected points (px; lips = 48-67)."""
    ok, why = proposals_available()
    if not ok:
        print(f"# proposal figures skipped: {why}")
        return
    from core.shape import LandmarkProposer, read_pts

    proposer = LandmarkProposer()
    ms, err, missed = [], [], 0
    for f in sorted(REFERENCE.glob("*_f*.pts")):
        clip, frame = f.stem.rsplit("_f", 1)
        with VideoReader(SHIPPED / f"{clip}.mpg") as r:
            p = proposer.best(r.frame(int(frame)))
        if p is None:
            missed += 1
            continue
        ms.append(p.ms / 1e3)
        err.append(np.linalg.norm(p.points - read_pts(f), axis=1))
    e = np.array(err)
    report("proposal_ms", ms, frames=len(ms) + missed, no_face=missed, size="360x288",
           data="grid-s1-reference (40 hand-corrected frames, 20 clips)",
           mean_error_px=round(float(e.mean()), 3), lip_error_px=round(float(e[:, 48:68].mean()), 3),
           p95_error_px=round(float(np.percentile(e, 95)), 3), max_error_px=round(float(e.max()), 3))


def main() -> None:
    bench_import()
    bench_reads()
    bench_proposals()


if __name__ == "__main__":
    main()
