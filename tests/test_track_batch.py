"""Batch tracking of real GRID clips (core.tracking.batch, ``workbench track``): a run killed
with SIGKILL resumes and ends with every frame tracked exactly once; a corrupt clip is named
while the others are tracked; the same tasks on a Dask LocalCluster started by the command.

The project: 11 clips of sample_data/grid-s1 (GRID corpus, Cooke et al. 2006, CC BY 4.0), a
model trained on the 16 hand-corrected reference frames of 8 of them
(sample_data/grid-s1-reference); the tracked clips are three others (75 frames each).
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from core.model import FaceModel
from core.shape import get_scheme, project_training_data, read_pts
from core.store import Project
from core.tracking import TrackSettings, load_track, mean_pose_start
from core.tracking.batch import _starts
from workbench.cli import main as cli_main

ROOT = Path(__file__).resolve().parents[1]
CLIPS, REF = ROOT / "sample_data" / "grid-s1", ROOT / "sample_data" / "grid-s1-reference"
TRAIN = ["bbal7s", "bbas2p", "bgbbzn", "bwaa1s", "bwbn4p", "bwim6p", "lbid2n", "lbij6n"]
TRACK = ["bbaf3s", "bbizzn", "lrarzn"]
N = 75                                                    # frames per clip


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("grid") / "project"
    with Project.create(d) as p:
        for c in TRAIN + TRACK:
            p.add_video(CLIPS / f"{c}.mpg", c, attributes={"source": "s1", "recording": True})
        p.set_many_landmarks([(c, int(f.stem.split("_f")[1]), read_pts(f)) for c in TRAIN
                              for f in sorted(REF.glob(f"{c}_f*.pts"))], provenance="manual")
        scheme = get_scheme("ibug68")
        images, shapes, names, _ = project_training_data(p, scheme, source="s1")
        p.add_model(FaceModel.train(images, shapes, scheme=scheme, names=names), "ref-16")
    return d


def _copy(base: Path, tmp_path: Path) -> Path:
    d = tmp_path / "p"
    shutil.copytree(base, d)
    return d


def _rows_per_frame(d: Path, name: str) -> np.ndarray:
    """How many track rows cover each frame of a media."""
    with Project.open(d) as p:
        n = np.zeros(p.get_media(name).n_frames, int)
        for t in p.tracks(name):
            n[t.settings["start"]:t.settings["stop"]] += 1
    return n


def _check_tracked_once(d: Path, names) -> None:
    with Project.open(d) as p:
        for name in names:
            assert (_rows_per_frame(d, name) == 1).all(), name
            a = load_track(p, name)
            assert np.array_equal(a["frames"], np.arange(N))
            assert np.isfinite(a["landmarks"]).all()
            assert p.annotated_frames(name, "predicted").tolist() == list(range(N))


def test_fallback_starts_are_the_mean_pose_of_the_other_media(base):
    with Project.open(base) as p:
        model = p.load_model(p.models()[-1])
        st = _starts(p, model, [p.get_media(n) for n in ("bbal7s", "bbaf3s")])
        rows = [(r.media_id, r.points) for r in p.iter_landmarks(kind="user")]
        own = p.get_media("bbal7s").id
        others = mean_pose_start(model, [q for i, q in rows if i != own])
        every = mean_pose_start(model, [q for _, q in rows])
    ann, fb = st["bbal7s"]
    assert sorted(ann) == [4, 27] and np.allclose(fb, others)
    assert st["bbaf3s"][0] == {} and np.allclose(st["bbaf3s"][1], every)
    assert not np.allclose(others, every)


def _track_until_first_chunk(d: Path, seen: set | None = None):
    """``workbench track`` (2 workers, chunks of 25 frames) in its own session, polled until
    its first chunk is stored (at most 2 minutes): (process, chunks stored). ``seen``
    collects the process's children meanwhile."""
    cmd = [sys.executable, "-m", "workbench", "track", str(d), "--workers", "2",
           "--chunk-frames", "25", "-q"] + [a for n in TRACK for a in ("--media", n)]
    proc = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    stored, t0 = 0, time.monotonic()
    while stored == 0 and proc.poll() is None and time.monotonic() - t0 < 120:
        time.sleep(0.05)
        if seen is not None:
            seen |= set(_children(proc.pid))
        with Project.open(d) as p:
            stored = len(p.tracks())
    return proc, stored


def _children(pid: int) -> list[int]:
    try:
        return [int(x) for x in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def test_a_killed_batch_resumes_and_tracks_every_frame_once(base, tmp_path, capsys):
    d = _copy(base, tmp_path)
    proc, stored = _track_until_first_chunk(d)
    os.killpg(proc.pid, signal.SIGKILL)                    # the command and its workers
    out = proc.communicate()[0]
    assert stored >= 1, out
    assert "0 media done, 9 chunks to go: 225 frames of 3 media" in out
    with Project.open(d) as p:
        done = len(p.tracks())
    assert 1 <= done < 9, "killed after its first chunk, before the last"
    rc = cli_main(["track", str(d), "--chunk-frames", "25", "-q", "--json"]
                  + [a for n in TRACK for a in ("--media", n)])
    cap = capsys.readouterr()
    assert rc == 0
    assert "3 media, thresholds stored" in cap.err
    summary = json.loads(cap.out)
    assert summary["totals"]["chunks"] == 9 - done and summary["errors"] == []
    assert summary["totals"]["frames"] == 225 - 25 * done
    _check_tracked_once(d, TRACK)
    rc = cli_main(["track", str(d), "-q"] + [a for n in TRACK for a in ("--media", n)])
    assert rc == 0 and "3 media done, 0 chunks to go" in capsys.readouterr().out


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
def test_sigterm_stops_the_batch_and_its_workers_and_it_resumes(base, tmp_path, capsys):
    d = _copy(base, tmp_path)
    workers: set = set()
    proc, stored = _track_until_first_chunk(d, workers)
    try:
        workers |= set(_children(proc.pid))
        proc.send_signal(signal.SIGTERM)                       # the command only
        out = proc.communicate(timeout=60)[0]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert stored >= 1 and proc.returncode == 130 and "interrupted" in out, out
    assert workers, "the pool's worker processes were seen"
    deadline = time.monotonic() + 15
    while any(Path(f"/proc/{w}").exists() for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    alive = [w for w in workers if Path(f"/proc/{w}").exists()
             and "spawn" in Path(f"/proc/{w}/cmdline").read_text(errors="replace")]
    assert not alive, f"workers left running after SIGTERM: {alive}"
    rc = cli_main(["track", str(d), "--chunk-frames", "25", "-q"]
                  + [a for n in TRACK for a in ("--media", n)])
    assert rc == 0
    _check_tracked_once(d, TRACK)


def test_a_corrupt_clip_is_named_while_the_others_are_tracked(base, tmp_path, capsys):
    d = _copy(base, tmp_path)
    raw = (CLIPS / "lgaz8p.mpg").read_bytes()
    shortened, garbage = tmp_path / "shortened.mpg", tmp_path / "garbage.mpg"
    shortened.write_bytes(raw)
    garbage.write_bytes(np.random.default_rng(0).integers(0, 256, 50_000, np.uint8).tobytes())
    with Project.open(d) as p:
        p.add_video(shortened, "shortened", attributes={"source": "s1"})
        p.add_media_record("garbage", kind="video", path=garbage, n_frames=N, fps=25.0,
                           width=360, height=288, attributes={"source": "s1"})
    shortened.write_bytes(raw[: len(raw) // 3])             # truncated after the import
    rc = cli_main(["track", str(d), "-q", "--media", "bbaf3s", "--media", "shortened",
                   "--media", "garbage"])
    cap = capsys.readouterr()
    assert rc == 1
    assert "unreadable: shortened, garbage" in cap.out
    assert "FAILED shortened frames 0-75" in cap.out and "truncated" in cap.out
    assert "FAILED garbage frames 0-75" in cap.out and "not a readable video" in cap.out
    assert "2 media failed: garbage, shortened" in cap.err
    _check_tracked_once(d, ["bbaf3s"])
    with Project.open(d) as p:
        assert p.tracks("shortened") == [] and p.tracks("garbage") == []


def test_the_dask_path_on_a_local_cluster(base, tmp_path, capsys):
    pytest.importorskip("distributed")
    d = _copy(base, tmp_path)
    with Project.open(d) as p:                              # the thresholds of a stored run
        p.add_track("lrarzn", {"frames": np.zeros(0, np.int64)}, model=p.models()[-1],
                    settings={**TrackSettings().to_dict(),
                              "thresholds": {"error": 30.0, "mahalanobis": 200.0,
                                             "jump": 20.0}, "start": 0, "stop": 0})
    rc = cli_main(["track", str(d), "--dask", "local", "--workers", "2", "--json", "-q",
                   "--media", "bbaf3s", "--media", "bbizzn"])
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    assert rc == 0 and out["errors"] == [], out["errors"]
    assert out["scheduler"].startswith("tcp://") and out["workers"] == 2
    assert out["thresholds"]["error"] == 30.0 and "thresholds stored" in cap.err
    assert out["totals"]["frames"] == 2 * N
    _check_tracked_once(d, ["bbaf3s", "bbizzn"])


def _malloc_env():
    import os
    return os.environ.get("MALLOC_TRIM_THRESHOLD_")


def test_a_local_clusters_workers_allocate_as_pool_workers_do(base, tmp_path, monkeypatch):
    """Dask's nannies set MALLOC_TRIM_THRESHOLD_ in their workers, which turns off glibc's
    dynamic mmap threshold (a fresh mmap per array: 150 instead of 230 frames/s on GRID), and
    leave it in their own process's environment; the LocalCluster `workbench track --dask
    local` starts leaves it unset, even after another Dask cluster ran in the process."""
    pytest.importorskip("distributed")
    from core.tracking.batch import _Workers

    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "65536")   # as an earlier nanny leaves it
    d = _copy(base, tmp_path)
    with Project.open(d) as p:
        model_id = p.models()[-1].id
    w = _Workers(1, "local", (str(d), model_id, TrackSettings().to_dict()))
    try:
        assert set(w.pool.run(_malloc_env).values()) == {None}
    finally:
        w.close()


def test_a_worker_killed_mid_run_is_replaced_and_its_chunks_tracked_again(base, tmp_path):
    """A worker process that dies (here SIGKILLed, as the out-of-memory killer does) breaks a
    process pool; the run starts a new pool for the chunks lost with it and ends with every
    frame tracked once and no error."""
    import multiprocessing
    import threading

    from core.tracking import run_batch

    d = _copy(base, tmp_path)
    out, started = {}, threading.Event()

    def progress(f, message):
        if "tracked" in message or f > 0.05:
            started.set()

    def run():
        out["summary"] = run_batch(d, media=TRACK, workers=2, progress=progress,
                                   settings={"chunk_frames": 25})
    th = threading.Thread(target=run)
    th.start()
    assert started.wait(120)
    victims = [c for c in multiprocessing.active_children() if c.is_alive()]
    assert victims
    os.kill(victims[0].pid, signal.SIGKILL)
    th.join(300)
    assert not th.is_alive()
    s = out["summary"]
    assert s["errors"] == [], s["errors"]
    _check_tracked_once(d, TRACK)
